//! `fdem`: the command-line tool of the FDEM rock-fracture solver.
//!
//! * `fdem run CASE` runs a case to its stop rule and writes `series.csv` and `summary.json`;
//! * `fdem bench [CASE]` times the step and prints triangle-steps per second and stage times;
//! * `fdem mesh CASE` prints the mesh statistics as JSON.

use anyhow::{anyhow, bail, Context, Result};
use clap::{Args, Parser, Subcommand};
use fdem::run::output::{self, CaseSource, ResultOptions, ResultWriter, WriterStats};
use fdem::run::{self, progress_fraction, RunError, RunOptions, SeriesWriter, StopReason, Summary};
use fdem::setup::case::Case;
use fdem::solver::Solver;
use indicatif::{ProgressBar, ProgressStyle};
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
    /// case file (TOML)
    case: PathBuf,
    /// output directory [default: out/<case file stem>]
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// element size h [m], overriding the case's
    #[arg(long, value_name = "H", value_parser = parse_positive, allow_negative_numbers = true)]
    element_size: Option<f64>,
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
    /// worker threads [default: all cores]
    #[arg(long, value_name = "N")]
    threads: Option<usize>,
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

/// Load a case and apply an element-size override.
fn case_from_args(path: &Path, element_size: Option<f64>) -> Result<Case> {
    let case = load_case(path)?;
    Ok(match element_size {
        Some(h) => with_element_size(&case, h),
        None => case,
    })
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
        Command::Bench(a) => cmd_bench(a),
        Command::Mesh(a) => cmd_mesh(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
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

fn cmd_run(a: RunArgs) -> Result<()> {
    let mut case = case_from_args(&a.case, a.element_size)?;
    apply_output_args(&mut case, &a)?;
    let case_text = std::fs::read_to_string(&a.case).unwrap_or_default();
    let out = a.out.clone().unwrap_or_else(|| default_out_dir(&a.case));
    let mut writer = prepare_outputs(&a, &out)?;

    let opts = RunOptions::for_case(&case);
    let stop = opts.stop.clone();
    install_ctrlc(stop.clone())?;

    let pool = pool(a.threads)?;
    pool.install(|| -> Result<()> {
        if !a.quiet {
            eprintln!(
                "fdem: {} ({}), element size {:e} m, {} threads",
                a.case.display(),
                case.title,
                case.mesh.element_size,
                rayon::current_num_threads()
            );
        }
        let mut solver = build_solver(&case, &a.case)?;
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

        let mut result_nc = open_result_nc(&case, &a.case, &case_text, &opts, &solver, &out)?;

        let bar = progress_bar(a.quiet);
        let started = Instant::now();
        let mut write_error: Option<RunError> = None;
        let result = run::run(&mut solver, &case, &opts, &mut |solver, row, obs| {
            if write_error.is_none() {
                if let Err(e) = writer.write_row(row) {
                    write_error = Some(e);
                    // no point simulating what cannot be recorded
                    stop.store(true, Ordering::SeqCst);
                }
            }
            if let Some(w) = result_nc.as_mut() {
                w.sample(solver, row).map_err(|e| e.to_string())?;
            }
            show_progress(&bar, &case, obs, started);
            Ok(())
        });
        bar.finish_and_clear();
        let ended = Ended {
            result,
            write_error,
            result_nc,
        };
        conclude(&a, &out, &solver, ended)
    })
}

/// What a run left to conclude: its result, a `series.csv` write error, `result.nc`'s
/// writer.
struct Ended {
    result: std::result::Result<run::RunOutcome, RunError>,
    write_error: Option<RunError>,
    result_nc: Option<ResultWriter>,
}

/// After the run: `summary.json`, `result.nc` closed with the summary, the state saved, the
/// summary printed; a solver or output failure is an error that says what was kept.
fn conclude(a: &RunArgs, out: &Path, solver: &Solver, mut ended: Ended) -> Result<()> {
    let (outcome, solver_error, output_error) = match ended.result {
        Ok(o) => (o, None, None),
        Err(RunError::Solver { source, partial }) => (*partial, Some(source), None),
        Err(RunError::Output { message, partial }) => (*partial, None, Some(message)),
        Err(e) => return Err(e.into()),
    };
    run::write_summary_json(&out.join("summary.json"), &outcome.summary)?;
    if let Some(message) = output_error {
        // the writer has stopped; what it synced stays readable
        drop(ended.result_nc.take());
        print_summary(&outcome.summary, out);
        bail!(
            "{message}; the run stopped at t = {:e} s, and the series, the summary and \
             the frames written so far are in {}",
            outcome.summary.end_time_s,
            out.display()
        );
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
    if let Some(p) = &a.save_state {
        save_state(solver, p, a.quiet)?;
    }
    print_summary(&outcome.summary, out);
    if let Some(l) = &result_line {
        println!("{l}");
    }
    if outcome.reason == StopReason::Interrupted {
        eprintln!("interrupted: the series and summary so far are kept");
    }
    Ok(())
}

/// The run's output folder, checked before any meshing or stepping (an unwritable one, or
/// one holding an earlier run without `--overwrite`, fails), with `series.csv` opened in
/// it, and the folder of `--save-state` made.
fn prepare_outputs(a: &RunArgs, out: &Path) -> Result<SeriesWriter> {
    if !a.overwrite {
        if let Some(m) = output::refuse_overwrite(out, "pass --overwrite to replace them") {
            bail!("{m}");
        }
    }
    std::fs::create_dir_all(out)
        .with_context(|| format!("cannot create the output directory {}", out.display()))?;
    let writer = SeriesWriter::create(&out.join("series.csv"))?;
    if let Some(p) = &a.save_state {
        if let Some(dir) = p.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir)
                .with_context(|| format!("cannot create {}", dir.display()))?;
        }
    }
    Ok(writer)
}

/// `result.nc`'s writer when the case writes it (`output.netcdf`).
fn open_result_nc(
    case: &Case,
    case_path: &Path,
    case_text: &str,
    opts: &RunOptions,
    solver: &Solver,
    out: &Path,
) -> Result<Option<ResultWriter>> {
    if !case.output.netcdf {
        return Ok(None);
    }
    let interval = run::sample_interval(case, opts.series_interval)?;
    let ropts = ResultOptions::for_case(case, interval, run::estimated_stop_time(case));
    let source = CaseSource {
        path: case_path.display().to_string(),
        text: case_text.to_string(),
    };
    Ok(Some(ResultWriter::create(
        &out.join("result.nc"),
        solver,
        ropts,
        &source,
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

/// Ctrl-C sets `stop` (the run ends after the current sample); a second Ctrl-C exits at once.
fn install_ctrlc(stop: Arc<AtomicBool>) -> Result<()> {
    ctrlc::set_handler(move || {
        if stop.swap(true, Ordering::SeqCst) {
            eprintln!("\nfdem: second interrupt, exiting now");
            std::process::exit(130);
        }
        eprintln!("\nfdem: interrupt: stopping after the current sample (Ctrl-C again to abort)");
    })
    .context("cannot install the Ctrl-C handler")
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
    let case = case_from_args(&a.case, a.element_size)?;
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

fn cmd_mesh(a: MeshArgs) -> Result<()> {
    let case = case_from_args(&a.case, a.element_size)?;
    let pool = pool(a.threads)?;
    pool.install(|| -> Result<()> {
        let solver = build_solver(&case, &a.case)?;
        let mut v = serde_json::to_value(solver.mesh_stats()).context("mesh stats to JSON")?;
        if let Some(obj) = v.as_object_mut() {
            obj.insert("joints".into(), serde_json::json!(solver.n_joints()));
            obj.insert(
                "element_size_m".into(),
                serde_json::json!(case.mesh.element_size),
            );
        }
        println!(
            "{}",
            serde_json::to_string_pretty(&v).context("mesh stats to JSON")?
        );
        Ok(())
    })
}
