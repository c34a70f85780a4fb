"""The seed's single flaw at 45 degrees under confinement:
``python -m fdem_analysis confined-flaw -o DIR [--element-size H] [--publish DIR]``.

Runs ``cases/sweeps/flaw45_confined.toml`` (the single flaw of ``cases/single_flaw.toml``
at alpha = 45 degrees, confined tests at 0, 10 and 20 MPa on the meshes ``mesh.seed`` =
1..5) on a dask cluster, then reads each run with the coalescence analysis
(:mod:`fdem_analysis.fracture.coalescence`) and its series:

* the peak: sigma_1 and the deviatoric stress q at the deviatoric peak (``summary.json``);
* the initiation at the flaw's tips: the deviatoric stress at the first tip break over q
  at the peak, its mode (tensile: a wing crack; shear: a secondary crack), the angle of
  the tip's crack to the load, and the first shear break at a tip (q over the peak);
* the tip cracks' growth: the broken joints connected (through their nodes) to a tip's
  first crack, their length and their reach (the farthest midpoint from the tip), the
  longer of the two tips, at the deviatoric peak and at the same deviatoric stress
  :data:`REACH_AT_Q` in every run (below every peak: how far the cracks have run under
  the same load);
* the through-going failure (:meth:`Coalescence.through_going`): its mode and q over the
  peak when it formed;
* the fracture at the end (:func:`.envelope.fracture_reading`): the tensile share of the
  broken length and the angle of the dominant band from the axis;

and gives each as the mean over the meshes with its 95 % Student-t interval (modes as
counts). It writes ``DIR/CONFINED_FLAW.md``, ``DIR/confined_flaw.json`` and
``DIR/figures/`` (the curves, the patterns at the end, the wing reach against the
confinement). Resumable like a sweep.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path
from typing import Any, Sequence

import numpy as np
from matplotlib.figure import Figure

from ..core import repo
from ..core.io import open_result
from ..fracture import coalescence as co
from ..fracture.crackgraph import UnionFind
from ..sweeps.runner import ClusterOptions
from . import envelope as ev
from .study import failed_runs, print_failures

#: The sweep file under cases/sweeps/.
SWEEP = "flaw45_confined.toml"

#: The deviatoric stress at which the tip cracks are compared across the confinements [Pa]:
#: below the unconfined peak of every mesh (85-100 MPa at h = 2.5 mm).
REACH_AT_Q = 80e6

#: What the literature reports of flawed specimens under confinement (for the report).
LITERATURE = (
    ("Bobet & Einstein (1998), Int. J. Rock Mech. Min. Sci. 35:863-888",
     "gypsum with two flaws, uniaxial and biaxial compression (lateral stress up to a few "
     "MPa): with the lateral stress the initiation and coalescence stresses rise, the wing "
     "cracks grow shorter, and coalescence turns from tensile wing cracks to shear "
     "(secondary) cracks"),
    ("Tang & Kou (1998), Eng. Fract. Mech. 61:311-324 (RFPA2D)",
     "with a confining pressure, wing-crack growth is stable and stops at a finite length; "
     "a lateral tension, even a small one, makes it unstable"),
    ("Sivakumar & Maji (2023), Geotech. Geol. Eng. 41:153-188",
     "narrow flaws in biaxial compression (experiments and a cohesive-zone model): the "
     "confinement raises the initiation and peak stresses and moves the critical flaw "
     "angle; the crack pattern depends on the confinement level"),
)


# --- one run ----------------------------------------------------------------------------


def _q_at(series: dict[str, np.ndarray], t: float) -> float:
    """The deviatoric stress of the series at time ``t`` (linear between samples)."""
    if not math.isfinite(t):
        return math.nan
    return float(np.interp(t, series["time_s"], series["deviatoric_stress_pa"]))


def wing_growth(g: Any, tip_key: str, first_joint: int, t: float) -> tuple[float, float]:
    """The crack of a tip at time ``t``: the broken joints (broken at or before ``t``)
    connected through their nodes to the tip's first broken joint ``first_joint``.
    Returns (their total length, the farthest joint midpoint's distance from the tip)
    [m]; (0, 0) if the first joint broke after ``t``."""
    jv = g.joint_vertices
    upto = [int(j) for j, tb in zip(g.break_joint, g.break_time) if tb <= t]
    if first_joint not in upto:
        return 0.0, 0.0
    uf = UnionFind()
    for j in upto:
        a, b = uf.find(int(jv[j, 0])), uf.find(int(jv[j, 1]))
        if a != b:
            uf.join(a, b)
    root = uf.find(int(jv[first_joint, 0]))
    crack = [j for j in upto if uf.find(int(jv[j, 0])) == root]
    feat = g.feature(tip_key)
    tip = g.flaws[feat.flaw].tip(feat.end or "a")
    reach = float(np.max(np.hypot(*(g.joint_mid[crack] - tip).T)))
    return float(g.joint_length[crack].sum()), reach


def run_reading(out: Path, summary: dict[str, Any]) -> dict[str, Any]:
    """Everything this study reads from one finished run (its folder ``out``)."""
    c = summary.get("confined") or {}
    q_peak = float(c.get("peak_deviatoric_stress_pa", math.nan))
    t_peak = float(c.get("deviatoric_peak_time_s", math.nan))
    series = ev.read_series(out)
    ds = open_result(out / "result.nc")
    try:
        cs = co.analyse(ds)
    finally:
        ds.close()
    g = cs.graph
    tips = [i for i in cs.initiations if g.feature(i.feature).kind == "tip"]
    started = [i for i in tips if math.isfinite(i.time)]
    row: dict[str, Any] = {"tips_initiated": len(started)}
    if started:
        first = min(started, key=lambda i: i.time)
        row["tip_initiation_share"] = _q_at(series, first.time) / q_peak
        row["tip_initiation_mode"] = first.mode
        row["tip_crack_mode"] = first.crack_mode
        row["tip_angle_to_load_deg"] = float(np.mean([i.angle_to_load_deg for i in started]))
        row["tip_modes"] = [i.mode for i in started]
        shear = [i.shear_time for i in started if math.isfinite(i.shear_time)]
        row["tip_shear_share"] = _q_at(series, min(shear)) / q_peak if shear else math.nan
        growth = [wing_growth(g, i.feature, i.joint, t_peak) for i in started]
        row["tip_crack_length_at_peak_m"] = max(gl for gl, _ in growth)
        row["tip_crack_reach_at_peak_m"] = max(r for _, r in growth)
        q = series["deviatoric_stress_pa"]
        at = np.flatnonzero(q >= REACH_AT_Q)
        if at.size and q_peak >= REACH_AT_Q:
            t_q = float(series["time_s"][at[0]])
            growth = [wing_growth(g, i.feature, i.joint, t_q) for i in started]
            row["tip_crack_reach_at_q_m"] = max(r for _, r in growth)
    tg = cs.through_going()
    if tg is not None:
        row["through_going"] = tg.label
        row["through_going_mode"] = tg.mode
        row["through_going_share"] = _q_at(series, tg.time) / q_peak
        row["through_going_shear_share"] = tg.shear_share
    row["breaks_at_peak"] = int(sum(1 for tb in g.break_time if tb <= t_peak))
    row.update(ev.fracture_reading(out / "result.nc"))
    return row


def run_rows(records: Sequence[dict[str, Any]], points: Sequence[dict[str, Any]]
             ) -> list[dict[str, Any]]:
    """One row per run: its pressure, mesh, peak and readings (NaN where it failed)."""
    rows = []
    for coords, rec in zip(points, records):
        s = rec.get("summary") or {}
        done = rec.get("status") == "done"
        row = ev.peak_row(coords, rec, s.get("confined") or {})
        if done and rec.get("out") and (Path(rec["out"]) / "result.nc").is_file():
            row.update(run_reading(Path(rec["out"]), s))
        rows.append(row)
    return rows


# --- over the meshes ----------------------------------------------------------------------

#: the numbers averaged over the meshes, with their labels in the report
MEANS = (
    ("sigma1_pa", "sigma_1 at the peak [MPa]", 1e-6, 1),
    ("q_pa", "q at the peak [MPa]", 1e-6, 1),
    ("tip_initiation_share", "first tip break, q / q_peak", 1.0, 2),
    ("tip_angle_to_load_deg", "tip cracks' angle to the load [deg]", 1.0, 0),
    ("tip_shear_share", "first shear break at a tip, q / q_peak", 1.0, 2),
    ("tip_crack_reach_at_q_m", f"tip crack's reach from its tip at q = {REACH_AT_Q / 1e6:g} MPa [mm]",
     1e3, 1),
    ("tip_crack_reach_at_peak_m", "tip crack's reach from its tip at the peak [mm]", 1e3, 1),
    ("tip_crack_length_at_peak_m", "tip crack's broken length at the peak (all joints "
     "connected to it) [mm]", 1e3, 1),
    ("breaks_at_peak", "broken joints at the peak", 1.0, 0),
    ("through_going_share", "through-going failure, q / q_peak", 1.0, 2),
    ("through_going_shear_share", "shear share of the through-going path", 1.0, 2),
    ("tensile_share", "tensile share of the broken length at the end", 1.0, 2),
    ("fracture_angle_deg", "dominant fracture band from the axis [deg]", 1.0, 0),
)


def analyse(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per confining pressure: every number of :data:`MEANS` over the meshes (mean and
    95 % t interval) and the modes counted."""
    out = []
    for p in sorted({r["confining_pa"] for r in rows}):
        rs = [r for r in rows if r["confining_pa"] == p]
        entry: dict[str, Any] = {"confining_pa": p,
                                 "n_done": sum(1 for r in rs if r["status"] == "done")}
        for key, *_ in MEANS:
            entry[key] = ev.mean_interval([float(r.get(key, math.nan)) for r in rs])
        for key in ("tip_initiation_mode", "tip_crack_mode", "through_going_mode"):
            counts: dict[str, int] = {}
            for r in rs:
                if r.get(key):
                    counts[r[key]] = counts.get(r[key], 0) + 1
            entry[key] = counts
        modes: dict[str, int] = {}
        for r in rs:
            for m in r.get("tip_modes", []):
                modes[m] = modes.get(m, 0) + 1
        entry["tip_modes"] = modes
        out.append(entry)
    return out


def _counts(d: dict[str, int]) -> str:
    return ", ".join(f"{k} {v}" for k, v in sorted(d.items(), key=lambda kv: -kv[1])) or "n/a"


def report(by_p: Sequence[dict[str, Any]], h: float, wall_s: float, run_wall_s: float) -> str:
    """CONFINED_FLAW.md."""
    ps = [f"{e['confining_pa'] / 1e6:g} MPa" for e in by_p]
    lines = [
        "# The 45-degree single flaw under confinement",
        "",
        f"`python -m fdem_analysis confined-flaw` at h = {h * 1e3:g} mm: the seed's single "
        "flaw (`cases/single_flaw.toml`, 60 x 120 mm, flaw length 20 mm and aperture 1 mm "
        "ASSUMED: the seed's Fig. 3 is not in its text) at alpha = 45 degrees, confined "
        f"tests at {', '.join(ps)} on the 5 meshes `mesh.seed` = 1..5 "
        "(`cases/sweeps/flaw45_confined.toml`: the hydrostatic stage, then the deviatoric "
        "one at 0.1 m/s, stopped at 70 % of the deviatoric peak). The open flaw is a dry "
        "void: the pressure loads only the specimen's outer sides. Every number is the "
        "mean over the meshes with its 95 % Student-t interval; modes are counted over "
        f"the meshes. The runs took {run_wall_s / 3600:.1f} core-hours.",
        "",
        "| | " + " | ".join(ps) + " |",
        "|---|" + "---|" * len(ps),
    ]
    for key, label, scale, digits in MEANS:
        lines.append(f"| {label} | " + " | ".join(
            ev.fmt_interval(e[key], scale, digits) for e in by_p) + " |")
    for key, label in (("tip_initiation_mode", "mode of the first tip break"),
                       ("tip_modes", "mode of each tip's first break (both tips)"),
                       ("tip_crack_mode", "mode of the first tip crack (its first r1)"),
                       ("through_going_mode", "mode of the through-going path")):
        lines.append(f"| {label} | " + " | ".join(_counts(e[key]) for e in by_p) + " |")
    lines.append("| runs | " + " | ".join(str(e["n_done"]) for e in by_p) + " |")
    lines += [
        "",
        "A tip crack's reach is the farthest broken joint connected (through its nodes) "
        "to the tip's first crack, measured from the tip; the longer of the two tips. "
        "Once cracks link, the connected set is the network reached from the tip, not "
        "the wing crack alone. The through-going failure is the first link of the platens, or "
        "of two sides cutting off at least a tenth of the specimen "
        "(docs/coalescence.md).",
        "",
        "## Beside the literature",
        "",
    ]
    for who, what in LITERATURE:
        lines.append(f"- **{who}**: {what}.")
    lines += [
        "",
        "## Figures",
        "",
        "- `figures/curves.png`: q against the axial, volumetric and lateral strains, mesh 1.",
        "- `figures/patterns.png`: the broken joints at the end, mesh 1 (blue shear, red "
        "tension).",
        f"- `figures/wings.png`: the tip crack's reach at q = {REACH_AT_Q / 1e6:g} MPa and "
        "the first tip break against the confinement, each mesh and the mean.",
        "",
    ]
    return "\n".join(lines)


def wings_figure(rows: Sequence[dict[str, Any]], by_p: Sequence[dict[str, Any]], path: Path,
                 dpi: int) -> None:
    fig = Figure(figsize=(9.0, 3.6))
    ax1, ax2 = fig.subplots(1, 2)
    for ax, key, scale, label in ((ax1, "tip_crack_reach_at_q_m", 1e3,
                                   f"tip crack's reach at q = {REACH_AT_Q / 1e6:g} MPa [mm]"),
                                  (ax2, "tip_initiation_share", 1.0,
                                   "first tip break, q / q_peak")):
        x = [r["confining_pa"] / 1e6 for r in rows]
        y = [float(r.get(key, math.nan)) * scale for r in rows]
        ax.plot(x, y, "o", ms=3, color="0.6", label="each mesh")
        xm = np.array([e["confining_pa"] / 1e6 for e in by_p])
        m = np.array([e[key]["mean"] for e in by_p]) * scale
        lo = np.array([e[key]["low"] for e in by_p]) * scale
        hi = np.array([e[key]["high"] for e in by_p]) * scale
        ax.errorbar(xm, m, yerr=[np.nan_to_num(m - lo), np.nan_to_num(hi - m)], fmt="s",
                    color="k", capsize=3, label="mean, 95 % interval")
        ax.set_xlabel("confining pressure [MPa]")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    ax1.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)


def main(args: argparse.Namespace, opts: ClusterOptions) -> int:
    """The ``confined-flaw`` command; the exit code."""
    t0 = time.time()
    cases: Path = args.cases or repo.CASES
    out: Path = args.out
    sweep, records, folder = ev.run_study_sweep(SWEEP, args, opts)
    failed = failed_runs(records)
    rows = run_rows(records, sweep.points())
    by_p = analyse(rows)
    import tomllib

    case = tomllib.loads((cases / "single_flaw.toml").read_text(encoding="utf-8"))
    h = args.element_size or float(case["mesh"]["element_size"])
    wall = time.time() - t0
    run_wall = sum(r["wall_time_s"] or 0.0 for r in rows)
    figs = out / "figures"
    figs.mkdir(parents=True, exist_ok=True)
    first = ev.first_mesh_runs(rows)
    ev.curves_figure(first, figs / "curves.png", args.dpi)
    ev.patterns_figure(first, figs / "patterns.png", args.dpi,
                       lambda r: f"{r['confining_pa'] / 1e6:g} MPa\n"
                                 f"{r.get('q_pa', math.nan) / 1e6:.0f} MPa peak q")
    wings_figure(rows, by_p, figs / "wings.png", args.dpi)
    (out / "CONFINED_FLAW.md").write_text(report(by_p, h, wall, run_wall), encoding="utf-8")
    (out / "confined_flaw.json").write_text(
        json.dumps({"element_size_m": h, "wall_time_s": wall, "run_wall_time_s": run_wall,
                    "runs": [{k: v for k, v in r.items() if k != "out"} for r in rows],
                    "by_pressure": by_p}, indent=2, default=float) + "\n", encoding="utf-8")
    if args.publish is not None:
        ev.publish(out, args.publish, ("CONFINED_FLAW.md", "confined_flaw.json"), folder)
    print(f"confined-flaw: {out / 'CONFINED_FLAW.md'}")
    if failed:
        print_failures(failed)
        return 1
    return 0
