"""Command line: ``python -m fdem_analysis report|compare``.

* ``report RESULT.nc -o DIR`` writes every single-run figure as a PNG and the recomputed
  ``summary.json`` into DIR, one progress line per file;
* ``compare A.nc B.nc ... -o DIR`` writes the cross-run figures (peak stress against flaw
  angle, overlaid stress-strain curves) and a summary table (CSV and JSON).

A figure that needs a field the run did not write is skipped with a message. Exit codes:
0 done (some figures possibly skipped), 2 bad arguments or a missing / non-fdem file.
"""

from __future__ import annotations

import argparse
import csv
import sys
import time
from collections.abc import Callable, Sequence
from contextlib import ExitStack
from pathlib import Path

import xarray as xr
from matplotlib.figure import Figure

from . import plots
from .io import MissingFieldError, ResultFileError, open_result
from .summary import summary, to_json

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


def make_parser() -> argparse.ArgumentParser:
    """The argument parser of ``python -m fdem_analysis``."""
    p = argparse.ArgumentParser(
        prog="python -m fdem_analysis",
        description="Figures and summaries from fdem result files (result.nc).",
    )
    p.add_argument("--engine", choices=("netcdf4", "h5netcdf"), default=None,
                   help="xarray engine to read the files with [default: xarray's choice]")
    p.add_argument("--dpi", type=int, default=150, help="PNG resolution [default: 150]")
    sub = p.add_subparsers(dest="command", required=True)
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
    c = sub.add_parser("compare", help="cross-run figures and a summary table")
    c.add_argument("results", type=Path, nargs="+", help="result.nc files")
    c.add_argument("-o", "--out", type=Path, required=True, help="output folder")
    c.add_argument("--labels", nargs="+", default=None,
                   help="one label per run [default: the folder of each result.nc]")
    return p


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


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code."""
    parser = make_parser()
    args = parser.parse_args(argv)
    paths = [args.result] if args.command == "report" else list(args.results)
    if args.command == "compare" and args.labels is not None and len(args.labels) != len(paths):
        parser.error(f"--labels: {len(args.labels)} labels for {len(paths)} files")
    with ExitStack() as stack:
        datasets = []
        for path in paths:
            try:
                datasets.append(stack.enter_context(open_result(path, engine=args.engine)))
            except (FileNotFoundError, ResultFileError) as e:
                print(f"fdem_analysis: error: {str(e).splitlines()[0]}", file=sys.stderr)
                return EXIT_USAGE
        if args.command == "report":
            report(datasets[0], args.out, args)
        else:
            labels = args.labels or [default_label(p) for p in paths]
            compare(datasets, paths, labels, args.out, args.dpi)
    return 0


if __name__ == "__main__":
    sys.exit(main())
