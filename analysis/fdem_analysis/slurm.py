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
<fdem_analysis.sweep.run_one>` resumes the run from its checkpoint, to the same bits.
With ``signal_lead`` the job's worker gets SIGTERM that many seconds before the limit
(``--signal=B:TERM@N``; the job script ``exec``s the worker so that the batch shell's
signal reaches it) and its run checkpoints then. ``lifetime`` (below the walltime) makes
each worker leave on its own before the limit, ``lifetime_stagger`` spreads the leaving.

The options come from the command line, else from dask's configuration (``jobqueue.slurm``
in ``~/.config/dask/jobqueue.yaml``, or the YAML file of ``config``), else the defaults
here, which suit one ``fdem run`` per worker.
"""

from __future__ import annotations

import re
import shutil
import subprocess
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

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


def _configured(name: str) -> Any:
    import dask

    return dask.config.get(f"jobqueue.slurm.{name}", None)


def resolve(opts: SlurmOptions, threads: int, checkpoint_every: str | None) -> dict[str, Any]:
    """Check ``opts`` against SLURM and the runs, and return the SLURMCluster's keyword
    arguments. Raises :class:`SlurmError` naming what is wrong: no SLURM reachable, a
    partition that does not exist, a walltime that is not longer than the checkpoint
    interval (every job would end before its run checkpoints), a lifetime that is not
    below the walltime."""
    import dask

    if opts.config is not None:
        import yaml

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
    import dask
    from dask_jobqueue import SLURMCluster
    from dask_jobqueue.slurm import SLURMJob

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


def squeue_jobs(name: str = JOB_NAME) -> list[str]:
    """The ids of this user's queued or running jobs named ``name``."""
    import getpass

    p = _run(["squeue", "-h", "-u", getpass.getuser(), "-n", name, "-o", "%i"])
    return [j.strip() for j in p.stdout.splitlines() if j.strip()] if p.returncode == 0 else []


__all__ = ["SlurmError", "SlurmOptions", "make_cluster", "parse_duration", "parse_walltime",
           "partitions", "resolve", "squeue_jobs"]
