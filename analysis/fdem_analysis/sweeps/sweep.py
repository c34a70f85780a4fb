"""Parameter sweeps of ``fdem run`` on dask.distributed.

A *sweep file* (TOML) names a base case and the case keys to vary::

    name = "single_flaw"                 # optional: the sweep's name (default: file stem)
    title = "Single flaw, ..."           # optional: run titles are this + the coordinates
    base = "../single_flaw.toml"         # the base case, relative to the sweep file

    [set]                                # optional: keys set in every run
    "loading.platen_friction" = 0.5

    [axes]                               # the keys to vary; several axes make a grid
    "geometry.flaws[0].angle_deg" = { name = "alpha_deg", values = [0, 15, 30, 45] }
    "loading.platen_velocity" = [0.05, 0.1]   # plain list: dimension named after the key

Any key of the case file can be set or swept: a dotted path with ``[i]`` for the i-th
entry of an array of tables (``geometry.flaws[1].centre``). Each run is the base case with
the keys set (comments kept, ``tomlkit``), written to ``DIR/<run name>/case.toml`` and run
by one ``fdem run`` into that folder. A case file can stand in for a sweep file: one run,
named after the file.

:func:`run_sweeps` submits the runs to a dask.distributed cluster (a ``LocalCluster`` by
default, an existing scheduler by address), one run per worker thread, and shows the
progress. A run whose folder already holds a finished run of the same case (its
``summary.json`` has a finishing ``stop_reason`` and its ``case.toml`` holds the same case)
is not run again, so a killed sweep started again finishes only the rest. A failed run
(``fdem`` exits non-zero: a bad case, a solver error; or its worker died more often than
the retries allow) is recorded with its error and does not stop the others.
"""

from __future__ import annotations

import contextlib
import copy
import ctypes
import fcntl
import hashlib
import importlib.util
import itertools
import json
import math
import os
import re
import shutil
import signal
import subprocess
import sys
import threading
import time
import tomllib
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import tomlkit

from ..core import repo
from ..core.optional import MissingExtraError, need
from .slurm import WATCH_INTERVAL_S, JobWatch, SlurmError, make_cluster

#: ``stop_reason`` values of a run that reached one of its stop rules.
FINISHED_REASONS = frozenset({"post_peak", "end_time", "end_axial_strain", "step_limit"})

#: Name of the per-run record the runner writes beside ``summary.json``.
RUN_RECORD = "sweep_run.json"

_KEY_PART = re.compile(r"^([A-Za-z_][A-Za-z0-9_-]*)(?:\[(\d+)\])?$")


class SweepError(Exception):
    """A sweep file that cannot be used; the message names the file and the key."""


# --- keys and values ------------------------------------------------------------------


def parse_key(key: str) -> list[str | int]:
    """``"geometry.flaws[0].angle_deg"`` -> ``["geometry", "flaws", 0, "angle_deg"]``."""
    parts: list[str | int] = []
    for piece in key.split("."):
        m = _KEY_PART.match(piece.strip())
        if not m:
            raise ValueError(f"{key!r}: {piece!r} is not a key (name or name[index])")
        parts.append(m.group(1))
        if m.group(2) is not None:
            parts.append(int(m.group(2)))
    return parts


def set_key(doc: Any, key: str, value: Any, comment: str | None = None) -> None:
    """Set ``key`` (see :func:`parse_key`) in the tomlkit document ``doc`` to ``value``,
    with ``comment`` (if given) in place of the old value's comment.

    Tables on the way are created when missing; an array index must exist. Raises
    :class:`KeyError` naming the key when the path does not fit the document.
    """
    parts = parse_key(key)
    if comment is not None and not isinstance(value, dict):
        value = tomlkit.item(value)
        value.comment(comment)
    node = doc
    for k, part in enumerate(parts[:-1]):
        nxt = parts[k + 1]
        if isinstance(part, int):
            if not isinstance(node, list) or part >= len(node):
                have = len(node) if isinstance(node, list) else 0
                raise KeyError(f"{key}: index [{part}] out of range ({have} entries)")
            node = node[part]
            continue
        if not hasattr(node, "__contains__") or not hasattr(node, "__getitem__"):
            raise KeyError(f"{key}: {part!r} is inside a value, not a table")
        if part not in node:
            if isinstance(nxt, int):
                raise KeyError(f"{key}: no array {part!r} in the base case")
            node[part] = tomlkit.table()
        node = node[part]
    last = parts[-1]
    if isinstance(last, int):
        if not isinstance(node, list) or last >= len(node):
            raise KeyError(f"{key}: index [{last}] out of range")
        node[last] = value
    else:
        if not hasattr(node, "__setitem__") or isinstance(node, list):
            raise KeyError(f"{key}: {last!r} is inside a value, not a table")
        node[last] = value


def get_key(data: Any, key: str) -> Any:
    """The value at ``key`` in plain parsed TOML data (``tomllib``), or ``None``."""
    node = data
    for part in parse_key(key):
        try:
            node = node[part]
        except (KeyError, IndexError, TypeError):
            return None
    return node


def format_value(v: Any) -> str:
    """A short, exact text of an axis value for run names: ``45``, ``0.5``, ``1e-05``."""
    if isinstance(v, bool):
        return str(v).lower()
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if v.is_integer() and abs(v) < 1e15:
            return str(int(v))
        return repr(v)
    if isinstance(v, (list, tuple)):
        return "x".join(format_value(x) for x in v)
    return str(v)


def _safe(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.+-]+", "-", text).strip("-") or "x"


def default_axis_name(key: str) -> str:
    """The dimension name of an axis without ``name``: the key with ``.``/``[i]`` as ``_``."""
    return re.sub(r"[^A-Za-z0-9_]+", "_", key).strip("_")


# --- sweep definitions ---------------------------------------------------------------


@dataclass(frozen=True)
class Axis:
    """One swept key: the case key, the dimension name and the values."""

    key: str
    name: str
    values: tuple[Any, ...]


@dataclass
class RunSpec:
    """One run of a sweep: its name, coordinates and the full case text."""

    sweep: str
    name: str
    coords: dict[str, Any]
    case_text: str
    out: Path

    @property
    def label(self) -> str:
        return f"{self.sweep}/{self.name}"


@dataclass
class Sweep:
    """A parsed sweep file (or a single case file: no axes, one run)."""

    name: str
    title: str
    source: Path
    base: Path
    base_text: str
    axes: list[Axis] = field(default_factory=list)
    fixed: dict[str, Any] = field(default_factory=dict)
    #: the sweep file's text when it is not ``source``'s (a sweep made in code, e.g.
    #: ``paper --realisations``'s ensembles); kept as the folder's ``sweep.toml``
    text: str | None = None

    def file_text(self) -> str:
        """The text of the sweep file: :attr:`text`, or ``source``'s."""
        return self.text if self.text is not None else self.source.read_text(encoding="utf-8")

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(len(a.values) for a in self.axes)

    def points(self) -> list[dict[str, Any]]:
        """The coordinates of every run, the last axis varying fastest."""
        if not self.axes:
            return [{}]
        return [dict(zip((a.name for a in self.axes), combo))
                for combo in itertools.product(*(a.values for a in self.axes))]

    def run_name(self, coords: dict[str, Any]) -> str:
        """``alpha_deg=45`` (``__`` between axes); the sweep's name for a single run."""
        if not coords:
            return _safe(self.name)
        return "__".join(f"{_safe(k)}={_safe(format_value(v))}" for k, v in coords.items())

    def case_text(self, coords: dict[str, Any], element_size: float | None = None) -> str:
        """The case of the run at ``coords``: the base with ``[set]``, the axes' values, the
        element size (if given) and a title naming the coordinates."""
        doc = tomlkit.parse(self.base_text)
        items = list(self.fixed.items())
        items += [(a.key, coords[a.name]) for a in self.axes]
        for key, value in items:
            try:
                set_key(doc, key, copy.deepcopy(value), comment=f"set by sweep {self.name}")
            except (KeyError, ValueError) as e:
                raise SweepError(f"{self.source}: {e.args[0]}") from None
        if element_size is not None:
            set_key(doc, "mesh.element_size", float(element_size),
                    comment="h [m], set by the sweep's --element-size")
        if coords:
            where = ", ".join(f"{k} = {format_value(v)}" for k, v in coords.items())
            doc["title"] = f"{self.title}, {where}"
        return tomlkit.dumps(doc)

    def runs(self, out: Path, element_size: float | None = None) -> list[RunSpec]:
        """Every run of the sweep, with folders under ``out``."""
        specs = []
        for coords in self.points():
            name = self.run_name(coords)
            specs.append(RunSpec(self.name, name, coords, self.case_text(coords, element_size),
                                 out / name))
        return specs


def parse_axis(source: Path, key: str, spec: Any) -> Axis:
    """One entry of a sweep file's ``[axes]`` (``key = [values]`` or ``key = { name,
    values }``) checked; a :class:`SweepError` naming ``source`` and the key."""
    if isinstance(spec, dict):
        unknown = set(spec) - {"name", "values"}
        if unknown:
            raise SweepError(f"{source}: axes.{key!r}: unknown field(s) {sorted(unknown)}"
                             " (an axis takes name and values)")
        name = spec.get("name", default_axis_name(key))
        values = spec.get("values")
    else:
        name, values = default_axis_name(key), spec
    if not isinstance(values, list) or not values:
        raise SweepError(f"{source}: axes.{key!r}: values must be a non-empty list")
    if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", name):
        raise SweepError(f"{source}: axes.{key!r}: name {name!r} must be an identifier")
    if len({json.dumps(v, sort_keys=True) for v in values}) != len(values):
        raise SweepError(f"{source}: axes.{key!r}: repeated values in {values}")
    try:
        parse_key(key)
    except ValueError as e:
        raise SweepError(f"{source}: axes: {e}") from None
    return Axis(key, name, tuple(values))


def load_sweep(path: Path | str) -> Sweep:
    """Read a sweep file, or a case file (no ``base``: one run of that case).

    Raises :class:`SweepError` naming the file and the field when it cannot be used.
    """
    source = Path(path)
    try:
        text = source.read_text(encoding="utf-8")
    except OSError as e:
        raise SweepError(f"{source}: cannot read: {e.strerror or e}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise SweepError(f"{source}: not valid TOML: {e}") from None
    if "base" not in data:
        if "material" in data and "geometry" in data:
            title = data.get("title") if isinstance(data.get("title"), str) else source.stem
            return Sweep(source.stem, title, source, source, text)
        raise SweepError(f"{source}: neither a sweep file (no `base`) nor a case file")
    unknown = set(data) - {"name", "title", "base", "set", "axes"}
    if unknown:
        raise SweepError(f"{source}: unknown key(s) {sorted(unknown)} (a sweep file takes "
                         "name, title, base, [set] and [axes])")
    if not isinstance(data["base"], str):
        raise SweepError(f"{source}: base must be the path of a case file")
    base = (source.parent / data["base"]).resolve()
    try:
        base_text = base.read_text(encoding="utf-8")
        base_data = tomllib.loads(base_text)
    except OSError as e:
        raise SweepError(f"{source}: base {data['base']!r}: cannot read {base}: "
                         f"{e.strerror or e}") from None
    except tomllib.TOMLDecodeError as e:
        raise SweepError(f"{source}: base {base}: not valid TOML: {e}") from None
    name = data.get("name", source.stem)
    if not isinstance(name, str) or not name or _safe(name) != name:
        raise SweepError(f"{source}: name {name!r} must be a plain folder name")
    title = data.get("title", base_data.get("title", name))
    axes_t = data.get("axes", {})
    fixed = data.get("set", {})
    if not isinstance(axes_t, dict) or not isinstance(fixed, dict):
        raise SweepError(f"{source}: [axes] and [set] must be tables of \"key\" = value")
    axes = [parse_axis(source, k, v) for k, v in axes_t.items()]
    if len({a.name for a in axes}) != len(axes):
        raise SweepError(f"{source}: two axes share a name: {[a.name for a in axes]}")
    for k in fixed:
        try:
            parse_key(k)
        except ValueError as e:
            raise SweepError(f"{source}: set: {e}") from None
    sweep = Sweep(name, str(title), source, base, base_text, axes, dict(fixed))
    # every run's case must be buildable from the base (keys exist where they must)
    for coords in sweep.points():
        sweep.case_text(coords)
    names = [sweep.run_name(c) for c in sweep.points()]
    if len(set(names)) != len(names):
        raise SweepError(f"{source}: two runs get the same folder name; give the axes "
                         "values that differ in their text")
    return sweep


# --- one run (on a worker) ------------------------------------------------------------


def _case_digest(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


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
    settled = _settled(out, spec["case_text"], record)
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


def _settled(out: Path, case_text: str, record: dict[str, Any]) -> dict[str, Any] | None:
    """The record of a run folder that holds a finished run of ``case_text`` (reused), or
    of another case (refused); None when the run is still to be made."""
    try:
        done = finished_record(out, case_text)
    except SweepError as e:
        return {**record, "status": "failed", "error": str(e), "exit_code": None,
                "summary": None, "wall_time_s": 0.0}
    if done is not None:
        return {**done, **record, "status": "done", "reused": True}
    return None


def _run_locked(spec: dict[str, Any], out: Path, record: dict[str, Any],
                lock: int) -> dict[str, Any]:
    case_text = spec["case_text"]
    # the run of a lost worker may have finished while this task waited for the lock
    settled = _settled(out, case_text, record)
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
        record.update({"status": "done", "error": None})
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
              checkpoint_every: str | None = None) -> dict[str, Any]:
    """The plain dict that :func:`run_one` takes on a worker (``spec`` with the binary,
    the threads and the checkpoint interval of its ``fdem run``)."""
    return {"sweep": spec.sweep, "name": spec.name, "label": spec.label, "coords": spec.coords,
            "case_text": spec.case_text, "out": str(spec.out.resolve()),
            "binary": binary, "threads": threads, "checkpoint_every": checkpoint_every}


# --- the driver -------------------------------------------------------------------------


def default_binary() -> str:
    """``$FDEM_BIN``, else ``target/release/fdem`` of this repository, else ``fdem`` on
    PATH."""
    env = os.environ.get("FDEM_BIN")
    if env:
        return str(Path(env).resolve())
    local = repo.ROOT / "target" / "release" / "fdem"
    if local.is_file():
        return str(local)
    found = shutil.which("fdem")
    return found or str(local)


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
            run_one, task_spec(s, self.binary, opts.threads_per_run, opts.checkpoint_every),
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
