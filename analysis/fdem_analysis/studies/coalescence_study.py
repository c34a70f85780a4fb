"""Coalescence over the seed's flaw-angle sweeps
(:mod:`fdem_analysis.fracture.coalescence` on every run): the tables of initiation and links for every angle, the pattern grids with
the linking paths, the initiation and coalescence stresses against alpha, and the seed's
coalescence statements tested one by one, by stated rules (``paper`` and
``report-sweep``).

In the double-flaw specimen ``flaw0`` is the horizontal (primary) flaw and ``flaw1`` the
inclined (secondary) one under it (``cases/double_flaw.toml``).
"""

from __future__ import annotations

import csv
import math
import shutil
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..fracture.coalescence import (Coalescence, Link, initiation_rows, link_rows,
                                    network_rows)
from ..fracture.coalescence_plots import coalescence_grid, stresses_vs_alpha
from ..fracture.crackgraph import R0_FACTOR, R1_FACTOR
from ..plot import plots
from .seed import Check, verdict

#: The flaw features' names in the report: the double flaw's primary is horizontal.
NAMES = {"single_flaw": {"flaw0": ""},
         "double_flaw": {"flaw0": "horizontal", "flaw1": "inclined"}}


@dataclass
class SweepCoalescence:
    """The coalescence of every run of one sweep."""

    key: str
    runs: list[tuple[float, Coalescence]]  # (alpha, result), in the sweep's order

    def at(self, alpha: float) -> Coalescence | None:
        for a, c in self.runs:
            if a == alpha:
                return c
        return None

    def alphas(self) -> list[float]:
        return [a for a, _ in self.runs]


def sweep_title(key: str) -> str:
    """``single flaw``, ``double flaw (alpha = the inclined flaw)``, or the sweep's name."""
    return {"single_flaw": "single flaw",
            "double_flaw": "double flaw (\u03b1 = the inclined flaw)"}.get(key, key)


def feature_name(key: str, sweep: str) -> str:
    """``flaw0.centre`` -> ``horizontal centre`` in the double flaw, ``flaw centre`` in the
    single flaw."""
    names = NAMES.get(sweep, {})
    head, _, tail = key.partition(".")
    if head in names:
        return f"{names[head]} flaw {tail}".strip() if names[head] == "" else (
            f"{names[head]} {tail}" if tail else f"{names[head]} flaw")
    return key


def _pct(v: float) -> str:
    return "n/a" if not math.isfinite(v) else f"{v * 100:.0f} %"


def _mpa(v: float) -> str:
    return "n/a" if not math.isfinite(v) else f"{v / 1e6:.1f}"


def _ms(v: float) -> str:
    return "n/a" if not math.isfinite(v) else f"{v * 1e3:.3f}"


def _deg(v: float) -> str:
    return "n/a" if not math.isfinite(v) else f"{v:.0f}"


def _link_mode(lk: Link) -> str:
    return (f"{lk.mode} ({lk.tensile_share * 100:.0f} / {lk.shear_share * 100:.0f} / "
            f"{lk.mixed_share * 100:.0f} %)")


# --- tables ---------------------------------------------------------------------------------


def initiation_table(sc: SweepCoalescence) -> list[str]:
    rows = ["| alpha [deg] | order | feature | time [ms] | stress [MPa] (of the peak) | first "
            "break | crack (first r1) | angle to the flaw [deg] | angle to the load [deg] "
            "| first shear break [MPa] |", "|---|---|---|---|---|---|---|---|---|---|"]
    for a, c in sc.runs:
        inits = sorted(c.initiations, key=lambda i: (not math.isfinite(i.time), i.time))
        for n, i in enumerate(inits, start=1):
            if i.joint < 0:
                rows.append(f"| {a:g} | - | {feature_name(i.feature, sc.key)} | none | | | | "
                            "| | |")
                continue
            rows.append(
                f"| {a:g} | {n} | {feature_name(i.feature, sc.key)} | {_ms(i.time)} | "
                f"{_mpa(i.stress)} ({_pct(i.share_of_peak)}) | {i.mode} | {i.crack_mode} "
                f"({i.crack_tensile_share * 100:.0f} % tensile) | {_deg(i.angle_to_flaw_deg)} "
                f"| {_deg(i.angle_to_load_deg)} | {_mpa(i.shear_stress)} |")
    return rows


def shown_links(c: Coalescence) -> list[Link]:
    """The rows of the report's coalescence table: the linked pairs of tips and centres
    of two flaws and of the flaws as wholes, each flaw with the boundary, and the sides'
    links; in time order."""
    out = [lk for lk in c.links if lk.linked and (
        lk.kind == "flaw-flaw"
        or (lk.kind == "flaw-boundary" and "." not in lk.a)
        or lk.kind == "through-going")]
    return sorted(out, key=lambda lk: lk.time)


def coalescence_table(sc: SweepCoalescence) -> list[str]:
    rows = ["| alpha [deg] | pair | time [ms] | stress [MPa] (of the peak) | before the peak "
            "| route | mode (tensile / shear / mixed share of the path) | path [mm] |",
            "|---|---|---|---|---|---|---|---|"]
    for a, c in sc.runs:
        shown = shown_links(c)
        tg = c.through_going()
        for lk in shown:
            pair = (f"{feature_name(lk.a, sc.key)} - {feature_name(lk.b, sc.key)}"
                    if lk.kind != "through-going" else lk.label.split(" (through")[0])
            if lk.kind == "flaw-boundary":
                pair += f" ({lk.sides})"
            if lk.kind == "through-going":
                pair += (f", {lk.cut_off_share * 100:.0f} % cut off"
                         + (" (**through-going failure**)" if lk is tg else ""))
            rows.append(f"| {a:g} | {pair} | {_ms(lk.time)} | {_mpa(lk.stress)} "
                        f"({_pct(lk.share_of_peak)}) | {'yes' if lk.before_peak else 'no'} | "
                        f"{lk.route} | {_link_mode(lk)} | {lk.path_length * 1e3:.1f} |")
        if not shown:
            rows.append(f"| {a:g} | no link | | | | | | |")
    return rows


def network_table(sc: SweepCoalescence) -> list[str]:
    rows = ["| alpha [deg] | stage | broken joints | I / Y / X / E nodes | branches | C_B | "
            "P20 [1/m2] | P21 [1/m] | crack length tensile / shear / mixed [mm] |",
            "|---|---|---|---|---|---|---|---|---|"]
    for a, c in sc.runs:
        for st in ("peak", "after_peak", "end"):
            if st not in c.networks:
                continue
            p = c.networks[st].parameters()
            rows.append(
                f"| {a:g} | {st.replace('_', ' ')} | {p['breaks']:.0f} | {p['nodes_I']:.0f} / "
                f"{p['nodes_Y']:.0f} / {p['nodes_X']:.0f} / {p['nodes_E']:.0f} | "
                f"{p['branches_counted']:.0f} | {p['connections_per_branch_C_B']:.2f} | "
                f"{p['P20_per_m2']:.0f} | {p['P21_per_m']:.1f} | "
                f"{p['crack_length_tensile_m'] * 1e3:.0f} / {p['crack_length_shear_m'] * 1e3:.0f}"
                f" / {p['crack_length_mixed_m'] * 1e3:.0f} |")
    return rows


def write_csvs(sc: SweepCoalescence, out: Path) -> list[Path]:
    """``<key>_coalescence_initiation.csv``, ``..._links.csv`` and ``..._network.csv``
    with an ``alpha_deg`` column."""
    written = []
    for what, fn in (("initiation", initiation_rows), ("links", link_rows),
                     ("network", network_rows)):
        rows = [{"alpha_deg": a, **r} for a, c in sc.runs for r in fn(c)]
        path = out / f"{sc.key}_coalescence_{what}.csv"
        with path.open("w", newline="", encoding="utf-8") as fh:
            if rows:
                w = csv.DictWriter(fh, fieldnames=list(rows[0]))
                w.writeheader()
                w.writerows(rows)
        written.append(path)
    return written


# --- the seed's statements -------------------------------------------------------------------


#: Which statements depend on where the secondary flaw sits (its position is assumed).
GEOMETRY_NOTE = ("Depends on the assumed position of the inclined flaw (centred at "
                 "x = +5 mm, 20 mm below the horizontal one: cases/README.md)")


def _link_text(lk: Link | None, sweep: str) -> str:
    if lk is None or not lk.linked:
        return "not linked" if lk is not None else "n/a"
    route = "" if lk.route == "direct" else f", {lk.route}"
    return (f"{lk.mode} ({lk.tensile_share * 100:.0f} % tensile) at {_mpa(lk.stress)} MPa "
            f"({_pct(lk.share_of_peak)}){route}")


def _nearer_tip(c: Coalescence) -> str:
    """The inclined flaw's tip nearer the horizontal flaw's centre."""
    g = c.graph
    f0, f1 = g.flaws[0], g.flaws[1]
    names = dict(zip(("a", "b"), f1.tip_names()))
    end = min(("a", "b"), key=lambda e: float(np.linalg.norm(f1.tip(e) - f0.centre)))
    return f"flaw1.{names[end]}"


def _tip_b(c: Coalescence, flaw: int) -> str:
    """The key of a flaw's tip b (right, or upper for a vertical flaw)."""
    return f"flaw{flaw}.{c.graph.flaws[flaw].tip_names()[1]}"


def _direct(lk: Link) -> bool:
    return lk.linked and lk.route == "direct"


#: The rule's words for a tensile crack or link.
TENSILE = "tensile = at least two thirds of the length in tensile joints"


def checks(single: SweepCoalescence | None, double: SweepCoalescence | None) -> list[Check]:
    """The seed's coalescence statements, each with its rule and computed verdict: the
    double flaw's (1-5, 9), then the single flaw's (6-8)."""
    out: list[Check] = []
    if double is not None and len(double.runs):
        for rule in (_centre_opening, _link_at_30, _links_at_45, _links_at_60,
                     _links_at_75_90, _shear_nucleation):
            out += rule(double)
    if single is not None and len(single.runs):
        for rule in (_centre_at_0, _tips_first, _shear_at_75):
            out += rule(single)
    return out


def _centre_opening(double: SweepCoalescence) -> list[Check]:
    """1. Mode I opening at the horizontal flaw's centre at every alpha."""
    cells, ok = [], []
    for a, c in double.runs:
        i = c.initiation("flaw0.centre")
        good = i.joint >= 0 and i.mode == "tensile" and i.crack_mode == "tensile"
        ok.append(good)
        cells.append(f"{a:g}: " + ("none" if i.joint < 0 else
                                   f"{i.mode} at {_pct(i.share_of_peak)}, crack "
                                   f"{i.crack_mode}, {_deg(i.angle_to_load_deg)} deg to the "
                                   "load"))
    return [Check(
        "double flaw: mode I opening at the horizontal flaw's centre in every case",
        "Figs. 16-20, text", "; ".join(cells),
        f"at every alpha a break within {R0_FACTOR:g} h of the centre region, tensile, "
        f"with a tensile crack over its first {R1_FACTOR:g} h ({TENSILE})",
        verdict(all(ok), partly=any(ok)))]


def _link_at_30(double: SweepCoalescence) -> list[Check]:
    """2. At alpha = 30 tensile cracks connect the two flaws."""
    c = double.at(30)
    if c is None:
        return []
    pairs = [lk for lk in c.links if lk.kind == "flaw-flaw" and "." in lk.a
             and "." in lk.b and _direct(lk)]
    first = min(pairs, key=lambda lk: lk.time) if pairs else None
    text = ("no direct link" if first is None else
            f"first direct link {feature_name(first.a, 'double_flaw')} - "
            f"{feature_name(first.b, 'double_flaw')}: {_link_text(first, 'double_flaw')}"
            f"; {sum(1 for lk in pairs if lk.mode == 'tensile')} of {len(pairs)} "
            "direct links tensile")
    return [Check(
        "double flaw, alpha = 30: tensile cracks connect the two flaws",
        "Fig. 17, text", text,
        f"a direct link between a tip or centre of each flaw, the first one tensile "
        f"({TENSILE})",
        verdict(first is not None and first.mode == "tensile", partly=first is not None),
        GEOMETRY_NOTE)]


def _links_at_45(double: SweepCoalescence) -> list[Check]:
    """3. At alpha = 45 links from the horizontal flaw's right tip to both tips of the
    inclined one."""
    c = double.at(45)
    if c is None:
        return []
    la, lb = c.link("flaw0.right", "flaw1.left"), c.link("flaw0.right", "flaw1.right")
    return [Check(
        "double flaw, alpha = 45: links from the horizontal flaw's right tip to both "
        "tips of the inclined flaw", "Fig. 18, text",
        f"to the left tip: {_link_text(la, 'double_flaw')}; to the right tip: "
        f"{_link_text(lb, 'double_flaw')}",
        "both pairs linked directly (a path of cracks in the region between the flaws)",
        verdict(_direct(la) and _direct(lb), partly=_direct(la) or _direct(lb)),
        GEOMETRY_NOTE)]


def _links_at_60(double: SweepCoalescence) -> list[Check]:
    """4. At alpha = 60 a tensile link from the horizontal flaw's centre to the
    inclined flaw's left tip, a mixed one between the two right tips."""
    c = double.at(60)
    if c is None:
        return []
    la, lb = c.link("flaw0.centre", "flaw1.left"), c.link("flaw0.right", "flaw1.right")
    ok_a = _direct(la) and la.mode == "tensile"
    ok_b = _direct(lb) and lb.mode in ("mixed", "shear")
    return [Check(
        "double flaw, alpha = 60: a tensile link from the horizontal flaw's centre to "
        "the inclined flaw's left tip, a mixed link between the two right tips",
        "Fig. 19, text",
        f"centre - left tip: {_link_text(la, 'double_flaw')}; right tip - right tip: "
        f"{_link_text(lb, 'double_flaw')}",
        "the first pair linked directly and tensile, the second directly and not "
        "tensile (mixed: neither tensile nor shear has two thirds of the length; "
        "shear counted too)",
        verdict(ok_a and ok_b, partly=ok_a or ok_b), GEOMETRY_NOTE)]


def _links_at_75_90(double: SweepCoalescence) -> list[Check]:
    """5. At alpha = 75 and 90 tensile cracks between the horizontal flaw's centre and
    the nearer tip of the inclined flaw."""
    cells, ok = [], []
    for a in (75, 90):
        c = double.at(a)
        if c is None:
            continue
        tip = _nearer_tip(c)
        lk = c.link("flaw0.centre", tip)
        ok.append(_direct(lk) and lk.mode == "tensile")
        cells.append(f"{a}: centre - {feature_name(tip, 'double_flaw')}: "
                     f"{_link_text(lk, 'double_flaw')}")
    if not cells:
        return []
    return [Check(
        "double flaw, alpha = 75 and 90: tensile cracks between the horizontal flaw's "
        "centre and the nearer tip of the inclined flaw", "Fig. 20, text",
        "; ".join(cells),
        f"linked directly and tensile at both angles ({TENSILE}; the nearer tip: "
        "the one nearer the horizontal flaw's centre)",
        verdict(all(ok), partly=any(ok)), GEOMETRY_NOTE)]


def _shear_nucleation(double: SweepCoalescence) -> list[Check]:
    """9. With larger alpha the shear nucleation moves from the inclined flaw's right tip
    to the horizontal flaw's."""
    sites = []  # (alpha, site, stress at the inclined's tip, at the horizontal's)
    for a, c in double.runs:
        ta = c.initiation(_tip_b(c, 1)).shear_time
        tb = c.initiation("flaw0.right").shear_time
        first_a = ta if math.isfinite(ta) else math.inf
        first_b = tb if math.isfinite(tb) else math.inf
        site = "none" if first_a == first_b == math.inf else (
            "inclined" if first_a < first_b else "horizontal")
        sites.append((a, site, c.graph.stress_at(ta), c.graph.stress_at(tb)))
    known = [(a, s) for a, s, _, _ in sites if s != "none"]
    switches = sum(1 for (_, s0), (_, s1) in zip(known, known[1:]) if s0 != s1)
    ends_ok = bool(known) and known[0][1] == "inclined" and known[-1][1] == "horizontal"
    return [Check(
        "double flaw: with larger alpha the shear nucleation moves from the inclined "
        "flaw's right tip to the horizontal flaw's right tip", "discussion",
        "first shear break at the inclined / horizontal right tip [MPa]: " + "; ".join(
            f"{a:g}: {_mpa(sa) if math.isfinite(sa) else 'none'} / "
            f"{_mpa(sb) if math.isfinite(sb) else 'none'} ({s} first)"
            for a, s, sa, sb in sites),
        f"the tip with the earlier first shear break (within {R0_FACTOR:g} h; the inclined "
        "flaw's upper tip at 90) is the inclined flaw's at the smallest alpha and the "
        "horizontal flaw's at the largest, switching once",
        verdict(ends_ok and switches == 1, partly=ends_ok), GEOMETRY_NOTE)]


def _centre_at_0(single: SweepCoalescence) -> list[Check]:
    """6. At alpha = 0 tensile cracks start at the flaw's centre."""
    c = single.at(0)
    if c is None:
        return []
    i = c.initiation("flaw0.centre")
    tips = [c.initiation(f"flaw0.{n}") for n in c.graph.flaws[0].tip_names()]
    t_tip = min((t.time for t in tips if t.joint >= 0), default=math.inf)
    ok = i.joint >= 0 and i.crack_mode == "tensile" and i.time <= t_tip
    return [Check(
        "single flaw, alpha = 0: tensile cracks start at the flaw's centre, along the "
        "major principal stress", "Fig. 7, text",
        "none at the centre" if i.joint < 0 else
        f"centre at {_mpa(i.stress)} MPa ({_pct(i.share_of_peak)}), {i.crack_mode} "
        f"crack {_deg(i.angle_to_load_deg)} deg from the load axis; first at a tip at "
        f"{_mpa(c.graph.stress_at(t_tip)) if math.isfinite(t_tip) else 'none'} MPa",
        f"the centre region initiates first among the features, with a tensile crack "
        f"({TENSILE}) within 30 deg of the load axis",
        verdict(ok and i.angle_to_load_deg <= 30, partly=i.joint >= 0 and (
            i.crack_mode == "tensile")))]


def _tips_first(single: SweepCoalescence) -> list[Check]:
    """7. At alpha = 15-90 tensile cracks first, from the tips."""
    cells, ok, part = [], [], []
    for a, c in single.runs:
        if not 15 <= a <= 90:
            continue
        inits = [i for i in c.initiations if i.joint >= 0]
        if not inits:
            cells.append(f"{a:g}: none")
            ok.append(False)
            continue
        first = min(inits, key=lambda i: i.time)
        at_tip = c.graph.feature(first.feature).kind == "tip"
        ok.append(at_tip and first.crack_mode == "tensile")
        part.append(at_tip or first.crack_mode == "tensile")
        cells.append(f"{a:g}: {feature_name(first.feature, 'single_flaw')} "
                     f"({first.crack_mode}, {_pct(first.share_of_peak)})")
    if not cells:
        return []
    return [Check(
        "single flaw, alpha = 15-90: tensile cracks first, from the tips",
        "Figs. 8-12, text", "first initiation: " + "; ".join(cells),
        f"at every alpha of 15-90 the first initiation is at a tip, with a tensile "
        f"crack ({TENSILE})", verdict(all(ok), partly=any(part)))]


def _shear_at_75(single: SweepCoalescence) -> list[Check]:
    """8. At alpha = 75 failure in shear."""
    c = single.at(75)
    if c is None:
        return []
    g = c.graph
    k0 = g.breaks_until(g.peak_time)
    after = g.break_class[k0:]
    ln = g.joint_length[g.break_joint[k0:]]
    total = float(ln.sum())
    sh = float(ln[after == 1].sum() / total) if total else math.nan
    te = float(ln[after == 0].sum() / total) if total else math.nan
    tg = c.through_going()
    fb = c.link("flaw0", "boundary")
    return [Check(
        "single flaw, alpha = 75: failure in shear", "Fig. 11, text",
        f"joints broken after the peak: {sh * 100:.0f} % shear, {te * 100:.0f} % "
        f"tensile by length; flaw - boundary link: {_link_text(fb, 'single_flaw')}; "
        f"through-going failure: " + (_link_text(tg, "single_flaw") if tg else
                                      "none by the stop"),
        "the joints broken after the peak more shear than tensile by length; partly "
        "when only the flaw's link to the boundary is shear or mixed",
        verdict(bool(sh > te), partly=fb.linked and fb.mode in ("shear", "mixed")))]


# --- the section -----------------------------------------------------------------------------


def analyse_sweep(key: str, alphas: Sequence[float], runs: Sequence[tuple[str, Path]],
                  figures: Path, dpi: int) -> tuple[SweepCoalescence, str]:
    """The coalescence of every run with its pattern grid (``<key>_coalescence.png``)."""
    fig, results = coalescence_grid(
        runs, name=lambda k: feature_name(k, key),
        title=f"{sweep_title(key)}: broken joints shortly after the peak with the linking "
              "paths formed by then (thick: direct; dashed: indirect), the tips' zones "
              "(dotted circles, r0 = 2.5 h) and centre regions (yellow), the initiations "
              "numbered in time order")
    name = f"{key}_coalescence.png"
    plots.save(fig, figures / name, dpi=min(dpi, 110))
    sc = SweepCoalescence(key, [(float(a), results[label]) for a, (label, _) in
                                zip(alphas, runs) if label in results])
    return sc, name


def section(study: dict[str, SweepCoalescence], figures: dict[str, str],
            checks_: list[Any], heading: str = "## 4. Coalescence and the crack network",
            h: float | None = None, prefix: str = "figures/") -> list[str]:
    """The Markdown of the coalescence section (figures linked as ``prefix + name``)."""
    L = [heading, ""]
    L += ["Measured on each run's `result.nc` alone (`python -m fdem_analysis coalescence "
          "RESULT.nc`; `fdem_analysis.coalescence`). The cracks are the fully broken joints "
          "(the break-event catalogue). The features are each flaw's two tips (its face "
          f"vertices within r0 = {R0_FACTOR:g} h of the end of its centre line) and its centre "
          "region (the middle third of its faces), the outer boundary and its sides.",
          "",
          f"- **Initiation** at a feature: the first break within r0 of it. Its crack's angle "
          f"is the principal direction of the crack's first r1 = {R1_FACTOR:g} h (at a tip, "
          "anticlockwise from the flaw's outward direction: 0 = straight on, +90 = turned "
          "anticlockwise; at the centre, the acute angle to the flaw; the angle to the load "
          "is the acute angle to the vertical).",
          "- **A link** between two features: the first break after which a path of broken "
          "joints joins them. Its mode is that of the shortest such path then: tensile or "
          "shear when that class has at least two thirds of the path's length, "
          "mixed otherwise. *Direct*: by cracks alone, inside the region between the two "
          "flaws (their convex hull with a margin of r0); *indirect*: through the outer "
          "boundary, or outside that region.",
          "- **Through-going failure**: the platens linked to each other through the cracks "
          "and flaws, or two sides linked by a break that cuts off a piece of at least 10 % "
          "of the area (the share given as '% cut off'). The runs stop at 50 % of the peak "
          "on the softening branch, often before one forms.",
          "- The stress of a link after the peak is on the softening branch, below the peak.",
          ""]
    if h is not None:
        L[2] += f" Element size h = {h * 1e3:g} mm."
    for key, sc in study.items():
        what = {"single_flaw": "Single flaw", "double_flaw": "Double flaw (horizontal = the "
                "primary flaw, inclined = the secondary, at alpha)"}.get(key, key)
        L += [f"### {what}", ""]
        name = figures.get(f"{key}_coalescence.png")
        if name:
            L += [f"![{what}: linking paths]({prefix}{name})", ""]
        L += ["Initiation (features in the order they initiate):", ""]
        L += initiation_table(sc) + [""]
        L += ["Links formed (tips and centres of the two flaws and the flaws as wholes, each "
              "flaw with the outer boundary, and the sides through the cracks and flaws); "
              "pairs not listed never linked:", ""]
        L += coalescence_table(sc) + [""]
        L += ["The network (Sanderson & Nixon's nodes and branches; P20 and P21 over the "
              "specimen's area with the flaws cut out):", ""]
        L += network_table(sc) + [""]
    name = figures.get("coalescence_stresses.png")
    if name:
        L += [f"![Initiation and coalescence stresses against alpha]({prefix}{name})", ""]
    if checks_:
        L += ["### The seed's coalescence statements", "",
              "| statement (seed) | where | ours | rule | verdict |", "|---|---|---|---|---|"]
        for c in checks_:
            why = f" *{c.why}.*" if c.why else ""
            L.append(f"| {c.statement} | {c.source} | {c.measured} | {c.rule} | "
                     f"**{c.verdict}**{why} |")
        L.append("")
        differ = [c for c in checks_ if c.verdict in ("differs", "partly")]
        L += ["Where we differ from the seed:" if differ else
              "Every tested coalescence statement agrees by its rule.", ""]
        for c in differ:
            L.append(f"- **{c.statement}** ({c.verdict}): {c.measured}."
                     + (f" {c.why}." if c.why else ""))
        if differ:
            L.append("")
    return L


def peaks_table(study: dict[str, SweepCoalescence]) -> list[str]:
    """The runs' peaks [MPa] by alpha, one column per sweep."""
    alphas = sorted({a for sc in study.values() for a in sc.alphas()})
    keys = list(study)
    rows = ["| alpha [deg] | " + " | ".join(f"{k.replace('_', ' ')} peak [MPa]" for k in keys)
            + " |", "|---" * (len(keys) + 1) + "|"]
    for a in alphas:
        cells = []
        for k in keys:
            c = study[k].at(a)
            cells.append(_mpa(c.graph.peak_stress) if c is not None else "")
        rows.append(f"| {a:g} | " + " | ".join(cells) + " |")
    return rows


def study_coalescence(groups: dict[str, tuple[Sequence[float], Sequence[tuple[str, Path]]]],
                      figures: Path, dpi: int
                      ) -> tuple[dict[str, SweepCoalescence], dict[str, str], list[Any]]:
    """Analyse the sweeps ``key -> (alphas, runs)``; draws the grids and the stresses
    figure into ``figures``; returns (results, figure names, checks)."""
    figures.mkdir(parents=True, exist_ok=True)
    study: dict[str, SweepCoalescence] = {}
    names: dict[str, str] = {}
    for key, (alphas, runs) in groups.items():
        sc, name = analyse_sweep(key, alphas, runs, figures, dpi)
        study[key] = sc
        names[name] = name
    if study:
        fig = stresses_vs_alpha([(sweep_title(k), sc.runs) for k, sc in study.items()])
        plots.save(fig, figures / "coalescence_stresses.png", dpi=dpi)
        names["coalescence_stresses.png"] = "coalescence_stresses.png"
    return study, names, checks(study.get("single_flaw"), study.get("double_flaw"))


def write_standalone(out: Path, study: dict[str, SweepCoalescence], figures: dict[str, str],
                     checks_: list[Any], h: float | None, intro: Sequence[str] = (),
                     publish: Path | None = None, figures_dir: str = "figures") -> Path:
    """``out/COALESCENCE.md``: the section on its own (its figures in
    ``out/figures_dir``), with the tables as CSV; with ``publish``, copied there with
    its figures."""
    hmm = f"{h * 1e3:g} mm" if h else "the cases' own element size"
    prefix = f"{figures_dir}/" if figures_dir else ""
    L = [f"# Coalescence and the crack network in the seed's study, h = {hmm}", ""]
    L += list(intro) + ([""] if intro else [])
    L += ["The peaks of these runs (the report of the same element size has every other "
          "number of them):", ""] + peaks_table(study) + [""]
    L += section(study, figures, checks_, heading="## Coalescence", h=h, prefix=prefix)
    text = "\n".join(L).rstrip() + "\n"
    (out / "COALESCENCE.md").write_text(text, encoding="utf-8")
    csvs = [p for sc in study.values() for p in write_csvs(sc, out)]
    if publish is not None:
        publish.mkdir(parents=True, exist_ok=True)
        shutil.copy2(out / "COALESCENCE.md", publish / "COALESCENCE.md")
        (publish / figures_dir).mkdir(exist_ok=True)
        for name in figures:
            shutil.copy2(out / figures_dir / name, publish / figures_dir / name)
        for p in csvs:
            shutil.copy2(p, publish / p.name)
    return out / "COALESCENCE.md"


__all__ = ["NAMES", "SweepCoalescence", "analyse_sweep", "checks", "coalescence_table",
           "feature_name", "initiation_table", "network_table", "peaks_table", "section",
           "study_coalescence", "write_csvs", "write_standalone"]
