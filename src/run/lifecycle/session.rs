//! A run of a [`RunRecord`] in its folder, step by step: [`Session::start`] (a new run)
//! or [`Session::resume`] (a stopped one); [`Session::build_solver`]; the outputs opened
//! ([`Session::create_outputs`], or [`Session::load_checkpoint`] then
//! [`Session::restore`]; [`Session::open`] does either); [`Session::run`] (the loop
//! with `series.csv`, `result.nc` and the checkpoints wired to it);
//! [`Session::conclude`]; [`Session::remove_checkpoints`] once a finished run is
//! reported. Every step that touches the solver runs inside the rayon pool the caller
//! gives the run.

use super::record::{SECTION_DRIVER, SECTION_RESULT, SECTION_RUN, SECTION_SOLVER};
use super::{LifecycleError, Partial, RunRecord};
use crate::run::checkpoint::{self, Identity, Loaded};
use crate::run::driver::{
    self, estimated_stop_time, sample_interval, write_summary_json, DriverState, RunError,
    RunOptions, RunOutcome, SeriesRow, SeriesWriter, StopReason, Summary,
};
use crate::run::output::{self, CaseSource, ResultOptions, ResultWriter, WriterStats};
use crate::setup::case::Case;
use crate::solver::records::{Observables, SolverError};
use crate::solver::Solver;
use std::cell::RefCell;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

/// A run of a record in its output folder (see the module docs for its steps).
#[derive(Debug)]
pub struct Session {
    record: RunRecord,
    out: PathBuf,
    opts: RunOptions,
    resuming: bool,
}

/// The outputs of a run, open at its start or at the checkpoint it resumes from.
#[derive(Debug)]
pub struct Outputs {
    series: SeriesWriter,
    result_nc: Option<ResultWriter>,
    identity: Identity,
    /// the run's record as the checkpoints hold it
    record: Vec<u8>,
    resumed: Option<Resumed>,
}

impl Outputs {
    /// Where a resume goes on from (`None` on a new run).
    pub fn resumed(&self) -> Option<&Resumed> {
        self.resumed.as_ref()
    }
}

/// The checkpoint a resume goes on from.
#[derive(Debug)]
pub struct Resumed {
    /// the checkpoint file
    pub file: PathBuf,
    /// the newer checkpoints refused, each with its reason
    pub refused: Vec<checkpoint::CheckpointError>,
    /// the loop's state at the checkpoint
    pub state: DriverState,
}

/// Checkpoints written by a run: how many, the last one's size and the time they took.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct CheckpointStats {
    pub written: usize,
    pub last_bytes: u64,
    /// [s]
    pub seconds: f64,
}

impl CheckpointStats {
    fn add(&mut self, bytes: u64, seconds: f64) {
        self.written += 1;
        self.last_bytes = bytes;
        self.seconds += seconds;
    }
}

/// What a run left to conclude: its result, a `series.csv` write error, `result.nc`'s
/// writer and its checkpoints.
#[derive(Debug)]
pub struct RunEnd {
    pub result: Result<RunOutcome, RunError>,
    pub write_error: Option<RunError>,
    pub result_nc: Option<ResultWriter>,
    pub checkpoints: CheckpointStats,
}

/// How a run ended that did not fail ([`Session::conclude`]).
#[derive(Debug)]
pub enum Concluded {
    /// By a stop rule: `summary.json` written, `result.nc` finished (the path and its
    /// writer's statistics), the state saved (where) when the record asks for it.
    Finished {
        summary: Summary,
        result_nc: Option<(PathBuf, WriterStats)>,
        state_saved: Option<PathBuf>,
        checkpoints: CheckpointStats,
    },
    /// By the stop flag, at a sample with its checkpoint: `summary.json` written
    /// (`interrupted`), `result.nc` closed as synced at the checkpoint, the checkpoints
    /// kept: the run can be resumed.
    Stopped {
        summary: Summary,
        checkpoints: CheckpointStats,
    },
}

impl Session {
    /// A new run of `record` into `out`: the folder checked before any meshing or stepping
    /// (one holding an earlier run is refused without `overwrite`; with it, the earlier
    /// run's checkpoints are removed) and made, the folder of the state file made, and the
    /// record written (`checkpoint.json`).
    pub fn start(
        record: RunRecord,
        out: &Path,
        overwrite: bool,
        opts: RunOptions,
    ) -> Result<Session, LifecycleError> {
        prepare_outputs(out, overwrite, record.save_state.as_deref())?;
        record.write(out)?;
        Ok(Session {
            record,
            out: out.to_path_buf(),
            opts,
            resuming: false,
        })
    }

    /// The resume of the stopped run of `dir`, whose record is `record`
    /// ([`RunRecord::of_run_in`]).
    pub fn resume(record: RunRecord, dir: &Path, opts: RunOptions) -> Session {
        Session {
            record,
            out: dir.to_path_buf(),
            opts,
            resuming: true,
        }
    }

    pub fn record(&self) -> &RunRecord {
        &self.record
    }

    /// The case as run.
    pub fn case(&self) -> &Case {
        &self.record.case
    }

    /// The run's folder.
    pub fn out(&self) -> &Path {
        &self.out
    }

    pub fn options(&self) -> &RunOptions {
        &self.opts
    }

    /// The flag that stops the run at its next sample, with a checkpoint.
    pub fn stop_flag(&self) -> Arc<AtomicBool> {
        self.opts.stop.clone()
    }

    /// Whether this session resumes a stopped run.
    pub fn is_resume(&self) -> bool {
        self.resuming
    }

    /// The solver of the case as run (meshed, at its start).
    pub fn build_solver(&self) -> Result<Solver, LifecycleError> {
        // a mesh file is found from the case file, as when the run started
        let mut case = self.record.case.clone();
        crate::setup::gmsh::locate(&mut case, &self.record.case_path);
        Solver::new(&case).map_err(|source| LifecycleError::Model {
            path: self.record.case_path.clone(),
            source,
        })
    }

    /// The outputs of the run on `solver`: for a new run, created
    /// ([`Session::create_outputs`]); for a resume, at the last good checkpoint
    /// ([`Session::load_checkpoint`], [`Session::restore`]), the newer ones refused
    /// ([`Outputs::resumed`]).
    pub fn open(&self, solver: &mut Solver) -> Result<Outputs, LifecycleError> {
        if !self.resuming {
            return self.create_outputs(solver);
        }
        let loaded = self.load_checkpoint(solver)?;
        self.restore(solver, loaded)
    }

    /// A new run's outputs: `series.csv` and, when the case writes it, `result.nc`.
    pub fn create_outputs(&self, solver: &Solver) -> Result<Outputs, LifecycleError> {
        let case = &self.record.case;
        let series = SeriesWriter::create(&self.out.join("series.csv"))?;
        let result_nc = if case.output.netcdf {
            let ropts = self.result_options()?;
            Some(ResultWriter::create(
                &self.out.join("result.nc"),
                solver,
                ropts,
                &self.case_source(),
            )?)
        } else {
            None
        };
        self.outputs(solver, series, result_nc, None)
    }

    /// The last good checkpoint of a resumed run for `solver`'s mesh, and why any newer one
    /// was refused (a resume goes back further than its last checkpoint then).
    pub fn load_checkpoint(&self, solver: &Solver) -> Result<Loaded, LifecycleError> {
        let identity = Identity::of_run(&self.record.case, solver);
        checkpoint::load_latest(&self.out, &identity).map_err(|e| self.not_resumable(e.into()))
    }

    /// A resumed run's outputs at the checkpoint `loaded`: the solver's state loaded into
    /// `solver`, the loop's state read, `result.nc` reopened at the checkpoint and
    /// `series.csv` written again with the checkpoint's rows.
    pub fn restore(&self, solver: &mut Solver, loaded: Loaded) -> Result<Outputs, LifecycleError> {
        let (series, result_nc, state) = self
            .restore_from(solver, &loaded)
            .map_err(|e| self.not_resumable(e))?;
        let resumed = Resumed {
            file: loaded.file,
            refused: loaded.refused,
            state,
        };
        self.outputs(solver, series, result_nc, Some(resumed))
    }

    /// The outputs and the loop's state of [`Session::restore`].
    fn restore_from(
        &self,
        solver: &mut Solver,
        loaded: &Loaded,
    ) -> Result<(SeriesWriter, Option<ResultWriter>, DriverState), LifecycleError> {
        let (ck, file) = (&loaded.checkpoint, &loaded.file);
        solver
            .load_state(ck.require(SECTION_SOLVER, file)?)
            .map_err(|source| LifecycleError::SolverState {
                path: file.clone(),
                source,
            })?;
        let state =
            DriverState::decode(ck.require(SECTION_DRIVER, file)?, &self.record.case.loading)
                .map_err(|source| LifecycleError::BadDriverState {
                    path: file.clone(),
                    source,
                })?;
        let result_nc = match (self.record.case.output.netcdf, ck.section(SECTION_RESULT)) {
            (false, _) => None,
            (true, None) => return Err(LifecycleError::NoResultState { path: file.clone() }),
            (true, Some(bytes)) => {
                let ropts = self.result_options()?;
                Some(ResultWriter::resume(
                    &self.out.join("result.nc"),
                    solver,
                    ropts,
                    &self.case_source(),
                    bytes,
                )?)
            }
        };
        // series.csv again: the checkpoint's rows, then the new ones
        let mut series = SeriesWriter::create(&self.out.join("series.csv"))?;
        for row in &state.series {
            series.write_row(row)?;
        }
        Ok((series, result_nc, state))
    }

    fn outputs(
        &self,
        solver: &Solver,
        series: SeriesWriter,
        result_nc: Option<ResultWriter>,
        resumed: Option<Resumed>,
    ) -> Result<Outputs, LifecycleError> {
        Ok(Outputs {
            series,
            result_nc,
            identity: Identity::of_run(&self.record.case, solver),
            record: self.record.to_section()?,
            resumed,
        })
    }

    /// Run `solver` from the start or the checkpoint of `outputs` to the stop: every
    /// sample to `series.csv` and `result.nc`, then to `progress`; a checkpoint every
    /// `checkpoint_every` of wall time and at a stop by the flag. A row that cannot be
    /// written to `series.csv` sets the stop flag (no point simulating what cannot be
    /// recorded) and comes back in [`RunEnd::write_error`].
    pub fn run(
        &self,
        solver: &mut Solver,
        outputs: Outputs,
        progress: &mut dyn FnMut(&Solver, &SeriesRow, &Observables),
    ) -> RunEnd {
        let Outputs {
            mut series,
            result_nc,
            identity,
            record,
            resumed,
        } = outputs;
        let result_nc = RefCell::new(result_nc);
        let mut checkpoints = CheckpointStats::default();
        let stop = self.opts.stop.clone();
        let mut write_error: Option<RunError> = None;
        let mut on_sample = |solver: &Solver, row: &SeriesRow, obs: &Observables| {
            if write_error.is_none() {
                if let Err(e) = series.write_row(row) {
                    write_error = Some(e);
                    // no point simulating what cannot be recorded
                    stop.store(true, Ordering::SeqCst);
                }
            }
            if let Some(w) = result_nc.borrow_mut().as_mut() {
                w.sample(solver, row).map_err(|e| e.to_string())?;
            }
            progress(solver, row, obs);
            Ok(())
        };
        let mut on_checkpoint = |solver: &Solver, st: &DriverState| {
            let t0 = Instant::now();
            let ck = checkpoint::Checkpoint {
                identity: identity.clone(),
                sections: sections(&record, solver, st, &result_nc)?,
            };
            let bytes = checkpoint::write_atomic(&self.out, &ck).map_err(|e| e.to_string())?;
            checkpoints.add(bytes, t0.elapsed().as_secs_f64());
            Ok(())
        };
        let (case, opts) = (&self.record.case, &self.opts);
        let result = match resumed {
            Some(Resumed { state: st, .. }) => {
                driver::resume(solver, case, opts, st, &mut on_sample, &mut on_checkpoint)
            }
            None => {
                driver::run_with_checkpoints(solver, case, opts, &mut on_sample, &mut on_checkpoint)
            }
        };
        RunEnd {
            result,
            write_error,
            result_nc: result_nc.into_inner(),
            checkpoints,
        }
    }

    /// After the run: `summary.json`, then by how it ended. A stop by the flag with its
    /// checkpoint (and every row written) leaves `result.nc` as synced at the checkpoint,
    /// for the resume ([`Concluded::Stopped`]); otherwise `result.nc` is finished with the
    /// summary, and a failure is an error that says what was kept (an output:
    /// [`LifecycleError::OutputFailed`], before `result.nc` is finished; `series.csv`:
    /// [`LifecycleError::Series`]; the solver: [`LifecycleError::SolverFailed`]); a run
    /// that finished saves its state when the record asks for it
    /// ([`Concluded::Finished`]). The checkpoints are left to
    /// [`Session::remove_checkpoints`].
    pub fn conclude(&self, solver: &Solver, mut end: RunEnd) -> Result<Concluded, LifecycleError> {
        let (outcome, solver_error, output_error) = match end.result {
            Ok(o) => (o, None, None),
            Err(RunError::Solver { source, partial }) => (*partial, Some(source), None),
            Err(RunError::Output { message, partial }) => (*partial, None, Some(message)),
            Err(e) => return Err(e.into()),
        };
        write_summary_json(&self.out.join("summary.json"), &outcome.summary)?;
        if let Some(message) = output_error {
            // the writer has stopped; what it synced stays readable
            drop(end.result_nc.take());
            return Err(LifecycleError::OutputFailed {
                message,
                out: self.out.clone(),
                checkpoint_kept: checkpoint::exists_in(&self.out),
                partial: Box::new(Partial {
                    summary: outcome.summary,
                    result_nc: None,
                }),
            });
        }
        if outcome.reason == StopReason::Interrupted && end.write_error.is_none() {
            // stopped by a signal at a sample with its checkpoint: result.nc is closed as
            // synced at it, without an end frame, for the resume to go on with
            drop(end.result_nc.take());
            return Ok(Concluded::Stopped {
                summary: outcome.summary,
                checkpoints: end.checkpoints,
            });
        }
        let result_nc = match end.result_nc.take() {
            Some(w) => {
                let path = w.path().to_path_buf();
                Some((path, w.finish(solver, Some(&outcome.summary))?))
            }
            None => None,
        };
        if let Some(e) = end.write_error {
            return Err(LifecycleError::Series(e));
        }
        if let Some(error) = solver_error {
            return Err(self.solver_failed(error, outcome.summary, result_nc));
        }
        let state_saved = match &self.record.save_state {
            Some(p) => {
                save_state(solver, p)?;
                Some(p.clone())
            }
            None => None,
        };
        Ok(Concluded::Finished {
            summary: outcome.summary,
            result_nc,
            state_saved,
            checkpoints: end.checkpoints,
        })
    }

    /// Remove the run's checkpoints and its record (a finished run).
    pub fn remove_checkpoints(&self) -> Result<(), LifecycleError> {
        Ok(checkpoint::remove(&self.out)?)
    }

    fn solver_failed(
        &self,
        error: SolverError,
        summary: Summary,
        result_nc: Option<(PathBuf, WriterStats)>,
    ) -> LifecycleError {
        LifecycleError::SolverFailed {
            error,
            out: self.out.clone(),
            partial: Box::new(Partial { summary, result_nc }),
        }
    }

    fn not_resumable(&self, e: LifecycleError) -> LifecycleError {
        LifecycleError::not_resumable(self.out.clone(), e)
    }

    /// `result.nc`'s options for the case.
    fn result_options(&self) -> Result<ResultOptions, LifecycleError> {
        let case = &self.record.case;
        let interval = sample_interval(case, self.opts.series_interval)?;
        Ok(ResultOptions::for_case(
            case,
            interval,
            estimated_stop_time(case),
        ))
    }

    fn case_source(&self) -> CaseSource {
        CaseSource {
            path: self.record.case_path.display().to_string(),
            text: self.record.case_text.clone(),
        }
    }
}

/// The sections of a checkpoint at a sample: the run's record, the solver's state, the
/// loop's state, and `result.nc`'s writer state when it writes one.
fn sections(
    record: &[u8],
    solver: &Solver,
    st: &DriverState,
    result_nc: &RefCell<Option<ResultWriter>>,
) -> Result<Vec<(String, Vec<u8>)>, String> {
    let mut sections = vec![
        (SECTION_RUN.to_string(), record.to_vec()),
        (
            SECTION_SOLVER.to_string(),
            solver.save_state().map_err(|e| e.to_string())?,
        ),
        (
            SECTION_DRIVER.to_string(),
            bincode::serialize(st).map_err(|e| e.to_string())?,
        ),
    ];
    if let Some(w) = result_nc.borrow_mut().as_mut() {
        sections.push((
            SECTION_RESULT.to_string(),
            w.checkpoint(solver).map_err(|e| e.to_string())?,
        ));
    }
    Ok(sections)
}

/// The run's output folder, checked before any meshing or stepping (one holding an earlier
/// run without `overwrite` is refused; with it, the earlier run's checkpoints are removed),
/// and the folder of the state file made.
fn prepare_outputs(
    out: &Path,
    overwrite: bool,
    save_state: Option<&Path>,
) -> Result<(), LifecycleError> {
    if !overwrite {
        let how = if checkpoint::exists_in(out) {
            format!(
                "it has a checkpoint: continue that run with `fdem run --resume {}`, or \
                 pass --overwrite to start again",
                out.display()
            )
        } else {
            "pass --overwrite to replace them".to_string()
        };
        if let Some(m) = output::refuse_overwrite(out, &how) {
            return Err(LifecycleError::Occupied(m));
        }
    }
    std::fs::create_dir_all(out).map_err(|source| LifecycleError::CreateOutput {
        path: out.to_path_buf(),
        source,
    })?;
    checkpoint::remove(out)?;
    let _ = std::fs::remove_file(output::before_resume(&out.join("result.nc")));
    if let Some(p) = save_state {
        if let Some(dir) = p.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|source| LifecycleError::CreateFolder {
                path: dir.to_path_buf(),
                source,
            })?;
        }
    }
    Ok(())
}

/// The solver's state at the end, to `path`.
fn save_state(solver: &Solver, path: &Path) -> Result<(), LifecycleError> {
    let bytes = solver.save_state().map_err(LifecycleError::SaveState)?;
    std::fs::write(path, bytes).map_err(|source| LifecycleError::WriteState {
        path: path.to_path_buf(),
        source,
    })
}
