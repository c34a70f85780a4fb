//! `fdem`: the command-line tool of the FDEM rock-fracture solver.
//!
//! * `fdem run CASE` runs a case to its stop rule and writes `series.csv` and `summary.json`;
//! * `fdem bench [CASE]` times the step and prints triangle-steps per second and stage times;
//! * `fdem mesh CASE` prints the mesh statistics as JSON (with `--netcdf FILE` it also writes
//!   the mesh as a `result.nc` without records).
//!
//! A thin shell over the library: the arguments (here, with the options the commands
//! share, [`ModelArgs`]), then one module per command (`run`, `bench`, `mesh`) and the stop
//! signals (`signals`). The run's lifecycle is the library's (`fdem::run::lifecycle`).

mod bench;
mod mesh;
mod run;
mod signals;

use anyhow::{anyhow, Context, Result};
use clap::{Args, Parser, Subcommand};
use fdem::run::lifecycle::LifecycleError;
use fdem::setup::case::Case;
use fdem::solver::Solver;
use run::{Ended, EXIT_NOT_RESUMABLE, EXIT_RESUMABLE};
use std::path::Path;
use std::process::ExitCode;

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
    Run(run::RunArgs),
    /// Time the solver step: triangle-steps per second, stage times, memory per triangle.
    Bench(bench::BenchArgs),
    /// Mesh a case and print the mesh statistics as JSON.
    Mesh(mesh::MeshArgs),
}

/// The options of the model that every command takes: the element size and the mesh
/// realisation that override the case's, and the worker threads.
#[derive(Args, Debug)]
struct ModelArgs {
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

impl ModelArgs {
    /// The case file at `path` with the element-size and mesh-seed overrides applied.
    fn case(&self, path: &Path) -> Result<Case> {
        let mut case = Case::load(path).map_err(|e| anyhow!("{e}"))?;
        fdem::setup::gmsh::complete(&mut case, path)
            .map_err(|e| anyhow!("{}: {e}", path.display()))?;
        if case.mesh.file.is_some()
            && (self.element_size.is_some() || self.mesh_seed.is_some_and(|k| k != 0))
        {
            return Err(anyhow!(
                "{}: --element-size and --mesh-seed do not apply to an imported mesh \
                 (mesh.file): it runs at its own element size, {:e} m",
                path.display(),
                case.mesh.element_size
            ));
        }
        if let Some(h) = self.element_size {
            case = case.with_element_size(h);
        }
        if let Some(k) = self.mesh_seed {
            case.mesh.seed = k;
        }
        Ok(case)
    }

    /// A rayon pool of `--threads` threads (none or 0 = all cores).
    fn pool(&self) -> Result<rayon::ThreadPool> {
        rayon::ThreadPoolBuilder::new()
            .num_threads(self.threads.unwrap_or(0))
            .build()
            .context("cannot build the thread pool")
    }
}

fn parse_positive(s: &str) -> Result<f64, String> {
    let x: f64 = s.parse().map_err(|e| format!("{e}"))?;
    if x.is_finite() && x > 0.0 {
        Ok(x)
    } else {
        Err(format!("must be a positive number, got {s}"))
    }
}

fn build_solver(case: &Case, path: &Path) -> Result<Solver> {
    Solver::new(case).with_context(|| format!("cannot set up the model of {}", path.display()))
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run(a) => run::cmd_run(a),
        Command::Bench(a) => bench::cmd_bench(a).map(|()| Ended::Finished),
        Command::Mesh(a) => mesh::cmd_mesh(a).map(|()| Ended::Finished),
    };
    match result {
        Ok(Ended::Finished) => ExitCode::SUCCESS,
        Ok(Ended::Resumable) => ExitCode::from(EXIT_RESUMABLE),
        Err(e) => {
            eprintln!("error: {e:#}");
            let refused = e.chain().any(|c| {
                c.downcast_ref::<LifecycleError>()
                    .is_some_and(LifecycleError::is_not_resumable)
            });
            if refused {
                ExitCode::from(EXIT_NOT_RESUMABLE)
            } else {
                ExitCode::FAILURE
            }
        }
    }
}
