//! `fdem`: a 2-D combined finite-discrete element (FDEM) solver for rock fracture.
//!
//! See `ARCHITECTURE.md` for the stage list of one step and the module map.

pub mod case;
pub mod mesh;
pub mod run;
pub mod solver;

pub use case::Case;
pub use solver::{BreakEvent, BrokenCounts, Energies, Observables, SolverError, StageTimes};
