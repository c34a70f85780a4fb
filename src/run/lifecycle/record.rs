//! The run's record: what a run was started with (the case as run, its file and text, the
//! state file to save at the end), written to `checkpoint.json` at the start and into every
//! checkpoint (section [`SECTION_RUN`]), so that a resume rebuilds the run from it and
//! refuses a checkpoint of another run.

use super::LifecycleError;
use crate::run::checkpoint;
use crate::setup::case::Case;
use std::path::{Path, PathBuf};

/// The checkpoint sections: the run's record, the solver's saved state, the loop's state
/// ([`DriverState`](crate::run::DriverState)) and `result.nc`'s writer state.
pub const SECTION_RUN: &str = "run";
pub const SECTION_SOLVER: &str = "solver";
pub const SECTION_DRIVER: &str = "driver";
pub const SECTION_RESULT: &str = "result_nc";

/// What a checkpoint holds of the command line, to rebuild the run on `--resume`.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct RunRecord {
    pub case_path: PathBuf,
    pub case_text: String,
    /// the case as run: the file with the command line's overrides applied
    pub case: Case,
    pub save_state: Option<PathBuf>,
}

impl RunRecord {
    /// The record of a run of `case` (the file `case_path` with the overrides applied),
    /// with the file's text as it is now (empty when it does not read), saving the state at
    /// the end to `save_state`.
    pub fn new(case_path: &Path, case: Case, save_state: Option<PathBuf>) -> RunRecord {
        RunRecord {
            case,
            case_text: std::fs::read_to_string(case_path).unwrap_or_default(),
            case_path: case_path.to_path_buf(),
            save_state,
        }
    }

    /// The record of the run in `dir`: its [`checkpoint::RECORD`], else (written by
    /// another fdem, or removed) the record in the first checkpoint that reads.
    pub fn of_run_in(dir: &Path) -> Result<RunRecord, LifecycleError> {
        let record = dir.join(checkpoint::RECORD);
        if record.exists() {
            let text = std::fs::read(&record).map_err(|source| LifecycleError::ReadRecord {
                path: record.clone(),
                source,
            })?;
            serde_json::from_slice(&text).map_err(|source| LifecycleError::BadRecord {
                path: record,
                source,
            })
        } else {
            let (ck, file) = checkpoint::read_first(dir)?;
            serde_json::from_slice(ck.require(SECTION_RUN, &file)?).map_err(|source| {
                LifecycleError::BadCheckpointRecord {
                    path: file.clone(),
                    source,
                }
            })
        }
    }

    /// Refuse `case` (the file `path` with its overrides) as the case of this record, the
    /// run in `dir`, unless they are the same case ([`checkpoint::case_fingerprint`]).
    pub fn check_case(&self, dir: &Path, path: &Path, case: &Case) -> Result<(), LifecycleError> {
        let (mine, theirs) = (
            checkpoint::case_fingerprint(case),
            checkpoint::case_fingerprint(&self.case),
        );
        if mine == theirs {
            return Ok(());
        }
        Err(LifecycleError::AnotherCase {
            dir: dir.to_path_buf(),
            run: Box::new(self.clone()),
            given: path.to_path_buf(),
            given_fingerprint: mine,
            run_fingerprint: theirs,
        })
    }

    /// Write the record into `out` as [`checkpoint::RECORD`] (atomically: a temporary
    /// file, then a rename).
    pub fn write(&self, out: &Path) -> Result<(), LifecycleError> {
        let path = out.join(checkpoint::RECORD);
        let tmp = out.join(format!("{}.tmp", checkpoint::RECORD));
        let text = serde_json::to_string_pretty(self).map_err(LifecycleError::Record)?;
        std::fs::write(&tmp, text + "\n")
            .and_then(|()| std::fs::rename(&tmp, &path))
            .map_err(|source| LifecycleError::WriteRecord { path, source })
    }

    /// The record as a checkpoint holds it (section [`SECTION_RUN`]).
    pub fn to_section(&self) -> Result<Vec<u8>, LifecycleError> {
        serde_json::to_vec(self).map_err(LifecycleError::Record)
    }
}
