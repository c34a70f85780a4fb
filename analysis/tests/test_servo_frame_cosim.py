"""The specimen FMU coupled to the servo frame FMU in two real masters, libcosim and
fmpy, from the committed OSP system structure file (analysis/examples/servo_frame/),
through the example's command (``analysis/examples/servo_frame_cosim.py``).

The FMUs are those next to ``$FDEM_FMU`` (``FdemSpecimen.fmu`` and ``ServoFrame.fmu``,
which ``scripts/test.sh`` and ``scripts/pack-fmu.sh`` write into ``target/fmu/``). Every
run is the UCS specimen at h = 5 mm: the default system (load control at 3e9 N/(m s),
then platen-displacement control from 60 % of 1.2e7 N/m) to 3 ms, past the switch at
2.4 ms; about 15 s a run on two cores.
"""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ANALYSIS = Path(__file__).resolve().parents[1]
REPO = ANALYSIS.parent
EXAMPLE = ANALYSIS / "examples" / "servo_frame_cosim.py"
sys.path.insert(0, str(ANALYSIS / "examples"))
sys.path.insert(0, str(REPO / "fmu" / "servo_frame"))

import _common  # noqa: E402
import servo_frame_cosim as cosim  # noqa: E402

STOP = "3e-3"
#: load-control tracking after the 0.5 ms start-up (measured at h = 5 mm: RMS 0.26 %,
#: max 0.52 %)
RMS_TOL = 0.01
MAX_TOL = 0.02
SWITCH_FORCE = 0.6 * 1.2e7


def fmu_dir() -> Path:
    env = os.environ.get("FDEM_FMU")
    return (Path(env) if env else _common.DEFAULT_FMU).parent


@pytest.fixture(scope="session")
def fmus() -> Path:
    d = fmu_dir()
    for name in ("FdemSpecimen.fmu", "ServoFrame.fmu"):
        if not (d / name).is_file():
            pytest.fail(f"no {name} in {d}: run scripts/pack-fmu.sh (it writes both into "
                        f"target/fmu/) or set FDEM_FMU to an FdemSpecimen.fmu with a "
                        f"ServoFrame.fmu beside it")
    return d


def run_example(fmus: Path, out: Path, *extra: str,
                tmpdir: Path | None = None) -> subprocess.CompletedProcess:
    cmd = [sys.executable, str(EXAMPLE), "--fmu-dir", str(fmus),
           "--set", "specimen.element_size=5e-3", "--out", str(out), *extra]
    env = None if tmpdir is None else dict(os.environ, TMPDIR=str(tmpdir))
    return subprocess.run(cmd, capture_output=True, text=True, timeout=900, cwd=REPO, env=env)


@pytest.fixture(scope="session")
def coupled(fmus: Path, tmp_path_factory) -> dict[str, Path]:
    """The default system to 3 ms in each master: name -> output folder."""
    out = {}
    for master in cosim.MASTERS:
        folder = tmp_path_factory.mktemp(f"cosim_{master}")
        r = run_example(fmus, folder, "--master", master, "--stop-time", STOP)
        assert r.returncode == 0, f"{master}: {r.stderr[-3000:]}"
        summary = json.loads((folder / "cosim_summary.json").read_text())
        print(f"{master}: {summary['wall_s']:.1f} s, {summary['steps']} steps")
        out[master] = folder
    return out


def history(folder: Path) -> tuple[list[str], list[list[float]]]:
    with open(folder / "history.csv", newline="") as fh:
        rows = list(csv.reader(fh))
    return rows[0], [[float(x) for x in r] for r in rows[1:]]


@pytest.mark.parametrize("master", cosim.MASTERS)
def test_both_masters_run_the_coupled_system(coupled, master):
    s = json.loads((coupled[master] / "cosim_summary.json").read_text())
    assert s["error"] is None
    assert s["steps"] == 300
    assert s["end_time_s"] == pytest.approx(3e-3, abs=1e-12)
    # the load-control phase tracks its target (the specimen's force at t_k against
    # the frame's target for t_k) after the start-up
    assert s["load_tracking_points"] > 150
    assert s["load_tracking_rms"] < RMS_TOL
    assert s["load_tracking_max"] < MAX_TOL


@pytest.mark.parametrize("master", cosim.MASTERS)
def test_the_frame_receives_the_specimens_force_at_every_point(coupled, master):
    cols, rows = history(coupled[master])
    f, got = cols.index("specimen.axial_force"), cols.index("frame.axial_force")
    u, ugot = cols.index("specimen.platen_displacement"), cols.index("frame.platen_displacement")
    v, vgot = cols.index("frame.platen_velocity"), cols.index("specimen.platen_velocity")
    # the frame's input over the step from t_k (recorded at t_k+1) is the specimen's
    # output at t_k, bit for bit; the specimen's velocity likewise the frame's
    for prev, row in zip(rows, rows[1:]):
        assert row[got] == prev[f]
        assert row[ugot] == prev[u]
        assert row[vgot] == prev[v]
    assert max(r[f] for r in rows) > SWITCH_FORCE  # and it was loaded


@pytest.mark.parametrize("master", cosim.MASTERS)
def test_the_switch_happens_once_at_its_fraction(coupled, master):
    cols, rows = history(coupled[master])
    ph, mf = cols.index("frame.control_phase"), cols.index("frame.measured_force")
    st = cols.index("frame.switch_time")
    changes = [i for i in range(1, len(rows)) if rows[i][ph] != rows[i - 1][ph]]
    assert len(changes) == 1
    i = changes[0]
    assert rows[i - 1][ph] == 0 and rows[i][ph] == 1
    # the sample that switched reached 60 % of the expected peak, the one before did not
    assert rows[i][mf] >= SWITCH_FORCE > rows[i - 1][mf]
    assert rows[i][st] == pytest.approx(rows[i - 1][0], abs=1e-12)
    assert all(r[st] == -1.0 for r in rows[:i])


def test_the_two_masters_agree_to_the_last_bit(coupled):
    a = (coupled["libcosim"] / "history.csv").read_bytes()
    b = (coupled["fmpy"] / "history.csv").read_bytes()
    assert a == b


@pytest.fixture(scope="session")
def confined(fmus: Path, tmp_path_factory) -> dict[str, Path]:
    """The default system with the frame's cell at 10 MPa (10 MPa/ms, 5 kHz pump), to 2 ms:
    the hydrostatic stage, then load control. Name -> output folder."""
    out = {}
    for master in cosim.MASTERS:
        folder = tmp_path_factory.mktemp(f"confined_{master}")
        r = run_example(fmus, folder, "--master", master, "--stop-time", "2e-3",
                        "--set", "frame.confining_pressure_target=10e6")
        assert r.returncode == 0, f"{master}: {r.stderr[-3000:]}"
        out[master] = folder
    return out


def test_the_frames_cell_confines_the_specimen(confined):
    """The specimen holds over each step the cell pressure of the step's start (bit for
    bit); the hydrostatic stage ends at the first point with p >= 0.999 p_c, by hand
    1 ms of ramp + tau ln(1000 tau r (1 - exp(-T / tau)) / p_c) = 1.110 ms (tau = 1 /
    (2 pi 5 kHz)); the axial stress holds on the cell pressure within 10 % of p_c after
    0.1 ms (5.3 % measured at h = 5 mm); after it the deviatoric stress rises under load
    control from the stage's end; the two masters agree to the last bit."""
    import math

    cols, rows = history(confined["fmpy"])
    c = {n: cols.index(n) for n in ("time", "frame.confining_pressure",
                                    "specimen.confining_pressure_held", "frame.control_phase",
                                    "frame.deviatoric_start_time", "specimen.axial_stress",
                                    "specimen.deviatoric_stress")}
    for prev, row in zip(rows, rows[1:]):
        assert row[c["specimen.confining_pressure_held"]] == prev[c["frame.confining_pressure"]]
    tau = 1 / (2 * math.pi * 5000.0)
    t_end = 1e-3 + tau * math.log(1000 * tau * 1e10 * (1 - math.exp(-1e-3 / tau)) / 10e6)
    t_d = rows[-1][c["frame.deviatoric_start_time"]]
    assert t_end <= t_d < t_end + 1e-5 + 1e-12
    hold = [abs(r[c["specimen.axial_stress"]] - r[c["frame.confining_pressure"]])
            for r in rows if r[c["frame.control_phase"]] == 3 and r[c["time"]] >= 1e-4]
    assert hold and max(hold) < 0.1 * 10e6
    assert rows[-1][c["frame.control_phase"]] == 0
    assert rows[-1][c["specimen.deviatoric_stress"]] > 20e6
    s = json.loads((confined["fmpy"] / "cosim_summary.json").read_text())
    assert s["deviatoric_start_time_s"] == t_d and s["pressure_received_max_abs_diff"] == 0.0
    a = (confined["libcosim"] / "history.csv").read_bytes()
    assert a == (confined["fmpy"] / "history.csv").read_bytes()


@pytest.mark.parametrize("master", cosim.MASTERS)
@pytest.mark.parametrize("setting, name", [
    ("frame.frame_stiffness=-1e11", "frame_stiffness"),
    ("frame.switch_fraction=2", "switch_fraction"),
    ("frame.confining_pressure_target=-1e6", "confining_pressure_target"),
])
def test_a_bad_frame_parameter_is_refused_at_initialisation(fmus, tmp_path, master,
                                                            setting, name):
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    r = run_example(fmus, tmp_path, "--master", master, "--stop-time", "1e-4",
                    "--set", setting, tmpdir=tmp)
    assert r.returncode == _common.EXIT_FAILED
    err = r.stdout + r.stderr
    assert name in err, err[-3000:]
    s = json.loads((tmp_path / "cosim_summary.json").read_text())
    assert s["steps"] == 0 and s["error"]
    # libcosim aborts its (child) process on the FMU's error: its temporary files are
    # still removed, by the process that owns them
    assert not list(tmp.iterdir()), sorted(p.name for p in tmp.iterdir())


def test_bad_system_files_and_overrides_are_named(fmus, tmp_path):
    for extra, what in ((["--set", "frame.no_such=1"], "no_such"),
                        (["--set", "nosim.x=1"], "nosim"),
                        (["--set", "frame.platen_mass=heavy"], "frame.platen_mass"),
                        (["--system", str(tmp_path / "missing.xml")], "missing.xml")):
        r = run_example(fmus, tmp_path, *extra)
        assert r.returncode == _common.EXIT_USAGE
        assert what in r.stderr, r.stderr


def test_missing_fmus_are_named(tmp_path):
    r = subprocess.run([sys.executable, str(EXAMPLE), "--fmu-dir", str(tmp_path),
                        "--out", str(tmp_path / "out")],
                       capture_output=True, text=True, timeout=120, cwd=REPO)
    assert r.returncode == _common.EXIT_USAGE
    assert "pack-fmu.sh" in r.stderr and "FdemSpecimen.fmu" in r.stderr


def test_the_frame_fmu_validates(fmus):
    from fmpy import read_model_description
    from fmpy.validation import validate_fmu

    path = fmus / "ServoFrame.fmu"
    assert validate_fmu(str(path)) == []
    md = read_model_description(str(path))
    names = {v.name: v for v in md.modelVariables}
    assert names["axial_force"].causality == "input"
    assert names["platen_displacement"].causality == "input"
    assert names["platen_velocity"].causality == "output"
    # every parameter of the model, with the model's defaults as start values
    import servo_frame as sf  # noqa: PLC0415 (fmu/servo_frame, put on the path above)

    defaults = sf.FrameParameters()
    for name, _ in sf.PARAMETERS:
        v = names[name]
        assert v.causality == "parameter" and v.variability == "fixed"
        assert float(v.start) == float(getattr(defaults, name))
