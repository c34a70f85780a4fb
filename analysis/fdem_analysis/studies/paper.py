"""The seed paper's whole study in one command: ``python -m fdem_analysis paper -o DIR``.

Runs, on one dask cluster, the calibration runs (``cases/ucs.toml``,
``cases/brazilian.toml``) and both flaw sweeps (``cases/sweeps/single_flaw.toml``,
``cases/sweeps/double_flaw.toml``), combines each sweep into its ``sweep.nc``, draws the
seed's figures and writes ``DIR/REPORT.md`` (:mod:`.report`), which sets our numbers
beside the seed's. Layout::

    DIR/calibration/ucs/, DIR/calibration/brazilian/     the calibration runs
    DIR/single_flaw/, DIR/double_flaw/                   the sweep folders
    DIR/figures/*.png                                    the report's figures
    DIR/REPORT.md, DIR/study.json                        the report and its numbers
    DIR/*_coalescence_*.csv                              the coalescence tables

With ``--coalescence-only``, ``DIR/COALESCENCE.md`` (the coalescence section alone, the
notes file as its introduction) instead of ``REPORT.md``.

With ``--realisations N`` every group is run on the meshes ``mesh.seed`` = 1 .. N of the
same element size (:func:`ensemble`): the flaw sweeps get a second axis, ``realisation``,
and each calibration case becomes a one-axis sweep of its own (``DIR/calibration/ucs/``,
``DIR/calibration/brazilian/``, each with its ``sweep.nc``). The report is then
:mod:`.ensemble_report`'s: every number a mean with its 95 % interval, every seed
statement a verdict with its test. ``--groups ucs,brazilian`` (with
``--realisations``) runs only the groups it names, in the same folders, so that a part of
the study (the calibration on N meshes, say) can be reported before the rest is run; the
whole study run later in the same DIR reuses those runs.

Resumable like a sweep: finished runs are not run again.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time
from pathlib import Path
from typing import Any

import tomlkit

from ..core import repo
from ..plot.sweepplots import REALISATION
from ..sweeps.runner import ClusterOptions, SweepLock, default_binary, run_sweeps
from ..sweeps.sweepfile import Axis, Sweep, SweepError, load_sweep
from .ensemble_report import write_ensemble_report
from .report import write_coalescence_report, write_report
from .study import (failed_runs, prepare_folder, print_failures, run_cost,
                    write_sweep_outputs)

#: The case key a realisation sets (its values are the mesh seeds 1 .. N).
SEED_KEY = "mesh.seed"

#: The groups of the study: (key, file under cases/, folder under DIR).
GROUPS = (
    ("ucs", "ucs.toml", "calibration"),
    ("single_flaw", "sweeps/single_flaw.toml", "single_flaw"),
    ("double_flaw", "sweeps/double_flaw.toml", "double_flaw"),
    ("brazilian", "brazilian.toml", "calibration"),
)


#: The group names, in the order of :data:`GROUPS`.
GROUP_KEYS: tuple[str, ...] = tuple(k for k, _, _ in GROUPS)


def select_groups(text: str | None) -> tuple[str, ...]:
    """The groups ``--groups`` names (comma-separated, any order; all when None), in the
    order of :data:`GROUPS`; an unknown name (an empty one too) is a :class:`SweepError`."""
    if text is None:
        return GROUP_KEYS
    names = [t.strip() for t in text.split(",")]
    bad = [n for n in names if n not in GROUP_KEYS]
    if bad:
        raise SweepError(f"--groups: {', '.join(repr(b) for b in bad)} is not a group of the "
                         f"study; the groups are {', '.join(GROUP_KEYS)}")
    return tuple(k for k in GROUP_KEYS if k in names)


def repo_cases() -> Path:
    return repo.CASES


def _timing(out: Path, wall: float, runs_here: int, started: float) -> dict[str, Any]:
    """``DIR/timing.json``: this invocation's wall time, and the sum over invocations
    (a resumed study adds up)."""
    path = out / "timing.json"
    try:
        old = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        old = {"invocations": []}
    old["invocations"].append({"started": time.strftime("%Y-%m-%dT%H:%M:%S%z",
                                                        time.localtime(started)),
                               "wall_time_s": wall, "runs_run": runs_here})
    old["total_wall_time_s"] = sum(i["wall_time_s"] for i in old["invocations"])
    path.write_text(json.dumps(old, indent=2) + "\n", encoding="utf-8")
    return old


def ensemble(sweep: Sweep, n: int) -> Sweep:
    """``sweep`` on the meshes ``mesh.seed`` = 1 .. ``n``: its axes with ``realisation``
    last (a single case becomes a one-axis sweep of its own name). Seed 0, the mesh the
    single-mesh study used, is left out, so that every mesh of an ensemble is drawn by the
    same process (docs/convergence/mesh_realisations.md)."""
    if n < 1:
        raise SweepError(f"--realisations must be at least 1, not {n}")
    if any(a.key == SEED_KEY or a.name == REALISATION for a in sweep.axes):
        raise SweepError(f"{sweep.source}: has an axis over {SEED_KEY} already")
    values = tuple(range(1, n + 1))
    axis = Axis(SEED_KEY, REALISATION, values)
    if sweep.axes:
        doc = tomlkit.parse(sweep.file_text())
    else:
        doc = tomlkit.document()
        doc.add(tomlkit.comment(f"{sweep.source.name} on {n} meshes, made by "
                                "`python -m fdem_analysis paper --realisations`"))
        doc["name"] = sweep.name
        doc["title"] = sweep.title
        doc["base"] = str(sweep.base)
        doc["axes"] = tomlkit.table()
    doc["axes"][SEED_KEY] = {"name": REALISATION, "values": list(values)}
    return dataclasses.replace(sweep, axes=[*sweep.axes, axis], text=tomlkit.dumps(doc))


def _intro(notes: Path | None) -> list[str]:
    """The introduction of a coalescence-only report: the notes file's text, if any."""
    if notes is None or not notes.is_file():
        return []
    return [notes.read_text(encoding="utf-8").strip()]


def main(args: argparse.Namespace, opts: ClusterOptions) -> int:
    """The ``paper`` command; returns the exit code."""
    t0 = time.time()
    cases = args.cases or repo_cases()
    out: Path = args.out
    groups = []
    n_real = getattr(args, "realisations", None)
    wanted = select_groups(getattr(args, "groups", None))
    if n_real is None and wanted != GROUP_KEYS:
        raise SweepError("--groups needs --realisations: the single-mesh report is of the "
                         "whole study")
    for key, rel, folder in GROUPS:
        if key not in wanted:
            continue
        sweep = load_sweep(cases / rel)
        where = out / folder
        if n_real is not None:
            # the calibration cases become sweeps of their own: one folder each
            where = where if sweep.axes else where / key
            sweep = ensemble(sweep, n_real)
        groups.append((key, sweep, where))
    binary = args.fdem or default_binary()
    with SweepLock(out):
        for key, sweep, folder in groups:
            if sweep.axes:
                prepare_folder(sweep, folder)
        # the costliest runs first, so that the longest do not come last
        records = run_sweeps([(s, f) for _, s, f in groups], opts, binary=binary,
                             element_size=args.element_size, priority=run_cost)
        by_group: dict[str, list[dict[str, Any]]] = {}
        k = 0
        for key, sweep, _ in groups:
            n = len(sweep.points())
            by_group[key] = records[k:k + n]
            k += n
        for key, sweep, folder in groups:
            if sweep.axes:
                write_sweep_outputs(sweep, by_group[key], folder)
        runs_here = sum(1 for r in records if r.get("status") == "done" and not r.get("reused"))

        if n_real is not None:
            write_ensemble_report(
                out, {key: (sweep, folder, by_group[key]) for key, sweep, folder in groups},
                groups_run=None if wanted == GROUP_KEYS else wanted,
                timing=lambda: _timing(out, time.time() - t0, runs_here, t0), dpi=args.dpi,
                notes=args.notes, publish=args.publish, element_size=args.element_size,
                threads_per_run=opts.threads_per_run, started=t0,
                workers=None if opts.scheduler else opts.local_workers())
            print_failures(records)
            return 1 if failed_runs(records) else 0
        if args.coalescence_only:
            write_coalescence_report(
                out, {key: (sweep, folder, by_group[key]) for key, sweep, folder in groups},
                dpi=args.dpi, element_size=args.element_size, publish=args.publish,
                intro=_intro(args.notes))
            print_failures(records)
            return 1 if failed_runs(records) else 0
        write_report(out, {key: (sweep, folder, by_group[key]) for key, sweep, folder in groups},
                     timing=lambda: _timing(out, time.time() - t0, runs_here, t0), dpi=args.dpi, notes=args.notes, publish=args.publish,
                     element_size=args.element_size, threads_per_run=opts.threads_per_run,
                     started=t0, workers=None if opts.scheduler else opts.local_workers())
    print_failures(records)
    return 1 if failed_runs(records) else 0
