"""The strength envelope of the intact granite under confinement:
``python -m fdem_analysis envelope -o DIR [--element-size H] [--publish DIR]``.

Runs ``cases/sweeps/envelope.toml`` (the UCS case at the confining pressures 0-60 MPa on
the meshes ``mesh.seed`` = 1..5, each a confined test: the hydrostatic stage, then the
deviatoric one) on a dask cluster, then reads each run's ``summary.json`` (its
``confined`` reading: the axial stress sigma_1 at the deviatoric peak, the crack damage
and crack initiation thresholds, the first break) and ``result.nc`` (the broken joints at
the end: the tensile share and the angle of the through-going fracture), and fits on each
mesh

* Mohr-Coulomb, sigma_1 = sigma_c + k sigma_3 (least squares): phi = asin((k - 1) /
  (k + 1)), c = sigma_c / (2 sqrt(k));
* Hoek-Brown for intact rock, sigma_1 = sigma_3 + sigma_ci sqrt(m_i sigma_3 / sigma_ci + 1),
  by Hoek & Brown's own linearisation (sigma_1 - sigma_3)^2 = sigma_ci^2 + m_i sigma_ci
  sigma_3, a straight line in sigma_3;

and gives every number as the mean over the meshes with its 95 % Student-t interval (each
mesh is one realisation of the specimen; the pressures of one mesh are not independent
samples). It writes ``DIR/ENVELOPE.md``, ``DIR/envelope.json`` and ``DIR/figures/``
(the envelope with both fits, the stress-strain and volumetric curves by confinement, the
fracture patterns). Resumable like a sweep: finished runs are not run again.
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
import time
from pathlib import Path
from typing import Any, Sequence

import numpy as np
from matplotlib.figure import Figure

from ..core import repo
from ..core.ensemble import interval
from ..core.io import joint_segments, open_result, selected_joints
from ..sweeps.runner import ClusterOptions, SweepLock, default_binary, run_sweeps
from ..sweeps.sweepfile import load_sweep
from .study import failed_runs, prepare_folder, print_failures, run_cost, write_sweep_outputs

#: The sweep file under cases/sweeps/.
SWEEP = "envelope.toml"

#: What the literature says, for the report's comparison (each with its source).
LITERATURE = {
    "m_i": (32.0, 3.0, "Hoek's m_i of granite, 32 +- 3 (Hoek & Marinos 2000; Hoek 2007, "
                       "Table 11.2)"),
    "ratio": (23.0, 29.0, "m = sigma_c / sigma_t of this granite: 209 / 9.2 = 22.7 measured "
                          "(Lee & Jeon 2011, the seed's Table 1); 23-29 for granites "
                          "(Cai 2010)"),
    "ci_unconfined": (0.42, 0.47, "crack initiation over the peak, unconfined crystalline "
                                  "rock (Nicksiar & Martin 2013)"),
    "ci_confined": (0.50, 0.54, "crack initiation over the peak, confined (Nicksiar & "
                                "Martin 2013)"),
    "cd": (0.70, 0.90, "crack damage over the peak of granites (Martin & Chandler 1994; "
                       "Eberhardt et al. 1998)"),
}


# --- the fits ----------------------------------------------------------------------------


def fit_mohr_coulomb(s3: Sequence[float], s1: Sequence[float]) -> dict[str, float]:
    """Mohr-Coulomb through the peaks (sigma_3, sigma_1) [Pa], compression positive:
    sigma_1 = sigma_c + k sigma_3 by least squares, phi = asin((k - 1) / (k + 1)) [deg],
    c = sigma_c / (2 sqrt(k)) [Pa]. NaN without two distinct pressures or with k <= 1."""
    x, y = np.asarray(s3, float), np.asarray(s1, float)
    ok = np.isfinite(x) & np.isfinite(y)
    x, y = x[ok], y[ok]
    nan = {"sigma_c_pa": math.nan, "k": math.nan, "phi_deg": math.nan,
           "cohesion_pa": math.nan}
    if len(np.unique(x)) < 2:
        return nan
    k, sc = np.polyfit(x, y, 1)
    if not k > 1.0:
        return {**nan, "sigma_c_pa": float(sc), "k": float(k)}
    phi = math.degrees(math.asin((k - 1.0) / (k + 1.0)))
    return {"sigma_c_pa": float(sc), "k": float(k), "phi_deg": phi,
            "cohesion_pa": float(sc / (2.0 * math.sqrt(k)))}


def fit_hoek_brown(s3: Sequence[float], s1: Sequence[float]) -> dict[str, float]:
    """Hoek-Brown for intact rock (s = 1, a = 0.5) through the peaks [Pa], by Hoek & Brown
    (1980)'s linearisation: (sigma_1 - sigma_3)^2 = A + B sigma_3 by least squares,
    sigma_ci = sqrt(A), m_i = B / sigma_ci. NaN without two distinct pressures or A <= 0."""
    x, y = np.asarray(s3, float), np.asarray(s1, float)
    ok = np.isfinite(x) & np.isfinite(y)
    x, y = x[ok], y[ok]
    if len(np.unique(x)) < 2:
        return {"sigma_ci_pa": math.nan, "m_i": math.nan}
    b, a = np.polyfit(x, (y - x) ** 2, 1)
    if not a > 0.0:
        return {"sigma_ci_pa": math.nan, "m_i": math.nan}
    sci = math.sqrt(a)
    return {"sigma_ci_pa": sci, "m_i": float(b / sci)}


def hoek_brown(s3: np.ndarray, sigma_ci: float, m_i: float) -> np.ndarray:
    """sigma_1 of Hoek-Brown for intact rock at sigma_3 [Pa]."""
    return s3 + sigma_ci * np.sqrt(np.maximum(m_i * s3 / sigma_ci + 1.0, 0.0))


def mohr_coulomb_angle_deg(phi_deg: float) -> float:
    """The angle of Mohr-Coulomb's failure plane from the sigma_1 axis: 45 - phi / 2 [deg]
    (its normal makes 45 + phi / 2 with sigma_1)."""
    return 45.0 - 0.5 * phi_deg


# --- the fracture -----------------------------------------------------------------------


def dominant_line_angle(points: np.ndarray, weights: np.ndarray, width: float,
                        step_deg: float = 1.0) -> tuple[float, float]:
    """The straight band of ``width`` that holds the most weight of ``points`` (n, 2):
    for every direction theta (step ``step_deg``), the points projected onto the band's
    normal, binned at ``width``; the direction and offset of the heaviest bin win (a Hough
    transform of the break points). Returns (the band's angle from the vertical axis in
    [0, 90] deg, the share of the weight it holds); (NaN, 0) without points."""
    p = np.asarray(points, float).reshape(-1, 2)
    w = np.asarray(weights, float).ravel()
    if len(p) == 0 or not np.isfinite(w).any() or w.sum() <= 0:
        return math.nan, 0.0
    best = (-1.0, math.nan)
    for theta in np.arange(0.0, 180.0, step_deg):
        t = math.radians(theta)
        # the band along (sin t, cos t): theta from the vertical; its normal (cos t, -sin t)
        d = p[:, 0] * math.cos(t) - p[:, 1] * math.sin(t)
        edges = np.arange(d.min(), d.max() + 2 * width, width)
        hist, _ = np.histogram(d, bins=edges, weights=w)
        # the heaviest single bin (a band straddling two bins counts its larger half)
        score = float(hist.max()) if len(hist) else 0.0
        if score > best[0]:
            best = (score, theta)
    score, theta = best
    angle = theta if theta <= 90.0 else 180.0 - theta
    return float(angle), float(score / w.sum())


def fracture_reading(result_nc: Path) -> dict[str, float]:
    """From a run's ``result.nc`` at its last frame: the broken joints' tensile share (of
    their length, by damage type class), and the angle from the loading axis of the band
    two elements wide that holds the most broken length (:func:`dominant_line_angle`)."""
    ds = open_result(result_nc)
    try:
        broken = selected_joints(ds, -1, 1.0)
        x, y = ds["node_x"].values, ds["node_y"].values
        seg = joint_segments(ds, x, y)[broken]
        length = np.hypot(*(seg[:, 1] - seg[:, 0]).T)
        mid = seg.mean(axis=1)
        h = float(ds.attrs.get("element_size_m", ds.attrs.get("element_size", 1e-3)))
        if "joint_damage_type" in ds:
            dt = np.asarray(ds["joint_damage_type"].isel(time=-1).values, float)[broken]
            tensile = float(length[dt >= 0.75].sum() / length.sum()) if length.sum() else math.nan
            shear = float(length[dt <= 0.25].sum() / length.sum()) if length.sum() else math.nan
        else:
            tensile = shear = math.nan
        angle, share = dominant_line_angle(mid, length, 2.0 * h)
        return {"broken_length_m": float(length.sum()), "tensile_share": tensile,
                "shear_share": shear, "fracture_angle_deg": angle, "band_share": share}
    finally:
        ds.close()


# --- the study --------------------------------------------------------------------------


def confined_reading(confined: dict[str, Any], folder: Path | None) -> dict[str, Any]:
    """The run's ``confined`` reading, with the solver's present guards applied to a
    summary written before them (one without ``first_damage_stress_pa``), from the run's
    ``series.csv``: the first damaged joint's deviatoric stress, no crack damage unless
    a joint was damaged before it (the triangles alone cannot dilate), and no crack
    initiation without crack damage, at q <= 0 or before the first damaged joint."""
    c = dict(confined)
    if "first_damage_stress_pa" in c or folder is None or not (folder / "series.csv").is_file():
        return c
    s = read_series(folder)
    need = ("damaged_joints", "broken_tensile", "broken_shear", "broken_mixed",
            "deviatoric_stress_pa", "axial_strain")
    if any(k not in s for k in need):
        return c
    damaged = (s["damaged_joints"] + s["broken_tensile"] + s["broken_shear"]
               + s["broken_mixed"]) > 0
    first = int(np.argmax(damaged)) if damaged.any() else None
    c["first_damage_stress_pa"] = (None if first is None
                                   else float(s["deviatoric_stress_pa"][first]))
    cd_strain = c.get("crack_damage_axial_strain")
    if cd_strain is not None:
        at = np.flatnonzero(s["axial_strain"] == cd_strain)
        if first is None or at.size == 0 or first >= int(at[0]):
            c["crack_damage_stress_pa"] = c["crack_damage_axial_strain"] = None
    ci = c.get("crack_initiation_stress_pa")
    ci_at = np.flatnonzero(s["axial_strain"] == c.get("crack_initiation_axial_strain"))
    if (c.get("crack_damage_stress_pa") is None or (ci is not None and ci <= 0)
            or first is None or ci_at.size == 0 or int(ci_at[0]) < first):
        c["crack_initiation_stress_pa"] = c["crack_initiation_axial_strain"] = None
    return c


def peak_row(coords: dict[str, Any], rec: dict[str, Any], c: dict[str, Any]
             ) -> dict[str, Any]:
    """A confined run's row as every confined study starts it: its pressure and mesh
    (``coords``), its record's status, stop reason, wall time and folder, and from its
    ``confined`` reading ``c`` the deviatoric peak (sigma_1 and q NaN unless done)."""
    s = rec.get("summary") or {}
    done = rec.get("status") == "done"
    return {
        "confining_pa": float(coords["confining_pa"]),
        "realisation": int(coords["realisation"]),
        "status": rec.get("status"),
        "stop_reason": s.get("stop_reason"),
        "sigma1_pa": c.get("axial_stress_at_deviatoric_peak_pa", math.nan) if done else math.nan,
        "q_pa": c.get("peak_deviatoric_stress_pa", math.nan) if done else math.nan,
        "strain_at_peak": c.get("axial_strain_at_deviatoric_peak", math.nan),
        "wall_time_s": rec.get("wall_time_s"),
        "out": rec.get("out"),
    }


def run_rows(records: Sequence[dict[str, Any]], points: Sequence[dict[str, Any]]
             ) -> list[dict[str, Any]]:
    """One row per run: its pressure, mesh and readings (NaN where a run failed)."""
    rows = []
    for coords, rec in zip(points, records):
        s = rec.get("summary") or {}
        done = rec.get("status") == "done"
        c = confined_reading(s.get("confined") or {},
                             Path(rec["out"]) if done and rec.get("out") else None)
        row = peak_row(coords, rec, c)
        row.update({
            "ci_pa": c.get("crack_initiation_stress_pa"),
            "cd_pa": c.get("crack_damage_stress_pa"),
            "first_break_pa": c.get("first_break_stress_pa"),
            "first_damage_pa": c.get("first_damage_stress_pa"),
            "youngs_modulus_pa": s.get("youngs_modulus_pa"),
            "energy_balance_error": s.get("energy_balance_error"),
        })
        for k in ("ci_pa", "cd_pa", "first_break_pa", "first_damage_pa", "youngs_modulus_pa"):
            row[k] = math.nan if row[k] is None else float(row[k])
        if done and rec.get("out") and (Path(rec["out"]) / "result.nc").is_file():
            row.update(fracture_reading(Path(rec["out"]) / "result.nc"))
        rows.append(row)
    return rows


def mean_interval(values: Sequence[float]) -> dict[str, float]:
    """The mean of ``values`` (NaN left out) with its 95 % Student-t interval, the sd and n."""
    iv = interval(values, method="t")
    return {"mean": iv.mean, "low": iv.low, "high": iv.high, "sd": iv.sd, "n": iv.n}


def analyse(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """The envelope: per pressure the peak and the thresholds over the meshes, per mesh the
    fits, and every fitted number over the meshes (mean and 95 % t interval)."""
    pressures = sorted({r["confining_pa"] for r in rows})
    meshes = sorted({r["realisation"] for r in rows})
    by_p = []
    for p in pressures:
        rs = [r for r in rows if r["confining_pa"] == p]
        q = np.array([r["q_pa"] for r in rs], float)

        def frac(key: str) -> list[float]:
            return [r.get(key, math.nan) / r["q_pa"] if r["q_pa"] > 0 else math.nan
                    for r in rs]

        by_p.append({
            "confining_pa": p,
            "sigma1": mean_interval([r["sigma1_pa"] for r in rs]),
            "q": mean_interval(q),
            "ci_over_peak": mean_interval(frac("ci_pa")),
            "cd_over_peak": mean_interval(frac("cd_pa")),
            "first_break_over_peak": mean_interval(frac("first_break_pa")),
            "first_damage_over_peak": mean_interval(frac("first_damage_pa")),
            "tensile_share": mean_interval([r.get("tensile_share", math.nan) for r in rs]),
            "shear_share": mean_interval([r.get("shear_share", math.nan) for r in rs]),
            "fracture_angle_deg": mean_interval([r.get("fracture_angle_deg", math.nan) for r in rs]),
            "strain_at_peak": mean_interval([r["strain_at_peak"] for r in rs]),
            "n_done": int(np.isfinite(q).sum()),
        })
    fits = []
    for m in meshes:
        rs = sorted((r for r in rows if r["realisation"] == m), key=lambda r: r["confining_pa"])
        s3 = [r["confining_pa"] for r in rs]
        s1 = [r["sigma1_pa"] for r in rs]
        fits.append({"realisation": m, **fit_mohr_coulomb(s3, s1), **fit_hoek_brown(s3, s1)})
    fitted = {k: mean_interval([f[k] for f in fits])
              for k in ("sigma_c_pa", "k", "phi_deg", "cohesion_pa", "sigma_ci_pa", "m_i")}
    pooled = {**fit_mohr_coulomb([r["confining_pa"] for r in rows], [r["sigma1_pa"] for r in rows]),
              **fit_hoek_brown([r["confining_pa"] for r in rows], [r["sigma1_pa"] for r in rows])}
    return {"by_pressure": by_p, "fits_per_mesh": fits, "fitted": fitted, "pooled": pooled}


def fmt_interval(iv: dict[str, float], scale: float = 1e-6, digits: int = 1) -> str:
    """``mean [low, high]`` of a :func:`mean_interval` scaled (MPa by default), n/a if none."""
    if not np.isfinite(iv["mean"]):
        return "n/a"
    if not np.isfinite(iv["low"]):
        return f"{iv['mean'] * scale:.{digits}f}"
    return (f"{iv['mean'] * scale:.{digits}f} [{iv['low'] * scale:.{digits}f}, "
            f"{iv['high'] * scale:.{digits}f}]")


def report(a: dict[str, Any], case: dict[str, Any], h: float, wall_s: float,
           run_wall_s: float) -> str:
    """ENVELOPE.md."""
    f = a["fitted"]
    mat = case["material"]
    lines = [
        "# The strength envelope of the intact granite",
        "",
        f"`python -m fdem_analysis envelope` at h = {h * 1e3:g} mm: the UCS specimen "
        "(`cases/ucs.toml`, 60 x 120 mm, plane stress, its material calibrated on the "
        "Brazilian and UCS tests only, nothing fitted here) under the confining pressures "
        "of `cases/sweeps/envelope.toml`, each on the 5 meshes `mesh.seed` = 1..5: a "
        "confined test (the hydrostatic stage, in which the sides follow the axial stress "
        "up to p_c, then the deviatoric stage at 0.1 m/s, stopped at 70 % of the "
        "deviatoric peak). Every number is the mean over the meshes with its 95 % "
        f"Student-t interval. The runs took {run_wall_s / 3600:.1f} core-hours "
        f"({wall_s / 60:.0f} min of this invocation).",
        "",
        "## The peaks",
        "",
        "| p_c = sigma_3 [MPa] | sigma_1 at the peak [MPa] | q = sigma_1 - sigma_3 [MPa] | "
        "axial strain at the peak [%] | crack initiation / q | crack damage / q | "
        "first damage / q | first break / q | tensile share of the broken length | fracture angle from the axis [deg] | runs |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in a["by_pressure"]:
        lines.append(
            f"| {r['confining_pa'] / 1e6:g} | {fmt_interval(r['sigma1'])} | {fmt_interval(r['q'])} | "
            f"{fmt_interval(r['strain_at_peak'], 100, 3)} | {fmt_interval(r['ci_over_peak'], 1, 2)} | "
            f"{fmt_interval(r['cd_over_peak'], 1, 2)} | {fmt_interval(r['first_damage_over_peak'], 1, 2)} | "
            f"{fmt_interval(r['first_break_over_peak'], 1, 2)} | "
            f"{fmt_interval(r['tensile_share'], 1, 2)} | {fmt_interval(r['fracture_angle_deg'], 1, 0)} | "
            f"{r['n_done']} |")
    phi = f["phi_deg"]["mean"]
    ucs = a["by_pressure"][0]["sigma1"]["mean"] if a["by_pressure"] else math.nan
    m_ratio = ucs / 9.2e6 if np.isfinite(ucs) else math.nan
    lit = LITERATURE
    lines += [
        "",
        "## The fitted envelope beside the case's joints and the literature",
        "",
        "| | this envelope (mean over meshes, 95 % interval) | beside it |",
        "|---|---|---|",
        f"| Mohr-Coulomb sigma_c [MPa] | {fmt_interval(f['sigma_c_pa'])} | the UCS test: 209 MPa "
        "measured, 212.1 simulated by the seed |",
        f"| Mohr-Coulomb k = (1 + sin phi) / (1 - sin phi) | {fmt_interval(f['k'], 1, 2)} | "
        f"{(1 + math.sin(math.radians(mat['friction_angle_deg']))) / (1 - math.sin(math.radians(mat['friction_angle_deg']))):.2f} "
        f"for the joints' phi = {mat['friction_angle_deg']:g} deg |",
        f"| Mohr-Coulomb phi [deg] | {fmt_interval(f['phi_deg'], 1, 1)} | the joints' "
        f"{mat['friction_angle_deg']:g} deg (the seed's Table 1) |",
        f"| Mohr-Coulomb c [MPa] | {fmt_interval(f['cohesion_pa'])} | the joints' "
        f"{mat['cohesion'] / 1e6:g} MPa (calibrated on the UCS test) |",
        f"| Hoek-Brown sigma_ci [MPa] | {fmt_interval(f['sigma_ci_pa'])} | the UCS, as above |",
        f"| Hoek-Brown m_i | {fmt_interval(f['m_i'], 1, 1)} | {lit['m_i'][0]:g} +- {lit['m_i'][1]:g}: "
        f"{lit['m_i'][2]}; m = sigma_c / sigma_t = {m_ratio:.1f} of this model's UCS over "
        f"the measured 9.2 MPa ({lit['ratio'][2]}) |",
        f"| the fracture's angle from the axis, Mohr-Coulomb's 45 - phi/2 [deg] | "
        f"{mohr_coulomb_angle_deg(phi):.1f} for the fitted phi | "
        f"{mohr_coulomb_angle_deg(mat['friction_angle_deg']):.1f} for the joints' phi |",
        "",
        f"Pooled over all runs (one fit): sigma_c {a['pooled']['sigma_c_pa'] / 1e6:.1f} MPa, "
        f"phi {a['pooled']['phi_deg']:.1f} deg, c {a['pooled']['cohesion_pa'] / 1e6:.1f} MPa; "
        f"sigma_ci {a['pooled']['sigma_ci_pa'] / 1e6:.1f} MPa, m_i {a['pooled']['m_i']:.1f}.",
        "",
        "Crack initiation (Nicksiar & Martin's lateral strain response method on the "
        "deviatoric stage) and crack damage (the volumetric-strain reversal) over the peak: "
        f"the literature's {lit['ci_unconfined'][0]:g}-{lit['ci_unconfined'][1]:g} "
        f"unconfined and {lit['ci_confined'][0]:g}-{lit['ci_confined'][1]:g} confined "
        f"({lit['ci_confined'][2]}), crack damage {lit['cd'][0]:g}-{lit['cd'][1]:g} "
        f"({lit['cd'][2]}). n/a where the run's volumetric strain has no reversal before "
        "the peak, or its reversal comes before any joint is damaged (the triangles "
        "alone cannot dilate: that reversal is the peak's own drop). First damage / q is "
        "the deviatoric stress at the first softening joint (the onset of "
        "microcracking): near 1 the model cracks only at its peak.",
        "",
        "## Per mesh",
        "",
        "| mesh | sigma_c [MPa] | phi [deg] | c [MPa] | sigma_ci [MPa] | m_i |",
        "|---|---|---|---|---|---|",
    ]
    for m in a["fits_per_mesh"]:
        lines.append(f"| {m['realisation']} | {m['sigma_c_pa'] / 1e6:.1f} | {m['phi_deg']:.1f} | "
                     f"{m['cohesion_pa'] / 1e6:.1f} | {m['sigma_ci_pa'] / 1e6:.1f} | "
                     f"{m['m_i']:.1f} |")
    lines += ["", "Figures: `figures/envelope.png` (the peaks, both fits), "
              "`figures/curves.png` (stress-strain and volumetric strain by confinement, "
              "mesh 1), `figures/patterns.png` (the broken joints at the end, mesh 1).", ""]
    return "\n".join(lines)


def read_series(folder: Path) -> dict[str, np.ndarray]:
    """A run folder's ``series.csv``, column by column."""
    import csv

    with open(folder / "series.csv", newline="", encoding="utf-8") as fh:
        rd = csv.DictReader(fh)
        cols: dict[str, list[float]] = {}
        for row in rd:
            for k, v in row.items():
                cols.setdefault(k, []).append(float(v))
    return {k: np.asarray(v) for k, v in cols.items()}


def figures(a: dict[str, Any], rows: Sequence[dict[str, Any]], out: Path, dpi: int) -> None:
    """envelope.png, curves.png, patterns.png."""
    out.mkdir(parents=True, exist_ok=True)
    fig = Figure(figsize=(6.4, 4.8))
    ax = fig.subplots()
    s3 = np.array([r["confining_pa"] for r in rows]) / 1e6
    s1 = np.array([r["sigma1_pa"] for r in rows]) / 1e6
    ax.plot(s3, s1, "o", ms=3, color="0.6", label="each run")
    bp = a["by_pressure"]
    x = np.array([r["confining_pa"] for r in bp]) / 1e6
    m = np.array([r["sigma1"]["mean"] for r in bp]) / 1e6
    lo = np.array([r["sigma1"]["low"] for r in bp]) / 1e6
    hi = np.array([r["sigma1"]["high"] for r in bp]) / 1e6
    ax.errorbar(x, m, yerr=[m - lo, hi - m], fmt="s", color="k", capsize=3,
                label="mean, 95 % interval")
    xs = np.linspace(0, max(x.max(), 1.0) * 1.05, 100)
    p = a["pooled"]
    if np.isfinite(p["k"]):
        ax.plot(xs, p["sigma_c_pa"] / 1e6 + p["k"] * xs, "-", color="tab:blue",
                label=f"Mohr-Coulomb: phi {p['phi_deg']:.1f} deg, c {p['cohesion_pa'] / 1e6:.1f} MPa")
    if np.isfinite(p["m_i"]):
        ax.plot(xs, hoek_brown(xs * 1e6, p["sigma_ci_pa"], p["m_i"]) / 1e6, "--",
                color="tab:red",
                label=f"Hoek-Brown: sigma_ci {p['sigma_ci_pa'] / 1e6:.0f} MPa, m_i {p['m_i']:.1f}")
        ax.plot(xs, hoek_brown(xs * 1e6, p["sigma_ci_pa"], 32.0) / 1e6, ":", color="tab:red",
                label="Hoek-Brown with granite's m_i = 32")
    ax.set_xlabel("confining pressure sigma_3 [MPa]")
    ax.set_ylabel("axial stress at the peak sigma_1 [MPa]")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    fig.savefig(out / "envelope.png", dpi=dpi)

    first = first_mesh_runs(rows)
    curves_figure(first, out / "curves.png", dpi)
    patterns_figure(first, out / "patterns.png", dpi,
                    lambda r: f"{r['confining_pa'] / 1e6:g} MPa\n"
                              f"{r.get('fracture_angle_deg', math.nan):.0f} deg")


def first_mesh_runs(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """The finished runs of the lowest mesh number, by confining pressure."""
    done = [r for r in rows if r.get("out") and r["status"] == "done"]
    if not done:
        return []
    m = min(r["realisation"] for r in done)
    return sorted((r for r in done if r["realisation"] == m), key=lambda r: r["confining_pa"])


def curves_figure(first: Sequence[dict[str, Any]], path: Path, dpi: int) -> None:
    """The deviatoric stress against the axial, volumetric and lateral strains, one
    line per run (by its confining pressure)."""
    fig = Figure(figsize=(9.6, 4.0))
    ax1, ax2 = fig.subplots(1, 2)
    for r in first:
        s = read_series(Path(r["out"]))
        lab = f"{r['confining_pa'] / 1e6:g} MPa"
        ax1.plot(s["axial_strain"] * 100, s["deviatoric_stress_pa"] / 1e6, label=lab)
        ax2.plot(s["volumetric_strain"] * 100, s["deviatoric_stress_pa"] / 1e6, label=lab)
        ax2.plot(s["lateral_strain"] * 100, s["deviatoric_stress_pa"] / 1e6, ":", lw=0.8,
                 color=ax2.lines[-1].get_color())
    ax1.set_xlabel("axial strain [%]")
    ax1.set_ylabel("deviatoric stress q [MPa]")
    ax2.set_xlabel("volumetric (solid) and lateral (dotted) strain [%]")
    ax1.legend(fontsize=7, title="sigma_3")
    for axx in (ax1, ax2):
        axx.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)


def patterns_figure(first: Sequence[dict[str, Any]], path: Path, dpi: int,
                    title: Any) -> None:
    """The broken joints at each run's end (blue shear, red tension), one panel per run
    titled ``title(run)``."""
    if not first:
        return
    from matplotlib.collections import LineCollection

    fig = Figure(figsize=(1.6 * len(first) + 0.4, 3.6))
    axes = np.atleast_1d(fig.subplots(1, len(first)))
    for axx, r in zip(axes, first):
        ds = open_result(Path(r["out"]) / "result.nc")
        try:
            broken = selected_joints(ds, -1, 1.0)
            seg = joint_segments(ds, ds["node_x"].values, ds["node_y"].values)[broken]
            dt = (np.asarray(ds["joint_damage_type"].isel(time=-1).values, float)[broken]
                  if "joint_damage_type" in ds else np.full(len(seg), 0.5))
            lc = LineCollection(seg, cmap="coolwarm", linewidths=0.8)
            lc.set_array(dt)
            lc.set_clim(0, 1)
            axx.add_collection(lc)
            axx.set_xlim(float(ds["node_x"].min()), float(ds["node_x"].max()))
            axx.set_ylim(float(ds["node_y"].min()), float(ds["node_y"].max()))
            axx.set_aspect("equal")
            axx.set_xticks([])
            axx.set_yticks([])
            axx.set_title(title(r), fontsize=8)
        finally:
            ds.close()
    fig.suptitle(f"broken joints at the end (blue shear, red tension), mesh "
                 f"{first[0]['realisation']}", fontsize=8)
    fig.savefig(path, dpi=dpi)


def run_study_sweep(name: str, args: argparse.Namespace, opts: ClusterOptions
                    ) -> tuple[Any, list[dict[str, Any]], Path]:
    """The sweep ``cases/sweeps/NAME`` of a study command run into ``args.out/runs``
    (resumable: finished runs are not run again) and combined there; returns the sweep,
    its records and the runs' folder."""
    cases: Path = args.cases or repo.CASES
    sweep = load_sweep(cases / "sweeps" / name)
    folder = args.out / "runs"
    with SweepLock(args.out):
        prepare_folder(sweep, folder)
        records = run_sweeps([(sweep, folder)], opts, binary=args.fdem or default_binary(),
                             element_size=args.element_size, priority=run_cost)
        write_sweep_outputs(sweep, records, folder)
    return sweep, records, folder


def publish(out: Path, dst: Path, names: Sequence[str], folder: Path) -> None:
    """The study's files ``names`` and figures from ``out``, and the runs' ``sweep.nc``
    from ``folder``, copied into ``dst`` (a folder to commit)."""
    (dst / "figures").mkdir(parents=True, exist_ok=True)
    for name in names:
        shutil.copy2(out / name, dst / name)
    for p in (out / "figures").iterdir():
        shutil.copy2(p, dst / "figures" / p.name)
    shutil.copy2(folder / "sweep.nc", dst / "sweep.nc")


def main(args: argparse.Namespace, opts: ClusterOptions) -> int:
    """The ``envelope`` command; the exit code."""
    t0 = time.time()
    cases: Path = args.cases or repo.CASES
    out: Path = args.out
    sweep, records, folder = run_study_sweep(SWEEP, args, opts)
    failed = failed_runs(records)
    rows = run_rows(records, sweep.points())
    a = analyse(rows)
    import tomllib

    case = tomllib.loads((cases / "ucs.toml").read_text(encoding="utf-8"))
    h = args.element_size or float(case["mesh"]["element_size"])
    wall = time.time() - t0
    run_wall = sum(r["wall_time_s"] or 0.0 for r in rows)
    figures(a, rows, out / "figures", args.dpi)
    (out / "ENVELOPE.md").write_text(report(a, case, h, wall, run_wall), encoding="utf-8")
    (out / "envelope.json").write_text(
        json.dumps({"element_size_m": h, "wall_time_s": wall, "run_wall_time_s": run_wall,
                    "runs": [{k: v for k, v in r.items() if k != "out"} for r in rows],
                    **a}, indent=2, default=float) + "\n", encoding="utf-8")
    if args.publish is not None:
        publish(out, args.publish, ("ENVELOPE.md", "envelope.json"), folder)
    print(f"envelope: {out / 'ENVELOPE.md'}")
    if failed:
        print_failures(failed)
        return 1
    return 0
