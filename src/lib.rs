//! `fdem`: a 2-D combined finite-discrete element (FDEM) solver for rock fracture.
//!
//! The folders are the layers, each using only those below it (`ARCHITECTURE.md` has the
//! stage list of one step and the call chain):
//!
//! - [`kernels`]: the pure laws of one triangle, joint and contact pair;
//! - [`setup`]: the case file, the mesher, the immutable model and its stable step;
//! - [`solver`]: the evolving state, one step, the energy account, and [`Solver`];
//! - [`run`]: the run driver (`series.csv`, `summary.json`), `result.nc`, and a run's
//!   lifecycle in its folder (record, checkpoints, resume).
//!
//! The CLI (`src/bin/fdem/`) and the FMU (crate `fdem-fmu`) are on top.

pub mod kernels;
pub mod run;
pub mod setup;
pub mod solver;

pub use setup::case::Case;
pub use solver::records::{
    BreakEvent, BrokenCounts, CrackLengths, Energies, Observables, SolverError, StageTimes,
};
pub use solver::state::{NodeConstraint, State};
pub use solver::Solver;
