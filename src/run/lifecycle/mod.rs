//! The lifecycle of a run in its folder, as `fdem run` lives it: started (the folder
//! checked and made, the run's record written), or resumed (the record read back, the last
//! good checkpoint loaded, `series.csv` and `result.nc` taken up at it); run with its
//! outputs and its checkpoints wired to the loop; concluded (`summary.json`, `result.nc`
//! finished, the state saved, the checkpoints removed).
//!
//! Its rooms: [`record`] (the run's record, [`RunRecord`], and the checkpoint's section
//! names) and [`session`] (a run of a record in a folder, [`Session`], step by step).
//!
//! Library code: it prints nothing and installs no signal handler. What a caller shows
//! comes back as values (the checkpoints refused on a resume, the checkpoints written, the
//! summary) and as typed errors ([`LifecycleError`]) that name the file and the problem;
//! a stop is asked for through [`RunOptions::stop`](super::RunOptions::stop), which the
//! caller sets (the CLI from its signal handler).

pub mod record;
pub mod session;

pub use record::{RunRecord, SECTION_DRIVER, SECTION_RESULT, SECTION_RUN, SECTION_SOLVER};
pub use session::{CheckpointStats, Concluded, Outputs, Resumed, RunEnd, Session};

use super::checkpoint::CheckpointError;
use super::driver::{RunError, Summary};
use super::output::{OutputError, WriterStats};
use crate::solver::records::SolverError;
use std::path::PathBuf;

/// Why a step of a run's lifecycle failed: the file and the problem, in the words the CLI
/// prints (`fdem run` shows the error with its sources, `{:#}`).
#[derive(Debug, thiserror::Error)]
pub enum LifecycleError {
    /// A resume refused: there is nothing to resume from, or not this run (the checkpoints
    /// all refused, the record unreadable, another case given). `fdem run --resume` exits
    /// with 66 (EX_NOINPUT) on it: start the run again.
    #[error("cannot resume the run of {}", dir.display())]
    NotResumable {
        dir: PathBuf,
        #[source]
        source: Box<dyn std::error::Error + Send + Sync + 'static>,
    },
    /// The output folder holds an earlier run (the message names the folder, the files and
    /// how to go on).
    #[error("{0}")]
    Occupied(String),
    #[error("cannot create the output directory {}", path.display())]
    CreateOutput {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("cannot create {}", path.display())]
    CreateFolder {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// The run's record does not serialise.
    #[error("cannot record the run")]
    Record(#[source] serde_json::Error),
    #[error("cannot write {}", path.display())]
    WriteRecord {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("cannot read {}", path.display())]
    ReadRecord {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// `checkpoint.json` does not read.
    #[error("{}: the run record does not read", path.display())]
    BadRecord {
        path: PathBuf,
        #[source]
        source: serde_json::Error,
    },
    /// The run record of a checkpoint (its section `run`) does not read.
    #[error("{}: its run record does not read", path.display())]
    BadCheckpointRecord {
        path: PathBuf,
        #[source]
        source: serde_json::Error,
    },
    /// The case given to a resume is not the case of the run in the folder.
    #[error(
        "{} is the run of another case: it ran {} ({}, element size {:e} m), and {} with \
         these flags is another case (fingerprint {:016x}, the run's {:016x})",
        dir.display(),
        run.case_path.display(),
        run.case.title,
        run.case.mesh.element_size,
        given.display(),
        given_fingerprint,
        run_fingerprint
    )]
    AnotherCase {
        dir: PathBuf,
        /// the record of the run in `dir`
        run: Box<RunRecord>,
        /// the case file given
        given: PathBuf,
        given_fingerprint: u64,
        run_fingerprint: u64,
    },
    #[error("cannot set up the model of {}", path.display())]
    Model {
        path: PathBuf,
        #[source]
        source: SolverError,
    },
    #[error("{}: the solver state does not load", path.display())]
    SolverState {
        path: PathBuf,
        #[source]
        source: SolverError,
    },
    #[error("{}: the driver state does not read", path.display())]
    BadDriverState {
        path: PathBuf,
        #[source]
        source: bincode::Error,
    },
    /// A checkpoint of a run that writes `result.nc` without the writer's state.
    #[error("{}: no result.nc state in it", path.display())]
    NoResultState { path: PathBuf },
    #[error(transparent)]
    Checkpoint(#[from] CheckpointError),
    #[error(transparent)]
    Run(#[from] RunError),
    #[error(transparent)]
    Output(#[from] OutputError),
    /// `series.csv` could not be written (the run stopped at the sample it failed on).
    #[error("cannot write the series")]
    Series(#[source] RunError),
    /// An output (`result.nc`, a checkpoint) failed during the run: what was written so far
    /// is kept, with the summary of the samples so far.
    #[error(
        "{message}; the run stopped at t = {:e} s, and the series, the summary and the \
         frames written so far are in {}{}",
        partial.summary.end_time_s,
        out.display(),
        if *checkpoint_kept {
            " (with the last checkpoint: free the space and `fdem run --resume` it)"
        } else {
            ""
        }
    )]
    OutputFailed {
        message: String,
        out: PathBuf,
        /// the folder holds a checkpoint to resume from
        checkpoint_kept: bool,
        partial: Box<Partial>,
    },
    /// The solver failed during the run: the series and the summary so far are written,
    /// and `result.nc` finished with them.
    #[error(
        "the solver failed at t = {:e} s: {error}; the series and summary so far are in {}",
        partial.summary.end_time_s,
        out.display()
    )]
    SolverFailed {
        error: SolverError,
        out: PathBuf,
        partial: Box<Partial>,
    },
    #[error("cannot save the solver state")]
    SaveState(#[source] SolverError),
    #[error("cannot write the state file {}", path.display())]
    WriteState {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
}

impl LifecycleError {
    /// The refusal of the resume of the run of `dir`, for `why`.
    pub fn not_resumable(
        dir: impl Into<PathBuf>,
        why: impl Into<Box<dyn std::error::Error + Send + Sync + 'static>>,
    ) -> LifecycleError {
        LifecycleError::NotResumable {
            dir: dir.into(),
            source: why.into(),
        }
    }

    /// Whether this is a refused resume ([`LifecycleError::NotResumable`]).
    pub fn is_not_resumable(&self) -> bool {
        matches!(self, LifecycleError::NotResumable { .. })
    }

    /// What a run that failed on its way kept
    /// ([`LifecycleError::OutputFailed`], [`LifecycleError::SolverFailed`]).
    pub fn partial(&self) -> Option<&Partial> {
        match self {
            LifecycleError::OutputFailed { partial, .. }
            | LifecycleError::SolverFailed { partial, .. } => Some(partial),
            _ => None,
        }
    }
}

/// What a run that failed on its way kept: the summary of its samples so far (in
/// `summary.json`), and `result.nc` when it was finished with them (the path and the
/// writer's statistics).
#[derive(Debug, Clone)]
pub struct Partial {
    pub summary: Summary,
    pub result_nc: Option<(PathBuf, WriterStats)>,
}

#[cfg(test)]
mod tests;
