//! The public face of the solver: build from a case, set the inputs, advance, observe.
//!
//! STUB BODIES: the physics is being written; signatures are the contract.

use crate::case::Case;
use crate::mesh::{Mesh, MeshStats};
use serde::{Deserialize, Serialize};

/// Errors of the solver.
#[derive(Debug, thiserror::Error)]
pub enum SolverError {
    #[error("invalid input: {0}")]
    InvalidInput(String),
    #[error("non-finite state at t = {time:e} s after {steps} steps: {what}")]
    NonFinite { time: f64, steps: u64, what: String },
    #[error(transparent)]
    Mesh(#[from] crate::mesh::MeshError),
    #[error("state does not fit this model: {0}")]
    StateMismatch(String),
}

/// Broken joints by damage type (type = dn / (dn + ds) at breakage: >= 0.75 tensile,
/// <= 0.25 shear, mixed between).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct BrokenCounts {
    pub tensile: usize,
    pub shear: usize,
    pub mixed: usize,
}

impl BrokenCounts {
    pub fn total(&self) -> usize {
        self.tensile + self.shear + self.mixed
    }
}

/// Crack length of broken joints by damage type [m].
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct CrackLengths {
    pub tensile: f64,
    pub shear: f64,
    pub mixed: f64,
}

/// The scalar outputs at the current time.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Observables {
    /// simulated time [s]
    pub time: f64,
    /// steps taken
    pub steps: u64,
    /// platen approach (top platen travel) [m]
    pub platen_displacement: f64,
    /// force on the platens per unit thickness, mean of top and bottom, compression positive [N m-1]
    pub axial_force: f64,
    /// axial force / specimen width [Pa]
    pub axial_stress: f64,
    /// platen approach / specimen height [1]
    pub axial_strain: f64,
    pub broken: BrokenCounts,
    pub crack_length: CrackLengths,
    /// joints (intact or broken) whose damage reached the damaged threshold (default 0.1)
    pub damaged_joints: usize,
}

/// Energy bookkeeping per unit thickness [J m-1].
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Energies {
    /// work done by the platens on the specimen
    pub external_work: f64,
    pub kinetic: f64,
    /// strain energy of the triangles
    pub elastic_triangles: f64,
    /// recoverable energy stored in intact joints
    pub elastic_joints: f64,
    /// net work of the contact and platen normal penalties (stored in the penalty springs)
    pub contact: f64,
    /// dissipated by joint softening and breakage
    pub fracture: f64,
    /// dissipated by friction (rock-rock and platen)
    pub friction: f64,
    /// dissipated by viscous and mass damping
    pub damping: f64,
}

impl Energies {
    /// kinetic + all elastic + contact
    pub fn stored(&self) -> f64 {
        self.kinetic + self.elastic_triangles + self.elastic_joints + self.contact
    }
    /// |W_ext - (stored + dissipated)| / max(W_ext, stored + dissipated, tiny) [1]
    pub fn balance_error(&self) -> f64 {
        let rhs = self.stored() + self.fracture + self.friction + self.damping;
        let scale = self.external_work.abs().max(rhs.abs()).max(1e-300);
        (self.external_work - rhs).abs() / scale
    }
}

/// One broken joint (an acoustic-emission-like event).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BreakEvent {
    /// time of breakage [s]
    pub time: f64,
    /// joint midpoint at breakage [m]
    pub x: f64,
    pub y: f64,
    /// damage type, 0 = pure shear, 1 = pure tension [1]
    pub damage_type: f64,
    /// energy the joint dissipated [J m-1]
    pub energy: f64,
    /// joint index
    pub joint: u32,
}

/// Wall time spent in each stage of the step (enabled with [`Solver::set_stage_timing`]).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct StageTimes {
    /// (stage name, total seconds)
    pub stages: Vec<(String, f64)>,
    /// steps timed
    pub steps: u64,
}

/// The solver: an immutable model (mesh, material, derived parameters), the saved state
/// (everything that evolves; `Clone` + serde) and scratch buffers.
pub struct Solver {
    _private: (),
}

impl Solver {
    /// Mesh the case at its own element size and set up the model.
    pub fn new(case: &Case) -> Result<Solver, SolverError> {
        let _ = case;
        todo!()
    }
    /// Mesh the case at element size `h` [m] instead of the case's.
    pub fn with_element_size(case: &Case, h: f64) -> Result<Solver, SolverError> {
        let _ = (case, h);
        todo!()
    }
    /// Set up on a given mesh.
    pub fn from_mesh(case: &Case, mesh: Mesh) -> Result<Solver, SolverError> {
        let _ = (case, mesh);
        todo!()
    }
    pub fn case(&self) -> &Case {
        todo!()
    }
    pub fn mesh_stats(&self) -> &MeshStats {
        todo!()
    }
    pub fn n_triangles(&self) -> usize {
        todo!()
    }
    pub fn n_joints(&self) -> usize {
        todo!()
    }
    pub fn n_nodes(&self) -> usize {
        todo!()
    }
    /// the stable time step in use [s]
    pub fn dt(&self) -> f64 {
        todo!()
    }
    pub fn time(&self) -> f64 {
        todo!()
    }
    /// Platen velocity [m s-1] (positive closes) and platen friction [1], held until changed.
    pub fn set_inputs(&mut self, platen_velocity: f64, platen_friction: f64) -> Result<(), SolverError> {
        let _ = (platen_velocity, platen_friction);
        todo!()
    }
    /// One step of the stable size.
    pub fn step(&mut self) -> Result<(), SolverError> {
        todo!()
    }
    /// Advance to time `t` [s], landing exactly on it (`n = ceil((t - now)/dt)` equal substeps).
    /// On error the state is as it was before the call.
    pub fn advance_to(&mut self, t: f64) -> Result<(), SolverError> {
        let _ = t;
        todo!()
    }
    pub fn observables(&self) -> Observables {
        todo!()
    }
    pub fn energies(&self) -> Energies {
        todo!()
    }
    /// every joint broken so far, in order of breakage
    pub fn break_events(&self) -> &[BreakEvent] {
        todo!()
    }
    pub fn set_stage_timing(&mut self, on: bool) {
        let _ = on;
        todo!()
    }
    pub fn stage_times(&self) -> StageTimes {
        todo!()
    }
    /// Bytes of saved state plus scratch, divided by the triangle count.
    pub fn memory_per_triangle(&self) -> f64 {
        todo!()
    }
    /// Serialise the saved state (bincode).
    pub fn save_state(&self) -> Result<Vec<u8>, SolverError> {
        todo!()
    }
    /// Restore a state saved by [`Solver::save_state`] on the same model.
    pub fn load_state(&mut self, bytes: &[u8]) -> Result<(), SolverError> {
        let _ = bytes;
        todo!()
    }
}
