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

Resumable like a sweep: finished runs are not run again. Each finished run leaves its
digest (``digest.npz``, :mod:`fdem_analysis.core.digest`) in its folder.

With ``--rebuild DIGESTS`` nothing is run: the study tree of digests ``DIGESTS`` (as
``python -m fdem_analysis digest STUDY --to DIGESTS`` writes it, with its ``study.json``
and ``timing.json``) is copied into DIR and the report is written from it, the same as
from the run folders; a run that has no digest there is reported missing.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import shutil
import sys
import time
from pathlib import Path
from typing import Any

import tomlkit

from ..core import repo
from ..plot.sweepplots import REALISATION
from ..sweeps.runner import (ClusterOptions, SweepLock, default_binary, finished_records,
                             run_sweeps)
from ..sweeps.sweepfile import Axis, Sweep, SweepError, load_sweep
from .ensemble_report import write_ensemble_report
from .report import write_coalescence_report, write_report
from .study import (prepare_folder, print_failures, run_cost,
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


def copy_digests(src: Path, out: Path) -> None:
    """Copy the study tree of digests ``src`` into ``out`` (the files of each folder;
    what ``out`` holds besides is kept)."""
    if not src.is_dir():
        raise SweepError(f"--rebuild: {src} is not a folder of run digests")
    if src.resolve() == out.resolve():
        return
    for path in sorted(src.rglob("*")):
        if path.is_file():
            dst = out / path.relative_to(src)
            dst.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(path, dst)


def _read_timing(out: Path) -> dict[str, Any]:
    """The study's ``timing.json`` as the runs left it (a rebuild adds no invocation)."""
    try:
        return json.loads((out / "timing.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {"invocations": [], "total_wall_time_s": None}


def _cluster_of(out: Path, workers: int | None, threads: int) -> tuple[int | None, int]:
    """The workers and threads per run of the study in ``out`` (its ``study.json``'s
    ``cluster``), else the given ones."""
    try:
        c = json.loads((out / "study.json").read_text(encoding="utf-8")).get("cluster") or {}
    except (OSError, ValueError, AttributeError):
        c = {}
    return c.get("workers", workers), int(c.get("threads_per_run") or threads)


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
    rebuild = getattr(args, "rebuild", None)
    if rebuild is not None:
        copy_digests(rebuild, out)
    with SweepLock(out):
        for key, sweep, folder in groups:
            if sweep.axes:
                prepare_folder(sweep, folder)
        if rebuild is not None:
            records = finished_records([(s, f) for _, s, f in groups], args.element_size)
        else:  # the costliest runs first, so that the longest do not come last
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
        timing = ((lambda: _read_timing(out)) if rebuild is not None
                  else (lambda: _timing(out, time.time() - t0, runs_here, t0)))

        workers = None if opts.scheduler else opts.local_workers()
        threads = opts.threads_per_run
        if rebuild is not None:  # the cluster the runs had, as the study recorded it
            workers, threads = _cluster_of(out, workers, threads)
        if n_real is not None:
            write_ensemble_report(
                out, {key: (sweep, folder, by_group[key]) for key, sweep, folder in groups},
                groups_run=None if wanted == GROUP_KEYS else wanted,
                timing=timing, dpi=args.dpi, notes=args.notes, publish=args.publish,
                element_size=args.element_size, threads_per_run=threads, started=t0,
                workers=workers)
            return _exit(records, rebuild is not None)
        if args.coalescence_only:
            write_coalescence_report(
                out, {key: (sweep, folder, by_group[key]) for key, sweep, folder in groups},
                dpi=args.dpi, element_size=args.element_size, publish=args.publish,
                intro=_intro(args.notes))
            return _exit(records, rebuild is not None)
        write_report(out, {key: (sweep, folder, by_group[key]) for key, sweep, folder in groups},
                     timing=timing, dpi=args.dpi, notes=args.notes, publish=args.publish,
                     element_size=args.element_size, threads_per_run=opts.threads_per_run,
                     started=t0, workers=workers)
    return _exit(records, rebuild is not None)


def _exit(records: list[dict[str, Any]], rebuild: bool) -> int:
    """Name the failed runs (and, in a rebuild, those without a digest); the exit code:
    1 when a run failed, 0 otherwise (a rebuild of part of a study is not a failure)."""
    missing = [r for r in records if r.get("status") == "missing"]
    if rebuild and missing:
        print(f"[paper] {len(missing)} of {len(records)} runs have no digest, and the "
              "report says so:", file=sys.stderr)
        for r in missing:
            print(f"  {r.get('sweep')}/{r.get('name')}", file=sys.stderr)
    failed = [r for r in records if r.get("status") not in ("done", "missing")]
    print_failures(failed)
    return 1 if failed or (missing and not rebuild) else 0
