//! A run: the driver that advances a solver sample by sample to a case's stop rule and
//! reduces its series to a summary (`series.csv`, `summary.json`), `result.nc`, the full
//! fields, and the lifecycle of a run in its folder (started or resumed, run with its
//! checkpoints, concluded). Uses the solver and the set-up layer; the CLI and the FMU sit
//! on top.
//!
//! Inside: `checkpoint` (the checkpoint file of a run), `driver` (its `series`, `summary`,
//! `timing` and `run_loop`), `output` (which takes the driver's series rows and summary),
//! then `lifecycle` (the run's record and its session, on all three).

pub mod checkpoint;
pub mod driver;
pub mod lifecycle;
pub mod output;

pub use driver::*;
