"""Where this checkout is, seen from the package: the repository root, which holds
``cases/`` and ``target/release/fdem`` (the package lies in ``analysis/fdem_analysis/``)."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

#: The repository root (this file is ``analysis/fdem_analysis/core/repo.py``).
ROOT = Path(__file__).resolve().parents[3]
#: The shipped cases and sweep files.
CASES = ROOT / "cases"


def fdem_binary() -> str:
    """The ``fdem`` binary: ``$FDEM_BIN``, else ``target/release/fdem`` of this repository,
    else ``fdem`` on PATH."""
    env = os.environ.get("FDEM_BIN")
    if env:
        return str(Path(env).resolve())
    local = ROOT / "target" / "release" / "fdem"
    if local.is_file():
        return str(local)
    found = shutil.which("fdem")
    return found or str(local)


#: The paths whose last commit is the solver's (``src/``, the crate's manifest and lock).
SOLVER_PATHS = ("src", "Cargo.toml", "Cargo.lock")


def solver_commit() -> str:
    """The commit of the solver's sources (:data:`SOLVER_PATHS`) in this checkout, with
    ``-dirty`` when they have uncommitted changes: ``$FDEM_SOLVER_COMMIT`` when set (a
    binary built elsewhere), ``unknown`` outside a git checkout."""
    env = os.environ.get("FDEM_SOLVER_COMMIT")
    if env:
        return env
    git = ["git", "-C", str(ROOT)]
    try:
        head = subprocess.run([*git, "log", "-1", "--format=%H", "--", *SOLVER_PATHS],
                              capture_output=True, text=True, check=False, timeout=30)
        dirty = subprocess.run([*git, "status", "--porcelain", "--", *SOLVER_PATHS],
                               capture_output=True, text=True, check=False, timeout=30)
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    commit = head.stdout.strip()
    if head.returncode != 0 or not commit:
        return "unknown"
    return commit + ("-dirty" if dirty.stdout.strip() else "")
