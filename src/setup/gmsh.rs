//! Meshes from Gmsh: a case's `mesh.file`, an MSH 4.1 file (ASCII or binary, read with the
//! `mshio` crate), is the specimen in place of `[geometry]`.
//!
//! * **Triangles**: linear 3-node triangles (Gmsh type 2) only; any other element of
//!   dimension 2 or 3 (quadrangles, second-order triangles, tetrahedra) is refused by name.
//!   Points and 2-node lines are read for the flaws and otherwise left alone. Nodes lie in
//!   the x-y plane (z = 0).
//! * **Materials**: each surface takes the material its physical name names (`"default"`
//!   or a `[materials.NAME]`); a surface without a physical name takes `[material]`. A
//!   physical name that names no material is refused.
//! * **Flaws**: the 2-node lines of a physical curve whose name starts with `flaw` are
//!   closed flaws (aperture 0: a frictional crack with no joints across it), each connected
//!   chain one flaw. Their lines must be interior edges of the triangles (in Gmsh: the
//!   curve embedded in the surface, `Curve{...} In Surface{...}`).
//! * **Checks**: a degenerate triangle (no area) and an inverted one (its nodes turn the
//!   other way from the rest of its surface: a folded mesh) are refused by element tag. A
//!   surface whose triangles all turn clockwise (a clockwise curve loop) is turned round. An
//!   edge of more than two triangles, a boundary that touches itself and a mesh in several
//!   pieces are refused.
//! * **Geometry**: the boundary's outer loop is the outline (the platens bear on its
//!   highest and lowest points), its inner loops are holes, the flaw chains are paths:
//!   [`Shape::Mesh`]'s geometry, so that everything downstream (the platens, the analysis'
//!   coalescence features) reads it as for a built-in mesh. The element size is the mesh's
//!   mean edge.
//!
//! [`complete`] reads the file of a loaded case and fills in its geometry, element size and
//! [`ImportedMesh`] record; [`read`] gives the mesh itself (the solver calls it, and
//! refuses a file whose hash is not the record's).

use crate::setup::case::{Case, Flaw, Geometry, Hole, ImportedMesh, Shape};
use crate::setup::mesh::{self, EdgeKind, Mesh};
use crate::setup::plane::{self, cross, sub, P};
use mshio::ElementType;
use std::collections::{BTreeMap, HashMap, HashSet};
use std::path::{Path, PathBuf};

/// Why a mesh file was refused: the file and the reason in words.
#[derive(Debug, thiserror::Error)]
#[error("mesh.file {path}: {reason}")]
pub struct GmshError {
    pub path: String,
    pub reason: String,
}

/// A mesh read from a file.
#[derive(Debug, Clone)]
pub struct Imported {
    /// the mesh; its `face_region` holds each triangle's material index
    /// ([`Case::material_names`]'s order)
    pub mesh: Mesh,
    /// the mesh's geometry ([`Shape::Mesh`]: outline, holes, flaws)
    pub geometry: Geometry,
    /// what the case records of the file
    pub info: ImportedMesh,
    /// the surfaces with their materials, by entity tag
    pub surfaces: Vec<Surface>,
    /// surfaces whose triangles were all clockwise, turned round
    pub turned: usize,
}

/// One surface of the file.
#[derive(Debug, Clone, PartialEq)]
pub struct Surface {
    /// the entity's tag
    pub tag: i32,
    /// its physical name, if it has one
    pub name: Option<String>,
    /// the material it takes
    pub material: String,
    pub triangles: usize,
}

/// 64-bit FNV-1a.
pub fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}

/// Find `mesh.file` relative to the case file `case_file` (its folder) and note the path
/// in the case (`mesh.file_path`). A case without `mesh.file` is left as it is.
pub fn locate(case: &mut Case, case_file: &Path) {
    if let Some(file) = &case.mesh.file {
        let dir = case_file.parent().unwrap_or(Path::new(""));
        case.mesh.file_path = Some(dir.join(file));
    }
}

/// Read a loaded case's `mesh.file` (found next to `case_file`) and complete the case:
/// the mesh's geometry, its element size and the [`ImportedMesh`] record, then the checks
/// that need the element size (the fracture energies). A case already completed (a
/// resume: its record from the run) is checked against the file as it is now. A case
/// without `mesh.file` is left as it is.
pub fn complete(case: &mut Case, case_file: &Path) -> Result<(), GmshError> {
    if case.mesh.file.is_none() {
        return Ok(());
    }
    locate(case, case_file);
    let imported = read(case)?;
    let path = shown(case);
    let err = |reason: String| GmshError {
        path: path.clone(),
        reason,
    };
    match &case.mesh.imported {
        Some(before) => {
            if *before != imported.info || case.geometry != imported.geometry {
                return Err(err(format!(
                    "is not the mesh the case was run with (FNV-1a {} then, {} now): the \
                     file changed",
                    before.fnv1a, imported.info.fnv1a
                )));
            }
        }
        None => {
            case.geometry = imported.geometry;
            case.mesh.element_size = imported.info.element_size;
            case.mesh.imported = Some(imported.info);
            case.validate().map_err(|e| {
                err(format!(
                    "at its element size {:e} m: {} {}",
                    case.mesh.element_size, e.key, e.reason
                ))
            })?;
        }
    }
    Ok(())
}

/// The path of a case's mesh file as messages show it.
fn shown(case: &Case) -> String {
    match (&case.mesh.file_path, &case.mesh.file) {
        (Some(p), _) => p.display().to_string(),
        (None, Some(f)) => f.clone(),
        (None, None) => "(none)".into(),
    }
}

/// Read a case's mesh file (found by [`locate`]) with the case's materials.
pub fn read(case: &Case) -> Result<Imported, GmshError> {
    let path: PathBuf = match (&case.mesh.file_path, &case.mesh.file) {
        (Some(p), _) => p.clone(),
        (None, Some(f)) => PathBuf::from(f),
        (None, None) => {
            return Err(GmshError {
                path: "(none)".into(),
                reason: "the case has no mesh.file".into(),
            })
        }
    };
    let names = case.material_names();
    let mut imported = read_file(&path, &names)?;
    // the one geometry key a mesh file leaves to the case
    imported.geometry.plane = case.geometry.plane;
    Ok(imported)
}

/// Read the MSH 4.1 file `path`; `materials` are the case's material names in index order
/// (`"default"` first).
pub fn read_file(path: &Path, materials: &[&str]) -> Result<Imported, GmshError> {
    let err = |reason: String| GmshError {
        path: path.display().to_string(),
        reason,
    };
    let bytes = std::fs::read(path).map_err(|e| err(format!("cannot read it: {e}")))?;
    check_version(&bytes).map_err(err)?;
    let names = physical_names(&bytes).map_err(err)?;
    // mshio's parser may panic on malformed input: none crosses this function
    let parsed = std::panic::catch_unwind(|| {
        mshio::parse_msh_bytes(&bytes).map_err(|e| {
            let text = e.to_string();
            let first: String = text.lines().take(3).collect::<Vec<_>>().join("; ");
            first.chars().take(300).collect::<String>()
        })
    })
    .map_err(|_| err("is not a readable MSH 4.1 file (its parser gave up)".into()))?
    .map_err(|e| err(format!("is not a readable MSH 4.1 file: {e}")))?;
    let raw = RawMesh::of(&parsed, &names, materials).map_err(err)?;
    let fnv = format!("{:016x}", fnv1a(&bytes));
    raw.into_imported(fnv).map_err(err)
}

/// Refuse a file that is not MSH 4.1, naming its version.
fn check_version(bytes: &[u8]) -> Result<(), String> {
    let head = String::from_utf8_lossy(&bytes[..bytes.len().min(200)]).to_string();
    let mut words = head.split_whitespace();
    if words.next() != Some("$MeshFormat") {
        return Err("is not a Gmsh MSH file (it does not start with $MeshFormat)".into());
    }
    match words.next() {
        Some("4.1") => Ok(()),
        Some(v) => Err(format!(
            "is MSH version {v}: fdem reads MSH 4.1 (ASCII or binary); save it from Gmsh \
             with Mesh.MshFileVersion = 4.1 (or gmsh -format msh41)"
        )),
        None => Err("has no MSH version after $MeshFormat".into()),
    }
}

/// The `$PhysicalNames` section (always text): (dimension, tag) to name.
fn physical_names(bytes: &[u8]) -> Result<HashMap<(i32, i32), String>, String> {
    let mut out = HashMap::new();
    let Some(start) = find(bytes, b"$PhysicalNames") else {
        return Ok(out);
    };
    let rest = &bytes[start..];
    let end = find(rest, b"$EndPhysicalNames")
        .ok_or("has a $PhysicalNames section without its $EndPhysicalNames")?;
    let text = String::from_utf8_lossy(&rest[..end]).to_string();
    let mut lines = text.lines().skip(1).filter(|l| !l.trim().is_empty());
    let count: usize = lines
        .next()
        .and_then(|l| l.trim().parse().ok())
        .ok_or("has a $PhysicalNames section without its count")?;
    for line in lines.take(count) {
        let bad = || format!("has a physical name line it cannot read: {line:?}");
        let mut parts = line.trim().splitn(3, char::is_whitespace);
        let dim: i32 = parts.next().and_then(|s| s.parse().ok()).ok_or_else(bad)?;
        let tag: i32 = parts.next().and_then(|s| s.parse().ok()).ok_or_else(bad)?;
        let name = parts.next().ok_or_else(bad)?.trim().trim_matches('"');
        out.insert((dim, tag), name.to_string());
    }
    Ok(out)
}

fn find(hay: &[u8], needle: &[u8]) -> Option<usize> {
    hay.windows(needle.len()).position(|w| w == needle)
}

/// What an element type is, in words, and what to do in Gmsh.
fn refused_type(t: ElementType) -> String {
    let (what, how) = match t {
        ElementType::Qua4 | ElementType::Qua8 | ElementType::Qua9 => (
            "quadrangles",
            "mesh with triangles only (no Recombine, Mesh.RecombineAll = 0)",
        ),
        ElementType::Tri6
        | ElementType::Tri9
        | ElementType::Tri10
        | ElementType::Tri12
        | ElementType::Tri15
        | ElementType::Tri15i
        | ElementType::Tri21 => (
            "second- or higher-order triangles",
            "mesh with linear elements (Mesh.ElementOrder = 1)",
        ),
        ElementType::Lin3 | ElementType::Lin4 | ElementType::Lin5 | ElementType::Lin6 => (
            "higher-order lines",
            "mesh with linear elements (Mesh.ElementOrder = 1)",
        ),
        _ => (
            "volume (3-D) or other elements",
            "mesh in 2-D (gmsh -2) with linear triangles",
        ),
    };
    format!(
        "has {what} (Gmsh element type {t:?} = {}): fdem takes linear 3-node triangles \
         (type 2) only; {how}",
        t as i32
    )
}

/// The file's triangles, nodes and flaw lines before renumbering.
struct RawMesh {
    pos: Vec<P>,
    /// each triangle's nodes (counter-clockwise once oriented) and material index
    tris: Vec<[usize; 3]>,
    material: Vec<u8>,
    surfaces: Vec<Surface>,
    turned: usize,
    /// the flaws: each chain's nodes in order
    flaws: Vec<Vec<usize>>,
    /// each flaw segment (nodes, element tag, the physical name)
    flaw_lines: Vec<(usize, usize, u64, String)>,
}

type Msh = mshio::MshFile<u64, i32, f64>;

impl RawMesh {
    fn of(
        msh: &Msh,
        names: &HashMap<(i32, i32), String>,
        materials: &[&str],
    ) -> Result<RawMesh, String> {
        let (node_index, pos) = nodes(msh)?;
        let entities = msh.data.entities.as_ref();
        // each surface's material, each curve's flaw name
        let mut surface_material: HashMap<i32, (Option<String>, usize)> = HashMap::new();
        let mut flaw_curve: HashMap<i32, String> = HashMap::new();
        if let Some(e) = entities {
            for s in &e.surfaces {
                let named: Vec<&String> = s
                    .physical_tags
                    .iter()
                    .filter_map(|&t| names.get(&(2, t.abs())))
                    .collect();
                let (name, m) = match named.as_slice() {
                    [] => (None, 0),
                    [n] => {
                        let m = materials.iter().position(|m| m == n).ok_or_else(|| {
                            format!(
                                "physical surface {n:?} (of surface {}) names no material of \
                                 the case (it has {}): add [materials.{n}] or rename the \
                                 physical surface",
                                s.tag,
                                materials.join(", ")
                            )
                        })?;
                        (Some((*n).clone()), m)
                    }
                    more => {
                        return Err(format!(
                            "surface {} is in more than one named physical surface ({}): \
                             one material per surface",
                            s.tag,
                            more.iter()
                                .map(|n| format!("{n:?}"))
                                .collect::<Vec<_>>()
                                .join(", ")
                        ))
                    }
                };
                if m > u8::MAX as usize {
                    return Err("more than 255 materials".into());
                }
                surface_material.insert(s.tag, (name, m));
            }
            for c in &e.curves {
                let flaw = c
                    .physical_tags
                    .iter()
                    .filter_map(|&t| names.get(&(1, t.abs())))
                    .find(|n| n.to_ascii_lowercase().starts_with("flaw"));
                if let Some(n) = flaw {
                    flaw_curve.insert(c.tag, n.clone());
                }
            }
        }
        let mut tris = Vec::new();
        let mut material = Vec::new();
        let mut tags = Vec::new();
        let mut tri_surface = Vec::new();
        let mut flaw_lines = Vec::new();
        let Some(elements) = msh.data.elements.as_ref() else {
            return Err("has no $Elements section".into());
        };
        let node = |tag: u64, elem: u64| -> Result<usize, String> {
            node_index(tag)
                .ok_or_else(|| format!("element {elem} names node {tag}, which it lacks"))
        };
        for block in &elements.element_blocks {
            match block.element_type {
                ElementType::Tri3 => {
                    let m = surface_material
                        .get(&block.entity_tag)
                        .map_or(0, |(_, m)| *m);
                    for el in &block.elements {
                        let [a, b, c] = el.nodes[..] else {
                            return Err(format!("triangle {} has not 3 nodes", el.element_tag));
                        };
                        tris.push([
                            node(a, el.element_tag)?,
                            node(b, el.element_tag)?,
                            node(c, el.element_tag)?,
                        ]);
                        material.push(m as u8);
                        tags.push(el.element_tag);
                        tri_surface.push(block.entity_tag);
                    }
                }
                ElementType::Lin2 => {
                    let Some(name) = flaw_curve.get(&block.entity_tag) else {
                        continue;
                    };
                    for el in &block.elements {
                        let [a, b] = el.nodes[..] else {
                            return Err(format!("line {} has not 2 nodes", el.element_tag));
                        };
                        let (a, b) = (node(a, el.element_tag)?, node(b, el.element_tag)?);
                        flaw_lines.push((a, b, el.element_tag, name.clone()));
                    }
                }
                ElementType::Pnt => {}
                other => {
                    return Err(format!(
                        "{} ({} in entity {} of dimension {})",
                        refused_type(other),
                        block.elements.len(),
                        block.entity_tag,
                        block.entity_dim
                    ))
                }
            }
        }
        if tris.is_empty() {
            return Err(
                "has no triangles (with physical groups, Gmsh saves only their \
                        elements: add a Physical Surface, or set Mesh.SaveAll = 1)"
                    .into(),
            );
        }
        let turned = orient(&pos, &mut tris, &tags, &tri_surface)?;
        let mut count: BTreeMap<i32, usize> = BTreeMap::new();
        for &s in &tri_surface {
            *count.entry(s).or_default() += 1;
        }
        let surfaces = count
            .into_iter()
            .map(|(tag, triangles)| {
                let (name, m) = surface_material.get(&tag).cloned().unwrap_or((None, 0));
                Surface {
                    tag,
                    name,
                    material: materials.get(m).copied().unwrap_or("default").to_string(),
                    triangles,
                }
            })
            .collect();
        let flaws = flaw_chains(&flaw_lines, &pos)?;
        Ok(RawMesh {
            pos,
            tris,
            material,
            surfaces,
            turned,
            flaws,
            flaw_lines,
        })
    }

    /// Renumber, classify the edges, find the boundary loops: the mesh and its geometry.
    fn into_imported(self, fnv1a: String) -> Result<Imported, String> {
        let r = mesh::renumbered(&self.pos, &self.tris);
        let (vertices, triangles) = (r.vertices, r.triangles);
        let new = |v: usize| r.new_index.get(v).copied().filter(|&n| n != u32::MAX);
        let mut flaw_of: HashMap<(u32, u32), u32> = HashMap::new();
        for (f, chain) in self.flaws.iter().enumerate() {
            for w in chain.windows(2) {
                if let (Some(a), Some(b)) = (new(w[0]), new(w[1])) {
                    flaw_of.insert((a.min(b), a.max(b)), f as u32);
                }
            }
        }
        let (edges, counts) = mesh::classified_edges(&vertices, &triangles, |a, b, _, _| {
            flaw_of.get(&(a.min(b), a.max(b))).copied()
        })
        .map_err(|e| {
            format!("{e}: surfaces that share a curve must share its nodes and elements")
        })?;
        // every flaw line an interior edge
        let mut on_flaw: HashSet<(u32, u32)> = HashSet::new();
        for (t, tri) in triangles.iter().enumerate() {
            for k in 0..3 {
                if let EdgeKind::Flaw { .. } = edges[t][k] {
                    let (a, b) = (tri[k], tri[(k + 1) % 3]);
                    on_flaw.insert((a.min(b), a.max(b)));
                }
            }
        }
        for (a, b, tag, name) in &self.flaw_lines {
            let key = new(*a).zip(new(*b)).map(|(a, b)| (a.min(b), a.max(b)));
            if !key.is_some_and(|k| on_flaw.contains(&k)) {
                return Err(format!(
                    "physical curve {name:?}: its line {tag} is not an interior edge of the \
                     triangles (embed the curve in the surface, Curve{{...}} In \
                     Surface{{...}}; a curve on the outline, or one whose nodes the Crack \
                     plugin doubled, is not a closed flaw)"
                ));
            }
        }
        let face_region: Vec<u8> = r.order.iter().map(|&i| self.material[i]).collect();
        let loops = boundary_loops(&vertices, &triangles, &edges)?;
        let stats = counts.stats(&vertices, &triangles);
        let element_size = stats.mean_edge;
        let mut loops = loops.into_iter();
        let outline = loops.next().unwrap_or_default();
        let holes: Vec<Hole> = loops
            .map(|mut l| {
                l.reverse();
                Hole {
                    polygon: Some(l),
                    circle: None,
                }
            })
            .collect();
        let flaws = self
            .flaws
            .iter()
            .map(|chain| Flaw::along(chain.iter().map(|&v| self.pos[v]).collect(), 0.0))
            .collect();
        let geometry = Geometry {
            outline_vertices: Some(outline),
            holes,
            flaws,
            ..Geometry::of_mesh_file()
        };
        debug_assert_eq!(geometry.shape, Shape::Mesh);
        let info = ImportedMesh {
            fnv1a,
            element_size,
            triangles: triangles.len(),
            vertices: vertices.len(),
        };
        Ok(Imported {
            mesh: Mesh {
                vertices,
                triangles,
                edges,
                stats,
                face_region,
                face_grain: Vec::new(),
            },
            geometry,
            info,
            surfaces: self.surfaces,
            turned: self.turned,
        })
    }
}

/// The nodes: a map from a node tag to its index, and the points. Refuses a node off the
/// x-y plane.
type NodeIndex = Box<dyn Fn(u64) -> Option<usize>>;

fn nodes(msh: &Msh) -> Result<(NodeIndex, Vec<P>), String> {
    let nodes = msh.data.nodes.as_ref().ok_or("has no $Nodes section")?;
    let mut pos = Vec::new();
    let mut sparse: HashMap<u64, usize> = HashMap::new();
    let dense = nodes.node_blocks.iter().all(|b| b.node_tags.is_none());
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    let mut zmax = 0.0f64;
    for block in &nodes.node_blocks {
        let offset = pos.len();
        if let Some(tags) = &block.node_tags {
            for (&tag, &i) in tags {
                sparse.insert(tag, offset + i);
            }
        }
        for n in &block.nodes {
            if !(n.x.is_finite() && n.y.is_finite() && n.z.is_finite()) {
                return Err(format!(
                    "has a node at ({}, {}, {}): not a finite point",
                    n.x, n.y, n.z
                ));
            }
            lo = [lo[0].min(n.x), lo[1].min(n.y)];
            hi = [hi[0].max(n.x), hi[1].max(n.y)];
            zmax = zmax.max(n.z.abs());
            pos.push([n.x, n.y]);
        }
    }
    let span = (hi[0] - lo[0]).max(hi[1] - lo[1]);
    if zmax > 1e-9 * span.max(f64::MIN_POSITIVE) {
        return Err(format!(
            "has nodes off the x-y plane (|z| up to {zmax:e} m): fdem takes a plane mesh at z = 0"
        ));
    }
    let n = pos.len();
    let index: NodeIndex = if dense {
        let min = nodes.min_node_tag;
        Box::new(move |tag| {
            tag.checked_sub(min)
                .and_then(|i| usize::try_from(i).ok())
                .filter(|&i| i < n)
        })
    } else {
        Box::new(move |tag| sparse.get(&tag).copied())
    };
    Ok((index, pos))
}

/// Orient the triangles counter-clockwise: refuse a degenerate triangle, and one that
/// turns the other way from the rest of its surface; turn a surface that is all clockwise.
/// Returns the number of surfaces turned.
fn orient(
    pos: &[P],
    tris: &mut [[usize; 3]],
    tags: &[u64],
    surface: &[i32],
) -> Result<usize, String> {
    let mut sign: BTreeMap<i32, (usize, usize, u64, u64)> = BTreeMap::new();
    let mut area2 = Vec::with_capacity(tris.len());
    for (i, t) in tris.iter().enumerate() {
        let [a, b, c] = t.map(|v| pos[v]);
        let a2 = cross(sub(b, a), sub(c, a));
        let longest = [sub(b, a), sub(c, b), sub(a, c)]
            .iter()
            .map(|d| d[0] * d[0] + d[1] * d[1])
            .fold(0.0, f64::max);
        if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] || a2.abs() <= 1e-10 * longest {
            return Err(format!(
                "triangle {} is degenerate (area {:e} m2 for a longest side of {:e} m): \
                 remesh it",
                tags[i],
                0.5 * a2.abs(),
                longest.sqrt()
            ));
        }
        let e = sign.entry(surface[i]).or_insert((0, 0, 0, 0));
        if a2 > 0.0 {
            e.0 += 1;
            e.2 = tags[i];
        } else {
            e.1 += 1;
            e.3 = tags[i];
        }
        area2.push(a2);
    }
    for (&s, &(ccw, cw, ccw_tag, cw_tag)) in &sign {
        if ccw > 0 && cw > 0 {
            let (tag, n, m) = if cw <= ccw {
                (cw_tag, "clockwise", "counter-clockwise")
            } else {
                (ccw_tag, "counter-clockwise", "clockwise")
            };
            return Err(format!(
                "triangle {tag} of surface {s} is inverted: its nodes turn {n} while {} \
                 other triangles of the surface turn {m} (a folded or tangled mesh)",
                ccw.max(cw)
            ));
        }
    }
    let turned: HashSet<i32> = sign
        .iter()
        .filter(|(_, &(ccw, _, _, _))| ccw == 0)
        .map(|(&s, _)| s)
        .collect();
    for (i, t) in tris.iter_mut().enumerate() {
        if area2[i] < 0.0 {
            t.swap(1, 2);
        }
    }
    Ok(turned.len())
}

/// The flaw lines as chains of nodes, in the order of their names and then of their first
/// element tags; refuses a flaw that branches or closes on itself.
fn flaw_chains(
    lines: &[(usize, usize, u64, String)],
    pos: &[P],
) -> Result<Vec<Vec<usize>>, String> {
    let mut by_name: BTreeMap<&str, Vec<(usize, usize, u64)>> = BTreeMap::new();
    for (a, b, tag, name) in lines {
        by_name.entry(name).or_default().push((*a, *b, *tag));
    }
    let mut owner: HashMap<usize, &str> = HashMap::new();
    let mut out = Vec::new();
    for (name, segs) in by_name {
        let mut adj: BTreeMap<usize, Vec<(usize, u64)>> = BTreeMap::new();
        for &(a, b, tag) in &segs {
            adj.entry(a).or_default().push((b, tag));
            adj.entry(b).or_default().push((a, tag));
        }
        for (&v, next) in &adj {
            if next.len() > 2 {
                let p = pos[v];
                return Err(format!(
                    "physical curve {name:?} branches at ({:.6}, {:.6}): a flaw is an open \
                     polyline, give each branch its own physical curve flaw*",
                    p[0], p[1]
                ));
            }
            if let Some(other) = owner.insert(v, name) {
                if other != name {
                    let p = pos[v];
                    return Err(format!(
                        "physical curves {other:?} and {name:?} meet at ({:.6}, {:.6}): \
                         flaws that touch are not supported",
                        p[0], p[1]
                    ));
                }
            }
        }
        let mut used: HashSet<u64> = HashSet::new();
        let mut chains: Vec<(u64, Vec<usize>)> = Vec::new();
        for (&start, next) in &adj {
            if next.len() != 1 || next.iter().any(|(_, t)| used.contains(t)) {
                continue;
            }
            let mut chain = vec![start];
            let (mut at, mut first) = (start, u64::MAX);
            while let Some(&(to, tag)) = adj[&at].iter().find(|(_, t)| !used.contains(t)) {
                used.insert(tag);
                first = first.min(tag);
                chain.push(to);
                at = to;
            }
            chains.push((first, chain));
        }
        if used.len() < segs.len() {
            return Err(format!(
                "physical curve {name:?} closes on itself: a flaw is an open polyline"
            ));
        }
        chains.sort();
        out.extend(chains.into_iter().map(|(_, c)| c));
    }
    Ok(out)
}

/// The boundary's loops as points, the outer one first (counter-clockwise), then the
/// holes (clockwise); collinear points dropped. Refuses a boundary that touches itself
/// and a mesh in several pieces.
fn boundary_loops(
    vertices: &[P],
    triangles: &[[u32; 3]],
    edges: &[[EdgeKind; 3]],
) -> Result<Vec<Vec<P>>, String> {
    let mut next: HashMap<u32, u32> = HashMap::new();
    for (t, tri) in triangles.iter().enumerate() {
        for k in 0..3 {
            if edges[t][k] == EdgeKind::Boundary {
                let (a, b) = (tri[k], tri[(k + 1) % 3]);
                if next.insert(a, b).is_some() {
                    let p = vertices[a as usize];
                    return Err(format!(
                        "the boundary touches itself at ({:.6}, {:.6}): two parts of the \
                         mesh meet at one node only",
                        p[0], p[1]
                    ));
                }
            }
        }
    }
    let mut starts: Vec<u32> = next.keys().copied().collect();
    starts.sort_unstable();
    let mut seen: HashSet<u32> = HashSet::new();
    let mut loops: Vec<(f64, Vec<P>)> = Vec::new();
    for s in starts {
        if seen.contains(&s) {
            continue;
        }
        let mut pts = Vec::new();
        let mut at = s;
        loop {
            if !seen.insert(at) {
                break;
            }
            pts.push(vertices[at as usize]);
            match next.get(&at) {
                Some(&n) => at = n,
                None => return Err("the boundary has an open end (mesh inconsistent)".into()),
            }
        }
        if at != s {
            return Err("the boundary does not close (mesh inconsistent)".into());
        }
        let area = plane::signed_area(&pts);
        loops.push((area, simplified(&pts)));
    }
    loops.sort_by(|a, b| b.0.abs().total_cmp(&a.0.abs()));
    let pieces = loops.iter().filter(|(a, _)| *a > 0.0).count();
    if pieces != 1 || loops.first().is_none_or(|(a, _)| *a <= 0.0) {
        return Err(format!(
            "its triangles form {pieces} separate pieces: fdem takes one specimen (surfaces \
             that share a curve must share its nodes: in Gmsh, Coherence or \
             BooleanFragments)"
        ));
    }
    Ok(loops.into_iter().map(|(_, l)| l).collect())
}

/// A closed loop without its points where it goes straight on.
fn simplified(pts: &[P]) -> Vec<P> {
    let n = pts.len();
    if n < 4 {
        return pts.to_vec();
    }
    let keep: Vec<P> = (0..n)
        .filter(|&i| {
            let (a, b, c) = (pts[(i + n - 1) % n], pts[i], pts[(i + 1) % n]);
            let (u, w) = (sub(b, a), sub(c, b));
            let scale = plane::norm(u) * plane::norm(w);
            cross(u, w).abs() > 1e-9 * scale || plane::dot(u, w) < 0.0
        })
        .map(|i| pts[i])
        .collect();
    if keep.len() < 3 {
        pts.to_vec()
    } else {
        keep
    }
}
