"""One run of a sweep, as a task on a dask worker (:func:`run_one`).

The driver (:mod:`.runner`) turns a :class:`~.sweepfile.RunSpec` into the plain dict of
:func:`task_spec`; the worker writes ``case.toml`` into the run's folder and runs ``fdem
run`` there (with ``PR_SET_PDEATHSIG``: the run stops with a checkpoint when its worker
dies), under the folder's lock (:data:`RUN_LOCK`), and returns the run's record, also kept
as the folder's ``sweep_run.json`` (:data:`RUN_RECORD`). A folder that holds a finished
run of the same case is reused (:func:`finished_record`), one with a checkpoint of it is
resumed (:func:`resumable`).
"""

from __future__ import annotations

import ctypes
import fcntl
import json
import os
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path
from typing import Any

from ..core.digest import DIGEST, DigestError, digest_fields, write_digest
from .sweepfile import RunSpec, SweepError

#: ``stop_reason`` values of a run that reached one of its stop rules.
FINISHED_REASONS = frozenset({"post_peak", "end_time", "end_axial_strain", "step_limit"})

#: Name of the per-run record the runner writes beside ``summary.json``.
RUN_RECORD = "sweep_run.json"


def same_case(a: str, b: str) -> bool:
    """Whether two case texts hold the same case (the same TOML data; comments, layout and
    the title aside)."""
    try:
        da, db = tomllib.loads(a), tomllib.loads(b)
    except tomllib.TOMLDecodeError:
        return a == b
    da.pop("title", None)
    db.pop("title", None)
    return da == db


def finished_record(out: Path, case_text: str) -> dict[str, Any] | None:
    """The record of a finished run of ``case_text`` in ``out``, or ``None``.

    Finished: ``summary.json`` exists with a :data:`FINISHED_REASONS` ``stop_reason``,
    and ``case.toml`` holds the same case (:func:`same_case`). Raises :class:`SweepError` when the folder
    holds a finished run of another case (it is never overwritten).
    """
    summary_path = out / "summary.json"
    try:
        summary = json.loads(summary_path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if summary.get("stop_reason") not in FINISHED_REASONS:
        return None
    try:
        old = (out / "case.toml").read_text(encoding="utf-8")
    except OSError:
        old = None
    if old is None or not same_case(old, case_text):
        raise SweepError(
            f"{out} holds a finished run of a different case (its case.toml differs from "
            "this sweep's); it is not overwritten: choose another output folder or move it")
    record: dict[str, Any] = {}
    try:
        record = json.loads((out / RUN_RECORD).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        pass
    record.update({"status": "done", "summary": summary, "exit_code": 0, "error": None})
    record.setdefault("wall_time_s", summary.get("wall_time_s"))
    return record


def _load_prctl() -> Any:
    try:
        return ctypes.CDLL(None, use_errno=True).prctl
    except (OSError, AttributeError):
        return None


#: ``prctl(2)``, looked up once here: the child of a threaded worker must do no more than
#: one call between fork and exec.
_PRCTL = _load_prctl() if sys.platform.startswith("linux") else None
_PR_SET_PDEATHSIG = 1


def _die_with_parent() -> None:
    """In the child, before exec: SIGUSR2 when the worker that started it dies (Linux):
    the ``fdem`` of a killed worker writes a checkpoint at its next sample and exits (the
    run resumes on another worker, or in a second sweep), and no run goes on writing into
    its folder. fdem takes SIGUSR2 as a stop signal that is never a *second* one, so a
    SLURM job's SIGTERM to every process, and its worker's death that follows at once, do
    not force the run out before its checkpoint."""
    if _PRCTL is not None:
        _PRCTL(_PR_SET_PDEATHSIG, int(signal.SIGUSR2), 0, 0, 0)


def _tail(path: Path, lines: int = 8) -> str:
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except OSError:
        return ""
    return "\n".join(t for t in text.strip().splitlines()[-lines:])


#: ``fdem run``'s exit codes: stopped by a signal with a checkpoint (resumable), and a
#: ``--resume`` refused (no usable checkpoint: the run starts again).
EXIT_RESUMABLE = 75
EXIT_NOT_RESUMABLE = 66

#: The checkpoint files of a stopped run (``fdem run --checkpoint-every``).
CHECKPOINTS = ("checkpoint", "checkpoint.prev")


def resumable(out: Path, case_text: str) -> bool:
    """Whether ``out`` holds a stopped run of ``case_text`` with a checkpoint."""
    if not any((out / n).is_file() for n in CHECKPOINTS):
        return False
    try:
        old = (out / "case.toml").read_text(encoding="utf-8")
    except OSError:
        return False
    return same_case(old, case_text)


def _fdem(cmd: list[str], log_path: Path, mode: str,
          keep_fds: tuple[int, ...] = ()) -> tuple[int | None, str | None]:
    """Run ``cmd`` with its output appended to ``log_path``: its exit code, or the
    reason it could not start. ``keep_fds`` stay open in the child (the run folder's
    lock: it is held until ``fdem`` itself exits, even when its worker dies first)."""
    with open(log_path, mode, encoding="utf-8") as log:
        log.write("$ " + " ".join(cmd) + "\n")
        log.flush()
        try:
            proc = subprocess.run(cmd, stdin=subprocess.DEVNULL, stdout=log,
                                  stderr=subprocess.STDOUT, preexec_fn=_die_with_parent,
                                  pass_fds=keep_fds, check=False)
            return proc.returncode, None
        except OSError as e:
            return None, f"cannot start {cmd[0]}: {e.strerror or e}"


#: The lock of a run folder (``flock``), held by the task and the ``fdem`` it starts.
RUN_LOCK = ".run.lock"
#: How long a task waits for the ``fdem`` of a lost worker to finish its checkpoint and
#: exit (SLURM's SIGTERM reaches it; SIGKILL follows after ``KillWait``).
RUN_LOCK_WAIT_S = 300.0


def _lock_run(out: Path) -> int | None:
    """Take the run folder's lock, waiting while another ``fdem`` (the run of a worker
    that was lost, still writing its checkpoint) holds it; the descriptor, or None when it
    stays held for :data:`RUN_LOCK_WAIT_S`."""
    fd = os.open(out / RUN_LOCK, os.O_RDWR | os.O_CREAT, 0o644)
    deadline = time.monotonic() + RUN_LOCK_WAIT_S
    while True:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            return fd
        except BlockingIOError:
            if time.monotonic() > deadline:
                os.close(fd)
                return None
            time.sleep(0.5)


def run_one(spec: dict[str, Any]) -> dict[str, Any]:
    """Run one sweep entry (``spec`` from :func:`task_spec`) and return its record.

    Runs on a dask worker: writes ``case.toml``, runs ``fdem run case.toml --out DIR
    --threads T --quiet --overwrite`` (a finished run is never run again: it is reused,
    or refused when it is another case's) with its output in ``fdem.log``, and returns
    ``{"status": "done" | "failed", "summary", "error", "exit_code", "wall_time_s",
    "host", "resumed", ...}``. A folder holding a stopped run of the same case with a
    checkpoint (a killed worker, a job at its time limit) is resumed instead (``fdem run
    --resume DIR``, to the same bits); a resume that fdem refuses (a damaged or foreign
    checkpoint and none before it) starts the run again. A failed ``fdem`` is a returned
    ``failed`` record, not an exception, so that dask does not retry a deterministic
    failure; only a dying worker is retried. A run stopped by a signal with a checkpoint
    (its SLURM job at its time limit, pre-empted, cancelled) returns ``interrupted``: the
    driver gives it again, and it resumes. The folder's lock (:data:`RUN_LOCK`) keeps two
    ``fdem`` out of one folder: a task waits for the ``fdem`` of a lost worker to exit.
    """
    out = Path(spec["out"])
    record = {"name": spec["name"], "sweep": spec["sweep"], "coords": spec["coords"],
              "out": str(out), "host": os.uname().nodename, "pid": os.getpid()}
    # a finished folder is left as it is (no lock file is added to it)
    settled = _settled(out, spec["case_text"], record, spec.get("digest_fields"))
    if settled is not None:
        return settled
    out.mkdir(parents=True, exist_ok=True)
    lock = _lock_run(out)
    if lock is None:
        return {**record, "status": "failed", "exit_code": None, "summary": None,
                "wall_time_s": 0.0, "error": f"another fdem run holds {out / RUN_LOCK} for "
                f"more than {RUN_LOCK_WAIT_S:.0f} s"}
    try:
        return _run_locked(spec, out, record, lock)
    finally:
        os.close(lock)


def _settled(out: Path, case_text: str, record: dict[str, Any],
             fields: str | None = None) -> dict[str, Any] | None:
    """The record of a run folder that holds a finished run of ``case_text`` (reused), or
    of another case (refused); None when the run is still to be made."""
    try:
        done = finished_record(out, case_text)
    except SweepError as e:
        return {**record, "status": "failed", "error": str(e), "exit_code": None,
                "summary": None, "wall_time_s": 0.0}
    if done is not None:
        rec = {**done, **record, "status": "done", "reused": True}
        if not (out / DIGEST).is_file() and (out / "result.nc").is_file():
            write_run_digest(out, rec, fields=fields)
        return rec
    return None


def write_run_digest(out: Path, record: dict[str, Any], binary: str | None = None,
                     commit: str | None = None, fields: str | None = None) -> None:
    """Write the digest of the finished run in ``out`` (``digest.npz``,
    :mod:`fdem_analysis.core.digest`), the figure fields as :func:`digest_fields` says;
    a digest that cannot be written is the record's ``digest_error`` (the run is done)."""
    try:
        how = fields or digest_fields(record.get("coords") or {})
        write_digest(out, fields=how, commit=commit, fdem=binary)  # type: ignore[arg-type]
        record.pop("digest_error", None)
    except DigestError as e:
        record["digest_error"] = str(e)


def _run_locked(spec: dict[str, Any], out: Path, record: dict[str, Any],
                lock: int) -> dict[str, Any]:
    case_text = spec["case_text"]
    # the run of a lost worker may have finished while this task waited for the lock
    settled = _settled(out, case_text, record, spec.get("digest_fields"))
    if settled is not None:
        return settled
    resume = resumable(out, case_text)
    _announce_start(spec, resumed=resume)
    case_path = out / "case.toml"
    for stale in ("summary.json", RUN_RECORD):
        (out / stale).unlink(missing_ok=True)
    every = spec.get("checkpoint_every")
    tail = ["--threads", str(spec["threads"]), "--quiet"]
    if every is not None:
        tail += ["--checkpoint-every", str(every)]
    t0 = time.time()
    code: int | None = None
    launch_error = None
    cmd: list[str] = []
    resumed = False
    if resume:
        cmd = [spec["binary"], "run", str(case_path), "--resume", str(out), *tail]
        code, launch_error = _fdem(cmd, out / "fdem.log", "a", (lock,))
        resumed = code != EXIT_NOT_RESUMABLE
    if not resumed and launch_error is None:
        case_path.write_text(case_text, encoding="utf-8")
        # --overwrite: the folder holds no finished run (finished_record above), so what
        # files it holds are an unfinished run's of this sweep, which this run replaces
        cmd = [spec["binary"], "run", str(case_path), "--out", str(out), *tail, "--overwrite"]
        code, launch_error = _fdem(cmd, out / "fdem.log", "a" if resume else "w", (lock,))
    wall = time.time() - t0
    summary = None
    try:
        summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        pass
    record.update({"exit_code": code, "wall_time_s": wall, "summary": summary,
                   "command": cmd, "started": t0, "reused": False, "resumed": resumed})
    reason = summary.get("stop_reason") if summary else None
    if code == 0 and reason in FINISHED_REASONS:
        record.update({"status": "done", "error": None,
                       "solver_commit": spec.get("solver_commit") or "unknown"})
        (out / RUN_RECORD).write_text(json.dumps(record, indent=2) + "\n", encoding="utf-8")
        write_run_digest(out, record, spec["binary"], spec.get("solver_commit"),
                         spec.get("digest_fields"))
    elif code == EXIT_RESUMABLE and not launch_error:
        record.update({"status": "interrupted", "error": (
            "fdem run was stopped by a signal with a checkpoint (a job's time limit, a "
            "pre-emption, a scancel): it resumes from it when it is run again")})
    else:
        if launch_error:
            error = launch_error
        else:
            how = (f"killed by signal {-code}" if code is not None and code < 0
                   else f"exit code {code}")
            error = f"fdem run failed ({how}, stop_reason {reason}): {_tail(out / 'fdem.log')}"
        record.update({"status": "failed", "error": error})
    (out / RUN_RECORD).write_text(json.dumps(record, indent=2) + "\n", encoding="utf-8")
    return record


#: The dask event topic on which a task says that its run has started.
START_TOPIC = "fdem-sweep-start"


def _announce_start(spec: dict[str, Any], resumed: bool = False) -> None:
    """Tell the driver (dask's event log, :data:`START_TOPIC`) that the run starts now
    (or resumes from its checkpoint): the scheduler's "processing" also counts tasks
    queued on a busy worker."""
    try:
        from distributed import get_worker

        get_worker().log_event(START_TOPIC, {"label": spec.get("label"), "time": time.time(),
                                             "resumed": resumed})
    except (ImportError, ValueError, AttributeError):
        pass  # not on a dask worker


def task_spec(spec: RunSpec, binary: str, threads: int,
              checkpoint_every: str | None = None,
              solver_commit: str | None = None) -> dict[str, Any]:
    """The plain dict that :func:`run_one` takes on a worker (``spec`` with the binary,
    the threads and the checkpoint interval of its ``fdem run``, and the commit of the
    solver it was built from, which the run's record and digest keep)."""
    return {"sweep": spec.sweep, "name": spec.name, "label": spec.label, "coords": spec.coords,
            "case_text": spec.case_text, "out": str(spec.out.resolve()),
            "binary": binary, "threads": threads, "checkpoint_every": checkpoint_every,
            "solver_commit": solver_commit, "digest_fields": spec.digest}
