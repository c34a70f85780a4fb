//! `fdem bench [CASE]`: time the solver step (triangle-steps per second, stage times,
//! memory per triangle), fresh or from a saved state.

use crate::{build_solver, ModelArgs};
use anyhow::{Context, Result};
use clap::Args;
use fdem::solver::Solver;
use std::path::PathBuf;
use std::time::Instant;

#[derive(Args, Debug)]
pub(crate) struct BenchArgs {
    /// case file (TOML)
    #[arg(default_value = "cases/ucs.toml")]
    case: PathBuf,
    /// timed steps
    #[arg(long, default_value_t = 200)]
    steps: u64,
    /// untimed steps before the timed ones
    #[arg(long, default_value_t = 20)]
    warmup: u64,
    #[command(flatten)]
    model: ModelArgs,
    /// start from a state saved by `fdem run --save-state FILE`
    #[arg(long, value_name = "FILE")]
    state: Option<PathBuf>,
    /// print one JSON object on stdout instead of the table
    #[arg(long)]
    json: bool,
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

pub(crate) fn cmd_bench(a: BenchArgs) -> Result<()> {
    let case = a.model.case(&a.case)?;
    let state = match &a.state {
        Some(p) => Some(
            std::fs::read(p)
                .with_context(|| format!("cannot read the state file {}", p.display()))?,
        ),
        None => None,
    };
    let pool = a.model.pool()?;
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
