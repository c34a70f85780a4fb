//! `fdem`: the command-line tool of the FDEM rock-fracture solver.
//!
//! * `fdem run CASE` runs a case to its stop rule and writes `series.csv` and `summary.json`;
//! * `fdem bench [CASE]` times the step and prints triangle-steps per second and stage times;
//! * `fdem mesh CASE` prints the mesh statistics as JSON.

use anyhow::{anyhow, bail, Context, Result};
use clap::{Args, Parser, Subcommand};
use fdem::run::output::{self, CaseSource, ResultOptions, ResultWriter, WriterStats};
use fdem::run::{
    self, checkpoint, progress_fraction, RunError, RunOptions, SeriesWriter, StopReason, Summary,
};
use fdem::setup::case::Case;
use fdem::solver::Solver;
use indicatif::{ProgressBar, ProgressStyle};
use std::cell::RefCell;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

#[derive(Parser, Debug)]
#[command(name = "fdem", version, about = "2-D FDEM rock-fracture solver")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Run a case to its stop rule; writes DIR/series.csv, DIR/summary.json and
    /// DIR/result.nc (NetCDF-4, UGRID).
    Run(RunArgs),
    /// Time the solver step: triangle-steps per second, stage times, memory per triangle.
    Bench(BenchArgs),
    /// Mesh a case and print the mesh statistics as JSON.
    Mesh(MeshArgs),
}

#[derive(Args, Debug)]
struct RunArgs {
    /// case file (TOML); with --resume, optional: given, it must be the case of the
    /// checkpoint (with the same overrides)
    #[arg(required_unless_present = "resume")]
    case: Option<PathBuf>,
    /// output directory [default: out/<case file stem>]
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// element size h [m], overriding the case's
    #[arg(long, value_name = "H", value_parser = parse_positive, allow_negative_numbers = true)]
    element_size: Option<f64>,
    /// mesh realisation, overriding the case's `mesh.seed` (0: the mesh as always; another
    /// integer: a different mesh of the same element size and quality)
    #[arg(long, value_name = "N")]
    mesh_seed: Option<u64>,
    /// worker threads [default: all cores]
    #[arg(long, value_name = "N")]
    threads: Option<usize>,
    /// no progress bar and no set-up messages (the final summary is still printed)
    #[arg(long)]
    quiet: bool,
    /// write the solver state at the end to FILE (for `fdem bench --state FILE`)
    #[arg(long, value_name = "FILE")]
    save_state: Option<PathBuf>,
    /// do not write DIR/result.nc
    #[arg(long)]
    no_netcdf: bool,
    /// replace the files of an earlier run in DIR (without it, a DIR holding result.nc,
    /// series.csv or summary.json is refused)
    #[arg(long)]
    overwrite: bool,
    /// interval of the field frames in result.nc [s] (0 = about 100 frames)
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    frame_interval: Option<f64>,
    /// fields of the frames, comma separated (displacement, velocity, stress,
    /// principal_stress, fragment, damage, damage_type, broken, break_time)
    #[arg(long, value_name = "LIST", value_delimiter = ',')]
    fields: Option<Vec<String>>,
    /// floating-point width of the fields: f32 or f64
    #[arg(long, value_name = "P")]
    precision: Option<String>,
    /// deflate level of result.nc, 0 (off) to 9
    #[arg(long, value_name = "N")]
    deflate: Option<u32>,
    /// wall time between checkpoints (DIR/checkpoint), e.g. 30s, 10m, 1h; 0 = none but
    /// the one a stop by a signal writes
    #[arg(long, value_name = "DURATION", default_value = "5m", value_parser = parse_duration)]
    checkpoint_every: Duration,
    /// continue the stopped run of DIR from its last good checkpoint (to the same bits
    /// as the run in one go)
    #[arg(long, value_name = "DIR")]
    resume: Option<PathBuf>,
    /// keep the checkpoints when the run finishes (they are removed by default)
    #[arg(long)]
    keep_checkpoint: bool,
}

#[derive(Args, Debug)]
struct BenchArgs {
    /// case file (TOML)
    #[arg(default_value = "cases/ucs.toml")]
    case: PathBuf,
    /// timed steps
    #[arg(long, default_value_t = 200)]
    steps: u64,
    /// untimed steps before the timed ones
    #[arg(long, default_value_t = 20)]
    warmup: u64,
    /// worker threads [default: all cores]
    #[arg(long, value_name = "N")]
    threads: Option<usize>,
    /// element size h [m], overriding the case's
    #[arg(long, value_name = "H", value_parser = parse_positive, allow_negative_numbers = true)]
    element_size: Option<f64>,
    /// mesh realisation, overriding the case's `mesh.seed` (0: the mesh as always; another
    /// integer: a different mesh of the same element size and quality)
    #[arg(long, value_name = "N")]
    mesh_seed: Option<u64>,
    /// start from a state saved by `fdem run --save-state FILE`
    #[arg(long, value_name = "FILE")]
    state: Option<PathBuf>,
    /// print one JSON object on stdout instead of the table
    #[arg(long)]
    json: bool,
}

#[derive(Args, Debug)]
struct MeshArgs {
    /// case file (TOML)
    case: PathBuf,
    /// element size h [m], overriding the case's
    #[arg(long, value_name = "H", value_parser = parse_positive, allow_negative_numbers = true)]
    element_size: Option<f64>,
    /// mesh realisation, overriding the case's `mesh.seed` (0: the mesh as always; another
    /// integer: a different mesh of the same element size and quality)
    #[arg(long, value_name = "N")]
    mesh_seed: Option<u64>,
    /// worker threads [default: all cores]
    #[arg(long, value_name = "N")]
    threads: Option<usize>,
}

/// A wall-clock duration: a number of seconds with an optional unit `s`, `m` or `h`
/// (`90`, `30s`, `10m`, `1.5h`); `0` is none.
fn parse_duration(s: &str) -> Result<Duration, String> {
    let t = s.trim();
    let (num, scale) = match t.char_indices().last() {
        Some((i, 's')) => (&t[..i], 1.0),
        Some((i, 'm')) => (&t[..i], 60.0),
        Some((i, 'h')) => (&t[..i], 3600.0),
        _ => (t, 1.0),
    };
    let x: f64 = num
        .trim()
        .parse()
        .map_err(|_| format!("not a duration: {s:?} (write it like 30s, 10m or 1h)"))?;
    if !(x.is_finite() && x >= 0.0) {
        return Err(format!("must be zero or positive, got {s}"));
    }
    Ok(Duration::from_secs_f64(x * scale))
}

fn parse_positive(s: &str) -> Result<f64, String> {
    let x: f64 = s.parse().map_err(|e| format!("{e}"))?;
    if x.is_finite() && x > 0.0 {
        Ok(x)
    } else {
        Err(format!("must be a positive number, got {s}"))
    }
}

fn load_case(path: &Path) -> Result<Case> {
    Case::load(path).map_err(|e| anyhow!("{e}"))
}

fn with_element_size(case: &Case, h: f64) -> Case {
    case.with_element_size(h)
}

/// Load a case and apply the element-size and mesh-seed overrides.
fn case_from_args(path: &Path, element_size: Option<f64>, seed: Option<u64>) -> Result<Case> {
    let mut case = load_case(path)?;
    if let Some(h) = element_size {
        case = with_element_size(&case, h);
    }
    if let Some(k) = seed {
        case.mesh.seed = k;
    }
    Ok(case)
}

/// A rayon pool of `n` threads (`None` or 0 = all cores).
fn pool(threads: Option<usize>) -> Result<rayon::ThreadPool> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        .build()
        .context("cannot build the thread pool")
}

fn build_solver(case: &Case, path: &Path) -> Result<Solver> {
    Solver::new(case).with_context(|| format!("cannot set up the model of {}", path.display()))
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run(a) => cmd_run(a),
        Command::Bench(a) => cmd_bench(a).map(|()| Ended::Finished),
        Command::Mesh(a) => cmd_mesh(a).map(|()| Ended::Finished),
    };
    match result {
        Ok(Ended::Finished) => ExitCode::SUCCESS,
        Ok(Ended::Resumable) => ExitCode::from(EXIT_RESUMABLE),
        Err(e) => {
            eprintln!("error: {e:#}");
            if e.downcast_ref::<NotResumable>().is_some() {
                ExitCode::from(EXIT_NOT_RESUMABLE)
            } else {
                ExitCode::FAILURE
            }
        }
    }
}

fn default_out_dir(case: &Path) -> PathBuf {
    let stem = case
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "case".into());
    Path::new("out").join(stem)
}

/// Apply the output options of the command line to the case and check them.
fn apply_output_args(case: &mut Case, a: &RunArgs) -> Result<()> {
    let o = &mut case.output;
    if a.no_netcdf {
        o.netcdf = false;
    }
    if let Some(x) = a.frame_interval {
        o.frame_interval = x;
    }
    if let Some(f) = &a.fields {
        o.fields = f.iter().map(|s| s.trim().to_string()).collect();
    }
    if let Some(p) = &a.precision {
        o.precision = p.clone();
    }
    if let Some(d) = a.deflate {
        o.deflate_level = d;
    }
    if let Some((key, message)) = o.problem() {
        let flag = key.trim_start_matches("output.").replace('_', "-");
        let flag = match flag.as_str() {
            "deflate-level" => "deflate".to_string(),
            f => f.to_string(),
        };
        bail!("--{flag} (case key {key}) {message}");
    }
    Ok(())
}

/// `fdem run`'s exit code when a signal stopped the run with a checkpoint:
/// `fdem run --resume DIR` continues it (EX_TEMPFAIL of sysexits.h: "try again").
const EXIT_RESUMABLE: u8 = 75;

/// `fdem run --resume`'s exit code when there is nothing it can resume from (no usable
/// checkpoint, a run record that does not read, the fields file missing): start again
/// (EX_NOINPUT of sysexits.h).
const EXIT_NOT_RESUMABLE: u8 = 66;

/// The context of an error that refuses a resume (exit code [`EXIT_NOT_RESUMABLE`]).
#[derive(Debug)]
struct NotResumable(PathBuf);

impl std::fmt::Display for NotResumable {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "cannot resume the run of {}", self.0.display())
    }
}

/// How a command ended without an error.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Ended {
    Finished,
    /// stopped by a signal, with a checkpoint to resume from
    Resumable,
}

/// What a checkpoint holds of the command line, to rebuild the run on `--resume`.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
struct RunRecord {
    case_path: PathBuf,
    case_text: String,
    /// the case as run: the file with the command line's overrides applied
    case: Case,
    save_state: Option<PathBuf>,
}

/// The checkpoint sections.
const SECTION_RUN: &str = "run";
const SECTION_SOLVER: &str = "solver";
const SECTION_DRIVER: &str = "driver";
const SECTION_RESULT: &str = "result_nc";

/// The case of `fdem run CASE` with the command line's overrides.
fn case_of_args(a: &RunArgs, path: &Path) -> Result<Case> {
    let mut case = case_from_args(path, a.element_size, a.mesh_seed)?;
    apply_output_args(&mut case, a)?;
    Ok(case)
}

/// The run of DIR to resume: its record ([`checkpoint::RECORD`]). Flags that would change
/// the run are refused; a CASE given (with its flags) must be the run's.
fn resume_record(a: &RunArgs, dir: &Path) -> Result<RunRecord> {
    let changes = [
        ("--element-size", a.element_size.is_some()),
        ("--mesh-seed", a.mesh_seed.is_some()),
        ("--frame-interval", a.frame_interval.is_some()),
        ("--fields", a.fields.is_some()),
        ("--precision", a.precision.is_some()),
        ("--deflate", a.deflate.is_some()),
        ("--no-netcdf", a.no_netcdf),
        ("--overwrite", a.overwrite),
        ("--save-state", a.save_state.is_some()),
    ];
    let given: Vec<&str> = changes.iter().filter(|c| c.1).map(|c| c.0).collect();
    if a.case.is_none() && !given.is_empty() {
        bail!(
            "--resume continues the run of its checkpoint as it was started; {} would \
             change it (give the case and the same flags as the first run to check them, \
             or start a new run without --resume)",
            given.join(", ")
        );
    }
    if let Some(out) = &a.out {
        if out != dir {
            bail!(
                "--resume {} and --out {}: a resumed run writes into its own folder",
                dir.display(),
                out.display()
            );
        }
    }
    // the run of the folder: its record, else (written by another fdem, or removed) the
    // first checkpoint that reads
    let record = dir.join(checkpoint::RECORD);
    let rec: RunRecord = if record.exists() {
        let text =
            std::fs::read(&record).with_context(|| format!("cannot read {}", record.display()))?;
        serde_json::from_slice(&text)
            .with_context(|| format!("{}: the run record does not read", record.display()))?
    } else {
        let (ck, file) = checkpoint::read_first(dir)?;
        serde_json::from_slice(ck.require(SECTION_RUN, &file)?)
            .with_context(|| format!("{}: its run record does not read", file.display()))?
    };
    if let Some(path) = &a.case {
        let case = case_of_args(a, path)?;
        let (mine, theirs) = (
            checkpoint::case_fingerprint(&case),
            checkpoint::case_fingerprint(&rec.case),
        );
        if mine != theirs {
            bail!(
                "{} is the run of another case: it ran {} ({}, element size {:e} m), and \
                 {} with these flags is another case (fingerprint {mine:016x}, the run's \
                 {theirs:016x})",
                dir.display(),
                rec.case_path.display(),
                rec.case.title,
                rec.case.mesh.element_size,
                path.display()
            );
        }
    }
    Ok(rec)
}

/// Write the run's record into `out` (atomically: a temporary file, then a rename).
fn write_record(out: &Path, rec: &RunRecord) -> Result<()> {
    let path = out.join(checkpoint::RECORD);
    let tmp = out.join(format!("{}.tmp", checkpoint::RECORD));
    let text = serde_json::to_string_pretty(rec).context("cannot record the run")?;
    std::fs::write(&tmp, text + "\n")
        .and_then(|()| std::fs::rename(&tmp, &path))
        .with_context(|| format!("cannot write {}", path.display()))
}

fn cmd_run(a: RunArgs) -> Result<Ended> {
    let (rec, out) = match &a.resume {
        Some(dir) => (
            resume_record(&a, dir).context(NotResumable(dir.clone()))?,
            dir.clone(),
        ),
        None => {
            let path = a.case.clone().context("no case file given")?;
            let rec = RunRecord {
                case: case_of_args(&a, &path)?,
                case_text: std::fs::read_to_string(&path).unwrap_or_default(),
                case_path: path.clone(),
                save_state: a.save_state.clone(),
            };
            let out = a.out.clone().unwrap_or_else(|| default_out_dir(&path));
            (rec, out)
        }
    };
    let resuming = a.resume.is_some();
    if !resuming {
        prepare_outputs(&a, &out)?;
        write_record(&out, &rec)?;
    }
    let case = rec.case.clone();
    let mut opts = RunOptions::for_case(&case);
    opts.checkpoint_every = Some(a.checkpoint_every).filter(|d| !d.is_zero());
    install_signals(opts.stop.clone())?;

    let pool = pool(a.threads)?;
    pool.install(|| -> Result<Ended> {
        if !a.quiet {
            eprintln!(
                "fdem: {}{} ({}), element size {:e} m, {} threads",
                if resuming { "resuming " } else { "" },
                rec.case_path.display(),
                case.title,
                case.mesh.element_size,
                rayon::current_num_threads()
            );
        }
        let mut solver = build_solver(&case, &rec.case_path)?;
        if !a.quiet {
            let ms = solver.mesh_stats();
            eprintln!(
                "mesh: {} triangles, {} joints, min angle {:.1} deg; dt = {:e} s",
                solver.n_triangles(),
                solver.n_joints(),
                ms.min_angle_deg,
                solver.dt()
            );
        }
        let identity = checkpoint::Identity::of_run(&case, &solver);
        let source = CaseSource {
            path: rec.case_path.display().to_string(),
            text: rec.case_text.clone(),
        };
        let mut series;
        let result_nc;
        let resume_state = if resuming {
            let (state, w, s) = restore(&a, &out, &identity, &case, &opts, &source, &mut solver)
                .context(NotResumable(out.clone()))?;
            series = s;
            result_nc = RefCell::new(w);
            Some(state)
        } else {
            series = SeriesWriter::create(&out.join("series.csv"))?;
            result_nc = RefCell::new(open_result_nc(&case, &opts, &solver, &out, &source)?);
            None
        };

        let run_json = serde_json::to_vec(&rec).context("cannot record the run")?;
        let mut ckstats = CheckpointStats::default();
        let bar = progress_bar(a.quiet);
        let started = Instant::now();
        let stop = opts.stop.clone();
        let mut write_error: Option<RunError> = None;
        let mut on_sample = |solver: &Solver, row: &run::SeriesRow, obs: &fdem::Observables| {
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
            show_progress(&bar, &case, obs, started);
            Ok(())
        };
        let mut on_checkpoint = |solver: &Solver, st: &run::DriverState| {
            let t0 = Instant::now();
            let mut sections = vec![
                (SECTION_RUN.to_string(), run_json.clone()),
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
            let ck = checkpoint::Checkpoint {
                identity: identity.clone(),
                sections,
            };
            let bytes = checkpoint::write_atomic(&out, &ck).map_err(|e| e.to_string())?;
            ckstats.add(bytes, t0.elapsed().as_secs_f64());
            Ok(())
        };
        let result = match resume_state {
            Some(st) => run::resume(
                &mut solver,
                &case,
                &opts,
                st,
                &mut on_sample,
                &mut on_checkpoint,
            ),
            None => run::run_with_checkpoints(
                &mut solver,
                &case,
                &opts,
                &mut on_sample,
                &mut on_checkpoint,
            ),
        };
        bar.finish_and_clear();
        let ended = RunEnd {
            result,
            write_error,
            result_nc: result_nc.into_inner(),
            checkpoints: ckstats,
        };
        conclude(&a, rec.save_state.as_deref(), &out, &solver, ended)
    })
}

/// A resumed run's state from the last good checkpoint of `out`: the solver's state
/// loaded into `solver`, the driver's state, `result.nc` reopened at the checkpoint and
/// `series.csv` written again with the checkpoint's rows.
fn restore(
    a: &RunArgs,
    out: &Path,
    identity: &checkpoint::Identity,
    case: &Case,
    opts: &RunOptions,
    source: &CaseSource,
    solver: &mut Solver,
) -> Result<(run::DriverState, Option<ResultWriter>, SeriesWriter)> {
    let loaded = checkpoint::load_latest(out, identity)?;
    let file = &loaded.file;
    // said even with --quiet: the run goes back further than its last checkpoint
    for why in &loaded.refused {
        eprintln!(
            "fdem: checkpoint refused: {why}; resuming from {}",
            file.display()
        );
    }
    let ck = &loaded.checkpoint;
    solver
        .load_state(ck.require(SECTION_SOLVER, file)?)
        .with_context(|| format!("{}: the solver state does not load", file.display()))?;
    let state: run::DriverState = bincode::deserialize(ck.require(SECTION_DRIVER, file)?)
        .with_context(|| format!("{}: the driver state does not read", file.display()))?;
    let result_nc = match (case.output.netcdf, ck.section(SECTION_RESULT)) {
        (false, _) => None,
        (true, None) => bail!("{}: no result.nc state in it", file.display()),
        (true, Some(bytes)) => {
            let ropts = result_options(case, opts)?;
            Some(ResultWriter::resume(
                &out.join("result.nc"),
                solver,
                ropts,
                source,
                bytes,
            )?)
        }
    };
    // series.csv again: the checkpoint's rows, then the new ones
    let mut series = SeriesWriter::create(&out.join("series.csv"))?;
    for row in &state.series {
        series.write_row(row)?;
    }
    if !a.quiet {
        eprintln!(
            "fdem: resumed from {} at t = {:e} s ({} samples, {} steps)",
            file.display(),
            state.now,
            state.series.len(),
            state.steps
        );
    }
    Ok((state, result_nc, series))
}

/// Checkpoints written by a run: how many, the last one's size and the time they took.
#[derive(Debug, Clone, Copy, Default)]
struct CheckpointStats {
    written: usize,
    last_bytes: u64,
    seconds: f64,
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
struct RunEnd {
    result: std::result::Result<run::RunOutcome, RunError>,
    write_error: Option<RunError>,
    result_nc: Option<ResultWriter>,
    checkpoints: CheckpointStats,
}

/// After the run: `summary.json`, `result.nc` closed with the summary, the state saved,
/// the summary printed, the checkpoints removed (kept with `--keep-checkpoint`); a solver
/// or output failure is an error that says what was kept. A stop by a signal leaves
/// `result.nc` as synced at its checkpoint, for `--resume`.
fn conclude(
    a: &RunArgs,
    save_state_to: Option<&Path>,
    out: &Path,
    solver: &Solver,
    mut ended: RunEnd,
) -> Result<Ended> {
    let (outcome, solver_error, output_error) = match ended.result {
        Ok(o) => (o, None, None),
        Err(RunError::Solver { source, partial }) => (*partial, Some(source), None),
        Err(RunError::Output { message, partial }) => (*partial, None, Some(message)),
        Err(e) => return Err(e.into()),
    };
    run::write_summary_json(&out.join("summary.json"), &outcome.summary)?;
    let ck = ended.checkpoints;
    let ck_line = (ck.written > 0).then(|| {
        format!(
            "checkpoints:           {} written, {:.2} MB each, {:.3} s per write",
            ck.written,
            ck.last_bytes as f64 / 1e6,
            ck.seconds / ck.written as f64
        )
    });
    if let Some(message) = output_error {
        // the writer has stopped; what it synced stays readable
        drop(ended.result_nc.take());
        print_summary(&outcome.summary, out);
        bail!(
            "{message}; the run stopped at t = {:e} s, and the series, the summary and \
             the frames written so far are in {}{}",
            outcome.summary.end_time_s,
            out.display(),
            if checkpoint::exists_in(out) {
                " (with the last checkpoint: free the space and `fdem run --resume` it)"
            } else {
                ""
            }
        );
    }
    if outcome.reason == StopReason::Interrupted && ended.write_error.is_none() {
        // stopped by a signal at a sample with its checkpoint: result.nc is closed as
        // synced at it, without an end frame, for the resume to go on with
        drop(ended.result_nc.take());
        print_summary(&outcome.summary, out);
        if let Some(l) = &ck_line {
            println!("{l}");
        }
        eprintln!(
            "fdem: stopped at t = {:e} s with a checkpoint; continue with `fdem run \
             --resume {}` (exit code {EXIT_RESUMABLE})",
            outcome.summary.end_time_s,
            out.display()
        );
        return Ok(Ended::Resumable);
    }
    let mut result_line = None;
    if let Some(w) = ended.result_nc.take() {
        let path = w.path().to_path_buf();
        let stats = w.finish(solver, Some(&outcome.summary))?;
        result_line = Some(result_nc_line(&path, &stats));
    }
    if let Some(e) = ended.write_error {
        return Err(anyhow::Error::new(e).context("cannot write the series"));
    }
    if let Some(e) = solver_error {
        print_summary(&outcome.summary, out);
        if let Some(l) = &result_line {
            println!("{l}");
        }
        bail!(
            "the solver failed at t = {:e} s: {e}; the series and summary so far are in {}",
            outcome.summary.end_time_s,
            out.display()
        );
    }
    if let Some(p) = save_state_to {
        save_state(solver, p, a.quiet)?;
    }
    if !a.keep_checkpoint {
        checkpoint::remove(out)?;
    }
    print_summary(&outcome.summary, out);
    if let Some(l) = &result_line {
        println!("{l}");
    }
    if let Some(l) = &ck_line {
        println!("{l}");
    }
    Ok(Ended::Finished)
}

/// The run's output folder, checked before any meshing or stepping (an unwritable one, or
/// one holding an earlier run without `--overwrite`, fails; with it, the earlier run's
/// checkpoints are removed), and the folder of `--save-state` made.
fn prepare_outputs(a: &RunArgs, out: &Path) -> Result<()> {
    if !a.overwrite {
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
            bail!("{m}");
        }
    }
    std::fs::create_dir_all(out)
        .with_context(|| format!("cannot create the output directory {}", out.display()))?;
    checkpoint::remove(out)?;
    let _ = std::fs::remove_file(output::before_resume(&out.join("result.nc")));
    if let Some(p) = &a.save_state {
        if let Some(dir) = p.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir)
                .with_context(|| format!("cannot create {}", dir.display()))?;
        }
    }
    Ok(())
}

/// `result.nc`'s options for `case`.
fn result_options(case: &Case, opts: &RunOptions) -> Result<ResultOptions> {
    let interval = run::sample_interval(case, opts.series_interval)?;
    Ok(ResultOptions::for_case(
        case,
        interval,
        run::estimated_stop_time(case),
    ))
}

/// `result.nc`'s writer when the case writes it (`output.netcdf`).
fn open_result_nc(
    case: &Case,
    opts: &RunOptions,
    solver: &Solver,
    out: &Path,
    source: &CaseSource,
) -> Result<Option<ResultWriter>> {
    if !case.output.netcdf {
        return Ok(None);
    }
    let ropts = result_options(case, opts)?;
    Ok(Some(ResultWriter::create(
        &out.join("result.nc"),
        solver,
        ropts,
        source,
    )?))
}

/// The progress bar at a sample: the fraction of the estimated run, time, strain, stress,
/// broken joints and steps per second.
fn show_progress(bar: &ProgressBar, case: &Case, obs: &fdem::Observables, started: Instant) {
    let secs = started.elapsed().as_secs_f64();
    let rate = if secs > 0.0 {
        obs.steps as f64 / secs
    } else {
        0.0
    };
    bar.set_position((1000.0 * progress_fraction(case, obs.time, obs.axial_strain)) as u64);
    bar.set_message(format!(
        "t = {:.4e} s  eps = {:.4e}  sigma = {:.3} MPa  broken = {}  {:.0} steps/s",
        obs.time,
        obs.axial_strain,
        obs.axial_stress * 1e-6,
        obs.broken.total(),
        rate
    ));
}

/// The summary's line on `result.nc`.
fn result_nc_line(path: &Path, stats: &WriterStats) -> String {
    format!(
        "result.nc:             {} ({:.1} MB, {} frames, {} series rows, {} events; \
         writer thread {:.2} s, frame capture {:.2} s, waiting {:.2} s)",
        path.display(),
        stats.file_bytes as f64 / 1e6,
        stats.frames,
        stats.series_rows,
        stats.events,
        stats.write_seconds,
        stats.capture_seconds,
        stats.blocked_seconds
    )
}

/// `--save-state`: the solver's state at the end, to `path`.
fn save_state(solver: &Solver, path: &Path, quiet: bool) -> Result<()> {
    let bytes = solver
        .save_state()
        .context("cannot save the solver state")?;
    std::fs::write(path, bytes)
        .with_context(|| format!("cannot write the state file {}", path.display()))?;
    if !quiet {
        eprintln!("state written to {}", path.display());
    }
    Ok(())
}

/// Signals that stop a run with a checkpoint: Ctrl-C, SLURM's and a service manager's
/// SIGTERM, SIGUSR1 (`sbatch --signal=B:USR1@60`) and SIGUSR2, the parent-death signal
/// the sweep runner gives its runs (`PR_SET_PDEATHSIG`).
const STOP_SIGNALS: [libc::c_int; 4] = [libc::SIGINT, libc::SIGTERM, libc::SIGUSR1, libc::SIGUSR2];

/// The signal that stops a run like the others but is never a *second* signal: a SLURM
/// job at its time limit sends SIGTERM to every process of the job, its dask worker dies
/// at once, and the run's parent-death signal must not then force it out before its
/// checkpoint.
const QUIET_STOP_SIGNAL: libc::c_int = libc::SIGUSR2;

/// The run's stop flag, for the signal handler.
static STOP_FLAG: std::sync::OnceLock<Arc<AtomicBool>> = std::sync::OnceLock::new();
/// Stop signals received, SIGUSR2 aside.
static SIGNALS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
/// Whether the stop has been announced.
static ANNOUNCED: AtomicBool = AtomicBool::new(false);

/// The first stop signal sets the flag (the run writes a checkpoint at its next sample
/// and exits with [`EXIT_RESUMABLE`]); a second one (SIGINT, SIGTERM or SIGUSR1) exits at
/// once with 128 + the signal, losing what came after the last checkpoint; SIGUSR2
/// ([`QUIET_STOP_SIGNAL`]) only ever sets the flag. Only async-signal-safe calls inside.
extern "C" fn on_stop_signal(sig: libc::c_int) {
    let say = |m: &[u8]| {
        // SAFETY: write(2) on stderr with a valid buffer is async-signal-safe
        unsafe { libc::write(2, m.as_ptr().cast(), m.len()) };
    };
    let name: &[u8] = match sig {
        libc::SIGINT => b"SIGINT",
        libc::SIGTERM => b"SIGTERM",
        libc::SIGUSR1 => b"SIGUSR1",
        libc::SIGUSR2 => b"SIGUSR2, its parent died",
        _ => b"a signal",
    };
    if sig != QUIET_STOP_SIGNAL && SIGNALS.fetch_add(1, Ordering::SeqCst) > 0 {
        say(b"\nfdem: second stop signal (");
        say(name);
        say(b"): exiting now (the last checkpoint is kept)\n");
        // SAFETY: _exit is async-signal-safe and ends the process at once
        unsafe { libc::_exit(128 + sig) };
    }
    if let Some(flag) = STOP_FLAG.get() {
        flag.store(true, Ordering::SeqCst);
    }
    if !ANNOUNCED.swap(true, Ordering::SeqCst) {
        say(b"\nfdem: stop signal (");
        say(name);
        say(
            b"): writing a checkpoint at the next sample, then stopping (signal again \
              to stop at once)\n",
        );
    }
}

/// Install [`on_stop_signal`] for [`STOP_SIGNALS`], setting `stop`.
fn install_signals(stop: Arc<AtomicBool>) -> Result<()> {
    STOP_FLAG
        .set(stop)
        .map_err(|_| anyhow!("the signal handlers are installed twice"))?;
    for sig in STOP_SIGNALS {
        // SAFETY: a zeroed sigaction with a plain handler, an empty mask and no flags but
        // SA_RESTART is valid; the handler only makes async-signal-safe calls.
        let ok = unsafe {
            let mut sa: libc::sigaction = std::mem::zeroed();
            sa.sa_sigaction = on_stop_signal as *const () as libc::sighandler_t;
            sa.sa_flags = libc::SA_RESTART;
            libc::sigemptyset(&mut sa.sa_mask);
            libc::sigaction(sig, &sa, std::ptr::null_mut()) == 0
        };
        if !ok {
            bail!(
                "cannot install the handler of signal {sig}: {}",
                std::io::Error::last_os_error()
            );
        }
    }
    Ok(())
}

fn progress_bar(quiet: bool) -> ProgressBar {
    if quiet {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(1000);
    let style = ProgressStyle::with_template(
        "{spinner} [{elapsed_precise}] [{bar:30}] {percent:>3}% {msg}",
    )
    .map(|s| s.progress_chars("=> "))
    .unwrap_or_else(|_| ProgressStyle::default_bar());
    bar.set_style(style);
    bar.enable_steady_tick(Duration::from_millis(250));
    bar
}

fn fmt_opt(x: Option<f64>, scale: f64, unit: &str) -> String {
    match x {
        Some(v) => format!("{:.3} {unit}", v * scale),
        None => "n/a".into(),
    }
}

fn print_summary(s: &Summary, out: &Path) {
    println!("case:                  {}", s.case);
    println!("stop reason:           {}", s.stop_reason);
    println!(
        "peak axial stress:     {:.3} MPa at strain {:.4e} (t = {:.4e} s)",
        s.peak_axial_stress_pa * 1e-6,
        s.axial_strain_at_peak,
        s.peak_time_s
    );
    println!(
        "Young's modulus:       {}",
        fmt_opt(s.youngs_modulus_pa, 1e-9, "GPa")
    );
    if s.tensile_strength_pa.is_some() {
        println!(
            "tensile strength:      {} (Brazilian 2P/(pi D))",
            fmt_opt(s.tensile_strength_pa, 1e-6, "MPa")
        );
    }
    println!(
        "broken joints:         {} tensile, {} shear, {} mixed ({} damaged)",
        s.broken_joints.tensile, s.broken_joints.shear, s.broken_joints.mixed, s.damaged_joints
    );
    println!("energy balance error:  {:.3e}", s.energy_balance_error);
    println!(
        "model:                 {} triangles, {} joints, h = {:e} m, dt = {:e} s",
        s.triangles, s.joints, s.element_size_m, s.dt_s
    );
    println!(
        "wall time:             {:.2} s for {} steps ({} threads), {:.3e} triangle-steps/s",
        s.wall_time_s, s.steps, s.threads, s.triangle_steps_per_second
    );
    println!("outputs:               {}", out.display());
}

/// `warmup` untimed steps, then `steps` timed ones with the stage timing on: the wall time
/// of the timed steps [s] and each stage's seconds per step.
fn time_steps(solver: &mut Solver, warmup: u64, steps: u64) -> Result<(f64, Vec<(String, f64)>)> {
    for _ in 0..warmup {
        solver.step().context("warm-up step failed")?;
    }
    solver.set_stage_timing(true);
    let t0 = Instant::now();
    for _ in 0..steps {
        solver.step().context("timed step failed")?;
    }
    let wall = t0.elapsed().as_secs_f64();
    let times = solver.stage_times();
    let timed = if times.steps > 0 {
        times.steps
    } else {
        steps.max(1)
    };
    let per_step = times
        .stages
        .iter()
        .map(|(name, total)| (name.clone(), total / timed as f64))
        .collect();
    Ok((wall, per_step))
}

fn cmd_bench(a: BenchArgs) -> Result<()> {
    let case = case_from_args(&a.case, a.element_size, a.mesh_seed)?;
    let state = match &a.state {
        Some(p) => Some(
            std::fs::read(p)
                .with_context(|| format!("cannot read the state file {}", p.display()))?,
        ),
        None => None,
    };
    let pool = pool(a.threads)?;
    pool.install(|| -> Result<()> {
        let mut solver = build_solver(&case, &a.case)?;
        solver
            .set_inputs(case.loading.platen_velocity, case.loading.platen_friction)
            .context("cannot set the platen inputs")?;
        if let (Some(bytes), Some(p)) = (&state, &a.state) {
            solver
                .load_state(bytes)
                .with_context(|| format!("cannot load the state {}", p.display()))?;
        }
        let (wall, per_step) = time_steps(&mut solver, a.warmup, a.steps)?;
        let triangles = solver.n_triangles();
        let tsps = if wall > 0.0 {
            triangles as f64 * a.steps as f64 / wall
        } else {
            0.0
        };
        let threads = rayon::current_num_threads();
        let mem = solver.memory_per_triangle();
        if a.json {
            let stages: serde_json::Map<String, serde_json::Value> = per_step
                .iter()
                .map(|(n, s)| (n.clone(), serde_json::json!(s)))
                .collect();
            let v = serde_json::json!({
                "triangle_steps_per_second": tsps,
                "stages": stages,
                "triangles": triangles,
                "joints": solver.n_joints(),
                "threads": threads,
                "steps": a.steps,
                "memory_per_triangle_bytes": mem,
                "dt_s": solver.dt(),
                "contact_pairs": solver.state().contact_pairs.len(),
                "free_edge_triangles": solver.state().tri_free.iter().filter(|&&b| b != 0).count(),
            });
            println!("{v}");
        } else {
            let wall_per_step = wall / a.steps.max(1) as f64;
            println!(
                "{}: {} triangles, {} joints, dt = {:e} s, {} threads{}",
                a.case.display(),
                triangles,
                solver.n_joints(),
                solver.dt(),
                threads,
                if a.state.is_some() {
                    ", from saved state"
                } else {
                    ""
                }
            );
            println!(
                "{} steps in {:.3} s: {:.4e} triangle-steps/s ({:.3e} s/step)",
                a.steps, wall, tsps, wall_per_step
            );
            println!("{:<24} {:>12} {:>7}", "stage", "s/step", "share");
            for (name, s) in &per_step {
                let share = if wall_per_step > 0.0 {
                    100.0 * s / wall_per_step
                } else {
                    0.0
                };
                println!("{name:<24} {s:>12.4e} {share:>6.1}%");
            }
            println!("memory per triangle: {mem:.0} bytes");
            println!(
                "contact pairs: {} among {} free-edge triangles",
                solver.state().contact_pairs.len(),
                solver.state().tri_free.iter().filter(|&&b| b != 0).count()
            );
        }
        Ok(())
    })
}

/// The 5, 25, 50, 75 and 95 % quantiles of `x` (nearest rank), as `{"5": .., ...}`.
fn quantiles(mut x: Vec<f64>) -> serde_json::Map<String, serde_json::Value> {
    x.sort_by(f64::total_cmp);
    [5, 25, 50, 75, 95]
        .iter()
        .filter(|_| !x.is_empty())
        .map(|&q| {
            let i = ((q as f64 / 100.0) * (x.len() - 1) as f64).round() as usize;
            (q.to_string(), serde_json::json!(x[i]))
        })
        .collect()
}

fn cmd_mesh(a: MeshArgs) -> Result<()> {
    let case = case_from_args(&a.case, a.element_size, a.mesh_seed)?;
    let pool = pool(a.threads)?;
    pool.install(|| -> Result<()> {
        let solver = build_solver(&case, &a.case)?;
        let mut v = serde_json::to_value(solver.mesh_stats()).context("mesh stats to JSON")?;
        if let Some(obj) = v.as_object_mut() {
            let model = solver.model();
            let h = case.mesh.element_size;
            let lengths: Vec<f64> = model.ranges.iter().map(|r| r.length / h).collect();
            let areas: Vec<f64> = model.area0.iter().map(|a| a / (h * h)).collect();
            obj.insert("joints".into(), serde_json::json!(solver.n_joints()));
            obj.insert("element_size_m".into(), serde_json::json!(h));
            obj.insert("mesh_seed".into(), serde_json::json!(case.mesh.seed));
            obj.insert(
                "joint_compliance_c".into(),
                serde_json::json!(model.joint_compliance),
            );
            obj.insert(
                "joint_length_quantiles_h".into(),
                serde_json::json!(quantiles(lengths)),
            );
            obj.insert(
                "triangle_area_quantiles_h2".into(),
                serde_json::json!(quantiles(areas)),
            );
        }
        println!(
            "{}",
            serde_json::to_string_pretty(&v).context("mesh stats to JSON")?
        );
        Ok(())
    })
}
