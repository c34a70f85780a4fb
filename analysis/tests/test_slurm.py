"""The sweep runner on a real SLURM (``--cluster slurm``, dask-jobqueue): a one-node
cluster on this machine that the tests start and stop themselves
(``scripts/slurm-local.sh``; it needs root, which the test command has).

* three runs on SLURM jobs: ``sweep.nc`` equals the same sweep's on a LocalCluster, the
  jobs are in ``squeue`` while it runs and gone after it;
* a job that ends before its worker connects is replaced; jobs that all do end the sweep
  with a named error;
* jobs with a walltime shorter than one run, one of them also ``scancel``-ed in the middle
  of its run: every run is stopped with a checkpoint, resumed in a later job, and ends
  with the same bits as on a LocalCluster;
* bad input named: no SLURM reachable, a partition that does not exist, a walltime not
  longer than the checkpoint interval;
* nothing of the cluster is left running.
"""

from __future__ import annotations

import json
import os
import shutil
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from fdem_analysis.sweeps.sweepdata import open_sweep

REPO = Path(__file__).resolve().parents[2]
CASES = Path(__file__).resolve().parent / "cases"
SCRIPT = REPO / "scripts" / "slurm-local.sh"
PY = sys.executable
#: the sweep.nc variables that must be equal bit for bit (not the wall-clock ones)
EQUAL = ("peak_axial_stress", "axial_strain_at_peak", "youngs_modulus", "broken_by_stage",
         "axial_stress", "crack_length_tensile", "crack_length_shear", "steps", "end_time",
         "energy_balance_error", "fragments", "triangles")


def fdem_binary() -> str:
    b = Path(os.environ.get("FDEM_BIN") or REPO / "target" / "release" / "fdem")
    if not b.is_file():
        pytest.skip(f"no fdem binary at {b}")
    return str(b)


def _free_ports(n: int) -> list[int]:
    socks, ports = [], []
    for _ in range(n):
        s = socket.socket()
        s.bind(("127.0.0.1", 0))
        socks.append(s)
        ports.append(int(s.getsockname()[1]))
    for s in socks:
        s.close()
    return ports


@pytest.fixture(scope="module")
def slurm(tmp_path_factory: pytest.TempPathFactory) -> dict[str, str]:
    """A one-node SLURM of this machine: the environment to reach it."""
    if os.geteuid() != 0:
        pytest.skip("the local SLURM needs root (slurmd starts the jobs as their users)")
    d = tmp_path_factory.mktemp("slurm")
    os.chmod(d, 0o755)
    ports = _free_ports(2)
    env = {**os.environ, "FDEM_SLURM_DIR": str(d), "FDEM_SLURM_PORTS": f"{ports[0]},{ports[1]}"}
    p = subprocess.run([str(SCRIPT), "start"], capture_output=True, text=True, env=env,
                       timeout=600)
    assert p.returncode == 0, p.stdout + p.stderr
    env["SLURM_CONF"] = str(d / "slurm.conf")
    pids = {n: int((d / f"{n}.pid").read_text()) for n in ("munged", "slurmctld", "slurmd")}
    try:
        yield env
    finally:
        p = subprocess.run([str(SCRIPT), "stop"], capture_output=True, text=True, env=env,
                           timeout=120)
        assert p.returncode == 0, p.stdout + p.stderr
        for name, pid in pids.items():  # nothing of it is left running
            with pytest.raises(ProcessLookupError):
                os.kill(pid, 0)
            assert not (d / f"{name}.pid").exists()


def _squeue(env: dict[str, str], check: bool = True) -> list[str] | None:
    """squeue's ``id name state`` lines; a failed squeue fails the test, or with ``check``
    False gives None."""
    p = subprocess.run(["squeue", "-h", "-o", "%i %j %T"], capture_output=True, text=True,
                       env=env, timeout=30)
    if p.returncode != 0 and not check:
        return None
    assert p.returncode == 0, p.stderr
    return [line for line in p.stdout.splitlines() if line.strip()]


def _gone(env: dict[str, str], timeout: float = 60.0) -> list[str]:
    """The sweep's jobs still in squeue after ``timeout`` s (a cancelled job passes
    through COMPLETING while SLURM stops its processes: KillWait is 10 s here)."""
    deadline = time.monotonic() + timeout
    while True:
        left = [j for j in _squeue(env) if "fdem-sweep" in j]
        if not left or time.monotonic() > deadline:
            return left
        time.sleep(0.5)


def _sweep_cmd(sweep: Path, out: Path, *extra: str) -> list[str]:
    return [PY, "-m", "fdem_analysis", "sweep", str(sweep), "-o", str(out), "--no-report",
            "--fdem", fdem_binary(), *extra]


def _sweep(sweep: Path, out: Path, env: dict[str, str] | None, *extra: str,
           timeout: float = 900) -> subprocess.CompletedProcess[str]:
    return subprocess.run(_sweep_cmd(sweep, out, *extra), capture_output=True, text=True,
                          timeout=timeout, cwd=REPO, env=env)


def _assert_same(a_dir: Path, b_dir: Path) -> None:
    a, b = open_sweep(a_dir / "sweep.nc"), open_sweep(b_dir / "sweep.nc")
    for name in EQUAL:
        np.testing.assert_array_equal(a[name].values, b[name].values, err_msg=name)
    assert list(a["status"].values) == list(b["status"].values)


@pytest.fixture(scope="module")
def local_three(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """sweep_three_angles.toml on a LocalCluster: the reference."""
    local = tmp_path_factory.mktemp("local_three")
    p = _sweep(CASES / "sweep_three_angles.toml", local, None, "--workers", "2")
    assert p.returncode == 0, p.stdout + p.stderr
    return local


def test_slurm_sweep_equals_local(slurm: dict[str, str], local_three: Path,
                                  tmp_path: Path) -> None:
    sweep = CASES / "sweep_three_angles.toml"
    local = local_three
    seen: list[list[str]] = []
    stop = threading.Event()

    def watch() -> None:
        while not stop.is_set():
            seen.append(_squeue(slurm))
            time.sleep(0.5)

    t = threading.Thread(target=watch, daemon=True)
    t.start()
    out = tmp_path / "slurm"
    try:
        p = _sweep(sweep, out, slurm, "--cluster", "slurm", "--slurm-walltime", "10",
                   "--checkpoint-every", "1m", "--slurm-log-directory", str(tmp_path / "logs"))
    finally:
        stop.set()
        t.join()
    assert p.returncode == 0, p.stdout + p.stderr
    assert "SLURM, up to 3 job(s)" in p.stdout
    # the jobs were in the queue while it ran, and are gone after it
    jobs = {line.split()[0] for snap in seen for line in snap if "fdem-sweep" in line}
    assert jobs, "no fdem-sweep job was ever in squeue"
    assert not _gone(slurm)
    _assert_same(local, out)
    table = json.loads((out / "sweep_table.json").read_text())
    assert [r["status"] for r in table] == ["done"] * 3


def _prologue(path: Path, *lines: str) -> Path:
    """A dask-jobqueue config file whose job scripts run ``lines`` before the worker."""
    path.write_text("jobqueue:\n  slurm:\n    job-script-prologue:\n"
                    + "".join(f"      - {json.dumps(line)}\n" for line in lines))
    return path


def test_a_job_lost_before_its_worker_connects_is_replaced(slurm: dict[str, str],
                                                           local_three: Path,
                                                           tmp_path: Path) -> None:
    """The sweep's one job ends before its worker starts (its script exits, as a node or a
    module that fails would): the cluster would count it forever and submit no other. The
    sweep's watch finds it gone from squeue, a new job is submitted, and the sweep ends
    equal to the LocalCluster's."""
    marker = tmp_path / "first-job"
    config = _prologue(tmp_path / "jobqueue.yaml",
                       f"mkdir {marker} 2>/dev/null && echo 'first job: exits' >&2 && exit 3")
    out = tmp_path / "slurm"
    p = _sweep(CASES / "sweep_three_angles.toml", out, slurm, "--cluster", "slurm",
               "--slurm-walltime", "10", "--slurm-max-jobs", "1", "--slurm-config",
               str(config), "--slurm-log-directory", str(tmp_path / "logs"), timeout=600)
    assert p.returncode == 0, p.stdout + p.stderr
    assert marker.is_dir()  # the first job ran its prologue and exited
    assert "ended before their workers connected: submitting new ones" in p.stdout, p.stdout
    assert "first job: exits" in p.stdout  # the line names its log's last line
    _assert_same(local_three, out)
    assert not _gone(slurm)


def test_jobs_that_never_connect_end_the_sweep_by_name(slurm: dict[str, str],
                                                       tmp_path: Path) -> None:
    """Every job's script fails: after a few rounds of replacements the sweep stops with
    an error that names the jobs and quotes the last one's log, instead of waiting for
    ever; nothing is left in the queue."""
    config = _prologue(tmp_path / "jobqueue.yaml",
                       "echo 'module load granite-env: no such module' >&2", "exit 3")
    out = tmp_path / "slurm"
    p = _sweep(CASES / "sweep_three_angles.toml", out, slurm, "--cluster", "slurm",
               "--slurm-walltime", "10", "--slurm-max-jobs", "2", "--slurm-config",
               str(config), "--slurm-log-directory", str(tmp_path / "logs"), timeout=600)
    assert p.returncode == 2, p.stdout + p.stderr
    assert "SLURM jobs keep ending before their dask workers connect" in p.stderr, p.stderr
    assert "in 3 rounds" in p.stderr
    assert "module load granite-env: no such module" in p.stderr
    assert not list(out.glob("alpha_deg=*/summary.json"))
    assert not _gone(slurm)


def test_walltime_and_scancel_resume_to_the_same_bits(slurm: dict[str, str],
                                                      tmp_path: Path) -> None:
    """Jobs of a 1-minute walltime, both on one core (taskset in the job's prologue, from
    a dask-jobqueue config file), each run a minute of CPU: every run is cut by its job's
    time limit, and a job is also cancelled 25 s into its run; each resumes in a new job
    and ends equal to the LocalCluster's run (made beside it on the other core, started
    once the jobs' runs have started)."""
    sweep = CASES / "sweep_long_runs.toml"
    local = tmp_path / "local"
    config = _prologue(tmp_path / "jobqueue.yaml", "taskset -pc 0 $$ > /dev/null")
    out = tmp_path / "slurm"
    log = tmp_path / "sweep.log"
    with log.open("w") as sink:
        sw = subprocess.Popen(
            _sweep_cmd(sweep, out, "--cluster", "slurm", "--slurm-walltime", "1",
                       "--checkpoint-every", "20s", "--slurm-config", str(config),
                       "--slurm-log-directory", str(tmp_path / "logs")),
            cwd=REPO, env=slurm, stdout=sink, stderr=subprocess.STDOUT, text=True)
    ref = None
    cancelled: list[str] = []
    first_run = None
    deadline = time.monotonic() + 900
    while sw.poll() is None and time.monotonic() < deadline:
        if first_run is None and any((d / "fdem.log").is_file()
                                     for d in out.glob("alpha_deg=*")):
            first_run = time.monotonic()
            # the reference, on the other core
            pin = (["taskset", "-c", "1"]
                   if shutil.which("taskset") and (os.cpu_count() or 1) > 1 else [])
            ref = subprocess.Popen([*pin, *_sweep_cmd(sweep, local, "--workers", "2")],
                                   cwd=REPO, stdout=subprocess.PIPE,
                                   stderr=subprocess.STDOUT, text=True)
        if first_run is not None and not cancelled and time.monotonic() > first_run + 25:
            jobs = [line.split()[0] for line in _squeue(slurm, check=False) or []
                    if "fdem-sweep" in line and "RUNNING" in line]
            if jobs and subprocess.run(["scancel", jobs[0]], env=slurm,
                                       timeout=30).returncode == 0:
                cancelled.append(jobs[0])
        time.sleep(0.5)
    if sw.poll() is None:
        sw.kill()
    sw.wait(timeout=60)
    p = subprocess.CompletedProcess(sw.args, sw.returncode, log.read_text(), "")
    assert ref is not None, p.stdout
    ref_out, _ = ref.communicate(timeout=900)
    assert ref.returncode == 0, ref_out
    assert p.returncode == 0, p.stdout + p.stderr
    assert cancelled, "no running job to cancel"
    _assert_same(local, out)
    table = json.loads((out / "sweep_table.json").read_text())
    assert all(r["status"] == "done" and r["resumed"] for r in table), table
    for d in out.glob("alpha_deg=*"):
        log = (d / "fdem.log").read_text()
        assert "--resume" in log, d  # the run went on from its checkpoint
        # the job's SIGTERM and its worker's death right after it (SIGUSR2) stop the run
        # once, with a checkpoint at that sample, never forced out before it
        assert "stop signal (SIGTERM)" in log and "second stop signal" not in log, log
        summary = json.loads((d / "summary.json").read_text())
        assert summary["stop_reason"] == "post_peak"
    assert not _gone(slurm)


def test_bad_slurm_input_is_named(slurm: dict[str, str], tmp_path: Path,
                                 monkeypatch: pytest.MonkeyPatch,
                                 capsys: pytest.CaptureFixture[str]) -> None:
    """Refused before any run, each with what is wrong (the CLI in this process)."""
    from fdem_analysis import cli

    sweep = str(CASES / "sweep_three_angles.toml")
    for k, v in slurm.items():
        monkeypatch.setenv(k, v)

    def refused(out: str, *args: str) -> str:
        code = cli.main(["sweep", sweep, "-o", str(tmp_path / out), "--no-report", "--fdem",
                         fdem_binary(), "--cluster", "slurm", *args])
        err = capsys.readouterr().err
        assert code == 2, err
        assert not list((tmp_path / out).glob("alpha_deg=*"))  # no run was started
        return err

    assert "no partition 'nope' in this SLURM (partitions: local)" in refused(
        "a", "--slurm-partition", "nope")
    assert "is not longer than the checkpoint interval" in refused(
        "b", "--slurm-walltime", "4", "--checkpoint-every", "5m")
    assert "is not below the walltime" in refused(
        "c", "--slurm-walltime", "10", "--slurm-lifetime", "15m")
    bad = tmp_path / "bad.conf"
    bad.write_text("# not a slurm.conf\n")
    monkeypatch.setenv("SLURM_CONF", str(bad))
    assert "SLURM is not reachable: `sinfo` failed" in refused("d")
    monkeypatch.setenv("PATH", str(Path(PY).parent))
    assert "no SLURM here: `sinfo` is not on PATH" in refused("e")
    with pytest.raises(SystemExit):
        cli.main(["sweep", sweep, "-o", str(tmp_path / "f"), "--cluster", "slurm",
                  "--workers", "2"])
    assert "leave out --scheduler and --workers" in capsys.readouterr().err


class _FakeJob:
    def __init__(self, job_id: str) -> None:
        self.job_id = job_id


class _FakeCluster:
    """What JobWatch reads of a SLURMCluster: its jobs, its plan, the connected workers."""

    def __init__(self) -> None:
        self.workers: dict[str, _FakeJob] = {}
        self.worker_spec: dict[str, dict[str, str]] = {}
        self.scheduler_info: dict[str, dict[str, dict[str, str]]] = {"workers": {}}
        self.n = 0

    def submit(self) -> str:
        name, self.n = f"SLURMCluster-{self.n}", self.n + 1
        self.workers[name] = _FakeJob(str(100 + self.n))
        self.worker_spec[name] = {}
        return name

    def connect(self, name: str) -> None:
        self.scheduler_info["workers"][f"tcp://{name}"] = {"name": name}

    def sync(self, fn):  # noqa: ANN001, ANN201 - the coroutine function, on a new loop
        import asyncio

        return asyncio.run(fn())

    async def _correct_state(self) -> None:  # the adaptive loop's part: drop the handles
        for name in set(self.workers) - set(self.worker_spec):
            del self.workers[name]


def test_job_watch_rounds(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    """JobWatch's rule without a SLURM: a job is lost after 2 looks without it in squeue
    (not one), a job whose worker was seen is left to dask-jobqueue, the jobs of one wave
    that SLURM clears at different looks are one round, a worker connected resets the
    count, and the third round in a row raises with the jobs and the last log's lines."""
    from fdem_analysis.sweeps import slurm as sl

    queue: list[str] = []
    monkeypatch.setattr(sl, "squeue_jobs", lambda name=sl.JOB_NAME: list(queue))
    c = _FakeCluster()
    w = sl.JobWatch(c, str(tmp_path))
    a, b = c.submit(), c.submit()
    queue[:] = [c.workers[a].job_id, c.workers[b].job_id]
    assert w.check() is None
    queue.remove(c.workers[a].job_id)  # a ended before its worker came
    assert w.check() is None  # one look: not yet
    (tmp_path / f"fdem-sweep-{c.workers[a].job_id}.err").write_text("boom: no module\n")
    line = w.check()
    assert line is not None and "101 ended before their workers connected" in line, line
    assert "boom: no module" in line
    assert a not in c.worker_spec and a not in c.workers and w.rounds == 1
    queue.clear()  # b, of the same wave, cleared later: not a second round
    w.check()
    assert w.check() is not None and w.rounds == 1 and not c.workers
    # a new wave: one connects, then ends (dask-jobqueue replaces it), the other never
    d, e = c.submit(), c.submit()
    queue[:] = [c.workers[d].job_id, c.workers[e].job_id]
    c.connect(d)
    assert w.check() is None and w.rounds == 0  # a worker connected: the count restarts
    del c.scheduler_info["workers"][f"tcp://{d}"]
    queue.clear()
    w.check()
    w.check()
    assert d in c.worker_spec  # its worker was seen: not ours to replace
    assert e not in c.worker_spec and w.rounds == 1
    for expected in (2, 3):
        c.worker_spec.pop(d, None)
        c.workers.pop(d, None)
        c.submit()
        w.check()
        if expected == 3:
            with pytest.raises(sl.SlurmError,
                               match="in 3 rounds, no worker between them") as err:
                w.check()
            # the jobs since the worker was seen, not those before it
            assert "(3 jobs, 104, 105, 106, in 3 rounds" in str(err.value), err.value
        else:
            w.check()
            assert w.rounds == expected
