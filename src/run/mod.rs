//! A run: the driver that advances a solver sample by sample to a case's stop rule and
//! reduces its series to a summary (`series.csv`, `summary.json`), and `result.nc`, the
//! full fields. Uses the solver and the set-up layer; the CLI and the FMU sit on top.
//!
//! Inside: `checkpoint` (the checkpoint file of a run), `driver`, then `output` (which
//! takes the driver's series rows and summary).

pub mod checkpoint;
pub mod driver;
pub mod lifecycle;
pub mod output;

pub use driver::*;
