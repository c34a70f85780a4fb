"""The strength envelope study (fdem_analysis.studies.envelope): the fits against exact
envelopes, the fracture-angle reading against a drawn band, the analysis over meshes, and
the command end to end on a reduced sweep (2 pressures x 2 meshes at h = 6 mm)."""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from fdem_analysis.studies import envelope as ev

from conftest import REPO, fdem_binary

S3 = np.array([0.0, 5e6, 10e6, 20e6, 40e6, 60e6])


def test_mohr_coulomb_fit_recovers_an_exact_envelope():
    """sigma_1 = 180 MPa + k sigma_3 with k of phi = 35 deg: phi back to 1e-9 deg, c =
    sigma_c / (2 sqrt k) = 46.86 MPa (hand: 180 / (2 x 1.9210))."""
    phi = math.radians(35.0)
    k = (1 + math.sin(phi)) / (1 - math.sin(phi))
    f = ev.fit_mohr_coulomb(S3, 180e6 + k * S3)
    assert f["phi_deg"] == pytest.approx(35.0, abs=1e-9)
    assert f["sigma_c_pa"] == pytest.approx(180e6, rel=1e-9)
    assert f["cohesion_pa"] == pytest.approx(180e6 / (2 * math.sqrt(k)), rel=1e-9)
    assert f["cohesion_pa"] == pytest.approx(46.86e6, rel=1e-3)
    assert ev.mohr_coulomb_angle_deg(35.0) == 27.5
    # one pressure only, or no strengthening: no angle
    assert math.isnan(ev.fit_mohr_coulomb([1e6, 1e6], [2e8, 2e8])["phi_deg"])
    assert math.isnan(ev.fit_mohr_coulomb(S3, 2e8 - 0.0 * S3)["phi_deg"])


def test_hoek_brown_fit_recovers_an_exact_envelope():
    """Hoek-Brown for intact granite, sigma_ci = 200 MPa, m_i = 32: both back to 1e-9."""
    s1 = ev.hoek_brown(S3, 200e6, 32.0)
    # by hand at 10 MPa: 10 + 200 sqrt(32 x 10 / 200 + 1) = 10 + 200 sqrt(2.6) = 332.49
    assert s1[2] == pytest.approx(332.49e6, rel=1e-4)
    f = ev.fit_hoek_brown(S3, s1)
    assert f["sigma_ci_pa"] == pytest.approx(200e6, rel=1e-9)
    assert f["m_i"] == pytest.approx(32.0, rel=1e-9)


def test_dominant_band_is_the_drawn_one():
    """200 points on a band at 30 deg from the vertical (two elements wide) among 100
    scattered ones: the band's angle within the 1 deg step, and its share of the
    weight; the mirror band at -30 deg reads 30 too."""
    rng = np.random.default_rng(3)
    t = rng.uniform(-0.05, 0.05, 200)
    a = math.radians(30.0)
    band = np.c_[0.03 + t * math.sin(a), 0.06 + t * math.cos(a)]
    band += rng.normal(0, 0.3e-3, band.shape)
    noise = np.c_[rng.uniform(0, 0.06, 100), rng.uniform(0, 0.12, 100)]
    pts = np.r_[band, noise]
    angle, share = ev.dominant_line_angle(pts, np.ones(len(pts)), 2e-3)
    assert abs(angle - 30.0) <= 1.0
    assert share > 0.6
    mirrored = pts * [-1, 1]
    assert abs(ev.dominant_line_angle(mirrored, np.ones(len(pts)), 2e-3)[0] - 30.0) <= 1.0
    assert math.isnan(ev.dominant_line_angle(np.zeros((0, 2)), np.zeros(0), 1e-3)[0])


def test_analysis_over_meshes_gives_the_mean_fit_and_its_interval():
    """Three meshes whose envelopes differ only in sigma_c (170, 180, 190 MPa), phi = 35
    deg: the mean sigma_c 180 MPa with the t interval 180 +- 4.303 x 10 / sqrt 3 =
    [155.2, 204.8] MPa, phi 35 deg on each."""
    phi = math.radians(35.0)
    k = (1 + math.sin(phi)) / (1 - math.sin(phi))
    rows = []
    for m, sc in zip((1, 2, 3), (170e6, 180e6, 190e6)):
        for p in S3:
            s1 = sc + k * p
            rows.append({"confining_pa": float(p), "realisation": m, "sigma1_pa": s1,
                         "q_pa": s1 - p, "strain_at_peak": 0.004, "ci_pa": 0.45 * (s1 - p),
                         "cd_pa": 0.8 * (s1 - p), "first_break_pa": 0.9 * (s1 - p)})
    a = ev.analyse(rows)
    f = a["fitted"]
    assert f["sigma_c_pa"]["mean"] == pytest.approx(180e6, rel=1e-9)
    hw = 4.302652729911275 * 10e6 / math.sqrt(3)
    assert f["sigma_c_pa"]["low"] == pytest.approx(180e6 - hw, rel=1e-6)
    assert f["phi_deg"]["mean"] == pytest.approx(35.0, abs=1e-9)
    p0 = a["by_pressure"][0]
    assert p0["ci_over_peak"]["mean"] == pytest.approx(0.45)
    assert p0["cd_over_peak"]["mean"] == pytest.approx(0.8)
    assert p0["n_done"] == 3
    text = ev.report(a, {"material": {"friction_angle_deg": 35.0, "cohesion": 53.6e6}},
                     2e-3, 60.0, 3600.0)
    assert "| 60 | " in text and "Hoek-Brown m_i" in text


def _old_run(folder: Path, damaged_from: int) -> dict:
    """A run folder as the solver wrote it before the crack-damage guard: 10 samples,
    q = 10 MPa a sample, the volumetric maximum (the crack damage point) at sample 8, the
    peak at 9; joints damaged from ``damaged_from`` on. Returns its ``confined``."""
    folder.mkdir()
    cols = ("time_s,axial_strain,damaged_joints,broken_tensile,broken_shear,broken_mixed,"
            "deviatoric_stress_pa")
    lines = [cols] + [f"{i * 1e-5!r},{i * 1e-4!r},{int(i >= damaged_from)},0,0,0,"
                      f"{i * 1e7!r}" for i in range(10)]
    (folder / "series.csv").write_text("\n".join(lines) + "\n")
    return {"crack_damage_stress_pa": 8e7, "crack_damage_axial_strain": 8 * 1e-4,
            "crack_initiation_stress_pa": 4e7, "crack_initiation_axial_strain": 4e-4}


def test_an_older_summary_gets_the_crack_damage_guard(tmp_path: Path):
    """A crack damage point before any damaged joint (damage only from the peak's sample
    9) is dropped with its crack initiation; with joints damaged from sample 3 on both
    stay, and the first damage is read (30 MPa); a summary with the new key is kept as
    it is."""
    c = ev.confined_reading(_old_run(tmp_path / "late", 9), tmp_path / "late")
    assert c["crack_damage_stress_pa"] is None and c["crack_initiation_stress_pa"] is None
    assert c["first_damage_stress_pa"] == 9e7
    c = ev.confined_reading(_old_run(tmp_path / "early", 3), tmp_path / "early")
    assert c["crack_damage_stress_pa"] == 8e7 and c["crack_initiation_stress_pa"] == 4e7
    assert c["first_damage_stress_pa"] == 3e7
    # damage from sample 5 on: the crack initiation (sample 4) comes before it
    c = ev.confined_reading(_old_run(tmp_path / "mid", 5), tmp_path / "mid")
    assert c["crack_damage_stress_pa"] == 8e7 and c["crack_initiation_stress_pa"] is None
    new = {"first_damage_stress_pa": 9e7, "crack_damage_stress_pa": 8e7}
    assert ev.confined_reading(new, tmp_path / "late") == new


def test_envelope_command_on_a_reduced_sweep(tmp_path: Path):
    """``python -m fdem_analysis envelope`` on a cases folder whose envelope sweep has 0
    and 20 MPa on 2 meshes at h = 6 mm: 4 confined tests, ENVELOPE.md with both rows, the
    figures, envelope.json; the confined peak above the unconfined on each mesh; the
    fitted friction angle positive and below 60 degrees; the tensile share smaller under
    confinement."""
    binary = fdem_binary()
    if not binary.is_file():
        pytest.skip(f"no fdem binary at {binary}")
    cases = tmp_path / "cases"
    (cases / "sweeps").mkdir(parents=True)
    shutil.copy(REPO / "cases" / "ucs.toml", cases / "ucs.toml")
    text = (REPO / "cases" / "sweeps" / "envelope.toml").read_text()
    text = text.replace("values = [0.0, 5e6, 10e6, 20e6, 40e6, 60e6]", "values = [0.0, 20e6]")
    text = text.replace("values = [1, 2, 3, 4, 5]", "values = [1, 2]")
    (cases / "sweeps" / "envelope.toml").write_text(text)
    out = tmp_path / "env"
    env = {**os.environ, "FDEM_BIN": str(binary)}
    p = subprocess.run([sys.executable, "-m", "fdem_analysis", "envelope", "-o", str(out),
                        "--cases", str(cases), "--element-size", "6e-3", "--workers", "2",
                        "--threads-per-run", "1", "--publish", str(tmp_path / "pub")],
                       capture_output=True, text=True, timeout=900, env=env)
    assert p.returncode == 0, p.stdout + p.stderr
    report = (out / "ENVELOPE.md").read_text()
    assert "| 0 | " in report and "| 20 | " in report
    for name in ("envelope.png", "curves.png", "patterns.png"):
        assert (out / "figures" / name).stat().st_size > 1000
        assert (tmp_path / "pub" / "figures" / name).is_file()
    data = json.loads((out / "envelope.json").read_text())
    runs = {(r["confining_pa"], r["realisation"]): r for r in data["runs"]}
    assert len(runs) == 4
    for m in (1, 2):
        assert runs[(20e6, m)]["sigma1_pa"] > runs[(0.0, m)]["sigma1_pa"] + 20e6
        assert runs[(20e6, m)]["stop_reason"] == "post_peak"
    phi = data["pooled"]["phi_deg"]
    assert 0 < phi < 60
    t0 = np.mean([runs[(0.0, m)]["tensile_share"] for m in (1, 2)])
    t20 = np.mean([runs[(20e6, m)]["tensile_share"] for m in (1, 2)])
    assert t20 < t0
