"""Sweeps on a SLURM batch scheduler (``--cluster slurm``) through dask-jobqueue.

Each worker is one SLURM job that runs one ``fdem run`` at a time: one task (``-n 1``),
``--cpus-per-task`` = the run's threads, the job's memory and walltime, in a partition
and under an account. The runner scales the jobs to the sweep's runs adaptively (at most
``max_jobs`` at once; a job that ends, at its time limit, its ``--lifetime`` or by a
``scancel``, is replaced while runs are left) and cancels them at the end.

A job that ends in the middle of a run loses nothing but the minutes since its run's last
checkpoint: SLURM sends SIGTERM to every process of the job at its time limit, a
pre-emption or a ``scancel`` (and SIGKILL ``KillWait`` seconds later), so ``fdem run``
writes a checkpoint and exits resumably (exit 75, ``docs/checkpoints.md``) in a second or
two; its worker is lost, dask gives the task to another worker, and :func:`run_one
<fdem_analysis.sweeps.task.run_one>` resumes the run from its checkpoint, to the same bits.
With ``signal_lead`` the job's worker gets SIGTERM that many seconds before the limit
(``--signal=B:TERM@N``; the job script ``exec``s the worker so that the batch shell's
signal reaches it) and its run checkpoints then. ``lifetime`` (below the walltime) makes
each worker leave on its own before the limit, ``lifetime_stagger`` spreads the leaving.

The options come from the command line, else from dask's configuration (``jobqueue.slurm``
in ``~/.config/dask/jobqueue.yaml``, or the YAML file of ``config``), else the defaults
here, which suit one ``fdem run`` per worker.
"""

from __future__ import annotations

import getpass
import re
import shutil
import subprocess
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..core.optional import MissingExtraError, need

#: Defaults where neither an option nor dask's jobqueue configuration says.
DEFAULT_WALLTIME = "01:00:00"
DEFAULT_MEMORY = "4GiB"
#: a worker leaves this long before its walltime unless told otherwise (walltimes of at
#: least twice this long)
LIFETIME_MARGIN_S = 300.0
#: A run may lose several workers (a job per walltime, pre-emptions): each loss costs only
#: the minutes since its checkpoint, so the scheduler allows many.
ALLOWED_FAILURES = 100
#: The name of the sweep's jobs in ``squeue``.
JOB_NAME = "fdem-sweep"


class SlurmError(Exception):
    """A SLURM set-up that cannot work, named."""


@dataclass
class SlurmOptions:
    """The jobs of ``--cluster slurm`` (None: dask's configuration, else the default)."""

    partition: str | None = None
    account: str | None = None
    walltime: str | None = None
    memory: str | None = None
    lifetime: str | None = None
    lifetime_stagger: str | None = None
    signal_lead: int = 0
    max_jobs: int | None = None
    job_extra: list[str] = field(default_factory=list)
    interface: str | None = None
    log_directory: str | None = None
    config: Path | None = None


def parse_walltime(text: str) -> float:
    """SLURM's time formats (``minutes``, ``minutes:seconds``, ``hours:minutes:seconds``,
    ``days-hours``, ``days-hours:minutes``, ``days-hours:minutes:seconds``) in seconds."""
    t = str(text).strip()
    m = re.fullmatch(r"(?:(\d+)-)?(\d+)(?::(\d+))?(?::(\d+))?", t)
    if not m:
        raise SlurmError(f"walltime {text!r} is not a SLURM time (minutes, MM:SS, HH:MM:SS, "
                         "D-HH, D-HH:MM or D-HH:MM:SS)")
    days, a, b, c = m.groups()
    if days is not None:
        h, mi, s = int(a), int(b or 0), int(c or 0)
        return float(((int(days) * 24 + h) * 60 + mi) * 60 + s)
    if b is None:
        return float(int(a) * 60)
    if c is None:
        return float(int(a) * 60 + int(b))
    return float((int(a) * 60 + int(b)) * 60 + int(c))


def parse_duration(text: str) -> float:
    """``30s``, ``10m``, ``1.5h`` or plain seconds, in seconds (``--checkpoint-every``'s and
    dask's ``--lifetime`` form)."""
    m = re.fullmatch(r"\s*(\d+(?:\.\d*)?)\s*([smh]?)\s*", str(text))
    if not m:
        raise SlurmError(f"{text!r} is not a duration like 30s, 10m or 1h")
    return float(m.group(1)) * {"": 1, "s": 1, "m": 60, "h": 3600}[m.group(2)]


def _run(cmd: list[str], env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(cmd, capture_output=True, text=True, timeout=30, env=env,
                          check=False)


def partitions() -> list[str]:
    """The partitions ``sinfo`` shows (the default one without its ``*``); raises
    :class:`SlurmError` naming why SLURM cannot be reached."""
    if shutil.which("sinfo") is None:
        raise SlurmError("no SLURM here: `sinfo` is not on PATH (load the cluster's slurm "
                         "module, or start a local one: scripts/slurm-local.sh start)")
    try:
        p = _run(["sinfo", "-h", "-o", "%P"])
    except subprocess.TimeoutExpired:
        raise SlurmError("SLURM is not reachable: `sinfo` did not answer in 30 s") from None
    if p.returncode != 0:
        err = (p.stderr or p.stdout).strip().splitlines()
        raise SlurmError("SLURM is not reachable: `sinfo` failed: "
                         + (err[-1] if err else f"exit code {p.returncode}")
                         + " (is SLURM_CONF right? scripts/slurm-local.sh env)")
    return [line.strip().rstrip("*") for line in p.stdout.splitlines() if line.strip()]


def _need(module: str) -> Any:
    """dask's ``module`` (the extra ``sweep``); a :class:`SlurmError` naming the extra when
    it is not installed."""
    try:
        return need(module, "--cluster slurm (dask-jobqueue)")
    except MissingExtraError as e:
        raise SlurmError(str(e)) from None


def _configured(name: str) -> Any:
    return _need("dask").config.get(f"jobqueue.slurm.{name}", None)


def resolve(opts: SlurmOptions, threads: int, checkpoint_every: str | None) -> dict[str, Any]:
    """Check ``opts`` against SLURM and the runs, and return the SLURMCluster's keyword
    arguments. Raises :class:`SlurmError` naming what is wrong: no SLURM reachable, a
    partition that does not exist, a walltime that is not longer than the checkpoint
    interval (every job would end before its run checkpoints), a lifetime that is not
    below the walltime."""
    dask = _need("dask")
    if opts.config is not None:
        yaml = _need("yaml")

        try:
            data = yaml.safe_load(Path(opts.config).read_text(encoding="utf-8")) or {}
        except (OSError, yaml.YAMLError) as e:
            raise SlurmError(f"--slurm-config {opts.config}: cannot read it: {e}") from None
        if not isinstance(data, dict):
            raise SlurmError(f"--slurm-config {opts.config}: not a YAML mapping")
        dask.config.update(dask.config.config, data, priority="new")
    have = partitions()
    partition = opts.partition or _configured("queue")
    if partition is not None and partition not in have:
        raise SlurmError(f"no partition {partition!r} in this SLURM (partitions: "
                         f"{', '.join(have) or 'none'})")
    walltime = opts.walltime or _configured("walltime") or DEFAULT_WALLTIME
    wall_s = parse_walltime(walltime)
    every_s = parse_duration(checkpoint_every) if checkpoint_every is not None else 300.0
    if every_s > 0 and wall_s <= every_s:
        raise SlurmError(f"the walltime {walltime} ({wall_s:.0f} s) is not longer than the "
                         f"checkpoint interval ({every_s:.0f} s, --checkpoint-every "
                         f"{checkpoint_every or '5m (the default)'}): give a longer walltime "
                         "or checkpoint more often")
    lifetime = opts.lifetime
    if lifetime is None and wall_s >= 2 * LIFETIME_MARGIN_S:
        lifetime = f"{int(wall_s - LIFETIME_MARGIN_S)}s"
    if lifetime is not None:
        life_s = parse_duration(lifetime)
        stagger_s = parse_duration(opts.lifetime_stagger) if opts.lifetime_stagger else 0.0
        if life_s + stagger_s >= wall_s:
            raise SlurmError(f"the worker lifetime {lifetime} (+ stagger "
                             f"{opts.lifetime_stagger or '0'}) is not below the walltime "
                             f"{walltime}")
    if opts.signal_lead < 0 or opts.signal_lead >= wall_s:
        raise SlurmError(f"--slurm-signal-lead {opts.signal_lead} s must be >= 0 and below "
                         f"the walltime ({wall_s:.0f} s)")
    worker_args: list[str] = []
    if lifetime is not None:
        worker_args += ["--lifetime", lifetime]
        if opts.lifetime_stagger:
            worker_args += ["--lifetime-stagger", opts.lifetime_stagger]
    extra = list(opts.job_extra)
    if opts.signal_lead:
        extra.append(f"--signal=B:TERM@{opts.signal_lead}")
    kwargs: dict[str, Any] = {
        "cores": 1, "processes": 1,  # one run at a time per worker
        "job_cpu": max(1, threads),
        "memory": opts.memory or _configured("memory") or DEFAULT_MEMORY,
        "walltime": walltime,
        "queue": partition,
        "account": opts.account or _configured("account"),
        "job_extra_directives": [*(_configured("job-extra-directives") or []), *extra],
        "worker_extra_args": [*(_configured("worker-extra-args") or []), *worker_args],
        "scheduler_options": {"dashboard_address": ":0"},
        "job_name": JOB_NAME,
    }
    if opts.interface:
        kwargs["interface"] = opts.interface
    if opts.log_directory:
        kwargs["log_directory"] = opts.log_directory
    return kwargs


def make_cluster(opts: SlurmOptions, threads: int, checkpoint_every: str | None,
                 n_runs: int) -> tuple[Any, int]:
    """The SLURMCluster of a sweep of ``n_runs`` runs, adapting between 0 and
    ``max_jobs`` (default: the runs) jobs; returns (cluster, the most jobs)."""
    dask = _need("dask")
    SLURMCluster = _need("dask_jobqueue").SLURMCluster
    SLURMJob = _need("dask_jobqueue.slurm").SLURMJob

    class ExecJob(SLURMJob):
        # the worker replaces the batch shell, so that --signal=B:... reaches it
        _script_template = SLURMJob._script_template.replace(
            "%(worker_command)s", "exec %(worker_command)s")

    kwargs = resolve(opts, threads, checkpoint_every)
    jobs = max(1, min(n_runs, opts.max_jobs or n_runs))
    # every lost worker's run is given again (it resumes from its checkpoint); a task of
    # unknown duration counts as long, so that the adaptive target is one job per run
    with dask.config.set({"distributed.scheduler.allowed-failures": ALLOWED_FAILURES,
                          "distributed.scheduler.unknown-task-duration": "1h"}):
        try:
            cluster = SLURMCluster(job_cls=ExecJob, **kwargs)
        except (OSError, RuntimeError, ValueError) as e:
            raise SlurmError(f"cannot start the SLURM cluster: {e}") from None
        cluster.adapt(minimum_jobs=0, maximum_jobs=jobs, interval="2s", wait_count=5)
    return cluster, jobs


def squeue_jobs(name: str = JOB_NAME) -> list[str] | None:
    """The ids of this user's jobs named ``name`` that are queued, running or completing;
    ``None`` where ``squeue`` did not answer (not: no jobs)."""
    try:
        p = _run(["squeue", "-h", "-u", getpass.getuser(), "-n", name, "-o", "%i"])
    except (OSError, subprocess.TimeoutExpired):
        return None
    if p.returncode != 0:
        return None
    return [j.strip() for j in p.stdout.splitlines() if j.strip()]


#: How often (s) :class:`JobWatch` looks at ``squeue``, and in how many looks in a row a
#: job must be missing before it counts as ended (a job is in ``squeue`` from its
#: ``sbatch`` on, and through COMPLETING).
WATCH_INTERVAL_S = 5.0
WATCH_GRACE = 2
#: After this many rounds of jobs that all ended before their workers connected (no worker
#: connected in between), the sweep gives up.
LOST_ROUNDS = 3


def _job_log(log_directory: str | None, job_id: str, lines: int = 8) -> tuple[str, str]:
    """(the path, its last lines) of a job's log: ``LOG_DIRECTORY/fdem-sweep-ID.err`` (the
    worker's stderr; else its ``.out``), or SLURM's ``slurm-ID.out`` in the folder the
    jobs were submitted from."""
    if log_directory:
        paths = [Path(log_directory) / f"{JOB_NAME}-{job_id}.{ext}" for ext in ("err", "out")]
    else:
        paths = [Path.cwd() / f"slurm-{job_id}.out"]
    for path in paths:
        try:
            text = path.read_text(encoding="utf-8", errors="replace").strip()
        except OSError:
            continue
        if text:
            return str(path), "\n".join(text.splitlines()[-lines:])
    return str(paths[0]), ""


class JobWatch:
    """Replaces the jobs of an adaptive SLURMCluster that ended before their workers
    connected.

    dask-jobqueue counts a job as launched from its ``sbatch`` until its worker has come
    and gone. A job that ends before its worker connects (a node that fails, a job script
    or module that fails, a time limit reached while the worker starts) is never seen
    leaving: the cluster keeps counting it and never submits another, and a sweep whose
    jobs all went that way waits forever with nothing in ``squeue``. :meth:`check`, called
    every :data:`WATCH_INTERVAL_S` s by the sweep's loop, finds those jobs (not in
    ``squeue`` in :data:`WATCH_GRACE` looks in a row, their worker never seen) and takes
    them out of the cluster's plan, so that its adaptive loop submits new ones. After
    :data:`LOST_ROUNDS` such rounds (a round: the jobs submitted since the last one) with
    no worker connected in between it raises
    :class:`SlurmError` with the last job's log: every job fails the same way, and the
    sweep would never end.
    """

    def __init__(self, cluster: Any, log_directory: str | None = None) -> None:
        self.cluster = cluster
        self.log_directory = log_directory
        self.missing: dict[str, int] = {}  # job id -> looks in a row it was not in squeue
        self.connected: set[str] = set()  # job ids whose worker was seen
        self.rounds = 0
        #: the cluster's job ids when the last round was counted: jobs of that wave that
        #: are found ended later (SLURM clears them one by one) are not another round
        self.wave: set[str] = set()
        self.lost: list[str] = []  # the job ids replaced since a worker was last seen

    def _state(self) -> tuple[dict[str, str], set[str]]:
        """(worker name -> job id of the cluster's jobs, the connected workers' names), read
        on the cluster's event loop."""

        async def read() -> tuple[dict[str, str], set[str]]:
            jobs = {str(name): str(job.job_id) for name, job in self.cluster.workers.items()
                    if getattr(job, "job_id", None) and name in self.cluster.worker_spec}
            names = {str(w.get("name")) for w in
                     self.cluster.scheduler_info.get("workers", {}).values()}
            return jobs, names

        return self.cluster.sync(read)

    def _forget(self, names: list[str]) -> None:
        async def drop() -> None:
            for name in names:
                self.cluster.worker_spec.pop(name, None)
            # closes the lost jobs' handles (their scancel finds nothing: it is ignored)
            await self.cluster._correct_state()

        self.cluster.sync(drop)

    def check(self) -> str | None:
        """One look: a line to report where jobs were replaced, else None. Raises
        :class:`SlurmError` when the jobs keep ending before their workers connect."""
        live = squeue_jobs()
        if live is None:  # squeue did not answer: look again next time
            return None
        jobs, names = self._state()
        if names:  # a worker is here: the jobs can work, the count starts again
            self.rounds = 0
            self.lost.clear()
        self.connected.update(jid for name, jid in jobs.items() if name in names)
        ended = []
        for name, jid in jobs.items():
            if jid in live or jid in self.connected:
                # a job whose worker came and went is replaced by dask-jobqueue itself
                self.missing.pop(jid, None)
                continue
            self.missing[jid] = self.missing.get(jid, 0) + 1
            if self.missing[jid] >= WATCH_GRACE:
                ended.append(name)
        if not ended:
            return None
        ids = [jobs[n] for n in ended]
        for jid in ids:
            self.missing.pop(jid, None)
        self.lost.extend(ids)
        if not names and not set(ids) <= self.wave:
            # a new wave of jobs ended, all before their workers came: another round
            self.rounds += 1
            self.wave = set(jobs.values())
        path, tail = _job_log(self.log_directory, ids[-1])
        if self.rounds >= LOST_ROUNDS:
            raise SlurmError(
                f"SLURM jobs keep ending before their dask workers connect ({len(self.lost)} "
                f"jobs, {', '.join(self.lost)}, in {self.rounds} rounds, no worker between "
                "them): the sweep cannot go on. The runs finished so far are kept, and the "
                "same command resumes the rest once the jobs work. Check the job's "
                "environment (its python must import distributed and reach this machine: "
                "--slurm-interface), and the job's log " + path
                + (":\n" + tail if tail else " (empty or missing)"))
        self._forget(ended)
        return (f"[sweep] SLURM job(s) {', '.join(ids)} ended before their workers "
                "connected: submitting new ones"
                + (f" (log {path}: {tail.splitlines()[-1]})" if tail else ""))


__all__ = ["JobWatch", "SlurmError", "SlurmOptions", "make_cluster", "parse_duration",
           "parse_walltime", "partitions", "resolve", "squeue_jobs"]
