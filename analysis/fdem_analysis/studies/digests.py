"""The ``digest`` command: the digest of every finished run under some folders, and a
study tree of digests to commit.

``python -m fdem_analysis digest STUDY --to DIGESTS`` walks ``STUDY`` (a run folder, a
sweep folder or a whole ``paper`` study), writes each finished run's ``digest.npz`` beside
its ``result.nc`` where it is missing or older than the run
(:func:`fdem_analysis.core.digest.write_digest`), and copies the digest files with the
``sweep.toml``, ``study.json`` and ``timing.json`` met on the way into ``DIGESTS`` at the
same relative paths: a tree that ``paper --rebuild DIGESTS`` reports from, and that is
small enough to commit (about 100 KB a 1 mm run). Run it again as more runs finish: each
run is digested once, and the tree grows by the new ones (a consistent subset each time).
"""

from __future__ import annotations

import argparse
import json
import shutil
import tomllib
from collections.abc import Iterator
from pathlib import Path

from ..core.digest import DIGEST, TEXT_FILES, DigestError, digest_fields, write_digest
from ..sweeps.sweepfile import SweepError, parse_axis
from ..sweeps.task import FINISHED_REASONS, RUN_RECORD

#: The study's own files copied into the tree beside the runs.
STUDY_FILES = ("sweep.toml", "study.json", "timing.json")


def finished(folder: Path) -> bool:
    """Whether ``folder`` holds a finished run (``result.nc``, ``case.toml`` and a
    ``summary.json`` with a finished ``stop_reason``)."""
    if not (folder / "result.nc").is_file() or not (folder / "case.toml").is_file():
        return False
    try:
        s = json.loads((folder / "summary.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    return s.get("stop_reason") in FINISHED_REASONS


def run_folders(root: Path) -> Iterator[Path]:
    """The run folders at or under ``root`` (a folder with a ``case.toml``), sorted."""
    if (root / "case.toml").is_file():
        yield root
        return
    for p in sorted(root.rglob("case.toml")):
        yield p.parent


def up_to_date(folder: Path) -> bool:
    dig = folder / DIGEST
    return dig.is_file() and dig.stat().st_mtime >= (folder / "result.nc").stat().st_mtime


def _record_commit(folder: Path, commit: str | None) -> dict:
    """The run's ``sweep_run.json`` (empty without), with ``solver_commit`` set to
    ``commit`` where it had none (and written back)."""
    path = folder / RUN_RECORD
    try:
        rec = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        rec = {}
    if commit and not rec.get("solver_commit") and path.is_file():
        rec["solver_commit"] = commit
        path.write_text(json.dumps(rec, indent=2) + "\n", encoding="utf-8")
    return rec


def sweep_alphas(folder: Path) -> list[float]:
    """The flaw angles of the sweep a run folder belongs to, in the order of its axis:
    from the sweep folder's ``sweep.toml`` (the whole sweep, whatever has finished),
    else from the sibling runs' ``sweep_run.json``."""
    try:
        doc = tomllib.loads((folder.parent / "sweep.toml").read_text(encoding="utf-8"))
        for key, spec in (doc.get("axes") or {}).items():
            axis = parse_axis(folder.parent / "sweep.toml", key, spec)
            if axis.name == "alpha_deg":
                return [float(v) for v in axis.values]
    except (OSError, ValueError, SweepError, TypeError):
        pass
    out = set()
    for rec_path in folder.parent.glob(f"*/{RUN_RECORD}"):
        try:
            a = json.loads(rec_path.read_text(encoding="utf-8")).get("coords", {}).get(
                "alpha_deg")
        except (OSError, ValueError, AttributeError):
            continue
        if a is not None:
            out.add(float(a))
    return sorted(out)


def digest_folder(folder: Path, fields: str, commit: str | None, force: bool) -> Path | None:
    """Digest the run in ``folder`` when it is finished (and its digest is not up to
    date, unless ``force``); returns the digest's path, None for an unfinished run.
    ``fields="auto"``: as a sweep's digest keeps them (:func:`digest_fields`, with the
    sweep's angles from the sibling runs)."""
    if not finished(folder):
        return (folder / DIGEST) if (folder / DIGEST).is_file() else None
    rec = _record_commit(folder, commit)
    coords = rec.get("coords") or {}
    how = digest_fields(coords, sweep_alphas(folder)) if fields == "auto" else fields
    if force or not up_to_date(folder):
        write_digest(folder, fields=how, commit=commit)  # type: ignore[arg-type]
    return folder / DIGEST


def copy_digest(folder: Path, root: Path, to: Path) -> Path:
    """Copy the digest files of ``folder`` into ``to`` at its path under ``root``."""
    dst = to / folder.relative_to(root)
    dst.mkdir(parents=True, exist_ok=True)
    for name in (*TEXT_FILES, DIGEST):
        if (folder / name).is_file():
            shutil.copy2(folder / name, dst / name)
    return dst


def copy_study_files(root: Path, to: Path) -> None:
    """The sweep files, ``study.json`` and ``timing.json`` under ``root`` into ``to``."""
    for name in STUDY_FILES:
        for p in sorted(root.rglob(name)):
            if (p.parent / "case.toml").is_file():
                continue  # a run folder's own files are the digest's
            dst = to / p.relative_to(root)
            dst.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(p, dst)


def main(args: argparse.Namespace) -> int:
    """The ``digest`` command; returns the exit code."""
    commit = args.solver_commit
    n_done = n_wait = 0
    size = 0
    for root in args.folders:
        if not root.is_dir():
            raise DigestError(f"{root}: no such folder")
        for folder in run_folders(root):
            try:
                path = digest_folder(folder, args.fields, commit, args.force)
            except DigestError as e:
                raise DigestError(f"{folder}: {e}") from e
            if path is None:
                n_wait += 1
                print(f"[digest] {folder}: not finished", flush=True)
                continue
            n_done += 1
            size += path.stat().st_size
            print(f"[digest] {path} ({path.stat().st_size / 1024:.0f} KiB)", flush=True)
            if args.to is not None:
                copy_digest(folder, root if root != folder else folder.parent, args.to)
        if args.to is not None and root.is_dir() and not (root / "case.toml").is_file():
            copy_study_files(root, args.to)
    mean = size / n_done / 1024 if n_done else 0.0
    print(f"[digest] {n_done} run(s) digested ({mean:.0f} KiB a run), {n_wait} not "
          "finished", flush=True)
    return 0
