"""Model-based random testing of both FMUs (FMI 2 and FMI 3) with hypothesis.

A hypothesis state machine drives two instances at once through fmpy's low-level API
with random call sequences over the exported functions:

- set-up and initialization, including a bad stop time;
- inputs, finite and not (NaN, infinite, negative friction, a velocity that blows the
  mesh up);
- parameters, valid and not, before and after initialization;
- DoStep with good, zero, negative, non-finite, too long and huge step sizes, at the
  right and at a wrong communication point, up to and past a stop time;
- outputs, unknown value references, wrong types;
- FMU states: get, set (also across the two instances), free, serialise, deserialise,
  and junk, truncated, empty and other-model blobs;
- Terminate, Reset, the status queries of FMI 2.

A model of the state machine (``docs/fmu.md``: the phases, which call each phase
allows, what is refused and what a refusal leaves) predicts every call's status and
what follows from it. The checks:

- each call returns the predicted status, and every refusal is logged;
- the outputs after a state restore equal, bit for bit, those seen when the state was
  taken;
- after a Discard, a state restore or a Reset recovers, as documented.

No crash, no hang: a watchdog dumps the stacks and kills the run after
``WATCHDOG_S``. Leaks are ``scripts/leakcheck.sh``'s part (valgrind).

The size: ``FDEM_FMU_RANDOM_EXAMPLES`` sequences of ``FDEM_FMU_RANDOM_STEPS`` calls per
version. The defaults are 40 and 30, in a fixed order (derandomised) so that the test
command is repeatable. The documented longer run sets the variable, which also draws
new sequences each time:

    FDEM_FMU_RANDOM_EXAMPLES=500 .venv/bin/python -m pytest -q analysis/tests/test_fmu_random.py

All on the shipped UCS case at h = 5 mm (700 triangles, dt = 6.33e-8 s). The steps that
are taken are at most 5 us long, so that one call costs milliseconds.
"""

from __future__ import annotations

import faulthandler
import re
import math
import os
from collections import Counter
from ctypes import byref
from dataclasses import dataclass, field

import pytest

hypothesis = pytest.importorskip("hypothesis")

from fmpy.fmi1 import FMICallException  # noqa: E402
from fmpy.fmi3 import fmi3Boolean, fmi3Float64  # noqa: E402
from hypothesis import HealthCheck, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from hypothesis.stateful import (  # noqa: E402
    RuleBasedStateMachine,
    initialize,
    precondition,
    rule,
    run_state_machine_as_test,
)
from test_fmu import H, Slave, unpacked  # noqa: E402,F401  (unpacked: the fixture)

OK, WARNING, DISCARD, ERROR = 0, 1, 2, 3
INST, INIT, STEP, FAILED, TERM = "instantiated", "initialization", "step", "failed", "terminated"
GET_OK = {INIT, STEP, FAILED, TERM}  # getters, FMU states (docs/fmu.md, fmu/src/instance/phase.rs)
SET_INPUT_OK = {INST, INIT, STEP}
SET_PARAMETER_OK = {INST, INIT}
STATUS_OK = {STEP, FAILED, TERM}  # fmi2Get*Status
START_VELOCITY, START_FRICTION = 0.1, 0.5
MAX_SUBSTEPS = 1_000_000  # the parameter's start value
WATCHDOG_S = 900

#: (call kind, status) -> count over the test (printed, and checked for coverage)
SEEN: Counter = Counter()

EXAMPLES = int(os.environ.get("FDEM_FMU_RANDOM_EXAMPLES", "40"))
STEPS = int(os.environ.get("FDEM_FMU_RANDOM_STEPS", "30"))

OUTPUTS_REAL = ("axial_force", "axial_stress", "axial_strain", "platen_displacement",
                "peak_axial_stress", "crack_length_tensile", "crack_length_shear",
                "kinetic_energy", "fracture_energy")
OUTPUTS_INT = ("broken_joints_tensile", "broken_joints_shear", "broken_joints_mixed",
               "damaged_joints", "fragments")

VELOCITIES = st.sampled_from([0.1, 0.0, -0.05, 2.0, 1e308, math.nan, math.inf, -math.inf])
FRICTIONS = st.sampled_from([0.5, 0.0, 2.0, -0.1, math.nan, math.inf])
STEP_KINDS = st.sampled_from(["small", "small", "small", "zero", "negative", "nan", "inf",
                              "too_long", "huge"])
BLOBS = st.sampled_from(["good", "truncated", "junk", "empty", "header_only", "other_model"])


@dataclass
class Saved:
    """An FMU state handle and what the model knows of it."""

    handle: object
    owner: int  # the instance that made it (and frees it)
    t: float
    velocity: float
    friction: float
    outputs: dict | None  # None: from the other model (never restorable here)


@dataclass
class Model:
    """What one instance should be in."""

    phase: str = INST
    t: float = 0.0
    stop: float | None = None
    built: bool = False  # the solver exists (after ExitInitializationMode or a read)
    velocity: float = START_VELOCITY
    friction: float = START_FRICTION
    expect: dict | None = None  # outputs the next read must give (after a restore)
    wants_stop: bool = False  # the FMU asks to terminate: after a Discard, until a restore
    log_len: int = 0
    calls: list[str] = field(default_factory=list)


TRACE = os.environ.get("FDEM_FMU_RANDOM_TRACE")


def status_of(f, *args, **kwargs):
    """(status, result) of an fmpy call: fmpy raises on Discard, Error and Fatal.
    With ``FDEM_FMU_RANDOM_TRACE=FILE`` every call is written there first (a crash then
    names its call)."""
    if TRACE:
        with open(TRACE, "a") as out:
            out.write(f"{getattr(f, '__qualname__', f)} {args!r:.200} {kwargs!r:.200}\n")
    try:
        return OK, f(*args, **kwargs)
    except FMICallException as e:
        return e.status, None


class FmuMachine(RuleBasedStateMachine):
    """Two instances of one FMI version against :class:`Model`."""

    unpacked: dict = {}
    version: int = 2
    other_blob: bytes = b""

    def __init__(self):
        super().__init__()
        self.slaves = [Slave(self.unpacked, self.version, name=f"rand{i}") for i in (0, 1)]
        self.models = [Model(log_len=len(s.log.messages)) for s in self.slaves]
        self.saved: list[Saved] = []
        self.blobs: list[tuple[bytes, Saved]] = []
        self.real = self.slaves[0].vr

    # ------------------------------------------------------------------ helpers

    def fmu(self, i):
        return self.slaves[i].fmu

    def expect(self, i, what, status, want):
        """``status`` must be ``want``; a refusal must be logged."""
        m, s = self.models[i], self.slaves[i]
        m.calls.append(f"{what} -> {status}")
        SEEN[(what.split("(")[0].split(" v=")[0].split(" =")[0], status)] += 1
        assert status == want, (f"instance {i} ({self.version}) in phase {m.phase}: {what} "
                                f"returned {status}, the model says {want}\n"
                                + "\n".join(m.calls[-12:]) + "\nlog:\n"
                                + "\n".join(x[2] for x in s.log.messages[-6:]))
        if status in (DISCARD, ERROR):
            assert len(s.log.messages) > m.log_len, f"{what}: status {status} logged nothing"
        m.log_len = len(s.log.messages)

    def set_reals(self, i, names, values):
        f = self.fmu(i).setReal if self.version == 2 else self.fmu(i).setFloat64
        return status_of(f, [self.real[n] for n in names], list(values))[0]

    def set_int(self, i, name, value):
        f = self.fmu(i).setInteger if self.version == 2 else self.fmu(i).setInt32
        return status_of(f, [self.real[name]], [value])[0]

    def read(self, i):
        """(status, outputs) of every output at once, as a master reads them."""
        fmu = self.fmu(i)
        get_r = fmu.getReal if self.version == 2 else fmu.getFloat64
        get_i = fmu.getInteger if self.version == 2 else fmu.getInt32
        s1, r = status_of(get_r, [self.real[n] for n in OUTPUTS_REAL])
        s2, n = status_of(get_i, [self.real[n] for n in OUTPUTS_INT])
        s3, b = status_of(fmu.getBoolean, [self.real["failed"]])
        statuses = {s1, s2, s3}
        assert len(statuses) == 1, statuses
        if s1 != OK:
            return s1, None
        return OK, {**dict(zip(OUTPUTS_REAL, r)), **dict(zip(OUTPUTS_INT, n)),
                    "failed": b[0]}

    def set_up(self, i):
        """The parameters every instance runs with (the instance and Reset start at the
        case's 1 mm and all cores)."""
        self.expect(i, "element_size = H", self.set_reals(i, ["element_size"], [H]), OK)
        self.expect(i, "threads = 1", self.set_int(i, "threads", 1), OK)

    # ------------------------------------------------------------------ set-up

    @rule(i=st.integers(0, 1), stop=st.sampled_from([None, None, "near", "far", "bad"]))
    def enter_initialization(self, i, stop):
        m = self.models[i]
        stop_time = {None: None, "near": m.t + 1.2e-5, "far": 1.0, "bad": -1.0}[stop]
        want = OK if m.phase == INST and stop != "bad" else ERROR
        fmu = self.fmu(i)
        if self.version == 2:
            s = status_of(fmu.setupExperiment, startTime=0.0, stopTime=stop_time)[0]
            if m.phase == INST:
                self.expect(i, f"setupExperiment(stop={stop_time})", s, want)
                if s != OK:
                    return
                s = status_of(fmu.enterInitializationMode)[0]
            self.expect(i, "enterInitializationMode", s, want)
        else:
            s = status_of(fmu.enterInitializationMode, startTime=0.0, stopTime=stop_time)[0]
            self.expect(i, f"enterInitializationMode(stop={stop_time})", s, want)
        if want == OK:
            m.phase, m.stop, m.t = INIT, stop_time, 0.0

    @initialize()
    def first_instance_running(self):
        """Instance 0 starts in Step Mode (most calls need a running instance); instance
        1 starts instantiated."""
        self.enter_initialization(0, None)
        self.exit_initialization(0)

    @rule(i=st.integers(0, 1), stop=st.sampled_from([None, "near", "far"]))
    def bring_up(self, i, stop):
        """EnterInitializationMode then ExitInitializationMode, as a master does."""
        self.enter_initialization(i, stop)
        self.exit_initialization(i)

    @precondition(lambda self: any(m.phase == STEP for m in self.models))
    @rule(small=st.floats(1e-9, 5e-6), n=st.integers(1, 4))
    def steps(self, small, n):
        """A few good steps of a running instance (the calls a master makes most)."""
        i = next(k for k, m in enumerate(self.models) if m.phase == STEP)
        for _ in range(n):
            self.do_step(i, "small", False, small)

    @precondition(lambda self: any(m.phase == STEP for m in self.models))
    @rule(small=st.floats(1e-9, 5e-6))
    def blow_up(self, small):
        """An absurd platen velocity (1e308 m/s): the step inverts a triangle, returns
        Discard and leaves the state of before it."""
        i = next(k for k, m in enumerate(self.models) if m.phase == STEP)
        self.set_inputs(i, 1e308, START_FRICTION)
        self.do_step(i, "small", False, small)

    @rule(i=st.integers(0, 1))
    def exit_initialization(self, i):
        m = self.models[i]
        s = status_of(self.fmu(i).exitInitializationMode)[0]
        want = OK if m.phase == INIT else ERROR
        self.expect(i, "exitInitializationMode", s, want)
        if want == OK:
            m.phase, m.built = STEP, True

    @rule(i=st.integers(0, 1), v=VELOCITIES, mu=FRICTIONS)
    def set_inputs(self, i, v, mu):
        m = self.models[i]
        valid = math.isfinite(v) and math.isfinite(mu) and mu >= 0
        want = OK if m.phase in SET_INPUT_OK and valid else ERROR
        s = self.set_reals(i, ["platen_velocity", "platen_friction"], [v, mu])
        self.expect(i, f"set inputs v={v} mu={mu}", s, want)
        if want == OK:  # all or nothing
            m.velocity, m.friction = v, mu

    @rule(i=st.integers(0, 1),
          which=st.sampled_from([("element_size", H), ("element_size", math.nan),
                                 ("element_size", -1.0), ("element_size", math.inf),
                                 ("threads", 1), ("threads", -3), ("max_substeps", 0),
                                 ("max_substeps", MAX_SUBSTEPS), ("case", ""),
                                 ("overwrite", False)]))
    def set_parameter(self, i, which):
        m = self.models[i]
        name, value = which
        valid = {"element_size": lambda x: math.isfinite(x) and x >= 0,
                 "threads": lambda x: x >= 0, "max_substeps": lambda x: x >= 1,
                 "case": lambda x: x != "", "overwrite": lambda x: True}[name](value)
        want = OK if m.phase in SET_PARAMETER_OK and valid else ERROR
        fmu = self.fmu(i)
        if name == "case":
            s = status_of(fmu.setString, [self.real[name]], [value])[0]
        elif name == "overwrite":
            s = status_of(fmu.setBoolean, [self.real[name]], [value])[0]
        elif name in ("threads", "max_substeps"):
            s = self.set_int(i, name, value)
        else:
            s = self.set_reals(i, [name], [value])
        self.expect(i, f"set {name} = {value!r}", s, want)
        # a parameter set in Initialization Mode drops a model built there (it is built
        # again, the same, when needed); max_substeps and overwrite do not touch it
        if want == OK and m.phase == INIT and name in ("element_size", "threads"):
            m.built = False

    # ------------------------------------------------------------------ stepping

    @rule(i=st.integers(0, 1), kind=STEP_KINDS, wrong_point=st.booleans(),
          small=st.floats(1e-9, 5e-6))
    def do_step(self, i, kind, wrong_point, small):
        m = self.models[i]
        h = {"small": small, "zero": 0.0, "negative": -1e-6, "nan": math.nan,
             "inf": math.inf, "too_long": 1.0, "huge": 1e300}[kind]
        cp = m.t + (3e-6 if wrong_point else 0.0)
        fits = m.stop is None or m.t + h <= m.stop * (1 + 1e-12) + 1e-9 * h
        ok = m.phase == STEP and kind == "small" and not wrong_point and fits
        fmu = self.fmu(i)
        if self.version == 2:
            s = status_of(fmu.doStep, currentCommunicationPoint=cp, communicationStepSize=h)[0]
            last = None
        else:  # the raw call: fmpy raises on Discard before lastSuccessfulTime is read
            ev, term, early, last_t = fmi3Boolean(), fmi3Boolean(), fmi3Boolean(), fmi3Float64()
            s = fmu.dll.fmi3DoStep(fmu.component, cp, h, fmi3Boolean(True), byref(ev),
                                   byref(term), byref(early), byref(last_t))
            last = last_t.value
        what = f"doStep(t={cp!r}, h={h!r}) v={m.velocity}"
        if ok and abs(m.velocity) > 1e6 and s == DISCARD:
            # the blow-up: the state of before the step, and only a restore, Terminate,
            # Reset or FreeInstance accepted
            self.expect(i, what, s, DISCARD)
            m.phase, m.wants_stop = FAILED, True
            if last is not None:
                assert last == m.t, (last, m.t)
            return
        self.expect(i, what, s, OK if ok else ERROR)
        if ok:
            m.t += h
            m.expect = None
            if last is not None:
                assert last == m.t

    @rule(i=st.integers(0, 1))
    def read_outputs(self, i):
        m = self.models[i]
        s, out = self.read(i)
        want = OK if m.phase in GET_OK else ERROR
        self.expect(i, "get outputs", s, want)
        if want != OK:
            return
        m.built = True  # a read in Initialization Mode builds the model
        assert all(math.isfinite(out[n]) for n in OUTPUTS_REAL), out
        assert all(out[n] >= 0 for n in OUTPUTS_INT), out
        assert out["fragments"] >= 1
        if m.expect is not None:
            assert out == m.expect, (out, m.expect)

    @rule(i=st.integers(0, 1), what=st.sampled_from(["unknown_vr_get", "unknown_vr_set",
                                                     "int_on_real", "bool_on_real",
                                                     "string_on_int"]))
    def wrong_reference_or_type(self, i, what):
        fmu = self.fmu(i)
        get_r = fmu.getReal if self.version == 2 else fmu.getFloat64
        calls = {
            "unknown_vr_get": lambda: get_r([999]),
            "unknown_vr_set": lambda: (fmu.setReal if self.version == 2
                                       else fmu.setFloat64)([999], [1.0]),
            "int_on_real": lambda: (fmu.setInteger if self.version == 2
                                    else fmu.setInt32)([self.real["platen_velocity"]], [1]),
            "bool_on_real": lambda: fmu.getBoolean([self.real["axial_force"]]),
            "string_on_int": lambda: fmu.setString([self.real["threads"]], ["1"]),
        }
        s = status_of(calls[what])[0]
        self.expect(i, what, s, ERROR)

    @rule(i=st.integers(0, 1), k=st.integers(0, 1000))
    def unsupported_function(self, i, k):
        """The functions this FMU exports but does not support (derivatives, event and
        clock functions, configuration mode, asynchronous steps): Error in every phase,
        nothing changed."""
        fmu, f = self.fmu(i), self.real["axial_force"]
        v = self.real["platen_velocity"]
        if self.version == 2:
            calls = [("getDirectionalDerivative", lambda: fmu.getDirectionalDerivative(
                         [f], [v], [1.0])),
                     ("setRealInputDerivatives", lambda: fmu.setRealInputDerivatives(
                         [v], [1], [0.0])),
                     ("getRealOutputDerivatives", lambda: fmu.getRealOutputDerivatives(
                         [f], [1])),
                     ("cancelStep", fmu.cancelStep),
                     ("getStatus", lambda: fmu.getStatus(0))]
        else:
            calls = [("getDirectionalDerivative", lambda: fmu.getDirectionalDerivative(
                         [f], [v], [1.0])),
                     ("getAdjointDerivative", lambda: fmu.getAdjointDerivative(
                         [f], [v], [1.0])),
                     ("getOutputDerivatives", lambda: fmu.getOutputDerivatives([f], [1])),
                     ("enterEventMode", fmu.enterEventMode),
                     ("updateDiscreteStates", fmu.updateDiscreteStates),
                     ("getClock", lambda: fmu.getClock([f])),
                     ("enterConfigurationMode", fmu.enterConfigurationMode),
                     ("exitConfigurationMode", fmu.exitConfigurationMode),
                     ("enterStepMode", fmu.enterStepMode),
                     ("getBinary", lambda: fmu.getBinary([f]))]
        name, call = calls[k % len(calls)]
        self.expect(i, name, status_of(call)[0], ERROR)

    @precondition(lambda self: self.version == 2)
    @rule(i=st.integers(0, 1))
    def status_queries(self, i):
        from fmpy.fmi2 import fmi2LastSuccessfulTime, fmi2Terminated

        m = self.models[i]
        want = OK if m.phase in STATUS_OK else ERROR
        s, last = status_of(self.fmu(i).getRealStatus, fmi2LastSuccessfulTime)
        self.expect(i, "getRealStatus(lastSuccessfulTime)", s, want)
        s2, term = status_of(self.fmu(i).getBooleanStatus, fmi2Terminated)
        self.expect(i, "getBooleanStatus(terminated)", s2, want)
        if want == OK:
            assert last == m.t, (last, m.t)
            assert term == m.wants_stop, (term, m.wants_stop)

    # ------------------------------------------------------------------ FMU states

    @rule(i=st.integers(0, 1))
    def get_state(self, i):
        m = self.models[i]
        s, handle = status_of(self.fmu(i).getFMUstate if self.version == 2
                              else self.fmu(i).getFMUState)
        want = OK if m.phase in GET_OK and m.built else ERROR
        self.expect(i, "getFMUState", s, want)
        if want == OK:
            rs, out = self.read(i)
            self.expect(i, "get outputs (with the state)", rs, OK)
            if m.expect is not None:
                assert out == m.expect
            self.saved.append(Saved(handle, i, m.t, m.velocity, m.friction, out))

    @precondition(lambda self: self.saved)
    @rule(i=st.integers(0, 1), k=st.integers(0, 1000))
    def set_state(self, i, k):
        m, sv = self.models[i], self.saved[k % len(self.saved)]
        fmu = self.fmu(i)
        s = status_of(fmu.setFMUstate if self.version == 2 else fmu.setFMUState, sv.handle)[0]
        want = OK if m.phase in GET_OK and sv.outputs is not None else ERROR
        self.expect(i, f"setFMUState(t={sv.t}, from {sv.owner})", s, want)
        if m.phase in GET_OK:
            # the fingerprint is the model's: a restore in Initialization Mode builds
            # the model first, also when it then refuses a state of another model
            m.built = True
        if want == OK:
            m.t, m.velocity, m.friction = sv.t, sv.velocity, sv.friction
            m.expect, m.built, m.wants_stop = sv.outputs, True, False
            if m.phase == FAILED:
                m.phase = STEP

    @precondition(lambda self: self.saved)
    @rule(k=st.integers(0, 1000))
    def free_state(self, k):
        sv = self.saved.pop(k % len(self.saved))
        fmu = self.fmu(sv.owner)
        s = status_of(fmu.freeFMUstate if self.version == 2 else fmu.freeFMUState,
                      sv.handle)[0]
        self.expect(sv.owner, "freeFMUState", s, OK)

    @precondition(lambda self: self.saved)
    @rule(k=st.integers(0, 1000))
    def serialize_state(self, k):
        sv = self.saved[k % len(self.saved)]
        fmu = self.fmu(sv.owner)
        s, blob = status_of(fmu.serializeFMUstate if self.version == 2
                            else fmu.serializeFMUState, sv.handle)
        self.expect(sv.owner, "serializeFMUState", s, OK)
        if sv.outputs is not None:
            assert blob[:8] == b"FDEMFMU1", blob[:8]
        self.blobs.append((blob, sv))

    @rule(i=st.integers(0, 1), kind=BLOBS, k=st.integers(0, 1000), cut=st.integers(1, 10**6))
    def deserialize_state(self, i, kind, k, cut):
        fmu = self.fmu(i)
        source = None
        if kind in ("good", "truncated") and self.blobs:
            blob, source = self.blobs[k % len(self.blobs)]
            if kind == "truncated":
                blob = blob[: cut % len(blob)]
        elif kind == "other_model":
            blob = self.other_blob
        else:
            blob = {"junk": b"\x00junk\xff" * 97, "empty": b"",
                    "header_only": b"FDEMFMU1", "good": b"FDEMFMU1" + b"\x00" * 40,
                    "truncated": b"FDEMFMU1\x01"}[kind]
        s, handle = status_of(fmu.deSerializeFMUstate if self.version == 2
                              else fmu.deserializeFMUState, blob)
        valid = (kind == "good" and source is not None) or kind == "other_model"
        self.expect(i, f"deserializeFMUState({kind}, {len(blob)} bytes)", s,
                    OK if valid else ERROR)
        if s == OK:
            if kind == "other_model":
                self.saved.append(Saved(handle, i, 0.0, START_VELOCITY, START_FRICTION, None))
            else:
                self.saved.append(Saved(handle, i, source.t, source.velocity,
                                        source.friction, source.outputs))

    @precondition(lambda self: any(m.phase == STEP for m in self.models))
    @rule(small=st.floats(1e-9, 5e-6), n=st.integers(1, 3), into=st.integers(0, 1))
    def rollback(self, small, n, into):
        """Save, step on, restore (into the same or the other instance): a master's
        rollback; the outputs read after it are those of the saved state."""
        i = next(k for k, m in enumerate(self.models) if m.phase == STEP)
        self.get_state(i)
        k = len(self.saved) - 1
        for _ in range(n):
            self.do_step(i, "small", False, small)
        self.set_state(into, k)
        self.read_outputs(into)

    @rule(i=st.integers(0, 1))
    def foreign_state(self, i):
        """A state of another model (h = 6 mm) deserialises but is never restored."""
        self.deserialize_state(i, "other_model", 0, 1)
        self.set_state(i, len(self.saved) - 1)
        self.free_state(len(self.saved) - 1)

    # ------------------------------------------------------------------ the end

    @rule(i=st.integers(0, 1))
    def terminate(self, i):
        m = self.models[i]
        s = status_of(self.fmu(i).terminate)[0]
        want = OK if m.phase in (STEP, FAILED) else ERROR
        self.expect(i, "terminate", s, want)
        if want == OK:
            m.phase = TERM

    @rule(i=st.integers(0, 1))
    def reset(self, i):
        m = self.models[i]
        s = status_of(self.fmu(i).reset)[0]
        self.expect(i, "reset", s, OK)
        m.phase, m.t, m.stop, m.built, m.expect = INST, 0.0, None, False, None
        m.wants_stop = False
        m.velocity, m.friction = START_VELOCITY, START_FRICTION
        self.set_up(i)

    def teardown(self):
        for sv in self.saved:
            fmu = self.fmu(sv.owner)
            (fmu.freeFMUstate if self.version == 2 else fmu.freeFMUState)(sv.handle)
        self.saved.clear()
        for s in self.slaves:
            s.free()


def other_model_blob(unpacked, version) -> bytes:
    """A serialised state of another model (h = 6 mm): deserialises, never restores."""
    s = Slave(unpacked, version, name="other", element_size=6e-3).init()
    fmu = s.fmu
    state = fmu.getFMUstate() if version == 2 else fmu.getFMUState()
    blob = fmu.serializeFMUstate(state) if version == 2 else fmu.serializeFMUState(state)
    (fmu.freeFMUstate if version == 2 else fmu.freeFMUState)(state)
    s.free()
    return blob


@pytest.mark.parametrize("version", [2, 3])
def test_random_call_sequences_follow_the_state_machine(unpacked, version):  # noqa: F811
    machine = type(f"Fmi{version}Machine", (FmuMachine,),
                   {"unpacked": unpacked, "version": version,
                    "other_blob": other_model_blob(unpacked, version)})
    SEEN.clear()
    faulthandler.dump_traceback_later(WATCHDOG_S, exit=True)
    try:
        run_state_machine_as_test(machine, settings=settings(
            max_examples=EXAMPLES, stateful_step_count=STEPS, deadline=None,
            derandomize="FDEM_FMU_RANDOM_EXAMPLES" not in os.environ,
            suppress_health_check=list(HealthCheck), database=None))
    finally:
        faulthandler.cancel_dump_traceback_later()
    print(f"FMI {version}:", ", ".join(f"{k[0]}={k[1]}: {n}" for k, n in sorted(SEEN.items())))
    # not vacuous: steps taken, blow-ups caught, states restored, refusals of each kind
    for key in (("doStep", OK), ("doStep", DISCARD), ("doStep", ERROR),
                ("setFMUState", OK), ("setFMUState", ERROR), ("get outputs", OK),
                ("set inputs", ERROR), ("terminate", OK), ("reset", OK)):
        assert SEEN[key] > 0, f"no {key} in {EXAMPLES} sequences: {dict(SEEN)}"


@pytest.mark.parametrize("version", [2, 3])
def test_a_step_of_too_many_substeps_is_refused_at_once(unpacked, version):  # noqa: F811
    """Found by the random test's huge step sizes: h = 1 s at dt = 6.33e-8 s asked for
    1.6e7 solver steps (hours: a hang, to the master); now refused before it starts,
    naming max_substeps, with nothing changed."""
    s = Slave(unpacked, version, max_substeps=100).init()
    get_i = s.fmu.getInteger if version == 2 else s.fmu.getInt32
    assert get_i([s.vr["max_substeps"]]) == [100]
    before = s.outputs()
    for h in (1.0, 1e300, 1e-5):  # 1.6e7, 1.6e307 and 158 substeps
        with pytest.raises(FMICallException) as e:
            s.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=h)
        assert e.value.status == ERROR
        assert "more than max_substeps = 100" in s.log.text()
    assert s.outputs() == before
    s.step(1, 4e-6)  # 64 substeps: taken
    assert s.get("platen_displacement") > 0
    s.free()
    # the default: a million (get_i of the new instance: the old one is freed)
    s = Slave(unpacked, version).init()
    get_i = s.fmu.getInteger if version == 2 else s.fmu.getInt32
    assert get_i([s.vr["max_substeps"]]) == [MAX_SUBSTEPS]
    with pytest.raises(FMICallException):
        s.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=1.0)
    assert re.search(r"needs [0-9]{8} solver steps", s.log.text()), s.log.text()
    assert "max_substeps = 1000000" in s.log.text()
    s.free()


def _threads() -> list[str]:
    """The names of this process's threads."""
    tasks = os.listdir("/proc/self/task")
    return sorted(open(f"/proc/self/task/{t}/comm").read().strip() for t in tasks)


@pytest.mark.parametrize("version", [2, 3])
def test_no_thread_outlives_free_instance(unpacked, version, tmp_path):  # noqa: F811
    """fmpy unloads the library (dlclose) right after FreeInstance: a thread of the
    library still running then executes unmapped code. A census of the threads found
    two such: the solver pool's threads ended asynchronously after the pool was
    dropped, and the NetCDF output's frame capture and the closing summary ran outside
    the instance's pool, which started rayon's global pool (one thread per core, never
    ended). Now every thread the library starts has ended when FreeInstance returns,
    with output, two solver threads, a Reset and FMU states on the way."""
    before = _threads()
    s = Slave(unpacked, version, threads=2, output_dir=str(tmp_path / "a")).init()
    state = s.fmu.getFMUstate() if version == 2 else s.fmu.getFMUState()
    s.step(3, 4e-6)
    (s.fmu.setFMUstate if version == 2 else s.fmu.setFMUState)(state)
    s.t = 0.0
    s.step(2, 4e-6)
    assert {"fdem-fmu-0", "fdem-fmu-1", "fdem-netcdf"} <= set(_threads())
    s.fmu.reset()
    s.t = 0.0
    s.set(element_size=H, threads=2, output_dir=str(tmp_path / "b"))
    s.init()
    s.step(2, 4e-6)
    (s.fmu.freeFMUstate if version == 2 else s.fmu.freeFMUState)(state)
    s.free()
    assert _threads() == before
    assert (tmp_path / "a" / "result.nc").is_file() and (tmp_path / "b" / "result.nc").is_file()


@pytest.mark.parametrize("version", [2, 3])
def test_shrunk_foreign_state_in_initialization_mode(unpacked, version):  # noqa: F811
    """The random test's shrunk sequence (500 sequences, FMI 3): in Initialization Mode,
    a state of another model is refused, but the restore built the model to compare the
    fingerprints, so a GetFMUState after it succeeds (the model said Error). The FMU is
    right: the model is built lazily in Initialization Mode by any call that needs it;
    the machine's model now knows that."""
    blob = other_model_blob(unpacked, version)
    s = Slave(unpacked, version)
    if version == 2:
        s.fmu.setupExperiment(startTime=0.0)
        s.fmu.enterInitializationMode()
    else:
        s.fmu.enterInitializationMode(startTime=0.0)
    fmu = s.fmu
    with pytest.raises(FMICallException):
        (fmu.getFMUstate if version == 2 else fmu.getFMUState)()  # no model yet
    foreign = (fmu.deSerializeFMUstate if version == 2 else fmu.deserializeFMUState)(blob)
    with pytest.raises(FMICallException) as e:
        (fmu.setFMUstate if version == 2 else fmu.setFMUState)(foreign)
    assert e.value.status == ERROR and "another model" in s.log.text()
    (fmu.freeFMUstate if version == 2 else fmu.freeFMUState)(foreign)
    state = (fmu.getFMUstate if version == 2 else fmu.getFMUState)()  # the model exists
    fmu.exitInitializationMode()
    s.step(1, 4e-6)
    (fmu.setFMUstate if version == 2 else fmu.setFMUState)(state)
    s.t = 0.0
    assert s.get("platen_displacement") == 0.0
    (fmu.freeFMUstate if version == 2 else fmu.freeFMUState)(state)
    s.free()
