//! The run driver: advance a [`Solver`](crate::solver::Solver) sample by sample under a
//! case's stop rule, record the scalar series, and reduce it to a [`Summary`] (peak stress,
//! secant modulus, tensile strength, broken joints, energy balance, throughput).
//!
//! Its rooms, each using only those before it and the types here:
//!
//! - [`series`]: one sample of the scalar series ([`SeriesRow`]) and `series.csv`
//!   ([`SeriesWriter`], [`read_series_csv`]);
//! - [`summary`]: the summary arithmetic in small pure functions ([`find_peak`],
//!   [`secant_modulus`], [`brazilian_tensile_strength`], [`PostPeakDetector`],
//!   [`summarize`]) that can be tested on synthetic series without a solver, and
//!   `summary.json`;
//! - [`timing`]: the run's time axis: the sample interval, the estimated stop time, the
//!   next communication point, the stop rules in order, the progress;
//! - [`run_loop`]: the loop itself ([`run`], [`run_with_checkpoints`], [`resume`]) and
//!   its own state at a sample ([`DriverState`]).
//!
//! Everything public is re-exported here (`run::driver::X`) and in [`crate::run`].

pub mod run_loop;
pub mod series;
pub mod summary;
pub mod timing;

pub use run_loop::*;
pub use series::*;
pub use summary::*;
pub use timing::*;

use serde::Serialize;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use crate::setup::case::Case;
use crate::solver::records::SolverError;

/// Default hard bound on the steps of one run.
pub const DEFAULT_MAX_STEPS: u64 = 1_000_000_000;

/// Errors of the run driver.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The case cannot be run as given (e.g. it would never stop).
    #[error("cannot run this case: {0}")]
    InvalidCase(String),
    /// The solver failed; `partial` holds everything computed before the failure (its
    /// summary has stop reason [`StopReason::SolverError`]).
    #[error("solver failed: {source}")]
    Solver {
        #[source]
        source: SolverError,
        partial: Box<RunOutcome>,
    },
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// The sample callback (an output writer) failed; `partial` holds everything computed
    /// up to and including the sample it failed on (stop reason
    /// [`StopReason::OutputError`]).
    #[error("output failed: {message}")]
    Output {
        message: String,
        partial: Box<RunOutcome>,
    },
    /// A series file could not be parsed.
    #[error("{path}:{line}: {message}")]
    Parse {
        path: PathBuf,
        line: usize,
        message: String,
    },
}

impl RunError {
    fn io(path: &Path, source: std::io::Error) -> RunError {
        RunError::Io {
            path: path.to_path_buf(),
            source,
        }
    }
}

/// Why a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    /// the case's `end_time` was reached
    EndTime,
    /// the axial strain reached the case's `end_axial_strain`
    EndAxialStrain,
    /// the axial stress dropped below `post_peak_fraction` of its peak
    PostPeak,
    /// the stop flag was set (Ctrl-C)
    Interrupted,
    /// the hard step bound was exceeded
    StepLimit,
    /// the solver returned an error
    SolverError,
    /// writing the output failed
    OutputError,
    /// the FMI master ended the simulation (`fmi2Terminate` / `fmi3Terminate`)
    Terminated,
}

impl StopReason {
    pub fn as_str(&self) -> &'static str {
        match self {
            StopReason::EndTime => "end_time",
            StopReason::EndAxialStrain => "end_axial_strain",
            StopReason::PostPeak => "post_peak",
            StopReason::Interrupted => "interrupted",
            StopReason::StepLimit => "step_limit",
            StopReason::SolverError => "solver_error",
            StopReason::OutputError => "output_error",
            StopReason::Terminated => "terminated",
        }
    }
}

impl std::fmt::Display for StopReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// How to run.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// interval of the series [s]; 0 = automatic (about [`AUTO_SAMPLES`] samples up to the
    /// estimated stop time, see [`estimated_stop_time`])
    pub series_interval: f64,
    /// set (e.g. by a Ctrl-C handler) to stop after the current sample
    pub stop: Arc<AtomicBool>,
    /// hard bound on the solver's step count; exceeding it stops with [`StopReason::StepLimit`]
    pub max_steps: u64,
    /// wall time between checkpoints ([`run_with_checkpoints`], [`resume`]); `None`: none
    /// but the one at a stop by the stop flag
    pub checkpoint_every: Option<std::time::Duration>,
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions {
            series_interval: 0.0,
            stop: Arc::new(AtomicBool::new(false)),
            max_steps: DEFAULT_MAX_STEPS,
            checkpoint_every: None,
        }
    }
}

impl RunOptions {
    /// Options with the case's `output.series_interval`.
    pub fn for_case(case: &Case) -> RunOptions {
        RunOptions {
            series_interval: case.output.series_interval,
            ..RunOptions::default()
        }
    }
}

/// The result of a run.
#[derive(Debug, Clone)]
pub struct RunOutcome {
    pub series: Vec<SeriesRow>,
    pub reason: StopReason,
    pub summary: Summary,
}

#[cfg(test)]
mod tests;
