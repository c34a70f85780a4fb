//! The instance's files in `output_dir`: `result.nc` (created at the end of
//! initialization, a series row and maybe a frame whenever one is due, closed with the
//! run's summary) and `summary.json`.

use super::phase::{Refusal, Res};
use super::specimen::Running;
use super::Instance;
use crate::log::Category;
use crate::status::Status;
use fdem::run::output::{CaseSource, ResultOptions, ResultWriter};
use fdem::run::{self, ModelInfo, SeriesRow, StopReason, SummaryInputs};
use std::path::PathBuf;

impl Instance {
    /// Create `output_dir/result.nc` and record the first row.
    pub(super) fn open_output(&mut self) -> Res {
        let dir = self.params.output_dir.clone();
        let field_interval = self.params.field_interval;
        let overwrite = self.params.overwrite;
        let Some(r) = self.running.as_mut() else {
            return Ok(());
        };
        if dir.is_empty() || r.writer.is_some() {
            return Ok(());
        }
        let dir = PathBuf::from(dir);
        if !overwrite {
            if let Some(m) = fdem::run::output::refuse_overwrite(&dir, "set overwrite = true") {
                return Err(Refusal::error(format!("output_dir: {m}")));
            }
        }
        std::fs::create_dir_all(&dir).map_err(|e| {
            Refusal::error(format!("output_dir: cannot create {}: {e}", dir.display()))
        })?;
        let mut case = r.case.clone();
        if field_interval > 0.0 {
            case.output.frame_interval = field_interval;
        }
        let opts =
            ResultOptions::for_case(&case, r.record_interval, run::estimated_stop_time(&case));
        let source = CaseSource {
            path: r.case_path.display().to_string(),
            text: std::fs::read_to_string(&r.case_path).unwrap_or_default(),
        };
        let path = dir.join("result.nc");
        // every call that touches the solver runs in the instance's pool: work outside
        // it would start rayon's global pool, whose threads outlive FreeInstance
        let solver = &r.solver;
        let writer = r
            .pool
            .install(|| ResultWriter::create(&path, solver, opts, &source))
            .map_err(|e| Refusal::error(format!("output_dir: {e}")))?;
        r.writer = Some(writer);
        r.summary_path = Some(dir.join("summary.json"));
        self.log.log(
            Status::Ok,
            Category::Events,
            &format!("writing {}", path.display()),
        );
        match Self::record(r, true) {
            Some(w) => Err(Refusal {
                status: Status::Warning,
                message: w,
            }),
            None => Ok(()),
        }
    }

    /// After a step: record a row when one is due. Warning when the file stopped
    /// growing (the step was taken).
    pub(super) fn record_step(&mut self, function: &str) -> Res {
        let Some(r) = self.running.as_mut() else {
            return Ok(());
        };
        match Self::record(r, false) {
            // the step was taken; Warning tells the master the file stopped growing
            Some(w) => Err(Refusal {
                status: Status::Warning,
                message: format!("{function}: {w}"),
            }),
            None => Ok(()),
        }
    }

    /// Record a series row (and maybe a frame) when one is due. Gives the message when
    /// the NetCDF output failed and stopped (the simulation goes on without it).
    fn record(r: &mut Running, force: bool) -> Option<String> {
        let t = r.solver.time();
        r.writer.as_ref()?;
        let due = t > r.last_recorded
            && (force || t >= r.last_recorded + r.record_interval * (1.0 - 1e-9));
        if !due {
            return None;
        }
        let solver = &r.solver;
        let row = r
            .pool
            .install(|| SeriesRow::new(&solver.observables(), &solver.energies()));
        r.last_recorded = t;
        r.rows.push(row);
        let pool = &r.pool;
        let failed = match r.writer.as_mut() {
            Some(w) => pool.install(|| w.sample(solver, &row)).err(),
            None => None,
        };
        // keep simulating; the file keeps every frame written before
        failed.map(|e| {
            r.writer = None;
            format!("NetCDF output stopped: {e}; the simulation goes on without it")
        })
    }

    /// Record the last row, close `result.nc` with the run's summary, write
    /// `summary.json`.
    pub(super) fn close_output(&mut self, reason: StopReason) -> Res {
        let Some(r) = self.running.as_mut() else {
            return Ok(());
        };
        if let Some(w) = Self::record(r, true) {
            self.log.log(Status::Warning, Category::Warning, &w);
            return Ok(());
        }
        let Some(writer) = r.writer.take() else {
            return Ok(());
        };
        let solver = &r.solver;
        let (energies, info) = r
            .pool
            .install(|| (solver.energies(), ModelInfo::of(solver)));
        let steps = solver.state().steps;
        let summary = run::summarize(
            &r.rows,
            &SummaryInputs {
                case: &r.case,
                model: &info,
                reason,
                final_energies: energies,
                steps,
                wall_time_s: r.started.elapsed().as_secs_f64(),
                // the master drives the confining pressure: no hydrostatic stage of the FMU's
                hydrostatic_end: None,
                first_breaks: solver.break_events(),
            },
        );
        let path = writer.path().to_path_buf();
        let stats = r
            .pool
            .install(|| writer.finish(solver, Some(&summary)))
            .map_err(|e| Refusal::error(format!("closing {}: {e}", path.display())))?;
        if let Some(p) = &r.summary_path {
            run::write_summary_json(p, &summary)
                .map_err(|e| Refusal::error(format!("writing {}: {e}", p.display())))?;
        }
        self.log.log(
            Status::Ok,
            Category::Events,
            &format!(
                "closed {} ({} frames, {} series rows, {} events)",
                path.display(),
                stats.frames,
                stats.series_rows,
                stats.events
            ),
        );
        Ok(())
    }
}
