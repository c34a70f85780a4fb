"""``REPORT.md`` of the seed paper's study on N meshes per configuration
(``python -m fdem_analysis paper --realisations N``).

Every configuration (the two calibration tests, every angle of both flaw sweeps) is run on
the meshes ``mesh.seed`` = 1 .. N of one element size. Each number is then the mean over
the meshes with its 95 % confidence interval (:mod:`fdem_analysis.core.ensemble`), and
each of the seed's statements is a verdict of a stated test against a stated margin: **agrees**,
**differs**, or **not resolved at N meshes** with the number of meshes that would resolve
it at the measured scatter. The coalescence statements are tested on every mesh by the
rules of :mod:`.coalescence_study` (:mod:`.ensemble_coalescence`); their
verdict rests on the share of the meshes where the statement holds (a Clopper-Pearson
bound against one half). The data of a group over the meshes is :mod:`.ensemble_data`.

The seed's numbers are those its text quotes (``../shared/design/study.md``).
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Callable, Iterator, Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import xarray as xr
from scipy import stats

from ..core.ensemble import (SHARE_MAJORITY, Interval, Verdict, difference, ensemble_stats,
                             interval, lack_of_fit, overall_difference, trend,
                             verdict_positive, verdict_within)
from ..core.digest import open_run, run_result
from ..plot import plots, sweepplots
from ..sweeps.sweepdata import open_sweep
from .ensemble_coalescence import (analyse_runs, coalescence_figures, coalescence_rows,
                                   coalescence_section)
from .ensemble_data import Ensemble, R, Row, fmt, iv_text
from .seed import (SEED_BD_EXP, SEED_BD_SIM, SEED_DOUBLE_HIGH, SEED_E, SEED_FAIL_STRAIN,
                   SEED_SINGLE_0, SEED_UCS_EXP, SEED_UCS_SIM, TOL_CALIBRATION, TOL_STRAIN,
                   TOL_VALUE, brazilian_strength)
from .skeleton import (FIGURE_IDS, Figures, Groups, assumed, calibration_run, dur,
                       element_size_of, flaw_what, header, how_made, measured, missing_runs,
                       notes_text, provenance, provenance_line, section_what,
                       seed_references, solver_commits_line, study_record, study_time,
                       wall_time, wall_times, write_report_files)
from .study import sweep_runs

#: The margins: the smallest effect that counts for each kind of statement.
#: a rise with alpha counts when the fitted line rises by this share of the sweep's mean
#: peak over 0-90 degrees
MARGIN_RISE = 0.10
#: "double below single" counts when the double flaw is lower by this share of the
#: single flaw's mean peak
MARGIN_BELOW = 0.05
#: "more shear as alpha grows": the shear share rises by this much (a fraction) over 0-90
MARGIN_SHARE_RISE = 0.10
#: the significance of the lack-of-fit test of "about linearly"
ALPHA_LINEAR = 0.05


# --- formatting ---------------------------------------------------------------------------


def _sd_text(iv: Interval, scale: float = 1e-6, digits: int = 1) -> str:
    if not math.isfinite(iv.sd):
        return "n/a"
    rel = f" ({abs(iv.sd / iv.mean) * 100:.0f} %)" if iv.mean else ""
    return f"{fmt(iv.sd, scale, digits)}{rel}"


def _rel(v: float, ref: float) -> str:
    return "n/a" if not math.isfinite(v) else f"{(v - ref) / ref * 100:+.1f} %"


# --- the verdicts of several parts ---------------------------------------------------------


def _combine(verdicts: Sequence[Verdict]) -> tuple[str, int | None]:
    """The verdict of "at each alpha": agrees when every part agrees, differs when one
    differs, else not resolved (with the most meshes any part needs)."""
    vs = [v.verdict for v in verdicts]
    if not vs:
        return "n/a", None
    if all(v == "agrees" for v in vs):
        return "agrees", None
    if any(v == "differs" for v in vs):
        return "differs", None
    need = [v.n_to_resolve for v in verdicts if v.verdict == "not resolved" and v.n_to_resolve]
    return "not resolved", max(need) if need else None


def _vtext(v: Verdict, scale: float = 1e-6, digits: int = 1, unit: str = "MPa") -> str:
    est = f"{fmt(v.estimate, scale, digits)} [{fmt(v.low, scale, digits)}, " \
          f"{fmt(v.high, scale, digits)}] {unit}".rstrip()
    p = f", p = {v.p_value:.2g}" if v.p_value is not None and math.isfinite(v.p_value) else ""
    return f"{est}{p}"


# --- the statements -------------------------------------------------------------------------


def _flat(x: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(alpha of every run, value of every run) from (alpha,) and (alpha, realisation)."""
    return np.repeat(x, v.shape[1]), v.ravel()


def calibration_rows(ucs: Ensemble | None, br: Ensemble | None,
                     calib: dict[str, list[dict[str, Any] | None]]) -> list[Row]:
    rows: list[Row] = []
    if ucs is not None:
        iv = interval(ucs.values("peak_axial_stress"))
        v = verdict_within("UCS", iv, SEED_UCS_EXP, TOL_CALIBRATION * SEED_UCS_EXP)
        rows.append(Row("UCS 212.1 MPa (HOSS), 209 MPa measured", "Fig. 4, text",
                        f"{iv_text(iv)} MPa ({_rel(iv.mean, SEED_UCS_SIM)} of HOSS, "
                        f"{_rel(iv.mean, SEED_UCS_EXP)} of the experiment), N = {iv.n}",
                        f"the interval within {TOL_CALIBRATION:.0%} of the measured 209 MPa "
                        "(the band holds HOSS's 212.1 MPa)", v.verdict, v.n_to_resolve))
        e = [c.get("youngs_modulus_pa") if c else None for c in calib.get("ucs", [])]
        iv = interval([x for x in e if x is not None])
        v = verdict_within("E", iv, SEED_E, TOL_CALIBRATION * SEED_E)
        rows.append(Row("the specimen's modulus is the material's, E = 55 GPa", "Table 1",
                        f"secant modulus (20-50 % of the peak) {iv_text(iv, 1e-9)} GPa",
                        f"the interval within {TOL_CALIBRATION:.0%} of 55 GPa", v.verdict,
                        v.n_to_resolve))
    if br is not None:
        t = [brazilian_strength(c) for c in calib.get("brazilian", [])]
        iv = interval([x for x in t if x is not None])
        v = verdict_within("BD", iv, SEED_BD_EXP, TOL_CALIBRATION * SEED_BD_EXP)
        rows.append(Row("Brazilian 2P/(pi D) 9.9 MPa (HOSS), 9.2 MPa measured",
                        "Fig. 5, text",
                        f"{iv_text(iv, 1e-6, 2)} MPa ({_rel(iv.mean, SEED_BD_SIM)} of HOSS, "
                        f"{_rel(iv.mean, SEED_BD_EXP)} of the experiment), N = {iv.n}",
                        f"the interval within {TOL_CALIBRATION:.0%} of the measured 9.2 MPa",
                        v.verdict, v.n_to_resolve,
                        "the flattened disc's k 2P_c/(pi D) at crack initiation (Wang et al. "
                        "2004), calibrated to 9.2 MPa on the single mesh of seed 0 at "
                        "h = 1 mm (cases/README.md)"))
    return rows


def flaw_rows(single: Ensemble | None, double: Ensemble | None) -> list[Row]:
    """The seed's statements on the flaw sweeps, tested on the ensemble: the rise with
    alpha, the single flaw's own, tensile first, the double flaw's own."""
    return (_trend_rows(single, double) + _single_rows(single)
            + _tensile_first_rows(single, double) + _double_rows(double, single))


def _trend_rows(single: Ensemble | None, double: Ensemble | None) -> list[Row]:
    """The peak rises with alpha (both flaws; the slope over every run), about linearly
    (the single flaw; the lack-of-fit test)."""
    rows: list[Row] = []
    for sd, name in ((single, "single"), (double, "double")):
        if sd is None:
            continue
        a = sd.alpha()
        p = sd.values("peak_axial_stress")
        x, y = _flat(a, p)
        mean_peak = float(np.nanmean(p))
        margin = MARGIN_RISE * mean_peak / 90.0
        v = trend(x, y, f"{name} flaw: the peak rises with alpha", margin)
        fig = "Fig. 14" if name == "single" else "Fig. 22"
        rows.append(Row(
            f"{name} flaw: the peak stress rises with alpha", f"{fig}, text",
            f"slope {fmt(v.estimate, 1e-6, 3)} [{fmt(v.low, 1e-6, 3)}, {fmt(v.high, 1e-6, 3)}] "
            f"MPa/deg over {np.isfinite(y).sum()} runs; {v.test.split(', ', 1)[-1]}, "
            f"one-sided p = {v.p_value:.2g}" if v.p_value is not None else "n/a",
            f"least-squares slope's 95 % t interval above 0; differs when it lies below "
            f"{MARGIN_RISE:.0%} of the mean peak over 90 deg ({fmt(margin, 1e-6, 3)} MPa/deg)",
            v.verdict, v.n_to_resolve))
        if name == "single":
            f, pv, r2 = lack_of_fit(x, y)
            ok = None if not math.isfinite(pv) else pv >= ALPHA_LINEAR
            rows.append(Row(
                "single flaw: about linearly", "abstract",
                f"lack-of-fit F = {f:.2f}, p = {pv:.2g}; R^2 of the angles' means about the "
                f"line {r2:.2f}",
                f"a straight line through every run is not rejected by the lack-of-fit F "
                f"test at {ALPHA_LINEAR:.0%} (the pure error is the meshes' scatter)",
                "n/a" if ok is None else ("agrees" if ok else "differs")))
    return rows


def _single_rows(single: Ensemble | None) -> list[Row]:
    """The single flaw at alpha = 0 (its peak and strain) and more shear with alpha."""
    if single is None:
        return []
    rows: list[Row] = []
    a = single.alpha()
    if np.any(a == 0):
        i0 = int(np.nonzero(a == 0)[0][0])
        iv = interval(single.values("peak_axial_stress")[i0])
        v = verdict_within("", iv, SEED_SINGLE_0, TOL_VALUE * SEED_SINGLE_0)
        rows.append(Row("single flaw at alpha = 0: about 90 MPa", "text (with Fig. 22)",
                        f"{iv_text(iv)} MPa ({_rel(iv.mean, SEED_SINGLE_0)})",
                        f"the interval within {TOL_VALUE:.0%} of 90 MPa", v.verdict,
                        v.n_to_resolve))
        iv = interval(single.values("axial_strain_at_peak")[i0])
        v = verdict_within("", iv, SEED_FAIL_STRAIN, TOL_STRAIN * SEED_FAIL_STRAIN)
        rows.append(Row("single flaw at alpha = 0 fails near 0.2 % axial strain",
                        "text (Fig. 21)", f"peak at {iv_text(iv, 100, 3)} %",
                        f"the interval within {TOL_STRAIN:.0%} of 0.2 %", v.verdict,
                        v.n_to_resolve))
    sh = single.shares("end")["shear"]
    x, y = _flat(a, sh)
    v = trend(x, y, "", MARGIN_SHARE_RISE / 90.0)
    rows.append(Row(
        "single flaw: more shear fracturing as alpha grows",
        "text (Figs. 7-12), discussion",
        f"shear share of the broken joints at the end: slope "
        f"{fmt(v.estimate * 90, 100, 1)} [{fmt(v.low * 90, 100, 1)}, "
        f"{fmt(v.high * 90, 100, 1)}] points per 90 deg; "
        + ", ".join(f"{x_:g}: {fmt(m, 100, 0)} %" for x_, m in
                    zip(a, np.nanmean(sh, axis=1))),
        f"the slope's 95 % interval above 0; differs below {MARGIN_SHARE_RISE * 100:.0f} "
        "points over 90 deg", v.verdict, v.n_to_resolve))
    return rows


def _tensile_first_rows(single: Ensemble | None, double: Ensemble | None) -> list[Row]:
    """Tensile cracks first, shear later: each mesh's two differences, paired."""
    rows: list[Row] = []
    for sd, name in ((single, "single"), (double, "double")):
        if sd is None:
            continue
        a = sd.alpha()
        f, e = sd.shares("first_breaks"), sd.shares("end")
        sel = a < 60 if name == "single" else np.ones(len(a), bool)
        where = "alpha < 60" if name == "single" else "every alpha"
        if not sel.any():
            continue
        early = [_paired(f["tensile"][i] - f["shear"][i]) for i in np.nonzero(sel)[0]]
        later = [_paired(e["shear"][i] - f["shear"][i]) for i in np.nonzero(sel)[0]]
        verdict, need = _combine(early + later)
        rows.append(Row(
            f"{name} flaw: tensile cracks first, shear later ({where})",
            "discussion, Figs. 6 and 15",
            "tensile - shear share of the first breaks; shear share at the end - of the "
            "first breaks [points]: " + "; ".join(
                f"{a[i]:g}: {fmt(u.estimate, 100, 0)} [{fmt(u.low, 100, 0)}, "
                f"{fmt(u.high, 100, 0)}] / {fmt(w.estimate, 100, 0)} [{fmt(w.low, 100, 0)}, "
                f"{fmt(w.high, 100, 0)}]" for i, u, w in zip(np.nonzero(sel)[0], early, later)),
            f"each mesh's two differences (paired); both t intervals above 0 at {where}",
            verdict, need))
    return rows


def _double_rows(double: Ensemble | None, single: Ensemble | None) -> list[Row]:
    """The double flaw: about 90 MPa at 60-90, failure near 0.2 % strain, below the
    single flaw at each alpha and over the angles."""
    if double is None:
        return []
    rows: list[Row] = []
    a = double.alpha()
    p = double.values("peak_axial_stress")
    hi = (a >= 60) & (a <= 90)
    if hi.any():
        parts = [verdict_within("", interval(p[i]), SEED_DOUBLE_HIGH,
                                TOL_VALUE * SEED_DOUBLE_HIGH) for i in np.nonzero(hi)[0]]
        pooled = interval(p[hi])
        pv = verdict_within("", pooled, SEED_DOUBLE_HIGH, TOL_VALUE * SEED_DOUBLE_HIGH)
        verdict, need = _combine(parts)
        rows.append(Row(
            "double flaw: about 90 MPa at alpha = 60-90", "Fig. 22, text",
            ", ".join(f"{x:g}: {iv_text(interval(p[i]))}" for x, i in
                      zip(a[hi], np.nonzero(hi)[0])) + f" MPa; the 60-90 runs pooled: "
            f"{iv_text(pooled)} ({pv.verdict})",
            f"each angle's interval within {TOL_VALUE:.0%} of 90 MPa", verdict, need))
    e = double.values("axial_strain_at_peak")
    parts = [verdict_within("", interval(e[i]), SEED_FAIL_STRAIN,
                            TOL_STRAIN * SEED_FAIL_STRAIN) for i in range(len(a))]
    verdict, need = _combine(parts)
    rows.append(Row(
        "double flaw: catastrophic failure near 0.2 % axial strain at every alpha",
        "Fig. 21, text", "peak strain [%]: " + ", ".join(
            f"{x:g}: {iv_text(interval(e[i]), 100, 3)}" for i, x in enumerate(a)),
        f"each angle's interval within {TOL_STRAIN:.0%} of 0.2 %", verdict, need))
    if single is not None:
        sa, sp = single.alpha(), single.values("peak_axial_stress")
        common = [x for x in a if np.any(sa == x)]
        parts, cells = [], []
        for x in common:
            s_vals = sp[int(np.nonzero(sa == x)[0][0])]
            d_vals = p[int(np.nonzero(a == x)[0][0])]
            v = difference(d_vals, s_vals, "", MARGIN_BELOW * float(np.nanmean(s_vals)))
            parts.append(v)
            cells.append(f"{x:g}: {fmt(v.estimate)} [{fmt(v.low)}, {fmt(v.high)}]")
        overall = overall_difference(
            [p[int(np.nonzero(a == x)[0][0])] for x in common],
            [sp[int(np.nonzero(sa == x)[0][0])] for x in common],
            MARGIN_BELOW * float(np.nanmean(sp)))
        verdict, need = _combine(parts)
        rows.append(Row(
            "double flaw below single flaw at each alpha", "Fig. 22, text",
            "single - double [MPa]: " + "; ".join(cells),
            f"Welch's 95 % interval of single - double above 0 at every alpha; differs "
            f"where it lies below {MARGIN_BELOW:.0%} of the single flaw's mean",
            verdict, need))
        rows.append(Row(
            "double flaw below single flaw, over the angles", "Fig. 22, text",
            f"mean over {len(common)} angles of single - double: {_vtext(overall)}",
            f"the 95 % interval of the mean difference above 0 (Welch-Satterthwaite "
            f"degrees of freedom); differs below {MARGIN_BELOW:.0%} of the single "
            "flaw's mean", overall.verdict, overall.n_to_resolve))
    return rows


def _paired(d: np.ndarray) -> Verdict:
    """A per-mesh difference claimed positive: its t interval, margin 0."""
    iv = interval(d, method="t")
    return verdict_positive("", iv.mean, iv.low, iv.high, iv.n, 0.0, "paired t")


# --- the calibration's uncertainty ----------------------------------------------------------


def calibration_fit(material: dict[str, Any], ucs: Interval | None, bd: Interval | None
                    ) -> list[dict[str, Any]]:
    """The material values the ensemble's means would fit, with the intervals their
    means' intervals give: the Brazilian strength scales as f_t (G_I following f_t^2, so
    that the cohesive zone stays) and the UCS as c (the joints' Mohr-Coulomb strength
    governs it): cases/README.md's measured sensitivities of the calibration."""
    out = []
    ft, gi, c = (float(material["tensile_strength"]), float(material["fracture_energy_i"]),
                 float(material["cohesion"]))
    def scaled(target: float, iv: Interval | None) -> tuple[float, float, float] | None:
        """target / mean, and its interval from the mean's (None without a mean)."""
        if iv is None or not iv.n or not math.isfinite(iv.mean):
            return None
        if not math.isfinite(iv.low):
            return target / iv.mean, math.nan, math.nan
        return target / iv.mean, target / iv.high, target / iv.low

    b = scaled(SEED_BD_EXP, bd)
    if b is not None:
        k, lo, hi = b
        out.append({"name": "f_t", "unit": "MPa", "scale": 1e-6, "case": ft, "fit": ft * k,
                    "low": ft * lo, "high": ft * hi, "from": "Brazilian"})
        out.append({"name": "G_I", "unit": "J/m2", "scale": 1.0, "case": gi,
                    "fit": gi * k ** 2, "low": gi * lo ** 2, "high": gi * hi ** 2,
                    "from": "Brazilian (G_I ~ f_t^2)"})
    u = scaled(SEED_UCS_EXP, ucs)
    if u is not None:
        k, lo, hi = u
        out.append({"name": "c", "unit": "MPa", "scale": 1e-6, "case": c, "fit": c * k,
                    "low": c * lo, "high": c * hi, "from": "UCS"})
    return out


# --- the report -----------------------------------------------------------------------------


def _calib_runs(ens: Ensemble | None) -> list[dict[str, Any] | None]:
    if ens is None:
        return []
    return [calibration_run(ens.run_dir(None, int(r))) for r in ens.ds[R].values]


def _peak_table(ens: Ensemble, seed: dict[float, float]) -> list[str]:
    a = ens.alpha()
    n = ens.n_meshes
    p, e = ens.values("peak_axial_stress"), ens.values("axial_strain_at_peak")
    fb = ens.values("first_break_stress")
    mod = ens.values("youngs_modulus")
    sh = {st: ens.shares(st)["tensile"] for st in ("first_breaks", "end")}
    rows = ["| alpha [deg] | runs done | peak [MPa], mean [95 % interval] | sd between "
            "meshes [MPa] (% of the mean) | seed (text) [MPa] | strain at peak [%] | first break [MPa] | secant "
            "modulus [GPa] | tensile share: first breaks / end [%] |",
            "|---|---|---|---|---|---|---|---|---|"]
    for i, x in enumerate(a):
        ivp = interval(p[i])
        ref = seed.get(float(x))
        rows.append(
            f"| {x:g} | {int(np.isfinite(p[i]).sum())}/{n} | {iv_text(ivp)} | "
            f"{_sd_text(ivp)} | {'' if ref is None else f'{ref / 1e6:.0f} ({_rel(ivp.mean, ref)})'}"
            f" | {iv_text(interval(e[i]), 100, 3)} | {iv_text(interval(fb[i]))} | "
            f"{iv_text(interval(mod[i]), 1e-9, 1)} | "
            f"{iv_text(interval(sh['first_breaks'][i]), 100, 0)} / "
            f"{iv_text(interval(sh['end'][i]), 100, 0)} |")
    return rows


def _resolution_table(study: dict[str, Ensemble]) -> list[str]:
    """What N meshes resolve: per sweep the peak's scatter, the interval's half width and
    the smallest difference between two configurations a Welch test resolves at 95 %."""
    rows = ["| sweep | meshes per angle | sd of the peak between meshes: median over the "
            "angles (range) | 95 % half width of a mean (median) | smallest resolved "
            "difference of two angles (median) | meshes for a half width of 5 % |",
            "|---|---|---|---|---|---|"]
    for key, ens in study.items():
        p = ens.values("peak_axial_stress")
        ivs = [interval(v) for v in p]
        sds = np.array([i.sd / i.mean for i in ivs if i.n > 1])
        hws = np.array([i.half_width / i.mean for i in ivs if i.n > 1])
        n = ens.n_meshes
        q = float(stats.t.ppf(0.975, 2 * n - 2))
        mdd = q * sds * math.sqrt(2.0 / n)
        # N with t(N-1) sd / sqrt(N) <= 5 % of the mean
        sd_med = float(np.median(sds)) if len(sds) else math.nan
        need = next((m for m in range(2, 2001)
                     if stats.t.ppf(0.975, m - 1) * sd_med / math.sqrt(m) <= 0.05), None) \
            if math.isfinite(sd_med) else None
        if not len(sds):  # no angle with two finished meshes (part of a study)
            rows.append(f"| {key.replace('_', ' ')} | {n} | n/a | n/a | n/a | n/a |")
            continue
        rows.append(f"| {key.replace('_', ' ')} | {n} | {np.median(sds) * 100:.1f} % "
                    f"({sds.min() * 100:.1f}-{sds.max() * 100:.1f} %) | "
                    f"{np.median(hws) * 100:.1f} % | {np.median(mdd) * 100:.1f} % | "
                    f"{need if need else 'n/a'} |")
    return rows


def steps_table(study: dict[str, Ensemble]) -> list[str]:
    """How finely the ensemble resolves each sweep's curve: the step of the mean peak from
    each angle to the next with Welch's 95 % interval, resolved when it excludes 0."""
    rows = ["| sweep | step | change of the mean peak [MPa] [95 % interval] | resolved |",
            "|---|---|---|---|"]
    for key, ens in study.items():
        a, p = ens.alpha(), ens.values("peak_axial_stress")
        for i in range(len(a) - 1):
            v = difference(p[i], p[i + 1], "", 0.0)
            res = ("a rise" if v.low > 0 else "a fall" if v.high < 0 else "no")
            rows.append(f"| {key.replace('_', ' ')} | {a[i]:g} -> {a[i + 1]:g} deg | "
                        f"{fmt(v.estimate)} [{fmt(v.low)}, {fmt(v.high)}] | {res} |")
    return rows


def _need_text(n: int | None) -> str:
    if not n:
        return "not at this estimate (it sits on the threshold)"
    return f"about {n}" if n <= 100 else "more than 100 (the estimate is near the threshold)"


def _timing_rows(groups: dict[str, Ensemble]) -> tuple[list[str], float, int]:
    rows = ["| configuration | runs | triangles (range) | steps, mean | wall time: sum "
            "(per run, range) | M triangle-steps/s, mean |", "|---|---|---|---|---|---|"]
    total, count = 0.0, 0
    for key, ens in groups.items():
        alphas = list(ens.alpha()) if "alpha_deg" in ens.ds.dims else [None]
        for a in alphas:
            sel = {} if a is None else {"alpha_deg": a}
            w = ens.values("wall_time", **sel)
            tri = ens.values("triangles", **sel)
            steps = ens.values("steps", **sel)
            rate = ens.values("triangle_steps_per_second", **sel)
            ok = np.isfinite(w)
            if not ok.any():
                continue
            total += float(w[ok].sum())
            count += int(ok.sum())
            name = key if a is None else f"{key}/alpha_deg={a:g}"
            rows.append(f"| {name} | {int(ok.sum())} | {np.nanmin(tri):.0f}-{np.nanmax(tri):.0f}"
                        f" | {np.nanmean(steps):.0f} | {dur(float(w[ok].sum()))} "
                        f"({dur(float(w[ok].min()))}-{dur(float(w[ok].max()))}) | "
                        f"{np.nanmean(rate) / 1e6:.2f} |")
    rows.append(f"| **all runs** | **{count}** | | | **{dur(total)}** | |")
    return rows, total, count


def _verdict_table(rows: Sequence[Row]) -> list[str]:
    L = ["| statement (seed) | where | ours: mean [95 % interval] | test and rule | verdict "
         "| meshes that would resolve it |", "|---|---|---|---|---|---|"]
    for r in rows:
        why = f" *{r.why}.*" if r.why else ""
        need = "" if r.verdict != "not resolved" else _need_text(r.n_to_resolve)
        L.append(f"| {r.statement} | {r.source} | {r.measured} | {r.rule} | **{r.verdict}**"
                 f"{why} | {need} |")
    return L


def _band_ds(ens: Ensemble, label: str) -> xr.Dataset:
    """A calibration test's sweep as a one-configuration ensemble for the band figure."""
    return ens.ds.expand_dims(test=[label])


def _both(single: Ensemble | None, double: Ensemble | None) -> xr.Dataset | None:
    """The two flaw sweeps' peaks in one dataset (dims alpha_deg, realisation, specimen)
    for Figs. 14/22 over the meshes."""
    parts, names = [], []
    for ens, name in ((single, "single flaw"), (double, "double flaw")):
        if ens is None:
            continue
        ds = ens.ds[["peak_axial_stress"]].where(ens.ds["status"] == "done")
        parts.append(ds)
        names.append(name)
    if not parts:
        return None
    both = xr.concat(parts, dim=pd.Index(names, name="specimen"), join="outer")
    return both.transpose("alpha_deg", R, "specimen")


def _read(groups: Groups) -> dict[str, Ensemble]:
    """The groups whose ``sweep.nc`` is there, as ensembles."""
    return {key: Ensemble(key, sweep, folder, open_sweep(folder / "sweep.nc"))
            for key, (sweep, folder, _records) in groups.items()
            if (folder / "sweep.nc").is_file()}


def _calibration_figures(ucs: Ensemble | None, br: Ensemble | None, figs: Figures) -> None:
    """The calibration tests' bands over the meshes and mesh 1's pattern (Figs. 4, 5)."""
    for key, e, fig_id, label in (("ucs", ucs, "fig04", "UCS"),
                                  ("brazilian", br, "fig05", "Brazilian")):
        if e is None:
            continue
        figs.save(f"{fig_id}_{key}_stress_strain_ensemble.png", sweepplots.stress_strain_band(
            _band_ds(e, label), title=f"{label}: stress-strain over {e.n_meshes} meshes, "
            "mean and 95 % interval to the first peak; faint: each mesh"))
        path = run_result(e.run_dir(None, int(e.ds[R].values[0])))
        if path.is_file():
            with open_run(path) as ds:
                figs.save(f"{fig_id}_{key}_fracture.png", plots.fracture_pattern(
                    ds, sweepplots.after_peak_frame(ds), threshold=1.0))


def _flaw_figures(study: dict[str, Ensemble], ucs: Ensemble | None, n_meshes: int,
                  figs: Figures) -> None:
    """Each flaw sweep's bands, mesh 1's patterns and progression, the damage shares, and
    the peaks of both against alpha (Figs. 6-22)."""
    for key, e in study.items():
        _, prog, grid, curves = FIGURE_IDS.get(key, ("", "prog", "grid", "curves"))
        what = flaw_what(key)
        figs.save(f"{curves}_{key}_stress_strain_ensemble.png", sweepplots.stress_strain_band(
            e.ds, title=f"Axial stress against strain over {e.n_meshes} meshes, {what}\n"
            "mean and 95 % interval to the first peak; faint: each mesh, * its peak"))
        first = e.ds.isel({R: 0})
        figs.save(f"{grid}_{key}_fracture_patterns.png", sweepplots.fracture_grid(
            sweep_runs(first, e.folder),
            title=f"{what}, mesh {int(e.ds[R].values[0])} of {e.n_meshes}: broken joints "
                  "shortly after the peak (blue shear, orange tensile)"))
        a = e.alpha()
        a_prog = 45.0 if np.any(a == 45) else float(a[len(a) // 2])
        path = run_result(e.run_dir(a_prog, int(e.ds[R].values[0])))
        if path.is_file():
            with open_run(path) as ds:
                figs.save(f"{prog}_{key}_progression.png", plots.damage_progression(ds),
                          dpi_max=70)
        figs.save(f"shares_{key}_ensemble.png", sweepplots.damage_shares_ensemble(
            e.ds, title=f"Damage type of the broken joints, {what}, over {e.n_meshes} "
                        "meshes: mean, 95 % interval (band), each mesh (dots)"))
    both = _both(study.get("single_flaw"), study.get("double_flaw"))
    if both is not None:
        refs = seed_references()
        if ucs is not None:
            refs.append(sweepplots.Reference(
                "ours: intact UCS, mean", [float(np.nanmean(ucs.values("peak_axial_stress")))],
                style="--"))
        figs.save("fig14_22_peak_vs_alpha_ensemble.png", sweepplots.peak_ensemble(
            both, references=refs, title=f"Peak axial stress against flaw angle over "
            f"{n_meshes} meshes (seed Figs. 14 and 22)"))


def _how_made(h: float | None, n_meshes: int, prov: dict[str, Any], timing: dict[str, Any],
              runs_total: float, runs_count: int, groups_run: Sequence[str] | None,
              threads_per_run: int, workers: int | None, commits: str = "") -> list[str]:
    """The command, the provenance, the cluster, the wall time, the groups run and the
    element size."""
    hmm = f"{h * 1e3:g} mm" if h else "the cases' own element size"
    only = f" --groups {','.join(groups_run)}" if groups_run is not None else ""
    return how_made([
        f"- Command: `scripts/paper.sh {h if h else ''} --realisations {n_meshes}{only}` "
        f"(`python -m fdem_analysis paper --element-size {h if h else ''} "
        f"--realisations {n_meshes}{only}`).",
        provenance_line(prov),
        *([commits] if commits else []),
        f"- {runs_count} runs on a dask.distributed LocalCluster"
        f"{f' of {workers} workers' if workers else ''}, one `fdem run` per worker, "
        f"{threads_per_run} thread(s) each; resumable (finished runs are kept, half-done "
        "ones resume from their checkpoints).",
        f"- Wall time of the study: {wall_time(timing)}; the "
        f"runs' own wall times add up to {dur(runs_total)} (the last section).",
        *([f"- **Only these groups of the study were run:** {', '.join(groups_run)}. "
           "The others' sections and verdicts are left out, not passed."]
          if groups_run is not None else []),
        f"- Element size {hmm} (the seed: 1.0 mm)."
        + ("" if h and math.isclose(h, 1e-3, rel_tol=1e-6) else
           " The material was calibrated at 1 mm (`cases/README.md`); at another element "
           "size the strengths move (`docs/convergence/`), so this ensemble's calibration "
           "section measures how far.")])


def _method() -> list[str]:
    """How the numbers and the verdicts are made: the intervals, the verdict rules, the
    margins and the tests."""
    return ["## How the numbers and verdicts are made", "",
            "- **Interval**: the 95 % confidence interval of the mean over the meshes, "
            "Student's t with N - 1 degrees of freedom, or a percentile bootstrap (marked "
            "so) where at least 8 values, the pooled runs of several angles, are skewed "
            "beyond |1|. A failed run is left out and its configuration's N says so.",
            "- **Verdicts**: *agrees* when the interval of the quantity a statement is about "
            "lies on the statement's side (a rise, a difference above 0, a value inside the "
            "tolerance band); *differs* when it lies wholly beyond the margin that counts (an "
            "effect smaller than the margin, a value outside the band); *not resolved at N "
            "meshes* when it overlaps both, with the meshes per configuration that would "
            "resolve it at the measured scatter (the half width falls as 1/sqrt(N)).",
            f"- **Margins**: a rise with alpha counts when the fitted line rises by "
            f"{MARGIN_RISE:.0%} of the sweep's mean peak over 90 degrees; the double flaw "
            f"below the single when by {MARGIN_BELOW:.0%} of the single's mean; more shear "
            f"when the shear share rises by {MARGIN_SHARE_RISE * 100:.0f} points over 90 "
            f"degrees; a quoted value within {TOL_VALUE:.0%}, a strain within "
            f"{TOL_STRAIN:.0%}, a calibration value within {TOL_CALIBRATION:.0%} of the "
            "experiment.",
            "- **Tests**: a trend is the least-squares slope over every run with its t "
            "interval (n - 2 degrees of freedom), with Spearman's rho and its one-sided "
            "p-value beside it; \"about linearly\" is the lack-of-fit F test of that line "
            f"at {ALPHA_LINEAR:.0%} (the meshes' scatter is the pure error); \"A below B\" is "
            "Welch's interval of the difference of the means; shares of one run are compared "
            "pairwise (the paired t interval of each mesh's difference).",
            f"- **Coalescence**: each statement is tested on every mesh by the single-mesh "
            f"report's rule; it holds on the ensemble when the one-sided 95 % Clopper-Pearson "
            f"lower bound of the share of meshes where it holds is above {SHARE_MAJORITY:.0%} "
            f"(at N = 5: 5 of 5), and differs when the upper bound is below it (0 of 5).", ""]


def _calibration_section(number: Iterator[int], n_meshes: int, ucs: Ensemble | None,
                         br: Ensemble | None, calib: dict[str, list[dict[str, Any] | None]],
                         groups: Groups, figs: Figures
                         ) -> tuple[list[str], list[dict[str, Any]]]:
    """The calibration over the meshes beside the seed's and the experiment's numbers,
    and the calibration's uncertainty; returns the lines and the fitted values."""
    L = [f"## {next(number)}. Calibration (seed Figs. 4 and 5) over {n_meshes} meshes", "",
         "| quantity | seed (HOSS) | experiment (Lee & Jeon) | ours: mean [95 % interval] | "
         "sd between meshes | ours vs HOSS | ours vs experiment |",
         "|---|---|---|---|---|---|---|"]
    iv_ucs = iv_bd = None
    if ucs is not None:
        iv_ucs = interval(ucs.values("peak_axial_stress"))
        L.append(f"| UCS [MPa] | 212.1 | 209 | {iv_text(iv_ucs)} | {_sd_text(iv_ucs)} | "
                 f"{_rel(iv_ucs.mean, SEED_UCS_SIM)} | {_rel(iv_ucs.mean, SEED_UCS_EXP)} |")
        iv = interval([c["youngs_modulus_pa"] for c in calib["ucs"]
                       if c and c.get("youngs_modulus_pa") is not None])
        L.append(f"| modulus [GPa] (secant, 20-50 % of the peak) | n/a | 55 (Table 1 E) | "
                 f"{iv_text(iv, 1e-9)} | {_sd_text(iv, 1e-9, 2)} | | {_rel(iv.mean, SEED_E)} |")
        iv = interval(ucs.values("axial_strain_at_peak"))
        L.append(f"| UCS strain at peak [%] | figure only | | {iv_text(iv, 100, 3)} | "
                 f"{_sd_text(iv, 100, 3)} | | |")
    if br is not None:
        iv_bd = interval([brazilian_strength(c) for c in calib["brazilian"]
                          if c and brazilian_strength(c) is not None])
        L.append(f"| Brazilian k 2P_c/(pi D) [MPa] | 9.9 | 9.2 | {iv_text(iv_bd, 1e-6, 2)} | "
                 f"{_sd_text(iv_bd, 1e-6, 2)} | {_rel(iv_bd.mean, SEED_BD_SIM)} | "
                 f"{_rel(iv_bd.mean, SEED_BD_EXP)} |")
    L.append("")
    material = tomllib.loads(next(iter(groups.values()))[0].base_text)["material"]
    fit = calibration_fit(material, iv_ucs, iv_bd)
    L += _fit_table(fit)
    L += figs.links((("fig04_ucs_stress_strain_ensemble.png", "Fig. 4a: UCS over the meshes"),
                     ("fig04_ucs_fracture.png", "Fig. 4b: UCS broken joints, mesh 1"),
                     ("fig05_brazilian_stress_strain_ensemble.png",
                      "Fig. 5a: Brazilian disc over the meshes"),
                     ("fig05_brazilian_fracture.png",
                      "Fig. 5b: Brazilian broken joints, mesh 1")))
    return L + [""], fit


def _fit_table(fit: list[dict[str, Any]]) -> list[str]:
    """The calibration's uncertainty: the values the ensemble's means would fit."""
    if not fit:
        return []
    L = ["**The calibration's uncertainty.** The case's f_t, G_I and c were fitted on "
         "one mesh (seed 0) at h = 1 mm (`cases/README.md`). Fitted to this ensemble's "
         "means instead, with the calibration's measured sensitivities (the Brazilian "
         "strength scales as f_t with G_I following f_t^2; the UCS peak as c, the "
         "joints' Mohr-Coulomb strength), they would be, with the intervals the means' "
         "intervals give:", "",
         "| parameter | the case's | fitted to the ensemble's mean [95 % interval] | "
         "from | the case's inside the interval |", "|---|---|---|---|---|"]
    for f_ in fit:
        s = f_["scale"]
        inside = (f_["low"] <= f_["case"] <= f_["high"]) if math.isfinite(f_["low"]) \
            else None
        L.append(f"| {f_['name']} [{f_['unit']}] | {f_['case'] * s:.4g} | "
                 f"{f_['fit'] * s:.4g} [{f_['low'] * s:.4g}, {f_['high'] * s:.4g}] | "
                 f"{f_['from']} | {'n/a' if inside is None else ('yes' if inside else 'no')} |")
    return L + [""]


#: The seed's quoted peaks [Pa] of each flaw sweep, by alpha.
SEED_PEAKS = {"single_flaw": {0.0: SEED_SINGLE_0},
              "double_flaw": {60.0: SEED_DOUBLE_HIGH, 75.0: SEED_DOUBLE_HIGH,
                              90.0: SEED_DOUBLE_HIGH}}


def _flaw_sections(number: Iterator[int], study: dict[str, Ensemble], figs: Figures
                   ) -> list[str]:
    """Each flaw sweep's peaks over the meshes with its figures."""
    L: list[str] = []
    for key in ("single_flaw", "double_flaw"):
        e = study.get(key)
        if e is None:
            continue
        fig_ids = FIGURE_IDS[key]
        L += [f"## {next(number)}. {section_what(key)} (seed {fig_ids[0]}) over "
              f"{e.n_meshes} meshes", ""]
        L += _peak_table(e, SEED_PEAKS.get(key, {})) + [""]
        L += ["'First breaks' = the first 20 break events of a run; tensile = damage type "
              ">= 0.75. The seed quotes values only at the angles in its column.", ""]
        L += figs.links(((f"{fig_ids[3]}_{key}_stress_strain_ensemble.png",
                          f"{fig_ids[3]}: stress-strain over the meshes"),
                         ("fig14_22_peak_vs_alpha_ensemble.png",
                          "Figs. 14/22: peak against alpha over the meshes"),
                         (f"shares_{key}_ensemble.png", "damage-type shares over the meshes"),
                         (f"{fig_ids[2]}_{key}_fracture_patterns.png",
                          f"{fig_ids[2]}: patterns, mesh 1"),
                         (f"{fig_ids[1]}_{key}_progression.png",
                          f"{fig_ids[1]}: progression at 45 deg, mesh 1")), spaced=True)
    return L


def _verdicts_section(number: Iterator[int], rows: Sequence[Row], n_meshes: int) -> list[str]:
    """Every statement tested on the ensemble, and how many agree, differ or are not
    resolved."""
    L = [f"## {next(number)}. The seed's statements, tested on the ensemble", ""]
    L += _verdict_table(rows) + [""]
    counts = {v: sum(1 for r in rows if r.verdict == v)
              for v in ("agrees", "differs", "not resolved")}
    return L + [f"{counts['agrees']} agree, {counts['differs']} differ and "
                f"{counts['not resolved']} are not resolved at {n_meshes} meshes.", ""]


def _resolution_section(number: Iterator[int], study: dict[str, Ensemble],
                        rows: Sequence[Row]) -> list[str]:
    """What the study resolves at this N, the meshes that would resolve the rest, and the
    statements that differ."""
    L: list[str] = []
    if study:
        L += [f"## {next(number)}. What the study resolves at this N", ""]
        L += _resolution_table(study) + [""]
        L += ["The steps between neighbouring angles (not statements of the seed's: how "
              "finely the ensemble resolves the curves of Figs. 14 and 22):", ""]
        L += steps_table(study) + [""]
    unres = [r for r in rows if r.verdict == "not resolved"]
    if unres:
        L += ["Not resolved, with the meshes per configuration that would resolve each at "
              "the measured scatter:", ""]
        for r in unres:
            L.append(f"- {r.statement}: {_need_text(r.n_to_resolve)}")
        L.append("")
    differ = [r for r in rows if r.verdict == "differs"]
    if differ:
        L += ["Differs, beyond the scatter of the meshes:", ""]
        for r in differ:
            L.append(f"- **{r.statement}**: {r.measured}." + (f" {r.why}." if r.why else ""))
        L.append("")
    return L


def _stats_files(ens: dict[str, Ensemble], out: Path) -> list[Path]:
    """``<key>_ensemble.nc``: each group's statistics over the meshes (failed runs left
    out)."""
    files = []
    for key, e in ens.items():
        st = ensemble_stats(e.ds.where(e.ds["status"] == "done"), dim=R)
        path = out / f"{key}_ensemble.nc"
        st.to_netcdf(path)
        files.append(path)
    return files


def write_ensemble_report(
    out: Path,
    groups: Groups,
    timing: dict[str, Any] | Callable[[], dict[str, Any]],
    dpi: int = 110,
    notes: Path | None = None,
    publish: Path | None = None,
    element_size: float | None = None,
    threads_per_run: int = 1,
    started: float | None = None,
    workers: int | None = None,
    groups_run: Sequence[str] | None = None,
) -> Path:
    """Draw the figures and write ``out/REPORT.md`` and ``out/study.json`` of a study on
    several meshes per configuration; with ``publish``, copy them there with the sweeps'
    ``sweep.nc`` and tables. ``groups_run`` names the groups when only some of the study's
    were run (``paper --groups``): the report says so and is titled after them."""
    figs = Figures(out / "figures", dpi, announce=True)
    ens = _read(groups)
    study = {k: e for k, e in ens.items() if "alpha_deg" in e.ds.dims}
    ucs, br = ens.get("ucs"), ens.get("brazilian")
    calib = {"ucs": _calib_runs(ucs), "brazilian": _calib_runs(br)}
    n_meshes = max((e.n_meshes for e in ens.values()), default=0)
    # without --element-size, that of the last calibration test's first run (the Brazilian
    # disc's where it ran, as before the skeleton; the single-mesh report takes the UCS's)
    h = element_size_of(element_size, [next((c for c in runs if c is not None), None)
                                       for runs in reversed(list(calib.values()))])
    _calibration_figures(ucs, br, figs)
    _flaw_figures(study, ucs, n_meshes, figs)
    # coalescence on every mesh
    co = {key: analyse_runs(e) for key, e in study.items()}
    if co:
        coalescence_figures(study, co, figs)
    rows = (calibration_rows(ucs, br, calib)
            + flaw_rows(study.get("single_flaw"), study.get("double_flaw"))
            + (coalescence_rows(co) if co else []))
    timing = measured(timing)
    prov = provenance()
    hmm = f"{h * 1e3:g} mm" if h else "the cases' own element size"
    what_run = ("study" if groups_run is None else
                "calibration (Figs. 4-5)" if not study else "study, in part,")
    L = header(
        f"The seed paper's {what_run} with fdem on {n_meshes} meshes per configuration, "
        f"h = {hmm}",
        "Euser et al., *Simulation of fracture coalescence in granite via the combined "
        "finite-discrete element method* (LANL's HOSS), reproduced with fdem on "
        f"{n_meshes} meshes of the same element size per configuration (`mesh.seed` = "
        f"1 .. {n_meshes}: the same quality and size distribution, another arrangement; "
        "`docs/convergence/mesh_realisations.md`). Every number is the mean over the "
        "meshes with its 95 % confidence interval in brackets, and every statement of "
        "the seed is tested on the ensemble by a stated test against a stated margin. "
        "Computed by `python -m fdem_analysis paper --realisations "
        f"{n_meshes}` from the run folders or their digests (`docs/digests.md`); the "
        "seed's numbers are those its text quotes.")
    timing_rows, runs_total, runs_count = _timing_rows(ens)
    L += _how_made(h, n_meshes, prov, timing, runs_total, runs_count, groups_run,
                   threads_per_run, workers, solver_commits_line(groups))
    L += missing_runs(groups)
    L += _method()
    L += assumed(["The seed's Fig. 3 gives the flaw dimensions only in the figure, which we "
                  "do not have. **The flaw geometry below is our assumption**, not the "
                  "seed's (`cases/README.md`). Nothing was tuned to the seed's "
                  "flawed-specimen numbers: they are the test, not the input.", ""]
                 if study else [], [(key, e.sweep) for key, e in study.items()], groups)
    number = iter(range(1, 100))  # the sections in order: a part of the study skips some
    lines, fit = _calibration_section(number, n_meshes, ucs, br, calib, groups, figs)
    L += lines
    L += _flaw_sections(number, study, figs)
    if co:
        L += coalescence_section(number, study, co, figs)
    L += _verdicts_section(number, rows, n_meshes)
    L += _resolution_section(number, study, rows)
    L += notes_text(notes)
    L += wall_times(f"## {next(number)}. Wall times",
                    f"Study: {dur(study_time(timing))} of wall time; each run `fdem run` on "
                    "one worker, its own `summary.json`.", timing_rows)
    record = study_record(
        prov, timing, h, realisations=n_meshes,
        groups=list(groups_run) if groups_run is not None else list(groups),
        margins={"rise": MARGIN_RISE, "below": MARGIN_BELOW,
                 "share_rise": MARGIN_SHARE_RISE, "value": TOL_VALUE,
                 "strain": TOL_STRAIN, "calibration": TOL_CALIBRATION,
                 "linear_alpha": ALPHA_LINEAR, "share_majority": SHARE_MAJORITY},
        verdicts=[asdict(r) for r in rows], calibration_fit=fit,
        cluster={"workers": workers, "threads_per_run": threads_per_run})
    return write_report_files(out, L, record, figs.names, publish, _stats_files(ens, out),
                              {key: e.folder for key, e in ens.items()})


__all__ = ["calibration_fit", "calibration_rows", "flaw_rows", "steps_table",
           "write_ensemble_report"]
