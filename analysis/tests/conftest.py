"""Session fixtures: real result files made by running the fdem binary.

The binary is ``$FDEM_BIN`` or ``<repo>/target/release/fdem``; without it (or if it
writes no ``result.nc``) the tests that need result files are skipped with the reason.
The runs are coarse (a few seconds each): a Brazilian disc at h = 2.5 mm and two
30 x 60 mm UCS specimens with one flaw at 45 and 75 degrees (``tests/cases/``); besides,
a Brazilian disc at h = 5 mm with only the damage and broken fields, and a UCS run
killed half-way. Under pytest-xdist the first worker that needs a run makes it and the
others read the same files (:func:`shared_folder`), so each run is made once per session.
"""

from __future__ import annotations

import fcntl
import os
import shutil
import signal
import subprocess
import time
from collections.abc import Callable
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


def _command(case: Path, out: Path, *extra: str) -> list[str]:
    binary = fdem_binary()
    if not binary.is_file():
        pytest.skip(f"no fdem binary at {binary}: build it (cargo build --release) or set FDEM_BIN")
    return [str(binary), "run", str(case), "--out", str(out), "--quiet", *extra]


def _result(out: Path) -> Path:
    result = out / "result.nc"
    if not result.is_file():
        pytest.skip(f"{fdem_binary()} wrote no result.nc (built before the NetCDF writer?)")
    return result


def run_fdem(case: Path, out: Path, *extra: str) -> Path:
    """Run ``fdem run CASE --out OUT --quiet EXTRA...``; returns OUT/result.nc."""
    cmd = _command(case, out, *extra)
    t0 = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    if p.returncode != 0:
        pytest.fail(f"{' '.join(cmd)} failed ({p.returncode}):\n{p.stdout}\n{p.stderr}")
    print(f"fdem run {case.name} {' '.join(extra)}: {time.perf_counter() - t0:.1f} s")
    return _result(out)


def shared_folder(factory: pytest.TempPathFactory, name: str,
                  make: Callable[[Path], None]) -> Path:
    """The folder ``name`` filled by ``make(folder)`` once per test session. Under
    pytest-xdist the workers share it: the first to ask makes it under a lock, in the base
    folder common to the session's workers, and the others wait and reuse it (the tests
    only read it). A ``make`` that fails leaves no mark, and the next worker tries anew."""
    if os.environ.get("PYTEST_XDIST_WORKER") is None:
        folder = factory.mktemp(name)
        make(folder)
        return folder
    root = factory.getbasetemp().parent
    folder, done = root / f"shared-{name}", root / f"shared-{name}.done"
    with open(root / f"shared-{name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not done.is_file():
            shutil.rmtree(folder, ignore_errors=True)
            folder.mkdir()
            make(folder)
            done.touch()
    return folder


@pytest.fixture(scope="session")
def run_dirs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """name -> folder of a finished run (result.nc, summary.json, series.csv)."""
    def make(root: Path) -> None:
        for name, (case, extra) in RUNS.items():
            run_fdem(case, root / name, *extra)

    root = shared_folder(tmp_path_factory, "runs", make)
    return {name: _result(root / name).parent for name in RUNS}


@pytest.fixture(scope="session", params=sorted(RUNS))
def run_dir(request: pytest.FixtureRequest, run_dirs: dict[str, Path]) -> Path:
    """Each run's folder in turn."""
    return run_dirs[request.param]


@pytest.fixture(scope="session")
def result_path(run_dir: Path) -> Path:
    """Each run's result.nc in turn."""
    return run_dir / "result.nc"


@pytest.fixture(scope="session")
def few_fields_result(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """result.nc of a coarse Brazilian disc whose frames hold only damage and broken."""
    case = REPO / "cases" / "brazilian.toml"

    def make(out: Path) -> None:
        run_fdem(case, out, "--element-size", "5e-3", "--fields", "damage,broken")

    return _result(shared_folder(tmp_path_factory, "few_fields", make))


@pytest.fixture(scope="session")
def killed_result(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """result.nc of the 45-degree UCS run killed (SIGKILL) once it has written about 250
    series rows (a dozen frames at the automatic intervals), before its peak."""
    out = tmp_path_factory.mktemp("killed")
    cmd = _command(CASES / "ucs_flaw_45.toml", out)
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    series = out / "series.csv"
    deadline = time.monotonic() + 120
    try:
        while proc.poll() is None and time.monotonic() < deadline:
            if series.is_file() and series.read_text().count("\n") > 250:
                break
            time.sleep(0.05)
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGKILL)
        proc.wait()
    if proc.returncode != -signal.SIGKILL:
        pytest.fail(f"the run was to be killed but ended with {proc.returncode}")
    return _result(out)


#: The test files that take longest (minutes of real SLURM jobs), handed out first: with
#: ``-n 2 --dist loadfile`` a long file given out last would run alone at the end.
LONG_FILES = ("test_slurm.py",)


def pytest_collection_modifyitems(session, config, items):  # noqa: ANN001, ARG001
    items.sort(key=lambda item: item.path.name not in LONG_FILES)  # stable: else as is
