//! `fdem run CASE` and `fdem run --resume DIR`: the command line made into the library's
//! run lifecycle ([`fdem::run::lifecycle::Session`]), with what only a terminal has: the
//! set-up messages, the progress bar, the summary printed, the stop signals and the exit
//! codes.

use crate::ModelArgs;
use anyhow::{anyhow, bail, Context, Result};
use clap::Args;
use fdem::run::lifecycle::{Concluded, LifecycleError, Outputs, RunRecord, Session};
use fdem::run::output::WriterStats;
use fdem::run::{progress_fraction, RunOptions, Summary};
use fdem::setup::case::Case;
use fdem::solver::Solver;
use indicatif::{ProgressBar, ProgressStyle};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// How a command ended without an error.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Ended {
    Finished,
    /// stopped by a signal, with a checkpoint to resume from
    Resumable,
}

#[derive(Args, Debug)]
pub(crate) struct RunArgs {
    /// case file (TOML); with --resume, optional: given, it must be the case of the
    /// checkpoint (with the same overrides)
    #[arg(required_unless_present = "resume")]
    case: Option<PathBuf>,
    /// output directory [default: out/<case file stem>]
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    #[command(flatten)]
    model: ModelArgs,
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
pub(crate) const EXIT_RESUMABLE: u8 = 75;

/// `fdem run --resume`'s exit code when there is nothing it can resume from (no usable
/// checkpoint, a run record that does not read, the fields file missing): start again
/// (EX_NOINPUT of sysexits.h).
pub(crate) const EXIT_NOT_RESUMABLE: u8 = 66;

/// The case of `fdem run CASE` with the command line's overrides.
fn case_of_args(a: &RunArgs, path: &Path) -> Result<Case> {
    let mut case = a.model.case(path)?;
    apply_output_args(&mut case, a)?;
    Ok(case)
}

/// The run of DIR to resume: its record ([`RunRecord::of_run_in`]). Flags that would change
/// the run are refused; a CASE given (with its flags) must be the run's. Every refusal is a
/// [`LifecycleError::NotResumable`] (exit code [`EXIT_NOT_RESUMABLE`]).
fn resume_record(a: &RunArgs, dir: &Path) -> Result<RunRecord, LifecycleError> {
    let refuse = |why: anyhow::Error| LifecycleError::not_resumable(dir, why);
    let changes = [
        ("--element-size", a.model.element_size.is_some()),
        ("--mesh-seed", a.model.mesh_seed.is_some()),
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
        return Err(refuse(anyhow!(
            "--resume continues the run of its checkpoint as it was started; {} would \
             change it (give the case and the same flags as the first run to check them, \
             or start a new run without --resume)",
            given.join(", ")
        )));
    }
    if let Some(out) = &a.out {
        if out != dir {
            return Err(refuse(anyhow!(
                "--resume {} and --out {}: a resumed run writes into its own folder",
                dir.display(),
                out.display()
            )));
        }
    }
    let rec = RunRecord::of_run_in(dir).map_err(|e| LifecycleError::not_resumable(dir, e))?;
    if let Some(path) = &a.case {
        let case = case_of_args(a, path).map_err(refuse)?;
        rec.check_case(dir, path, &case)
            .map_err(|e| LifecycleError::not_resumable(dir, e))?;
    }
    Ok(rec)
}

/// The session of the command line: the resume of `--resume DIR`, or a new run of CASE
/// into its folder (checked and made, the run's record written).
fn session_of_args(a: &RunArgs) -> Result<Session> {
    if let Some(dir) = &a.resume {
        let rec = resume_record(a, dir)?;
        let opts = run_options(a, &rec.case);
        return Ok(Session::resume(rec, dir, opts));
    }
    let path = a.case.clone().context("no case file given")?;
    let rec = RunRecord::new(&path, case_of_args(a, &path)?, a.save_state.clone());
    let out = a.out.clone().unwrap_or_else(|| default_out_dir(&path));
    let opts = run_options(a, &rec.case);
    Ok(Session::start(rec, &out, a.overwrite, opts)?)
}

/// The loop's options: the case's series interval, `--checkpoint-every` (0: none).
fn run_options(a: &RunArgs, case: &Case) -> RunOptions {
    let mut opts = RunOptions::for_case(case);
    opts.checkpoint_every = Some(a.checkpoint_every).filter(|d| !d.is_zero());
    opts
}

pub(crate) fn cmd_run(a: RunArgs) -> Result<Ended> {
    let session = session_of_args(&a)?;
    crate::signals::install_signals(session.stop_flag())?;
    let pool = a.model.pool()?;
    pool.install(|| run_session(&a, &session))
}

/// The session run inside the pool: the solver built, the outputs opened, the loop run
/// with the progress bar, and its end reported.
fn run_session(a: &RunArgs, session: &Session) -> Result<Ended> {
    let (rec, case) = (session.record(), session.case());
    if !a.quiet {
        eprintln!(
            "fdem: {}{} ({}), element size {:e} m, {} threads",
            if session.is_resume() { "resuming " } else { "" },
            rec.case_path.display(),
            case.title,
            case.mesh.element_size,
            rayon::current_num_threads()
        );
    }
    let mut solver = session.build_solver()?;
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
    let outputs = open_outputs(a, session, &mut solver)?;
    let bar = progress_bar(a.quiet);
    let started = Instant::now();
    let end = session.run(&mut solver, outputs, &mut |_, _, obs| {
        show_progress(&bar, case, obs, started)
    });
    bar.finish_and_clear();
    report(a, session, &solver, end)
}

/// The outputs of a new run, or of a resume at its last good checkpoint (each newer one
/// refused said, even with `--quiet`: the run goes back further than its last checkpoint).
fn open_outputs(a: &RunArgs, session: &Session, solver: &mut Solver) -> Result<Outputs> {
    if !session.is_resume() {
        return Ok(session.create_outputs(solver)?);
    }
    let loaded = session.load_checkpoint(solver)?;
    for why in &loaded.refused {
        eprintln!(
            "fdem: checkpoint refused: {why}; resuming from {}",
            loaded.file.display()
        );
    }
    let outputs = session.restore(solver, loaded)?;
    if let Some(r) = outputs.resumed().filter(|_| !a.quiet) {
        eprintln!(
            "fdem: resumed from {} at t = {:e} s ({} samples, {} steps)",
            r.file.display(),
            r.state.now,
            r.state.series.len(),
            r.state.steps
        );
    }
    Ok(outputs)
}

/// After the run ([`Session::conclude`]): the summary printed, with `result.nc`'s and the
/// checkpoints' lines; a stop by a signal said with how to resume it; the checkpoints of a
/// finished run removed (kept with `--keep-checkpoint`); a failure's summary so far printed
/// before its error.
fn report(
    a: &RunArgs,
    session: &Session,
    solver: &Solver,
    end: fdem::run::lifecycle::RunEnd,
) -> Result<Ended> {
    let out = session.out();
    match session.conclude(solver, end) {
        Err(e) => {
            if let Some(p) = e.partial() {
                print_summary(&p.summary, out);
                if let Some((path, stats)) = &p.result_nc {
                    println!("{}", result_nc_line(path, stats));
                }
            }
            Err(e.into())
        }
        Ok(Concluded::Stopped {
            summary,
            checkpoints,
        }) => {
            print_summary(&summary, out);
            if let Some(l) = checkpoints_line(&checkpoints) {
                println!("{l}");
            }
            eprintln!(
                "fdem: stopped at t = {:e} s with a checkpoint; continue with `fdem run \
                 --resume {}` (exit code {EXIT_RESUMABLE})",
                summary.end_time_s,
                out.display()
            );
            Ok(Ended::Resumable)
        }
        Ok(Concluded::Finished {
            summary,
            result_nc,
            state_saved,
            checkpoints,
        }) => {
            if let Some(p) = state_saved.filter(|_| !a.quiet) {
                eprintln!("state written to {}", p.display());
            }
            if !a.keep_checkpoint {
                session.remove_checkpoints()?;
            }
            print_summary(&summary, out);
            if let Some((path, stats)) = &result_nc {
                println!("{}", result_nc_line(path, stats));
            }
            if let Some(l) = checkpoints_line(&checkpoints) {
                println!("{l}");
            }
            Ok(Ended::Finished)
        }
    }
}

/// The summary's line on the checkpoints written, if any.
fn checkpoints_line(ck: &fdem::run::lifecycle::CheckpointStats) -> Option<String> {
    (ck.written > 0).then(|| {
        format!(
            "checkpoints:           {} written, {:.2} MB each, {:.3} s per write",
            ck.written,
            ck.last_bytes as f64 / 1e6,
            ck.seconds / ck.written as f64
        )
    })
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
