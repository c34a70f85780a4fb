"""``REPORT.md`` of the seed paper's study (:mod:`.paper`): our numbers beside the seed's,
figure by figure, the seed's statements tested on our numbers with stated
tolerances, the assumptions, and the wall time of every run.

The seed's numbers are those its text quotes (``../shared/design/study.md``); the values of
its figures are not in the text and are marked so. Every verdict is computed here from the
numbers, by the rule printed beside it.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr
from scipy import stats

from ..core.digest import open_run, run_result
from ..core.io import DAMAGE_CLASSES
from ..plot import plots, sweepplots
from ..sweeps.sweepfile import Sweep
from ..sweeps.sweepdata import open_sweep, run_folder
from .coalescence_study import section, study_coalescence, write_csvs, write_standalone
from .seed import (SEED_BD_EXP, SEED_BD_SIM, SEED_DOUBLE_HIGH, SEED_E, SEED_FAIL_STRAIN,
                   SEED_SINGLE_0, SEED_UCS_EXP, SEED_UCS_SIM, TOL_CALIBRATION, TOL_STRAIN,
                   TOL_VALUE, Check, brazilian_strength, verdict)
from .skeleton import (FIGURE_IDS, Figures, Groups, assumed, calibration_run, dur,
                       element_size_of, flaw_what, header, how_made, measured, notes_text,
                       provenance, provenance_line, section_what, seed_references,
                       study_record, study_time, wall_time, wall_times, write_report_files)
from .study import sweep_runs

#: The rule of a rising trend on one mesh (the seed's numbers and tolerances: :mod:`.seed`).
RHO_TREND = 0.8  #: a rising trend: Spearman rank correlation >= 0.8


def _mpa(v: float) -> str:
    return "n/a" if v is None or not math.isfinite(v) else f"{v / 1e6:.1f}"


def _pct(v: float, digits: int = 2) -> str:
    return "n/a" if v is None or not math.isfinite(v) else f"{v * 100:.{digits}f}"


def _share(v: float) -> str:
    return "n/a" if v is None or not math.isfinite(v) else f"{v * 100:.0f} %"


def _rel(ours: float, ref: float) -> str:
    if ours is None or not (math.isfinite(ours) and ref):
        return "n/a"
    return f"{(ours - ref) / ref * 100:+.1f} %"


def spearman(x: Sequence[float], y: Sequence[float]) -> float:
    """Spearman's rank correlation of the finite pairs (scipy's; ties get their mean rank);
    NaN with fewer than three pairs or a constant side."""
    xa, ya = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    ok = np.isfinite(xa) & np.isfinite(ya)
    xa, ya = xa[ok], ya[ok]
    if len(xa) < 3 or np.ptp(xa) == 0 or np.ptp(ya) == 0:
        return math.nan
    return float(stats.spearmanr(xa, ya).statistic)


def linear_fit(x: Sequence[float], y: Sequence[float]) -> tuple[float, float, float]:
    """(slope, intercept, R^2) of the least-squares line through the finite pairs
    (scipy's ``linregress``); R^2 is NaN when y is constant, all three when x is."""
    xa, ya = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    ok = np.isfinite(xa) & np.isfinite(ya)
    xa, ya = xa[ok], ya[ok]
    if len(xa) < 2 or np.ptp(xa) == 0:
        return math.nan, math.nan, math.nan
    fit = stats.linregress(xa, ya)
    r2 = float(fit.rvalue) ** 2 if np.ptp(ya) > 0 else math.nan
    return float(fit.slope), float(fit.intercept), r2


# --- reading the study folder -----------------------------------------------------------


@dataclass
class SweepData:
    key: str
    sweep: Sweep
    folder: Path
    ds: xr.Dataset

    def alpha(self) -> np.ndarray:
        return np.asarray(self.ds["alpha_deg"].values, dtype=float)

    def var(self, name: str) -> np.ndarray:
        return np.asarray(self.ds[name].values, dtype=float)

    def shares(self, stage: str) -> dict[str, np.ndarray]:
        c = self.ds["broken_by_stage"].sel(stage=stage)
        total = c.sum("damage_class")
        return {cls: np.asarray((c.sel(damage_class=cls) / total.where(total > 0)).values,
                                dtype=float) for cls in DAMAGE_CLASSES}


# --- the figures ------------------------------------------------------------------------


def _figures(study: dict[str, SweepData], calib: dict[str, dict[str, Any] | None],
             figs: Figures) -> None:
    """Draw the report's figures into ``figs``: the calibration runs', each flaw sweep's
    and the peaks against alpha."""
    ref_curve = _calibration_figures(calib, figs)
    for key, sd in study.items():
        _, prog, grid, curves = FIGURE_IDS[key]
        what = flaw_what(key)
        figs.save(f"{curves}_{key}_stress_strain.png", sweepplots.stress_strain_curves(
            sd.ds, title=f"Axial stress against strain, {what} (* = peak)",
            reference=ref_curve))
        figs.save(f"{grid}_{key}_fracture_patterns.png", sweepplots.fracture_grid(
            sweep_runs(sd.ds, sd.folder),
            title=f"{what}: broken joints shortly after the peak (blue shear, orange tensile)"))
        sel = {"alpha_deg": int(np.nonzero(sd.alpha() == 45)[0][0])} if np.any(
            sd.alpha() == 45) else {"alpha_deg": sd.ds.sizes["alpha_deg"] // 2}
        path = run_result(run_folder(sd.ds, sd.folder, **sel))
        if path.is_file():
            with open_run(path) as ds:
                # a field on every triangle: a PNG of megabytes at the figures' dpi
                figs.save(f"{prog}_{key}_progression.png", plots.damage_progression(ds),
                          dpi_max=70)
        figs.save(f"shares_{key}.png", sweepplots.damage_shares(
            sd.ds, title=f"Damage type of the broken joints, {what}"))
    refs = seed_references()
    ucs = calib.get("ucs")
    if ucs is not None:
        refs.append(sweepplots.Reference("ours: intact UCS", [ucs["peak_axial_stress_pa"]],
                                         style="--"))
    figs.save("fig14_22_peak_vs_alpha.png", sweepplots.peak_vs_axis(
        [("single flaw (ours)" if k == "single_flaw" else "double flaw (ours)", sd.ds)
         for k, sd in study.items()], refs,
        title="Peak axial stress against flaw angle (seed Figs. 14 and 22)"))


def _calibration_figures(calib: dict[str, dict[str, Any] | None], figs: Figures
                         ) -> tuple[str, np.ndarray, np.ndarray] | None:
    """The calibration runs' curves and patterns (Figs. 4 and 5); returns the UCS curve,
    the reference line of the flaw sweeps' curves."""
    ucs = calib.get("ucs")
    ref_curve = None
    if ucs is not None:
        with open_run(ucs["path"]) as ds:
            ref_curve = ("intact UCS (ours)", np.asarray(ds["axial_strain"].values),
                         np.asarray(ds["axial_stress"].values))
            figs.save("fig04_ucs_stress_strain.png", plots.stress_strain(ds))
            figs.save("fig04_ucs_fracture.png",
                      plots.fracture_pattern(ds, sweepplots.after_peak_frame(ds),
                                             threshold=1.0))
    br = calib.get("brazilian")
    if br is not None:
        with open_run(br["path"]) as ds:
            figs.save("fig05_brazilian_stress_strain.png", plots.stress_strain(ds))
            figs.save("fig05_brazilian_fracture.png",
                      plots.fracture_pattern(ds, sweepplots.after_peak_frame(ds),
                                             threshold=1.0))
    return ref_curve


def _coalescence(study: dict[str, SweepData], figs: Path, dpi: int
                 ) -> tuple[dict[str, Any], dict[str, str], list[Check]]:
    """The coalescence of both sweeps (:mod:`fdem_analysis.studies.coalescence_study`): the
    results, the figures drawn and the seed's coalescence statements tested."""
    groups = {key: (list(sd.alpha()), sweep_runs(sd.ds, sd.folder))
              for key, sd in study.items()}
    return study_coalescence(groups, figs, dpi)


def write_coalescence_report(
    out: Path,
    groups: Groups,
    dpi: int = 110,
    element_size: float | None = None,
    publish: Path | None = None,
    intro: Sequence[str] = (),
) -> Path:
    """Only the coalescence section of the study in ``out``: ``out/COALESCENCE.md`` with
    its figures and tables (published to ``publish`` with them)."""
    study = {key: SweepData(key, sweep, folder, open_sweep(folder / "sweep.nc"))
             for key, (sweep, folder, _) in groups.items()
             if sweep.axes and (folder / "sweep.nc").is_file()}
    figs = out / "figures"
    co_study, co_figures, co_checks = _coalescence(study, figs, dpi)
    path = write_standalone(out, co_study, co_figures, co_checks, element_size, intro,
                            publish)
    print(f"[paper] wrote {path} ({len(co_figures)} figures)", flush=True)
    if publish is not None:
        print(f"[paper] published to {publish}", flush=True)
    return path


# --- the checks -------------------------------------------------------------------------


def _calibrated(v: float, sim: float, exp: float) -> bool:
    """A calibration number agrees when it is within TOL_CALIBRATION of the seed's HOSS
    value or of the measurement (the seed calibrated HOSS to the measurement, as we do)."""
    return any(abs(v - ref) <= TOL_CALIBRATION * ref for ref in (sim, exp))


def _checks(study: dict[str, SweepData], calib: dict[str, dict[str, Any] | None]) -> list[Check]:
    """The seed's statements tested on one mesh, each by the rule printed beside it."""
    single, double = study.get("single_flaw"), study.get("double_flaw")
    return (_calibration_checks(calib) + _trend_checks(single, double)
            + _single_checks(single) + _double_checks(double, single)
            + _early_tensile_checks(single, double))


def _calibration_checks(calib: dict[str, dict[str, Any] | None]) -> list[Check]:
    """The UCS, the modulus and the Brazilian strength against the seed's and the
    experiment's."""
    out: list[Check] = []
    ucs, br = calib.get("ucs"), calib.get("brazilian")
    if ucs is not None:
        p = ucs["peak_axial_stress_pa"]
        out.append(Check(
            "UCS 212.1 MPa (HOSS), 209 MPa measured", "Fig. 4, text",
            f"{_mpa(p)} MPa ({_rel(p, SEED_UCS_SIM)} of HOSS, {_rel(p, SEED_UCS_EXP)} of the "
            "experiment)", f"within {TOL_CALIBRATION:.0%} of HOSS or of the experiment",
            verdict(_calibrated(p, SEED_UCS_SIM, SEED_UCS_EXP))))
        e = ucs["youngs_modulus_pa"]
        if e is not None:
            out.append(Check(
                "the specimen's modulus is the material's, E = 55 GPa", "Table 1",
                f"secant modulus (20-50 % of the peak) {e / 1e9:.1f} GPa ({_rel(e, SEED_E)})",
                f"within {TOL_CALIBRATION:.0%}",
                verdict(abs(e - SEED_E) <= TOL_CALIBRATION * SEED_E),
                "The joints' penalty compliance is compensated in the triangles' constants "
                "(cases/README.md)"))
    t = brazilian_strength(br)
    if t is not None:
        out.append(Check(
            "Brazilian 2P/(pi D) 9.9 MPa (HOSS), 9.2 MPa measured", "Fig. 5, text",
            f"{_mpa(t)} MPa ({_rel(t, SEED_BD_SIM)} of HOSS, {_rel(t, SEED_BD_EXP)} of the "
            "experiment)", f"within {TOL_CALIBRATION:.0%} of HOSS or of the experiment",
            verdict(_calibrated(t, SEED_BD_SIM, SEED_BD_EXP)),
            "Ours is the flattened disc's k 2P_c/(pi D) at crack initiation (Wang et al. "
            "2004; the seed's full disc crushes under flat platens first here), calibrated "
            "to the measured 9.2 MPa at h = 1 mm (cases/README.md); it depends on the "
            "element size"))
    return out


def _trend_checks(single: SweepData | None, double: SweepData | None) -> list[Check]:
    """The peak rises with alpha (both flaws), about linearly (the single flaw)."""
    out: list[Check] = []
    for sd, name in ((single, "single"), (double, "double")):
        if sd is None:
            continue
        a, p = sd.alpha(), sd.var("peak_axial_stress")
        rho = spearman(a, p)
        slope, _, r2 = linear_fit(a, p / 1e6)
        steps = np.diff(p[np.isfinite(p)])
        ups = int((steps > 0).sum())
        fig = "Fig. 14" if name == "single" else "Fig. 22"
        if math.isfinite(rho):
            ok, partly = rho >= RHO_TREND, rho >= 0.5
        else:  # fewer than three angles: every step up
            ok, partly = bool(len(steps)) and ups == len(steps), ups > 0
        out.append(Check(
            f"{name} flaw: the peak stress rises with alpha", f"{fig}, text",
            f"Spearman rho = {rho:.2f}; {ups} of {len(steps)} steps up; "
            f"{_mpa(np.nanmin(p))}-{_mpa(np.nanmax(p))} MPa",
            f"rho >= {RHO_TREND} (every step up with fewer than 3 angles)",
            verdict(ok, partly=partly)))
        if name == "single":
            out.append(Check(
                "single flaw: about linearly", "abstract",
                f"linear fit {slope:.2f} MPa/deg, R^2 = {r2:.2f}", "R^2 >= 0.9",
                verdict(r2 >= 0.9, partly=r2 >= 0.7)))
    return out


def _single_checks(single: SweepData | None) -> list[Check]:
    """The single flaw at alpha = 0 (its peak and strain), more shear with alpha, tensile
    first below 60."""
    if single is None:
        return []
    out: list[Check] = []
    a, p = single.alpha(), single.var("peak_axial_stress")
    if np.any(a == 0):
        p0 = float(p[a == 0][0])
        out.append(Check(
            "single flaw at alpha = 0: about 90 MPa", "text (with Fig. 22)",
            f"{_mpa(p0)} MPa ({_rel(p0, SEED_SINGLE_0)})", f"within {TOL_VALUE:.0%}",
            verdict(abs(p0 - SEED_SINGLE_0) <= TOL_VALUE * SEED_SINGLE_0)))
        e0 = float(single.var("axial_strain_at_peak")[a == 0][0])
        out.append(Check(
            "single flaw at alpha = 0 fails near 0.2 % axial strain", "text (Fig. 21)",
            f"peak at {_pct(e0, 3)} %", f"within {TOL_STRAIN:.0%} of 0.2 %",
            verdict(abs(e0 - SEED_FAIL_STRAIN) <= TOL_STRAIN * SEED_FAIL_STRAIN)))
    sh_end = single.shares("end")["shear"]
    rho = spearman(a, sh_end)
    out.append(Check(
        "single flaw: more shear fracturing as alpha grows", "text (Figs. 7-12), discussion",
        "shear share of the broken joints at the end: " + ", ".join(
            f"{int(x)}: {s * 100:.0f} %" for x, s in zip(a, sh_end)) + f" (rho = {rho:.2f})",
        f"rho >= {RHO_TREND}", verdict(rho >= RHO_TREND, partly=rho >= 0.5)))
    first = single.shares("first_breaks")
    low = a < 60
    ok = bool(np.all(first["tensile"][low] > first["shear"][low])) if low.any() else None
    out.append(Check(
        "single flaw: tensile fracture predominates early for alpha < 60", "discussion",
        "first breaks, tensile / shear share: " + ", ".join(
            f"{int(x)}: {t * 100:.0f} / {s * 100:.0f} %"
            for x, t, s in zip(a[low], first["tensile"][low], first["shear"][low])),
        "tensile > shear at every alpha < 60", verdict(ok)))
    return out


def _double_checks(double: SweepData | None, single: SweepData | None) -> list[Check]:
    """The double flaw: about 90 MPa at 60-90, failure near 0.2 % strain, below the single
    flaw at each alpha."""
    if double is None:
        return []
    out: list[Check] = []
    a, p = double.alpha(), double.var("peak_axial_stress")
    hi = (a >= 60) & (a <= 90)
    if hi.any():
        vals = p[hi]
        ok = bool(np.all(np.abs(vals - SEED_DOUBLE_HIGH) <= TOL_VALUE * SEED_DOUBLE_HIGH))
        part = bool(np.any(np.abs(vals - SEED_DOUBLE_HIGH) <= TOL_VALUE * SEED_DOUBLE_HIGH))
        out.append(Check(
            "double flaw: about 90 MPa at alpha = 60-90", "Fig. 22, text",
            ", ".join(f"{int(x)}: {_mpa(v)}" for x, v in zip(a[hi], vals)) + " MPa",
            f"each within {TOL_VALUE:.0%} of 90 MPa", verdict(ok, partly=part)))
    e = double.var("axial_strain_at_peak")
    ok = bool(np.all(np.abs(e - SEED_FAIL_STRAIN) <= TOL_STRAIN * SEED_FAIL_STRAIN))
    part = bool(np.any(np.abs(e - SEED_FAIL_STRAIN) <= TOL_STRAIN * SEED_FAIL_STRAIN))
    out.append(Check(
        "double flaw: catastrophic failure near 0.2 % axial strain at every alpha",
        "Fig. 21, text", f"peak at {_pct(np.nanmin(e), 3)}-{_pct(np.nanmax(e), 3)} %",
        f"each within {TOL_STRAIN:.0%} of 0.2 %", verdict(ok, partly=part)))
    if single is not None:
        sa, sp = single.alpha(), single.var("peak_axial_stress")
        pairs = [(x, v, float(sp[sa == x][0])) for x, v in zip(a, p) if np.any(sa == x)]
        below = [x for x, d, s in pairs if d < s]
        out.append(Check(
            "double flaw below single flaw at each alpha", "Fig. 22, text",
            "double - single: " + ", ".join(f"{int(x)}: {(d - s) / 1e6:+.0f}"
                                            for x, d, s in pairs) + " MPa",
            "double < single at every alpha", verdict(
                len(below) == len(pairs), partly=len(below) > 0)))
    return out


def _early_tensile_checks(single: SweepData | None, double: SweepData | None) -> list[Check]:
    """Tensile cracks first, shear later (the single flaw below 60, the double at every
    alpha)."""
    out: list[Check] = []
    for sd, name in ((single, "single"), (double, "double")):
        if sd is None:
            continue
        f, e = sd.shares("first_breaks"), sd.shares("end")
        # the seed: "tensile fractures are generally (alpha < 60 for the single-crack
        # specimens) more predominant than shear fractures in the early stages"
        a = sd.alpha()
        sel = a < 60 if name == "single" else np.ones(len(a), bool)
        where = "alpha < 60" if name == "single" else "every alpha"
        if not sel.any():
            continue
        early_t = bool(np.all(f["tensile"][sel] > f["shear"][sel]))
        later_s = bool(np.all(e["shear"][sel] >= f["shear"][sel]))
        out.append(Check(
            f"{name} flaw: tensile cracks first, shear later ({where})",
            "discussion, Figs. 6 and 15",
            "tensile -> shear share, first breaks -> end: " + "; ".join(
                f"{int(x)}: {t0 * 100:.0f} -> {t1 * 100:.0f} % / {s0 * 100:.0f} -> "
                f"{s1 * 100:.0f} %" for x, t0, t1, s0, s1 in
                zip(a[sel], f["tensile"][sel], e["tensile"][sel], f["shear"][sel],
                    e["shear"][sel])),
            f"tensile > shear among the first breaks and the shear share grows, at {where}",
            verdict(early_t and later_s, partly=early_t or later_s)))
    return out


# --- the report -------------------------------------------------------------------------


def _at_1mm(h: float | None, timing: dict[str, Any]) -> str:
    """The estimated wall time of the study at the seed's 1 mm: the runs cost about
    h^-3 (triangles h^-2, time step h)."""
    total = study_time(timing)
    if not h or h <= 1.0e-3 * (1 + 1e-9) or not total:
        return ""
    est = total * (h / 1.0e-3) ** 3
    return (f" At 1 mm the study would take about {dur(est)} on this machine (this one's "
            "time scaled by h^-3: triangles h^-2, time step h); `scripts/paper.sh 1e-3` "
            "runs it.")


def _mesh_note(h: float | None) -> str:
    """What the element size means for the numbers: the calibration holds at 1 mm."""
    if h and math.isclose(h, 1.0e-3, rel_tol=1e-6):
        return (" The material was calibrated at this element size (`cases/README.md`); "
                "how the peaks move with it is in `docs/convergence/`.")
    return (" The material was calibrated at 1 mm (`cases/README.md`); at another element "
            "size the strengths move (the cohesive zone, about E G_I / f_t^2 = 16 mm, spans "
            "another number of elements; `docs/convergence/` measures it).")


def _sweep_table(sd: SweepData) -> list[str]:
    a = sd.alpha()
    rows = ["| alpha [deg] | peak [MPa] | strain at peak [%] | first break at [MPa] (% of peak) "
            "| secant modulus [GPa] | broken at the end: tensile / shear / mixed | tensile "
            "share: first breaks / peak / end | run status | wall time |",
            "|---|---|---|---|---|---|---|---|---|"]
    sh = {st: sd.shares(st)["tensile"] for st in ("first_breaks", "peak", "end")}
    peak, fb = sd.var("peak_axial_stress"), sd.var("first_break_stress")
    for i, x in enumerate(a):
        e = sd.var("youngs_modulus")[i]
        ratio = fb[i] / peak[i] * 100 if peak[i] > 0 else math.nan
        rows.append(
            f"| {x:g} | {_mpa(peak[i])} | {_pct(sd.var('axial_strain_at_peak')[i], 3)} | "
            f"{_mpa(fb[i])} ({ratio:.0f} %) | "
            f"{'n/a' if not math.isfinite(e) else f'{e / 1e9:.1f}'} | "
            f"{int(sd.var('broken_tensile')[i]) if math.isfinite(sd.var('broken_tensile')[i]) else 'n/a'} / "
            f"{int(sd.var('broken_shear')[i]) if math.isfinite(sd.var('broken_shear')[i]) else 'n/a'} / "
            f"{int(sd.var('broken_mixed')[i]) if math.isfinite(sd.var('broken_mixed')[i]) else 'n/a'} | "
            f"{' / '.join(_share(sh[st][i]) for st in ('first_breaks', 'peak', 'end'))} | "
            f"{sd.ds['status'].values[i]} | {dur(sd.var('wall_time')[i])} |")
    return rows


def _runs_wall(study: dict[str, SweepData],
               calib: dict[str, dict[str, Any] | None]) -> tuple[int, float]:
    """The number of finished runs and the sum of their own wall times [s]."""
    n, total = 0, 0.0
    for c in calib.values():
        w = math.nan if c is None else (c.get("wall_time_s") or math.nan)
        if math.isfinite(w):
            n, total = n + 1, total + w
    for sd in study.values():
        for w in sd.var("wall_time"):
            if math.isfinite(w):
                n, total = n + 1, total + float(w)
    return n, total


def _unrecorded_note(timing: dict[str, Any], study: dict[str, SweepData],
                     calib: dict[str, dict[str, Any] | None], workers: int | None) -> str:
    """Where some runs were made by invocations that recorded no time (stopped before
    their end, or runs copied from another study), the command's time covers only part of
    the study: say so, with the runs' own sum and what it means on the workers."""
    made = sum(i.get("runs_run", 0) for i in timing.get("invocations", []))
    n, total = _runs_wall(study, calib)
    if made >= n:
        return ""
    per = f"; on {workers} workers that is at least {dur(total / workers)}" if workers else ""
    return (f" That time covers the {made} run(s) made by invocations that recorded their "
            f"time; the other {n - made} were made by earlier invocations stopped before "
            f"their end, or reused from another study's identical case. The {n} runs' own "
            f"wall times add up to {dur(total)} (one worker each){per}.")


def _timing_rows(study: dict[str, SweepData], calib: dict[str, dict[str, Any] | None]) -> list[str]:
    rows = ["| run | triangles | dt [ns] | steps | simulated [ms] | stop | wall time | "
            "M triangle-steps/s |", "|---|---|---|---|---|---|---|---|"]
    for key, c in calib.items():
        if c is None:
            continue
        w = c.get("wall_time_s") or math.nan
        rows.append(f"| calibration/{key} | {c['triangles']} | {c['dt_s'] * 1e9:.2f} | "
                    f"{c['steps']} | {c['end_time_s'] * 1e3:.3f} | {c['stop_reason']} | "
                    f"{dur(w)} | {(c.get('triangle_steps_per_second') or math.nan) / 1e6:.2f} |")
    for key, sd in study.items():
        for i, x in enumerate(sd.alpha()):
            w = sd.var("wall_time")[i]
            tri = sd.var("triangles")[i]
            rows.append(
                f"| {key}/alpha_deg={x:g} | {int(tri) if math.isfinite(tri) else 'n/a'} | "
                f"{sd.var('dt')[i] * 1e9:.2f} | "
                f"{int(sd.var('steps')[i]) if math.isfinite(sd.var('steps')[i]) else 'n/a'} | "
                f"{sd.var('end_time')[i] * 1e3:.3f} | {sd.ds['stop_reason'].values[i]} | "
                f"{dur(w)} | {sd.var('triangle_steps_per_second')[i] / 1e6:.2f} |")
    rows.append(f"| **sum of the runs** | | | | | | **{dur(_runs_wall(study, calib)[1])}** | |")
    return rows


def _read(groups: Groups) -> tuple[dict[str, SweepData], dict[str, dict[str, Any] | None]]:
    """The flaw sweeps (their ``sweep.nc``) and the calibration runs of ``groups``."""
    study: dict[str, SweepData] = {}
    calib: dict[str, dict[str, Any] | None] = {}
    for key, (sweep, folder, _records) in groups.items():
        if sweep.axes:
            if (folder / "sweep.nc").is_file():
                study[key] = SweepData(key, sweep, folder, open_sweep(folder / "sweep.nc"))
        else:
            calib[key] = calibration_run(folder / sweep.run_name({}))
    return study, calib


def _how_made(out: Path, h: float | None, prov: dict[str, Any], timing: dict[str, Any],
              study: dict[str, SweepData], calib: dict[str, dict[str, Any] | None],
              threads_per_run: int, workers: int | None) -> list[str]:
    """The command, the provenance, the cluster, the wall time and the element size."""
    hmm = f"{h * 1e3:g} mm" if h else "the cases' own"
    argv = " ".join(sys.argv[1:]) if sys.argv and sys.argv[0].endswith(
        ("fdem_analysis", "__main__.py", "fdem-analysis")) else f"paper -o {out}"
    return how_made([
        f"- Command (this invocation): `python -m fdem_analysis {argv}`; "
        f"`scripts/paper.sh {h if h else ''}` runs the same study.",
        provenance_line(prov),
        f"- Runs on a dask.distributed LocalCluster, one `fdem run` per worker, "
        f"{threads_per_run} thread(s) each.",
        f"- Wall time of the whole command: {wall_time(timing)}"
        + "; every run's wall time is in the last section."
        + _unrecorded_note(timing, study, calib, workers),
        f"- Element size {hmm} (the seed: 1.0 mm)." + _at_1mm(h, timing) + _mesh_note(h)])


def _calibration_section(calib: dict[str, dict[str, Any] | None], figs: Figures) -> list[str]:
    """Section 1: the calibration runs beside the seed's and the experiment's numbers."""
    L = ["## 1. Calibration (seed Figs. 4 and 5)", "",
         "| quantity | seed (HOSS) | experiment (Lee & Jeon) | ours | ours vs HOSS | ours vs "
         "experiment |", "|---|---|---|---|---|---|"]
    ucs, br = calib.get("ucs"), calib.get("brazilian")
    if ucs is not None:
        p = ucs["peak_axial_stress_pa"]
        L.append(f"| UCS [MPa] | 212.1 | 209 | {_mpa(p)} | {_rel(p, SEED_UCS_SIM)} | "
                 f"{_rel(p, SEED_UCS_EXP)} |")
        e = ucs["youngs_modulus_pa"]
        L.append(f"| modulus [GPa] (secant, 20-50 % of the peak) | n/a | 55 (Table 1 E) | "
                 f"{'n/a' if e is None else f'{e / 1e9:.1f}'} | | "
                 f"{'n/a' if e is None else _rel(e, SEED_E)} |")
        L.append(f"| UCS strain at peak [%] | figure only | | "
                 f"{_pct(ucs['axial_strain_at_peak'], 3)} | | |")
    t = brazilian_strength(br)
    if t is not None:
        L.append(f"| Brazilian 2P/(pi D) [MPa] | 9.9 | 9.2 | {_mpa(t)} | {_rel(t, SEED_BD_SIM)} | "
                 f"{_rel(t, SEED_BD_EXP)} |")
    L.append("")
    L += figs.links((("fig04_ucs_stress_strain.png", "Fig. 4a: UCS stress-strain"),
                     ("fig04_ucs_fracture.png", "Fig. 4b: UCS broken joints after the peak"),
                     ("fig05_brazilian_stress_strain.png", "Fig. 5a: Brazilian disc"),
                     ("fig05_brazilian_fracture.png", "Fig. 5b: Brazilian broken joints")))
    return L + [""]


#: What the seed says of each flaw sweep (its section's first paragraph).
SEED_SAYS = {
    "single_flaw": "Seed: peak stress rising with alpha, about linearly (abstract), in line with "
                   "Lee & Jeon's experiments (Fig. 14, values not in the text); about 90 MPa "
                   "at alpha = 0 (text, with Fig. 22); failure near 0.2 % strain at alpha = 0; "
                   "tensile wing cracks first at the tips, more shear as alpha grows, failure "
                   "in shear at alpha = 75 (Fig. 11).",
    "double_flaw": "Seed: peak stress rising with alpha and below the single flaw's at each "
                   "alpha; about 90 MPa at alpha = 60-90 (text); catastrophic failure near "
                   "0.2 % axial strain at every alpha (Fig. 21); tensile cracks first at the "
                   "horizontal flaw's centre, shear later from the flaws' tips.",
}


def _flaw_sections(study: dict[str, SweepData], figs: Figures) -> list[str]:
    """Sections 2 and 3: each flaw sweep's table and figures."""
    L: list[str] = []
    for n, key in ((2, "single_flaw"), (3, "double_flaw")):
        sd = study.get(key)
        if sd is None:
            continue
        fig_ids = FIGURE_IDS[key]
        L += [f"## {n}. {section_what(key)} (seed {fig_ids[0]})", ""]
        L += [SEED_SAYS[key], ""]
        L += _sweep_table(sd) + [""]
        L += ["'First breaks' = the first 20 break events of the run; the tensile, shear and "
              "mixed classes are damage type >= 0.75, <= 0.25 and between (the seed's "
              "orange / blue).", ""]
        L += figs.links(((f"{fig_ids[3]}_{key}_stress_strain.png", f"{fig_ids[3]}: stress-strain"),
                         ("fig14_22_peak_vs_alpha.png", "Figs. 14/22: peak against alpha"),
                         (f"{fig_ids[2]}_{key}_fracture_patterns.png", f"{fig_ids[2]}: patterns"),
                         (f"{fig_ids[1]}_{key}_progression.png",
                          f"{fig_ids[1]}: progression at 45 deg"),
                         (f"shares_{key}.png", "damage-type shares")), spaced=True)
    return L


def _statements(checks: list[Check], co_checks: list[Check]) -> list[str]:
    """Section 5: every statement tested, with its rule and verdict."""
    L = ["## 5. The seed's statements, tested on our numbers", "",
         "| statement (seed) | where | ours | rule | verdict |", "|---|---|---|---|---|"]
    for c in checks:
        note = f" *{c.why}.*" if c in co_checks and c.why else ""
        L.append(f"| {c.statement} | {c.source} | {c.measured} | {c.rule} | **{c.verdict}**"
                 f"{note} |")
    return L + [""]


def _differences(checks: list[Check], notes: Path | None) -> list[str]:
    """Section 6: the statements that do not fully agree, then the notes."""
    L = ["## 6. Where we differ from the seed, and why", ""]
    differ = [c for c in checks if c.verdict in ("differs", "partly")]
    if differ and notes is not None and notes.is_file():
        L += ["Each statement that does not fully agree, with what we measured; the "
              "measurements that bound the comparison follow the list.", ""]
    if differ:
        for c in differ:
            L.append(f"- **{c.statement}** ({c.verdict}): {c.measured}." +
                     (f" {c.why}." if c.why else ""))
        L.append("")
    else:
        L += ["Every tested statement agrees within its tolerance.", ""]
    return L + notes_text(notes)


def write_report(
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
) -> Path:
    """Draw the figures and write ``out/REPORT.md`` (and ``out/study.json``); with
    ``publish``, copy the report, its figures and the sweep tables there."""
    figs = Figures(out / "figures", dpi)
    study, calib = _read(groups)
    h = element_size_of(element_size, calib.values())
    _figures(study, calib, figs)
    checks = _checks(study, calib)
    co_study, co_figures, co_checks = _coalescence(study, figs.folder, dpi)
    figs.names.update(co_figures)
    checks += co_checks
    timing = measured(timing)
    prov = provenance()
    hmm = f"{h * 1e3:g} mm" if h else "the cases' own"
    L = header(f"The seed paper's study with fdem, h = {hmm}",
               "Euser et al., *Simulation of fracture coalescence in granite via the combined "
               "finite-discrete element method* (LANL's HOSS), reproduced with fdem: the "
               "calibration runs (Figs. 4-5), the single-flaw sweep (Figs. 6-14) and the "
               "double-flaw sweep (Figs. 15-22). Every number below is computed by "
               "`python -m fdem_analysis paper` from the run folders; the seed's numbers are "
               "those its text quotes (its figures' values are not in the text).")
    L += _how_made(out, h, prov, timing, study, calib, threads_per_run, workers)
    L += assumed(["The seed's Fig. 3 gives the flaw dimensions only in the figure, which we "
                  "do not have; Lee & Jeon's abstract says only that the flaws are open and "
                  "that the double-flaw specimen has a horizontal flaw with an inclined flaw "
                  "underneath it. **The flaw geometry below is our assumption**, not the "
                  "seed's (`cases/README.md`); every number is a key of "
                  "`cases/single_flaw.toml` and `cases/double_flaw.toml`. Nothing was tuned "
                  "to the seed's flawed-specimen numbers: they are the test, not the input.",
                  ""], [(key, sweep) for key, (sweep, _, _) in groups.items() if sweep.axes],
                 groups)
    L += _calibration_section(calib, figs)
    L += _flaw_sections(study, figs)
    if co_study:
        L += section(co_study, co_figures, [], heading="## 4. Coalescence and the crack "
                     "network (seed Figs. 6-20, their text)", h=h)
    L += _statements(checks, co_checks)
    L += _differences(checks, notes)
    L += wall_times("## 7. Wall times", f"Whole command: {dur(study_time(timing))}."
                    + _unrecorded_note(timing, study, calib, workers)
                    + " Each run: `fdem run` on one worker, its own `summary.json`.",
                    _timing_rows(study, calib))
    csvs = [src for sc in co_study.values() for src in write_csvs(sc, out)]
    record = study_record(
        prov, timing, h, checks=[c.__dict__ for c in checks],
        calibration={k: (None if v is None else {kk: vv for kk, vv in v.items() if kk != "path"})
                     for k, v in calib.items()})
    return write_report_files(out, L, record, figs.names, publish, csvs,
                              {key: sd.folder for key, sd in study.items()})


__all__ = ["linear_fit", "spearman", "write_coalescence_report", "write_report"]
