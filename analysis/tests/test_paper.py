"""``python -m fdem_analysis paper`` on a small copy of the study (30 x 60 mm specimens,
10 x 2.5 mm slots, h = 5 mm, two single-flaw angles and one double-flaw angle): every run, the figures and a
REPORT.md whose tables hold the runs' own numbers beside the seed's."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from types import SimpleNamespace
from pathlib import Path

import pytest
import tomlkit

import numpy as np

from fdem_analysis.studies.report import (_calibrated, _mesh_note, _unrecorded_note, linear_fit,
                                        spearman)
from fdem_analysis.studies.skeleton import material_text
from fdem_analysis.sweeps.sweepfile import set_key

REPO = Path(__file__).resolve().parents[2]


def fdem_binary() -> Path:
    env = os.environ.get("FDEM_BIN")
    return Path(env) if env else REPO / "target" / "release" / "fdem"


def small_cases(dst: Path, single: list[int], double: list[int]) -> Path:
    """The shipped cases and sweep files, made small: 30 x 60 mm, 10 x 2.5 mm slots,
    h = 5 mm."""
    (dst / "sweeps").mkdir(parents=True, exist_ok=True)

    def edit(name: str, sets: dict) -> None:
        doc = tomlkit.parse((REPO / "cases" / name).read_text())
        for k, v in sets.items():
            set_key(doc, k, v)
        (dst / name).write_text(tomlkit.dumps(doc))

    small = {"geometry.width": 0.03, "geometry.height": 0.06, "mesh.element_size": 5e-3}
    edit("ucs.toml", small)
    edit("brazilian.toml", {"mesh.element_size": 5e-3})
    # 2.5 mm apertures: the 1 mm slot ends would set a 3 times smaller time step
    edit("single_flaw.toml", {**small, "geometry.flaws[0].length": 0.01,
                              "geometry.flaws[0].aperture": 0.0025})
    edit("double_flaw.toml", {**small, "geometry.flaws[0].length": 0.01,
                              "geometry.flaws[0].centre": [0.0, 0.006],
                              "geometry.flaws[0].aperture": 0.0025,
                              "geometry.flaws[1].length": 0.01,
                              "geometry.flaws[1].centre": [0.0025, -0.006],
                              "geometry.flaws[1].aperture": 0.0025})
    for s, vals in (("single_flaw", single), ("double_flaw", double)):
        doc = tomlkit.parse((REPO / "cases" / "sweeps" / f"{s}.toml").read_text())
        key = list(doc["axes"].keys())[0]
        doc["axes"][key]["values"] = vals
        (dst / "sweeps" / f"{s}.toml").write_text(tomlkit.dumps(doc))
    return dst


def test_spearman_and_fit() -> None:
    assert spearman([0, 15, 30, 45], [1, 2, 3, 4]) == pytest.approx(1.0)
    assert spearman([0, 15, 30, 45], [4, 3, 2, 1]) == pytest.approx(-1.0)
    # ranks 1 2 3 4 against 1 3 2 4: 1 - 6 * 2 / (4 * 15) = 0.8
    assert spearman([0, 1, 2, 3], [10, 30, 20, 40]) == pytest.approx(0.8)
    # ties get their mean rank: x ranks 1 2 3 4, y ranks 1.5 1.5 3 4
    rx, ry = np.array([1, 2, 3, 4.0]), np.array([1.5, 1.5, 3, 4])
    assert spearman([0, 15, 30, 45], [7, 7, 8, 9]) == pytest.approx(np.corrcoef(rx, ry)[0, 1])
    # fewer than three pairs (NaN left out), or a constant side: no correlation
    assert math.isnan(spearman([0, 15, 30], [1, 2, math.nan]))
    assert math.isnan(spearman([0, 15, 30], [5, 5, 5]))
    slope, icpt, r2 = linear_fit([0, 1, 2], [1, 3, 5])
    assert (slope, icpt, r2) == pytest.approx((2.0, 1.0, 1.0))
    # R^2 = 1 - residual / total sum of squares, as the hand-written fit had it
    x, y = np.array([0, 15, 30, 45, 60.0]), np.array([80, 86, 85, 97, 99.0])
    s, i, r2 = linear_fit(x, y)
    assert (s, i) == pytest.approx(tuple(np.polyfit(x, y, 1)), rel=1e-12)
    assert r2 == pytest.approx(1 - ((y - s * x - i) ** 2).sum() / ((y - y.mean()) ** 2).sum())
    assert math.isnan(linear_fit([0, 15, 30], [4, 4, 4])[2])


def test_material_text_tells_table1_from_calibrated_values() -> None:
    """The report names which of the shipped cases' values are the seed's Table 1 and
    which were calibrated (cases/README.md: f_t 6.217 MPa and c 53.6 MPa, against Table 1's
    9.2 and 55.4)."""
    for name in ("single_flaw.toml", "double_flaw.toml"):
        sweep = SimpleNamespace(axes={"alpha_deg": [0]},
                                base_text=(REPO / "cases" / name).read_text())
        text = material_text({"x": (sweep, REPO, [])})
        assert "The seed's Table 1: E 55 GPa, nu 0.15, phi 35 deg." in text, text
        assert "f_t 6.217 MPa (Table 1: 9.2), c 53.6 MPa (Table 1: 55.4), G_I = 10.96" in text
        assert "Calibrated to the experiment" in text
    # a case at Table 1's values: nothing is called calibrated
    base = (REPO / "cases" / "single_flaw.toml").read_text()
    doc = tomlkit.parse(base)
    doc["material"]["tensile_strength"] = 9.2e6
    doc["material"]["cohesion"] = 55.4e6
    text = material_text({"x": (SimpleNamespace(axes={"a": [0]}, base_text=tomlkit.dumps(doc)),
                                 REPO, [])})
    assert "f_t 9.2 MPa, c 55.4 MPa, phi 35 deg." in text and "Calibrated" not in text
    assert "its compliance compensated" in text
    doc["solver"]["compensate_joint_compliance"] = False
    text = material_text({"x": (SimpleNamespace(axes={"a": [0]}, base_text=tomlkit.dumps(doc)),
                                 REPO, [])})
    assert "its compliance NOT compensated" in text
    # a value off Table 1 that the calibration does not fit is not called calibrated
    doc["material"]["youngs_modulus"] = 50e9
    doc["material"]["tensile_strength"] = 6.217e6
    text = material_text({"x": (SimpleNamespace(axes={"a": [0]}, base_text=tomlkit.dumps(doc)),
                                 REPO, [])})
    assert "The seed's Table 1: nu 0.15, c 55.4 MPa, phi 35 deg." in text, text
    assert "Calibrated to the experiment" in text and "f_t 6.217 MPa (Table 1: 9.2), G_I" in text
    assert ("Not Table 1's and not part of the calibration (the case's own): "
            "E 50 GPa (Table 1: 55).") in text


def test_calibration_rule_and_mesh_note() -> None:
    # Brazilian: HOSS 9.9, measured 9.2 MPa; 5 % of either
    assert _calibrated(9.24e6, 9.9e6, 9.2e6)  # +0.4 % of the measurement
    assert _calibrated(9.5e6, 9.9e6, 9.2e6)  # -4.0 % of HOSS, +3.3 % of the measurement
    assert not _calibrated(8.7e6, 9.9e6, 9.2e6)  # -12 % and -5.4 %
    assert not _calibrated(10.5e6, 9.9e6, 9.2e6)  # +6.1 % and +14 %
    assert "calibrated at this element size" in _mesh_note(1e-3)
    assert "calibrated at 1 mm" in _mesh_note(1.25e-3)


def test_wall_time_note_names_runs_made_by_unrecorded_invocations() -> None:
    """A study resumed after a kill: the killed invocations recorded no time, so the
    command's time covers only the runs of the last one; the report says so and gives the
    runs' own sum (600 + 60 + 100 + 200 s = 16.0 min; on 2 workers 8.0 min)."""
    calib = {"ucs": {"wall_time_s": 600.0}, "brazilian": {"wall_time_s": 60.0}}
    study = {"single_flaw": SimpleNamespace(var=lambda k: np.array([100.0, 200.0, np.nan]))}
    timing = {"invocations": [{"wall_time_s": 250.0, "runs_run": 1}]}
    text = _unrecorded_note(timing, study, calib, workers=2)
    assert "covers the 1 run(s)" in text and "the other 3 were made" in text, text
    assert "add up to 16.0 min (one worker each); on 2 workers that is at least 8.0 min" in text
    assert "on 2 workers" not in _unrecorded_note(timing, study, calib, workers=None)
    # every run made by a recorded invocation: nothing to say
    timing["invocations"].append({"wall_time_s": 900.0, "runs_run": 3})
    assert _unrecorded_note(timing, study, calib, workers=2) == ""


def test_paper_on_small_cases(tmp_path: Path) -> None:
    if not fdem_binary().is_file():
        pytest.skip(f"no fdem binary at {fdem_binary()}")
    cases = small_cases(tmp_path / "cases", single=[0, 90], double=[90])
    out = tmp_path / "paper"
    pub = tmp_path / "published"
    cmd = [sys.executable, "-m", "fdem_analysis", "--dpi", "60", "paper", "-o", str(out),
           "--cases", str(cases), "--workers", "2", "--fdem", str(fdem_binary()),
           "--publish", str(pub)]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=900, cwd=REPO)
    assert p.returncode == 0, p.stdout + p.stderr
    report = (out / "REPORT.md").read_text()
    # every run's own number is in the report, beside the seed's
    ucs = json.loads((out / "calibration" / "ucs" / "summary.json").read_text())
    assert f"| UCS [MPa] | 212.1 | 209 | {ucs['peak_axial_stress_pa'] / 1e6:.1f} |" in report
    br = json.loads((out / "calibration" / "brazilian" / "summary.json").read_text())
    # the flattened disc's strength at crack initiation where there is one, else the peak's
    t = br["initiation_tensile_strength_pa"]
    t = br["tensile_strength_pa"] if t is None else t
    assert f"| 9.9 | 9.2 | {t / 1e6:.1f} |" in report
    for sweep, alphas in (("single_flaw", (0, 90)), ("double_flaw", (90,))):
        for a in alphas:
            s = json.loads((out / sweep / f"alpha_deg={a}" / "summary.json").read_text())
            assert f"| {a} | {s['peak_axial_stress_pa'] / 1e6:.1f} |" in report, (sweep, a)
            assert f"| {sweep}/alpha_deg={a} |" in report
    for needle in ("## What is assumed", "our assumption", "## 5. The seed's statements",
                   "## 4. Coalescence and the crack network",
                   "single flaw, alpha = 0: tensile cracks start at the flaw's centre",
                   "double flaw: mode I opening at the horizontal flaw's centre",
                   "double flaw below single flaw at each alpha", "Wall time of the whole "
                   "command", "sum of the runs", "Commit `"):
        assert needle in report, needle
    study = json.loads((out / "study.json").read_text())
    verdicts = {c["statement"]: c["verdict"] for c in study["checks"]}
    assert set(verdicts.values()) <= {"agrees", "partly", "differs", "n/a"}
    # the verdict of "double below single" follows the numbers
    ds_ = json.loads((out / "double_flaw" / "alpha_deg=90" / "summary.json").read_text())
    ss_ = json.loads((out / "single_flaw" / "alpha_deg=90" / "summary.json").read_text())
    below = ds_["peak_axial_stress_pa"] < ss_["peak_axial_stress_pa"]
    assert verdicts["double flaw below single flaw at each alpha"] == (
        "agrees" if below else "differs")
    figs = sorted(p.name for p in (out / "figures").glob("*.png"))
    for name in ("fig04_ucs_stress_strain.png", "fig05_brazilian_fracture.png",
                 "fig06_single_flaw_progression.png", "fig07-12_single_flaw_fracture_patterns.png",
                 "fig13_single_flaw_stress_strain.png", "fig14_22_peak_vs_alpha.png",
                 "fig15_double_flaw_progression.png", "fig16-20_double_flaw_fracture_patterns.png",
                 "fig21_double_flaw_stress_strain.png", "shares_single_flaw.png",
                 "single_flaw_coalescence.png", "double_flaw_coalescence.png",
                 "coalescence_stresses.png"):
        assert name in figs, name
        assert f"figures/{name}" in report
        assert (pub / "figures" / name).is_file()
    assert (pub / "REPORT.md").read_text() == report
    assert (pub / "single_flaw_sweep_table.csv").is_file()
    # the coalescence tables hold each run's own measurements
    from fdem_analysis.fracture.coalescence import analyse
    from fdem_analysis.core.io import open_result

    for sweep, alphas in (("single_flaw", (0, 90)), ("double_flaw", (90,))):
        for what in ("initiation", "links", "network"):
            assert (pub / f"{sweep}_coalescence_{what}.csv").is_file()
        for a in alphas:
            with open_result(out / sweep / f"alpha_deg={a}" / "result.nc") as ds:
                c = analyse(ds)
            first = min((i for i in c.initiations if i.joint >= 0), key=lambda i: i.time)
            assert (f"| {a} | 1 | " in report and f"| {first.time * 1e3:.3f} | "
                    f"{first.stress / 1e6:.1f} ({first.share_of_peak * 100:.0f} %) |"
                    in report), (sweep, a)
            for lk in (lk for lk in c.links if lk.linked and lk.kind == "flaw-boundary"
                       and "." not in lk.a):
                assert f"| {lk.time * 1e3:.3f} | {lk.stress / 1e6:.1f} " in report
    co_checks = [c for c in study["checks"] if "alpha = 0: tensile cracks start" in
                 c["statement"] or "horizontal flaw's centre in every case" in c["statement"]]
    assert len(co_checks) == 2 and all(c["verdict"] in ("agrees", "partly", "differs")
                                       for c in co_checks)
    timing = json.loads((out / "timing.json").read_text())
    assert len(timing["invocations"]) == 1 and timing["invocations"][0]["runs_run"] == 5
    # again: nothing is run, the report is rewritten, the wall times add up
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=300, cwd=REPO)
    assert p.returncode == 0, p.stdout + p.stderr
    assert "5 of 5 runs already finished" in p.stdout
    timing = json.loads((out / "timing.json").read_text())
    assert [i["runs_run"] for i in timing["invocations"]] == [5, 0]
    # the coalescence section alone, from the same runs, published with its figures
    notes = tmp_path / "intro.md"
    notes.write_text("Made at h = 5 mm for the test.\n")
    pub2 = tmp_path / "coalescence"
    p = subprocess.run(cmd[:-2] + ["--coalescence-only", "--notes", str(notes),
                                   "--publish", str(pub2)],
                       capture_output=True, text=True, timeout=300, cwd=REPO)
    assert p.returncode == 0, p.stdout + p.stderr
    text = (pub2 / "COALESCENCE.md").read_text()
    assert text.startswith("# Coalescence and the crack network") and "h = 5 mm" in text
    assert "### The seed's coalescence statements" in text
    for name in ("single_flaw_coalescence.png", "coalescence_stresses.png"):
        assert (pub2 / "figures" / name).is_file() and f"figures/{name}" in text
    assert (pub2 / "double_flaw_coalescence_links.csv").is_file()


def test_paper_ensemble_on_small_cases(tmp_path: Path) -> None:
    """``paper --realisations 2``: every configuration on the meshes mesh.seed = 1, 2, the
    calibration too; the report's means and intervals and the "double below single"
    verdict equal a scipy computation on the runs' own summaries."""
    if not fdem_binary().is_file():
        pytest.skip(f"no fdem binary at {fdem_binary()}")
    from scipy import stats

    cases = small_cases(tmp_path / "cases", single=[0, 90], double=[90])
    out = tmp_path / "paper"
    pub = tmp_path / "published"
    cmd = [sys.executable, "-m", "fdem_analysis", "--dpi", "50", "paper", "-o", str(out),
           "--cases", str(cases), "--workers", "2", "--fdem", str(fdem_binary()),
           "--realisations", "2", "--publish", str(pub)]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=900, cwd=REPO)
    assert p.returncode == 0, p.stdout + p.stderr
    report = (out / "REPORT.md").read_text()
    assert report.startswith("# The seed paper's study with fdem on 2 meshes per configuration")

    def summaries(folder: Path) -> list[dict]:
        got = [json.loads((folder / f"realisation={r}" / "summary.json").read_text())
               for r in (1, 2)]
        assert [s["mesh_seed"] for s in got] == [1, 2]
        return got

    def iv(values: list[float]) -> str:
        a = np.asarray(values) / 1e6
        hw = stats.t.ppf(0.975, len(a) - 1) * a.std(ddof=1) / np.sqrt(len(a))
        return f"{a.mean():.1f} [{a.mean() - hw:.1f}, {a.mean() + hw:.1f}]"

    ucs = summaries(out / "calibration" / "ucs")
    assert ucs[0]["triangles"] != ucs[1]["triangles"] or ucs[0]["steps"] != ucs[1]["steps"]
    assert f"| UCS [MPa] | 212.1 | 209 | {iv([s['peak_axial_stress_pa'] for s in ucs])} |" \
        in report
    peaks = {}
    for sweep, alphas in (("single_flaw", (0, 90)), ("double_flaw", (90,))):
        for a in alphas:
            vals = []
            for r in (1, 2):
                s = json.loads((out / sweep / f"alpha_deg={a}__realisation={r}" /
                                "summary.json").read_text())
                assert s["mesh_seed"] == r
                vals.append(s["peak_axial_stress_pa"])
            peaks[(sweep, a)] = vals
            assert f"| {a} | 2/2 | {iv(vals)} |" in report, (sweep, a)
    import xarray as xr

    with xr.open_dataset(pub / "single_flaw_sweep.nc") as ds:
        assert ds.sizes["realisation"] == 2 and ds.sizes["alpha_deg"] == 2
    with xr.open_dataset(pub / "ucs_sweep.nc") as ds:
        assert list(ds["realisation"].values) == [1, 2]
    study = json.loads((out / "study.json").read_text())
    assert study["realisations"] == 2
    verdicts = {v["statement"]: v for v in study["verdicts"]}
    assert {v["verdict"] for v in verdicts.values()} <= {"agrees", "differs", "not resolved",
                                                         "n/a"}
    # double below single at 90: Welch's interval of single - double against 5 % of the
    # single flaw's mean
    s90, d90 = np.asarray(peaks[("single_flaw", 90)]), np.asarray(peaks[("double_flaw", 90)])
    d = s90.mean() - d90.mean()
    va, vb = d90.var(ddof=1) / 2, s90.var(ddof=1) / 2
    dof = (va + vb) ** 2 / (va ** 2 + vb ** 2)
    hw = stats.t.ppf(0.975, dof) * np.sqrt(va + vb)
    want = ("agrees" if d - hw > 0 else "differs" if d + hw < 0.05 * s90.mean()
            else "not resolved")
    assert verdicts["double flaw below single flaw at each alpha"]["verdict"] == want
    assert f"90: {d / 1e6:.1f} [{(d - hw) / 1e6:.1f}, {(d + hw) / 1e6:.1f}]" in \
        verdicts["double flaw below single flaw at each alpha"]["measured"]
    # the coalescence statements are counted over the meshes
    co = verdicts["double flaw: mode I opening at the horizontal flaw's centre in every case"]
    assert co["measured"].startswith(("holds on 0 of 2", "holds on 1 of 2", "holds on 2 of 2"))
    assert len(co["parts"]) == 2
    for name in ("fig04_ucs_stress_strain_ensemble.png", "fig05_brazilian_fracture.png",
                 "fig13_single_flaw_stress_strain_ensemble.png",
                 "fig14_22_peak_vs_alpha_ensemble.png", "shares_double_flaw_ensemble.png",
                 "fig07-12_single_flaw_fracture_patterns.png",
                 "coalescence_stresses_ensemble.png", "double_flaw_coalescence.png"):
        assert f"figures/{name}" in report, name
        assert (pub / "figures" / name).is_file(), name
    for needle in ("## 5. The seed's statements, tested on the ensemble",
                   "## 6. What the study resolves at this N", "The calibration's uncertainty",
                   "meshes that would resolve it", "| **all runs** | **10** |"):
        assert needle in report, needle
    # the coalescence stresses over the meshes: each run's own first initiation, its mean
    # and t interval over the two meshes
    from fdem_analysis.fracture.coalescence import analyse
    from fdem_analysis.fracture.coalescence_plots import first_initiation
    from fdem_analysis.core.io import open_result

    firsts = []
    for r in (1, 2):
        with open_result(out / "double_flaw" / f"alpha_deg=90__realisation={r}" /
                         "result.nc") as ds:
            firsts.append(first_initiation(analyse(ds)).stress)
    section = report[report.index("### double flaw"):]
    assert f"| 90 | {iv(list(d90))} | {iv(firsts)} (2/2) |" in section
    with xr.open_dataset(pub / "double_flaw_ensemble.nc") as st:
        np.testing.assert_allclose(float(st["peak_axial_stress_mean"].sel(alpha_deg=90)),
                                   d90.mean(), rtol=1e-12)


def test_paper_calibration_ensemble_alone(tmp_path: Path) -> None:
    """``paper --realisations 2 --groups brazilian,ucs``: only the calibration is run, in the
    whole study's folders, and reported on its own: its means and intervals equal a scipy
    computation on the runs' summaries; no flaw run is made and no flaw section written."""
    if not fdem_binary().is_file():
        pytest.skip(f"no fdem binary at {fdem_binary()}")
    from scipy import stats

    cases = small_cases(tmp_path / "cases", single=[0], double=[90])
    out = tmp_path / "paper"
    cmd = [sys.executable, "-m", "fdem_analysis", "--dpi", "50", "paper", "-o", str(out),
           "--cases", str(cases), "--workers", "2", "--fdem", str(fdem_binary()),
           "--realisations", "2", "--groups", "brazilian,ucs"]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=600, cwd=REPO)
    assert p.returncode == 0, p.stdout + p.stderr
    assert not (out / "single_flaw").exists() and not (out / "double_flaw").exists()
    report = (out / "REPORT.md").read_text()
    assert report.startswith("# The seed paper's calibration (Figs. 4-5) with fdem on 2 "
                             "meshes per configuration")
    assert "--realisations 2 --groups ucs,brazilian`" in report
    assert "**Only these groups of the study were run:** ucs, brazilian." in report
    # the sections it has, numbered in order; no flaw geometry is spoken of
    heads = [ln.split(" (")[0].split(" over ")[0] for ln in report.splitlines()
             if ln.startswith("## ") and ln[3].isdigit()]
    assert heads == ["## 1. Calibration", "## 2. The seed's statements, tested on the ensemble",
                     "## 3. Wall times"], heads
    assert "flaw geometry" not in report
    ucs = [json.loads((out / "calibration" / "ucs" / f"realisation={r}" / "summary.json")
                      .read_text())["peak_axial_stress_pa"] / 1e6 for r in (1, 2)]
    a = np.asarray(ucs)
    hw = stats.t.ppf(0.975, 1) * a.std(ddof=1) / np.sqrt(2)
    assert f"| UCS [MPa] | 212.1 | 209 | {a.mean():.1f} [{a.mean() - hw:.1f}, " \
           f"{a.mean() + hw:.1f}] |" in report
    assert "| Brazilian k 2P_c/(pi D) [MPa] |" in report
    study = json.loads((out / "study.json").read_text())
    assert study["groups"] == ["ucs", "brazilian"]
    statements = [v["statement"] for v in study["verdicts"]]
    assert statements and not [t for t in statements if "flaw" in t], statements
    assert any(t.startswith("UCS") for t in statements)
    assert any(t.startswith("Brazilian") for t in statements)


def test_committed_reports_statements_rerender_from_their_sweeps() -> None:
    """The seed's statements on the flaw sweeps in the committed reports (docs/paper:
    the single mesh at 1 mm, the ensemble of 5 meshes at 2 mm) are what the code gives
    from the committed sweep.nc files: the same measured text, rule and verdict (the
    single mesh's Spearman and line fits, the ensemble's trends, Welch differences,
    lack-of-fit and bootstrap intervals), and the same tables in REPORT.md."""
    from fdem_analysis.studies import report as rp
    from fdem_analysis.studies.ensemble_data import Ensemble
    from fdem_analysis.studies.ensemble_report import _resolution_table, flaw_rows, steps_table
    from fdem_analysis.sweeps.sweepdata import open_sweep

    docs = REPO / "docs" / "paper"
    one = {k: rp.SweepData(k, None, docs, open_sweep(docs / f"{k}_sweep.nc"))
           for k in ("single_flaw", "double_flaw")}
    s, d = one["single_flaw"], one["double_flaw"]
    checks = (rp._trend_checks(s, d) + rp._single_checks(s) + rp._double_checks(d, s)
              + rp._early_tensile_checks(s, d))
    committed = {c["statement"]: c
                 for c in json.loads((docs / "study.json").read_text())["checks"]}
    assert len(checks) == 12
    for c in checks:
        want = committed[c.statement]
        assert (c.measured, c.rule, c.verdict) == (want["measured"], want["rule"],
                                                    want["verdict"]), c.statement
    text = (docs / "REPORT.md").read_text()
    for sd in one.values():
        for line in rp._sweep_table(sd):
            assert line in text, line
    ens_dir = docs / "ensemble-2mm"
    ens = {k: Ensemble(k, None, ens_dir, open_sweep(ens_dir / f"{k}_sweep.nc"))
           for k in ("single_flaw", "double_flaw")}
    rows = flaw_rows(ens["single_flaw"], ens["double_flaw"])
    committed = {v["statement"]: v for v in
                 json.loads((ens_dir / "study.json").read_text())["verdicts"]}
    assert len(rows) == 12 and any("(bootstrap)" in r.measured for r in rows)
    for r in rows:
        want = committed[r.statement]
        assert (r.measured, r.rule, r.verdict, r.n_to_resolve) == (
            want["measured"], want["rule"], want["verdict"], want["n_to_resolve"]), r.statement
    text = (ens_dir / "REPORT.md").read_text()
    for line in _resolution_table(ens) + steps_table(ens):
        assert line in text, line
