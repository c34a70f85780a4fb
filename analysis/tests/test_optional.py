"""The optional parts are optional: without dask, dask.distributed, dask-jobqueue and fmpy
(the extras ``sweep`` and ``fmu``) the package imports, every module of it imports, a
``result.nc`` opens, its summary is the run's, ``report`` and ``coalescence`` write
their outputs, and a command that needs a missing extra says which one to install.

Each check runs in a fresh interpreter in which those packages are missing (``None`` in
``sys.modules``: an import raises ModuleNotFoundError, ``importlib.util.find_spec``
gives None, as where they are not installed), so it holds where they are installed, as
in the test environment.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ANALYSIS = Path(__file__).resolve().parents[1]
CASES = Path(__file__).resolve().parent / "cases"
#: The packages of the extras ``sweep`` and ``fmu`` (and the heavy ones they bring).
BLOCKED = ("dask", "distributed", "dask_jobqueue", "fmpy")

#: Put before the code a check runs: the blocked packages are missing, as where they are
#: not installed (``import dask`` raises ModuleNotFoundError, ``find_spec`` gives None).
BLOCKER = f"""
import sys
BLOCKED = {BLOCKED!r}
for name in BLOCKED:
    sys.modules[name] = None
"""


def without_extras(code: str, *args: str, timeout: float = 300
                   ) -> subprocess.CompletedProcess[str]:
    """Run ``code`` in a fresh interpreter that cannot import the blocked packages."""
    env = dict(os.environ, MPLBACKEND="Agg", PYTHONPATH=os.pathsep.join(
        [str(ANALYSIS), *filter(None, [os.environ.get("PYTHONPATH")])]))
    return subprocess.run([sys.executable, "-c", BLOCKER + textwrap.dedent(code), *args],
                          capture_output=True, text=True, env=env, timeout=timeout)


def cli_without_extras(*args: str | Path) -> subprocess.CompletedProcess[str]:
    """``python -m fdem_analysis ARGS`` in an interpreter without the blocked packages."""
    return without_extras("""
        import runpy, sys
        sys.argv = ["fdem_analysis", *sys.argv[1:]]
        runpy.run_module("fdem_analysis", run_name="__main__", alter_sys=True)
    """, *map(str, args))


def test_the_blocker_refuses_the_extras() -> None:
    """The check can fail: in the blocked interpreter the extras do not import."""
    p = without_extras("""
        import importlib
        for name in BLOCKED + ("distributed.client", "fmpy.fmi2"):
            try:
                importlib.import_module(name)
            except ImportError:
                continue
            raise SystemExit(f"{name} imported")
        print("refused")
    """)
    assert p.returncode == 0 and p.stdout.strip() == "refused", p.stdout + p.stderr


def test_every_module_imports_without_the_extras() -> None:
    p = without_extras("""
        import importlib, pkgutil, sys
        import fdem_analysis
        names = [m.name for m in pkgutil.walk_packages(fdem_analysis.__path__,
                                                       "fdem_analysis.")
                 if not m.name.endswith("__main__")]
        for name in names:
            importlib.import_module(name)
        loaded = sorted(n for n, m in sys.modules.items()
                        if m is not None and n.split(".")[0] in BLOCKED)
        assert not loaded, loaded
        print(len(names))
    """)
    assert p.returncode == 0, p.stdout + p.stderr
    assert int(p.stdout.strip()) >= 30  # the package's modules, every sub-package's


def test_a_result_reads_and_reports_without_the_extras(run_dirs: dict[str, Path],
                                                       tmp_path: Path) -> None:
    result = run_dirs["flaw45"] / "result.nc"
    p = without_extras("""
        import json, sys
        from fdem_analysis import open_result, rust_summary, summary
        with open_result(sys.argv[1]) as ds:
            s, rust = summary(ds), rust_summary(ds)
        print(json.dumps([s["peak_axial_stress_pa"], rust["peak_axial_stress_pa"]]))
    """, str(result))
    assert p.returncode == 0, p.stderr
    ours, runs = json.loads(p.stdout)
    assert ours == runs
    p = cli_without_extras("report", result, "-o", tmp_path / "report")
    assert p.returncode == 0, p.stderr
    assert (tmp_path / "report" / "summary.json").is_file()
    assert (tmp_path / "report" / "stress_strain.png").is_file()
    p = cli_without_extras("coalescence", result, "-o", tmp_path / "co", "--no-export")
    assert p.returncode == 0, p.stderr
    assert (tmp_path / "co" / "coalescence.json").is_file()


def test_a_sweep_without_dask_names_the_extra(tmp_path: Path) -> None:
    """A sweep with runs to make needs the runner: exit 2, the extra named, nothing run."""
    binary = os.environ.get("FDEM_BIN") or str(ANALYSIS.parent / "target" / "release" / "fdem")
    if not Path(binary).is_file():
        pytest.skip(f"no fdem binary at {binary}")
    out = tmp_path / "sweep"
    p = cli_without_extras("sweep", CASES / "sweep_two_angles.toml", "-o", out, "--fdem",
                           binary, "--workers", "1")
    assert p.returncode == 2, p.stdout + p.stderr
    assert "the sweep runner (dask.distributed) needs distributed" in p.stderr, p.stderr
    assert "pip install -e 'analysis[sweep]'" in p.stderr
    assert not list(out.glob("*/result.nc"))


def test_the_examples_without_fmpy_name_the_extra() -> None:
    p = subprocess.run(
        [sys.executable, "-c", BLOCKER + textwrap.dedent("""
            import runpy, sys
            sys.argv = [sys.argv[1]]
            runpy.run_path(sys.argv[0], run_name="__main__")
        """), str(ANALYSIS / "examples" / "constant_velocity.py")],
        capture_output=True, text=True, timeout=120, env=dict(os.environ, MPLBACKEND="Agg"))
    assert p.returncode == 2, p.stdout + p.stderr
    assert "needs fmpy" in p.stderr and "analysis[fmu]" in p.stderr, p.stderr
