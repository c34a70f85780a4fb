//! The solver: the state that evolves, one explicit step over it, the energy account, and
//! [`Solver`], the solver's public face (build from a case, set the inputs, advance,
//! observe, save and restore). Uses the set-up layer and the kernels, never the run layer.
//!
//! Inside, from the bottom: `records` (what the solver reports), `state`, `step` and
//! `energy`; `Solver` here on top of them.

pub mod energy;
pub mod records;
pub mod state;
pub mod step;

use crate::setup::case::Case;
use crate::setup::mesh::{Mesh, MeshStats};
use crate::setup::model::Model;
use records::{BreakEvent, Energies, Observables, SolverError, StageTimes};
use state::{State, BROKEN, INTACT};
use std::sync::Arc;
use step::{Workspace, STAGES};

/// The solver: an immutable model (mesh, material, derived parameters), the saved state
/// (everything that evolves; `Clone` + serde) and scratch buffers.
pub struct Solver {
    model: Arc<Model>,
    state: State,
    work: Workspace,
    backup: State,
}

impl Clone for Solver {
    fn clone(&self) -> Self {
        let mut s = Solver::from_model(self.model.clone());
        s.state = self.state.clone();
        step::rebuild_contact_slots(&s.model, &s.state, &mut s.work);
        s
    }
}

/// What follows a saved state that carries a confining pressure ([`Solver::save_state`]).
pub const PRESSURE_TRAILER: &[u8; 8] = b"fdem:p_c";

impl Solver {
    /// Mesh the case at its own element size and set up the model.
    pub fn new(case: &Case) -> Result<Solver, SolverError> {
        Self::with_element_size(case, case.mesh.element_size)
    }

    /// Mesh the case at element size `h` [m] instead of the case's.
    pub fn with_element_size(case: &Case, h: f64) -> Result<Solver, SolverError> {
        if !(h.is_finite() && h > 0.0) {
            return Err(SolverError::InvalidInput(format!(
                "element size must be positive and finite, got {h}"
            )));
        }
        let mesh = match &case.mesh.file {
            None => crate::setup::mesh::mesh_realisation(&case.geometry, h, case.mesh.seed)?,
            Some(_) => Self::imported_mesh(case, h)?,
        };
        let mut c = case.clone();
        c.mesh.element_size = h;
        Self::from_mesh(&c, mesh)
    }

    /// The mesh of a case's `mesh.file` ([`gmsh::read`](crate::setup::gmsh::read)), at
    /// its own element size `h` only, and only if it is the file the case was completed
    /// with ([`gmsh::complete`](crate::setup::gmsh::complete)).
    fn imported_mesh(case: &Case, h: f64) -> Result<Mesh, SolverError> {
        let Some(info) = &case.mesh.imported else {
            return Err(SolverError::InvalidInput(
                "mesh.file is not read yet (setup::gmsh::complete)".into(),
            ));
        };
        if h != info.element_size {
            return Err(SolverError::InvalidInput(format!(
                "element size {h:e} m: an imported mesh (mesh.file) runs at its own element \
                 size, its mean edge {:e} m (remesh it in Gmsh for another)",
                info.element_size
            )));
        }
        let imported =
            crate::setup::gmsh::read(case).map_err(|e| SolverError::InvalidInput(e.to_string()))?;
        if imported.info != *info || imported.geometry != case.geometry {
            return Err(SolverError::InvalidInput(format!(
                "mesh.file changed since the case was read (FNV-1a {} then, {} now)",
                info.fnv1a, imported.info.fnv1a
            )));
        }
        Ok(imported.mesh)
    }

    /// Set up on a given mesh (the case's element size sets the viscosity and platen stiffness).
    pub fn from_mesh(case: &Case, mesh: Mesh) -> Result<Solver, SolverError> {
        let model = Model::build(case, mesh, case.mesh.element_size)?;
        Ok(Self::from_model(Arc::new(model)))
    }

    /// A solver at the initial state of a built model.
    pub fn from_model(model: Arc<Model>) -> Solver {
        let state = State::initial(&model);
        let work = Workspace::new(&model);
        Solver {
            backup: state.clone(),
            model,
            state,
            work,
        }
    }

    /// The shared model (to build another solver on it with [`Solver::from_model`]).
    pub fn model_arc(&self) -> Arc<Model> {
        self.model.clone()
    }
    pub fn model(&self) -> &Model {
        &self.model
    }
    pub fn case(&self) -> &Case {
        &self.model.case
    }
    pub fn mesh_stats(&self) -> &MeshStats {
        self.model.mesh_stats()
    }
    pub fn n_triangles(&self) -> usize {
        self.model.n_triangles()
    }
    pub fn n_joints(&self) -> usize {
        self.model.n_joints()
    }
    pub fn n_nodes(&self) -> usize {
        self.model.n_nodes()
    }
    /// the stable time step in use [s]
    pub fn dt(&self) -> f64 {
        self.model.dt
    }
    pub fn time(&self) -> f64 {
        self.state.time
    }
    /// The saved state (read only).
    pub fn state(&self) -> &State {
        &self.state
    }
    /// The saved state, for tests and custom set-ups (initial velocities, constraints).
    /// Changing array sizes is refused at the next step.
    pub fn state_mut(&mut self) -> &mut State {
        &mut self.state
    }
    /// Replace the state by one of the same model (e.g. a clone taken earlier).
    pub fn set_state(&mut self, state: State) -> Result<(), SolverError> {
        state
            .fits(&self.model)
            .map_err(SolverError::StateMismatch)?;
        self.state = state;
        step::rebuild_contact_slots(&self.model, &self.state, &mut self.work);
        Ok(())
    }

    /// Platen velocity [m s-1] (positive closes) and platen friction [1], held until changed.
    pub fn set_inputs(
        &mut self,
        platen_velocity: f64,
        platen_friction: f64,
    ) -> Result<(), SolverError> {
        if !platen_velocity.is_finite() {
            return Err(SolverError::InvalidInput(format!(
                "platen_velocity must be finite, got {platen_velocity}"
            )));
        }
        if !(platen_friction.is_finite() && platen_friction >= 0.0) {
            return Err(SolverError::InvalidInput(format!(
                "platen_friction must be finite and >= 0, got {platen_friction}"
            )));
        }
        self.state.platen_velocity = platen_velocity;
        self.state.platen_friction = platen_friction;
        Ok(())
    }

    /// One step of the stable size.
    pub fn step(&mut self) -> Result<(), SolverError> {
        self.check_state()?;
        let dt = self.model.dt;
        self.step_dt(dt)
    }

    /// Refuse a state whose arrays no longer fit the model (after `state_mut`), and
    /// resize the contact slots if the pair list was changed from outside.
    fn check_state(&mut self) -> Result<(), SolverError> {
        self.state
            .fits(&self.model)
            .map_err(SolverError::StateMismatch)?;
        if self.work.contact_ready && self.work.cf.len() != self.state.contact_pairs.len() {
            step::rebuild_contact_slots(&self.model, &self.state, &mut self.work);
        }
        Ok(())
    }

    fn step_dt(&mut self, dt: f64) -> Result<(), SolverError> {
        step::step(&self.model, &mut self.state, &mut self.work, dt)
    }

    /// Advance to time `t` [s], landing exactly on it (`n = ceil((t - now)/dt)` equal substeps).
    /// On error the state is as it was before the call.
    pub fn advance_to(&mut self, t: f64) -> Result<(), SolverError> {
        let now = self.state.time;
        if !t.is_finite() || t < now {
            return Err(SolverError::InvalidInput(format!(
                "advance_to({t}) from t = {now}: the target must be finite and not in the past"
            )));
        }
        let span = t - now;
        if span == 0.0 {
            return Ok(());
        }
        let n = (span / self.model.dt * (1.0 - 1e-12)).ceil().max(1.0);
        if n > 1e12 {
            return Err(SolverError::InvalidInput(format!(
                "advance_to({t}) would need {n:e} steps"
            )));
        }
        let n = n as u64;
        let dt = span / n as f64;
        self.check_state()?;
        self.backup.clone_from(&self.state);
        for i in 0..n {
            if i + 1 == n {
                self.work.land_time = Some(t);
            }
            let r = self.step_dt(dt);
            if let Err(e) = r {
                self.work.land_time = None;
                std::mem::swap(&mut self.state, &mut self.backup);
                step::rebuild_contact_slots(&self.model, &self.state, &mut self.work);
                return Err(e);
            }
        }
        Ok(())
    }

    pub fn observables(&self) -> Observables {
        let thr = self.model.damaged_threshold;
        let damaged = self
            .state
            .joint_damage
            .iter()
            .filter(|d| d[0].max(d[1]).max(d[2]) >= thr)
            .count();
        Observables {
            damaged_joints: damaged,
            fragments: crate::solver::energy::fragments(&self.model, &self.state).0,
            ..self.loading_observables()
        }
    }

    /// The observables that cost nothing to read (time, loading, broken counts, crack
    /// lengths, inputs): [`Solver::observables`] with `damaged_joints` and `fragments` left
    /// at 0, which need a pass over the joints and a union-find over the triangles.
    pub fn loading_observables(&self) -> Observables {
        let st = &self.state;
        let m = &self.model;
        let force = 0.5 * (st.top_force + st.bottom_force);
        let axial_stress = force / m.width;
        let axial_strain = st.platen_travel / m.height;
        let w0 = m.lateral_gauge_width0;
        let lateral_strain = if w0 > 0.0 {
            (w0 - crate::setup::model::gauge_width(&m.lateral_gauge, &st.x)) / w0
        } else {
            0.0
        };
        Observables {
            time: st.time,
            steps: st.steps,
            platen_displacement: st.platen_travel,
            axial_force: force,
            axial_stress,
            axial_strain,
            broken: st.broken,
            crack_length: st.crack_length,
            damaged_joints: 0,
            fragments: 0,
            platen_velocity: st.platen_velocity,
            platen_friction: st.platen_friction,
            confining_pressure: st.confining_pressure,
            deviatoric_stress: axial_stress - st.confining_pressure,
            lateral_strain,
            volumetric_strain: axial_strain + lateral_strain,
        }
    }

    pub fn energies(&self) -> Energies {
        crate::solver::energy::energies(&self.model, &self.state)
    }

    /// every joint broken so far, in order of breakage
    pub fn break_events(&self) -> &[BreakEvent] {
        &self.state.events
    }

    /// The fragment of every triangle (numbered 0.. in order of each fragment's first
    /// triangle) and the number of fragments: connected pieces of triangles held together
    /// by unbroken joints.
    pub fn fragments(&self) -> (Vec<u32>, usize) {
        let (n, ids) = crate::solver::energy::fragments(&self.model, &self.state);
        (ids, n)
    }

    /// Cauchy stress (xx, yy, xy) of every triangle [Pa].
    pub fn triangle_stresses(&self) -> Vec<[f64; 3]> {
        crate::solver::energy::triangle_stresses(&self.model, &self.state)
    }

    /// Total nodal force of node `n` at the last force evaluation (triangles, platens,
    /// joints, contact) [N m-1]; for a velocity-constrained node, minus the reaction.
    pub fn node_force(&self, n: usize) -> [f64; 2] {
        let w = &self.work;
        let mut f = w.f[n];
        let pi = self.model.node_platen[n];
        if pi != crate::setup::model::NONE {
            f[0] += w.pf[pi as usize][0];
            f[1] += w.pf[pi as usize][1];
        }
        for &s in &self.model.node_joint_slots[n] {
            if s != crate::setup::model::NONE {
                let q = w.jf[(s >> 2) as usize][(s & 3) as usize];
                f[0] += q[0];
                f[1] += q[1];
            }
        }
        if w.contact_ready && !self.state.contact_pairs.is_empty() {
            let t = n / 3;
            for &s in &w.tri_contact_slots
                [w.tri_contact_start[t] as usize..w.tri_contact_start[t + 1] as usize]
            {
                let q = w.cf[(s >> 1) as usize][3 * (s & 1) as usize + n % 3];
                f[0] += q[0];
                f[1] += q[1];
            }
        }
        f
    }

    /// Number of intact and broken joints.
    pub fn joint_counts(&self) -> (usize, usize) {
        let broken = self
            .state
            .joint_status
            .iter()
            .filter(|&&s| s == BROKEN)
            .count();
        let intact = self
            .state
            .joint_status
            .iter()
            .filter(|&&s| s == INTACT)
            .count();
        (intact, broken)
    }

    pub fn set_stage_timing(&mut self, on: bool) {
        self.work.timing = on.then_some([0.0; step::NSTAGES]);
        self.work.timed_steps = 0;
    }

    pub fn stage_times(&self) -> StageTimes {
        let t = self.work.timing.unwrap_or([0.0; step::NSTAGES]);
        StageTimes {
            stages: STAGES
                .iter()
                .zip(t)
                .map(|(n, s)| (n.to_string(), s))
                .collect(),
            steps: self.work.timed_steps,
        }
    }

    /// Bytes of saved state plus scratch, divided by the triangle count (the shared
    /// model is counted too).
    pub fn memory_per_triangle(&self) -> f64 {
        let bytes = crate::solver::energy::state_bytes(&self.state)
            + self.work.bytes()
            + crate::solver::energy::model_bytes(&self.model);
        bytes as f64 / self.model.n_triangles() as f64
    }

    /// Serialise the saved state (bincode), and after it, when the confining pressure is
    /// not 0, the trailer [`PRESSURE_TRAILER`] and the pressure (8 bytes, little-endian),
    /// so that a state without confinement keeps the bytes of the states before it.
    pub fn save_state(&self) -> Result<Vec<u8>, SolverError> {
        let mut bytes = bincode::serialize(&self.state)
            .map_err(|e| SolverError::StateMismatch(format!("serialise: {e}")))?;
        if self.state.confining_pressure != 0.0 {
            bytes.extend_from_slice(PRESSURE_TRAILER);
            bytes.extend_from_slice(&self.state.confining_pressure.to_le_bytes());
        }
        Ok(bytes)
    }

    /// Restore a state saved by [`Solver::save_state`] on the same model.
    pub fn load_state(&mut self, bytes: &[u8]) -> Result<(), SolverError> {
        let mut st: State = bincode::deserialize(bytes)
            .map_err(|e| SolverError::StateMismatch(format!("deserialise: {e}")))?;
        let used = bincode::serialized_size(&st)
            .map_err(|e| SolverError::StateMismatch(format!("deserialise: {e}")))?
            as usize;
        let rest = bytes.get(used..).unwrap_or(&[]);
        st.confining_pressure = match rest.len() {
            0 => 0.0,
            n if n == PRESSURE_TRAILER.len() + 8 && rest.starts_with(PRESSURE_TRAILER) => {
                let mut p = [0u8; 8];
                p.copy_from_slice(&rest[PRESSURE_TRAILER.len()..]);
                f64::from_le_bytes(p)
            }
            n => {
                return Err(SolverError::StateMismatch(format!(
                    "deserialise: {n} bytes after the state that are not its trailer"
                )))
            }
        };
        self.set_state(st)
    }

    /// The confining pressure on the specimen's free outer boundary [Pa] (finite and
    /// >= 0), held until changed.
    pub fn set_confining_pressure(&mut self, p: f64) -> Result<(), SolverError> {
        if !(p.is_finite() && p >= 0.0) {
            return Err(SolverError::InvalidInput(format!(
                "confining_pressure must be finite and >= 0, got {p}"
            )));
        }
        self.state.confining_pressure = p;
        Ok(())
    }
}
