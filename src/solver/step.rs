//! One explicit step as a flat, ordered list of stages over explicit data:
//!
//! 1. `joints`: cohesive tractions, irreversible damage and breakage per joint, into
//!    per-joint force slots; the energy each joint's damage released;
//! 2. `contact_detection`: the grid broad phase over free-edge triangles, only when the
//!    travel bound since the last full detection exceeds half the buffer (all pairs anew)
//!    or a joint broke (the pairs of the broken joints' triangles added);
//! 3. `contact_forces`: Munjiza potential contact with Coulomb friction per candidate pair,
//!    into per-pair force slots;
//! 4. `platens`: rigid platen penalty and Coulomb friction on boundary nodes, into
//!    per-platen-node slots; the axial force and the external work;
//! 5. `triangles_integrate`: per triangle, the finite-strain CST stress and nodal forces
//!    from its own three nodes (which no other triangle touches), the gather of the joint,
//!    contact and platen slots of those nodes through fixed index lists, mass damping,
//!    central difference (v += dt f / m, x += dt v), work of joint and contact forces,
//!    non-finite check;
//! 6. `fracture`: broken joints become free faces, break events, contact rebuild flag.
//!
//! Parallel loops run over fixed chunks and reduce per-chunk partials in order, so the
//! result is the same bits for any thread count.

use crate::kernels::contact::{
    boxes_overlap, contact_side, triangle_box, Barycentric, ContactLaw, Grid,
};
use crate::kernels::joint::{
    damage_class, damage_type, joint_energy, joint_forces, joint_forces_elastic_x4, DamageClass,
    LANES,
};
use crate::kernels::triangle::{edge_pressure_force, triangle_forces, TriangleLaw};
use crate::setup::model::{Model, NONE};
use crate::solver::records::{BreakEvent, SolverError};
use crate::solver::state::{State, BROKEN, INTACT, JUST_BROKEN};
use rayon::prelude::*;
use std::time::Instant;

/// Elements per parallel chunk.
pub const CHUNK: usize = 256;

/// Stage names, in order.
pub const STAGES: [&str; NSTAGES] = [
    "joints",
    "contact_detection",
    "contact_forces",
    "platens",
    "triangles_integrate",
    "fracture",
];

/// Number of stages.
pub const NSTAGES: usize = 6;

/// Scratch buffers, rebuilt from the state when needed; never saved.
pub struct Workspace {
    /// node forces from the triangles [N m-1]
    pub f: Vec<[f64; 2]>,
    /// platen forces per platen node [N m-1]
    pub pf: Vec<[f64; 2]>,
    /// joint force slots: a0, a1, b0, b1
    pub jf: Vec<[[f64; 2]; 4]>,
    /// contact force slots per pair: the 3 nodes of i then the 3 nodes of j
    pub cf: Vec<[[f64; 2]; 6]>,
    /// CSR from triangle to its contact slots (pair * 2 + side)
    pub tri_contact_start: Vec<u32>,
    pub tri_contact_slots: Vec<u32>,
    grid: Grid,
    boxes: Vec<[f64; 4]>,
    ids: Vec<u32>,
    new_pairs: Vec<[u32; 2]>,
    new_tangential: Vec<[f64; 6]>,
    /// the positions in `ids` of the triangles an incremental detection looks around
    queries: Vec<usize>,
    part_joint: Vec<(u32, f64)>,
    part_contact: Vec<f64>,
    part_int: Vec<IntPartial>,
    /// the contact slots and CSR match `State::contact_pairs`
    pub contact_ready: bool,
    /// the time this step must end on exactly (set by `Solver::advance_to` for its last substep)
    pub land_time: Option<f64>,
    /// accumulated seconds per stage, when timing is on
    pub timing: Option<[f64; NSTAGES]>,
    pub timed_steps: u64,
}

impl Workspace {
    pub fn new(model: &Model) -> Workspace {
        let nt = model.n_triangles();
        let nj = model.n_joints();
        Workspace {
            f: vec![[0.0; 2]; 3 * nt],
            pf: vec![[0.0; 2]; model.platen_nodes.len()],
            jf: vec![[[0.0; 2]; 4]; nj],
            cf: Vec::new(),
            tri_contact_start: vec![0; nt + 1],
            tri_contact_slots: Vec::new(),
            grid: Grid::new(),
            boxes: Vec::new(),
            ids: Vec::new(),
            new_pairs: Vec::new(),
            new_tangential: Vec::new(),
            queries: Vec::new(),
            part_joint: vec![(0, 0.0); nj.div_ceil(CHUNK)],
            part_contact: Vec::new(),
            part_int: vec![IntPartial::default(); nt.div_ceil(CHUNK)],
            contact_ready: false,
            land_time: None,
            timing: None,
            timed_steps: 0,
        }
    }

    /// Bytes held by the scratch buffers.
    pub fn bytes(&self) -> usize {
        use std::mem::size_of;
        self.f.capacity() * size_of::<[f64; 2]>()
            + self.jf.capacity() * size_of::<[[f64; 2]; 4]>()
            + self.cf.capacity() * size_of::<[[f64; 2]; 6]>()
            + (self.tri_contact_start.capacity()
                + self.tri_contact_slots.capacity()
                + self.ids.capacity())
                * 4
            + self.boxes.capacity() * 32
            + self.new_pairs.capacity() * 8
            + self.new_tangential.capacity() * 48
            + self.queries.capacity() * size_of::<usize>()
    }
}

/// Per-chunk results of the integration stage.
#[derive(Debug, Clone, Copy, Default)]
struct IntPartial {
    /// mass-damping and triangle viscous dissipation rates [W m-1]
    mass_damping: f64,
    triangle_damping: f64,
    /// largest squared node speed [m2 s-2]
    vmax2: f64,
    /// power absorbed by joints and by contacts, with the mean of the old and new velocities [W m-1]
    joints: f64,
    contacts: f64,
    /// power of the confining pressure, with the mean of the old and new velocities [W m-1]
    pressure: f64,
    bad: bool,
}

#[inline]
fn tri_nodes(a: &[[f64; 2]], t: usize) -> [[f64; 2]; 3] {
    [a[3 * t], a[3 * t + 1], a[3 * t + 2]]
}

/// Stage timer: laps into the workspace's per-stage totals when timing is on.
struct Clock {
    timing: Option<[f64; NSTAGES]>,
    last: Option<Instant>,
}

impl Clock {
    fn start(timing: Option<[f64; NSTAGES]>) -> Self {
        let last = timing.is_some().then(Instant::now);
        Clock { timing, last }
    }
    fn lap(&mut self, stage: usize) {
        if let (Some(t), Some(last)) = (self.timing.as_mut(), self.last) {
            let now = Instant::now();
            t[stage] += (now - last).as_secs_f64();
            self.last = Some(now);
        }
    }
    fn stop(self, ws: &mut Workspace) {
        if self.timing.is_some() {
            ws.timed_steps += 1;
        }
        ws.timing = self.timing;
    }
}

/// Advance `st` by one step of size `dt`: the stages in order, each timed when timing is on.
pub fn step(model: &Model, st: &mut State, ws: &mut Workspace, dt: f64) -> Result<(), SolverError> {
    let mut clock = Clock::start(ws.timing.take());
    let js = JointsMut {
        damage: &mut st.joint_damage,
        kind: &mut st.joint_type,
        status: &mut st.joint_status,
        work: &mut st.joint_work,
    };
    let (just_broken, released) =
        joints(model, &st.x, &st.v, js, &mut ws.jf, &mut ws.part_joint, dt);
    st.damage_released += released;
    clock.lap(0);
    if contact_detection_due(model, st, ws) {
        detect_contacts(model, st, ws);
    }
    clock.lap(1);
    let contact_friction =
        contact_forces(&model.contact_law, st, &mut ws.cf, &mut ws.part_contact, dt);
    clock.lap(2);
    let platen = platens(model, st, &mut ws.pf, dt);
    clock.lap(3);
    let r = triangles_integrate(model, st, ws, dt).map(|sums| {
        apply_constraints(st, dt);
        account(st, ws, &sums, contact_friction, &platen, dt);
    });
    clock.lap(4);
    if r.is_ok() && just_broken > 0 {
        fracture(model, st);
    }
    clock.lap(5);
    clock.stop(ws);
    r
}

/// The per-joint arrays of the state that the joint stage updates.
struct JointsMut<'a> {
    damage: &'a mut [[f64; 3]],
    kind: &'a mut [f64],
    status: &'a mut [u8],
    work: &'a mut [f64],
}

/// Stage 1: cohesive forces of every intact joint into its force slots `jf`, irreversible
/// damage and damage type, absorbed work; a joint that breaks gets status `JUST_BROKEN`
/// and zero forces. Returns the number of joints that broke in this step and the energy
/// their damage released (summed per chunk, then over the chunks in order).
fn joints(
    model: &Model,
    x: &[[f64; 2]],
    v: &[[f64; 2]],
    js: JointsMut<'_>,
    jf: &mut [[[f64; 2]; 4]],
    part: &mut [(u32, f64)],
    dt: f64,
) -> (u32, f64) {
    (
        jf.par_chunks_mut(CHUNK),
        js.damage.par_chunks_mut(CHUNK),
        js.kind.par_chunks_mut(CHUNK),
        js.status.par_chunks_mut(CHUNK),
        js.work.par_chunks_mut(CHUNK),
        part.par_iter_mut(),
    )
        .into_par_iter()
        .enumerate()
        .for_each(|(c, (jf, damage, kind, status, work, part))| {
            let mut released = 0.0;
            let chunk = JointChunk {
                j0: c * CHUNK,
                jf,
                damage,
                kind,
                status,
                work,
                released: &mut released,
            };
            *part = (joint_chunk(model, x, v, chunk, dt), released);
        });
    (
        part.iter().map(|p| p.0).sum(),
        part.iter().map(|p| p.1).sum(),
    )
}

/// One chunk of joints (from joint `j0`) with its slices of the per-joint arrays.
struct JointChunk<'a> {
    j0: usize,
    jf: &'a mut [[[f64; 2]; 4]],
    damage: &'a mut [[f64; 3]],
    kind: &'a mut [f64],
    status: &'a mut [u8],
    work: &'a mut [f64],
    /// energy released by damage in this chunk so far [J m-1]
    released: &'a mut f64,
}

/// Stage 1 on one chunk, by the faster of two paths that give the same bits: where at
/// least 15 in 16 of the chunk's joints are intact and undamaged (before the peak, nearly
/// all), [`joint_chunk_lanes`], compiled for AVX2 where the CPU has it (run-time
/// dispatch: the binary stays portable to any x86-64); elsewhere (around cracks) the
/// joints one by one, [`joint_chunk_scalar`]. No build fuses multiplies and adds.
#[inline]
fn joint_chunk(model: &Model, x: &[[f64; 2]], v: &[[f64; 2]], c: JointChunk<'_>, dt: f64) -> u32 {
    // branch-free count (clean and unclean joints mix at random around cracks)
    let clean: usize = (0..c.jf.len()).map(|q| clean_joint(&c, q) as usize).sum();
    if 16 * clean < 15 * c.jf.len() {
        return joint_chunk_scalar(model, x, v, c, dt);
    }
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2, checked just above
            return unsafe { joint_chunk_lanes_avx2(model, x, v, c, dt) };
        }
    }
    joint_chunk_lanes(model, x, v, c, dt)
}

/// An intact joint without damage: a candidate for the lane kernel.
#[inline(always)]
fn clean_joint(c: &JointChunk<'_>, q: usize) -> bool {
    let d = &c.damage[q];
    (c.status[q] == INTACT) & (d[0].to_bits() | d[1].to_bits() | d[2].to_bits() == 0)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn joint_chunk_lanes_avx2(
    model: &Model,
    x: &[[f64; 2]],
    v: &[[f64; 2]],
    c: JointChunk<'_>,
    dt: f64,
) -> u32 {
    joint_chunk_lanes(model, x, v, c, dt)
}

/// Stage 1 on one chunk, joint by joint through [`one_joint`].
fn joint_chunk_scalar(
    model: &Model,
    x: &[[f64; 2]],
    v: &[[f64; 2]],
    mut c: JointChunk<'_>,
    dt: f64,
) -> u32 {
    (0..c.jf.len())
        .map(|q| one_joint(model, x, v, &mut c, q, dt))
        .sum()
}

/// One joint through [`joint_forces`]: forces into its slots, damage, type, work; 1 if it
/// broke in this step.
#[inline(always)]
fn one_joint(
    model: &Model,
    x: &[[f64; 2]],
    v: &[[f64; 2]],
    c: &mut JointChunk<'_>,
    q: usize,
    dt: f64,
) -> u32 {
    if c.status[q] != INTACT {
        return 0;
    }
    let j = c.j0 + q;
    let nd = model.joints[j].nodes.map(|n| n as usize);
    let xs = nd.map(|n| x[n]);
    let vs = nd.map(|n| v[n]);
    let law = model.joint_law_of(j);
    let r = joint_forces(law, &model.ranges[j], &xs, &vs, c.damage[q]);
    c.work[q] += r.power * dt;
    // the energy released by damage: the stored energy at these separations before less
    // after (never negative: the stored energy falls with damage), all of it at breakage
    let old = c.damage[q];
    if r.broken || r.damage.iter().zip(&old).any(|(a, b)| a > b) {
        let before = joint_energy(law, &model.ranges[j], &xs, old);
        let after = if r.broken {
            0.0
        } else {
            joint_energy(law, &model.ranges[j], &xs, r.damage)
        };
        *c.released += before - after;
    }
    let [dn, ds] = r.mid_dn_ds;
    if r.damage[1] > c.damage[q][1] && dn + ds > 0.0 {
        c.kind[q] = damage_type(dn, ds);
    }
    c.damage[q] = r.damage;
    if r.broken {
        if dn + ds > 0.0 {
            c.kind[q] = damage_type(dn, ds);
        }
        c.status[q] = JUST_BROKEN;
        c.jf[q] = [[0.0; 2]; 4];
        1
    } else {
        c.jf[q] = r.forces;
        0
    }
}

/// Stage 1 on one chunk: groups of [`LANES`] intact, undamaged joints go through the
/// lane kernel while all their points stay elastic; any other joint, and a group with a
/// point past its elastic limit, through [`one_joint`].
#[inline(always)]
fn joint_chunk_lanes(
    model: &Model,
    x: &[[f64; 2]],
    v: &[[f64; 2]],
    mut c: JointChunk<'_>,
    dt: f64,
) -> u32 {
    let n = c.jf.len();
    let mut broke = 0u32;
    let mut k = 0;
    let laws = &model.joint_law_index[c.j0..c.j0 + n];
    while k < n {
        // the joints up to the first one that is not clean go one by one; so do lanes
        // of joints of different laws (materials and interfaces)
        let first_unclean = if k + LANES <= n {
            (k..k + LANES).position(|q| !clean_joint(&c, q) || laws[q] != laws[k])
        } else {
            Some(n - k - 1)
        };
        if first_unclean.is_none() {
            let j = c.j0 + k;
            let law = model.joint_law_of(j);
            let nd: [[usize; 4]; LANES] =
                std::array::from_fn(|l| model.joints[j + l].nodes.map(|q| q as usize));
            let xs = nd.map(|q| q.map(|q| x[q]));
            let vs = nd.map(|q| q.map(|q| v[q]));
            let ranges = std::array::from_fn(|l| &model.ranges[j + l]);
            if let Some((forces, power)) = joint_forces_elastic_x4(law, ranges, &xs, &vs) {
                for (w, p) in c.work[k..k + LANES].iter_mut().zip(power) {
                    *w += p * dt;
                }
                c.jf[k..k + LANES].copy_from_slice(&forces);
                k += LANES;
                continue;
            }
        }
        let end = match first_unclean {
            None => k + LANES,
            Some(p) => k + p + 1,
        };
        for q in k..end {
            broke += one_joint(model, x, v, &mut c, q, dt);
        }
        k = end;
    }
    broke
}

/// Stage 2's trigger: a joint broke, the travel bound since the last build exceeds half
/// the buffer, or the slots are not built yet.
fn contact_detection_due(model: &Model, st: &State, ws: &Workspace) -> bool {
    st.contact_rebuild || st.contact_travel > 0.5 * model.contact_buffer || !ws.contact_ready
}

/// Stage 3: potential contact forces with Coulomb friction of every candidate pair into
/// its force slots `cf`; updates the stored tangential forces. Returns the friction power
/// [W m-1].
fn contact_forces(
    law: &ContactLaw,
    st: &mut State,
    cf: &mut [[[f64; 2]; 6]],
    part: &mut [f64],
    dt: f64,
) -> f64 {
    if st.contact_pairs.is_empty() {
        return 0.0;
    }
    let (x, v) = (&st.x, &st.v);
    let pairs = &st.contact_pairs;
    (
        cf.par_chunks_mut(CHUNK),
        st.contact_tangential.par_chunks_mut(CHUNK),
        part.par_iter_mut(),
    )
        .into_par_iter()
        .enumerate()
        .for_each(|(c, (cf, tang, part))| {
            let p0 = c * CHUNK;
            let mut friction = 0.0;
            for k in 0..cf.len() {
                let [i, j] = pairs[p0 + k].map(|t| t as usize);
                let (xi, xj) = (tri_nodes(x, i), tri_nodes(x, j));
                let (vi, vj) = (tri_nodes(v, i), tri_nodes(v, j));
                let out = pair_forces(law, dt, &xi, &vi, &xj, &vj, &mut tang[k]);
                cf[k] = out.0;
                friction += out.1;
            }
            *part = friction;
        });
    part.iter().sum()
}

/// What the platen stage hands to the accounts.
struct PlatenSums {
    /// normal forces on the top and bottom platen [N m-1]
    top: f64,
    bottom: f64,
    /// power dissipated by platen friction [W m-1]
    friction_power: f64,
}

/// Stage 4: rigid-platen penalty and Coulomb friction on every platen node, into the
/// per-platen-node slots `pf`.
fn platens(model: &Model, st: &mut State, pf: &mut [[f64; 2]], dt: f64) -> PlatenSums {
    let mut sums = PlatenSums {
        top: 0.0,
        bottom: 0.0,
        friction_power: 0.0,
    };
    if !st.platens_enabled {
        pf.iter_mut().for_each(|f| *f = [0.0; 2]);
        return sums;
    }
    let y_top = model.y_top0 - st.platen_travel;
    let y_bot = model.y_bottom0;
    let mu = st.platen_friction;
    for (i, &n) in model.platen_nodes.iter().enumerate() {
        let n = n as usize;
        let k = model.platen_stiffness[i];
        let py = st.x[n][1];
        let vx = st.v[n][0];
        let tang = &mut st.platen_tangential[i];
        // top platen pushes down (-y), bottom platen up (+y)
        let (nt, ft_top) = platen_contact(k, py - y_top, vx, dt, mu, &mut tang[0]);
        let (nb, ft_bot) = platen_contact(k, y_bot - py, vx, dt, mu, &mut tang[1]);
        pf[i] = [ft_top + ft_bot, nb - nt];
        sums.top += nt;
        sums.bottom += nb;
        sums.friction_power -= (ft_top + ft_bot) * vx;
    }
    sums
}

/// Stage 5: per triangle (fused, since a triangle's forces depend only on its own three
/// nodes, which no other triangle touches): stress and nodal forces, the gather of the
/// joint, contact and platen slots of its nodes, mass damping and the central-difference
/// update. Returns the step's reduced sums, or the error of a non-finite or inverted state.
fn triangles_integrate(
    model: &Model,
    st: &mut State,
    ws: &mut Workspace,
    dt: f64,
) -> Result<IntPartial, SolverError> {
    let slots = ForceSlots {
        jf: &ws.jf,
        cf: &ws.cf,
        pf: &ws.pf,
        contact_start: &ws.tri_contact_start,
        contact_slots: &ws.tri_contact_slots,
        has_contact: !st.contact_pairs.is_empty(),
        pressure: st.confining_pressure,
    };
    (
        st.x.par_chunks_mut(3 * CHUNK),
        st.v.par_chunks_mut(3 * CHUNK),
        ws.f.par_chunks_mut(3 * CHUNK),
        ws.part_int.par_iter_mut(),
    )
        .into_par_iter()
        .enumerate()
        .for_each(|(c, (xc, vc, fc, part))| {
            *part = triangle_chunk(model, &slots, c * CHUNK, xc, vc, fc, dt);
        });
    let mut sums = IntPartial::default();
    for p in &ws.part_int {
        sums.mass_damping += p.mass_damping + p.triangle_damping;
        sums.vmax2 = sums.vmax2.max(p.vmax2);
        sums.joints += p.joints;
        sums.contacts += p.contacts;
        sums.pressure += p.pressure;
        if p.bad {
            return Err(non_finite(
                st,
                "a triangle inverted (det F <= 0), or a node position or velocity became non-finite",
            ));
        }
    }
    Ok(sums)
}

/// The force slots the integration gathers from.
struct ForceSlots<'a> {
    jf: &'a [[[f64; 2]; 4]],
    cf: &'a [[[f64; 2]; 6]],
    pf: &'a [[f64; 2]],
    contact_start: &'a [u32],
    contact_slots: &'a [u32],
    has_contact: bool,
    /// the confining pressure [Pa] on `Model::tri_pressure_edges`
    pressure: f64,
}

/// Stage 5 on one chunk of triangles starting at `t0` (`xc`, `vc`, `fc`: their nodes).
fn triangle_chunk(
    model: &Model,
    slots: &ForceSlots<'_>,
    t0: usize,
    xc: &mut [[f64; 2]],
    vc: &mut [[f64; 2]],
    fc: &mut [[f64; 2]],
    dt: f64,
) -> IntPartial {
    let alpha = model.mass_damping;
    let mut acc = IntPartial::default();
    for lt in 0..xc.len() / 3 {
        let t = t0 + lt;
        let b = 3 * lt;
        let law_t = TriangleLaw {
            eta: model.tri_eta[t],
            ..*model.triangle_law_of(t)
        };
        let r = triangle_forces(
            &law_t,
            &model.dm_inv[t],
            [xc[b], xc[b + 1], xc[b + 2]],
            [vc[b], vc[b + 1], vc[b + 2]],
        );
        acc.triangle_damping += r.damping_power;
        acc.bad |= r.jacobian.is_nan() || r.jacobian <= 0.0;
        // the confining pressure on this triangle's loaded edges, from the positions at
        // t_n (before any of its nodes moves)
        let mut fp = [[0.0; 2]; 3];
        let loaded = if slots.pressure != 0.0 {
            model.tri_pressure_edges.get(t).copied().unwrap_or(0)
        } else {
            0
        };
        if loaded != 0 {
            for k in 0..3 {
                if loaded & (1 << k) != 0 {
                    let f = edge_pressure_force(xc[b + k], xc[b + (k + 1) % 3], slots.pressure);
                    for q in [k, (k + 1) % 3] {
                        fp[q][0] += f[0];
                        fp[q][1] += f[1];
                    }
                }
            }
        }
        let contact_slots = if slots.has_contact {
            &slots.contact_slots
                [slots.contact_start[t] as usize..slots.contact_start[t + 1] as usize]
        } else {
            &slots.contact_slots[0..0]
        };
        for (local, fp_node) in fp.iter().enumerate() {
            let k = b + local;
            let n = 3 * t + local;
            fc[k] = r.forces[local];
            let mut fj = [0.0; 2];
            for &s in &model.node_joint_slots[n] {
                if s != NONE {
                    let q = slots.jf[(s >> 2) as usize][(s & 3) as usize];
                    fj[0] += q[0];
                    fj[1] += q[1];
                }
            }
            let mut fcon = [0.0; 2];
            for &s in contact_slots {
                let q = slots.cf[(s >> 1) as usize][3 * (s & 1) as usize + local];
                fcon[0] += q[0];
                fcon[1] += q[1];
            }
            let mut fx = [
                r.forces[local][0] + fj[0] + fcon[0],
                r.forces[local][1] + fj[1] + fcon[1],
            ];
            if loaded != 0 {
                fx[0] += fp_node[0];
                fx[1] += fp_node[1];
            }
            let pi = model.node_platen[n];
            if pi != NONE {
                fx[0] += slots.pf[pi as usize][0];
                fx[1] += slots.pf[pi as usize][1];
            }
            let vel = &mut vc[k];
            if alpha > 0.0 {
                let m = model.mass[n];
                fx[0] -= alpha * m * vel[0];
                fx[1] -= alpha * m * vel[1];
                acc.mass_damping += alpha * m * (vel[0] * vel[0] + vel[1] * vel[1]);
            }
            let im = model.inv_mass[n] * dt;
            let v_old = *vel;
            vel[0] += im * fx[0];
            vel[1] += im * fx[1];
            let pos = &mut xc[k];
            pos[0] += dt * vel[0];
            pos[1] += dt * vel[1];
            // work of the forces at t_n over [t_n-1/2, t_n+1/2]: centred in time,
            // so it matches the potentials without a one-signed drift
            let va = [0.5 * (v_old[0] + vel[0]), 0.5 * (v_old[1] + vel[1])];
            acc.joints -= fj[0] * va[0] + fj[1] * va[1];
            acc.contacts -= fcon[0] * va[0] + fcon[1] * va[1];
            if loaded != 0 {
                acc.pressure += fp_node[0] * va[0] + fp_node[1] * va[1];
            }
            let s2 = vel[0] * vel[0] + vel[1] * vel[1];
            acc.bad |= !(s2.is_finite() && pos[0].is_finite() && pos[1].is_finite());
            acc.vmax2 = acc.vmax2.max(s2);
        }
    }
    acc
}

/// Prescribed node velocities (tests, custom boundary conditions) override the update.
fn apply_constraints(st: &mut State, dt: f64) {
    for c in &st.constraints {
        let n = c.node as usize;
        if let Some(vx) = c.vx {
            st.x[n][0] += dt * (vx - st.v[n][0]);
            st.v[n][0] = vx;
        }
        if let Some(vy) = c.vy {
            st.x[n][1] += dt * (vy - st.v[n][1]);
            st.v[n][1] = vy;
        }
    }
}

/// The step's energy accounts, platen forces and travel, contact travel bound and time.
fn account(
    st: &mut State,
    ws: &mut Workspace,
    sums: &IntPartial,
    contact_friction_power: f64,
    platen: &PlatenSums,
    dt: f64,
) {
    st.top_force = platen.top;
    st.bottom_force = platen.bottom;
    st.external_work += platen.top * st.platen_velocity * dt + sums.pressure * dt;
    st.damping_energy += sums.mass_damping * dt;
    // normal contact work: the contacts' total absorbed work (centred velocities) less
    // the friction part (counted per pair)
    st.contact_work += (sums.contacts - contact_friction_power) * dt;
    st.joint_work_total += sums.joints * dt;
    st.friction_energy += (contact_friction_power + platen.friction_power) * dt;
    st.contact_travel += sums.vmax2.sqrt() * dt;
    st.platen_travel += st.platen_velocity * dt;
    st.time = match ws.land_time.take() {
        Some(t) => t,
        None => st.time + dt,
    };
    st.steps += 1;
}

/// One node against one rigid platen: penetration `d` [m], node tangential velocity `vx`
/// [m s-1], stored tangential force `tang` (updated): (normal force, tangential force)
/// [N m-1], both 0 when not in contact.
#[inline]
fn platen_contact(k: f64, d: f64, vx: f64, dt: f64, mu: f64, tang: &mut f64) -> (f64, f64) {
    if d <= 0.0 {
        *tang = 0.0;
        return (0.0, 0.0);
    }
    let fnorm = k * d;
    let mut ft = *tang - k * vx * dt;
    if ft.abs() > mu * fnorm {
        ft = (mu * fnorm).copysign(ft);
    }
    *tang = ft;
    (fnorm, ft)
}

fn non_finite(st: &State, what: &str) -> SolverError {
    SolverError::NonFinite {
        time: st.time,
        steps: st.steps,
        what: what.to_string(),
    }
}

/// Both sides of one contact pair: (forces on i's nodes then j's, friction power).
#[inline]
fn pair_forces(
    law: &ContactLaw,
    dt: f64,
    xi: &[[f64; 2]; 3],
    vi: &[[f64; 2]; 3],
    xj: &[[f64; 2]; 3],
    vj: &[[f64; 2]; 3],
    tang: &mut [f64; 6],
) -> ([[f64; 2]; 6], f64) {
    // the exact boxes (no pad: subtracting zero changes no bit)
    if !boxes_overlap(&triangle_box(xi, 0.0), &triangle_box(xj, 0.0)) {
        *tang = [0.0; 6];
        return ([[0.0; 2]; 6], 0.0);
    }
    let (Some(bi), Some(bj)) = (Barycentric::new(xi), Barycentric::new(xj)) else {
        *tang = [0.0; 6];
        return ([[0.0; 2]; 6], 0.0);
    };
    let mut ti = [tang[0], tang[1], tang[2]];
    let mut tj = [tang[3], tang[4], tang[5]];
    let sa = contact_side(law, dt, xi, vi, vj, &bj, &mut ti);
    let sb = contact_side(law, dt, xj, vj, vi, &bi, &mut tj);
    *tang = [ti[0], ti[1], ti[2], tj[0], tj[1], tj[2]];
    let mut f = [[0.0; 2]; 6];
    for k in 0..3 {
        f[k] = [
            sa.forces[k][0] + sb.forces[3 + k][0],
            sa.forces[k][1] + sb.forces[3 + k][1],
        ];
        f[3 + k] = [
            sa.forces[3 + k][0] + sb.forces[k][0],
            sa.forces[3 + k][1] + sb.forces[k][1],
        ];
    }
    (f, sa.friction_power + sb.friction_power)
}

/// Broad phase: candidate pairs of free-edge triangles whose buffered boxes overlap and
/// that are not tied by an intact joint; stored tangential forces carried over by pair.
///
/// A full detection (the first, or when the bound on node travel since the last full one
/// exceeds half the buffer) finds every pair anew and resets the travel bound. When
/// joints broke in the last step and the travel bound still holds, only the pairs of the
/// triangles of those joints are found and added to the list: every pair that can touch
/// before the next full detection is then in the list (its buffered boxes overlap now,
/// or overlapped at the last full detection), and a pair kept from before that no longer
/// overlaps contributes exactly zero. What it adds depends on the state alone (the break
/// events of the last step), so a restored state continues with the same bits.
pub fn detect_contacts(model: &Model, st: &mut State, ws: &mut Workspace) {
    let extent = free_boxes(model, st, ws);
    let status = &st.joint_status;
    let tej = &model.tri_edge_joint;
    let joints = &model.joints;
    let tied = |i: u32, j: u32| {
        tej[i as usize].iter().any(|&jid| {
            jid != NONE && status[jid as usize] != BROKEN && {
                let tr = joints[jid as usize].tris;
                (tr[0] == i && tr[1] == j) || (tr[0] == j && tr[1] == i)
            }
        })
    };
    let cell = extent.max(model.h) * 1.0000001;
    let incremental =
        ws.contact_ready && st.contact_rebuild && st.contact_travel <= 0.5 * model.contact_buffer;
    if incremental {
        // the triangles of the joints broken in the last step: their events are at the
        // current time, at the end of the catalogue
        let queries = &mut ws.queries;
        queries.clear();
        for e in st.events.iter().rev().take_while(|e| e.time == st.time) {
            for t in joints[e.joint as usize].tris {
                if let Ok(k) = ws.ids.binary_search(&t) {
                    queries.push(k);
                }
            }
        }
        queries.sort_unstable();
        queries.dedup();
        ws.grid.pairs_of(
            &ws.boxes,
            &ws.ids,
            cell,
            queries,
            |i, j| !tied(i, j),
            &mut ws.new_pairs,
        );
        merge_pairs(st, ws);
    } else {
        ws.grid.pairs(
            &ws.boxes,
            &ws.ids,
            cell,
            |i, j| !tied(i, j),
            &mut ws.new_pairs,
        );
        carry_tangential(st, ws);
        st.contact_travel = 0.0;
    }
    st.contact_rebuild = false;
    rebuild_contact_slots(model, st, ws);
}

/// The buffered boxes of the free-edge triangles into `ws.boxes`, their triangles into
/// `ws.ids`, in triangle order (in parallel: an indexed map keeps the order). Returns the
/// largest box extent.
fn free_boxes(model: &Model, st: &State, ws: &mut Workspace) -> f64 {
    let half = 0.5 * model.contact_buffer;
    ws.ids.clear();
    let free = &st.tri_free;
    ws.ids.par_extend(
        (0..model.n_triangles() as u32)
            .into_par_iter()
            .filter(|&t| free[t as usize] != 0),
    );
    ws.boxes.clear();
    let x = &st.x;
    ws.boxes.par_extend(
        ws.ids
            .par_iter()
            .map(|&t| triangle_box(&tri_nodes(x, t as usize), half)),
    );
    ws.boxes
        .par_iter()
        .map(|b| (b[2] - b[0]).max(b[3] - b[1]))
        .reduce(|| 0.0, f64::max)
}

/// The new pair list `ws.new_pairs` replaces the state's, with the stored tangential
/// forces of the pairs in both (both lists sorted) and zero for the new ones.
fn carry_tangential(st: &mut State, ws: &mut Workspace) {
    ws.new_tangential.clear();
    let mut o = 0;
    for p in &ws.new_pairs {
        while o < st.contact_pairs.len() && st.contact_pairs[o] < *p {
            o += 1;
        }
        if o < st.contact_pairs.len() && st.contact_pairs[o] == *p {
            ws.new_tangential.push(st.contact_tangential[o]);
        } else {
            ws.new_tangential.push([0.0; 6]);
        }
    }
    std::mem::swap(&mut st.contact_pairs, &mut ws.new_pairs);
    std::mem::swap(&mut st.contact_tangential, &mut ws.new_tangential);
}

/// The state's pair list joined with `ws.new_pairs` (both sorted), in place: the pairs of
/// both in order, each with its stored tangential force (zero for a new one).
fn merge_pairs(st: &mut State, ws: &mut Workspace) {
    let old = &st.contact_pairs;
    ws.new_pairs.retain(|p| old.binary_search(p).is_err());
    let add = ws.new_pairs.len();
    if add == 0 {
        return;
    }
    let n = st.contact_pairs.len();
    st.contact_pairs.resize(n + add, [0, 0]);
    st.contact_tangential.resize(n + add, [0.0; 6]);
    // from the back: the larger of the two tails goes last
    let (pairs, tang) = (&mut st.contact_pairs, &mut st.contact_tangential);
    let (mut i, mut j, mut k) = (n, add, n + add);
    while j > 0 {
        k -= 1;
        if i > 0 && pairs[i - 1] > ws.new_pairs[j - 1] {
            i -= 1;
            pairs[k] = pairs[i];
            tang[k] = tang[i];
        } else {
            j -= 1;
            pairs[k] = ws.new_pairs[j];
            tang[k] = [0.0; 6];
        }
    }
}

/// Size the contact force slots and the triangle-to-slot CSR for `st.contact_pairs`.
pub fn rebuild_contact_slots(model: &Model, st: &State, ws: &mut Workspace) {
    let np = st.contact_pairs.len();
    let nt = model.n_triangles();
    ws.cf.clear();
    ws.cf.resize(np, [[0.0; 2]; 6]);
    ws.part_contact.clear();
    ws.part_contact.resize(np.div_ceil(CHUNK), 0.0);
    ws.tri_contact_start.clear();
    ws.tri_contact_start.resize(nt + 1, 0);
    for p in &st.contact_pairs {
        ws.tri_contact_start[p[0] as usize + 1] += 1;
        ws.tri_contact_start[p[1] as usize + 1] += 1;
    }
    for t in 0..nt {
        ws.tri_contact_start[t + 1] += ws.tri_contact_start[t];
    }
    ws.tri_contact_slots.clear();
    ws.tri_contact_slots.resize(2 * np, 0);
    // fill in pair order: each triangle's slots are in increasing pair order
    ws.ids.clear();
    ws.ids.extend_from_slice(&ws.tri_contact_start[..nt]);
    for (p, pair) in st.contact_pairs.iter().enumerate() {
        for (side, &t) in pair.iter().enumerate() {
            let t = t as usize;
            let at = ws.ids[t] as usize;
            ws.tri_contact_slots[at] = (2 * p + side) as u32;
            ws.ids[t] += 1;
        }
    }
    ws.contact_ready = true;
}

/// Stage 6: this step's broken joints become free faces (contact rebuild) and events.
fn fracture(model: &Model, st: &mut State) {
    for j in 0..model.n_joints() {
        if st.joint_status[j] != JUST_BROKEN {
            continue;
        }
        st.joint_status[j] = BROKEN;
        st.joint_break_time[j] = st.time;
        let jt = &model.joints[j];
        let mut mx = 0.0;
        let mut my = 0.0;
        for &n in &jt.nodes {
            mx += 0.25 * st.x[n as usize][0];
            my += 0.25 * st.x[n as usize][1];
        }
        let ty = st.joint_type[j];
        let len = model.ranges[j].length;
        match damage_class(ty) {
            DamageClass::Tensile => {
                st.broken.tensile += 1;
                st.crack_length.tensile += len;
            }
            DamageClass::Shear => {
                st.broken.shear += 1;
                st.crack_length.shear += len;
            }
            DamageClass::Mixed => {
                st.broken.mixed += 1;
                st.crack_length.mixed += len;
            }
        }
        st.events.push(BreakEvent {
            time: st.time,
            x: mx,
            y: my,
            damage_type: ty,
            energy: st.joint_work[j],
            joint: j as u32,
        });
        st.tri_free[jt.tris[0] as usize] |= 1 << jt.edges[0];
        st.tri_free[jt.tris[1] as usize] |= 1 << jt.edges[1];
        st.contact_rebuild = true;
    }
}
