"""Session fixtures: real result files made by running the fdem binary.

The binary is ``$FDEM_BIN`` or ``<repo>/target/release/fdem``; without it (or if it
writes no ``result.nc``) the tests that need result files are skipped with the reason.
The runs are coarse (a few seconds each): a Brazilian disc at h = 2.5 mm and two
30 x 60 mm UCS specimens with one flaw at 45 and 75 degrees (``tests/cases/``).
"""

from __future__ import annotations

import os
import subprocess
import time
from pathlib import Path

import pytest

ANALYSIS = Path(__file__).resolve().parents[1]
REPO = ANALYSIS.parent
CASES = Path(__file__).resolve().parent / "cases"

#: name -> the arguments of ``fdem run`` after the case file
RUNS: dict[str, tuple[Path, tuple[str, ...]]] = {
    "brazilian": (REPO / "cases" / "brazilian.toml", ("--element-size", "2.5e-3")),
    "flaw45": (CASES / "ucs_flaw_45.toml", ()),
    "flaw75": (CASES / "ucs_flaw_75.toml", ()),
}


def fdem_binary() -> Path:
    """``$FDEM_BIN`` or the repository's release build."""
    env = os.environ.get("FDEM_BIN")
    return Path(env) if env else REPO / "target" / "release" / "fdem"


def run_fdem(case: Path, out: Path, *extra: str) -> Path:
    """Run ``fdem run CASE --out OUT --quiet EXTRA...``; returns OUT/result.nc."""
    binary = fdem_binary()
    if not binary.is_file():
        pytest.skip(f"no fdem binary at {binary}: build it (cargo build --release) or set FDEM_BIN")
    cmd = [str(binary), "run", str(case), "--out", str(out), "--quiet", *extra]
    t0 = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    if p.returncode != 0:
        pytest.fail(f"{' '.join(cmd)} failed ({p.returncode}):\n{p.stdout}\n{p.stderr}")
    result = out / "result.nc"
    if not result.is_file():
        pytest.skip(f"{binary} wrote no result.nc (built before the NetCDF writer?)")
    print(f"fdem run {case.name} {' '.join(extra)}: {time.perf_counter() - t0:.1f} s")
    return result


@pytest.fixture(scope="session")
def run_dirs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """name -> folder of a finished run (result.nc, summary.json, series.csv)."""
    root = tmp_path_factory.mktemp("runs")
    out = {}
    for name, (case, extra) in RUNS.items():
        out[name] = run_fdem(case, root / name, *extra).parent
    return out


@pytest.fixture(scope="session", params=sorted(RUNS))
def run_dir(request: pytest.FixtureRequest, run_dirs: dict[str, Path]) -> Path:
    """Each run's folder in turn."""
    return run_dirs[request.param]


@pytest.fixture(scope="session")
def result_path(run_dir: Path) -> Path:
    """Each run's result.nc in turn."""
    return run_dir / "result.nc"
