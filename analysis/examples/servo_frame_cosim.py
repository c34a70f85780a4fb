"""The specimen FMU in a servo-controlled loading frame FMU, FMU to FMU, run by a real
co-simulation master: DNV's libcosim (``libcosimpy``) or fmpy.

Both masters read the same OSP system structure file
(``servo_frame/OspSystemStructure.xml`` beside this script: the two FMUs, their initial
values, the connections and the step) and run it with the same algorithm, libcosim's
``fixedStep``: at each communication point ``t_k`` both FMUs step from ``t_k`` to
``t_k + h`` with the inputs of ``t_k``, then every connected output is copied to its
input. The fmpy master does exactly that with ``fmpy.fmi2.FMU2Slave`` (and the same
start-up: start values, setupExperiment, enterInitializationMode, one exchange per
simulator, exitInitializationMode, an exchange), so the two give the same series to the
last bit.

The frame (``ServoFrame.fmu``, built from ``fmu/servo_frame/servo_frame.py`` by
``scripts/pack-fmu.sh``) reads the specimen's ``axial_force`` and
``platen_displacement`` and sets its ``platen_velocity``; see that module and
``docs/servo-frame.md`` for the model and its parameters.

Commands (from the repository root, after ``scripts/pack-fmu.sh``)::

    python analysis/examples/servo_frame_cosim.py --master libcosim --out out/frame_cosim
    python analysis/examples/servo_frame_cosim.py --master fmpy --out out/frame_fmpy
    python analysis/examples/servo_frame_cosim.py --master libcosim \\
        --set specimen.element_size=5e-3 --set frame.control_mode=1 --out out/frame_load

``--set SIMULATOR.VARIABLE=VALUE`` overrides an initial value of the system file (its
type from the FMU's model description). The run stops at ``--stop-time`` or, with
``--until-failed`` (the default), ``--after-failure`` seconds after the specimen's
``failed`` output turns true.

Written into ``--out``: ``history.csv`` (one row per communication point, the time and
every recorded variable as ``simulator.variable``, floats with 17 digits) and
``cosim_summary.json`` (master, wall time, steps, the switch, the peak, the load-control
tracking error). ``python analysis/examples/servo_frame_cosim.py --compare`` runs the
comparison of ``docs/servo-frame.md`` (five frames, one master) and draws its figures.

Exit codes: 0 done, 1 the co-simulation failed, 2 bad arguments, a bad system file or no
FMU.
"""

from __future__ import annotations

import argparse
import csv
import gc
import json
import math
import os
import shutil
import sys
import tempfile
import time
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))
import _common as common  # noqa: E402

SYSTEM = Path(__file__).resolve().parent / "servo_frame" / "OspSystemStructure.xml"
OSP_NS = "{http://opensimulationplatform.com/MSMI/OSPSystemStructure}"
MASTERS = ("libcosim", "fmpy")

#: What is recorded at every communication point, by simulator name.
RECORD = {
    "specimen": ("axial_force", "axial_stress", "axial_strain", "platen_displacement",
                 "platen_velocity", "peak_axial_stress", "broken_joints_tensile",
                 "broken_joints_shear", "broken_joints_mixed", "kinetic_energy",
                 "fracture_energy", "failed", "confining_pressure_held",
                 "deviatoric_stress", "lateral_strain", "volumetric_strain"),
    "frame": ("axial_force", "platen_displacement", "platen_velocity", "velocity_command",
              "control_phase", "switch_time", "target_force", "target_displacement",
              "measured_force", "stroke", "actuator_velocity", "frame_force",
              "frame_energy", "platen_kinetic_energy", "confining_pressure",
              "deviatoric_start_time"),
}


#: The columns of ``history.csv``: the time, then ``simulator.variable`` of RECORD.
COLUMNS = ("time",) + tuple(f"{s}.{v}" for s, vs in RECORD.items() for v in vs)


class SystemError_(ValueError):
    """A bad system file, override or FMU."""


@dataclass
class Simulator:
    name: str
    source: Path
    step: float | None
    initial: dict[str, Any] = field(default_factory=dict)  # name -> (type, value)


@dataclass
class System:
    """An OSP system structure file, parsed (the part the two masters use)."""

    path: Path
    start: float
    step: float
    simulators: dict[str, Simulator]
    connections: list[tuple[tuple[str, str], tuple[str, str]]]  # (A, B) as in the file

    @property
    def step_ns(self) -> int:
        return round(self.step * 1e9)


def parse_system(path: Path, fmu_dir: Path | None = None) -> System:
    """Read the OSP system structure file; ``fmu_dir`` replaces the folder of every
    FMU source."""
    try:
        root = ET.parse(path).getroot()
    except (OSError, ET.ParseError) as e:
        raise SystemError_(f"system file {path}: {e}") from None

    def text(tag: str, default: str | None = None) -> str:
        el = root.find(OSP_NS + tag)
        if el is None or el.text is None:
            if default is None:
                raise SystemError_(f"system file {path}: no <{tag}>")
            return default
        return el.text.strip()

    algorithm = text("Algorithm", "fixedStep")
    if algorithm != "fixedStep":
        raise SystemError_(f"system file {path}: algorithm {algorithm!r}; the fmpy master "
                           f"runs fixedStep only")
    try:
        start, step = float(text("StartTime", "0")), float(text("BaseStepSize"))
    except ValueError as e:
        raise SystemError_(f"system file {path}: {e}") from None
    if not (math.isfinite(step) and step > 0):
        raise SystemError_(f"system file {path}: BaseStepSize {step!r} must be > 0")
    sims: dict[str, Simulator] = {}
    for el in root.iter(OSP_NS + "Simulator"):
        name, src = el.get("name"), el.get("source")
        if not name or not src:
            raise SystemError_(f"system file {path}: a Simulator without name or source")
        source = (fmu_dir / Path(src).name) if fmu_dir else (path.parent / src)
        sstep = el.get("stepSize")
        sim = Simulator(name, source.resolve(), float(sstep) if sstep else None)
        if sim.step is not None and abs(sim.step - step) > 1e-12 * step:
            raise SystemError_(f"system file {path}: simulator {name} steps at {sim.step} s, "
                               f"the base step is {step} s; this example runs one step")
        for iv in el.iter(OSP_NS + "InitialValue"):
            var = iv.get("variable")
            typed = list(iv)
            if not var or len(typed) != 1:
                raise SystemError_(f"system file {path}: bad InitialValue in {name}")
            kind = typed[0].tag.removeprefix(OSP_NS)
            sim.initial[var] = (kind, convert(kind, typed[0].get("value", ""), f"{name}.{var}"))
        sims[name] = sim
    conns = []
    for vc in root.iter(OSP_NS + "VariableConnection"):
        ends = [(v.get("simulator"), v.get("name")) for v in vc.iter(OSP_NS + "Variable")]
        if len(ends) != 2 or any(s not in sims or not n for s, n in ends):
            raise SystemError_(f"system file {path}: bad VariableConnection {ends}")
        conns.append((ends[0], ends[1]))
    return System(path, start, step, sims, conns)


def convert(kind: str, value: str, what: str) -> Any:
    try:
        if kind == "Real":
            return float(value)
        if kind == "Integer":
            return int(value)
        if kind == "Boolean":
            if value.lower() not in ("true", "false", "1", "0"):
                raise ValueError(f"not a Boolean: {value!r}")
            return value.lower() in ("true", "1")
        if kind == "String":
            return value
    except ValueError as e:
        raise SystemError_(f"{what}: {e}") from None
    raise SystemError_(f"{what}: unknown type {kind}")


def apply_overrides(system: System, overrides: Sequence[str], kinds) -> None:
    """``SIM.VAR=VALUE`` overrides; ``kinds(sim, var)`` gives the variable's type."""
    for item in overrides:
        key, sep, value = item.partition("=")
        sim, dot, var = key.partition(".")
        if not sep or not dot or sim not in system.simulators:
            raise SystemError_(f"--set {item!r}: expected SIMULATOR.VARIABLE=VALUE with "
                               f"SIMULATOR one of {sorted(system.simulators)}")
        kind = kinds(sim, var)
        system.simulators[sim].initial[var] = (kind, convert(kind, value, key))


# -- the model descriptions ------------------------------------------------------------
def variables(fmu: Path) -> dict[str, tuple[int, str, str]]:
    """name -> (value reference, type, causality) from the FMU's model description."""
    from fmpy import read_model_description

    if not fmu.is_file():
        raise common.MissingFmuError(
            f"no FMU at {fmu}: build and pack them with scripts/pack-fmu.sh (it writes "
            f"target/fmu/FdemSpecimen.fmu and target/fmu/ServoFrame.fmu)")
    try:
        md = read_model_description(str(fmu))
    except Exception as e:  # noqa: BLE001 - fmpy's ValidationError, a bad zip, ...
        raise SystemError_(f"{fmu}: {e}") from None
    return {v.name: (v.valueReference, v.type, v.causality) for v in md.modelVariables}


# -- the two masters -------------------------------------------------------------------
@dataclass
class Run:
    master: str
    columns: list[str]
    rows: list[list[Any]]
    wall_s: float
    steps: int
    error: str | None = None


def stop_rule(args, failed_since: float | None, t: float) -> bool:
    if args.stop_time is not None and t >= args.stop_time - 1e-15:
        return True
    if args.until_failed and failed_since is not None and t >= failed_since + args.after_failure - 1e-15:
        return True
    return t >= args.max_time - 1e-15


#: the FMI callbacks of every fmpy run, kept alive to the process's end (run_fmpy)
_CALLBACKS: list[Any] = []


def run_fmpy(system: System, args, vars_: dict[str, dict]) -> Run:
    """The fixedStep algorithm over ``fmpy.fmi2.FMU2Slave``: what libcosim does."""
    from fmpy import extract
    from fmpy.fmi2 import FMU2Slave
    from fmpy import read_model_description

    from ctypes import byref

    from fmpy.fmi2 import (addLoggerProxy, defaultCallbacks, fmi2CallbackFunctions,
                           fmi2CallbackLoggerTYPE)

    messages: list[str] = []
    labels = ["OK", "WARNING", "DISCARD", "ERROR", "FATAL", "PENDING"]

    def logger(_env, instance, status, _category, message) -> None:
        text = f"[{labels[status] if 0 <= status < 6 else status}] {instance.decode()}: " \
               f"{message.decode(errors='replace')}"
        if status >= 1 or args.verbose:
            print(text, file=sys.stderr)
        if status >= 1:
            messages.append(text)

    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(logger)
    callbacks.allocateMemory = defaultCallbacks.allocateMemory
    callbacks.freeMemory = defaultCallbacks.freeMemory
    addLoggerProxy(byref(callbacks))
    # the callbacks live as long as the process: an FMU may still call its logger while
    # its objects are finalised, and a collected ctypes trampoline is a segmentation fault
    _CALLBACKS.append((callbacks, logger))

    tmp = Path(tempfile.mkdtemp(prefix="fdem-cosim-"))
    slaves: dict[str, Any] = {}
    columns = list(COLUMNS)
    rows: list[list[Any]] = []
    t_wall = time.perf_counter()
    k = 0  # communication steps taken
    error = None
    try:
        for name, sim in system.simulators.items():
            md = read_model_description(str(sim.source))
            unzip = extract(str(sim.source), unzipdir=str(tmp / name))
            s = FMU2Slave(guid=md.guid, unzipDirectory=unzip,
                          modelIdentifier=md.coSimulation.modelIdentifier,
                          instanceName=name)
            # logging on: the FMUs' warnings and errors reach the logger above (which
            # prints OK messages only with --verbose)
            s.instantiate(callbacks=callbacks, loggingOn=True)
            slaves[name] = s
            for var, (kind, value) in sim.initial.items():
                set_value(s, vars_[name], var, value)
        for s in slaves.values():
            s.setupExperiment(startTime=system.start)
            s.enterInitializationMode()
        for _ in range(len(slaves)):
            exchange(system, slaves, vars_)
        for s in slaves.values():
            s.exitInitializationMode()
        exchange(system, slaves, vars_)
        failed_since = None
        t = system.start
        while not stop_rule(args, failed_since, t):
            # libcosim's times: integer nanoseconds, t = ns / 1e9, and the step the
            # difference of the two ends (its to_double_duration)
            t = (round(system.start * 1e9) + k * system.step_ns) / 1e9
            h = (round(system.start * 1e9) + (k + 1) * system.step_ns) / 1e9 - t
            for s in slaves.values():
                s.doStep(currentCommunicationPoint=t, communicationStepSize=h)  # raises
            k += 1
            t = (round(system.start * 1e9) + k * system.step_ns) / 1e9
            # recorded as libcosim's observer sees it: outputs after the step, inputs
            # as they were over the step (before the exchange)
            row = record(slaves, vars_, t)
            exchange(system, slaves, vars_)
            rows.append(row)
            if failed_since is None and row[columns.index("specimen.failed")]:
                failed_since = t
        for s in slaves.values():
            s.terminate()
    except Exception as e:  # an FMU's Error: the series so far is kept
        error = f"{type(e).__name__}: {e}" + "".join(f"; {m}" for m in messages[-3:])
    finally:
        # the garbage an FMU's Python left (pythonfmu's slave and the traceback of its
        # error, in reference cycles) collected while its library is still loaded:
        # freeInstance unloads it, and a later collection would call into unmapped code
        # (a segmentation fault at exit after a frame's fatal error)
        gc.collect()
        for s in slaves.values():
            try:
                s.freeInstance()
            except Exception:  # noqa: BLE001 - freeing after an error
                pass
        shutil.rmtree(tmp, ignore_errors=True)
    return Run("fmpy", columns, rows, time.perf_counter() - t_wall, k, error)


def set_value(s, table: dict, var: str, value: Any) -> None:
    if var not in table:
        raise SystemError_(f"{s.instanceName}: no variable {var!r}")
    vr, kind, _ = table[var]
    {"Real": s.setReal, "Integer": s.setInteger, "Boolean": s.setBoolean,
     "String": s.setString}[kind]([vr], [value])


def get_value(s, table: dict, var: str) -> Any:
    vr, kind, _ = table[var]
    return {"Real": s.getReal, "Integer": s.getInteger, "Boolean": s.getBoolean,
            "String": s.getString}[kind]([vr])[0]


def exchange(system: System, slaves: dict, vars_: dict) -> None:
    """Every connection, output to input, in the file's order (libcosim's transfer)."""
    for a, b in system.connections:
        (src, out), (dst, inp) = orient(a, b, vars_)
        set_value(slaves[dst], vars_[dst], inp, get_value(slaves[src], vars_[src], out))


def orient(a, b, vars_):
    ca, cb = vars_[a[0]][a[1]][2], vars_[b[0]][b[1]][2]
    if ca == "output" and cb == "input":
        return a, b
    if cb == "output" and ca == "input":
        return b, a
    raise SystemError_(f"connection {a} - {b}: needs one output and one input "
                       f"(causalities {ca}, {cb})")


def record(slaves, vars_, t) -> list[Any]:
    row: list[Any] = [t]
    for sim, names in RECORD.items():
        for v in names:
            row.append(get_value(slaves[sim], vars_[sim], v))
    return row


def run_libcosim(system: System, args, vars_: dict[str, dict]) -> Run:
    """libcosim in a child process: libcosim (libcosimpy 0.0.6) ends its process with
    std::terminate (SIGABRT) when an FMU returns Error or Fatal during initialisation
    (its thread pool does not pass the exception on), so the child takes that and this
    process reports it, with the FMUs' own messages from libcosim's log."""
    import multiprocessing
    import pickle

    with tempfile.TemporaryDirectory(prefix="fdem-libcosim-") as tmp:
        result, log = Path(tmp) / "run.pickle", Path(tmp) / "libcosim.log"
        t0 = time.perf_counter()
        child = multiprocessing.get_context("spawn").Process(
            target=_libcosim_child, args=(system, args, vars_, result, log, Path(tmp)))
        child.start()
        child.join()
        text = log.read_text(errors="replace") if log.is_file() else ""
        if text:
            sys.stderr.write(text)
        if result.is_file():
            with open(result, "rb") as fh:
                return pickle.load(fh)
        said = [ln.strip() for ln in text.splitlines() if ln.strip()][-2:]
        code = child.exitcode
        how = f"signal {-code}" if code is not None and code < 0 else f"exit code {code}"
        columns = list(COLUMNS)
        return Run("libcosim", columns, [], time.perf_counter() - t0, 0,
                   f"libcosim ended with {how}; its log ends: " + (" ".join(said) or "(empty)"))


def _libcosim_child(system, args, vars_, result: Path, log: Path, folder: Path) -> None:
    import pickle

    fd = os.open(log, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
    os.dup2(fd, 2)  # libcosim's log (and a terminate's message) into the file
    # libcosim unpacks the FMUs under TMPDIR: the parent's folder, removed even when
    # libcosim aborts this process
    os.environ["TMPDIR"] = str(folder)
    tempfile.tempdir = str(folder)
    run = _run_libcosim(system, args, vars_, folder)
    with open(result, "wb") as fh:
        pickle.dump(run, fh)


def _run_libcosim(system: System, args, vars_: dict[str, dict], folder: Path) -> Run:
    """libcosim's own OSP loader and fixedStep algorithm, stepped one base step at a
    time; a last-value observer records every communication point. The system file goes
    into ``folder``, which the parent process owns and removes: a child that libcosim
    aborts leaves nothing behind."""
    from libcosimpy.CosimEnums import CosimExecutionState
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(CosimLogLevel.TRACE if args.verbose else CosimLogLevel.WARNING)
    columns = list(COLUMNS)
    rows: list[list[Any]] = []
    t_wall = time.perf_counter()
    k = 0  # communication steps taken
    error = None
    osp = write_system(system, folder)
    try:
        ex = CosimExecution.from_osp_config_file(str(osp))
    except AssertionError as e:
        return Run("libcosim", columns, rows, time.perf_counter() - t_wall, 0,
                   f"libcosim could not load the system: {e}")
    index = {info.name.decode(): info.index for info in ex.slave_infos()}
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)

    def read(t: float) -> list[Any]:
        row: list[Any] = [t]
        for sim, names in RECORD.items():
            for v in names:
                vr, kind, _ = vars_[sim][v]
                getter = {"Real": obs.last_real_values,
                          "Integer": obs.last_integer_values,
                          "Boolean": obs.last_boolean_values}[kind]
                row.append(getter(index[sim], [vr])[0])
        return row

    failed_since = None
    t = system.start
    fcol = columns.index("specimen.failed")
    while True:
        ok = ex.step(1)  # the first call initialises, then takes the first step
        if not ok or ex.status().state == CosimExecutionState.ERROR:
            error = f"libcosim: {last_error()}"
            break
        k += 1
        t = (round(system.start * 1e9) + k * system.step_ns) / 1e9
        row = read(t)
        rows.append(row)
        if failed_since is None and row[fcol]:
            failed_since = t
        if stop_rule(args, failed_since, t):
            break
    del read  # the observer and the execution go with this frame
    return Run("libcosim", columns, rows, time.perf_counter() - t_wall, k, error)


def write_system(system: System, folder: Path) -> Path:
    """The system as an OSP file with absolute FMU paths and the overridden initial
    values (libcosim reads it)."""
    root = ET.Element("OspSystemStructure", xmlns=OSP_NS.strip("{}"), version="0.1")
    ET.SubElement(root, "StartTime").text = repr(system.start)
    ET.SubElement(root, "BaseStepSize").text = repr(system.step)
    ET.SubElement(root, "Algorithm").text = "fixedStep"
    sims = ET.SubElement(root, "Simulators")
    for sim in system.simulators.values():
        el = ET.SubElement(sims, "Simulator", name=sim.name, source=str(sim.source),
                           stepSize=repr(system.step))
        ivs = ET.SubElement(el, "InitialValues")
        for var, (kind, value) in sim.initial.items():
            iv = ET.SubElement(ivs, "InitialValue", variable=var)
            text = (("true" if value else "false") if kind == "Boolean" else
                    repr(value) if kind == "Real" else str(value))
            ET.SubElement(iv, kind, value=text)
    conns = ET.SubElement(root, "Connections")
    for a, b in system.connections:
        vc = ET.SubElement(conns, "VariableConnection")
        for s, n in (a, b):
            ET.SubElement(vc, "Variable", simulator=s, name=n)
    out = folder / "OspSystemStructure.xml"
    ET.ElementTree(root).write(out, xml_declaration=True, encoding="utf-8")
    return out


def last_error() -> str:
    from libcosimpy.CosimExecution import get_last_error_message  # noqa: PLC0415

    return get_last_error_message()


# -- results ---------------------------------------------------------------------------
def column(run: Run, name: str) -> list[Any]:
    i = run.columns.index(name)
    return [r[i] for r in run.rows]


def summarise(run: Run, settle_time: float) -> dict[str, Any]:
    """The numbers of a run: the switch, the peak, the load-control tracking error."""
    t = column(run, "time")
    f = column(run, "specimen.axial_force")
    sig = column(run, "specimen.axial_stress")
    phase = column(run, "frame.control_phase")
    target = column(run, "frame.target_force")
    got = column(run, "frame.axial_force")
    failed = column(run, "specimen.failed")
    out: dict[str, Any] = {"master": run.master, "wall_s": round(run.wall_s, 3),
                           "steps": run.steps, "error": run.error,
                           "end_time_s": t[-1] if t else None}
    if not t:
        return out
    ipk = max(range(len(sig)), key=lambda i: sig[i])
    out["peak_axial_stress_pa"] = sig[ipk]
    out["peak_time_s"] = t[ipk]
    out["failed_at_s"] = next((ti for ti, fl in zip(t, failed) if fl), None)
    q = column(run, "specimen.deviatoric_stress")
    iq = max(range(len(q)), key=lambda i: q[i])
    out["peak_deviatoric_stress_pa"] = q[iq]
    out["peak_deviatoric_time_s"] = t[iq]
    switches = [i for i in range(1, len(phase)) if phase[i] != phase[i - 1]]
    out["phase_changes"] = len(switches)
    # the switch to displacement control (the hydrostatic stage's end is not one)
    to_disp = [i for i in switches if phase[i] == 1 and phase[i - 1] == 0]
    if to_disp:
        i = to_disp[0]
        out["switch_time_s"] = column(run, "frame.switch_time")[i]
        out["force_at_switch_n_per_m"] = column(run, "frame.measured_force")[i]
    # a confined test: the cell pressure the specimen held against the frame's, the
    # hydrostatic stage's end and how well the axial stress stayed on the cell pressure
    cell = column(run, "frame.confining_pressure")
    held = column(run, "specimen.confining_pressure_held")
    p_c = max(cell)
    if p_c > 0:
        t_d = column(run, "frame.deviatoric_start_time")[-1]
        out["confining_pressure_pa"] = p_c
        out["deviatoric_start_time_s"] = t_d if t_d >= 0 else None
        # the specimen holds over the step from t_k the frame's pressure of t_k
        out["pressure_received_max_abs_diff"] = max(
            (abs(a - b) for a, b in zip(cell[:-1], held[1:])), default=0.0)
        hyd = [abs(si - ci) / p_c for tk, si, ci, ph in zip(t, sig, cell, phase)
               if ph == 3 and tk >= settle_time / 5]
        if hyd:
            out["hydrostatic_hold_max"] = max(hyd)
        settle_time += t_d if t_d > 0 else 0.0
    # tracking over the load-control phase: the specimen's force at t_k against the
    # frame's target for t_k, after the start-up transient
    # (and before the peak: under load control to the end the failure is not tracking)
    errs = [abs(fi - ti) / ti for tk, fi, ti, ph in zip(t, f, target, phase)
            if ph == 0 and settle_time <= tk < t[ipk] and ti > 0]
    if errs:
        out["load_tracking_rms"] = math.sqrt(sum(e * e for e in errs) / len(errs))
        out["load_tracking_max"] = max(errs)
        out["load_tracking_points"] = len(errs)
    # the frame received the specimen's force: its input over the step from t_k (the
    # row of t_k+1) is the specimen's output at t_k (the row of t_k)
    out["force_received_max_abs_diff"] = max(
        (abs(a - b) for a, b in zip(f[:-1], got[1:])), default=0.0)
    vel = column(run, "specimen.platen_velocity")
    out["max_platen_velocity_m_per_s"] = max(vel)
    out["max_frame_energy_j_per_m"] = max(column(run, "frame.frame_energy"))
    return out


def write_history(run: Run, path: Path) -> None:
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(run.columns)
        for r in run.rows:
            w.writerow([repr(float(x)) if isinstance(x, float) else int(x) for x in r])


# -- the command -----------------------------------------------------------------------
def make_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        description="Specimen FMU + servo frame FMU from an OSP system structure file, run "
                    "by libcosim or by fmpy (the same fixedStep algorithm).")
    p.add_argument("--master", choices=MASTERS, default="libcosim",
                   help="the co-simulation master [default: libcosim]")
    p.add_argument("--system", type=Path, default=SYSTEM,
                   help="OSP system structure file [default: servo_frame/"
                        "OspSystemStructure.xml beside this script]")
    p.add_argument("--fmu-dir", type=Path, default=None,
                   help="folder of the FMUs (replaces the folder of each source in the "
                        "system file) [default: the file's paths, target/fmu]")
    p.add_argument("--set", action="append", default=[], metavar="SIM.VAR=VALUE",
                   help="override an initial value of the system file (repeatable)")
    p.add_argument("--stop-time", type=float, default=None,
                   help="stop at this time [s] [default: see --until-failed]")
    p.add_argument("--until-failed", action=argparse.BooleanOptionalAction, default=True,
                   help="stop --after-failure after the specimen's failed output turns "
                        "true [default: on]")
    p.add_argument("--after-failure", type=float, default=2e-4,
                   help="time run on after failure [s] [default: 2e-4]")
    p.add_argument("--max-time", type=float, default=0.02,
                   help="backstop [s] [default: 0.02]")
    p.add_argument("--settle-time", type=float, default=5e-4,
                   help="start-up transient left out of the tracking error [s] "
                        "[default: 5e-4]")
    p.add_argument("--compare", action="store_true",
                   help="run the comparison of docs/servo-frame.md (five frames) with "
                        "--master and draw its figures into --out")
    p.add_argument("--verbose", action="store_true", help="the FMUs' and libcosim's logs")
    p.add_argument("--out", type=Path, default=Path("out/servo_frame"),
                   help="output folder [default: out/servo_frame]")
    return p


def load(args) -> tuple[System, dict[str, dict]]:
    system = parse_system(args.system, args.fmu_dir)
    vars_ = {name: variables(sim.source) for name, sim in system.simulators.items()}
    for name in RECORD:
        if name not in system.simulators:
            raise SystemError_(f"system file {args.system}: no simulator named {name!r} "
                               f"(this example records {sorted(RECORD)})")
        missing = [v for v in RECORD[name] if v not in vars_[name]]
        if missing:
            raise SystemError_(f"{name} ({system.simulators[name].source.name}) has no "
                               f"{missing}")

    def kind(sim: str, var: str) -> str:
        if var not in vars_[sim]:
            raise SystemError_(f"--set {sim}.{var}: {sim} has no variable {var!r}")
        return vars_[sim][var][1]

    apply_overrides(system, args.set, kind)
    for name, sim in system.simulators.items():
        for var in sim.initial:
            kind(name, var)
    return system, vars_


def run_system(system: System, args, vars_) -> Run:
    return (run_libcosim if args.master == "libcosim" else run_fmpy)(system, args, vars_)


def main(argv: Sequence[str] | None = None) -> int:
    args = make_parser().parse_args(argv)
    why = common.missing_fmpy()
    if why is not None:
        print(f"error: {why}", file=sys.stderr)
        return common.EXIT_USAGE
    for name in ("stop_time", "after_failure", "max_time", "settle_time"):
        v = getattr(args, name)
        if v is not None and not (math.isfinite(v) and v >= 0):
            print(f"error: --{name.replace('_', '-')} {v!r}: must be a finite number >= 0",
                  file=sys.stderr)
            return common.EXIT_USAGE
    try:
        system, vars_ = load(args)
    except (SystemError_, common.MissingFmuError) as e:
        print(f"error: {e}", file=sys.stderr)
        return common.EXIT_USAGE
    if args.compare:
        return compare_frames(system, args, vars_)
    args.out.mkdir(parents=True, exist_ok=True)
    run = run_system(system, args, vars_)
    summary = summarise(run, args.settle_time)
    write_history(run, args.out / "history.csv")
    (args.out / "cosim_summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    print(json.dumps(summary, indent=2))
    if run.error:
        print(f"error: {run.error}", file=sys.stderr)
        return common.EXIT_FAILED
    return common.EXIT_OK



#: The comparison of docs/servo-frame.md: name -> (label, frame overrides).
SCENARIOS = {
    "stiff_displacement": ("load, then platen displacement; frame 1.5e12 N/m2",
                           {"control_mode": 2, "frame_stiffness": 1.5e12}),
    "displacement": ("load, then platen displacement; frame 1.5e11 N/m2 (default)",
                     {"control_mode": 2}),
    "load": ("load control to the end; frame 1.5e11 N/m2", {"control_mode": 1}),
    "soft_stroke": ("stroke at 0.1 m/s; soft frame 1.5e10 N/m2",
                    {"control_mode": 0, "frame_stiffness": 1.5e10}),
    "rigid": ("reference: stroke at 0.1 m/s, frame 1e14 N/m2 (a rigid platen)",
              {"control_mode": 0, "frame_stiffness": 1e14}),
}


def compare_frames(system: System, args, vars_) -> int:
    """Run every scenario of :data:`SCENARIOS` with ``args.master`` and draw the
    figures of docs/servo-frame.md into ``args.out``."""
    import copy

    args.out.mkdir(parents=True, exist_ok=True)
    runs: dict[str, Run] = {}
    table: dict[str, Any] = {}
    for name, (label, overrides) in SCENARIOS.items():
        sys_ = copy.deepcopy(system)
        for var, value in overrides.items():
            kind = vars_["frame"][var][1]
            sys_.simulators["frame"].initial[var] = (kind, value)
        run = run_system(sys_, args, vars_)
        folder = args.out / name
        folder.mkdir(exist_ok=True)
        write_history(run, folder / "history.csv")
        summary = summarise(run, args.settle_time)
        summary["label"] = label
        summary["frame_overrides"] = overrides
        (folder / "cosim_summary.json").write_text(json.dumps(summary, indent=2) + "\n")
        print(f"[{name}] {label}: peak {summary.get('peak_axial_stress_pa', float('nan')) / 1e6:.2f}"
              f" MPa, failed at {summary.get('failed_at_s')}, max platen velocity "
              f"{summary.get('max_platen_velocity_m_per_s', float('nan')):.3f} m/s, "
              f"{summary['wall_s']:.1f} s", flush=True)
        runs[name], table[name] = run, summary
    (args.out / "compare_summary.json").write_text(json.dumps(table, indent=2) + "\n")
    plot_compare(runs, args.out, args.settle_time)
    return common.EXIT_FAILED if any(r.error for r in runs.values()) else common.EXIT_OK


def plot_compare(runs: dict[str, Run], out: Path, settle_time: float) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    # 1. the load-control phase of the default system: target against achieved
    run = runs["displacement"]
    t = [x * 1e3 for x in column(run, "time")]
    sig = column(run, "specimen.axial_stress")
    f = column(run, "specimen.axial_force")
    target = column(run, "frame.target_force")
    phase = column(run, "frame.control_phase")
    width = [fi / si for fi, si in zip(f, sig) if si > 0]
    w = width[len(width) // 2] if width else 0.06
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    load = [i for i, p in enumerate(phase) if p == 0]
    a1.plot([t[i] for i in load], [target[i] / w / 1e6 for i in load], "k--",
            label="target (load_rate t) / W")
    a1.plot(t, [s / 1e6 for s in sig], label="achieved axial_stress")
    sw = [i for i in range(1, len(phase)) if phase[i] != phase[i - 1]]
    if sw:
        a1.axvline(t[sw[0]], color="grey", lw=0.8)
        a1.text(t[sw[0]], 5, " switch to displacement control", color="grey")
    a1.set_ylabel("axial stress [MPa]")
    a1.legend(loc="upper left")
    a2.plot([t[i] for i in load if target[i] > 0],
            [100 * (f[i] - target[i]) / target[i] for i in load if target[i] > 0])
    a2.axvline(settle_time * 1e3, color="grey", lw=0.8, ls=":")
    a2.set_ylim(-10, 10)
    a2.set_ylabel("(F - F*) / F* [%]")
    a2.set_xlabel("time [ms]")
    fig.suptitle("Load control through the servo frame FMU (libcosim / fmpy)")
    fig.tight_layout()
    fig.savefig(out / "load_tracking.png", dpi=120)
    plt.close(fig)

    # 2. stress-strain of every scenario, and the failure on the time scale of the
    # failure: stress and platen velocity against the time from each run's peak
    fig, (b1, b2, b3) = plt.subplots(1, 3, figsize=(16, 4.8))
    for name, r in runs.items():
        label = SCENARIOS[name][0]
        style = {"color": "k", "ls": ":", "lw": 1.2} if name == "rigid" else {}
        sig = [x / 1e6 for x in column(r, "specimen.axial_stress")]
        if not sig:
            continue
        tt = column(r, "time")
        ipk = max(range(len(sig)), key=lambda i: sig[i])
        rel = [(x - tt[ipk]) * 1e6 for x in tt]
        b1.plot([e * 100 for e in column(r, "specimen.axial_strain")], sig, label=label,
                **style)
        b2.plot(rel, sig, label=label, **style)
        b3.plot(rel, column(r, "specimen.platen_velocity"), label=label, **style)
    b1.set_xlabel("axial strain (platen displacement / H) [%]")
    b1.set_ylabel("axial stress [MPa]")
    b1.legend(fontsize=7, loc="lower left")
    for ax in (b2, b3):
        ax.set_xlim(-150, 250)
        ax.set_xlabel("time from the peak [us]")
    b2.set_ylabel("axial stress [MPa]")
    b3.set_ylabel("platen velocity [m/s]")
    fig.suptitle("The post-peak branch: displacement control against load control and a "
                 "soft frame (the dotted line: a rigid platen at 0.1 m/s)")
    fig.tight_layout()
    fig.savefig(out / "post_peak.png", dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
