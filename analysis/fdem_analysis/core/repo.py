"""Where this checkout is, seen from the package: the repository root, which holds
``cases/`` and ``target/release/fdem`` (the package lies in ``analysis/fdem_analysis/``)."""

from __future__ import annotations

from pathlib import Path

#: The repository root (this file is ``analysis/fdem_analysis/core/repo.py``).
ROOT = Path(__file__).resolve().parents[3]
#: The shipped cases and sweep files.
CASES = ROOT / "cases"
