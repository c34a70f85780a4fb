//! The specimen behind an instance: its parameters ([`Params`]), the case file they name
//! ([`resolve_case`]), the solver built from them with everything that exists once it is
//! built ([`Running`], [`Dynamic`]), and the solver's part of a communication step
//! ([`Instance::advance`]: the substeps, the inputs, the post-peak rule).

use super::phase::{Refusal, Res};
use super::pool::JoinedPool;
use super::Instance;
use crate::log::Category;
use crate::status::Status;
use crate::vars::{self, vr, Start};
use fdem::run::output::ResultWriter;
use fdem::run::{self, PostPeakDetector, SeriesRow};
use fdem::{Case, Energies, Observables, Solver, SolverError};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The parameters (all fixed: set before `ExitInitializationMode`).
#[derive(Debug, Clone, PartialEq)]
pub struct Params {
    pub case: String,
    pub element_size: f64,
    /// `mesh.seed` to use; -1 = the case's
    pub mesh_seed: i32,
    pub output_dir: String,
    pub field_interval: f64,
    pub threads: i32,
    /// replace an earlier run's files in `output_dir`
    pub overwrite: bool,
    /// most solver steps of one communication step
    pub max_substeps: i32,
}

impl Default for Params {
    fn default() -> Params {
        let real = |v: u32| match vars::find(v).map(|v| v.start) {
            Some(Start::Real(x)) => x,
            _ => 0.0,
        };
        Params {
            case: vars::START_CASE.to_string(),
            element_size: real(vr::ELEMENT_SIZE),
            mesh_seed: match vars::find(vr::MESH_SEED).map(|v| v.start) {
                Some(Start::Integer(n)) => n,
                _ => -1,
            },
            output_dir: String::new(),
            field_interval: real(vr::FIELD_INTERVAL),
            threads: 0,
            overwrite: false,
            max_substeps: match vars::find(vr::MAX_SUBSTEPS).map(|v| v.start) {
                Some(Start::Integer(n)) => n,
                _ => i32::MAX,
            },
        }
    }
}

/// What evolves besides the solver's own state: saved and restored with it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Dynamic {
    /// the inputs [m/s], [1]
    pub platen_velocity: f64,
    pub platen_friction: f64,
    /// the confining pressure input [Pa] (`None`: the case's)
    #[serde(default)]
    pub confining_pressure: Option<f64>,
    /// the largest axial stress at a communication point so far [Pa] (the detector
    /// tracks the deviatoric one)
    #[serde(default)]
    pub peak_axial_stress: f64,
    /// peak tracking and the post-peak rule at the communication points
    pub detector: PostPeakDetector,
    /// latched `failed` output
    pub failed: bool,
}

/// The solver and everything that exists once the model is built.
pub(super) struct Running {
    pub(super) solver: Solver,
    pub(super) pool: JoinedPool,
    pub(super) case: Case,
    pub(super) case_path: PathBuf,
    pub(super) dynamic: Dynamic,
    /// outputs computed for the current time (cleared by a step or a state restore)
    pub(super) outputs: Option<Outputs>,
    /// NetCDF output
    pub(super) writer: Option<ResultWriter>,
    pub(super) summary_path: Option<PathBuf>,
    /// the series rows recorded (for summary.json)
    pub(super) rows: Vec<SeriesRow>,
    /// record a row when the time reaches this [s]
    pub(super) record_interval: f64,
    pub(super) last_recorded: f64,
    pub(super) started: Instant,
    /// a step returned Discard and the solver cannot go on (FMI 2 `fmi2Terminated`)
    pub(super) cannot_continue: bool,
    pub(super) last_successful_time: f64,
}

/// Values of the outputs at the current time.
#[derive(Debug, Clone, Copy)]
pub(super) struct Outputs {
    pub(super) obs: Observables,
    pub(super) energies: Energies,
}

/// Key of the cached model: (case file, its text, element size, mesh seed).
pub(super) type ModelKey = (PathBuf, String, u64, u64);

impl Instance {
    /// Resolve the `case` parameter to a file: a shipped case's stem, or a path.
    pub fn resolve_case(&self) -> Res<PathBuf> {
        resolve_case(&self.params.case, self.resources.as_deref())
    }

    /// Build the solver (once per parameter set; a Reset keeps the model for reuse).
    pub(super) fn ensure_running(&mut self) -> Res {
        if self.running.is_some() {
            return Ok(());
        }
        let p = self.params.clone();
        let (path, text, case) = self.read_case(&p)?;
        let threads = usize::try_from(p.threads).unwrap_or(0);
        let pool = JoinedPool::new(threads)
            .map_err(|e| Refusal::error(format!("cannot start {threads} solver threads: {e}")))?;
        let t0 = Instant::now();
        let (solver, reused) = self.build_solver(&p, &path, text, &case, &pool)?;
        self.log.log(
            Status::Ok,
            Category::Events,
            &format!(
                "model {} ({}): {} triangles, {} joints, dt = {:e} s, {} threads, {} in {:.2} s",
                path.display(),
                case.title,
                solver.n_triangles(),
                solver.n_joints(),
                solver.dt(),
                pool.current_num_threads(),
                if reused { "reused" } else { "built" },
                t0.elapsed().as_secs_f64()
            ),
        );
        self.running = Some(self.start_running(&p, solver, pool, case, path)?);
        Ok(())
    }

    /// The case file the parameters name, its text, and the case with the parameters'
    /// element size and mesh seed.
    fn read_case(&self, p: &Params) -> Res<(PathBuf, String, Case)> {
        let path = self.resolve_case()?;
        let text = std::fs::read_to_string(&path).map_err(|e| {
            Refusal::error(format!(
                "case {:?}: cannot read {}: {e}",
                p.case,
                path.display()
            ))
        })?;
        let mut case = Case::from_toml_str(&text, &path.display().to_string())
            .map_err(|e| Refusal::error(format!("case {:?}: {e}", p.case)))?;
        fdem::setup::gmsh::complete(&mut case, &path)
            .map_err(|e| Refusal::error(format!("case {:?}: {e}", p.case)))?;
        if case.mesh.file.is_some() && (p.element_size > 0.0 || p.mesh_seed > 0) {
            return Err(Refusal::error(format!(
                "case {:?}: element_size and mesh_seed do not apply to an imported mesh \
                 (mesh.file): it runs at its own element size, {:e} m",
                p.case, case.mesh.element_size
            )));
        }
        if p.element_size > 0.0 {
            case = case.with_element_size(p.element_size);
            case.validate().map_err(|e| {
                Refusal::error(format!(
                    "case {:?} at element_size = {:e} m: {} {}",
                    p.case, p.element_size, e.key, e.reason
                ))
            })?;
        }
        if let Ok(seed) = u64::try_from(p.mesh_seed) {
            case.mesh.seed = seed;
        }
        Ok((path, text, case))
    }

    /// The solver of `case` at the start time with the current inputs: on the model kept
    /// from before when the case file, its text, the element size and the seed are the
    /// same (true), else on a model built now (false).
    fn build_solver(
        &mut self,
        p: &Params,
        path: &Path,
        text: String,
        case: &Case,
        pool: &JoinedPool,
    ) -> Res<(Solver, bool)> {
        let key: ModelKey = (
            path.to_path_buf(),
            text,
            case.mesh.element_size.to_bits(),
            case.mesh.seed,
        );
        let cached = self
            .model_cache
            .as_ref()
            .filter(|(k, _)| *k == key)
            .map(|(_, m)| m.clone());
        let reused = cached.is_some();
        let mut solver = match cached {
            Some(m) => Solver::from_model(m),
            None => pool.install(|| Solver::new(case)).map_err(|e| {
                Refusal::error(format!("case {:?}: cannot build the model: {e}", p.case))
            })?,
        };
        self.model_cache = Some((key, solver.model_arc()));
        solver.state_mut().time = self.start_time;
        solver
            .set_inputs(self.platen_velocity, self.platen_friction)
            .map_err(|e| Refusal::error(e.to_string()))?;
        // the input, or until the master sets it the case's confining pressure at the start
        let p = self
            .confining_pressure
            .unwrap_or_else(|| case.loading.confining_at(self.start_time));
        solver
            .set_confining_pressure(p)
            .map_err(|e| Refusal::error(format!("case {:?}: {e}", self.params.case)))?;
        Ok((solver, reused))
    }

    /// What exists once the solver is built: the post-peak detector fed the first row,
    /// the series interval, no output yet.
    fn start_running(
        &self,
        p: &Params,
        solver: Solver,
        pool: JoinedPool,
        case: Case,
        case_path: PathBuf,
    ) -> Res<Running> {
        let fraction = case.loading.stop.post_peak_fraction.unwrap_or(0.5);
        let mut detector = PostPeakDetector::new(Some(fraction), self.start_time);
        let row0 =
            pool.install(|| SeriesRow::new(&solver.loading_observables(), &Energies::default()));
        detector.observe(&row0);
        let record_interval = run::sample_interval(&case, case.output.series_interval)
            .map_err(|e| Refusal::error(format!("case {:?}: {e}", p.case)))?;
        Ok(Running {
            solver,
            pool,
            case,
            case_path,
            dynamic: Dynamic {
                platen_velocity: self.platen_velocity,
                platen_friction: self.platen_friction,
                confining_pressure: self.confining_pressure,
                peak_axial_stress: row0.axial_stress.max(0.0),
                detector,
                failed: false,
            },
            outputs: None,
            writer: None,
            summary_path: None,
            rows: Vec::new(),
            record_interval,
            last_recorded: f64::NEG_INFINITY,
            started: Instant::now(),
            cannot_continue: false,
            last_successful_time: self.start_time,
        })
    }

    /// The solver's part of the communication step from `t` by `h` to `target`: at most
    /// `max_substeps` solver steps with the current inputs, landing on `target`, then the
    /// post-peak rule (`failed`). A non-finite state is a Discard: the solver is back
    /// where it was, and cannot go on from there.
    pub(super) fn advance(&mut self, function: &str, t: f64, h: f64, target: f64) -> Res {
        let (velocity, friction) = (self.platen_velocity, self.platen_friction);
        let pressure = self.confining_pressure;
        let max = self.params.max_substeps;
        let r = self
            .running
            .as_mut()
            .ok_or_else(|| Refusal::error(format!("{function}: no model")))?;
        let now = r.solver.time();
        // the solver's own count of steps to the target (Solver::advance_to)
        let dt = r.solver.dt();
        let substeps = ((target - now) / dt * (1.0 - 1e-12)).ceil().max(1.0);
        if substeps > f64::from(max) {
            return Err(Refusal::error(format!(
                "{function}: communicationStepSize = {h:e} s needs {substeps:.0} solver steps \
                 of dt = {dt:e} s, more than max_substeps = {max}; nothing was done (take \
                 shorter steps, or set max_substeps higher before initialization)"
            )));
        }
        r.solver
            .set_inputs(velocity, friction)
            .and_then(|()| match pressure {
                Some(p) => r.solver.set_confining_pressure(p),
                None => Ok(()),
            })
            .map_err(|e| Refusal::error(format!("{function}: {e}")))?;
        let solver = &mut r.solver;
        let result = r.pool.install(|| solver.advance_to(target));
        match result {
            Ok(()) => {}
            Err(e @ SolverError::NonFinite { .. }) => {
                // advance_to restored the state of before the call
                r.cannot_continue = true;
                r.last_successful_time = now;
                return Err(Refusal {
                    status: Status::Discard,
                    message: format!(
                        "{function}: the step from {t:e} s to {target:e} s was not taken: {e}; \
                         the FMU is still at t = {now:e} s (restore a saved state or Reset)"
                    ),
                });
            }
            Err(e) => return Err(Refusal::error(format!("{function}: {e}"))),
        }
        r.last_successful_time = target;
        r.dynamic.platen_velocity = velocity;
        r.dynamic.platen_friction = friction;
        r.dynamic.confining_pressure = pressure;
        r.outputs = None;
        let solver = &r.solver;
        let row = SeriesRow::new(&solver.loading_observables(), &Energies::default());
        r.dynamic.peak_axial_stress = r.dynamic.peak_axial_stress.max(row.axial_stress);
        if r.dynamic.detector.observe(&row) && !r.dynamic.failed {
            r.dynamic.failed = true;
            let peak = r.dynamic.detector.peak().map_or(0.0, |p| p.stress);
            self.log.log(
                Status::Ok,
                Category::Events,
                &format!(
                    "failed at t = {target:e} s: deviatoric stress {:.4e} Pa after a peak of {peak:.4e} Pa",
                    row.deviatoric_stress()
                ),
            );
        }
        Ok(())
    }
}

/// A shipped case's stem (`ucs`: `resources/ucs.toml`) or the path of a case file.
pub fn resolve_case(name: &str, resources: Option<&Path>) -> Res<PathBuf> {
    let looks_like_path = name.contains('/') || name.contains('\\') || name.ends_with(".toml");
    if looks_like_path {
        let p = PathBuf::from(name);
        return if p.is_file() {
            Ok(p)
        } else {
            Err(Refusal::error(format!("case: no case file {name}")))
        };
    }
    let Some(dir) = resources else {
        return Err(Refusal::error(format!(
            "case {name:?}: the FMU was given no resource location, so only a case file path works"
        )));
    };
    let p = dir.join(format!("{name}.toml"));
    if p.is_file() {
        return Ok(p);
    }
    let mut shipped: Vec<String> = std::fs::read_dir(dir)
        .map(|d| {
            d.filter_map(|e| e.ok())
                .filter_map(|e| {
                    e.file_name()
                        .to_str()
                        .and_then(|n| n.strip_suffix(".toml"))
                        .map(str::to_string)
                })
                .collect()
        })
        .unwrap_or_default();
    shipped.sort();
    Err(Refusal::error(format!(
        "case {name:?}: no {} (shipped cases: {})",
        p.display(),
        if shipped.is_empty() {
            "none".to_string()
        } else {
            shipped.join(", ")
        }
    )))
}
