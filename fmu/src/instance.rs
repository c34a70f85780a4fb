//! One FMU instance, independent of the FMI version: parameters, inputs, the solver, the
//! state machine, the outputs, the FMU state, the NetCDF writer and the log.
//!
//! `fmi2.rs` and `fmi3.rs` are thin `extern "C"` layers over this type; everything that
//! can be decided without C pointers is decided here (and unit-tested here).

use crate::log::{Category, Logger};
use crate::status::Status;
use crate::vars::{self, vr, Start, Type};
use fdem::run::output::{CaseSource, ResultOptions, ResultWriter};
use fdem::run::{self, ModelInfo, PostPeakDetector, SeriesRow, StopReason, SummaryInputs};
use fdem::{Case, Energies, Observables, Solver, SolverError, State};
use serde::{Deserialize, Serialize};
use std::ffi::CString;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

/// The states of the co-simulation state machine (FMI 2 and FMI 3 CS share them).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Phase {
    Instantiated = 1,
    Initialization = 2,
    /// FMI 2 "stepComplete", FMI 3 "Step Mode"
    Step = 4,
    /// after a step returned Discard (FMI 2 "stepFailed")
    StepFailed = 8,
    Terminated = 16,
    /// after an internal failure (a panic, a model that could not be built)
    Error = 32,
}

/// Bit masks of the phases in which a call is allowed.
pub mod mask {
    use super::Phase::*;
    pub const ALL: u32 = Instantiated as u32
        | Initialization as u32
        | Step as u32
        | StepFailed as u32
        | Terminated as u32
        | Error as u32;
    pub const SETUP: u32 = Instantiated as u32;
    pub const ENTER_INIT: u32 = Instantiated as u32;
    pub const EXIT_INIT: u32 = Initialization as u32;
    pub const SET_PARAMETER: u32 = Instantiated as u32 | Initialization as u32;
    pub const SET_INPUT: u32 = Instantiated as u32 | Initialization as u32 | Step as u32;
    pub const GET: u32 =
        Initialization as u32 | Step as u32 | StepFailed as u32 | Terminated as u32 | Error as u32;
    pub const DO_STEP: u32 = Step as u32;
    pub const TERMINATE: u32 = Step as u32 | StepFailed as u32;
    pub const STATUS: u32 = Step as u32 | StepFailed as u32 | Terminated as u32;
    pub const GET_STATE: u32 =
        Initialization as u32 | Step as u32 | StepFailed as u32 | Terminated as u32 | Error as u32;
    pub const SET_STATE: u32 = GET_STATE;
    pub const FREE_STATE: u32 = ALL;
    pub const SERIALIZE: u32 = ALL;
}

/// A refused or failed call: the status to return and the message to log.
#[derive(Debug, Clone, PartialEq)]
pub struct Refusal {
    pub status: Status,
    pub message: String,
}

impl Refusal {
    pub fn error(message: impl Into<String>) -> Refusal {
        Refusal {
            status: Status::Error,
            message: message.into(),
        }
    }
}

pub type Res<T = ()> = Result<T, Refusal>;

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
    /// peak tracking and the post-peak rule at the communication points
    pub detector: PostPeakDetector,
    /// latched `failed` output
    pub failed: bool,
}

/// An FMU state (`fmi2FMUstate` / `fmi3FMUState` point at one of these).
#[derive(Debug, Clone)]
pub struct FmuState {
    fingerprint: u64,
    dynamic: Dynamic,
    solver: State,
}

/// First bytes of a serialised FMU state.
const STATE_MAGIC: &[u8; 8] = b"FDEMFMU1";

impl FmuState {
    /// Bytes: magic, the model fingerprint (u64 LE), then bincode of (Dynamic, State).
    pub fn serialize(&self) -> Res<Vec<u8>> {
        let mut out = STATE_MAGIC.to_vec();
        out.extend_from_slice(&self.fingerprint.to_le_bytes());
        bincode::serialize_into(&mut out, &(&self.dynamic, &self.solver))
            .map_err(|e| Refusal::error(format!("cannot serialise the FMU state: {e}")))?;
        Ok(out)
    }

    pub fn serialized_size(&self) -> Res<usize> {
        let body = bincode::serialized_size(&(&self.dynamic, &self.solver))
            .map_err(|e| Refusal::error(format!("cannot size the FMU state: {e}")))?;
        Ok(STATE_MAGIC.len() + 8 + body as usize)
    }

    pub fn deserialize(bytes: &[u8]) -> Res<FmuState> {
        if bytes.len() < 16 || &bytes[..8] != STATE_MAGIC {
            return Err(Refusal::error(format!(
                "not a serialised FdemSpecimen FMU state ({} bytes, no FDEMFMU1 header)",
                bytes.len()
            )));
        }
        let mut fp = [0u8; 8];
        fp.copy_from_slice(&bytes[8..16]);
        let (dynamic, solver): (Dynamic, State) = bincode::deserialize(&bytes[16..])
            .map_err(|e| Refusal::error(format!("corrupt serialised FMU state: {e}")))?;
        Ok(FmuState {
            fingerprint: u64::from_le_bytes(fp),
            dynamic,
            solver,
        })
    }

    /// simulated time of the state [s]
    pub fn time(&self) -> f64 {
        self.solver.time
    }
}

/// A fingerprint of a model, so that a state is only restored into the model it came from.
fn model_fingerprint(solver: &Solver) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut mix = |x: u64| {
        for b in x.to_le_bytes() {
            h ^= b as u64;
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
    };
    mix(solver.n_triangles() as u64);
    mix(solver.n_joints() as u64);
    mix(solver.n_nodes() as u64);
    mix(solver.dt().to_bits());
    let m = solver.model();
    mix(m.width.to_bits());
    mix(m.height.to_bits());
    h
}

/// The solver and everything that exists once the model is built.
struct Running {
    solver: Solver,
    pool: JoinedPool,
    case: Case,
    case_path: PathBuf,
    dynamic: Dynamic,
    /// outputs computed for the current time (cleared by a step or a state restore)
    outputs: Option<Outputs>,
    /// NetCDF output
    writer: Option<ResultWriter>,
    summary_path: Option<PathBuf>,
    /// the series rows recorded (for summary.json)
    rows: Vec<SeriesRow>,
    /// record a row when the time reaches this [s]
    record_interval: f64,
    last_recorded: f64,
    started: Instant,
    /// a step returned Discard and the solver cannot go on (FMI 2 `fmi2Terminated`)
    cannot_continue: bool,
    last_successful_time: f64,
}

/// Values of the outputs at the current time.
#[derive(Debug, Clone, Copy)]
struct Outputs {
    obs: Observables,
    energies: Energies,
}

/// The solver's rayon pool, whose threads have all exited when it is dropped.
///
/// A dropped `rayon::ThreadPool` ends its threads asynchronously. fmpy, like other
/// masters, unloads the FMU's library (`dlclose`) right after `FreeInstance`: a solver
/// thread still winding down then runs in unmapped code, or in a library loaded at the
/// same addresses later. So the pool's threads are spawned here, their handles kept,
/// and `drop` joins them after the pool (tested by counting the process's threads:
/// `test_no_thread_outlives_free_instance`).
pub struct JoinedPool {
    pool: Option<rayon::ThreadPool>,
    threads: std::sync::Arc<std::sync::Mutex<Vec<std::thread::JoinHandle<()>>>>,
}

impl JoinedPool {
    /// `threads` solver threads (0 = one per core).
    pub fn new(threads: usize) -> Result<JoinedPool, rayon::ThreadPoolBuildError> {
        let handles = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
        let kept = handles.clone();
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .thread_name(|i| format!("fdem-fmu-{i}"))
            .spawn_handler(move |thread| {
                let mut b = std::thread::Builder::new();
                if let Some(name) = thread.name() {
                    b = b.name(name.to_owned());
                }
                if let Some(size) = thread.stack_size() {
                    b = b.stack_size(size);
                }
                let h = b.spawn(|| thread.run())?;
                if let Ok(mut v) = kept.lock() {
                    v.push(h);
                }
                Ok(())
            })
            .build()?;
        Ok(JoinedPool {
            pool: Some(pool),
            threads: handles,
        })
    }

    /// Run `op` in the pool.
    pub fn install<R: Send>(&self, op: impl FnOnce() -> R + Send) -> R {
        match &self.pool {
            Some(p) => p.install(op),
            None => op(),
        }
    }

    pub fn current_num_threads(&self) -> usize {
        self.pool.as_ref().map_or(1, |p| p.current_num_threads())
    }
}

impl Drop for JoinedPool {
    fn drop(&mut self) {
        // ending the pool lets its threads leave their loops; then wait for each
        drop(self.pool.take());
        let handles = match self.threads.lock() {
            Ok(mut v) => std::mem::take(&mut *v),
            Err(_) => return,
        };
        for h in handles {
            let _ = h.join();
        }
    }
}

/// Key of the cached model: (case file, its text, element size).
type ModelKey = (PathBuf, String, u64, u64);

/// One FMU instance.
pub struct Instance {
    pub log: Logger,
    phase: Phase,
    params: Params,
    platen_velocity: f64,
    platen_friction: f64,
    resources: Option<PathBuf>,
    start_time: f64,
    stop_time: Option<f64>,
    running: Option<Running>,
    /// the last model built, reused by a Reset followed by the same parameters
    model_cache: Option<(ModelKey, Arc<fdem::setup::model::Model>)>,
    /// strings handed out by GetString, valid until the next GetString
    strings: Vec<CString>,
}

impl Instance {
    pub fn new(log: Logger, resources: Option<PathBuf>) -> Instance {
        Instance {
            log,
            phase: Phase::Instantiated,
            params: Params::default(),
            platen_velocity: vars::START_PLATEN_VELOCITY,
            platen_friction: vars::START_PLATEN_FRICTION,
            resources,
            start_time: 0.0,
            stop_time: None,
            running: None,
            model_cache: None,
            strings: Vec::new(),
        }
    }

    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// Refuse a call in a phase its mask does not allow: Error, "illegal call sequence".
    pub fn check(&self, function: &str, allowed: u32) -> Res {
        if allowed & self.phase as u32 != 0 {
            Ok(())
        } else {
            Err(Refusal::error(format!(
                "{function}: illegal call sequence: not allowed in the {:?} state",
                self.phase
            )))
        }
    }

    /// Log a refusal (once) and give its status.
    pub fn report(&self, r: &Refusal) -> Status {
        let cat = match r.status {
            Status::Ok => Category::Events,
            Status::Warning => Category::Warning,
            Status::Discard => Category::Discard,
            Status::Error => Category::Error,
            Status::Fatal => Category::Fatal,
        };
        self.log.log(r.status, cat, &r.message);
        r.status
    }

    /// A panic caught at the FFI boundary: the instance goes to the error state.
    pub fn poison(&mut self, function: &str, what: &str) -> Status {
        self.phase = Phase::Error;
        self.log.log(
            Status::Error,
            Category::Error,
            &format!("{function}: internal error (panic: {what}); the instance is in the error state: Reset, SetFMUstate or free it"),
        );
        Status::Error
    }

    // ---------------------------------------------------------------- set-up

    pub fn setup_experiment(&mut self, start_time: f64, stop_time: Option<f64>) -> Res {
        if !start_time.is_finite() {
            return Err(Refusal::error(format!(
                "startTime must be finite, got {start_time}"
            )));
        }
        if let Some(te) = stop_time {
            if !(te.is_finite() && te >= start_time) {
                return Err(Refusal::error(format!(
                    "stopTime must be finite and >= startTime = {start_time:e}, got {te}"
                )));
            }
        }
        self.start_time = start_time;
        self.stop_time = stop_time;
        Ok(())
    }

    pub fn enter_initialization(&mut self) -> Res {
        self.phase = Phase::Initialization;
        self.log.log(
            Status::Ok,
            Category::Events,
            &format!(
                "initialization: case {:?}, element size {:e} m, start time {:e} s{}",
                self.params.case,
                self.params.element_size,
                self.start_time,
                self.stop_time
                    .map(|t| format!(", stop time {t:e} s"))
                    .unwrap_or_default()
            ),
        );
        Ok(())
    }

    pub fn exit_initialization(&mut self) -> Res {
        if let Err(e) = self.ensure_running() {
            self.phase = Phase::Error;
            return Err(e);
        }
        let r = self.open_output();
        if let Err(e) = r {
            // the model stays usable: the master may Reset and choose another directory
            self.phase = Phase::Error;
            return Err(e);
        }
        self.phase = Phase::Step;
        Ok(())
    }

    /// Resolve the `case` parameter to a file: a shipped case's stem, or a path.
    pub fn resolve_case(&self) -> Res<PathBuf> {
        resolve_case(&self.params.case, self.resources.as_deref())
    }

    /// Build the solver (once per parameter set; a Reset keeps the model for reuse).
    fn ensure_running(&mut self) -> Res {
        if self.running.is_some() {
            return Ok(());
        }
        let p = self.params.clone();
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
        let threads = usize::try_from(p.threads).unwrap_or(0);
        let pool = JoinedPool::new(threads)
            .map_err(|e| Refusal::error(format!("cannot start {threads} solver threads: {e}")))?;
        let key: ModelKey = (
            path.clone(),
            text.clone(),
            case.mesh.element_size.to_bits(),
            case.mesh.seed,
        );
        let t0 = Instant::now();
        let cached = self
            .model_cache
            .as_ref()
            .filter(|(k, _)| *k == key)
            .map(|(_, m)| m.clone());
        let reused = cached.is_some();
        let mut solver = match cached {
            Some(m) => Solver::from_model(m),
            None => pool.install(|| Solver::new(&case)).map_err(|e| {
                Refusal::error(format!("case {:?}: cannot build the model: {e}", p.case))
            })?,
        };
        self.model_cache = Some((key, solver.model_arc()));
        solver.state_mut().time = self.start_time;
        solver
            .set_inputs(self.platen_velocity, self.platen_friction)
            .map_err(|e| Refusal::error(e.to_string()))?;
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
        let fraction = case.loading.stop.post_peak_fraction.unwrap_or(0.5);
        let mut detector = PostPeakDetector::new(Some(fraction), self.start_time);
        let row0 =
            pool.install(|| SeriesRow::new(&solver.loading_observables(), &Energies::default()));
        detector.observe(&row0);
        let record_interval = run::sample_interval(&case, case.output.series_interval)
            .map_err(|e| Refusal::error(format!("case {:?}: {e}", p.case)))?;
        self.running = Some(Running {
            solver,
            pool,
            case,
            case_path: path,
            dynamic: Dynamic {
                platen_velocity: self.platen_velocity,
                platen_friction: self.platen_friction,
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
        });
        Ok(())
    }

    /// Create `output_dir/result.nc` and record the first row.
    fn open_output(&mut self) -> Res {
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

    // ---------------------------------------------------------------- values

    fn var(&self, vr: u32, ty: Type) -> Res<&'static vars::Var> {
        match vars::find(vr) {
            Some(v) if v.ty == ty => Ok(v),
            Some(v) => Err(Refusal::error(format!(
                "value reference {vr} is {} of type {:?}, not {ty:?}",
                v.name, v.ty
            ))),
            None => Err(Refusal::error(format!(
                "unknown value reference {vr} ({ty:?})"
            ))),
        }
    }

    fn check_settable(&self, function: &str, v: &vars::Var) -> Res {
        use vars::Causality::*;
        let allowed = match v.causality {
            Parameter => mask::SET_PARAMETER,
            Input => mask::SET_INPUT,
            Output | Independent => {
                return Err(Refusal::error(format!(
                    "{function}: {} is an {} and cannot be set",
                    v.name,
                    if v.causality == Output {
                        "output"
                    } else {
                        "independent variable"
                    }
                )))
            }
        };
        if allowed & self.phase as u32 == 0 {
            return Err(Refusal::error(format!(
                "{function}: illegal call sequence: {} ({:?}) cannot be set in the {:?} state",
                v.name, v.causality, self.phase
            )));
        }
        Ok(())
    }

    /// Set Real (Float64) values. All values are checked before any is applied.
    pub fn set_real(&mut self, function: &str, vrs: &[u32], values: &[f64]) -> Res {
        let mut checked = Vec::with_capacity(vrs.len());
        for (&r, &x) in vrs.iter().zip(values) {
            let v = self.var(r, Type::Real)?;
            self.check_settable(function, v)?;
            let ok = x.is_finite() && v.min.is_none_or(|m| x >= m);
            if !ok {
                return Err(Refusal::error(format!(
                    "{function}: {} = {x} refused: it must be finite{}; nothing was changed",
                    v.name,
                    v.min.map(|m| format!(" and >= {m}")).unwrap_or_default()
                )));
            }
            checked.push((r, x));
        }
        for (r, x) in checked {
            match r {
                vr::PLATEN_VELOCITY => self.platen_velocity = x,
                vr::PLATEN_FRICTION => self.platen_friction = x,
                vr::ELEMENT_SIZE => self.params.element_size = x,
                vr::FIELD_INTERVAL => self.params.field_interval = x,
                _ => unreachable_vr(r)?,
            }
            if vars::find(r).is_some_and(|v| v.causality == vars::Causality::Parameter) {
                self.parameters_changed();
            }
        }
        Ok(())
    }

    pub fn set_integer(&mut self, function: &str, vrs: &[u32], values: &[i32]) -> Res {
        let mut checked = Vec::with_capacity(vrs.len());
        for (&r, &x) in vrs.iter().zip(values) {
            let v = self.var(r, Type::Integer)?;
            self.check_settable(function, v)?;
            if v.min.is_some_and(|m| (x as f64) < m) {
                return Err(Refusal::error(format!(
                    "{function}: {} = {x} refused: it must be >= {}; nothing was changed",
                    v.name,
                    v.min.unwrap_or(0.0)
                )));
            }
            checked.push((r, x));
        }
        for (r, x) in checked {
            match r {
                vr::THREADS => {
                    self.params.threads = x;
                    self.parameters_changed();
                }
                vr::MESH_SEED => {
                    self.params.mesh_seed = x;
                    self.parameters_changed();
                }
                // the model does not depend on it: no rebuild
                vr::MAX_SUBSTEPS => self.params.max_substeps = x,
                _ => unreachable_vr(r)?,
            }
        }
        Ok(())
    }

    pub fn set_boolean(&mut self, function: &str, vrs: &[u32], values: &[bool]) -> Res {
        for &r in vrs {
            let v = self.var(r, Type::Boolean)?;
            self.check_settable(function, v)?;
        }
        for (&r, &x) in vrs.iter().zip(values) {
            match r {
                // the model does not depend on it: no rebuild
                vr::OVERWRITE => self.params.overwrite = x,
                _ => unreachable_vr(r)?,
            }
        }
        Ok(())
    }

    pub fn set_string(&mut self, function: &str, vrs: &[u32], values: &[String]) -> Res {
        for &r in vrs {
            let v = self.var(r, Type::String)?;
            self.check_settable(function, v)?;
        }
        for (&r, x) in vrs.iter().zip(values) {
            match r {
                vr::CASE => {
                    if x.trim().is_empty() {
                        return Err(Refusal::error(format!(
                            "{function}: case = \"\" refused: name a shipped case or a case file"
                        )));
                    }
                    self.params.case = x.clone()
                }
                vr::OUTPUT_DIR => self.params.output_dir = x.clone(),
                _ => unreachable_vr(r)?,
            }
            self.parameters_changed();
        }
        Ok(())
    }

    /// A parameter set in Initialization Mode after the model was built: build again.
    fn parameters_changed(&mut self) {
        if self.phase == Phase::Initialization {
            if let Some(r) = self.running.take() {
                drop(r);
            }
        }
    }

    fn outputs(&mut self) -> Res<Outputs> {
        self.ensure_running()?;
        let r = self
            .running
            .as_mut()
            .ok_or_else(|| Refusal::error("no model"))?;
        if let Some(o) = r.outputs {
            return Ok(o);
        }
        let solver = &r.solver;
        let o = r.pool.install(|| Outputs {
            obs: solver.observables(),
            energies: solver.energies(),
        });
        r.outputs = Some(o);
        Ok(o)
    }

    pub fn get_real(&mut self, vrs: &[u32], values: &mut [f64]) -> Res {
        let need_outputs = vrs
            .iter()
            .any(|&r| vars::find(r).is_some_and(|v| v.causality == vars::Causality::Output));
        let out = if need_outputs {
            Some(self.outputs()?)
        } else {
            None
        };
        for (&r, slot) in vrs.iter().zip(values.iter_mut()) {
            self.var(r, Type::Real)?;
            let peak = || {
                self.running
                    .as_ref()
                    .and_then(|r| r.dynamic.detector.peak())
                    .map_or(0.0, |p| p.stress.max(0.0))
            };
            *slot = match (r, out) {
                (vr::TIME, _) => self.time(),
                (vr::PLATEN_VELOCITY, _) => self.platen_velocity,
                (vr::PLATEN_FRICTION, _) => self.platen_friction,
                (vr::ELEMENT_SIZE, _) => self.params.element_size,
                (vr::FIELD_INTERVAL, _) => self.params.field_interval,
                (vr::PEAK_AXIAL_STRESS, _) => peak(),
                (_, Some(o)) => match r {
                    vr::AXIAL_FORCE => o.obs.axial_force,
                    vr::AXIAL_STRESS => o.obs.axial_stress,
                    vr::AXIAL_STRAIN => o.obs.axial_strain,
                    vr::PLATEN_DISPLACEMENT => o.obs.platen_displacement,
                    vr::CRACK_LENGTH_TENSILE => o.obs.crack_length.tensile,
                    vr::CRACK_LENGTH_SHEAR => o.obs.crack_length.shear,
                    vr::KINETIC_ENERGY => o.energies.kinetic,
                    vr::FRACTURE_ENERGY => o.energies.fracture,
                    _ => unreachable_vr(r)?,
                },
                _ => unreachable_vr(r)?,
            };
        }
        Ok(())
    }

    pub fn get_integer(&mut self, vrs: &[u32], values: &mut [i32]) -> Res {
        let need_outputs = vrs
            .iter()
            .any(|&r| ![vr::THREADS, vr::MAX_SUBSTEPS, vr::MESH_SEED].contains(&r));
        let out = if need_outputs {
            Some(self.outputs()?)
        } else {
            None
        };
        let clamp = |n: usize| i32::try_from(n).unwrap_or(i32::MAX);
        for (&r, slot) in vrs.iter().zip(values.iter_mut()) {
            self.var(r, Type::Integer)?;
            *slot = match (r, out) {
                (vr::THREADS, _) => self.params.threads,
                (vr::MAX_SUBSTEPS, _) => self.params.max_substeps,
                (vr::MESH_SEED, _) => self.params.mesh_seed,
                (_, Some(o)) => match r {
                    vr::BROKEN_JOINTS_TENSILE => clamp(o.obs.broken.tensile),
                    vr::BROKEN_JOINTS_SHEAR => clamp(o.obs.broken.shear),
                    vr::BROKEN_JOINTS_MIXED => clamp(o.obs.broken.mixed),
                    vr::DAMAGED_JOINTS => clamp(o.obs.damaged_joints),
                    vr::FRAGMENTS => clamp(o.obs.fragments),
                    _ => unreachable_vr(r)?,
                },
                _ => unreachable_vr(r)?,
            };
        }
        Ok(())
    }

    pub fn get_boolean(&mut self, vrs: &[u32], values: &mut [bool]) -> Res {
        if vrs.contains(&vr::FAILED) {
            self.ensure_running()?;
        }
        for (&r, slot) in vrs.iter().zip(values.iter_mut()) {
            self.var(r, Type::Boolean)?;
            *slot = match r {
                vr::FAILED => self.running.as_ref().is_some_and(|r| r.dynamic.failed),
                vr::OVERWRITE => self.params.overwrite,
                _ => unreachable_vr(r)?,
            };
        }
        Ok(())
    }

    /// String values; the pointers stay valid until the next call of `get_string`.
    pub fn get_string(&mut self, vrs: &[u32]) -> Res<&[CString]> {
        let mut out = Vec::with_capacity(vrs.len());
        for &r in vrs {
            self.var(r, Type::String)?;
            let s = match r {
                vr::CASE => &self.params.case,
                vr::OUTPUT_DIR => &self.params.output_dir,
                _ => unreachable_vr(r)?,
            };
            out.push(CString::new(s.replace('\0', "")).unwrap_or_default());
        }
        self.strings = out;
        Ok(&self.strings)
    }

    /// The current time [s]: the solver's, or the start time before it exists.
    pub fn time(&self) -> f64 {
        self.running
            .as_ref()
            .map_or(self.start_time, |r| r.solver.time())
    }

    // ---------------------------------------------------------------- stepping

    /// Advance from `t` by `h`, landing exactly on `t + h`.
    pub fn do_step(&mut self, function: &str, t: f64, h: f64) -> Res {
        self.check(function, mask::DO_STEP)?;
        let stop = self.stop_time;
        let (velocity, friction) = (self.platen_velocity, self.platen_friction);
        let r = self
            .running
            .as_mut()
            .ok_or_else(|| Refusal::error(format!("{function}: no model")))?;
        if !(h.is_finite() && h > 0.0) {
            return Err(Refusal::error(format!(
                "{function}: communicationStepSize = {h} refused: it must be finite and > 0"
            )));
        }
        let now = r.solver.time();
        let tol = 1e-9 * h + 1e-12 * now.abs();
        if !t.is_finite() || (t - now).abs() > tol {
            return Err(Refusal::error(format!(
                "{function}: currentCommunicationPoint = {t:e} s, but the FMU is at t = {now:e} s \
                 (difference {:e} s, step size {h:e} s)",
                t - now
            )));
        }
        let target = t + h;
        if let Some(te) = stop {
            if target > te + 1e-9 * h + 1e-12 * te.abs() {
                return Err(Refusal::error(format!(
                    "{function}: the step to {target:e} s passes the stop time {te:e} s"
                )));
            }
        }
        if target <= now {
            return Err(Refusal::error(format!(
                "{function}: the step {h:e} s from {t:e} s does not advance past t = {now:e} s"
            )));
        }
        // the solver's own count of steps to the target (Solver::advance_to)
        let dt = r.solver.dt();
        let substeps = ((target - now) / dt * (1.0 - 1e-12)).ceil().max(1.0);
        let max = self.params.max_substeps;
        if substeps > f64::from(max) {
            return Err(Refusal::error(format!(
                "{function}: communicationStepSize = {h:e} s needs {substeps:.0} solver steps \
                 of dt = {dt:e} s, more than max_substeps = {max}; nothing was done (take \
                 shorter steps, or set max_substeps higher before initialization)"
            )));
        }
        r.solver
            .set_inputs(velocity, friction)
            .map_err(|e| Refusal::error(format!("{function}: {e}")))?;
        let solver = &mut r.solver;
        let result = r.pool.install(|| solver.advance_to(target));
        match result {
            Ok(()) => {}
            Err(e @ SolverError::NonFinite { .. }) => {
                // advance_to restored the state of before the call
                r.cannot_continue = true;
                r.last_successful_time = now;
                self.phase = Phase::StepFailed;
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
        r.outputs = None;
        let solver = &r.solver;
        let row = SeriesRow::new(&solver.loading_observables(), &Energies::default());
        if r.dynamic.detector.observe(&row) && !r.dynamic.failed {
            r.dynamic.failed = true;
            let peak = r.dynamic.detector.peak().map_or(0.0, |p| p.stress);
            self.log.log(
                Status::Ok,
                Category::Events,
                &format!(
                    "failed at t = {target:e} s: axial stress {:.4e} Pa after a peak of {peak:.4e} Pa",
                    row.axial_stress
                ),
            );
        }
        match Self::record(r, false) {
            // the step was taken; Warning tells the master the file stopped growing
            Some(w) => Err(Refusal {
                status: Status::Warning,
                message: format!("{function}: {w}"),
            }),
            None => Ok(()),
        }
    }

    /// FMI 2 `fmi2Terminated` status: true once a step was discarded for good.
    pub fn cannot_continue(&self) -> bool {
        self.running.as_ref().is_some_and(|r| r.cannot_continue)
    }

    pub fn last_successful_time(&self) -> f64 {
        self.running
            .as_ref()
            .map_or(self.start_time, |r| r.last_successful_time)
    }

    /// Flush and close the NetCDF file (with the summary), write summary.json.
    pub fn terminate(&mut self) -> Res {
        self.phase = Phase::Terminated;
        self.close_output(StopReason::Terminated)
    }

    fn close_output(&mut self, reason: StopReason) -> Res {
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

    /// Back to the state after instantiation: parameters and inputs at their start
    /// values, no solver (the model is kept for reuse), the file closed.
    pub fn reset(&mut self) -> Res {
        let closed = self.close_output(StopReason::Interrupted);
        self.running = None;
        self.params = Params::default();
        self.platen_velocity = vars::START_PLATEN_VELOCITY;
        self.platen_friction = vars::START_PLATEN_FRICTION;
        self.start_time = 0.0;
        self.stop_time = None;
        self.phase = Phase::Instantiated;
        closed
    }

    /// Before the instance is freed: close the file if the master did not terminate.
    pub fn close(&mut self) {
        if let Err(e) = self.close_output(StopReason::Interrupted) {
            self.report(&e);
        }
    }

    // ---------------------------------------------------------------- FMU state

    pub fn get_state(&mut self) -> Res<FmuState> {
        let r = self.running.as_ref().ok_or_else(|| {
            Refusal::error("no FMU state before the model exists (after EnterInitializationMode)")
        })?;
        let mut dynamic = r.dynamic.clone();
        dynamic.platen_velocity = self.platen_velocity;
        dynamic.platen_friction = self.platen_friction;
        Ok(FmuState {
            fingerprint: model_fingerprint(&r.solver),
            dynamic,
            solver: r.solver.state().clone(),
        })
    }

    /// Overwrite `into` with the current state, reusing its allocations.
    pub fn get_state_into(&mut self, into: &mut FmuState) -> Res {
        let r = self.running.as_ref().ok_or_else(|| {
            Refusal::error("no FMU state before the model exists (after EnterInitializationMode)")
        })?;
        into.fingerprint = model_fingerprint(&r.solver);
        into.dynamic.clone_from(&r.dynamic);
        into.dynamic.platen_velocity = self.platen_velocity;
        into.dynamic.platen_friction = self.platen_friction;
        into.solver.clone_from(r.solver.state());
        Ok(())
    }

    pub fn set_state(&mut self, s: &FmuState) -> Res {
        self.ensure_running()?;
        let r = self
            .running
            .as_mut()
            .ok_or_else(|| Refusal::error("no model"))?;
        let fp = model_fingerprint(&r.solver);
        if s.fingerprint != fp {
            return Err(Refusal::error(format!(
                "the FMU state was taken from another model (fingerprint {:016x}, this model {fp:016x}): \
                 set the same case and element_size",
                s.fingerprint
            )));
        }
        r.solver
            .set_state(s.solver.clone())
            .map_err(|e| Refusal::error(e.to_string()))?;
        r.dynamic.clone_from(&s.dynamic);
        r.outputs = None;
        r.cannot_continue = false;
        r.last_successful_time = r.solver.time();
        self.platen_velocity = s.dynamic.platen_velocity;
        self.platen_friction = s.dynamic.platen_friction;
        if matches!(self.phase, Phase::StepFailed | Phase::Error) {
            self.phase = Phase::Step;
        }
        Ok(())
    }
}

fn unreachable_vr<T>(r: u32) -> Res<T> {
    Err(Refusal::error(format!(
        "value reference {r} has no value of this type"
    )))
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
