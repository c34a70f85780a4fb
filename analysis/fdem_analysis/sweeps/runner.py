"""The sweep runner (the driver): every run of one or more sweeps on a dask.distributed
cluster.

:func:`run_sweeps` submits the runs to a dask.distributed cluster (a ``LocalCluster`` by
default, an existing scheduler by address), one run per worker thread, and shows the
progress. A run whose folder already holds a finished run of the same case (its
``summary.json`` has a finishing ``stop_reason`` and its ``case.toml`` holds the same case)
is not run again, so a killed sweep started again finishes only the rest. A failed run
(``fdem`` exits non-zero: a bad case, a solver error; or its worker died more often than
the retries allow) is recorded with its error and does not stop the others.

Each run is a task of :mod:`.task` (:func:`~.task.run_one`); the sweep file and its
runs are :mod:`.sweepfile`'s.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import importlib.util
import json
import math
import os
import shutil
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..core import repo
from ..core.digest import DIGEST
from ..core.optional import MissingExtraError, need
from .slurm import WATCH_INTERVAL_S, JobWatch, SlurmError, make_cluster
from .sweepfile import RunSpec, Sweep, SweepError
from .task import START_TOPIC, finished_record, run_one, task_spec, write_run_digest


def _case_digest(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def default_binary() -> str:
    """``$FDEM_BIN``, else ``target/release/fdem`` of this repository, else ``fdem`` on
    PATH (:func:`fdem_analysis.core.repo.fdem_binary`)."""
    return repo.fdem_binary()


def _fmt_duration(seconds: float | None) -> str:
    if seconds is None or not math.isfinite(seconds):
        return "?"
    s = int(round(max(seconds, 0.0)))
    if s >= 3600:
        return f"{s // 3600}h{s % 3600 // 60:02d}m"
    if s >= 60:
        return f"{s // 60}m{s % 60:02d}s"
    return f"{s}s"


class Progress:
    """The terminal line: runs done / running / failed / waiting, elapsed and time left.

    On a terminal the line is redrawn in place; otherwise a line is printed at every
    change and at least every ``interval`` seconds.
    """

    def __init__(self, total: int, workers: int, stream: Any = None,
                 interval: float = 30.0) -> None:
        self.total = total
        self.workers = max(1, workers)
        self.stream = stream or sys.stdout
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.interval = interval
        self.t0 = time.time()
        self.durations: list[float] = []
        self.done = self.failed = self.reused = 0
        self.running: dict[str, float] = {}
        self.finishing = 0
        self._last_text = ""
        self._last_print = 0.0

    def estimate_left(self) -> float | None:
        """Seconds left: the mean wall time of the runs finished here, for each run
        waiting and (less its elapsed time) each running, shared among the workers."""
        if not self.durations:
            return None
        mean = sum(self.durations) / len(self.durations)
        now = time.time()
        waiting = self.total - self.done - self.failed - len(self.running) - self.finishing
        work = waiting * mean + sum(max(mean - (now - t), 0.1 * mean)
                                    for t in self.running.values())
        return work / self.workers

    def line(self) -> str:
        waiting = self.total - self.done - self.failed - len(self.running) - self.finishing
        reused = f" ({self.reused} already finished)" if self.reused else ""
        return (f"[sweep] {self.done}/{self.total} done{reused}, {len(self.running)} running, "
                f"{self.failed} failed, {waiting} waiting; elapsed "
                f"{_fmt_duration(time.time() - self.t0)}, about "
                f"{_fmt_duration(self.estimate_left())} left")

    def show(self, force: bool = False) -> None:
        text = self.line()
        now = time.time()
        changed = text.split("; elapsed")[0] != self._last_text.split("; elapsed")[0]
        if self.tty:
            self.stream.write("\r" + text.ljust(len(self._last_text)))
            self.stream.flush()
        elif changed or force or now - self._last_print >= self.interval:
            print(text, file=self.stream, flush=True)
            self._last_print = now
        self._last_text = text

    def message(self, text: str) -> None:
        if self.tty:
            self.stream.write("\r" + " " * len(self._last_text) + "\r")
        print(text, file=self.stream, flush=True)
        if self.tty:
            self.show()

    def close(self) -> None:
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()


class SweepLock:
    """An exclusive ``flock`` on ``DIR/.sweep.lock``, so that two sweeps never run into
    one folder at once."""

    def __init__(self, folder: Path) -> None:
        self.path = folder / ".sweep.lock"
        self.fd: int | None = None

    def __enter__(self) -> SweepLock:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(self.fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(self.fd)
            self.fd = None
            raise SweepError(f"{self.path.parent}: another sweep is running into this "
                             "folder (it holds .sweep.lock)") from None
        os.ftruncate(self.fd, 0)
        os.write(self.fd, f"{os.getpid()}\n".encode())
        return self

    def __exit__(self, *exc: object) -> None:
        if self.fd is not None:
            fcntl.flock(self.fd, fcntl.LOCK_UN)
            os.close(self.fd)
            self.fd = None


@dataclass
class ClusterOptions:
    """Where the runs go: an existing scheduler, or a ``LocalCluster`` of ``workers``."""

    scheduler: str | None = None
    workers: int | None = None
    threads_per_run: int = 1
    retries: int = 2
    #: ``fdem run --checkpoint-every`` of each run (``None``: fdem's default, 5m)
    checkpoint_every: str | None = None
    #: the jobs of a SLURM cluster (:class:`.slurm.SlurmOptions`): the runs go to SLURM
    #: jobs through dask-jobqueue instead of a LocalCluster
    slurm: Any = None
    #: the most times a run stopped with a checkpoint (exit 75: a job's time limit, a
    #: pre-emption) is given again; each time it resumes where it stopped
    max_resumes: int = 100

    def local_workers(self) -> int:
        if self.workers is not None:
            return max(1, self.workers)
        cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (
            os.cpu_count() or 1)
        return max(1, cores // max(1, self.threads_per_run))


def _has_bokeh() -> bool:
    """Whether the dashboard can be served (it needs bokeh, not a dependency here)."""
    return importlib.util.find_spec("bokeh") is not None


def _dask(module: str = "distributed") -> Any:
    """dask's ``module``, imported here (the extra ``sweep``); a :class:`SweepError`
    naming the extra when it is not installed."""
    try:
        return need(module, "the sweep runner (dask.distributed)")
    except MissingExtraError as e:
        raise SweepError(str(e)) from None


def _connect(opts: ClusterOptions, n_runs: int = 1) -> tuple[Any, Any, int]:
    """(client, cluster or None, worker thread count)."""
    distributed = _dask()
    Client, LocalCluster = distributed.Client, distributed.LocalCluster

    if opts.slurm is not None:
        try:
            cluster, jobs = make_cluster(opts.slurm, opts.threads_per_run,
                                         opts.checkpoint_every, n_runs)
        except SlurmError as e:
            raise SweepError(str(e)) from None
        return Client(cluster), cluster, jobs

    if opts.scheduler:
        try:
            client = Client(opts.scheduler, timeout="30s")
        except OSError as e:
            raise SweepError(f"cannot reach the dask scheduler at {opts.scheduler}: {e}") from None
        try:
            client.wait_for_workers(1, timeout=60)
        except TimeoutError:
            client.close()
            raise SweepError(f"the dask scheduler at {opts.scheduler} has no workers "
                             "(start them with `dask worker ADDRESS --nthreads 1`)") from None
        slots = sum(w.get("nthreads", 1) for w in client.scheduler_info()["workers"].values())
        return client, None, max(1, slots)
    dask = _dask("dask")

    n = opts.local_workers()
    # one thread per worker process: one fdem run at a time per worker; the scheduler's
    # HTTP server (the dashboard, with bokeh) on a free port; a run whose worker died is
    # run again `retries` times, then fails with KilledWorker (dask counts every run
    # assigned to a dying worker, those queued behind the running one too)
    with dask.config.set({"distributed.scheduler.allowed-failures": opts.retries}):
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                               dashboard_address=":0", memory_limit=0)
    return Client(cluster), cluster, n


def _finished_runs(specs: Sequence[RunSpec]
                   ) -> tuple[dict[str, dict[str, Any]], list[RunSpec]]:
    """The records of the runs finished in their folders (reused) or refused (a finished
    run of another case there), by label, and the runs still to make."""
    records: dict[str, dict[str, Any]] = {}
    pending: list[RunSpec] = []
    for s in specs:
        try:
            done = finished_record(s.out, s.case_text)
        except SweepError as e:
            records[s.label] = {"name": s.name, "sweep": s.sweep, "coords": s.coords,
                                "out": str(s.out), "status": "failed", "error": str(e),
                                "summary": None, "wall_time_s": 0.0, "exit_code": None}
            continue
        if done is not None:
            records[s.label] = {**done, "name": s.name, "sweep": s.sweep, "coords": s.coords,
                                "out": str(s.out), "reused": True}
        else:
            pending.append(s)
    return records, pending


def finished_records(groups: Sequence[tuple[Sweep, Path]], element_size: float | None = None
                     ) -> list[dict[str, Any]]:
    """The records of every run of every ``(sweep, folder)`` from what the folders hold,
    running nothing (``paper --rebuild``): a finished run (its ``result.nc`` or its
    digest) is ``done``; a run that is not there is ``missing``, with the reason."""
    specs = [s for sweep, out in groups for s in sweep.runs(out, element_size)]
    records, pending = _finished_runs(specs)
    for s in pending:
        records[s.label] = {"name": s.name, "sweep": s.sweep, "coords": s.coords,
                            "out": str(s.out), "status": "missing", "summary": None,
                            "error": f"not in the study: no finished run or digest in {s.out}",
                            "wall_time_s": None, "exit_code": None}
    return [records[s.label] for s in specs]


@contextlib.contextmanager
def _sigterm_interrupts() -> Iterator[None]:
    """SIGTERM ends the sweep like Ctrl-C (a :class:`KeyboardInterrupt`): the cluster is
    closed, its workers and their fdem runs stopped (a half-done run is run again next
    time). The old handler is back on leaving; off the main thread, nothing changes."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def _terminate(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt(f"signal {signum}")

    old_term = signal.signal(signal.SIGTERM, _terminate)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old_term)


def run_sweeps(
    groups: Sequence[tuple[Sweep, Path]],
    opts: ClusterOptions,
    binary: str | None = None,
    element_size: float | None = None,
    stream: Any = None,
    on_record: Callable[[dict[str, Any]], None] | None = None,
    priority: Callable[[RunSpec], float] | None = None,
) -> list[dict[str, Any]]:
    """Run every run of every ``(sweep, folder)`` on one cluster and return their records
    (in the order of the sweeps and their points).

    Runs already finished in their folders are not submitted. Records of failed runs have
    ``status = "failed"`` and an ``error``; nothing raised by one run stops the others.
    ``priority`` (a run's expected cost, say) orders the submission: the largest first, so
    that the longest runs do not come last on an otherwise idle cluster.
    """
    binary = binary or default_binary()
    specs = [s for sweep, out in groups for s in sweep.runs(out, element_size)]
    if not Path(binary).is_file() and shutil.which(binary) is None:
        raise SweepError(f"no fdem binary at {binary} (build it with `cargo build --release` "
                         "or give --fdem)")
    records, pending = _finished_runs(specs)
    for s in specs:  # a run finished before digests were written gets one
        rec, folder = records.get(s.label), s.out
        if (rec is not None and rec.get("status") == "done"
                and (folder / "result.nc").is_file() and not (folder / DIGEST).is_file()):
            write_run_digest(folder, rec, binary, fields=s.digest)
    out_stream = stream or sys.stdout
    n_reused = sum(1 for r in records.values() if r.get("reused"))
    if n_reused:
        print(f"[sweep] {n_reused} of {len(specs)} runs already finished: not run again",
              file=out_stream, flush=True)
    if not pending:
        return [records[s.label] for s in specs]
    as_completed = _dask().as_completed

    with _sigterm_interrupts():
        client, cluster, slots = _connect(opts, len(pending))
        progress = Progress(len(specs), slots, stream=out_stream)
        driver = _Driver(client, cluster, opts, binary, records, progress, on_record)
        driver.start(len(pending), n_reused, slots)
        try:
            if priority is not None:
                pending.sort(key=priority, reverse=True)
            driver.run(pending, as_completed)
        finally:
            progress.close()
            client.close()
            if cluster is not None:
                cluster.close()
    return [records[s.label] for s in specs]


class _Driver:
    """The loop of :func:`run_sweeps` on a connected cluster: it submits the pending runs,
    follows their start events and the SLURM jobs, gives again the runs stopped with a
    checkpoint, and collects every record (into ``records``, by label)."""

    def __init__(self, client: Any, cluster: Any, opts: ClusterOptions, binary: str,
                 records: dict[str, dict[str, Any]], progress: Progress,
                 on_record: Callable[[dict[str, Any]], None] | None) -> None:
        self.client, self.cluster, self.opts, self.binary = client, cluster, opts, binary
        self.solver_commit = repo.solver_commit()
        self.records, self.progress, self.on_record = records, progress, on_record
        self.futures: dict[str, tuple[Any, RunSpec]] = {}  # task key -> (future, run)
        self.attempts: dict[str, int] = {}  # run label -> times submitted
        self.started: dict[str, float] = {}  # run label -> when its task started
        self.resumes: list[str] = []  # run labels resumed from a checkpoint, to announce
        self.watch: JobWatch | None = None  # --cluster slurm: jobs ended before connecting
        self.next_watch = 0.0

    def start(self, n_pending: int, n_reused: int, slots: int) -> None:
        """The progress so far, the line naming the cluster, and the start events."""
        progress, opts = self.progress, self.opts
        progress.done = n_reused
        progress.reused = n_reused
        progress.failed = sum(1 for r in self.records.values() if r["status"] == "failed")
        where = opts.scheduler or (f"SLURM, up to {slots} job(s)" if opts.slurm is not None
                                   else f"LocalCluster of {slots} worker(s)")
        if self.cluster is not None and _has_bokeh():
            where += f" (dashboard {self.client.dashboard_link})"
        progress.message(f"[sweep] {n_pending} run(s) on {where}, {opts.threads_per_run} "
                         f"thread(s) each, binary {self.binary}")
        self.client.subscribe_topic(START_TOPIC, self.on_start)
        if opts.slurm is not None and self.cluster is not None:
            self.watch = JobWatch(self.cluster, getattr(getattr(
                self.cluster, "_dummy_job", None), "log_directory", None))
            self.next_watch = time.monotonic() + WATCH_INTERVAL_S

    def on_start(self, event: Any) -> None:
        """A task's start event (:func:`_announce_start`)."""
        _, msg = event
        if isinstance(msg, dict) and msg.get("label"):
            self.started[str(msg["label"])] = float(msg.get("time", time.time()))
            if msg.get("resumed"):
                self.resumes.append(str(msg["label"]))

    def submit(self, s: RunSpec, rank: int) -> Any:
        """Submit run ``s`` (again: a new task key) at priority ``rank``."""
        n = self.attempts.get(s.label, 0)
        self.attempts[s.label] = n + 1
        suffix = f"-resume{n}" if n else ""
        opts = self.opts
        f = self.client.submit(
            run_one, task_spec(s, self.binary, opts.threads_per_run, opts.checkpoint_every,
                              self.solver_commit),
            key=f"fdem-run-{s.label}-{_case_digest(s.case_text)[:12]}{suffix}",
            pure=False, retries=opts.retries, priority=rank)
        self.futures[f.key] = (f, s)
        return f

    def run(self, pending: Sequence[RunSpec], as_completed: Any) -> None:
        """Submit ``pending`` (the first the highest priority) and collect until every
        run has a record."""
        for rank, s in enumerate(pending):
            self.submit(s, len(pending) - rank)
        ac = as_completed([f for f, _ in self.futures.values()], with_results=False)
        remaining = set(self.futures)
        while remaining:
            self.show(remaining)
            batch = ac.next_batch(block=False)
            if not batch:
                self.check_jobs()
                time.sleep(1.0)
                continue
            for f in batch:
                remaining.discard(f.key)
                again = self.collect(f)
                if again is not None:
                    remaining.add(again.key)
                    ac.add(again)
        self.progress.show(force=True)

    def show(self, remaining: set[str]) -> None:
        """The progress line: running = started (the task's start event) and not
        completed; and the runs resumed since."""
        progress = self.progress
        progress.finishing = 0
        for k in remaining:
            future, s = self.futures[k]
            t = self.started.get(s.label)
            if future.status != "pending":
                progress.running.pop(k, None)
                progress.finishing += 1  # completed, not yet collected
            elif t is not None:
                progress.running[k] = t
        while self.resumes:
            progress.message(f"[sweep] resume {self.resumes.pop(0)} from its checkpoint")
        progress.show()

    def check_jobs(self) -> None:
        """Every :data:`WATCH_INTERVAL_S`, the SLURM jobs that ended before their workers
        connected are replaced (:class:`JobWatch`); a SweepError when they all do."""
        if self.watch is None or time.monotonic() < self.next_watch:
            return
        self.next_watch = time.monotonic() + WATCH_INTERVAL_S
        try:
            line = self.watch.check()
        except SlurmError as e:
            raise SweepError(str(e)) from None
        if line:
            self.progress.message(line)

    def collect(self, f: Any) -> Any:
        """The record of a completed task, kept and shown; or, for a run stopped with a
        checkpoint, the task that gives it again (returned)."""
        progress, s = self.progress, self.futures[f.key][1]
        t_start = progress.running.pop(f.key, None)
        try:
            rec = f.result()
        except Exception as e:  # noqa: BLE001 - e.g. KilledWorker after the retries
            rec = {"name": s.name, "sweep": s.sweep, "coords": s.coords,
                   "out": str(s.out), "status": "failed", "summary": None,
                   "exit_code": None, "wall_time_s": (time.time() - t_start)
                   if t_start else None,
                   "error": f"{type(e).__name__}: {e}"}
        progress.finishing = max(0, progress.finishing - 1)
        if rec.get("status") == "interrupted" and self.attempts[s.label] <= self.opts.max_resumes:
            # its job ended under it (time limit, pre-emption, scancel): again, from its
            # checkpoint, on whichever worker is free
            progress.message(f"[sweep] {s.label} stopped with a checkpoint (its "
                             "worker's job ended): given again to resume")
            return self.submit(s, 1_000_000)
        self.records[s.label] = rec
        if rec["status"] == "done":
            progress.done += 1
            if not rec.get("reused") and not rec.get("resumed") and rec.get("wall_time_s"):
                progress.durations.append(float(rec["wall_time_s"]))
            progress.message(f"[sweep] done   {s.label} in "
                             f"{_fmt_duration(rec.get('wall_time_s'))}{_peak_note(rec)}")
        else:
            progress.failed += 1
            first = str(rec.get("error", "")).splitlines()[0] if rec.get("error") else ""
            progress.message(f"[sweep] FAILED {s.label}: {first}")
        if self.on_record is not None:
            self.on_record(rec)
        return None


def _peak_note(rec: dict[str, Any]) -> str:
    s = rec.get("summary") or {}
    peak = s.get("peak_axial_stress_pa")
    return f", peak {peak / 1e6:.1f} MPa" if isinstance(peak, (int, float)) else ""


def write_table(records: Iterable[dict[str, Any]], path: Path) -> None:
    """The sweep table (``sweep_table.json``): one entry per run, with its error."""
    rows = []
    for r in records:
        s = r.get("summary") or {}
        rows.append({
            "sweep": r.get("sweep"), "run": r.get("name"), "coords": r.get("coords"),
            "status": r.get("status"), "error": r.get("error"),
            "exit_code": r.get("exit_code"), "reused": bool(r.get("reused")),
            "resumed": bool(r.get("resumed")),
            "wall_time_s": r.get("wall_time_s"), "host": r.get("host"),
            "peak_axial_stress_pa": s.get("peak_axial_stress_pa"),
            "stop_reason": s.get("stop_reason"), "folder": r.get("out"),
        })
    path.write_text(json.dumps(rows, indent=2) + "\n", encoding="utf-8")
