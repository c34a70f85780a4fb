//! What the solver reports, below every module that produces it: its errors, the broken
//! joints by type, the energy account, the break events, the observables and the stage
//! times. Plain data; uses only the set-up layer's mesh error.

use crate::setup::mesh::MeshError;
use crate::setup::model::ModelError;
use serde::{Deserialize, Serialize};

/// Errors of the solver.
#[derive(Debug, thiserror::Error)]
pub enum SolverError {
    #[error("invalid input: {0}")]
    InvalidInput(String),
    #[error("non-finite state at t = {time:e} s after {steps} steps: {what}")]
    NonFinite { time: f64, steps: u64, what: String },
    #[error(transparent)]
    Mesh(#[from] MeshError),
    #[error("state does not fit this model: {0}")]
    StateMismatch(String),
}

/// A model that cannot be built is an invalid input of the solver.
impl From<ModelError> for SolverError {
    fn from(e: ModelError) -> SolverError {
        SolverError::InvalidInput(e.0)
    }
}

/// Broken joints by damage type (type = dn / (dn + ds) at breakage, classed by
/// [`damage_class`](crate::kernels::joint::damage_class): >= 0.75 tensile, <= 0.25 shear,
/// mixed between).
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
    /// connected pieces of triangles held together by unbroken joints
    pub fragments: usize,
    /// the inputs held over the last step: platen velocity [m s-1] and friction [1]
    pub platen_velocity: f64,
    pub platen_friction: f64,
    /// the confining pressure held over the last step [Pa]
    #[serde(default)]
    pub confining_pressure: f64,
    /// axial stress less the confining pressure [Pa]
    #[serde(default)]
    pub deviatoric_stress: f64,
    /// the specimen's width change at mid-height over its width at rest, compression
    /// positive as the axial strain (a bulging specimen reads negative): the lateral
    /// gauge's span ([`Model::lateral_gauge`](crate::setup::model::Model::lateral_gauge))
    /// [1]
    #[serde(default)]
    pub lateral_strain: f64,
    /// the in-plane (area) strain, axial + lateral, compression positive [1]
    #[serde(default)]
    pub volumetric_strain: f64,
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
    /// stored in the contact and platen normal penalties: Munjiza's potential of every
    /// overlapping pair, `p_c` times the integral of both triangles' potentials over their
    /// overlap (`contact::overlap_potential`), plus the platen springs; never negative
    pub contact: f64,
    /// released by joint damage: softening and breakage (never negative; zero until a
    /// joint softens)
    pub fracture: f64,
    /// the rest of the joints' work: absorbed, neither stored nor released by damage. The
    /// Mohr-Coulomb coupling (the shear strength follows the normal stress, so the
    /// pre-peak law derives from no potential) and the time integration of the joint
    /// power; either sign
    #[serde(default)]
    pub joint_coupling: f64,
    /// the rest of the contact forces' normal work: absorbed, not stored in the contact
    /// potential. Munjiza's distributed-potential force is the potential's gradient for
    /// rigid motions only (the target's reaction acts at material points of a deforming
    /// triangle), plus the time integration of the contact power; either sign
    #[serde(default)]
    pub contact_residual: f64,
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
        let rhs = self.stored()
            + self.fracture
            + self.joint_coupling
            + self.contact_residual
            + self.friction
            + self.damping;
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

/// Wall time spent in each stage of the step (enabled with [`Solver::set_stage_timing`](crate::solver::Solver::set_stage_timing)).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct StageTimes {
    /// (stage name, total seconds)
    pub stages: Vec<(String, f64)>,
    /// steps timed
    pub steps: u64,
}
