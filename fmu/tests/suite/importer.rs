//! The packed FMUs loaded the way a master loads them: through the `fmi` 0.8 importer
//! crate (unzip, parse the model description, dlopen `binaries/<platform>/FdemSpecimen.so`,
//! call the C API), on the shipped `ucs` case at a coarse mesh (`element_size` = 5 mm,
//! one solver thread), 50 communication steps of 10 us from t = 0.
//!
//! # Where the FMUs come from
//!
//! The tests use `<target>/fmu/FdemSpecimen.fmu` and `<target>/fmu/FdemSpecimen-fmi3.fmu`,
//! what `scripts/pack-fmu.sh` writes. `<target>` is the directory cargo built this test
//! into: two levels above `CARGO_BIN_EXE_fdem-fmu-describe`, i.e. `$CARGO_TARGET_DIR` or
//! the workspace's `target/`. (A non-release profile uses `<target>/<profile>/fmu`, so
//! that a debug `cargo test` does not overwrite the release FMUs.)
//!
//! Before the first test of a process uses them, the FMUs are checked against what they
//! are packed from: the shared library, the describe tool, `scripts/pack_fmu.py`,
//! `cases/*` and the committed model descriptions. When an FMU is missing or older than
//! any of these, the test packs both itself with
//! `python3 scripts/pack_fmu.py <lib> <describe> <fmu dir>` (`$FDEM_PYTHON` instead of
//! `python3` where set; the script needs only the standard library).
//!
//! - `<describe>` is `CARGO_BIN_EXE_fdem-fmu-describe`, which cargo builds for every
//!   integration test of this package.
//! - `<lib>` is the cdylib `libfdem_fmu.so`. Cargo builds it with the rlib whenever it
//!   builds the library for the tests (the crate types are `cdylib` and `rlib`), but
//!   writes it only into `<target>/<profile>/deps/`; `cargo build` also copies it up to
//!   `<target>/<profile>/`. The newer of the two is used, so the FMU always carries the
//!   code this test was compiled against. (The test build and `cargo build` unify
//!   dependency features differently, so they are two builds of the same source that
//!   write the same file names; after a `cargo build --release` the test build rebuilds
//!   `deps/libfdem_fmu.so` and the FMUs are repacked, which takes about a second.)
//! - Test processes running in parallel (nextest) pack one at a time: a lock file
//!   `<fmu dir>/.pack.lock` (created with `create_new`, removed when done; one older than
//!   ten minutes is taken as left over from a killed run) serialises them, and each
//!   checks freshness again once it holds the lock. The script writes `*.fmu.part` and
//!   renames, so a reader never sees half an FMU.
//! - When the library is missing or packing fails, every test fails with the reason and
//!   the script's output: the tests never pass on FMUs they could not make.
//!
//! # Comparisons
//!
//! "Bitwise" means every Real output compared with `f64::to_bits`, the Integer and
//! Boolean outputs exactly. The hand expectations and their tolerances are stated where
//! they are checked.
//!
//! # Limits of the `fmi` 0.8 importer, and what is done about them
//!
//! - FMI 3 get/set/serialise FMU state is compiled out of the crate (`#[cfg(false)]`),
//!   and its instance's C handle is private, so the FMI 3 state functions are not
//!   exercised here (the fmpy tests call them at the C level); FMI 2 state is.
//! - Its instances hold raw C pointers and are not `Send`. The two-thread test moves
//!   them into their threads in a wrapper that asserts `Send`, which is what the FMU
//!   promises (an instance may be used from another thread than the one that created it,
//!   one thread at a time).
//! - Its logger callbacks forward the FMU's messages to the `log` crate; a small `log`
//!   logger here keeps them per thread, so the tests can check that a refused call was
//!   logged with its reason.

use fdem_fmu::vars::{self, vr, Causality, Type};
use fmi::fmi2::import::Fmi2Import;
use fmi::fmi2::instance::{CoSimulation as _, Common as _, InstanceCS as Fmi2Cs};
use fmi::fmi2::Fmi2Error;
use fmi::fmi3::import::Fmi3Import;
use fmi::fmi3::instance::InstanceCS as Fmi3Cs;
use fmi::fmi3::{CoSimulation as _, Common as _, Fmi3Error, Fmi3Model as _, GetSet as _};
use fmi::traits::FmiStatus as _;
use std::cell::RefCell;
use std::ffi::CString;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use std::time::{Duration, Instant, SystemTime};

/// communication step [s]
const H: f64 = 1e-5;
/// communication steps of a full run
const STEPS: usize = 50;
/// the coarse mesh [m]
const ELEMENT_SIZE: f64 = 5e-3;
const THREADS: i32 = 1;
/// stop time given to SetupExperiment / EnterInitializationMode [s]
const STOP_TIME: f64 = 1e-3;
const VELOCITY: f64 = vars::START_PLATEN_VELOCITY;
const FRICTION: f64 = vars::START_PLATEN_FRICTION;

/// Communication point `k` (every run uses the same sequence, so runs compare bitwise).
fn t(k: usize) -> f64 {
    k as f64 * H
}

// ------------------------------------------------------------------- packing the FMUs

struct Packed {
    fmi2: PathBuf,
    fmi3: PathBuf,
}

fn packed() -> &'static Packed {
    static PACKED: OnceLock<Packed> = OnceLock::new();
    PACKED.get_or_init(|| match ensure_packed() {
        Ok(p) => p,
        Err(e) => panic!("the packed FMUs are not available: {e}"),
    })
}

fn mtime(p: &Path) -> Option<SystemTime> {
    std::fs::metadata(p).and_then(|m| m.modified()).ok()
}

struct PackLock(PathBuf);

impl Drop for PackLock {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

fn pack_lock(path: &Path) -> Result<PackLock, String> {
    let stale_after = Duration::from_secs(600);
    let started = Instant::now();
    loop {
        match std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(path)
        {
            Ok(_) => return Ok(PackLock(path.to_path_buf())),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                let age = mtime(path).and_then(|m| m.elapsed().ok());
                if age.is_some_and(|a| a > stale_after) {
                    let _ = std::fs::remove_file(path);
                    continue;
                }
                if started.elapsed() > stale_after {
                    return Err(format!(
                        "waited {} s for {} (another test packing the FMUs); remove it if no test is running",
                        stale_after.as_secs(),
                        path.display()
                    ));
                }
                std::thread::sleep(Duration::from_millis(100));
            }
            Err(e) => return Err(format!("cannot create {}: {e}", path.display())),
        }
    }
}

fn ensure_packed() -> Result<Packed, String> {
    let describe = PathBuf::from(env!("CARGO_BIN_EXE_fdem-fmu-describe"));
    let profile_dir = describe
        .parent()
        .ok_or("CARGO_BIN_EXE_fdem-fmu-describe has no parent directory")?;
    let target_dir = profile_dir
        .parent()
        .ok_or("the profile directory has no parent (the target directory)")?;
    let out_dir = if profile_dir.file_name().is_some_and(|n| n == "release") {
        target_dir.join("fmu")
    } else {
        profile_dir.join("fmu")
    };
    let root = Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .ok_or("fmu/ has no parent (the workspace root)")?
        .to_path_buf();
    let lib = newest_library(profile_dir)?;
    let script = root.join("scripts").join("pack_fmu.py");
    let newest = newest_input(&root, &[lib.clone(), describe.clone(), script.clone()])?;

    let fmus = Packed {
        fmi2: out_dir.join("FdemSpecimen.fmu"),
        fmi3: out_dir.join("FdemSpecimen-fmi3.fmu"),
    };
    let fresh = || {
        [&fmus.fmi2, &fmus.fmi3]
            .iter()
            .all(|p| mtime(p).is_some_and(|m| m >= newest))
    };
    if fresh() {
        return Ok(fmus);
    }
    std::fs::create_dir_all(&out_dir)
        .map_err(|e| format!("cannot create {}: {e}", out_dir.display()))?;
    let _lock = pack_lock(&out_dir.join(".pack.lock"))?;
    if fresh() {
        return Ok(fmus);
    }
    let tell = run_pack_script(&root, &script, &lib, &describe, &out_dir)?;
    if !fresh() {
        return Err(format!("packing wrote no up-to-date FMUs: {tell}"));
    }
    Ok(fmus)
}

/// The newer of the cdylib `cargo build` copies up and the one the test build writes.
fn newest_library(profile_dir: &Path) -> Result<PathBuf, String> {
    [
        profile_dir.join("libfdem_fmu.so"),
        profile_dir.join("deps").join("libfdem_fmu.so"),
    ]
    .into_iter()
    .filter_map(|p| mtime(&p).map(|m| (m, p)))
    .max()
    .map(|(_, p)| p)
    .ok_or_else(|| {
        format!(
            "no libfdem_fmu.so in {} or its deps/: cargo builds the cdylib with the library; \
                 run `cargo build --release -p fdem-fmu` (or scripts/pack-fmu.sh)",
            profile_dir.display()
        )
    })
}

/// The newest modification time of what the FMUs are packed from: `tools` (the library,
/// the describe tool, the script), the committed model descriptions and `cases/*`.
fn newest_input(root: &Path, tools: &[PathBuf]) -> Result<SystemTime, String> {
    let mut inputs = tools.to_vec();
    for v in ["fmi2", "fmi3"] {
        inputs.push(
            root.join("modelDescription")
                .join(v)
                .join("modelDescription.xml"),
        );
    }
    let cases = std::fs::read_dir(root.join("cases"))
        .map_err(|e| format!("cannot list {}: {e}", root.join("cases").display()))?;
    inputs.extend(
        cases
            .filter_map(|e| e.ok())
            .map(|e| e.path())
            .filter(|p| p.is_file()),
    );
    let mut newest = SystemTime::UNIX_EPOCH;
    for p in &inputs {
        let m = mtime(p).ok_or_else(|| format!("cannot read the time of {}", p.display()))?;
        newest = newest.max(m);
    }
    Ok(newest)
}

/// Run `scripts/pack_fmu.py`; gives the command and its output (for a later error), or
/// the error when it failed.
fn run_pack_script(
    root: &Path,
    script: &Path,
    lib: &Path,
    describe: &Path,
    out_dir: &Path,
) -> Result<String, String> {
    let python = std::env::var("FDEM_PYTHON").unwrap_or_else(|_| "python3".to_string());
    let out = std::process::Command::new(&python)
        .arg(script)
        .arg(lib)
        .arg(describe)
        .arg(out_dir)
        .current_dir(root)
        .output()
        .map_err(|e| format!("cannot run {python} {}: {e}", script.display()))?;
    let tell = format!(
        "`{python} {} {} {} {}` ({}):\n--- stdout\n{}--- stderr\n{}",
        script.display(),
        lib.display(),
        describe.display(),
        out_dir.display(),
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    if !out.status.success() {
        return Err(format!("packing failed: {tell}"));
    }
    Ok(tell)
}

// ------------------------------------------------------------------- the importer's log

/// Keeps the log records of each thread (the FMU calls the logger on the calling thread).
struct Capture;

thread_local! {
    static LOG: RefCell<Vec<String>> = const { RefCell::new(Vec::new()) };
}

impl log::Log for Capture {
    fn enabled(&self, _: &log::Metadata) -> bool {
        true
    }
    fn log(&self, record: &log::Record) {
        let line = format!("{} {}: {}", record.level(), record.target(), record.args());
        LOG.with(|l| l.borrow_mut().push(line));
    }
    fn flush(&self) {}
}

static CAPTURE: Capture = Capture;

fn init_log() {
    if log::set_logger(&CAPTURE).is_ok() {
        log::set_max_level(log::LevelFilter::Info);
    }
}

fn take_log() -> Vec<String> {
    LOG.with(|l| std::mem::take(&mut *l.borrow_mut()))
}

/// The records since the last call have one at level ERROR that contains all of `words`.
fn assert_logged_error(words: &[&str]) {
    let lines = take_log();
    assert!(
        lines
            .iter()
            .any(|l| l.starts_with("ERROR") && words.iter().all(|w| l.contains(w))),
        "no ERROR log record containing {words:?}; the records: {lines:#?}"
    );
}

// ------------------------------------------------------------------- one view of both APIs

/// A refused call (FMI 2 and FMI 3 share the non-OK statuses).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Refused {
    Discard,
    Error,
    Fatal,
}

fn refused2(e: Fmi2Error) -> Refused {
    match e {
        Fmi2Error::Discard => Refused::Discard,
        Fmi2Error::Error => Refused::Error,
        Fmi2Error::Fatal => Refused::Fatal,
        Fmi2Error::TypesPlatformMismatch(p) => panic!("types platform mismatch: {p}"),
    }
}

fn refused3(e: Fmi3Error) -> Refused {
    match e {
        Fmi3Error::Discard => Refused::Discard,
        Fmi3Error::Error => Refused::Error,
        Fmi3Error::Fatal => Refused::Fatal,
    }
}

fn output_vrs(ty: Type) -> Vec<u32> {
    vars::VARIABLES
        .iter()
        .filter(|v| v.causality == Causality::Output && v.ty == ty)
        .map(|v| v.vr)
        .collect()
}

fn name(r: u32) -> &'static str {
    vars::find(r).map_or("?", |v| v.name)
}

/// Every output at one communication point.
#[derive(Debug, Clone, PartialEq)]
struct Outputs {
    real: Vec<f64>,
    integer: Vec<i32>,
    failed: bool,
}

impl Outputs {
    fn real(&self, r: u32) -> f64 {
        let i = output_vrs(Type::Real)
            .iter()
            .position(|&x| x == r)
            .unwrap_or_else(|| panic!("{r} is not a Real output"));
        self.real[i]
    }

    fn integer(&self, r: u32) -> i32 {
        let i = output_vrs(Type::Integer)
            .iter()
            .position(|&x| x == r)
            .unwrap_or_else(|| panic!("{r} is not an Integer output"));
        self.integer[i]
    }

    /// The outputs that differ from `other` in any bit, by name.
    fn differences(&self, other: &Outputs) -> Vec<String> {
        let mut d = Vec::new();
        for ((r, a), b) in output_vrs(Type::Real)
            .iter()
            .zip(&self.real)
            .zip(&other.real)
        {
            if a.to_bits() != b.to_bits() {
                d.push(format!("{} {a:e} != {b:e}", name(*r)));
            }
        }
        for ((r, a), b) in output_vrs(Type::Integer)
            .iter()
            .zip(&self.integer)
            .zip(&other.integer)
        {
            if a != b {
                d.push(format!("{} {a} != {b}", name(*r)));
            }
        }
        if self.failed != other.failed {
            d.push(format!("failed {} != {}", self.failed, other.failed));
        }
        d
    }
}

fn assert_bitwise(got: &Outputs, want: &Outputs, what: &str) {
    let d = got.differences(want);
    assert!(d.is_empty(), "{what}: outputs differ in the bits: {d:?}");
}

fn assert_runs_bitwise(got: &[Outputs], want: &[Outputs], what: &str) {
    assert_eq!(
        got.len(),
        want.len(),
        "{what}: number of communication points"
    );
    for (k, (g, w)) in got.iter().zip(want).enumerate() {
        assert_bitwise(g, w, &format!("{what}, communication point {k}"));
    }
}

/// What the tests do with an instance of either version.
trait Slave {
    fn set_reals(&mut self, vrs: &[u32], values: &[f64]) -> Result<(), Refused>;
    fn get_reals(&mut self, vrs: &[u32]) -> Result<Vec<f64>, Refused>;
    fn try_outputs(&mut self) -> Result<Outputs, Refused>;
    fn step(&mut self, t: f64, h: f64) -> Result<(), Refused>;

    fn outputs(&mut self) -> Outputs {
        self.try_outputs().expect("getting the outputs")
    }

    /// Step from communication point `from` to `to`; the outputs at `from + 1 ..= to`.
    fn run(&mut self, from: usize, to: usize) -> Vec<Outputs> {
        (from..to)
            .map(|k| {
                self.step(t(k), H)
                    .unwrap_or_else(|e| panic!("DoStep({:e}, {H:e}): {e:?}", t(k)));
                self.outputs()
            })
            .collect()
    }
}

impl Slave for Fmi2Cs {
    fn set_reals(&mut self, vrs: &[u32], values: &[f64]) -> Result<(), Refused> {
        self.set_real(vrs, values).map(drop).map_err(refused2)
    }

    fn get_reals(&mut self, vrs: &[u32]) -> Result<Vec<f64>, Refused> {
        let mut v = vec![f64::NAN; vrs.len()];
        self.get_real(vrs, &mut v).map_err(refused2)?;
        Ok(v)
    }

    fn try_outputs(&mut self) -> Result<Outputs, Refused> {
        let real = self.get_reals(&output_vrs(Type::Real))?;
        let ivrs = output_vrs(Type::Integer);
        let mut integer = vec![-1; ivrs.len()];
        self.get_integer(&ivrs, &mut integer).map_err(refused2)?;
        let mut failed = [-1];
        self.get_boolean(&output_vrs(Type::Boolean), &mut failed)
            .map_err(refused2)?;
        assert!(
            failed[0] == 0 || failed[0] == 1,
            "fmi2Boolean {}",
            failed[0]
        );
        Ok(Outputs {
            real,
            integer,
            failed: failed[0] != 0,
        })
    }

    fn step(&mut self, t: f64, h: f64) -> Result<(), Refused> {
        self.do_step(t, h, true).map(drop).map_err(refused2)
    }
}

impl Slave for Fmi3Cs {
    fn set_reals(&mut self, vrs: &[u32], values: &[f64]) -> Result<(), Refused> {
        self.set_float64(vrs, values).map(drop).map_err(refused3)
    }

    fn get_reals(&mut self, vrs: &[u32]) -> Result<Vec<f64>, Refused> {
        let mut v = vec![f64::NAN; vrs.len()];
        self.get_float64(vrs, &mut v).map_err(refused3)?;
        Ok(v)
    }

    fn try_outputs(&mut self) -> Result<Outputs, Refused> {
        let real = self.get_reals(&output_vrs(Type::Real))?;
        let ivrs = output_vrs(Type::Integer);
        let mut integer = vec![-1; ivrs.len()];
        self.get_int32(&ivrs, &mut integer).map_err(refused3)?;
        let mut failed = [true];
        self.get_boolean(&output_vrs(Type::Boolean), &mut failed)
            .map_err(refused3)?;
        Ok(Outputs {
            real,
            integer,
            failed: failed[0],
        })
    }

    fn step(&mut self, t: f64, h: f64) -> Result<(), Refused> {
        let (mut event, mut terminate, mut early, mut last) = (true, true, true, f64::NAN);
        let r = self
            .do_step(
                t,
                h,
                false,
                &mut event,
                &mut terminate,
                &mut early,
                &mut last,
            )
            .map(drop)
            .map_err(refused3);
        if r.is_ok() {
            assert!(
                !event && !early && !terminate,
                "fmi3DoStep flags: event {event}, early {early}, terminate {terminate}"
            );
            assert_eq!(
                last.to_bits(),
                (t + h).to_bits(),
                "fmi3DoStep lastSuccessfulTime"
            );
        }
        r
    }
}

// ------------------------------------------------------------------- set-up

fn import2() -> Fmi2Import {
    init_log();
    fmi::import::from_path(&packed().fmi2).expect("the fmi crate must import FdemSpecimen.fmu")
}

fn import3() -> Fmi3Import {
    init_log();
    fmi::import::from_path(&packed().fmi3).expect("the fmi crate must import FdemSpecimen-fmi3.fmu")
}

fn fmi2_instantiate(import: &Fmi2Import, name: &str) -> Fmi2Cs {
    import
        .instantiate_cs(name, false, true)
        .expect("fmi2Instantiate (co-simulation)")
}

/// Parameters, the velocity input and the experiment: ready for EnterInitializationMode.
fn fmi2_setup(i: &mut Fmi2Cs, element_size: f64, velocity: f64, stop: f64) {
    i.set_real(&[vr::ELEMENT_SIZE], &[element_size])
        .expect("fmi2SetReal element_size");
    i.set_integer(&[vr::THREADS], &[THREADS])
        .expect("fmi2SetInteger threads");
    i.set_real(&[vr::PLATEN_VELOCITY], &[velocity])
        .expect("fmi2SetReal platen_velocity");
    i.setup_experiment(None, 0.0, Some(stop))
        .expect("fmi2SetupExperiment");
}

fn fmi2_initialize(i: &mut Fmi2Cs) {
    i.enter_initialization_mode()
        .expect("fmi2EnterInitializationMode");
    i.exit_initialization_mode()
        .expect("fmi2ExitInitializationMode");
}

fn fmi2_ready_with(import: &Fmi2Import, name: &str, element_size: f64, velocity: f64) -> Fmi2Cs {
    let mut i = fmi2_instantiate(import, name);
    fmi2_setup(&mut i, element_size, velocity, STOP_TIME);
    fmi2_initialize(&mut i);
    i
}

fn fmi2_ready(import: &Fmi2Import, name: &str, velocity: f64) -> Fmi2Cs {
    fmi2_ready_with(import, name, ELEMENT_SIZE, velocity)
}

fn fmi3_ready(import: &Fmi3Import, name: &str, velocity: f64) -> Fmi3Cs {
    let mut i = import
        .instantiate_cs(name, false, true, false, false, &[])
        .expect("fmi3InstantiateCoSimulation");
    i.set_float64(&[vr::ELEMENT_SIZE], &[ELEMENT_SIZE])
        .expect("fmi3SetFloat64 element_size");
    i.set_int32(&[vr::THREADS], &[THREADS])
        .expect("fmi3SetInt32 threads");
    i.set_float64(&[vr::PLATEN_VELOCITY], &[velocity])
        .expect("fmi3SetFloat64 platen_velocity");
    i.enter_initialization_mode(None, 0.0, Some(STOP_TIME))
        .expect("fmi3EnterInitializationMode");
    i.exit_initialization_mode()
        .expect("fmi3ExitInitializationMode");
    i
}

/// An FMI 2 run never rolled back: the outputs at communication points 0 ..= STEPS.
fn reference(import: &Fmi2Import, velocity: f64) -> Vec<Outputs> {
    let mut i = fmi2_ready(import, "reference", velocity);
    let mut out = vec![i.outputs()];
    out.extend(i.run(0, STEPS));
    out
}

fn ucs_case() -> fdem::Case {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../cases/ucs.toml");
    fdem::Case::load(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(f64::MIN_POSITIVE)
}

// ------------------------------------------------------------------- the tests

/// The parameters and inputs an instance was set up with, read back through
/// fmi2GetReal, fmi2GetInteger and fmi2GetString.
fn assert_set_up_values_read_back(i: &mut Fmi2Cs) {
    assert_eq!(
        i.get_reals(&[vr::PLATEN_VELOCITY, vr::PLATEN_FRICTION]),
        Ok(vec![VELOCITY, FRICTION])
    );
    assert_eq!(i.get_reals(&[vr::ELEMENT_SIZE]), Ok(vec![ELEMENT_SIZE]));
    let mut threads = [-1];
    i.get_integer(&[vr::THREADS], &mut threads)
        .expect("fmi2GetInteger threads");
    assert_eq!(threads, [THREADS]);
    let mut case_name = [CString::default()];
    i.get_string(&[vr::CASE], &mut case_name)
        .expect("fmi2GetString case");
    assert_eq!(case_name[0].to_str(), Ok(vars::START_CASE));
}

/// The outputs at 50 x 10 us: loaded, elastic, not failed, in one piece, finite
/// non-negative kinetic energy and crack lengths, `fracture_energy` near 0 while no joint
/// is damaged (the test's comment says why); `e` is Young's modulus.
fn assert_loaded_and_elastic(o: &Outputs, at: &str, e: f64) {
    let pd = o.real(vr::PLATEN_DISPLACEMENT);
    let (force, stress) = (o.real(vr::AXIAL_FORCE), o.real(vr::AXIAL_STRESS));
    let strain = o.real(vr::AXIAL_STRAIN);
    assert!(
        stress > 0.0,
        "{at}: the specimen is in compression, axial_stress = {stress:e}"
    );
    assert!(o.real(vr::PEAK_AXIAL_STRESS) >= stress);
    let ratio = stress / (e * strain);
    assert!(
        (0.6..=1.05).contains(&ratio),
        "{at}: axial_stress / (E strain) = {ratio}: not elastic loading"
    );
    assert!(!o.failed, "{at}: failed");
    assert!(o.integer(vr::FRAGMENTS) >= 1, "{at}: fragments");
    for r in [
        vr::BROKEN_JOINTS_TENSILE,
        vr::BROKEN_JOINTS_SHEAR,
        vr::BROKEN_JOINTS_MIXED,
        vr::DAMAGED_JOINTS,
    ] {
        assert!(o.integer(r) >= 0, "{at}: {}", name(r));
    }
    for r in [
        vr::KINETIC_ENERGY,
        vr::CRACK_LENGTH_TENSILE,
        vr::CRACK_LENGTH_SHEAR,
    ] {
        let x = o.real(r);
        assert!(x.is_finite() && x >= 0.0, "{at}: {} = {x:e}", name(r));
    }
    // fracture_energy is the joints' integrated work less their elastic energy: with
    // no joint damaged it is only the quadrature error of that integral, which can
    // be of either sign (-1.2e-3 J/m here, 2e-5 of the platen work F d)
    let (gf, work) = (o.real(vr::FRACTURE_ENERGY), force * pd);
    if o.integer(vr::DAMAGED_JOINTS) == 0 {
        assert!(
            gf.abs() <= 1e-4 * work,
            "{at}: fracture_energy {gf:e} J/m with no joint damaged (F d = {work:e} J/m)"
        );
    } else {
        assert!(
            gf >= -1e-4 * work,
            "{at}: fracture_energy {gf:e} J/m (F d = {work:e} J/m)"
        );
    }
    assert!(o.real(vr::KINETIC_ENERGY) > 0.0, "{at}: the specimen moves");
}

/// FMI 2, one run checked against what the outputs must be by construction:
/// - `platen_displacement` = v t: the top platen moves at the held input velocity, the
///   solver adds v dt over n equal substeps that land on the point; tolerance 1e-12
///   relative (a few thousand additions of rounding 1e-16 each);
/// - `axial_strain` = `platen_displacement` / H with H the case's specimen height
///   (`fdem::Case::load(cases/ucs.toml)`, `geometry.specimen_height()`, 0.12 m): the
///   same division of the same numbers, so exactly;
/// - `axial_stress` = `axial_force` / W with W the specimen width: 1e-15 relative;
/// - `peak_axial_stress` = the largest `axial_stress` at a communication point so far
///   (and at t = 0), not below 0: exactly;
/// - at 50 x 10 us the specimen is loaded (stress > 0), elastic (stress within 60 %..105 %
///   of E x strain, the joints and the dynamics make it softer than E), not failed, in
///   one piece, with finite non-negative kinetic energy and crack lengths;
///   `fracture_energy` (joint work less joint elastic energy) is within 1e-4 x F d of 0
///   while no joint is damaged: it is then only the quadrature error of the joint work
///   (observed: -1.2e-3 J/m, slightly negative, 2e-5 of F d).
#[test]
fn fmi2_outputs_match_hand_expectations() {
    let case = ucs_case();
    let height = case.geometry.specimen_height();
    let width = case.geometry.specimen_width();
    assert_eq!(
        (width, height),
        (0.06, 0.12),
        "the shipped ucs case is 60 x 120 mm"
    );
    let e = case.material.youngs_modulus;

    let import = import2();
    let mut i = fmi2_ready(&import, "hand", VELOCITY);
    assert_set_up_values_read_back(&mut i);

    let o0 = i.outputs();
    assert_eq!(o0.real(vr::PLATEN_DISPLACEMENT), 0.0);
    assert_eq!(o0.real(vr::AXIAL_STRAIN), 0.0);
    let mut max_stress = o0.real(vr::AXIAL_STRESS);
    for (k, o) in (1..=STEPS).zip(i.run(0, STEPS)) {
        let at = format!("t = {:e} s", t(k));
        let pd = o.real(vr::PLATEN_DISPLACEMENT);
        assert!(
            rel(pd, VELOCITY * t(k)) <= 1e-12,
            "{at}: platen_displacement {pd:e} != v t = {:e}",
            VELOCITY * t(k)
        );
        assert_eq!(
            o.real(vr::AXIAL_STRAIN),
            pd / height,
            "{at}: axial_strain = platen_displacement / H"
        );
        let (force, stress) = (o.real(vr::AXIAL_FORCE), o.real(vr::AXIAL_STRESS));
        assert!(
            rel(stress, force / width) <= 1e-15,
            "{at}: axial_stress {stress:e} != force / W = {:e}",
            force / width
        );
        max_stress = max_stress.max(stress);
        assert_eq!(
            o.real(vr::PEAK_AXIAL_STRESS),
            max_stress.max(0.0),
            "{at}: peak_axial_stress"
        );
        if k == STEPS {
            assert_loaded_and_elastic(&o, &at, e);
        }
    }
    i.terminate().expect("fmi2Terminate");
}

/// FMI 2 get/set FMU state: a state taken at t1 = 20 steps, the run continued with a
/// changed velocity, the state set back: the velocity input is the one of t1 again, the
/// outputs are those of t1, and the run on to t2 = 50 steps gives the reference run's
/// outputs bitwise at every point. The same state set a second time, and a state updated
/// in place (`fmi2GetFMUstate` into an existing state) at 35 steps, do the same.
#[test]
fn fmi2_state_rollback_is_bitwise() {
    let import = import2();
    let want = reference(&import, VELOCITY);
    let (t1, t2) = (20, STEPS);

    let mut i = fmi2_ready(&import, "rollback", VELOCITY);
    assert_runs_bitwise(&i.run(0, t1), &want[1..=t1], "before the state");
    let s1 = i.get_fmu_state().expect("fmi2GetFMUstate at t1");

    i.set_reals(&[vr::PLATEN_VELOCITY], &[3.0 * VELOCITY])
        .expect("a faster platen");
    let changed = i.run(t1, 35);
    assert!(
        changed.last().expect("steps").real(vr::PLATEN_DISPLACEMENT)
            > want[35].real(vr::PLATEN_DISPLACEMENT),
        "the faster platen must travel further (else this test proves nothing)"
    );

    i.set_fmu_state(&s1)
        .ok()
        .expect("fmi2SetFMUstate back to t1");
    assert_eq!(
        i.get_reals(&[vr::PLATEN_VELOCITY, vr::PLATEN_FRICTION]),
        Ok(vec![VELOCITY, FRICTION]),
        "the inputs of t1 come back with the state"
    );
    assert_bitwise(
        &i.outputs(),
        &want[t1],
        "right after setting the state of t1",
    );
    assert_runs_bitwise(&i.run(t1, t2), &want[t1 + 1..=t2], "rolled back to t1");

    i.set_fmu_state(&s1)
        .ok()
        .expect("fmi2SetFMUstate to t1 a second time");
    let part = i.run(t1, 35);
    assert_runs_bitwise(&part, &want[t1 + 1..=35], "rolled back to t1 again");
    i.update_fmu_state(&s1)
        .ok()
        .expect("fmi2GetFMUstate into the existing state at 35");
    i.run(35, t2);
    i.set_fmu_state(&s1).ok().expect("fmi2SetFMUstate to 35");
    assert_bitwise(
        &i.outputs(),
        &want[35],
        "right after setting the state of 35",
    );
    assert_runs_bitwise(&i.run(35, t2), &want[36..=t2], "rolled back to 35");
}

/// FMI 2 serialise/deserialise: the state of t1 = 20 steps serialised (it starts with the
/// `FDEMFMU1` magic), deserialised into the same instance and into a fresh instance of
/// the same parameters, set there and run on to 50 steps: the reference outputs bitwise.
/// Refused with Error: bytes that are not a state, and the state set into an instance
/// of another mesh (the model fingerprint differs).
#[test]
fn fmi2_serialized_state_restores_bitwise() {
    let import = import2();
    let want = reference(&import, VELOCITY);
    let t1 = 20;

    let mut a = fmi2_ready(&import, "serializer", VELOCITY);
    a.run(0, t1);
    let s = a.get_fmu_state().expect("fmi2GetFMUstate");
    let bytes = a.serialize_fmu_state(&s).expect("fmi2SerializeFMUstate");
    assert!(
        bytes.starts_with(b"FDEMFMU1"),
        "serialised state header: {:?}",
        &bytes[..bytes.len().min(8)]
    );
    a.run(t1, STEPS);

    let back = a
        .deserialize_fmu_state(&bytes)
        .expect("fmi2DeSerializeFMUstate");
    a.set_fmu_state(&back)
        .ok()
        .expect("fmi2SetFMUstate (deserialised, same instance)");
    assert_bitwise(
        &a.outputs(),
        &want[t1],
        "same instance, after the deserialised state",
    );
    assert_runs_bitwise(
        &a.run(t1, STEPS),
        &want[t1 + 1..],
        "same instance from the deserialised state",
    );

    let mut b = fmi2_ready(&import, "deserializer", VELOCITY);
    let sb = b
        .deserialize_fmu_state(&bytes)
        .expect("fmi2DeSerializeFMUstate (fresh instance)");
    b.set_fmu_state(&sb)
        .ok()
        .expect("fmi2SetFMUstate (fresh instance)");
    assert_bitwise(
        &b.outputs(),
        &want[t1],
        "fresh instance, after the deserialised state",
    );
    assert_runs_bitwise(
        &b.run(t1, STEPS),
        &want[t1 + 1..],
        "fresh instance from the deserialised state",
    );

    take_log();
    let mut junk = bytes.clone();
    junk[..8].copy_from_slice(b"NOTASTAT");
    assert_eq!(
        b.deserialize_fmu_state(&junk).map(drop).map_err(refused2),
        Err(Refused::Error)
    );
    assert_logged_error(&["FDEMFMU1"]);
    assert_eq!(
        b.deserialize_fmu_state(&bytes[..bytes.len() / 2])
            .map(drop)
            .map_err(refused2),
        Err(Refused::Error),
        "a truncated state"
    );
    take_log();

    let mut c = fmi2_ready_with(&import, "other-mesh", 6e-3, VELOCITY);
    let sc = c
        .deserialize_fmu_state(&bytes)
        .expect("deserialising does not look at the model");
    let before = c.outputs();
    assert_eq!(
        c.set_fmu_state(&sc).ok().map(drop).map_err(refused2),
        Err(Refused::Error)
    );
    assert_logged_error(&["another model"]);
    assert_bitwise(&c.outputs(), &before, "the refused state changed nothing");
}

/// FMI 3 through the importer: the same inputs give the FMI 2 run's outputs bitwise at
/// every communication point (one library, one solver); `time` is exactly the point the
/// step landed on; `fmi3DoStep`'s flags are false and `lastSuccessfulTime` = t + h.
#[test]
fn fmi3_matches_fmi2_bitwise() {
    let want = reference(&import2(), VELOCITY);
    let import = import3();
    let mut i = fmi3_ready(&import, "fmi3", VELOCITY);
    assert_eq!(i.get_reals(&[vr::TIME]), Ok(vec![0.0]));
    assert_bitwise(&i.outputs(), &want[0], "FMI 3 after initialization");
    for k in 0..STEPS {
        i.step(t(k), H)
            .unwrap_or_else(|e| panic!("fmi3DoStep at {:e}: {e:?}", t(k)));
        assert_eq!(
            i.get_reals(&[vr::TIME]).map(|v| v[0].to_bits()),
            Ok((t(k) + H).to_bits()),
            "time after the step from {:e}",
            t(k)
        );
        assert_bitwise(
            &i.outputs(),
            &want[k + 1],
            &format!("FMI 3 vs FMI 2 at {:e} s", t(k + 1)),
        );
    }
    i.terminate().expect("fmi3Terminate");
}

/// A refused input changes nothing: platen_velocity = NaN or inf and platen_friction = -1
/// (one by one, and with a valid value in the same call, which must not be applied either)
/// give Error with the variable named in the log; an output and a fixed parameter after
/// initialization are refused too. The inputs read back as before, the outputs are the
/// same bits, and the run goes on with the previous inputs to the reference outputs.
/// FMI 2 over a full run; FMI 3 for the same refusals and the next steps.
#[test]
fn refused_inputs_change_nothing() {
    let import = import2();
    let want = reference(&import, VELOCITY);
    let k = 20;

    let mut i = fmi2_ready(&import, "refusals", VELOCITY);
    i.run(0, k);
    let before = i.outputs();
    refuse_inputs(&mut i, "FMI 2");
    assert_bitwise(
        &i.outputs(),
        &before,
        "FMI 2 outputs after the refused sets",
    );
    assert_runs_bitwise(
        &i.run(k, STEPS),
        &want[k + 1..],
        "FMI 2 after the refused sets",
    );

    let import3 = import3();
    let mut j = fmi3_ready(&import3, "refusals3", VELOCITY);
    j.run(0, 5);
    let before = j.outputs();
    refuse_inputs(&mut j, "FMI 3");
    assert_bitwise(
        &j.outputs(),
        &before,
        "FMI 3 outputs after the refused sets",
    );
    assert_runs_bitwise(&j.run(5, 10), &want[6..=10], "FMI 3 after the refused sets");
}

fn refuse_inputs(i: &mut impl Slave, api: &str) {
    take_log();
    let cases: [(&[u32], &[f64], &str); 6] = [
        (&[vr::PLATEN_VELOCITY], &[f64::NAN], "platen_velocity"),
        (&[vr::PLATEN_VELOCITY], &[f64::INFINITY], "platen_velocity"),
        (&[vr::PLATEN_FRICTION], &[-1.0], "platen_friction"),
        (
            &[vr::PLATEN_VELOCITY, vr::PLATEN_FRICTION],
            &[0.25, -1.0],
            "platen_friction",
        ),
        (&[vr::AXIAL_STRESS], &[1.0], "output"),
        (&[vr::ELEMENT_SIZE], &[1e-2], "element_size"),
    ];
    for (vrs, values, word) in cases {
        assert_eq!(
            i.set_reals(vrs, values),
            Err(Refused::Error),
            "{api}: set {vrs:?} = {values:?}"
        );
        assert_logged_error(&[word]);
        assert_eq!(
            i.get_reals(&[vr::PLATEN_VELOCITY, vr::PLATEN_FRICTION, vr::ELEMENT_SIZE]),
            Ok(vec![VELOCITY, FRICTION, ELEMENT_SIZE]),
            "{api}: the inputs and parameters after the refused set {vrs:?} = {values:?}"
        );
    }
}

/// Calls in the wrong state return Error, log "illegal call sequence" (or the reason)
/// and leave the instance usable: DoStep, GetReal, Terminate before initialization;
/// DoStep in Initialization Mode; after initialization DoStep from the wrong point, with
/// h = 0, h < 0, h = NaN and past the stop time; FMI 2 GetReal of time (FMI 3 only).
/// The normal sequence then gives the reference outputs bitwise; after Terminate the
/// outputs are readable and DoStep is refused; Reset and a second run give the
/// reference again. FMI 3: DoStep before initialization, then a normal run.
#[test]
fn wrong_call_order_is_refused_and_recoverable() {
    let import = import2();
    let want = reference(&import, VELOCITY);
    let n = 10;

    let mut i = fmi2_instantiate(&import, "order");
    take_log();
    assert_refused_before_initialization(&mut i);

    fmi2_setup(&mut i, ELEMENT_SIZE, VELOCITY, t(n));
    i.enter_initialization_mode()
        .expect("fmi2EnterInitializationMode");
    assert_eq!(
        i.step(0.0, H),
        Err(Refused::Error),
        "DoStep in Initialization Mode"
    );
    assert_logged_error(&["fmi2DoStep", "illegal call sequence"]);
    i.exit_initialization_mode()
        .expect("fmi2ExitInitializationMode");

    assert_bad_steps_refused(&mut i, n);
    assert_bitwise(&i.outputs(), &want[0], "after the refused calls");
    assert_runs_bitwise(
        &i.run(0, n),
        &want[1..=n],
        "the normal sequence after the refused calls",
    );
    assert_eq!(
        i.step(t(n), H),
        Err(Refused::Error),
        "DoStep past the stop time"
    );
    assert_logged_error(&["stop time"]);

    i.terminate().expect("fmi2Terminate");
    assert_bitwise(&i.outputs(), &want[n], "outputs after Terminate");
    assert_eq!(
        i.step(t(n), H),
        Err(Refused::Error),
        "DoStep after Terminate"
    );
    assert_logged_error(&["fmi2DoStep", "illegal call sequence"]);

    i.reset().expect("fmi2Reset");
    fmi2_setup(&mut i, ELEMENT_SIZE, VELOCITY, STOP_TIME);
    fmi2_initialize(&mut i);
    assert_bitwise(&i.outputs(), &want[0], "after Reset");
    assert_runs_bitwise(&i.run(0, n), &want[1..=n], "the run after Reset");

    fmi3_step_before_initialization_is_refused(&want, n);
}

/// FMI 2 DoStep, GetReal and Terminate before initialization: Error, logged.
fn assert_refused_before_initialization(i: &mut Fmi2Cs) {
    assert_eq!(
        i.step(0.0, H),
        Err(Refused::Error),
        "DoStep before initialization"
    );
    assert_logged_error(&["fmi2DoStep", "illegal call sequence"]);
    assert_eq!(
        i.try_outputs().map(drop),
        Err(Refused::Error),
        "GetReal before initialization"
    );
    assert_logged_error(&["illegal call sequence"]);
    assert_eq!(
        i.terminate().map(drop).map_err(refused2),
        Err(Refused::Error),
        "Terminate before initialization"
    );
    assert_logged_error(&["fmi2Terminate", "illegal call sequence"]);
}

/// FMI 2 DoStep from the wrong point, with h = 0, h < 0, h = NaN and past the stop time
/// `t(n)`, and GetReal of time (FMI 3 only): Error, logged with the reason.
fn assert_bad_steps_refused(i: &mut Fmi2Cs, n: usize) {
    for (tc, h, why, word) in [
        (
            t(5),
            H,
            "from the wrong communication point",
            "currentCommunicationPoint",
        ),
        (0.0, 0.0, "h = 0", "communicationStepSize"),
        (0.0, -H, "h < 0", "communicationStepSize"),
        (0.0, f64::NAN, "h = NaN", "communicationStepSize"),
        (0.0, 2.0 * t(n), "past the stop time", "stop time"),
    ] {
        assert_eq!(i.step(tc, h), Err(Refused::Error), "DoStep {why}");
        assert_logged_error(&[word]);
    }
    assert_eq!(
        i.get_reals(&[vr::TIME]),
        Err(Refused::Error),
        "FMI 2 GetReal of time"
    );
    assert_logged_error(&["FMI 3 only"]);
}

/// FMI 3 DoStep before initialization: Error, logged; then a normal run of `n` steps
/// gives the reference `want`.
fn fmi3_step_before_initialization_is_refused(want: &[Outputs], n: usize) {
    let import3 = import3();
    let mut j = import3
        .instantiate_cs("order3", false, true, false, false, &[])
        .expect("fmi3InstantiateCoSimulation");
    take_log();
    assert_eq!(
        j.step(0.0, H),
        Err(Refused::Error),
        "fmi3DoStep before initialization"
    );
    assert_logged_error(&["fmi3DoStep", "illegal call sequence"]);
    drop(j);
    let mut j = fmi3_ready(&import3, "order3", VELOCITY);
    assert_runs_bitwise(&j.run(0, n), &want[1..=n], "FMI 3 after a refused DoStep");
}

/// An importer instance moved to the thread that runs it (see the file header).
struct Moved<T>(T);

// SAFETY: the FMU allows an instance to be called from another thread than the one that
// created it, one thread at a time; each `Moved` is used by exactly one thread.
unsafe impl<T> Send for Moved<T> {}

impl<T> Moved<T> {
    /// (a method, so that a `move` closure captures the whole `Moved`, not its field)
    fn into_inner(self) -> T {
        self.0
    }
}

/// Two instances of one loaded library, created on this thread, stepped at the same time
/// from two threads with different inputs (0.1 and 0.2 m/s): each gives bitwise the
/// outputs of a run of its own input alone in the process.
#[test]
fn two_instances_in_two_threads_match_single_runs() {
    let import = import2();
    let (va, vb) = (VELOCITY, 2.0 * VELOCITY);
    let want_a = reference(&import, va);
    let want_b = reference(&import, vb);
    assert!(
        !want_a[STEPS].differences(&want_b[STEPS]).is_empty(),
        "the two inputs must give different outputs (else this test proves nothing)"
    );

    let a = Moved(fmi2_ready(&import, "thread-a", va));
    let b = Moved(fmi2_ready(&import, "thread-b", vb));
    let barrier = std::sync::Barrier::new(2);
    let (got_a, got_b) = std::thread::scope(|s| {
        let run = |m: Moved<Fmi2Cs>| {
            let barrier = &barrier;
            move || {
                let mut i = m.into_inner();
                let mut out = vec![i.outputs()];
                barrier.wait();
                out.extend(i.run(0, STEPS));
                i.terminate().expect("fmi2Terminate in the worker thread");
                out
            }
        };
        let ha = s.spawn(run(a));
        let hb = s.spawn(run(b));
        (
            ha.join().expect("thread a panicked"),
            hb.join().expect("thread b panicked"),
        )
    });
    assert_runs_bitwise(&got_a, &want_a, "instance a (0.1 m/s) in its thread");
    assert_runs_bitwise(&got_b, &want_b, "instance b (0.2 m/s) in its thread");
}

/// `mesh_seed`: -1 (the case's, 0 for the shipped ucs) by default; set to 2, the model is
/// another mesh of the case (its stresses differ from the default's at the same points,
/// by less than the mesh scatter); below -1 it is refused and nothing changes.
#[test]
fn fmi2_mesh_seed_picks_the_realisation() {
    let import = import2();
    let default = reference(&import, VELOCITY);
    let mut plain = fmi2_ready(&import, "plain", VELOCITY);
    let mut seed = [0];
    plain
        .get_integer(&[vr::MESH_SEED], &mut seed)
        .expect("fmi2GetInteger mesh_seed");
    assert_eq!(seed, [-1], "the default");
    drop(plain);
    let mut i = fmi2_instantiate(&import, "seeded");
    fmi2_setup(&mut i, ELEMENT_SIZE, VELOCITY, STOP_TIME);
    assert!(
        i.set_integer(&[vr::MESH_SEED], &[-2]).is_err(),
        "-2 refused"
    );
    i.set_integer(&[vr::MESH_SEED], &[2])
        .expect("fmi2SetInteger mesh_seed");
    fmi2_initialize(&mut i);
    i.get_integer(&[vr::MESH_SEED], &mut seed)
        .expect("fmi2GetInteger mesh_seed");
    assert_eq!(seed, [2]);
    let mut seeded = vec![i.outputs()];
    seeded.extend(i.run(0, STEPS));
    let (a, b) = (
        default[STEPS].real(vr::AXIAL_STRESS),
        seeded[STEPS].real(vr::AXIAL_STRESS),
    );
    assert!(a != b, "seed 2 gives the default mesh's stress {a}");
    assert!(rel(b, a) < 0.1, "seed 2: {b} against {a}");
}
