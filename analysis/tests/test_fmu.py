"""The co-simulation FMUs driven by fmpy: validation, a piecewise input against the CLI
fed the same schedule, rollback through FMU states (in memory and serialised) in FMI 2
and FMI 3, two instances at once, refused inputs, Discard on a blow-up, wrong call
order, Reset, NetCDF output, and loading in a clean process without libnetcdf.

The FMUs are ``$FDEM_FMU`` (FMI 2; the FMI 3 one beside it as ``FdemSpecimen-fmi3.fmu``)
or ``<repo>/target/fmu/`` (``scripts/pack-fmu.sh``); the CLI is ``$FDEM_BIN`` or
``target/release/fdem``. A missing FMU or CLI fails the tests (no silent skip).
All runs use the shipped UCS case at h = 5 mm (700 triangles, dt = 6.33e-8 s).
"""

from __future__ import annotations

import itertools
import json
import os
import re
import subprocess
import sys
import threading
from ctypes import byref
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    calloc,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    free,
)
from fmpy.fmi3 import FMU3Slave
from fmpy.logging import addLoggerProxy
from fmpy.validation import validate_fmu

REPO = Path(__file__).resolve().parents[2]
H = 5e-3  # element size of every run here [m]
STEP = 1e-5  # communication step [s]


def fmu_path(version: int = 2) -> Path:
    env = os.environ.get("FDEM_FMU")
    fmu2 = Path(env) if env else REPO / "target" / "fmu" / "FdemSpecimen.fmu"
    p = fmu2 if version == 2 else fmu2.with_name("FdemSpecimen-fmi3.fmu")
    if not p.is_file():
        pytest.fail(f"no FMU at {p}: run scripts/pack-fmu.sh (or set FDEM_FMU)")
    return p


def fdem_bin() -> Path:
    env = os.environ.get("FDEM_BIN")
    p = Path(env) if env else REPO / "target" / "release" / "fdem"
    if not p.is_file():
        pytest.fail(f"no fdem binary at {p}: cargo build --release (or set FDEM_BIN)")
    return p


@pytest.fixture(scope="module")
def unpacked(tmp_path_factory):
    """version -> (model description, unzipped folder, name -> value reference)."""
    out = {}
    for v in (2, 3):
        p = fmu_path(v)
        md = read_model_description(str(p))
        d = extract(str(p), unzipdir=str(tmp_path_factory.mktemp(f"fmi{v}")))
        out[v] = (md, d, {x.name: x.valueReference for x in md.modelVariables})
    return out


class Log:
    """Collects the FMU's log messages (status, category, text)."""

    def __init__(self):
        self.messages: list[tuple[int, str, str]] = []

    def text(self) -> str:
        return "\n".join(m for _, _, m in self.messages)


# fmpy's FMI 2 logger proxy (the C function that formats the printf-style message) keeps
# ONE Python logger in a global: a second `addLoggerProxy` replaces the first, and a
# freed ctypes thunk left there crashes the process at the next message. So there is one
# callbacks struct for the whole module, made once and kept alive, and its logger hands
# each message to the Log of the instance it names.
_FMI2_LOGS: dict[str, Log] = {}


def _fmi2_logger(env, name, status, category, message):
    log = _FMI2_LOGS.get(name.decode())
    if log is not None:
        log.messages.append((status, category.decode(), message.decode()))


_FMI2_CALLBACKS = fmi2CallbackFunctions()
_FMI2_CALLBACKS.logger = fmi2CallbackLoggerTYPE(_fmi2_logger)
_FMI2_CALLBACKS.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
_FMI2_CALLBACKS.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
addLoggerProxy(byref(_FMI2_CALLBACKS))
_NAMES = itertools.count()


class Slave:
    """One instance through fmpy's low-level API, FMI 2 or FMI 3."""

    def __init__(self, unpacked, version=2, name="fdem", logging_on=True, **params):
        md, d, vr = unpacked[version]
        self.version, self.vr, self.log = version, vr, Log()
        cls = FMU2Slave if version == 2 else FMU3Slave
        name = f"{name}-{next(_NAMES)}"  # unique: the FMI 2 logger dispatches on it
        self.fmu = cls(
            guid=md.guid,
            unzipDirectory=d,
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName=name,
        )
        if version == 2:
            _FMI2_LOGS[name] = self.log
            self.fmu.instantiate(callbacks=_FMI2_CALLBACKS, loggingOn=logging_on)
        else:
            def logger(env, status, category, message):
                self.log.messages.append((status, category.decode(), message.decode()))

            self.fmu.instantiate(loggingOn=logging_on, logMessage=logger)
        self.t = 0.0
        params = {"element_size": H, "threads": 1, **params}
        self.set(**params)

    def set(self, **values):
        for k, v in values.items():
            r = [self.vr[k]]
            if isinstance(v, str):
                self.fmu.setString(r, [v])
            elif isinstance(v, bool):
                self.fmu.setBoolean(r, [v])
            elif isinstance(v, int):
                (self.fmu.setInteger if self.version == 2 else self.fmu.setInt32)(r, [v])
            else:
                (self.fmu.setReal if self.version == 2 else self.fmu.setFloat64)(r, [v])

    def get(self, name):
        r = [self.vr[name]]
        if name in ("broken_joints_tensile", "broken_joints_shear", "broken_joints_mixed",
                    "damaged_joints", "fragments", "threads"):
            return (self.fmu.getInteger if self.version == 2 else self.fmu.getInt32)(r)[0]
        if name in ("failed", "overwrite"):
            return self.fmu.getBoolean(r)[0]
        return (self.fmu.getReal if self.version == 2 else self.fmu.getFloat64)(r)[0]

    def init(self):
        if self.version == 2:
            self.fmu.setupExperiment(startTime=0.0)
            self.fmu.enterInitializationMode()
        else:
            self.fmu.enterInitializationMode(startTime=0.0)
        self.fmu.exitInitializationMode()
        return self

    def step(self, n=1, h=STEP):
        for _ in range(n):
            self.fmu.doStep(currentCommunicationPoint=self.t, communicationStepSize=h)
            self.t += h

    def outputs(self):
        names = ["axial_force", "axial_stress", "axial_strain", "platen_displacement",
                 "peak_axial_stress", "broken_joints_tensile", "broken_joints_shear",
                 "damaged_joints", "fragments", "kinetic_energy", "fracture_energy", "failed"]
        return {n: self.get(n) for n in names}

    def free(self):
        self.fmu.freeInstance()


# ---------------------------------------------------------------- the FMUs themselves


@pytest.mark.parametrize("version", [2, 3])
def test_validate_fmu_reports_no_problem(version):
    assert validate_fmu(str(fmu_path(version))) == []


@pytest.mark.parametrize("version", [2, 3])
def test_fmu_layout(version):
    import zipfile

    with zipfile.ZipFile(fmu_path(version)) as z:
        names = set(z.namelist())
    platform = "linux64" if version == 2 else "x86_64-linux"
    assert f"binaries/{platform}/FdemSpecimen.so" in names
    assert {"modelDescription.xml", "documentation/index.html",
            "resources/ucs.toml", "resources/brazilian.toml", "resources/single_flaw.toml",
            "resources/double_flaw.toml"} <= names
    assert all("\\" not in n for n in names)


def test_documentation_lists_every_variable_with_its_unit(unpacked):
    md, d, _ = unpacked[2]
    html = (Path(d) / "documentation" / "index.html").read_text()
    for v in md.modelVariables:
        row = re.search(rf"<tr><td><code>{v.name}</code></td>(.*?)</tr>", html)
        assert row, v.name
        if v.unit:
            assert f"<td>{v.unit}</td>" in row.group(1), v.name


def test_library_needs_no_netcdf_and_loads_in_a_clean_process(unpacked, tmp_path):
    _, d, _ = unpacked[2]
    so = Path(d) / "binaries" / "linux64" / "FdemSpecimen.so"
    ldd = subprocess.run(["ldd", str(so)], capture_output=True, text=True, check=True).stdout
    libs = re.findall(r"^\s*(\S+)", ldd, re.M)
    allowed = {"linux-vdso.so.1", "libc.so.6", "libm.so.6", "libgcc_s.so.1",
               "libpthread.so.0", "libdl.so.2", "librt.so.1"}
    needed = {Path(x).name for x in libs}
    assert not any("netcdf" in x or "hdf5" in x for x in needed), ldd
    assert needed - allowed <= {"ld-linux-x86-64.so.2"}, ldd
    # a clean process: empty environment (no LD_LIBRARY_PATH), only the C library's
    # loader; it instantiates the FMU through ctypes and writes a NetCDF file
    script = f"""
import ctypes, sys
lib = ctypes.CDLL({str(so)!r})
lib.fmi2GetVersion.restype = ctypes.c_char_p
assert lib.fmi2GetVersion() == b"2.0"
lib.fmi3GetVersion.restype = ctypes.c_char_p
assert lib.fmi3GetVersion() == b"3.0"
print("loaded")
"""
    p = subprocess.run([sys.executable, "-I", "-c", script], env={}, capture_output=True,
                       text=True, timeout=60)
    assert p.returncode == 0 and "loaded" in p.stdout, p.stderr
    out = tmp_path / "clean"
    drive = f"""
import sys
sys.path[:0] = {sys.path!r}
from fmpy import simulate_fmu
r = simulate_fmu({str(fmu_path(2))!r}, stop_time=1e-4, output_interval=1e-5,
                 start_values={{"element_size": {H}, "threads": 1, "output_dir": {str(out)!r}}})
print("rows", len(r))
"""
    p = subprocess.run([sys.executable, "-I", "-c", drive], env={}, capture_output=True,
                       text=True, timeout=120)
    assert p.returncode == 0 and "rows 11" in p.stdout, p.stdout + p.stderr
    assert (out / "result.nc").stat().st_size > 10_000


# ---------------------------------------------------------------- against the CLI


def schedule_case(tmp: Path, schedule, end_time, interval) -> Path:
    """cases/ucs.toml with an end time, a series interval, no NetCDF and a schedule."""
    text = (REPO / "cases" / "ucs.toml").read_text()
    text = text.replace("[loading.stop]", f"[loading.stop]\nend_time = {end_time!r}", 1)
    text += f"\n[output]\nseries_interval = {interval!r}\nnetcdf = false\n"
    for t, v, mu in schedule:
        text += f"\n[[loading.schedule]]\ntime = {t!r}\nplaten_velocity = {v!r}\nplaten_friction = {mu!r}\n"
    p = tmp / "ucs_schedule.toml"
    p.write_text(text)
    return p


def read_series(path: Path):
    return np.genfromtxt(path, delimiter=",", names=True)


def test_piecewise_input_equals_the_cli_fed_the_same_schedule(tmp_path):
    # velocity up, down, up; friction changed mid-run; one change off the 1e-5 grid
    schedule = [(2e-4, 0.2, 0.5), (3.5e-4, 0.05, 0.5), (5.25e-4, 0.05, 0.1), (7e-4, 0.15, 0.3)]
    end, dt_out = 1e-3, 1e-5
    case = schedule_case(tmp_path, schedule, end, dt_out)
    out = tmp_path / "cli"
    subprocess.run([str(fdem_bin()), "run", str(case), "--element-size", str(H), "--out",
                    str(out), "--quiet", "--threads", "1"], check=True, capture_output=True)
    cli = read_series(out / "series.csv")

    rows = [(0.0, 0.1, 0.5)]
    prev = (0.1, 0.5)
    for t, v, mu in schedule:
        rows += [(t, *prev), (t, v, mu)]  # a step at t: fmpy makes it an input event
        prev = (v, mu)
    rows.append((end, *prev))
    signal = np.array(rows, dtype=[("time", float), ("platen_velocity", float),
                                   ("platen_friction", float)])
    for version in (2, 3):
        r = simulate_fmu(str(fmu_path(version)), stop_time=end, output_interval=dt_out,
                         input=signal, start_values={"element_size": H, "threads": 1},
                         output=["axial_stress", "platen_displacement"])
        # the same communication points, the off-grid change included
        assert len(r) == len(cli)
        np.testing.assert_array_equal(r["time"], cli["time_s"])
        assert 5.25e-4 in r["time"]
        # the same bits: same solver, same substeps
        np.testing.assert_array_equal(r["axial_stress"], cli["axial_stress_pa"])
        np.testing.assert_array_equal(r["platen_displacement"], cli["platen_displacement_m"])
    # and the schedule acted: platen travel = sum of velocity x duration (1e-9 relative)
    knots = [0.0] + [t for t, _, _ in schedule] + [end]
    vel = [0.1] + [v for _, v, _ in schedule]
    travel = sum(v * (b - a) for v, a, b in zip(vel, knots[:-1], knots[1:]))
    assert cli["platen_displacement_m"][-1] == pytest.approx(travel, rel=1e-9)


def test_constant_inputs_equal_the_cli(tmp_path):
    case = schedule_case(tmp_path, [], 5e-4, 1e-5)
    out = tmp_path / "cli"
    subprocess.run([str(fdem_bin()), "run", str(case), "--element-size", str(H), "--out",
                    str(out), "--quiet", "--threads", "2"], check=True, capture_output=True)
    cli = read_series(out / "series.csv")
    # 2 threads in the FMU against 2 in the CLI, and 1 against 2: the same bits
    for threads in (1, 2):
        r = simulate_fmu(str(fmu_path(2)), stop_time=5e-4, output_interval=1e-5,
                         start_values={"element_size": H, "threads": threads},
                         output=["axial_stress", "kinetic_energy", "fracture_energy"])
        np.testing.assert_array_equal(r["axial_stress"], cli["axial_stress_pa"])
        np.testing.assert_array_equal(r["kinetic_energy"], cli["kinetic_energy_j_per_m"])
        np.testing.assert_array_equal(r["fracture_energy"], cli["fracture_energy_j_per_m"])


# ---------------------------------------------------------------- FMU state


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("serialised", [False, True])
def test_rollback_gives_the_same_bits(unpacked, version, serialised):
    ref = Slave(unpacked, version).init()
    ref.step(20)
    ref.set(platen_velocity=0.3)
    ref.step(30)
    want = ref.outputs()
    ref.free()

    s = Slave(unpacked, version).init()
    s.step(20)
    state = s.fmu.getFMUstate() if version == 2 else s.fmu.getFMUState()
    t_saved = s.t
    if serialised:
        blob = s.fmu.serializeFMUstate(state) if version == 2 else s.fmu.serializeFMUState(state)
        assert blob[:8] == b"FDEMFMU1"
        s.fmu.freeFMUstate(state) if version == 2 else s.fmu.freeFMUState(state)
        state = (s.fmu.deSerializeFMUstate(blob) if version == 2
                 else s.fmu.deserializeFMUState(blob))
    # wander off: other inputs, more steps
    s.set(platen_velocity=1.0, platen_friction=0.0)
    s.step(40)
    assert s.outputs() != want
    s.fmu.setFMUstate(state) if version == 2 else s.fmu.setFMUState(state)
    s.t = t_saved
    # the inputs came back with the state
    assert s.get("platen_velocity") == 0.1 and s.get("platen_friction") == 0.5
    s.set(platen_velocity=0.3)
    s.step(30)
    assert s.outputs() == want
    s.fmu.freeFMUstate(state) if version == 2 else s.fmu.freeFMUState(state)
    s.free()


def test_state_from_another_model_is_refused(unpacked):
    a = Slave(unpacked, 2).init()
    a.step(2)
    blob = a.fmu.serializeFMUstate(a.fmu.getFMUstate())
    b = Slave(unpacked, 2, element_size=6e-3).init()
    st = b.fmu.deSerializeFMUstate(blob)
    with pytest.raises(FMICallException):
        b.fmu.setFMUstate(st)
    assert "another model" in b.log.text()
    with pytest.raises(FMICallException):
        b.fmu.deSerializeFMUstate(b"not a state at all")
    assert "FDEMFMU1" in b.log.text()
    a.free()
    b.free()


# ---------------------------------------------------------------- instances


def test_two_instances_at_once_in_two_threads(unpacked):
    def run(v, n=40):
        s = Slave(unpacked, 2, name=f"v{v}")
        s.set(platen_velocity=v)
        s.init()
        s.step(n)
        o = s.outputs()
        s.free()
        return o

    alone = {v: run(v) for v in (0.1, 0.2)}
    # interleaved in one thread
    a, b = Slave(unpacked, 2, name="a"), Slave(unpacked, 3, name="b")
    a.set(platen_velocity=0.1)
    b.set(platen_velocity=0.2)
    a.init(), b.init()
    for _ in range(40):
        a.step(), b.step()
    assert a.outputs() == alone[0.1] and b.outputs() == alone[0.2]
    a.free(), b.free()
    # concurrently, from two threads (the instances are made on the main thread)
    results = {}
    slaves = {v: Slave(unpacked, 2, name=f"t{v}") for v in (0.1, 0.2)}

    def work(v):
        s = slaves[v]
        s.set(platen_velocity=v)
        s.init()
        s.step(40)
        results[v] = s.outputs()

    threads = [threading.Thread(target=work, args=(v,)) for v in slaves]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert results == alone
    for s in slaves.values():
        s.free()


def test_instantiate_free_cycles(unpacked):
    for i in range(30):
        s = Slave(unpacked, 2 if i % 2 else 3).init()
        s.step(2)
        s.free()


# ---------------------------------------------------------------- refusals


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("name,value", [("platen_velocity", float("nan")),
                                        ("platen_velocity", float("inf")),
                                        ("platen_friction", -0.5),
                                        ("confining_pressure", -1.5),
                                        ("confining_pressure", float("nan"))])
def test_bad_input_is_refused_and_changes_nothing(unpacked, version, name, value):
    s = Slave(unpacked, version).init()
    s.step(5)
    before = s.outputs()
    state_inputs = (s.get("platen_velocity"), s.get("platen_friction"),
                    s.get("confining_pressure"))
    with pytest.raises(FMICallException) as e:
        s.set(**{name: value})
    assert e.value.status == 3  # Error
    text = s.log.text()
    assert name in text and str(value) in text.lower(), text  # Rust writes NaN, inf
    assert s.outputs() == before
    assert (s.get("platen_velocity"), s.get("platen_friction"),
            s.get("confining_pressure")) == state_inputs
    # the run goes on exactly as one never refused
    s.step(5)
    ref = Slave(unpacked, version).init()
    ref.step(10)
    assert s.outputs() == ref.outputs()
    s.free(), ref.free()


@pytest.mark.parametrize("version", [2, 3])
def test_blow_up_returns_discard_and_keeps_the_state(unpacked, version):
    s = Slave(unpacked, version).init()
    s.step(5)
    before = s.outputs()
    saved = s.fmu.getFMUstate() if version == 2 else s.fmu.getFMUState()
    s.set(platen_velocity=1e5)  # 100 km/s: triangles invert within a few substeps
    if version == 2:
        with pytest.raises(FMICallException) as e:
            s.step()
        assert e.value.status == 2  # Discard
        assert s.fmu.getRealStatus(2) == pytest.approx(5 * STEP, rel=1e-12)  # lastSuccessfulTime
        assert s.fmu.getBooleanStatus(3)  # fmi2Terminated
    else:
        with pytest.raises(FMICallException) as e:
            s.fmu.doStep(currentCommunicationPoint=s.t, communicationStepSize=STEP)
        assert e.value.status == 2
    assert "not taken" in s.log.text() and "non-finite" in s.log.text()
    assert s.outputs() == before
    # a Discarded instance accepts no step, but a saved state brings it back
    with pytest.raises(FMICallException):
        s.fmu.doStep(currentCommunicationPoint=s.t, communicationStepSize=STEP)
    assert "illegal call sequence" in s.log.text()
    s.fmu.setFMUstate(saved) if version == 2 else s.fmu.setFMUState(saved)
    s.step(5)
    ref = Slave(unpacked, version).init()
    ref.step(10)
    assert s.outputs() == ref.outputs()
    s.free(), ref.free()


@pytest.mark.parametrize("version", [2, 3])
def test_wrong_call_order_answers_error(unpacked, version):
    s = Slave(unpacked, version)
    fn = f"fmi{version}DoStep"
    with pytest.raises(FMICallException) as e:
        s.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=STEP)
    assert e.value.status == 3
    assert re.search(rf"{fn}: illegal call sequence", s.log.text())
    with pytest.raises(FMICallException):
        s.fmu.exitInitializationMode()
    assert "ExitInitializationMode: illegal call sequence" in s.log.text()
    with pytest.raises(FMICallException):
        s.get("axial_stress")
    s.init()
    # parameters are fixed after initialization
    with pytest.raises(FMICallException):
        s.set(element_size=1e-3)
    assert "element_size" in s.log.text()
    # a wrong communication point, a zero step
    with pytest.raises(FMICallException):
        s.fmu.doStep(currentCommunicationPoint=1.0, communicationStepSize=STEP)
    assert "currentCommunicationPoint = 1e0 s, but the FMU is at t = 0e0 s" in s.log.text()
    with pytest.raises(FMICallException):
        s.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.0)
    # still fine afterwards
    s.step(3)
    assert s.get("axial_stress") > 0
    s.free()


@pytest.mark.parametrize("version", [2, 3])
def test_bad_case_is_an_error_naming_it(unpacked, version):
    s = Slave(unpacked, version, case="no_such_case")
    with pytest.raises(FMICallException):
        s.init()
    text = s.log.text()
    assert "no_such_case" in text and "brazilian, double_flaw, single_flaw, ucs" in text, text
    s.free()


def test_logging_off_fmi3_logs_nothing_fmi2_logs_errors_only(unpacked):
    s3 = Slave(unpacked, 3, logging_on=False)
    with pytest.raises(FMICallException):
        s3.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=STEP)
    assert s3.log.messages == []
    s3.free()
    s2 = Slave(unpacked, 2, logging_on=False).init()
    assert s2.log.messages == []  # no logEvents
    with pytest.raises(FMICallException):
        s2.set(platen_velocity=float("nan"))
    assert [m[1] for m in s2.log.messages] == ["logStatusError"]
    # a % in a message reaches the master verbatim (the logger gets "%s")
    s2.log.messages.clear()
    s2.fmu.setDebugLogging(True, ["logEvents"])
    with pytest.raises(FMICallException):
        s2.fmu.setDebugLogging(True, ["noSuchCategory%s%n"])
    assert "noSuchCategory%s%n" in s2.log.text()
    s2.free()


# ---------------------------------------------------------------- reset and output


@pytest.mark.parametrize("version", [2, 3])
def test_reset_returns_to_instantiated(unpacked, version):
    s = Slave(unpacked, version).init()
    s.step(10)
    first = s.outputs()
    s.fmu.reset()
    # parameters are back at their start values: set them again
    s.set(element_size=H, threads=1)
    s.t = 0.0
    s.init()
    s.step(10)
    assert s.outputs() == first
    s.free()


@pytest.mark.parametrize("version", [2, 3])
def test_output_dir_gets_result_nc_and_summary(unpacked, version, tmp_path):
    from fdem_analysis import open_result

    out = tmp_path / f"fmi{version}"
    s = Slave(unpacked, version, output_dir=str(out), field_interval=2e-4).init()
    s.step(60)
    final = s.get("axial_stress")
    s.fmu.terminate()
    s.free()
    summary = json.loads((out / "summary.json").read_text())
    assert summary["stop_reason"] == "terminated"
    ds = open_result(out / "result.nc")
    try:
        assert ds.attrs["stop_reason"] == "terminated"
        t = ds["series_time"].values if "series_time" in ds else ds["time"].values
        assert t[-1] == pytest.approx(60 * STEP, rel=1e-12)
        stress = ds["axial_stress"].values
        assert stress[-1] == final
        # frames at 0, every 2e-4 s and at the end
        assert ds.sizes["time"] >= 4
    finally:
        ds.close()


@pytest.mark.parametrize("version", [2, 3])
def test_confining_pressure_input_moves_the_lateral_stress(unpacked, version, tmp_path):
    """The master ramps `confining_pressure` from 0 to 10 MPa over 400 us (40 steps) with
    the platens held, then holds it 300 us. The lateral stress of the specimen's core
    (the faces within the middle half of its width and height, from result.nc's frames)
    is then -10 MPa: each of the frames of the last 150 us within 5 %, their mean within
    3 % (the stress wave crosses the 60 mm width in about 13 us; what is left is the ring
    of the slow modes the ramp excites, about 2 % for a 400 us ramp of a 25 us breathing
    period). The outputs follow the input: `confining_pressure_held` is the pressure set
    before the step, the lateral strain is compression (the sides pressed in), and the
    deviatoric stress is the axial one less the pressure."""
    from fdem_analysis import open_result

    out = tmp_path / f"fmi{version}"
    s = Slave(unpacked, version, output_dir=str(out), field_interval=5e-5,
              platen_velocity=0.0).init()
    assert s.get("confining_pressure") == 0.0  # the case's until the master sets it
    s.step(2)
    p, n_ramp = 10e6, 40
    for k in range(1, n_ramp + 1):
        s.set(confining_pressure=p * k / n_ramp)
        s.step(1)
        assert s.get("confining_pressure_held") == p * k / n_ramp
        assert s.get("confining_pressure") == p * k / n_ramp
    s.step(30)
    assert s.get("lateral_strain") > 0.5 * p / 55e9
    assert s.get("deviatoric_stress") == pytest.approx(s.get("axial_stress") - p, abs=1.0)
    assert s.get("volumetric_strain") == pytest.approx(
        s.get("axial_strain") + s.get("lateral_strain"), rel=1e-12)
    s.fmu.terminate()
    s.free()
    ds = open_result(out / "result.nc")
    try:
        fx, fy = ds["face_x"].values, ds["face_y"].values
        core = ((np.abs(fx - 0.03) < 0.015) & (np.abs(fy - 0.06) < 0.03))
        assert core.sum() > 20
        t = ds["time"].values
        late = t >= t[-1] - 1.5e-4 - 1e-9
        sxx = ds["stress_xx"].values[:, core].mean(axis=1)
        assert late.sum() >= 3
        for tk, sk in zip(t[late], sxx[late]):
            assert sk == pytest.approx(-p, rel=0.05), (tk, sk)
        assert sxx[late].mean() == pytest.approx(-p, rel=0.03)
        # before the ramp the core carried no lateral stress
        assert abs(sxx[0]) < 1e-3 * p
        cp = ds["confining_pressure"].values
        assert cp[-1] == p and cp[0] == 0.0
    finally:
        ds.close()


@pytest.mark.parametrize("version", [2, 3])
def test_output_dir_of_a_finished_run_is_refused_unless_overwrite(unpacked, version, tmp_path):
    out = tmp_path / "run"
    s = Slave(unpacked, version, output_dir=str(out)).init()
    s.step(5)
    s.fmu.terminate()
    s.free()
    before = {f: (out / f).read_bytes() for f in ("result.nc", "summary.json")}
    # a second instance into the same folder: an Error at the end of initialisation,
    # the reason logged (the folder, its files, the parameter), the files untouched
    s = Slave(unpacked, version, output_dir=str(out))
    with pytest.raises(FMICallException):
        s.init()
    log = s.log.text()
    assert str(out) in log and "result.nc, summary.json" in log and "overwrite" in log, log
    assert {f: (out / f).read_bytes() for f in before} == before
    # the documented recovery: Reset, set overwrite = true, and the run replaces them
    s.fmu.reset()
    s.set(element_size=H, threads=1, output_dir=str(out), overwrite=True)
    s.init()
    assert s.get("overwrite")
    s.step(10)
    s.fmu.terminate()
    s.free()
    assert (out / "summary.json").read_bytes() != before["summary.json"]


def test_output_dir_that_cannot_be_created_is_an_error(unpacked, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    s = Slave(unpacked, 2, output_dir=str(blocker / "sub"))
    with pytest.raises(FMICallException):
        s.init()
    assert "output_dir" in s.log.text() and str(blocker / "sub") in s.log.text()
    s.free()


def test_full_disk_stops_the_output_with_a_warning_and_the_run_goes_on(tmp_path):
    # a file-size limit of 1.5 MB (RLIMIT_FSIZE) stands in for a full disk
    out = tmp_path / "small"
    script = f"""
import resource, sys
sys.path[:0] = {sys.path!r}
from fmpy import extract, simulate_fmu
d = extract({str(fmu_path(2))!r})  # before the limit: the library alone is 3 MB
resource.setrlimit(resource.RLIMIT_FSIZE, (1_500_000, 1_500_000))
msgs = []
def logger(env, name, status, category, message):
    msgs.append((status, message.decode()))
r = simulate_fmu(d, stop_time=3e-4, output_interval=1e-5,
                 start_values={{"element_size": 2.5e-3, "threads": 1, "output_dir": {str(out)!r},
                                "field_interval": 2e-5}},
                 logger=logger, debug_logging=False)
print("rows", len(r), "stress", repr(r["axial_stress"][-1]))
print("\\n".join(f"{{s}} {{m}}" for s, m in msgs))
"""
    p = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                       timeout=300)
    assert p.returncode == 0, p.stdout + p.stderr
    assert "rows 31" in p.stdout, p.stdout
    assert re.search(r"^1 fmi2DoStep: NetCDF output stopped: .*result\.nc: no space left for frame", p.stdout, re.M), p.stdout
    # every frame written before the limit reads back whole
    from fdem_analysis import open_result

    ds = open_result(out / "result.nc")
    try:
        n = ds.sizes["time"]
        assert 1 <= n < 50
        assert np.isfinite(ds["node_ux"].isel(time=n - 1).values).all()
    finally:
        ds.close()


def test_two_instances_write_their_own_files_at_the_same_time(unpacked, tmp_path):
    from fdem_analysis import open_result

    def run(v, out, threaded_results=None):
        s = Slave(unpacked, 2, name=f"w{v}", output_dir=str(out), field_interval=1e-4)
        s.set(platen_velocity=v)
        s.init()
        s.step(40)
        s.fmu.terminate()
        s.free()

    # alone, one after the other
    for v in (0.1, 0.2):
        run(v, tmp_path / f"alone{v}")
    # at the same time from two threads: the netCDF library is serialised by the crate's lock
    threads = [threading.Thread(target=run, args=(v, tmp_path / f"both{v}")) for v in (0.1, 0.2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for v in (0.1, 0.2):
        a, b = open_result(tmp_path / f"alone{v}" / "result.nc"), open_result(tmp_path / f"both{v}" / "result.nc")
        try:
            np.testing.assert_array_equal(a["axial_stress"].values, b["axial_stress"].values)
            np.testing.assert_array_equal(a["node_ux"].values, b["node_ux"].values)
            assert b["platen_velocity"].values[-1] == v
        finally:
            a.close(), b.close()


@pytest.mark.parametrize("name", ["tests/cases/polygon.toml", "cases/gallery/layered.toml"])
def test_any_specimen_runs_in_the_fmu_as_in_the_cli(tmp_path, name):
    # a polygon with holes, a path flaw and a slot; a layered rock of two materials: the
    # FMU takes the case file unchanged and gives the CLI's bits
    text = (REPO / name).read_text()
    text = text.replace("[loading.stop]", "[loading.stop]\nend_time = 2e-4", 1)
    text = text.replace("post_peak_fraction = 0.5", "", 1)
    text += "\n[output]\nseries_interval = 1e-5\nnetcdf = false\n"
    case = tmp_path / "specimen.toml"
    case.write_text(text)
    out = tmp_path / "cli"
    subprocess.run([str(fdem_bin()), "run", str(case), "--element-size", str(H), "--out",
                    str(out), "--quiet", "--threads", "1"], check=True, capture_output=True)
    cli = read_series(out / "series.csv")
    r = simulate_fmu(str(fmu_path(2)), stop_time=2e-4, output_interval=1e-5,
                     start_values={"case": str(case), "element_size": H, "threads": 1},
                     output=["axial_stress", "kinetic_energy"])
    np.testing.assert_array_equal(r["axial_stress"], cli["axial_stress_pa"])
    np.testing.assert_array_equal(r["kinetic_energy"], cli["kinetic_energy_j_per_m"])
    assert cli["axial_stress_pa"][-1] > 0


def test_a_gmsh_mesh_runs_in_the_fmu_as_in_the_cli(unpacked, tmp_path):
    # a case on a mesh read from Gmsh's MSH file (mesh.file, found from the case file): the
    # FMU takes it unchanged and gives the CLI's bits; the element size is the mesh's own,
    # and an element_size parameter is refused by name
    text = (REPO / "tests/cases/ucs_gmsh.toml").read_text()
    text = text.replace('"../meshes/ucs.msh"', json.dumps(str(REPO / "tests/meshes/ucs.msh")))
    text = text.replace("[loading.stop]", "[loading.stop]\nend_time = 2e-4", 1)
    text = text.replace("post_peak_fraction = 0.5", "", 1)
    text += "\n[output]\nseries_interval = 1e-5\nnetcdf = false\n"
    case = tmp_path / "gmsh.toml"
    case.write_text(text)
    out = tmp_path / "cli"
    subprocess.run([str(fdem_bin()), "run", str(case), "--out", str(out), "--quiet",
                    "--threads", "1"], check=True, capture_output=True)
    cli = read_series(out / "series.csv")
    r = simulate_fmu(str(fmu_path(2)), stop_time=2e-4, output_interval=1e-5,
                     start_values={"case": str(case), "threads": 1},
                     output=["axial_stress", "kinetic_energy"])
    np.testing.assert_array_equal(r["axial_stress"], cli["axial_stress_pa"])
    np.testing.assert_array_equal(r["kinetic_energy"], cli["kinetic_energy_j_per_m"])
    assert cli["axial_stress_pa"][-1] > 0
    s = Slave(unpacked, 2, case=str(case), element_size=H)
    with pytest.raises(FMICallException):
        s.init()
    assert "do not apply to an imported mesh" in s.log.text(), s.log.text()
    s.free()
