//! `fdem`: a 2-D combined finite-discrete element (FDEM) solver for rock fracture.
//!
//! See `ARCHITECTURE.md` for the stage list of one step and the module map.

pub mod case;
pub mod contact;
pub mod energy;
pub mod joint;
pub mod mesh;
pub mod meshutil;
pub mod model;
pub mod output;
pub mod run;
pub mod solver;
pub mod stability;
pub mod state;
pub mod step;
pub mod triangle;

pub use case::Case;
pub use solver::{
    BreakEvent, BrokenCounts, CrackLengths, Energies, Observables, Solver, SolverError, StageTimes,
};
pub use state::{NodeConstraint, State};
