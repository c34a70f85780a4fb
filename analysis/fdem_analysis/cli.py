"""Command line: ``python -m fdem_analysis COMMAND`` (or ``fdem-analysis COMMAND``), one
sub-command each, bound to its function (``set_defaults(func=...)``):

* ``report RESULT.nc -o DIR`` writes every single-run figure as a PNG and the recomputed
  ``summary.json`` into DIR, one progress line per file;
* ``compare A.nc B.nc ... -o DIR`` writes the cross-run figures (peak stress against flaw
  angle, overlaid stress-strain curves) and a summary table (CSV and JSON);
* ``sweep SWEEP.toml -o DIR`` runs a sweep on dask.distributed
  (:mod:`fdem_analysis.sweeps.runner`), combines it into ``DIR/sweep.nc`` and draws its
  figures (``report-sweep``);
* ``report-sweep DIR`` draws the figures of a sweep folder
  (:mod:`fdem_analysis.studies.study`);
* ``paper -o DIR`` runs the seed paper's whole study and writes ``DIR/REPORT.md``
  (:mod:`fdem_analysis.studies.paper`);
* ``convergence -o DIR`` runs the mesh convergence of the Brazilian, UCS and 45-degree
  flaw tests and writes ``DIR/convergence.md`` (:mod:`fdem_analysis.studies.convergence`,
  docs/convergence.md);
* ``envelope -o DIR`` runs the confined tests of the strength envelope and fits
  Mohr-Coulomb and Hoek-Brown (:mod:`fdem_analysis.studies.envelope`,
  docs/confinement.md);
* ``confined-flaw -o DIR`` runs the 45-degree single flaw at 0, 10 and 20 MPa
  confinement on 5 meshes and reads its wing cracks and coalescence
  (:mod:`fdem_analysis.studies.confined_flaw`, docs/confinement.md);
* ``coalescence RESULT.nc [-o DIR]`` prints the initiation, coalescence and network
  tables of a run and writes them with a figure and the trace export
  (:mod:`fdem_analysis.fracture.command`);
* ``mesh-realisations CASE.toml ... -o DIR`` writes the statistics of each ``mesh.seed``'s
  mesh from ``fdem mesh`` (:mod:`fdem_analysis.studies.meshstats`);
* ``paraview RESULT.nc -o PNG`` renders a frame as ParaView shows it (VTK's UGRID reader,
  Calculator, Warp By Vector; :mod:`fdem_analysis.plot.paraview`, docs/paraview.md);
* ``digest FOLDER... [--to DIR]`` writes the digest of each finished run
  (:mod:`fdem_analysis.core.digest`) and copies them into a study tree to commit
  (:mod:`fdem_analysis.studies.digests`; ``paper --rebuild DIR`` reports from it);
* ``calibrate -o DIR`` fits f_t (with G_I) on the Brazilian disc and the cohesion on the
  UCS test to the experiment (:mod:`fdem_analysis.studies.calibrate`, cases/README.md).

The sweeps' commands (``sweep``, ``paper``, ``convergence``) run on dask.distributed,
the extra ``sweep`` of the package; without it they say so, by name, when they have runs
to make. A figure that needs a field the run did not write is skipped with a message.
Exit codes: 0 done (some figures possibly skipped), 1 a sweep with failed runs (named on
stderr), a calibration stage that missed its tolerance, or outputs that could not be
written, 2 bad arguments, a bad sweep file or a missing / non-fdem file, 130 interrupted.
"""

from __future__ import annotations

import argparse
import csv
import functools
import math
import re
import sys
import time
from collections.abc import Callable, Sequence
from contextlib import ExitStack
from pathlib import Path

import xarray as xr
from matplotlib.figure import Figure

from .core.digest import DigestError, is_digest, open_run
from .core.io import MissingFieldError, ResultFileError, open_result
from .core.summary import summary, to_json
from .fracture import command as coalescence_command
from .fracture.crackgraph import CrackGraphError
from .plot import paraview, plots
from .studies import (calibrate, confined_flaw, convergence, digests, envelope, meshstats,
                      paper)
from .studies.study import report_sweep, run_sweep_command
from .sweeps.runner import ClusterOptions, default_binary
from .sweeps.slurm import SlurmOptions
from .sweeps.sweepfile import SweepError, load_sweep

EXIT_USAGE = 2

#: The single-run figures of ``report``: file name and how to draw it.
REPORT_FIGURES: tuple[tuple[str, Callable[..., Figure]], ...] = (
    ("stress_strain.png", lambda ds, a: plots.stress_strain(ds)),
    ("crack_counts.png", lambda ds, a: plots.crack_counts(ds)),
    ("fracture_pattern_broken.png",
     lambda ds, a: plots.fracture_pattern(ds, a.frame, threshold=1.0, scale=a.scale)),
    ("fracture_pattern_damaged.png",
     lambda ds, a: plots.fracture_pattern(ds, a.frame, threshold=0.1, scale=a.scale)),
    ("damage_progression.png",
     lambda ds, a: plots.damage_progression(ds, a.frames, scale=a.scale)),
    ("energies.png", lambda ds, a: plots.energies(ds)),
    ("events.png", lambda ds, a: plots.events_map(ds)),
)

#: Columns of ``compare_summary.csv``.
TABLE_COLUMNS = (
    "label", "path", "case", "shape", "flaw_count", "flaw_angle_deg",
    "peak_axial_stress_pa", "axial_strain_at_peak", "peak_time_s", "youngs_modulus_pa",
    "tensile_strength_pa", "broken_tensile", "broken_shear", "broken_mixed",
    "damaged_joints", "fragments", "events", "end_time_s", "stop_reason",
)


def _frame(text: str) -> int | str:
    """A frame argument: an integer index or a ``frame_kind`` flag name."""
    try:
        return int(text)
    except ValueError:
        return text


#: A sub-command's function: (the parser, the parsed arguments) -> the exit code.
Command = Callable[[argparse.ArgumentParser, argparse.Namespace], int]


def make_parser() -> argparse.ArgumentParser:
    """The argument parser of ``python -m fdem_analysis``: every sub-command, each bound
    to its function (``args.func``)."""
    p = argparse.ArgumentParser(
        prog="python -m fdem_analysis",
        description="Figures and summaries from fdem result files (result.nc).",
    )
    p.add_argument("--engine", choices=("netcdf4", "h5netcdf"), default=None,
                   help="xarray engine to read the files with [default: xarray's choice]")
    p.add_argument("--dpi", type=int, default=150, help="PNG resolution [default: 150]")
    sub = p.add_subparsers(dest="command", required=True)
    for add in (_add_report, _add_compare, _add_sweep, _add_report_sweep, _add_paper,
                _add_convergence, _add_coalescence, _add_mesh_realisations, _add_paraview,
                _add_calibrate, _add_digest, _add_envelope, _add_confined_flaw):
        add(sub)
    return p


def _add_report(sub: argparse._SubParsersAction) -> None:
    r = sub.add_parser("report", help="all single-run figures and summary.json of one run")
    r.add_argument("result", type=Path, help="the run's result.nc")
    r.add_argument("-o", "--out", type=Path, required=True, help="output folder")
    r.add_argument("--frame", type=_frame, default=-1,
                   help="frame of the fracture patterns: index or flag, e.g. peak_stress "
                        "[default: -1, the last]")
    r.add_argument("--frames", type=_frame, nargs="+", default=None,
                   help="frames of the damage progression [default: the event frames]")
    r.add_argument("--scale", type=float, default=1.0,
                   help="displacement magnification of the deformed mesh [default: 1]")
    r.set_defaults(func=_run_report)


def _add_compare(sub: argparse._SubParsersAction) -> None:
    c = sub.add_parser("compare", help="cross-run figures and a summary table")
    c.add_argument("results", type=Path, nargs="+", help="result.nc files")
    c.add_argument("-o", "--out", type=Path, required=True, help="output folder")
    c.add_argument("--labels", nargs="+", default=None,
                   help="one label per run [default: the folder of each result.nc]")
    c.set_defaults(func=_run_compare)


def _add_sweep(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("sweep", help="run a sweep of fdem runs on dask.distributed, combine "
                                     "it into sweep.nc and draw its figures")
    p.add_argument("sweep", type=Path, help="the sweep file (or a case file: one run)")
    p.add_argument("-o", "--out", type=Path, required=True, help="the sweep folder")
    _cluster_options(p)
    p.add_argument("--no-report", action="store_true", help="do not draw the figures")
    p.set_defaults(func=_run_sweep)


def _add_report_sweep(sub: argparse._SubParsersAction) -> None:
    rs = sub.add_parser("report-sweep", help="the figures of a sweep folder")
    rs.add_argument("folder", type=Path, help="the sweep folder (holds sweep.nc)")
    rs.add_argument("-o", "--out", type=Path, default=None,
                    help="output folder [default: FOLDER/figures]")
    rs.set_defaults(func=_run_report_sweep)


def _add_paper(sub: argparse._SubParsersAction) -> None:
    pp = sub.add_parser("paper", help="the seed paper's whole study: calibration runs, both "
                                      "flaw sweeps, the figures and REPORT.md")
    _cluster_options(pp)
    pp.add_argument("-o", "--out", type=Path, required=True, help="output folder")
    pp.add_argument("--cases", type=Path, default=None,
                    help="the cases folder [default: the repository's cases/]")
    pp.add_argument("--notes", type=Path, default=None,
                    help="a Markdown file whose text goes into REPORT.md's discussion")
    pp.add_argument("--publish", type=Path, default=None,
                    help="also copy REPORT.md, its figures and tables into this folder "
                         "(e.g. docs/paper)")
    pp.add_argument("--coalescence-only", action="store_true",
                    help="write only the coalescence section, COALESCENCE.md (with "
                         "--notes as its introduction), not REPORT.md")
    pp.add_argument("--realisations", type=int, default=None, metavar="N",
                    help="run every configuration, the calibration too, on the meshes "
                         "mesh.seed = 1..N of the same element size, and report means, "
                         "95 %% intervals and statistical verdicts (N >= 2; 5 or more for "
                         "verdicts worth committing)")
    pp.add_argument("--groups", default=None, metavar="G[,G...]",
                    help="with --realisations, run and report only these groups of the study "
                         "(ucs, single_flaw, double_flaw, brazilian), e.g. ucs,brazilian for "
                         "the calibration on N meshes [default: all]")
    pp.add_argument("--rebuild", type=Path, default=None, metavar="DIGESTS",
                    help="run nothing: copy the study tree of run digests DIGESTS (as "
                         "`digest STUDY --to DIGESTS` writes it) into OUT and write the "
                         "report from it; runs without a digest are reported missing")
    pp.set_defaults(func=_run_paper)


def _add_digest(sub: argparse._SubParsersAction) -> None:
    dg = sub.add_parser("digest", help="the digest of each finished run (digest.npz beside "
                                       "result.nc), and a study tree of digests to commit")
    dg.add_argument("folders", type=Path, nargs="+",
                    help="run folders, or folders holding run folders (a sweep, a study)")
    dg.add_argument("--to", type=Path, default=None, metavar="DIR",
                    help="also copy each digest (case.toml, summary.json, sweep_run.json, "
                         "digest.npz) and the sweep.toml, study.json and timing.json met on "
                         "the way into DIR, at its path under the folder given")
    dg.add_argument("--fields", choices=("auto", "frames", "after_peak", "none"),
                    default="auto",
                    help="the figure fields kept: at every kept frame, shortly after the "
                         "peak, or none; auto: as a sweep keeps them (every kept frame for a "
                         "run of no ensemble and for the first mesh's progression run, "
                         "shortly after the peak for the first mesh's others, none on the "
                         "other meshes) [default: auto]")
    dg.add_argument("--solver-commit", default=None, metavar="COMMIT",
                    help="the commit of the solver the runs were computed with, for runs "
                         "whose sweep_run.json does not say (it is added there) [default: "
                         "$FDEM_SOLVER_COMMIT, else unknown]")
    dg.add_argument("--force", action="store_true",
                    help="write the digest again where one is already up to date")
    dg.set_defaults(func=_run_digest)


def _add_convergence(sub: argparse._SubParsersAction) -> None:
    cv = sub.add_parser("convergence", help="mesh convergence of the Brazilian, UCS and "
                                            "45-degree flaw tests (docs/convergence.md)")
    _cluster_options(cv)
    cv.add_argument("-o", "--out", type=Path, required=True, help="output folder")
    cv.add_argument("--cases", type=Path, default=None,
                    help="the cases folder [default: the repository's cases/]")
    cv.add_argument("--min-element-size", action="append", default=None,
                    metavar="[TEST=]H",
                    help="leave out the meshes finer than H [m] (a shorter study); "
                         "TEST=H for one test only (brazilian, ucs, flaw45, "
                         "brazilian_realizations, flaw45_realizations); repeatable, "
                         "e.g. --min-element-size 1e-3 --min-element-size brazilian=5e-4")
    cv.add_argument("--publish", type=Path, default=None,
                    help="also copy convergence.md, .json and .png into this folder "
                         "(e.g. docs/convergence)")
    cv.set_defaults(func=_run_convergence)


def _add_envelope(sub: argparse._SubParsersAction) -> None:
    ev = sub.add_parser("envelope", help="the strength envelope of the intact granite: the "
                                         "UCS case at 0-60 MPa confinement on 5 meshes, "
                                         "Mohr-Coulomb and Hoek-Brown fitted "
                                         "(docs/confinement.md)")
    _cluster_options(ev)
    ev.add_argument("-o", "--out", type=Path, required=True, help="output folder")
    ev.add_argument("--cases", type=Path, default=None,
                    help="the cases folder [default: the repository's cases/]")
    ev.add_argument("--publish", type=Path, default=None,
                    help="also copy ENVELOPE.md, envelope.json, sweep.nc and the figures "
                         "into this folder (e.g. docs/confinement/envelope-2mm)")
    ev.set_defaults(func=_run_envelope)


def _add_confined_flaw(sub: argparse._SubParsersAction) -> None:
    cf = sub.add_parser("confined-flaw", help="the 45-degree single flaw at 0, 10 and 20 "
                                              "MPa confinement on 5 meshes: wing cracks, "
                                              "coalescence, failure mode "
                                              "(docs/confinement.md)")
    _cluster_options(cf)
    cf.add_argument("-o", "--out", type=Path, required=True, help="output folder")
    cf.add_argument("--cases", type=Path, default=None,
                    help="the cases folder [default: the repository's cases/]")
    cf.add_argument("--publish", type=Path, default=None,
                    help="also copy CONFINED_FLAW.md, confined_flaw.json, sweep.nc and the "
                         "figures into this folder (e.g. docs/confinement/flaw45-2.5mm)")
    cf.set_defaults(func=_run_confined_flaw)


def _add_coalescence(sub: argparse._SubParsersAction) -> None:
    co = sub.add_parser("coalescence", help="initiation at the flaws' tips and centres, "
                                            "coalescence (which features link, when, in "
                                            "which mode) and the crack network's topology")
    co.add_argument("result", type=Path, help="the run's result.nc")
    co.add_argument("-o", "--out", type=Path, default=None,
                    help="also write the tables (CSV, JSON), the figure and the trace "
                         "export (GeoPackage) into this folder")
    co.add_argument("--no-export", action="store_true",
                    help="do not write the GeoPackage of the traces")
    co.set_defaults(func=_run_coalescence)


def _add_mesh_realisations(sub: argparse._SubParsersAction) -> None:
    mr = sub.add_parser("mesh-realisations", help="the statistics of each mesh.seed's mesh "
                                                  "(fdem mesh): counts, angles, sizes, c")
    mr.add_argument("cases", type=Path, nargs="+", help="case files")
    mr.add_argument("--seeds", default="0-4", help="seeds, e.g. 0-4 or 0,3,7 [default: 0-4]")
    mr.add_argument("--element-size", type=float, default=None, metavar="H",
                    help="element size [m] [default: the cases' own]")
    mr.add_argument("-o", "--out", type=Path, required=True, help="output folder")
    mr.add_argument("--fdem", default=None, metavar="PATH",
                    help="the fdem binary [default: $FDEM_BIN, else target/release/fdem]")
    mr.set_defaults(func=_run_mesh_realisations)


def _add_paraview(sub: argparse._SubParsersAction) -> None:
    pv = sub.add_parser("paraview", help="a frame as ParaView shows it (VTK's UGRID reader, "
                                         "warped, coloured by a face field), off screen")
    pv.add_argument("result", type=Path, help="the run's result.nc")
    pv.add_argument("-o", "--out", type=Path, required=True, help="the PNG to write")
    pv.add_argument("--frame", type=_frame, default=-1,
                    help="frame: index or flag, e.g. peak_stress [default: -1, the last]")
    pv.add_argument("--colour", default="face_crack_type",
                    help="the face field to colour by: face_crack_type, face_crack_damage, "
                         "face_broken_joints, stress_min_principal, stress_max_principal, "
                         "fragment_id, face_material [default: face_crack_type]")
    pv.add_argument("--scale", type=float, default=1.0,
                    help="Warp By Vector's scale factor [default: 1]")
    pv.add_argument("--size", default="900x1100", metavar="WxH",
                    help="picture size in pixels [default: 900x1100]")
    pv.set_defaults(func=_run_paraview)


def _add_calibrate(sub: argparse._SubParsersAction) -> None:
    ca = sub.add_parser("calibrate", help="fit f_t (and G_I) on the Brazilian disc, then the "
                                          "cohesion on the UCS test, to the experiment "
                                          "(cases/README.md)")
    ca.add_argument("-o", "--out", type=Path, required=True, help="output folder")
    ca.add_argument("--cases", type=Path, default=None,
                    help="the cases folder [default: the repository's cases/]")
    ca.add_argument("--element-size", type=float, default=None, metavar="H",
                    help="element size of every run [m] [default: the cases' own]")
    ca.add_argument("--threads", type=int, default=None, metavar="T",
                    help="threads of each fdem run [default: all cores]")
    ca.add_argument("--brazilian-target", type=float, default=9.2e6, metavar="PA",
                    help="measured Brazilian tensile strength [Pa] [default: 9.2e6]")
    ca.add_argument("--ucs-target", type=float, default=209e6, metavar="PA",
                    help="measured UCS [Pa] [default: 209e6]")
    ca.add_argument("--brazilian-tolerance", type=float, default=0.01, metavar="REL",
                    help="stop the Brazilian search within this relative error "
                         "[default: 0.01]")
    ca.add_argument("--ucs-tolerance", type=float, default=0.03, metavar="REL",
                    help="stop the UCS search within this relative error [default: 0.03; "
                         "each 1 mm UCS run takes 10-40 min on 2 cores]")
    ca.add_argument("--max-runs", type=int, default=6, metavar="N",
                    help="runs per stage at most [default: 6]")
    ca.add_argument("--start-tensile-strength", type=float, default=None, metavar="PA",
                    help="f_t of the first Brazilian run [default: the case's]")
    ca.add_argument("--fdem", default=None, metavar="PATH",
                    help="the fdem binary [default: $FDEM_BIN, else target/release/fdem "
                         "of this repository, else fdem on PATH]")
    ca.set_defaults(func=_run_calibrate)


def _cluster_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--element-size", type=float, default=None, metavar="H",
                   help="element size of every run [m] [default: the cases' own]")
    p.add_argument("--threads-per-run", type=int, default=1, metavar="T",
                   help="threads of each fdem run [default: 1]")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, default=None, metavar="N",
                       help="workers of the LocalCluster [default: cores / threads-per-run]")
    where.add_argument("--scheduler", default=None, metavar="ADDRESS",
                       help="an existing dask scheduler, e.g. tcp://host:8786 (the output "
                            "folder must be on a filesystem its workers share)")
    p.add_argument("--retries", type=int, default=2,
                   help="times a run whose worker died is run again, then it fails "
                        "(LocalCluster; a scheduler's own allowed-failures setting decides "
                        "on it) [default: 2]")
    p.add_argument("--fdem", default=None, metavar="PATH",
                   help="the fdem binary the workers run [default: $FDEM_BIN, else "
                        "target/release/fdem of this repository, else fdem on PATH]")
    p.add_argument("--checkpoint-every", default=None, metavar="DURATION",
                   help="wall time between each run's checkpoints (fdem run "
                        "--checkpoint-every: 30s, 10m, 1h; 0 = only at a signal); a stopped "
                        "run resumes from its last one [default: fdem's, 5m]")
    p.add_argument("--cluster", choices=("local", "slurm"), default="local",
                   help="where the runs go: a LocalCluster (or --scheduler), or SLURM jobs "
                        "through dask-jobqueue, one fdem run per job at a time; a job that "
                        "ends in a run (time limit, pre-emption, scancel) loses only the "
                        "minutes since the run's checkpoint (docs/sweeps.md) [default: local]")
    sl = p.add_argument_group("SLURM jobs (--cluster slurm; an option not given comes from "
                              "dask's jobqueue.slurm configuration, else the default)")
    sl.add_argument("--slurm-partition", default=None, metavar="NAME",
                    help="the partition (sbatch -p) [default: the cluster's default]")
    sl.add_argument("--slurm-account", default=None, metavar="NAME",
                    help="the account (sbatch -A)")
    sl.add_argument("--slurm-walltime", default=None, metavar="TIME",
                    help="each job's time limit (sbatch -t: MM, MM:SS, HH:MM:SS, D-HH:MM) "
                         "[default: 01:00:00]; longer than --checkpoint-every")
    sl.add_argument("--slurm-memory", default=None, metavar="SIZE",
                    help="each job's memory (sbatch --mem) [default: 4GiB]")
    sl.add_argument("--slurm-lifetime", default=None, metavar="DURATION",
                    help="each worker leaves after this (dask worker --lifetime, below the "
                         "walltime) [default: the walltime less 5 min, for walltimes of "
                         "10 min or more]")
    sl.add_argument("--slurm-lifetime-stagger", default=None, metavar="DURATION",
                    help="spread of the workers' lifetimes (--lifetime-stagger)")
    sl.add_argument("--slurm-signal-lead", type=int, default=0, metavar="SECONDS",
                    help="SIGTERM the job's worker this long before its time limit "
                         "(sbatch --signal=B:TERM@SECONDS; SLURM may send it up to 60 s "
                         "early) [default: 0, none: the time limit's own SIGTERM]")
    sl.add_argument("--slurm-max-jobs", type=int, default=None, metavar="N",
                    help="the most jobs at once [default: one per run]")
    sl.add_argument("--slurm-job-extra", action="append", default=[], metavar="DIRECTIVE",
                    help="an extra #SBATCH directive, e.g. --slurm-job-extra=--qos=long "
                         "(repeatable)")
    sl.add_argument("--slurm-interface", default=None, metavar="IFACE",
                    help="the network interface the scheduler listens on, that the jobs "
                         "reach (e.g. ib0)")
    sl.add_argument("--slurm-log-directory", default=None, metavar="DIR",
                    help="the jobs' output files")
    sl.add_argument("--slurm-config", type=Path, default=None, metavar="YAML",
                    help="a dask-jobqueue YAML file (jobqueue: slurm: ...) read before the "
                         "options")


def _positive(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    if args.threads_per_run < 1:
        parser.error(f"--threads-per-run must be >= 1, got {args.threads_per_run}")
    if args.workers is not None and args.workers < 1:
        parser.error(f"--workers must be >= 1, got {args.workers}")
    if args.retries < 0:
        parser.error(f"--retries must be >= 0, got {args.retries}")
    every = getattr(args, "checkpoint_every", None)
    if every is not None and not re.fullmatch(r"\s*\d+(\.\d*)?\s*[smh]?\s*", every):
        parser.error(f"--checkpoint-every must be a duration like 30s, 10m or 1h, got {every!r}")
    if getattr(args, "cluster", "local") == "slurm":
        if args.scheduler or args.workers is not None:
            parser.error("--cluster slurm starts its own workers: leave out --scheduler "
                         "and --workers (--slurm-max-jobs bounds the jobs)")
        if args.slurm_max_jobs is not None and args.slurm_max_jobs < 1:
            parser.error(f"--slurm-max-jobs must be >= 1, got {args.slurm_max_jobs}")
    n = getattr(args, "realisations", None)
    if n is not None and n < 2:
        parser.error(f"--realisations must be >= 2 (an ensemble of meshes), got {n}")
    if n is not None and getattr(args, "coalescence_only", False):
        parser.error("--realisations and --coalescence-only do not go together")
    h = args.element_size
    if h is not None and not (math.isfinite(h) and h > 0):
        parser.error(f"--element-size must be positive, got {h}")


def _cluster(args: argparse.Namespace) -> ClusterOptions:
    slurm = None
    if getattr(args, "cluster", "local") == "slurm":
        slurm = SlurmOptions(
            partition=args.slurm_partition, account=args.slurm_account,
            walltime=args.slurm_walltime, memory=args.slurm_memory,
            lifetime=args.slurm_lifetime, lifetime_stagger=args.slurm_lifetime_stagger,
            signal_lead=args.slurm_signal_lead, max_jobs=args.slurm_max_jobs,
            job_extra=list(args.slurm_job_extra), interface=args.slurm_interface,
            log_directory=args.slurm_log_directory, config=args.slurm_config)
    return ClusterOptions(scheduler=args.scheduler, workers=args.workers,
                          threads_per_run=args.threads_per_run, retries=args.retries,
                          checkpoint_every=args.checkpoint_every, slurm=slurm)


def _sweep_errors(run: Command) -> Command:
    """The sweeps' commands' errors: a bad sweep file or set-up (:class:`SweepError`) is a
    message and exit 2, an interrupt (Ctrl-C, SIGTERM) exit 130 with the finished runs
    kept."""

    @functools.wraps(run)
    def command(parser: argparse.ArgumentParser, args: argparse.Namespace) -> int:
        try:
            return run(parser, args)
        except SweepError as e:
            print(f"fdem_analysis: error: {e}", file=sys.stderr)
            return EXIT_USAGE
        except KeyboardInterrupt:
            print("\nfdem_analysis: interrupted; the finished runs are kept: the same "
                  "command finishes the rest", file=sys.stderr)
            return 130

    return command


@_sweep_errors
def _run_sweep(parser: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    _positive(parser, args)
    sweep = load_sweep(args.sweep)
    return run_sweep_command(sweep, args.out, _cluster(args), args.fdem, args.element_size,
                             report=not args.no_report, dpi=args.dpi)


@_sweep_errors
def _run_report_sweep(parser: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    if not (args.folder / "sweep.nc").is_file():
        print(f"fdem_analysis: error: {args.folder}: no sweep.nc (run the sweep first)",
              file=sys.stderr)
        return EXIT_USAGE
    report_sweep(args.folder, args.out, dpi=args.dpi)
    return 0


@_sweep_errors
def _run_paper(parser: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    _positive(parser, args)
    return paper.main(args, _cluster(args))


def _run_digest(parser: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    try:
        return digests.main(args)
    except DigestError as e:
        print(f"fdem_analysis digest: error: {e}", file=sys.stderr)
        return 1


@_sweep_errors
def _run_envelope(parser: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    _positive(parser, args)
    return envelope.main(args, _cluster(args))


@_sweep_errors
def _run_confined_flaw(parser: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    _positive(parser, args)
    return confined_flaw.main(args, _cluster(args))


@_sweep_errors
def _run_convergence(parser: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    _positive(parser, args)
    return convergence.main(args, _cluster(args))


@_sweep_errors
def _run_calibrate(parser: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    for name in ("brazilian_target", "ucs_target", "brazilian_tolerance", "ucs_tolerance",
                 "element_size", "start_tensile_strength"):
        v = getattr(args, name)
        if v is not None and not (math.isfinite(v) and v > 0):
            parser.error(f"--{name.replace('_', '-')} must be positive, got {v}")
    if args.threads is not None and args.threads < 1:
        parser.error(f"--threads must be >= 1, got {args.threads}")
    if args.max_runs < 1:
        parser.error(f"--max-runs must be >= 1, got {args.max_runs}")
    return calibrate.main(args)


def _progress(k: int, n: int, name: str, note: str = "") -> None:
    print(f"[{k}/{n}] {name}{note}", flush=True)


def report(ds: xr.Dataset, out: Path, args: argparse.Namespace) -> int:
    """Write the single-run figures and ``summary.json`` of ``ds`` into ``out``; returns
    the number of figures skipped."""
    out.mkdir(parents=True, exist_ok=True)
    n = len(REPORT_FIGURES) + 1
    skipped = 0
    for k, (name, draw) in enumerate(REPORT_FIGURES, start=1):
        t0 = time.perf_counter()
        try:
            fig = draw(ds, args)
        except MissingFieldError as e:
            skipped += 1
            _progress(k, n, name, f" skipped: {e}")
            continue
        plots.save(fig, out / name, dpi=args.dpi)
        _progress(k, n, name, f" ({time.perf_counter() - t0:.1f} s)")
    (out / "summary.json").write_text(to_json(summary(ds)), encoding="utf-8")
    _progress(n, n, "summary.json")
    return skipped


def default_label(path: Path) -> str:
    """A run's label: its folder name for a ``result.nc``, else the file stem."""
    return path.parent.name if path.name == "result.nc" and path.parent.name else path.stem


def compare(datasets: Sequence[xr.Dataset], paths: Sequence[Path], labels: Sequence[str],
            out: Path, dpi: int) -> None:
    """Write the cross-run figures and the summary table into ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    n = 4
    figures = (
        ("peak_vs_flaw_angle.png", plots.peak_vs_flaw_angle),
        ("stress_strain_overlay.png", plots.stress_strain_overlay),
    )
    for k, (name, draw) in enumerate(figures, start=1):
        t0 = time.perf_counter()
        plots.save(draw(datasets, labels), out / name, dpi=dpi)
        _progress(k, n, name, f" ({time.perf_counter() - t0:.1f} s)")
    rows = []
    for ds, path, label in zip(datasets, paths, labels):
        s = summary(ds)
        rows.append({"label": label, "path": str(path), **s})
    with open(out / "compare_summary.csv", "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(TABLE_COLUMNS)
        for r in rows:
            flat = {**r, **{f"broken_{k}": v for k, v in r["broken_joints"].items()}}
            w.writerow(["" if flat.get(c) is None else flat[c] for c in TABLE_COLUMNS])
    _progress(3, n, "compare_summary.csv")
    (out / "compare_summary.json").write_text(to_json(rows), encoding="utf-8")
    _progress(4, n, "compare_summary.json")


def _run_paraview(parser: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    try:
        w, h = (int(v) for v in args.size.lower().split("x"))
        if w < 16 or h < 16:
            raise ValueError
    except ValueError:
        parser.error(f"--size must be WxH in pixels (each >= 16), got {args.size!r}")
    try:
        png = paraview.screenshot(args.result, args.out, frame=args.frame,
                                  colour=args.colour, scale=args.scale, size=(w, h))
    except (FileNotFoundError, ResultFileError, KeyError, IndexError, ValueError,
            paraview.VtkMissingError) as e:
        msg = e.args[0] if isinstance(e, KeyError) and e.args else str(e)
        print(f"fdem_analysis: error: {str(msg).splitlines()[0]}", file=sys.stderr)
        return EXIT_USAGE
    print(png)
    return 0


def _run_coalescence(parser: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    try:
        return coalescence_command.main(args)
    except (FileNotFoundError, ResultFileError, MissingFieldError, CrackGraphError) as e:
        print(f"fdem_analysis: error: {str(e).splitlines()[0]}", file=sys.stderr)
        return EXIT_USAGE
    except OSError as e:  # the output folder: not writable, a full disk
        print(f"fdem_analysis: error: writing the outputs: {e}", file=sys.stderr)
        return 1


def _run_mesh_realisations(parser: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    try:
        seeds = meshstats.parse_seeds(args.seeds)
    except ValueError as e:
        parser.error(f"--seeds: {e}")
    try:
        rows = meshstats.main(args.fdem or default_binary(), args.cases, seeds,
                              args.element_size, args.out)
    except (RuntimeError, OSError) as e:
        print(f"fdem_analysis: error: {str(e).splitlines()[0]}", file=sys.stderr)
        return 1
    print(f"{len(rows)} meshes: {args.out / 'mesh_realisations.md'}")
    return 0


def _open_all(paths: Sequence[Path], engine: str | None, stack: ExitStack
              ) -> list[xr.Dataset] | None:
    """The result files opened (closed with ``stack``), or None after a message naming
    the one that is missing or not an fdem file."""
    datasets = []
    for path in paths:
        try:
            ds = (open_run(path) if is_digest(path) or Path(path).is_dir()
                  else open_result(path, engine=engine))
            datasets.append(stack.enter_context(ds))
        except (FileNotFoundError, ResultFileError, DigestError) as e:
            print(f"fdem_analysis: error: {str(e).splitlines()[0]}", file=sys.stderr)
            return None
    return datasets


def _run_report(parser: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    with ExitStack() as stack:
        datasets = _open_all([args.result], args.engine, stack)
        if datasets is None:
            return EXIT_USAGE
        report(datasets[0], args.out, args)
    return 0


def _run_compare(parser: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    paths = list(args.results)
    if args.labels is not None and len(args.labels) != len(paths):
        parser.error(f"--labels: {len(args.labels)} labels for {len(paths)} files")
    with ExitStack() as stack:
        datasets = _open_all(paths, args.engine, stack)
        if datasets is None:
            return EXIT_USAGE
        labels = args.labels or [default_label(p) for p in paths]
        compare(datasets, paths, labels, args.out, args.dpi)
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code."""
    parser = make_parser()
    args = parser.parse_args(argv)
    return args.func(parser, args)


if __name__ == "__main__":
    sys.exit(main())
