"""The example masters of ``analysis/examples/`` on the real FMU, at a coarse mesh.

The FMU is ``$FDEM_FMU`` (the FMI 2.0 ``FdemSpecimen.fmu``; the FMI 3.0
``FdemSpecimen-fmi3.fmu`` lies next to it) or ``<repo>/target/fmu/FdemSpecimen.fmu``;
without it the tests fail with the command that builds it (``scripts/pack-fmu.sh``).
Every run is the UCS specimen at h = 5 mm (700 triangles) for 1 to 2.5 ms of simulated
time, a few seconds each; the file takes about 20-25 s on two cores.
"""

from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from fdem_analysis import open_result

ANALYSIS = Path(__file__).resolve().parents[1]
REPO = ANALYSIS.parent
EXAMPLES = ANALYSIS / "examples"
sys.path.insert(0, str(EXAMPLES))

import _common  # noqa: E402
import confined_unloading  # noqa: E402
import constant_velocity  # noqa: E402
import friction_sweep  # noqa: E402
import servo_load_control  # noqa: E402

#: the coarse mesh of every test run [m]
H = "5e-3"
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"

#: servo test run: load control at the default 50 GPa/s up to 80 MPa (t = 1.6 ms), then
#: the hold velocity to 2.5 ms
SERVO_STOP = 2.5e-3
SERVO_SWITCH = 8e7
#: tracking tolerances of the load-control phase after the 0.2 ms start-up transient
#: (measured at h = 5 mm: RMS 0.30 %, max 1.70 %, both at the first points after 0.2 ms)
SERVO_RMS_TOL = 0.01
SERVO_MAX_TOL = 0.05


def fmu_file() -> Path:
    """``$FDEM_FMU`` or the repository's packed FMU."""
    env = os.environ.get("FDEM_FMU")
    return Path(env) if env else _common.DEFAULT_FMU


@pytest.fixture(scope="session")
def fmu() -> Path:
    """The FMI 2.0 FMU (the FMI 3.0 one next to it is checked too)."""
    p = fmu_file()
    for f in (p, p.with_name(p.stem + _common.FMI3_SUFFIX + p.suffix)):
        if not f.is_file():
            pytest.fail(f"no FMU at {f}: run scripts/pack-fmu.sh (it writes "
                        f"target/fmu/FdemSpecimen.fmu and FdemSpecimen-fmi3.fmu) "
                        f"or set FDEM_FMU to the FdemSpecimen.fmu to test")
    return p


def assert_png(path: Path) -> None:
    assert path.is_file(), f"{path} was not written"
    data = path.read_bytes()
    assert data[:8] == PNG_MAGIC, f"{path} is not a PNG"
    assert len(data) > 10_000, f"{path} is only {len(data)} bytes"


def run_main(module, *args: str | Path) -> tuple[int, float]:
    t0 = time.perf_counter()
    code = module.main([str(a) for a in args])
    return code, time.perf_counter() - t0


# ---------------------------------------------------------------- constant velocity


def test_constant_velocity(fmu: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "cv"
    code, wall = run_main(constant_velocity, "--fmu", fmu, "--element-size", H,
                          "--stop-time", "1e-3", "--out", out)
    printed = capsys.readouterr().out
    assert code == 0, printed
    print(f"constant_velocity: {wall:.1f} s")
    for name in ("stress_strain.png", "crack_counts.png", "fracture_pattern_broken.png",
                 "damage_progression.png", "energies.png"):
        assert_png(out / name)
    assert (out / "summary.json").stat().st_size > 0
    assert (out / "fmu" / "summary.json").stat().st_size > 0
    assert "peak axial stress" in printed and "broken joints" in printed

    fmpy_out = _common.read_csv(out / "outputs.csv")
    assert fmpy_out["time"][-1] == pytest.approx(1e-3, rel=1e-12)
    assert len(fmpy_out["time"]) == 101  # 100 communication steps of 1e-5 s
    with open_result(out / "fmu" / "result.nc") as ds:
        t = ds["series_time"].values
        stress = ds["axial_stress"].values
        assert t[-1] == pytest.approx(fmpy_out["time"][-1], rel=1e-12)
        assert stress[-1] == pytest.approx(fmpy_out["axial_stress"][-1], rel=1e-12)
        assert ds["axial_strain"].values[-1] == pytest.approx(
            fmpy_out["axial_strain"][-1], rel=1e-12)
        assert ds.attrs["stop_reason"] == "terminated"
        assert float(ds.attrs["element_size_m"]) == pytest.approx(5e-3)
    # elastic so far: the stress grows with the platen travel, nothing failed
    assert fmpy_out["failed"][-1] == 0
    assert fmpy_out["axial_stress"][-1] > 10e6
    assert fmpy_out["platen_velocity"].min() == fmpy_out["platen_velocity"].max() == 0.1

    # a second call into the same folder is refused, naming it and --overwrite; the
    # first run's files stay; with --overwrite it runs again
    before = (out / "fmu" / "result.nc").read_bytes()
    code, _ = run_main(constant_velocity, "--fmu", fmu, "--element-size", H,
                       "--stop-time", "1e-4", "--out", out)
    err = capsys.readouterr().err
    assert code == _common.EXIT_USAGE
    assert str(out / "fmu") in err and "--overwrite" in err, err
    assert (out / "fmu" / "result.nc").read_bytes() == before
    code, _ = run_main(constant_velocity, "--fmu", fmu, "--element-size", H,
                       "--stop-time", "1e-4", "--out", out, "--overwrite")
    assert code == 0, capsys.readouterr()
    assert _common.read_csv(out / "outputs.csv")["time"][-1] == pytest.approx(1e-4)


# ---------------------------------------------------------------- servo

_servo_runs: dict[str, Path] = {}


def servo_run(fmu: Path, version: str, root: Path) -> Path:
    """Out folder of the servo test run with the FMI ``version`` FMU (run once)."""
    if version not in _servo_runs:
        out = root / f"servo_{version}"
        args = ["--fmu", fmu, "--element-size", H, "--stop-time", str(SERVO_STOP),
                "--switch-stress", str(SERVO_SWITCH), "--out", out]
        if version == "fmi3":
            args.append("--fmi3")
        code, wall = run_main(servo_load_control, *args)
        assert code == 0
        print(f"servo_load_control {version}: {wall:.1f} s")
        _servo_runs[version] = out
    return _servo_runs[version]


@pytest.fixture(scope="module")
def servo_root(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("servo")


@pytest.mark.parametrize("version", ["fmi2", "fmi3"])
def test_servo_load_control(fmu: Path, servo_root: Path, version: str) -> None:
    out = servo_run(fmu, version, servo_root)
    assert_png(out / "servo.png")
    h = _common.read_csv(out / "servo_history.csv")
    s = json.loads((out / "servo_summary.json").read_text())
    assert s["fmi_version"] == ("3.0" if version == "fmi3" else "2.0")
    t, phase = h["time_s"], h["phase"]
    target, stress, v = h["target_stress_pa"], h["axial_stress_pa"], h["velocity_m_per_s"]
    assert t[-1] == pytest.approx(SERVO_STOP, rel=1e-9)
    assert np.all(np.diff(t) > 0)

    # one switch, at the first point where the stress reached the switch stress
    k = int(np.argmax(phase == 1))
    assert phase[k] == 1 and np.all(phase[:k] == 0) and np.all(phase[k:] == 1)
    assert np.all(stress[:k] < SERVO_SWITCH) and stress[k] >= SERVO_SWITCH
    assert s["switch_time_s"] == pytest.approx(t[k])

    # load control: the stress follows rate * t after the start-up transient
    assert np.allclose(target, s["rate_pa_per_s"] * t, rtol=1e-12)
    sel = (phase == 0) & (t >= s["settle_time_s"])
    assert sel.sum() > 100
    rel = (stress[sel] - target[sel]) / target[sel]
    rms, worst = float(np.sqrt(np.mean(rel ** 2))), float(np.max(np.abs(rel)))
    print(f"servo {version}: tracking RMS {100 * rms:.3f} %, max {100 * worst:.3f} %")
    assert rms < SERVO_RMS_TOL
    assert worst < SERVO_MAX_TOL
    assert s["rms_relative_error"] == pytest.approx(rms, rel=1e-9)
    assert s["max_relative_error"] == pytest.approx(worst, rel=1e-9)

    # the velocity stays in its bounds; after the switch it is the constant hold velocity
    assert np.all(v >= 0.0) and np.all(v <= s["v_max_m_per_s"])
    assert np.all(v[k:] == s["hold_velocity_m_per_s"])
    assert 0.0 < s["hold_velocity_m_per_s"] < s["v_max_m_per_s"]
    # the hold velocity drives the specimen at about the ramp's stress rate
    late = t >= t[k] + 2e-4
    rate = np.polyfit(t[late], stress[late], 1)[0]
    assert rate == pytest.approx(s["rate_pa_per_s"], rel=0.05)
    assert not s["failed"]


def test_servo_fmi2_and_fmi3_agree(fmu: Path, servo_root: Path) -> None:
    """The two FMI versions wrap one instance: the same master gives the same history."""
    a = _common.read_csv(servo_run(fmu, "fmi2", servo_root) / "servo_history.csv")
    b = _common.read_csv(servo_run(fmu, "fmi3", servo_root) / "servo_history.csv")
    for name in a:
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)


def test_servo_gains_follow_the_specimen() -> None:
    """Kp = 2 pi f_c / K, Ki = Kp 2 pi f_c / 4, v_ff = rate / K (the module's design)."""
    g = servo_load_control.design_gains(4.5e11, 1.2e7, 5e10, 4000.0)
    w = 2 * np.pi * 4000.0
    assert g.kp == pytest.approx(w / 4.5e11)
    assert g.ki == pytest.approx(g.kp * w / 4)
    assert g.feedforward_m_per_s == pytest.approx(5e10 / 4.5e11)
    assert g.impedance_ratio == pytest.approx(g.kp * 1.2e7 / 2)
    # anti-windup: the integral stops while the output is clamped and the error pushes
    # further out, and runs again as soon as the error pulls it back
    pi = servo_load_control.PI(kp=0.1, ki=1.0, feedforward=0.5, v_min=0.0, v_max=1.0)
    assert pi.update(10.0, 1.0) == 1.0 and pi.integral == 0.0  # clamped high, frozen
    assert pi.update(-1.0, 1.0) == pytest.approx(0.4) and pi.integral == -1.0
    assert pi.update(-1.0, 1.0) == 0.0 and pi.integral == -1.0  # clamped low, frozen
    assert pi.update(1.0, 1.0) == 0.0 and pi.integral == 0.0  # clamped, pulled back: runs
    assert pi.smooth == 0.5


# ---------------------------------------------------------------- friction sweep


def test_friction_sweep(fmu: Path, tmp_path: Path) -> None:
    out = tmp_path / "sweep"
    frictions = [0.0, 0.25, 0.5]
    code, wall = run_main(friction_sweep, "--fmu", fmu, "--element-size", H,
                          "--stop-time", "1e-3", "--jobs", "2", "--out", out,
                          "--frictions", *map(str, frictions))
    assert code == 0
    print(f"friction_sweep: {wall:.1f} s")
    assert_png(out / "peak_vs_friction.png")
    assert_png(out / "stress_strain_overlay.png")
    with xr.open_dataset(out / "sweep.nc") as ds:
        assert ds["platen_friction"].dims == ("platen_friction",)
        assert ds["platen_friction"].values.tolist() == frictions
        assert ds["axial_stress"].dims == ("platen_friction", "series_time")
        assert ds.sizes["series_time"] == 101
        peak = ds["peak_axial_stress"].values
        print("sweep peaks [Pa]: " + ", ".join(f"{p:.10g}" for p in peak))
        for i, mu in enumerate(frictions):
            with open_result(out / "runs" / f"mu_{mu:g}" / "result.nc") as run:
                series = run["axial_stress"].values
                assert peak[i] == np.max(series)
                np.testing.assert_array_equal(ds["axial_stress"].values[i], series)
        assert not ds["failed"].values.any()
        # Platen friction confines the specimen's ends, so before the peak the stress at
        # a given platen travel does not fall with the friction. At h = 5 mm and 1 ms
        # (elastic, 38.5 MPa) the ends stick fully from about mu = 0.25: 0 -> 0.25 gives
        # +0.29 %, 0.25 -> 0.5 only +3e-7, so "non-decreasing" allows 1e-6 relative.
        assert np.all(np.diff(peak) >= -1e-6 * peak[:-1]), peak
        assert peak[1] > 1.001 * peak[0], peak
        # and so it is at every communication point after the first 0.2 ms (before, the
        # axial waves' reverberations differ: mu = 0.25 is 0.04 % below mu = 0 at 0.08 ms)
        s = ds["axial_stress"].values[:, ds["series_time"].values >= 2e-4]
        assert np.all(s[1] > s[0]) and np.all(s[2] >= s[1] - 1e-6 * s[1])


def test_confined_unloading(fmu: Path, tmp_path: Path) -> None:
    """The hydrostatic stage to 20 MPa, the deviatoric load to 215 MPa (above the
    unconfined strength at h = 5 mm, about 187 MPa), then the confinement falls at 20 MPa
    per ms while the servo holds the axial stress: the specimen fails on the way down, at
    the confinement Mohr-Coulomb gives from the envelope of the `envelope` study at h = 6
    mm (sigma_c 188 MPa, k 2.93: (215 - 188) / 2.93 = 9.2 MPa) within 3 MPa (another
    mesh: the envelope's own interval of sigma_c is +-7 MPa, i.e. +-2.4 MPa of sigma_3).
    The hold tracks within 2 % RMS."""
    out = tmp_path / "unloading"
    code, wall = run_main(confined_unloading, "--fmu", fmu, "--element-size", H,
                          "--velocity", "0.3", "--threads", "1", "--out", out,
                          "--sigma-c", "188e6", "--k", "2.93")
    print(f"confined_unloading: {wall:.1f} s")
    assert code == 0
    assert_png(out / "unloading.png")
    s = json.loads((out / "unloading_summary.json").read_text())
    f = s["failure"]
    assert 0 < f["confining_pressure_pa"] < 20e6
    assert abs(f["confining_pressure_pa"] - s["predicted_failure_confinement_pa"]) < 3e6, s
    assert s["hold_error_rms"] < 0.02
    hist = _common.read_csv(out / "unloading_history.csv")
    phase = hist["phase"]
    # the hydrostatic stage: the confinement never above the axial stress it was set
    # from (or what it held before), never falling, and at 20 MPa when it ends
    hyd = np.flatnonzero(phase == 0)
    p = hist["confining_pressure_pa"]
    assert np.all(np.diff(p[hyd]) >= 0)
    assert np.all(p[hyd][1:] <= np.maximum(hist["axial_stress_pa"][hyd][1:], p[hyd][:-1]))
    assert p[np.flatnonzero(phase == 1)[0]] == 20e6


# ---------------------------------------------------------------- no FMU


@pytest.mark.parametrize("module", [constant_velocity, servo_load_control, friction_sweep,
                                    confined_unloading],
                         ids=lambda m: m.__name__)
def test_missing_fmu_is_an_error(module, tmp_path: Path,
                                 capsys: pytest.CaptureFixture[str]) -> None:
    code = module.main(["--fmu", str(tmp_path / "none.fmu"), "--out", str(tmp_path / "o")])
    assert code == _common.EXIT_USAGE
    assert "scripts/pack-fmu.sh" in capsys.readouterr().err
