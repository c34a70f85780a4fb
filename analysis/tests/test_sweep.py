"""The sweep runner on real dask clusters and real fdem runs (5 mm, small specimens).

* two angles on a LocalCluster of 2 workers, and the same on a scheduler and two workers
  started here as separate processes (``dask scheduler``, ``dask worker``): the same
  summaries both ways, ``sweep.nc`` read back, the figures written;
* resume: a sweep killed after its first run finishes only the rest, and leaves the
  finished run's files untouched;
* a bad entry (an angle whose flaw leaves the specimen) is recorded with the case error,
  the others finish, the command exits non-zero naming it;
* the sweep file's parser and the case edits, without runs.
"""

from __future__ import annotations

import hashlib
import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import tomllib
import xarray as xr

from fdem_analysis import cli
from fdem_analysis.sweeps.sweepfile import SweepError, format_value, load_sweep, parse_key
from fdem_analysis.sweeps.task import same_case
from fdem_analysis.sweeps.sweepdata import open_sweep

REPO = Path(__file__).resolve().parents[2]
CASES = Path(__file__).resolve().parent / "cases"


def fdem_binary() -> Path:
    env = os.environ.get("FDEM_BIN")
    return Path(env) if env else REPO / "target" / "release" / "fdem"

SWEEP = CASES / "sweep_two_angles.toml"
PY = sys.executable
VENV_BIN = Path(PY).parent


def _need_binary() -> str:
    b = fdem_binary()
    if not b.is_file():
        pytest.skip(f"no fdem binary at {b}")
    return str(b)


def _sweep_cli(*args: str, timeout: float = 600) -> subprocess.CompletedProcess[str]:
    cmd = [PY, "-m", "fdem_analysis", "sweep", *args, "--fdem", _need_binary()]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, cwd=REPO)


def _summaries(folder: Path) -> dict[str, dict]:
    out = {}
    for d in sorted(folder.iterdir()):
        if (d / "summary.json").is_file():
            s = json.loads((d / "summary.json").read_text())
            out[d.name] = {k: s[k] for k in ("peak_axial_stress_pa", "axial_strain_at_peak",
                                            "broken_joints", "steps", "end_time_s",
                                            "stop_reason", "triangles")}
    return out


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _wait_port(port: int, timeout: float = 60) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return
        time.sleep(0.2)
    raise TimeoutError(f"no scheduler on port {port}")


@pytest.fixture(scope="module")
def local_sweep(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("sweep_local") / "two_angles"
    t0 = time.perf_counter()
    p = _sweep_cli(str(SWEEP), "-o", str(out), "--workers", "2")
    print(f"local sweep: {time.perf_counter() - t0:.1f} s\n{p.stdout}")
    assert p.returncode == 0, p.stdout + p.stderr
    return out


def test_local_cluster_sweep(local_sweep: Path) -> None:
    out = local_sweep
    # two runs, each finished, in its own folder with its case
    sums = _summaries(out)
    assert sorted(sums) == ["alpha_deg=30", "alpha_deg=90"]
    for name, s in sums.items():
        assert s["stop_reason"] == "post_peak", name
        case = tomllib.loads((out / name / "case.toml").read_text())
        assert case["geometry"]["flaws"][0]["angle_deg"] == int(name.split("=")[1])
        assert case["geometry"]["width"] == 0.03 and case["mesh"]["element_size"] == 5e-3
    # sweep.nc along alpha_deg, equal to the runs' own summaries
    ds = open_sweep(out / "sweep.nc")
    assert list(ds["alpha_deg"].values) == [30, 90]
    assert ds["peak_axial_stress"].dims == ("alpha_deg",)
    for k, a in enumerate((30, 90)):
        s = sums[f"alpha_deg={a}"]
        assert float(ds["peak_axial_stress"][k]) == s["peak_axial_stress_pa"]
        assert float(ds["axial_strain_at_peak"][k]) == s["axial_strain_at_peak"]
        for c in ("tensile", "shear", "mixed"):
            assert int(ds[f"broken_{c}"][k]) == s["broken_joints"][c]
        assert ds["status"].values[k] == "done"
        # the curve on the common strain axis passes through the peak's neighbourhood
        curve = ds["axial_stress"].isel(alpha_deg=k).values
        assert np.nanmax(curve) <= s["peak_axial_stress_pa"] * (1 + 1e-12)
        assert np.nanmax(curve) > 0.95 * s["peak_axial_stress_pa"]
        counts = ds["broken_by_stage"].isel(alpha_deg=k).sel(stage="end").values
        assert list(counts) == [s["broken_joints"][c] for c in ("tensile", "shear", "mixed")]
        assert float(ds["wall_time"][k]) > 0
    # the peak grows with the angle, as in the seed (30 vs 90 degrees)
    assert float(ds["peak_axial_stress"][1]) > float(ds["peak_axial_stress"][0])
    # xarray reads it without help, the table lists both runs
    with xr.open_dataset(out / "sweep.nc") as raw:
        assert raw.attrs["sweep_name"] == "two_angles"
        assert raw.sizes["strain"] > 100
    table = json.loads((out / "sweep_table.json").read_text())
    assert [r["status"] for r in table] == ["done", "done"]
    for name in ("stress_strain.png", "peak_stress.png", "fracture_patterns.png",
                 "damage_shares.png", "progression.png", "two_angles_coalescence.png",
                 "coalescence_stresses.png"):
        f = out / "figures" / name
        assert f.is_file() and f.stat().st_size > 10_000, name
        assert f.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # the coalescence of both runs, with the tables as CSV (no seed statements: the sweep
    # is not one of the seed's)
    text = (out / "figures" / "COALESCENCE.md").read_text()
    assert "](two_angles_coalescence.png)" in text and "seed's coalescence" not in text
    links = (out / "figures" / "two_angles_coalescence_links.csv").read_text().splitlines()
    assert links[0].startswith("alpha_deg,a,b,kind")
    assert {row.split(",")[0] for row in links[1:]} == {"30.0", "90.0"}


def test_scheduler_and_workers_as_processes(local_sweep: Path, tmp_path: Path) -> None:
    """``dask scheduler`` and two ``dask worker`` processes on 127.0.0.1: the same runs
    give the same summaries as the LocalCluster."""
    port = _free_port()
    procs = []
    env = {**os.environ, "DASK_DISTRIBUTED__WORKER__DAEMON": "False"}
    try:
        procs.append(subprocess.Popen(
            [str(VENV_BIN / "dask"), "scheduler", "--host", "127.0.0.1", "--port", str(port),
             "--no-dashboard"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            env=env))
        _wait_port(port)
        for _ in range(2):
            procs.append(subprocess.Popen(
                [str(VENV_BIN / "dask"), "worker", f"tcp://127.0.0.1:{port}", "--nthreads",
                 "1", "--no-dashboard", "--local-directory", str(tmp_path / "dask")],
                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env))
        out = tmp_path / "two_angles"
        p = _sweep_cli(str(SWEEP), "-o", str(out), "--scheduler", f"tcp://127.0.0.1:{port}")
        assert p.returncode == 0, p.stdout + p.stderr
        assert f"tcp://127.0.0.1:{port}" in p.stdout
    finally:
        for proc in reversed(procs):
            proc.terminate()
        for proc in procs:
            try:
                proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                proc.kill()
    assert _summaries(out) == _summaries(local_sweep)
    a, b = open_sweep(out / "sweep.nc"), open_sweep(local_sweep / "sweep.nc")
    for name in ("peak_axial_stress", "axial_strain_at_peak", "youngs_modulus",
                 "broken_by_stage", "axial_stress", "crack_length_tensile", "steps"):
        np.testing.assert_array_equal(a[name].values, b[name].values, err_msg=name)
    # different workers ran them: the records name the hosts' processes
    table = json.loads((out / "sweep_table.json").read_text())
    assert all(r["status"] == "done" and not r["reused"] for r in table)
    assert (out / "figures" / "fracture_patterns.png").is_file()


def _digest(folder: Path) -> dict[str, tuple[str, int]]:
    return {p.name: (hashlib.sha256(p.read_bytes()).hexdigest(), p.stat().st_mtime_ns)
            for p in sorted(folder.iterdir()) if p.is_file()}


def test_resume_after_kill(tmp_path: Path, local_sweep: Path) -> None:
    """Killed (the whole process group, SIGKILL) once its first run has finished and the
    second has a checkpoint, the sweep started again resumes the second from its
    checkpoint (the progress line says so) and leaves the first's files as they were;
    its sweep.nc is that of the sweep done in one go."""
    out = tmp_path / "two_angles"
    cmd = [PY, "-m", "fdem_analysis", "sweep", str(SWEEP), "-o", str(out), "--workers", "1",
           "--no-report", "--checkpoint-every", "0.05s", "--fdem", _need_binary()]
    proc = subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    first = second = None
    deadline = time.monotonic() + 300
    try:
        while proc.poll() is None and time.monotonic() < deadline and second is None:
            for d in out.glob("alpha_deg=*"):
                try:
                    s = json.loads((d / "summary.json").read_text())
                except (OSError, ValueError):
                    s = {}
                if s.get("stop_reason") == "post_peak" and (d / "sweep_run.json").is_file():
                    first = d
                elif first is not None and d != first and (d / "checkpoint").is_file():
                    second = d
            time.sleep(0.01)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    assert first is not None, "the first run did not finish"
    assert second is not None, "the second run wrote no checkpoint before it finished"
    assert proc.returncode == -signal.SIGKILL, "the sweep ended before it was killed"
    assert not (second / "summary.json").is_file(), \
        "the second run had finished too: nothing left to resume"
    time.sleep(0.5)  # no fdem left writing: the worker's child stopped with it
    before = _digest(first)
    time.sleep(0.5)
    assert _digest(first) == before
    p = _sweep_cli(str(SWEEP), "-o", str(out), "--workers", "1", "--no-report")
    assert p.returncode == 0, p.stdout + p.stderr
    assert "1 of 2 runs already finished: not run again" in p.stdout
    assert "1 run(s) on LocalCluster" in p.stdout
    assert f"[sweep] resume two_angles/{second.name} from its checkpoint" in p.stdout, p.stdout
    assert "--resume" in (second / "fdem.log").read_text()
    assert _digest(first) == before, "the finished run's files changed"
    table = {r["run"]: r for r in json.loads((out / "sweep_table.json").read_text())}
    assert table[second.name]["resumed"] and table[second.name]["status"] == "done"
    assert not any((d / "checkpoint").exists() for d in (first, second))
    sums = _summaries(out)
    assert sorted(sums) == ["alpha_deg=30", "alpha_deg=90"]
    assert all(s["stop_reason"] == "post_peak" for s in sums.values())
    # the same results as the sweep in one go, to the bit, but for the wall clock
    assert _summaries(out) == _summaries(local_sweep)
    a, b = open_sweep(out / "sweep.nc"), open_sweep(local_sweep / "sweep.nc")
    wall = {"wall_time", "triangle_steps_per_second", "run_folder"}
    assert set(a.data_vars) == set(b.data_vars)
    for name in a.data_vars:
        if name not in wall:
            assert a[name].equals(b[name]), name
    # a third time: nothing to run at all
    p = _sweep_cli(str(SWEEP), "-o", str(out), "--workers", "1", "--no-report")
    assert p.returncode == 0 and "2 of 2 runs already finished" in p.stdout
    assert _digest(first) == before


def test_bad_entry_recorded_others_finish(tmp_path: Path) -> None:
    """A 40 mm flaw in the 30 mm wide specimen leaves it at alpha = 0: that run fails
    with the case error, the runs at 60 and 90 degrees finish, the exit code is 1."""
    sweep = tmp_path / "bad.toml"
    sweep.write_text(
        SWEEP.read_text().replace('name = "two_angles"', 'name = "bad"')
        .replace('"geometry.flaws[0].length" = 0.010', '"geometry.flaws[0].length" = 0.040')
        .replace("values = [30, 90]", "values = [0, 60, 90]"))
    sweep.write_text(sweep.read_text().replace(
        'base = "../../../cases/single_flaw.toml"', f'base = "{REPO / "cases" / "single_flaw.toml"}"'))
    out = tmp_path / "bad"
    p = _sweep_cli(str(sweep), "-o", str(out), "--workers", "2", "--no-report")
    assert p.returncode == 1, p.stdout + p.stderr
    assert "1 run(s) failed" in p.stderr
    assert "bad/alpha_deg=0" in p.stderr and "geometry.flaws[0]" in p.stderr, p.stderr
    table = {r["run"]: r for r in json.loads((out / "sweep_table.json").read_text())}
    assert table["alpha_deg=0"]["status"] == "failed"
    assert "geometry.flaws[0]" in table["alpha_deg=0"]["error"]
    assert table["alpha_deg=60"]["status"] == table["alpha_deg=90"]["status"] == "done"
    ds = open_sweep(out / "sweep.nc")
    peaks = ds["peak_axial_stress"].values
    assert np.isnan(peaks[0]) and np.all(peaks[1:] > 1e7)
    assert "geometry.flaws[0]" in str(ds["error"].values[0])
    assert list(ds["status"].values) == ["failed", "done", "done"]
    # the failed run is tried again next time (and fails again); the others are kept
    p = _sweep_cli(str(sweep), "-o", str(out), "--workers", "1", "--no-report")
    assert p.returncode == 1 and "2 of 3 runs already finished" in p.stdout


def _fdem_pids(folder: Path) -> list[int]:
    """PIDs of the fdem processes running into ``folder``'s runs (from /proc)."""
    pids = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            args = (d / "cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        if args and args[0].endswith(b"fdem") and any(str(folder).encode() in a for a in args):
            pids.append(int(d.name))
    return pids


def _ppid(pid: int) -> int:
    stat = Path(f"/proc/{pid}/stat").read_text()
    return int(stat.rsplit(")", 1)[1].split()[1])


def test_killed_worker_is_recorded(tmp_path: Path) -> None:
    """One of two workers is killed (SIGKILL) while it runs with --retries 0: its run is
    recorded as failed (KilledWorker), its fdem dies with the worker, the other run
    finishes, and the command exits 1 naming the failed run."""
    out = tmp_path / "two_angles"
    cmd = [PY, "-m", "fdem_analysis", "sweep", str(SWEEP), "-o", str(out), "--workers", "2",
           "--retries", "0", "--no-report", "--fdem", _need_binary()]
    proc = subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True)
    victim = None
    try:
        deadline = time.monotonic() + 120
        while victim is None and proc.poll() is None and time.monotonic() < deadline:
            pids = _fdem_pids(out)
            if pids:
                victim = pids[0]
            time.sleep(0.02)
        assert victim is not None, "no fdem run started"
        worker = _ppid(victim)
        os.kill(worker, signal.SIGKILL)
        stdout, stderr = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert not Path(f"/proc/{victim}").exists() or \
        Path(f"/proc/{victim}/stat").read_text().rsplit(")", 1)[1].split()[0] == "Z", \
        "the killed worker's fdem is still running"
    assert proc.returncode == 1, stdout + stderr
    table = {r["run"]: r for r in json.loads((out / "sweep_table.json").read_text())}
    failed = [r for r in table.values() if r["status"] == "failed"]
    done = [r for r in table.values() if r["status"] == "done"]
    assert len(failed) == 1 and len(done) == 1, table
    assert "KilledWorker" in failed[0]["error"]
    assert f"two_angles/{failed[0]['run']}" in stderr and "KilledWorker" in stderr


# --- the parser and the case edits, without runs ------------------------------------------


def test_parse_key_and_format() -> None:
    assert parse_key("geometry.flaws[1].angle_deg") == ["geometry", "flaws", 1, "angle_deg"]
    assert parse_key("mesh.element_size") == ["mesh", "element_size"]
    for bad in ("geometry..x", "a[b]", "3x", "a[1"):
        with pytest.raises(ValueError):
            parse_key(bad)
    assert [format_value(v) for v in (45, 45.0, 0.5, 1e-5, [0.0, 0.01])] == \
        ["45", "45", "0.5", "1e-05", "0x0.01"]


def test_sweep_file_grid_and_cases(tmp_path: Path) -> None:
    f = tmp_path / "grid.toml"
    f.write_text(f'''
base = "{REPO / 'cases' / 'double_flaw.toml'}"
[set]
"loading.platen_friction" = 0.25
[axes]
"geometry.flaws[1].angle_deg" = {{ name = "alpha_deg", values = [15, 90] }}
"loading.platen_velocity" = [0.05, 0.1, 0.2]
''')
    sw = load_sweep(f)
    assert sw.name == "grid" and sw.shape == (2, 3)
    assert [a.name for a in sw.axes] == ["alpha_deg", "loading_platen_velocity"]
    runs = sw.runs(tmp_path / "out", element_size=2e-3)
    assert [r.name for r in runs][:2] == ["alpha_deg=15__loading_platen_velocity=0.05",
                                          "alpha_deg=15__loading_platen_velocity=0.1"]
    assert len({r.name for r in runs}) == 6
    case = tomllib.loads(runs[4].case_text)
    assert case["geometry"]["flaws"][1]["angle_deg"] == 90
    assert case["geometry"]["flaws"][0]["angle_deg"] == 0.0  # the primary is untouched
    assert case["loading"]["platen_velocity"] == 0.1
    assert case["loading"]["platen_friction"] == 0.25
    assert case["mesh"]["element_size"] == 2e-3
    assert "alpha_deg = 90" in case["title"]
    # the base's comments survive (the assumption notes), the set keys say so
    assert "ASSUMED GEOMETRY" in runs[4].case_text
    assert "set by sweep grid" in runs[4].case_text
    # the same case whatever the title and comments
    assert same_case(runs[4].case_text, runs[4].case_text.replace("# [T1]", ""))
    assert not same_case(runs[4].case_text, runs[5].case_text)


@pytest.mark.parametrize("text, message", [
    ('base = "nope.toml"', "cannot read"),
    ('base = "{base}"\nfoo = 1', "unknown key"),
    ('base = "{base}"\n[axes]\n"geometry.flaws[5].angle_deg" = [1, 2]', "index [5] out of range"),
    ('base = "{base}"\n[axes]\n"mesh.element_size" = []', "non-empty list"),
    ('base = "{base}"\n[axes]\n"mesh.element_size" = [1e-3, 1e-3]', "repeated values"),
    ('base = "{base}"\n[axes]\n"mesh.element_size" = {{ values = [1e-3], unit = "m" }}',
     "unknown field"),
    ('title = "x"', "neither a sweep file"),
    ('base = "{base}"\n[axes\n', "not valid TOML"),
])
def test_bad_sweep_files(tmp_path: Path, text: str, message: str) -> None:
    f = tmp_path / "s.toml"
    f.write_text(text.format(base=REPO / "cases" / "single_flaw.toml"))
    with pytest.raises(SweepError, match=message.replace("[", r"\[").replace("]", r"\]")):
        load_sweep(f)
    # the command names the problem and exits with 2
    rc = cli.main(["sweep", str(f), "-o", str(tmp_path / "o")])
    assert rc == 2


def test_a_folder_takes_its_sweep_extended_but_not_another(tmp_path: Path,
                                                          capsys: pytest.CaptureFixture[str]
                                                          ) -> None:
    """A sweep folder holds one sweep: the same file with more values on an axis extends
    it (the copy in the folder is replaced, the command says what was added); a changed
    [set], a dropped value or a renamed axis is another sweep and is refused."""
    from fdem_analysis.studies.study import extension, prepare_folder

    base = REPO / "cases" / "single_flaw.toml"
    head = f'base = "{base}"\n[set]\n"loading.platen_friction" = 0.25\n[axes]\n'
    v1 = head + '"geometry.flaws[0].angle_deg" = { name = "alpha_deg", values = [0, 45] }\n'
    v2 = head + ('"geometry.flaws[0].angle_deg" = { name = "alpha_deg", values = '
                 '[0, 30, 45, 60] }\n')
    assert extension(v1, v2) == ["geometry.flaws[0].angle_deg: 30, 60"]
    assert extension(v1, v1) is None and extension(v2, v1) is None  # same / a value dropped
    assert extension(v1, v2.replace("0.25", "0.5")) is None  # another [set]
    assert extension(v1, v2.replace('name = "alpha_deg"', 'name = "a"')) is None
    assert extension(v1, v2 + '"loading.platen_velocity" = [0.1]\n') is None  # a new axis
    assert extension(v1, "[axes") is None
    # the axis's default name is its name: the short form and the table are one axis
    short = head + '"mesh.element_size" = [1e-3]\n'
    table = head + ('"mesh.element_size" = { name = "mesh_element_size", values = '
                    '[1e-3, 2e-3] }\n')
    assert extension(short, table) == ["mesh.element_size: 0.002"]
    f, out = tmp_path / "s.toml", tmp_path / "out"
    f.write_text(v1)
    prepare_folder(load_sweep(f), out)
    assert (out / "sweep.toml").read_text() == v1
    f.write_text("# a comment\n" + v1)  # the same sweep: nothing to say, the copy kept
    prepare_folder(load_sweep(f), out)
    assert (out / "sweep.toml").read_text() == v1 and capsys.readouterr().out == ""
    f.write_text(v2)
    prepare_folder(load_sweep(f), out)
    assert (out / "sweep.toml").read_text() == v2
    assert "extends the sweep of" in capsys.readouterr().out
    f.write_text(v2.replace("0.25", "0.5"))
    with pytest.raises(SweepError, match="holds another sweep"):
        prepare_folder(load_sweep(f), out)
    assert (out / "sweep.toml").read_text() == v2  # the refused file changed nothing


def test_a_case_file_is_a_one_run_sweep() -> None:
    sw = load_sweep(REPO / "cases" / "ucs.toml")
    assert sw.axes == [] and sw.points() == [{}] and sw.run_name({}) == "ucs"


def test_sweep_nc_of_a_grid_with_failures(tmp_path: Path) -> None:
    """A 2 x 3 grid whose runs all failed: sweep.nc keeps the grid's shape, NaN numbers,
    the statuses and errors, and reads back through xarray."""
    from fdem_analysis.sweeps.sweepdata import combine, write_sweep_nc

    f = tmp_path / "grid.toml"
    f.write_text(f'''
base = "{REPO / 'cases' / 'single_flaw.toml'}"
[axes]
"geometry.flaws[0].angle_deg" = {{ name = "alpha_deg", values = [0, 90] }}
"loading.platen_friction" = {{ name = "mu", values = [0.0, 0.25, 0.5] }}
''')
    sw = load_sweep(f)
    records = [{"name": sw.run_name(c), "status": "failed", "error": f"boom {k}",
                "out": str(tmp_path / sw.run_name(c)), "wall_time_s": 1.5}
               for k, c in enumerate(sw.points())]
    ds = combine(sw, records, root=tmp_path)
    write_sweep_nc(ds, tmp_path / "sweep.nc")
    back = open_sweep(tmp_path / "sweep.nc")
    assert back["peak_axial_stress"].dims == ("alpha_deg", "mu")
    assert back["peak_axial_stress"].shape == (2, 3)
    assert np.isnan(back["peak_axial_stress"].values).all()
    assert (back["wall_time"].values == 1.5).all()
    assert back["error"].values[1, 2] == "boom 5"
    assert back["run_name"].values[1, 0] == "alpha_deg=90__mu=0"
    assert back["run_folder"].values[1, 0] == "alpha_deg=90__mu=0"
    assert list(back["mu"].values) == [0.0, 0.25, 0.5]
    assert json.loads(back.attrs["axes_json"])[1]["key"] == "loading.platen_friction"


def test_ensemble_sweep_statistics(tmp_path: Path) -> None:
    """Two angles on three mesh realisations each on a LocalCluster: sweep.nc has the
    realisation axis, every run another mesh; ensemble.nc's mean, sd and t interval
    equal a hand computation on the runs' summary.json; the ensemble figure is drawn."""
    from scipy import stats as sps

    out = tmp_path / "ensemble"
    p = _sweep_cli(str(CASES / "sweep_ensemble.toml"), "-o", str(out), "--workers", "2")
    assert p.returncode == 0, p.stdout + p.stderr
    ds = open_sweep(out / "sweep.nc")
    assert ds["peak_axial_stress"].dims == ("alpha_deg", "realisation")
    assert list(ds["realisation"].values) == [1, 2, 3]
    st = xr.open_dataset(out / "figures" / "ensemble.nc")
    for i, a in enumerate((30, 90)):
        peaks, meshes = [], set()
        for k in (1, 2, 3):
            s = json.loads((out / f"alpha_deg={a}__realisation={k}" / "summary.json")
                           .read_text())
            assert s["mesh_seed"] == k
            peaks.append(s["peak_axial_stress_pa"])
            meshes.add(json.dumps(s["mesh"], sort_keys=True))
        assert len(meshes) == 3, f"alpha {a}: three different meshes"
        m, sd = np.mean(peaks), np.std(peaks, ddof=1)
        hw = sps.t.ppf(0.975, 2) * sd / np.sqrt(3)
        np.testing.assert_allclose(float(st["peak_axial_stress_mean"][i]), m, rtol=1e-12)
        np.testing.assert_allclose(float(st["peak_axial_stress_sd"][i]), sd, rtol=1e-12)
        np.testing.assert_allclose(float(st["peak_axial_stress_low"][i]), m - hw, rtol=1e-12)
        np.testing.assert_allclose(float(st["peak_axial_stress_high"][i]), m + hw, rtol=1e-12)
        assert float(st["peak_axial_stress_n"][i]) == 3
    assert (out / "figures" / "peak_stress_ensemble.png").stat().st_size > 10_000
    assert (out / "figures" / "stress_strain_ensemble.png").stat().st_size > 10_000
    assert (out / "figures" / "damage_shares_ensemble.png").stat().st_size > 10_000
