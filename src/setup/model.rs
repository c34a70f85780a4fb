//! The immutable model: the split mesh, the laws, every derived parameter, the stable
//! time step. Built once from a case and a mesh; shared by clones of the state.

use crate::kernels::contact::ContactLaw;
use crate::kernels::joint::{softening_integral, JointLaw, JointRanges};
use crate::kernels::triangle::{reference_inverse, stiffness_row_bounds, TriangleLaw};
use crate::setup::case::{Case, JointValues, Material, StableStepMethod};
use crate::setup::mesh::{EdgeKind, Mesh, MeshStats};
use crate::setup::stability::{critical_step, EdgeSpring, NodeSpring, StepOperator};
use serde::{Deserialize, Serialize};

/// A model that cannot be built from its case and mesh: what is wrong.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct ModelError(pub String);

/// "no entry" in index tables
pub const NONE: u32 = u32::MAX;

/// Bound of a node's contact stiffness row sum per free edge, in units of p_c
/// (see the time step in [`Model::build`]).
pub const CONTACT_ROW_FACTOR: f64 = 7.0;

/// Topology of one joint: nodes a0, a1 (triangle A, its counter-clockwise order) and
/// b0, b1 of triangle B, coincident with a0, a1.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct JointTopo {
    pub nodes: [u32; 4],
    /// triangles A and B
    pub tris: [u32; 2],
    /// local edge index in A and in B
    pub edges: [u8; 2],
}

/// Everything fixed for the run.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Model {
    pub case: Case,
    pub mesh: Mesh,
    /// element size h [m]
    pub h: f64,
    /// the triangles' law: E_t and nu_t compensated for the joints' compliance, or the
    /// material's E and nu (`solver.compensate_joint_compliance`)
    pub triangle_law: TriangleLaw,
    /// the triangles' Young's modulus and Poisson's ratio [Pa, 1]
    #[serde(default)]
    pub triangle_youngs_modulus: f64,
    #[serde(default)]
    pub triangle_poissons_ratio: f64,
    /// c of the joints' compliance c sigma / p on this mesh: sum l^2 / (2 A) [1]
    #[serde(default)]
    pub joint_compliance: f64,
    pub joint_law: JointLaw,
    /// the materials' names in index order (`"default"` first: `Case::material_names`)
    #[serde(default)]
    pub material_names: Vec<String>,
    /// each triangle's material (an index of `material_names`)
    #[serde(default)]
    pub tri_material: Vec<u8>,
    /// each material's triangle law (compensated like `triangle_law`, which is the
    /// default material's), without its viscosity (`tri_eta`)
    #[serde(default)]
    pub triangle_laws: Vec<TriangleLaw>,
    /// each material's triangle Young's modulus and Poisson's ratio, and its joints' c
    #[serde(default)]
    pub material_constants: Vec<[f64; 3]>,
    /// the joint laws: one per material, then one per pair of materials that meet
    #[serde(default)]
    pub joint_laws: Vec<JointLaw>,
    /// each joint's law (an index of `joint_laws`)
    #[serde(default)]
    pub joint_law_index: Vec<u8>,
    /// each joint's kind: 0 inside one material, 1 on an interface between two
    #[serde(default)]
    pub joint_interface: Vec<u8>,
    /// normal penalty and tangential stiffness; the friction is the case's rock friction
    pub contact_law: ContactLaw,
    /// mass-proportional damping alpha [s-1]
    pub mass_damping: f64,
    /// integral of z over [0, 1]
    pub softening_integral: f64,
    /// mode I and II fracture energies [J m-2]
    pub gi: f64,
    pub gii: f64,
    /// reference node coordinates, 3 nodes per triangle: node 3t+k is vertex k of t [m]
    pub x0: Vec<[f64; 2]>,
    /// lumped nodal mass [kg m-1]
    pub mass: Vec<f64>,
    pub inv_mass: Vec<f64>,
    /// reference inverse edge matrix per triangle (row-major)
    pub dm_inv: Vec<[f64; 4]>,
    /// reference area per triangle [m2]
    pub area0: Vec<f64>,
    /// viscosity per triangle, eta_t = 2 h_t xi sqrt(E rho) with h_t the edge of the
    /// equilateral triangle of the same area [Pa s]
    pub tri_eta: Vec<f64>,
    pub joints: Vec<JointTopo>,
    pub ranges: Vec<JointRanges>,
    /// joint-force slots (joint * 4 + local node) acting on each node, NONE padded
    pub node_joint_slots: Vec<[u32; 2]>,
    /// joint across each triangle edge, NONE where there is none
    pub tri_edge_joint: Vec<[u32; 3]>,
    /// initial free-edge bits per triangle (boundary, slot and flaw faces)
    pub tri_free0: Vec<u8>,
    /// the edges the confining pressure loads, bits per triangle (bit k: local edge k):
    /// the outer boundary less its edges on the platens' lines ([`pressure_edges`])
    #[serde(default)]
    pub tri_pressure_edges: Vec<u8>,
    /// the lateral gauge ([`lateral_gauge`]): the material points where the outer
    /// boundary's loaded edges cross the specimen's mid-height in the reference
    /// configuration, each as (node a, node b, s) at (1 - s) x_a + s x_b
    #[serde(default)]
    pub lateral_gauge: Vec<(u32, u32, f64)>,
    /// the gauge's reference width: its points' x span at rest [m] (0 without points)
    #[serde(default)]
    pub lateral_gauge_width0: f64,
    /// nodes that may touch the platens (on the outer and slot boundary)
    pub platen_nodes: Vec<u32>,
    /// node penalty stiffness against a platen [N m-1 per m]
    pub platen_stiffness: Vec<f64>,
    /// index into `platen_nodes` of each node, NONE for nodes off the boundary
    pub node_platen: Vec<u32>,
    /// contact search buffer [m]
    pub contact_buffer: f64,
    /// time step [s]: `dt_safety` times the stable step of `solver.stable_step`
    pub dt: f64,
    /// the Gershgorin bound of the stable step [s] (always at most the eigenvalue's)
    #[serde(default)]
    pub dt_gershgorin: f64,
    /// the stable step from the operator's highest eigenvalue [s] (0 when not computed)
    #[serde(default)]
    pub dt_eigenvalue: f64,
    /// specimen height and width [m]
    pub height: f64,
    pub width: f64,
    /// initial top and bottom platen positions [m]
    pub y_top0: f64,
    pub y_bottom0: f64,
    /// damage counted as "damaged" [1]
    pub damaged_threshold: f64,
}

impl Model {
    pub fn n_triangles(&self) -> usize {
        self.area0.len()
    }
    pub fn n_nodes(&self) -> usize {
        self.x0.len()
    }
    pub fn n_joints(&self) -> usize {
        self.joints.len()
    }
    pub fn mesh_stats(&self) -> &MeshStats {
        &self.mesh.stats
    }

    /// Triangle `t`'s law without its viscosity.
    #[inline(always)]
    pub fn triangle_law_of(&self, t: usize) -> &TriangleLaw {
        &self.triangle_laws[self.tri_material[t] as usize]
    }

    /// Joint `j`'s law.
    #[inline(always)]
    pub fn joint_law_of(&self, j: usize) -> &JointLaw {
        &self.joint_laws[self.joint_law_index[j] as usize]
    }

    /// Build the model of `case` on `mesh` (whose element size is `h`), in named stages:
    /// the laws, the split mesh, the joints, the joints' compliance and the triangles'
    /// compensated constants, the gather tables, the platen nodes, the stable step.
    pub fn build(case: &Case, mesh: Mesh, h: f64) -> Result<Model, ModelError> {
        let m = &case.material;
        let s = &case.solver;
        if !(h.is_finite() && h > 0.0) {
            return Err(bad("element size must be positive and finite"));
        }
        let (joint_law, contact_law) = laws(case, h);
        let z_int = softening_integral();
        let tri_material = triangle_materials(case, &mesh)?;
        let materials: Vec<&Material> = (0..case.material_names().len())
            .map(|i| case.material_at(i))
            .collect();
        let rho: Vec<f64> = tri_material
            .iter()
            .map(|&i| materials[i as usize].density)
            .collect();
        let split = SplitMesh::of(&mesh, &rho)?;
        let nt = split.area0.len();
        let inv_mass: Vec<f64> = split.mass.iter().map(|&w| 1.0 / w).collect();
        let visc: Vec<f64> = materials
            .iter()
            .map(|m| {
                // the in-plane modulus of the idealisation (E / (1 - nu^2) in plane strain)
                let (e, _) = case
                    .geometry
                    .plane
                    .constants(m.youngs_modulus, m.poissons_ratio);
                2.0 * m.damping_ratio * (e * m.density).sqrt()
            })
            .collect();
        let tri_eta: Vec<f64> = split
            .area0
            .iter()
            .zip(&tri_material)
            .map(|(&a, &i)| visc[i as usize] * (4.0 * a / 3f64.sqrt()).sqrt())
            .collect();
        let joints = Joints::of(&mesh, &split.x0, &tri_material, case, z_int)?;
        let constants = compensated_constants(
            case,
            &joints.ranges,
            &joints.topo,
            &split.area0,
            &tri_material,
        )?;
        let (joint_compliance, e_t, nu_t) = (constants[0][2], constants[0][0], constants[0][1]);
        // the viscosity of each triangle is set from its own size (above) and its
        // material's E: eta_t = 2 h_t xi sqrt(E rho)
        let triangle_laws: Vec<TriangleLaw> = constants
            .iter()
            .map(|c| TriangleLaw::plane_stress(c[0], c[1], 0.0))
            .collect();
        let triangle_law = triangle_laws[0];
        let node_joint_slots = node_joint_slots(&joints.topo, 3 * nt)?;
        let platens = Platens::of(case, &mesh, &split.x0, h);
        let dt_node = gershgorin_step(
            case,
            &triangle_laws,
            &tri_material,
            &split,
            &tri_eta,
            &platens,
        )?;
        let dt_eigen = match s.stable_step {
            StableStepMethod::Gershgorin => 0.0,
            StableStepMethod::Eigenvalue => {
                let op = step_operator(
                    case,
                    &triangle_laws,
                    &contact_law,
                    &StepOperatorInput {
                        tri_material: &tri_material,
                        joint_laws: &joints.laws,
                        joint_law_index: &joints.law_index,
                        x0: &split.x0,
                        mass: &split.mass,
                        dm_inv: &split.dm_inv,
                        area0: &split.area0,
                        tri_eta: &tri_eta,
                        joints: &joints.topo,
                        ranges: &joints.ranges,
                        tri_free0: &joints.tri_free0,
                        platen_nodes: &platens.nodes,
                        platen_stiffness: &platens.stiffness,
                    },
                );
                let c = critical_step(&op).map_err(|e| bad(&format!("stable time step: {e}")))?;
                c.dt
            }
        };
        let dt = s.dt_safety * if dt_eigen > 0.0 { dt_eigen } else { dt_node };
        let (y_top0, y_bottom0) = platen_lines(case);
        let tri_pressure_edges = pressure_edges(&mesh, y_top0, y_bottom0, h);
        let lateral_gauge =
            lateral_gauge(&tri_pressure_edges, &split.x0, 0.5 * (y_top0 + y_bottom0));
        let lateral_gauge_width0 = gauge_width(&lateral_gauge, &split.x0);
        Ok(Model {
            tri_pressure_edges,
            lateral_gauge,
            lateral_gauge_width0,
            case: case.clone(),
            h,
            triangle_law,
            triangle_youngs_modulus: e_t,
            triangle_poissons_ratio: nu_t,
            joint_compliance,
            joint_law,
            material_names: case
                .material_names()
                .iter()
                .map(|s| s.to_string())
                .collect(),
            tri_material,
            triangle_laws,
            material_constants: constants,
            joint_laws: joints.laws,
            joint_law_index: joints.law_index,
            joint_interface: joints.interface,
            contact_law,
            mass_damping: m.mass_damping,
            softening_integral: z_int,
            gi: m.fracture_energy_i,
            gii: m.fracture_energy_ii,
            x0: split.x0,
            mass: split.mass,
            inv_mass,
            dm_inv: split.dm_inv,
            area0: split.area0,
            tri_eta,
            joints: joints.topo,
            ranges: joints.ranges,
            node_joint_slots,
            tri_edge_joint: joints.tri_edge_joint,
            tri_free0: joints.tri_free0,
            platen_nodes: platens.nodes,
            platen_stiffness: platens.stiffness,
            node_platen: platens.node_platen,
            contact_buffer: 0.5 * h,
            dt,
            dt_gershgorin: dt_node,
            dt_eigenvalue: dt_eigen,
            height: case.geometry.specimen_height(),
            width: case.geometry.specimen_width(),
            y_top0,
            y_bottom0,
            damaged_threshold: s.damaged_threshold,
            mesh,
        })
    }
}

fn bad(what: &str) -> ModelError {
    ModelError(what.to_string())
}

/// The joint and contact laws of the case's material at element size `h`.
fn laws(case: &Case, h: f64) -> (JointLaw, ContactLaw) {
    let m = &case.material;
    let joint_law = joint_law_from(&m.joint_values());
    let contact_law = ContactLaw {
        penalty: m.contact_penalty,
        tangential_stiffness: case.solver.tangential_penalty_ratio * m.contact_penalty / h,
        friction: m.rock_friction,
    };
    (joint_law, contact_law)
}

/// The split mesh: three nodes of its own per triangle, lumped masses, reference inverses
/// and areas.
struct SplitMesh {
    x0: Vec<[f64; 2]>,
    mass: Vec<f64>,
    dm_inv: Vec<[f64; 4]>,
    area0: Vec<f64>,
}

impl SplitMesh {
    fn of(mesh: &Mesh, rho: &[f64]) -> Result<SplitMesh, ModelError> {
        let nt = mesh.triangles.len();
        if nt == 0 {
            return Err(bad("the mesh has no triangles"));
        }
        let mut x0 = Vec::with_capacity(3 * nt);
        let mut mass = vec![0.0; 3 * nt];
        let mut dm_inv = Vec::with_capacity(nt);
        let mut area0 = Vec::with_capacity(nt);
        for (t, tri) in mesh.triangles.iter().enumerate() {
            let p = [
                mesh.vertices[tri[0] as usize],
                mesh.vertices[tri[1] as usize],
                mesh.vertices[tri[2] as usize],
            ];
            let (inv, a) = reference_inverse(p)
                .ok_or_else(|| ModelError(format!("triangle {t} is degenerate or clockwise")))?;
            x0.extend_from_slice(&p);
            for k in 0..3 {
                mass[3 * t + k] = rho[t] * a / 3.0;
            }
            dm_inv.push(inv);
            area0.push(a);
        }
        Ok(SplitMesh {
            x0,
            mass,
            dm_inv,
            area0,
        })
    }
}

/// The joints on the interior edges (topology and softening ranges), each triangle edge's
/// joint, and the free-edge bits of the boundary and flaw edges.
struct Joints {
    topo: Vec<JointTopo>,
    ranges: Vec<JointRanges>,
    tri_edge_joint: Vec<[u32; 3]>,
    tri_free0: Vec<u8>,
    /// the joint laws (each material's, then each interface's met) and each joint's
    laws: Vec<JointLaw>,
    law_index: Vec<u8>,
    /// 1 for a joint between two materials
    interface: Vec<u8>,
}

impl Joints {
    fn of(
        mesh: &Mesh,
        x0: &[[f64; 2]],
        tri_material: &[u8],
        case: &Case,
        z_int: f64,
    ) -> Result<Joints, ModelError> {
        let nt = mesh.triangles.len();
        let n_materials = case.material_names().len();
        // each material's law, then each pair's as it is first met
        let mut values: Vec<JointValues> = (0..n_materials)
            .map(|i| case.material_at(i).joint_values())
            .collect();
        let mut laws: Vec<JointLaw> = values.iter().map(joint_law_from).collect();
        let mut pair_law: std::collections::BTreeMap<(u8, u8), u8> = Default::default();
        let mut law_index = Vec::new();
        let mut interface = Vec::new();
        let mut topo = Vec::new();
        let mut ranges = Vec::new();
        let mut tri_edge_joint = vec![[NONE; 3]; nt];
        let mut tri_free0 = vec![0u8; nt];
        for t in 0..nt {
            for k in 0..3 {
                let (n, mm) = match mesh.edges[t][k] {
                    EdgeKind::Interior {
                        neighbour,
                        neighbour_edge,
                    } => (neighbour as usize, neighbour_edge as usize),
                    EdgeKind::Flaw { .. } | EdgeKind::Boundary => {
                        tri_free0[t] |= 1 << k;
                        continue;
                    }
                };
                if n <= t {
                    continue;
                }
                let a0 = (3 * t + k) as u32;
                let a1 = (3 * t + (k + 1) % 3) as u32;
                let b0 = (3 * n + (mm + 1) % 3) as u32;
                let b1 = (3 * n + mm) as u32;
                let pa = x0[a0 as usize];
                let pb = x0[a1 as usize];
                let len = ((pb[0] - pa[0]).powi(2) + (pb[1] - pa[1]).powi(2)).sqrt();
                let (ma, mb) = (tri_material[t], tri_material[n]);
                let li = if ma == mb {
                    ma
                } else {
                    let key = (ma.min(mb), ma.max(mb));
                    match pair_law.get(&key) {
                        Some(&i) => i,
                        None => {
                            if laws.len() >= u8::MAX as usize {
                                return Err(bad(
                                    "too many pairs of materials meet (over 255 joint laws)",
                                ));
                            }
                            let v = case.interface_values(key.0 as usize, key.1 as usize);
                            laws.push(joint_law_from(&v));
                            values.push(v);
                            let i = (laws.len() - 1) as u8;
                            pair_law.insert(key, i);
                            i
                        }
                    }
                };
                let v = &values[li as usize];
                let r = JointRanges::new(
                    &laws[li as usize],
                    len,
                    v.fracture_energy_i,
                    v.fracture_energy_ii,
                    z_int,
                )
                .ok_or_else(|| {
                    ModelError(format!(
                        "fracture energies too small for an edge of length {len:e} m: \
                         need G_I > (2/3) f_t o_p and G_II > (2/3) c s_p"
                    ))
                })?;
                let id = topo.len() as u32;
                tri_edge_joint[t][k] = id;
                tri_edge_joint[n][mm] = id;
                topo.push(JointTopo {
                    nodes: [a0, a1, b0, b1],
                    tris: [t as u32, n as u32],
                    edges: [k as u8, mm as u8],
                });
                ranges.push(r);
                law_index.push(li);
                interface.push(u8::from(ma != mb));
            }
        }
        Ok(Joints {
            topo,
            ranges,
            tri_edge_joint,
            tri_free0,
            laws,
            law_index,
            interface,
        })
    }
}

/// The joints' compliance `c` of this mesh and the triangles' compensated E and nu.
///
/// The joints' penalty is a compliance in series with the triangles: under a uniform
/// stress a joint of length l opens by [u] = (l / p) sigma n in both directions, which
/// adds (1 / A) sum l^2 sym(sigma n (x) n) / p of strain, i.e. c sigma / p with
/// c = sum l^2 / (2 A) for joints of every orientation (2 for the structured
/// right-triangle mesh, about 1.73 for equilateral triangles). With k = c E / p, triangles
/// of E_t = E / (1 - k), nu_t = nu / (1 - k) give the material's E and nu to the whole
/// (the plane-stress compliance ((1 + nu) sigma - nu tr(sigma) I) / E plus c sigma / p).
/// In plane strain the same holds of the plane-strain constants E / (1 - nu^2) and
/// nu / (1 - nu), whose plane-stress law is the plane-strain law.
fn compensated_constants(
    case: &Case,
    ranges: &[JointRanges],
    joints: &[JointTopo],
    area0: &[f64],
    tri_material: &[u8],
) -> Result<Vec<[f64; 3]>, ModelError> {
    let n = case.material_names().len();
    // each material's area, and its share of the joints' l^2 (a joint between two
    // materials half to each)
    let mut area = vec![0.0; n];
    for (&a, &i) in area0.iter().zip(tri_material) {
        area[i as usize] += a;
    }
    let mut l2 = vec![0.0; n];
    for (r, jt) in ranges.iter().zip(joints) {
        let (ma, mb) = (
            tri_material[jt.tris[0] as usize] as usize,
            tri_material[jt.tris[1] as usize] as usize,
        );
        if ma == mb {
            l2[ma] += r.length * r.length;
        } else {
            l2[ma] += 0.5 * (r.length * r.length);
            l2[mb] += 0.5 * (r.length * r.length);
        }
    }
    let names = case.material_names();
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        let m = case.material_at(i);
        // plane strain: the plane-stress relations of E / (1 - nu^2) and nu / (1 - nu)
        let (e, nu) = case
            .geometry
            .plane
            .constants(m.youngs_modulus, m.poissons_ratio);
        let joint_compliance = if area[i] > 0.0 {
            l2[i] / (2.0 * area[i])
        } else {
            0.0
        };
        let k = joint_compliance * e / m.joint_penalty;
        if !case.solver.compensate_joint_compliance {
            out.push([e, nu, joint_compliance]);
            continue;
        }
        if k.is_nan() || k >= 1.0 - 2.0 * nu {
            let key = if i == 0 {
                "material".to_string()
            } else {
                format!("materials.{}", names[i])
            };
            return Err(bad(&format!(
                "{key}.joint_penalty = {:e} Pa is too small to compensate the joints' \
                 compliance: c E / p = {k:.3} (c = {joint_compliance:.3} on this mesh) must be \
                 below 1 - 2 nu = {:.3}; raise the penalty or set \
                 solver.compensate_joint_compliance = false",
                m.joint_penalty,
                1.0 - 2.0 * nu
            )));
        }
        out.push([e / (1.0 - k), nu / (1.0 - k), joint_compliance]);
    }
    Ok(out)
}

/// Each triangle's material: `[material]` (0) outside the regions, a region's material
/// inside it; for a mesh read from a file, the material its face records.
fn triangle_materials(case: &Case, mesh: &Mesh) -> Result<Vec<u8>, ModelError> {
    if case.mesh.file.is_some() {
        // a mesh read from a file: its faces carry their material indices
        let n = case.material_names().len();
        return (0..mesh.triangles.len())
            .map(|t| {
                let m = mesh.region_of(t);
                if (m as usize) < n {
                    Ok(m)
                } else {
                    Err(bad("a triangle of a material the case does not have"))
                }
            })
            .collect();
    }
    let regions = &case.geometry.regions;
    let mut of_region = Vec::with_capacity(regions.len() + 1);
    of_region.push(0u8);
    for (i, r) in regions.iter().enumerate() {
        let m = case.material_index(&r.material).ok_or_else(|| {
            ModelError(format!(
                "geometry.regions[{i}].material = {:?} names no material",
                r.material
            ))
        })?;
        if m > u8::MAX as usize {
            return Err(bad("more than 255 materials"));
        }
        of_region.push(m as u8);
    }
    (0..mesh.triangles.len())
        .map(|t| {
            of_region
                .get(mesh.region_of(t) as usize)
                .copied()
                .ok_or_else(|| bad("a triangle of a region the case does not have"))
        })
        .collect()
}

/// The joint law of a material's or an interface's values.
fn joint_law_from(v: &JointValues) -> JointLaw {
    JointLaw {
        ft: v.tensile_strength,
        cohesion: v.cohesion,
        tan_phi: v.friction_angle_deg.to_radians().tan(),
        penalty: v.joint_penalty,
    }
}

/// Each node's two joint force slots (`4 j + local`), `NONE` where it has fewer joints.
fn node_joint_slots(joints: &[JointTopo], n_nodes: usize) -> Result<Vec<[u32; 2]>, ModelError> {
    let mut node_joint_slots = vec![[NONE; 2]; n_nodes];
    for (j, jt) in joints.iter().enumerate() {
        for (local, &node) in jt.nodes.iter().enumerate() {
            let slots = &mut node_joint_slots[node as usize];
            let slot = (4 * j + local) as u32;
            if slots[0] == NONE {
                slots[0] = slot;
            } else if slots[1] == NONE {
                slots[1] = slot;
            } else {
                return Err(bad("a node is on more than two joints (mesh inconsistent)"));
            }
        }
    }
    Ok(node_joint_slots)
}

/// The platen contact nodes: the nodes of free boundary edges (not flaw faces), each with
/// the penalty of its tributary length, and each node's platen slot.
struct Platens {
    nodes: Vec<u32>,
    stiffness: Vec<f64>,
    node_platen: Vec<u32>,
}

impl Platens {
    fn of(case: &Case, mesh: &Mesh, x0: &[[f64; 2]], h: f64) -> Platens {
        let s = &case.solver;
        let p_platen = if s.platen_penalty > 0.0 {
            s.platen_penalty
        } else {
            case.material.contact_penalty
        };
        let nt = mesh.triangles.len();
        let mut trib = vec![0.0; 3 * nt];
        for t in 0..nt {
            for k in 0..3 {
                if let EdgeKind::Boundary = mesh.edges[t][k] {
                    let (a, b) = (3 * t + k, 3 * t + (k + 1) % 3);
                    let len =
                        ((x0[b][0] - x0[a][0]).powi(2) + (x0[b][1] - x0[a][1]).powi(2)).sqrt();
                    trib[a] += 0.5 * len;
                    trib[b] += 0.5 * len;
                }
            }
        }
        let mut nodes = Vec::new();
        let mut stiffness = Vec::new();
        for (n, &l) in trib.iter().enumerate() {
            if l > 0.0 {
                nodes.push(n as u32);
                stiffness.push(p_platen * l / h);
            }
        }
        let mut node_platen = vec![NONE; 3 * nt];
        for (i, &n) in nodes.iter().enumerate() {
            node_platen[n as usize] = i as u32;
        }
        Platens {
            nodes,
            stiffness,
            node_platen,
        }
    }
}

/// The edges of the specimen's outer boundary that a confining pressure loads, as bits per
/// triangle (bit k: the triangle's local edge k): the boundary loop of the largest area
/// (not a hole's, not a slot's), less its edges that lie on the platens' lines `y_top` and
/// `y_bottom` (both ends within 1e-6 h). A crack that opens later is not loaded.
fn pressure_edges(mesh: &Mesh, y_top: f64, y_bottom: f64, h: f64) -> Vec<u8> {
    let nt = mesh.triangles.len();
    let mut next: std::collections::BTreeMap<u32, (u32, usize, usize)> = Default::default();
    for t in 0..nt {
        for k in 0..3 {
            if mesh.edges[t][k] == EdgeKind::Boundary {
                let (a, b) = (mesh.triangles[t][k], mesh.triangles[t][(k + 1) % 3]);
                next.entry(a).or_insert((b, t, k));
            }
        }
    }
    let p = |v: u32| mesh.vertices[v as usize];
    let mut seen = std::collections::BTreeSet::new();
    let mut best: (f64, Vec<(usize, usize)>) = (0.0, Vec::new());
    for &start in next.keys() {
        if seen.contains(&start) {
            continue;
        }
        let (mut at, mut area2, mut edges) = (start, 0.0, Vec::new());
        while seen.insert(at) {
            let Some(&(b, t, k)) = next.get(&at) else {
                break;
            };
            let (pa, pb) = (p(at), p(b));
            area2 += pa[0] * pb[1] - pb[0] * pa[1];
            edges.push((t, k));
            at = b;
        }
        if area2 > best.0 {
            best = (area2, edges);
        }
    }
    let tol = 1e-6 * h;
    let on = |y: f64, line: f64| (y - line).abs() <= tol;
    let mut bits = vec![0u8; nt];
    for (t, k) in best.1 {
        let (ya, yb) = (
            p(mesh.triangles[t][k])[1],
            p(mesh.triangles[t][(k + 1) % 3])[1],
        );
        if (on(ya, y_top) && on(yb, y_top)) || (on(ya, y_bottom) && on(yb, y_bottom)) {
            continue;
        }
        bits[t] |= 1 << k;
    }
    bits
}

/// The lateral gauge: where the loaded outer edges (`pressure_bits`, per triangle, its
/// nodes `3 t + k` at `x0`) cross the line `y = y_mid` at rest, as (node a, node b, s)
/// with the crossing at `(1 - s) x_a + s x_b`. An edge that touches the line only at one
/// end gives that end once (the edge that starts there); a horizontal edge on the line
/// gives its two ends. These material points follow the boundary as it deforms: the
/// specimen's width at mid-height is their span in x ([`gauge_width`]), as a lab's
/// circumferential or lateral extensometer reads it.
fn lateral_gauge(pressure_bits: &[u8], x0: &[[f64; 2]], y_mid: f64) -> Vec<(u32, u32, f64)> {
    let mut points = Vec::new();
    for (t, &bits) in pressure_bits.iter().enumerate() {
        for k in 0..3 {
            if bits & (1 << k) == 0 {
                continue;
            }
            let (a, b) = (3 * t + k, 3 * t + (k + 1) % 3);
            let (ya, yb) = (x0[a][1] - y_mid, x0[b][1] - y_mid);
            let pick = if ya == 0.0 {
                Some(0.0)
            } else if yb == 0.0 {
                // counted as the next edge's start
                None
            } else if (ya < 0.0) != (yb < 0.0) {
                Some(ya / (ya - yb))
            } else {
                None
            };
            if let Some(s) = pick {
                points.push((a as u32, b as u32, s));
            }
        }
    }
    points
}

/// The x span of the gauge points at the node positions `x` [m] (0 without points).
pub fn gauge_width(gauge: &[(u32, u32, f64)], x: &[[f64; 2]]) -> f64 {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for &(a, b, s) in gauge {
        let xa = x[a as usize][0];
        let xb = x[b as usize][0];
        let p = (1.0 - s) * xa + s * xb;
        lo = lo.min(p);
        hi = hi.max(p);
    }
    if hi >= lo {
        hi - lo
    } else {
        0.0
    }
}

/// The stable step by Gershgorin's bound of each node's stiffness rows.
///
/// Each of a node's two triangle edges is either jointed (row sum p) or a free face in
/// contact: two faces pressed together by d carry 6 p_c d / h_t per unit length (both
/// triangles act as contactor, phi = 3 d / h_t), i.e. a row sum of about
/// 6 p_c L / h_t <= 7 p_c for triangles of 28 degrees or better. The viscous rows (the
/// viscous stress eta D has the pattern of lambda = 0, mu = eta / 2) shrink the step of a
/// damped oscillator by sqrt(1 + z^2) - z.
fn gershgorin_step(
    case: &Case,
    triangle_laws: &[TriangleLaw],
    tri_material: &[u8],
    split: &SplitMesh,
    tri_eta: &[f64],
    platens: &Platens,
) -> Result<f64, ModelError> {
    let m = &case.material;
    let nt = split.area0.len();
    let (mass, dm_inv, area0) = (&split.mass, &split.dm_inv, &split.area0);
    // each material's joints (an interface's penalty is the smaller of its two) or its
    // faces in contact
    let stiff_extra: Vec<f64> = (0..triangle_laws.len())
        .map(|i| {
            2.0 * case
                .material_at(i)
                .joint_penalty
                .max(CONTACT_ROW_FACTOR * m.contact_penalty)
        })
        .collect();
    let mut kmax = vec![0.0; 3 * nt];
    let mut cmax = vec![0.0; 3 * nt];
    for t in 0..nt {
        let mi = tri_material[t] as usize;
        let stiff_extra = stiff_extra[mi];
        let rows = stiffness_row_bounds(&triangle_laws[mi], &dm_inv[t], area0[t]);
        let visc_law = TriangleLaw {
            mu: 0.5 * tri_eta[t],
            lambda: 0.0,
            eta: 0.0,
        };
        let crows = stiffness_row_bounds(&visc_law, &dm_inv[t], area0[t]);
        for k in 0..3 {
            kmax[3 * t + k] = rows[k] + stiff_extra;
            cmax[3 * t + k] = crows[k];
        }
    }
    for (i, &n) in platens.nodes.iter().enumerate() {
        kmax[n as usize] += platens.stiffness[i];
    }
    let mut dt_node = f64::INFINITY;
    for n in 0..3 * nt {
        let omega = (kmax[n] / mass[n]).sqrt();
        let gamma = (cmax[n] + 2.0 * model_mass_damping(m.mass_damping) * mass[n]) / mass[n];
        let z = 0.5 * gamma / omega;
        dt_node = dt_node.min(2.0 / omega * ((1.0 + z * z).sqrt() - z));
    }
    if !(dt_node.is_finite() && dt_node > 0.0) {
        return Err(bad("could not compute a finite stable time step"));
    }
    Ok(dt_node)
}

/// The reference heights of the top and bottom platens: the rectangle's top and bottom,
/// the disc's flats, a polygon's highest and lowest points.
fn platen_lines(case: &Case) -> (f64, f64) {
    case.geometry.platen_lines()
}

/// Mass damping alpha [s-1] as a damping rate: the force -alpha m v adds alpha / 2 to the
/// damping ratio times omega, i.e. gamma = alpha.
fn model_mass_damping(alpha: f64) -> f64 {
    0.5 * alpha
}

/// The model's arrays that [`step_operator`] reads.
pub(crate) struct StepOperatorInput<'a> {
    tri_material: &'a [u8],
    joint_laws: &'a [JointLaw],
    joint_law_index: &'a [u8],
    x0: &'a [[f64; 2]],
    mass: &'a [f64],
    dm_inv: &'a [[f64; 4]],
    area0: &'a [f64],
    tri_eta: &'a [f64],
    joints: &'a [JointTopo],
    ranges: &'a [JointRanges],
    tri_free0: &'a [u8],
    platen_nodes: &'a [u32],
    platen_stiffness: &'a [f64],
}

/// The stiffness and damping of every state the step can meet (see `stability`): each
/// jointed edge as the stiffer of the intact joint (`p`) and its two faces in contact
/// (`6 p_c L / h_t`), each free face in contact with a face like it, the platens.
pub(crate) fn step_operator<'a>(
    case: &Case,
    triangle_laws: &[TriangleLaw],
    contact_law: &ContactLaw,
    d: &StepOperatorInput<'a>,
) -> StepOperator<'a> {
    let m = &case.material;
    let contact_edge = |len: f64, area: f64| {
        let h_t = 2.0 * area / len;
        (6.0 * m.contact_penalty * len / h_t).max(contact_law.tangential_stiffness * len)
    };
    let mut edges = Vec::with_capacity(d.joints.len() + d.tri_free0.len());
    for ((jt, r), &li) in d.joints.iter().zip(d.ranges).zip(d.joint_law_index) {
        let area = d.area0[jt.tris[0] as usize].min(d.area0[jt.tris[1] as usize]);
        let penalty = d.joint_laws[li as usize].penalty;
        edges.push(EdgeSpring {
            a: [jt.nodes[0], jt.nodes[1]],
            b: [jt.nodes[2], jt.nodes[3]],
            k: penalty.max(contact_edge(r.length, area)),
        });
    }
    for (t, &bits) in d.tri_free0.iter().enumerate() {
        for k in 0..3 {
            if bits & (1 << k) != 0 {
                let (a, b) = (3 * t + k, 3 * t + (k + 1) % 3);
                let len =
                    ((d.x0[b][0] - d.x0[a][0]).powi(2) + (d.x0[b][1] - d.x0[a][1]).powi(2)).sqrt();
                edges.push(EdgeSpring {
                    a: [a as u32, b as u32],
                    b: [NONE, NONE],
                    k: 2.0 * contact_edge(len, d.area0[t]),
                });
            }
        }
    }
    let nodes = d
        .platen_nodes
        .iter()
        .zip(d.platen_stiffness)
        .map(|(&node, &k)| NodeSpring { node, k })
        .collect();
    StepOperator {
        mass: d.mass,
        laws: triangle_laws.to_vec(),
        tri_law: d.tri_material,
        dm_inv: d.dm_inv,
        area0: d.area0,
        tri_eta: d.tri_eta,
        edges,
        nodes,
        mass_damping: m.mass_damping,
    }
}

#[cfg(test)]
mod tests;
