"""The coalescence over the meshes (``paper --realisations N``): every run of both flaw
sweeps analysed (:func:`fdem_analysis.fracture.coalescence.analyse`), the seed's
coalescence statements tested on each mesh by the single-mesh rules
(:func:`.coalescence_study.checks`) and counted over the meshes (:func:`coalescence_rows`:
the share of meshes where each holds, against one half), the stresses of the first
events with their intervals, how many meshes show each link, and their figures and the
report's section.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from ..core.ensemble import SHARE_MAJORITY, interval, share_verdict
from ..core.digest import open_run, run_result
from ..fracture.coalescence import analyse
from ..fracture.coalescence_plots import coalescence_grid, first_initiation, first_link
from ..fracture.crackgraph import CrackGraphError
from .coalescence_study import (SweepCoalescence, checks, feature_name, shown_links,
                                sweep_title)
from .ensemble_data import Ensemble, R, Row, iv_text
from .skeleton import Figures
from .study import sweep_runs

def analyse_runs(ens: Ensemble) -> dict[int, list[tuple[float, Any]]]:
    """Each mesh's coalescence results, (alpha, Coalescence) in the sweep's order (a run
    without a result or without breaks is left out)."""
    out: dict[int, list[tuple[float, Any]]] = {}
    for r in ens.ds[R].values:
        runs = []
        for a in ens.alpha():
            path = run_result(ens.run_dir(a, int(r)))
            if not path.is_file():
                continue
            try:
                with open_run(path) as ds:
                    runs.append((float(a), analyse(ds)))
            except CrackGraphError:
                continue
        out[int(r)] = runs
    return out


def coalescence_rows(co: dict[str, dict[int, list[tuple[float, Any]]]]) -> list[Row]:
    """The seed's coalescence statements (:func:`coalescence_study.checks`) on every mesh,
    with the share of meshes where each holds."""
    meshes = sorted({r for per in co.values() for r in per})
    by_statement: dict[str, list[tuple[int, Any]]] = {}
    for r in meshes:
        single = co.get("single_flaw", {}).get(r)
        double = co.get("double_flaw", {}).get(r)
        cs = checks(SweepCoalescence("single_flaw", single) if single else None,
                    SweepCoalescence("double_flaw", double) if double else None)
        for c in cs:
            by_statement.setdefault(c.statement, []).append((r, c))
    rows = []
    for statement, per in by_statement.items():
        n = len(per)
        k = sum(1 for _, c in per if c.verdict == "agrees")
        partly = sum(1 for _, c in per if c.verdict == "partly")
        verdict, need, lo, hi = share_verdict(k, n)
        rows.append(Row(
            statement, per[0][1].source,
            f"holds on {k} of {n} meshes ({k / n * 100:.0f} %; one-sided 95 % bounds "
            f"{lo * 100:.0f}-{hi * 100:.0f} %), partly on {partly}; mesh 1: "
            f"{per[0][1].measured}",
            f"on each mesh: {per[0][1].rule}; on the ensemble: the share's lower bound "
            f"above {SHARE_MAJORITY:.0%} (Clopper-Pearson)", verdict, need, per[0][1].why,
            parts=[{"realisation": r, "verdict": c.verdict, "measured": c.measured}
                   for r, c in per]))
    return rows


def _first(c: Any, kind: str) -> Any:
    if kind == "initiation":
        return first_initiation(c)
    if kind == "through":
        return c.through_going()
    return first_link(c, kind)


#: The events whose stresses the report gives over the meshes.
EVENTS = (("initiation", "first initiation at a flaw"),
          ("flaw-flaw", "first direct flaw - flaw link (coalescence)"),
          ("flaw-boundary", "first flaw - boundary link"),
          ("through", "through-going failure"))


def event_stresses(runs: dict[int, list[tuple[float, Any]]], alphas: np.ndarray
                   ) -> dict[str, np.ndarray]:
    """Per event, its stress [Pa] as (alpha, mesh): NaN where the mesh has none."""
    meshes = sorted(runs)
    out = {}
    for kind, _ in EVENTS:
        v = np.full((len(alphas), len(meshes)), np.nan)
        for j, r in enumerate(meshes):
            for a, c in runs[r]:
                e = _first(c, kind)
                i = np.nonzero(alphas == a)[0]
                if e is not None and len(i):
                    v[int(i[0]), j] = e.stress
        out[kind] = v
    return out


def coalescence_table(key: str, ens: Ensemble, runs: dict[int, list[tuple[float, Any]]]
                      ) -> list[str]:
    a = ens.alpha()
    ev = event_stresses(runs, a)
    n = len(runs)
    rows = ["| alpha [deg] | peak [MPa] | " + " | ".join(
        f"{label} [MPa] (meshes with it)" for _, label in EVENTS) + " |",
        "|---" * (len(EVENTS) + 2) + "|"]
    p = ens.values("peak_axial_stress")
    for i, x in enumerate(a):
        cells = []
        for kind, _ in EVENTS:
            vals = ev[kind][i]
            k = int(np.isfinite(vals).sum())
            cells.append(f"{iv_text(interval(vals))} ({k}/{n})" if k else f"none (0/{n})")
        rows.append(f"| {x:g} | {iv_text(interval(p[i]))} | " + " | ".join(cells) + " |")
    return rows


def link_counts(key: str, runs: dict[int, list[tuple[float, Any]]], alphas: np.ndarray
                ) -> list[str]:
    """How many of the meshes show each link (the pairs of the coalescence table) at each
    angle, with its mode on those meshes."""
    n = len(runs)
    counts: dict[tuple[float, str], list[str]] = {}
    for r, per in runs.items():
        for a, c in per:
            for lk in shown_links(c):
                if lk.kind == "through-going":
                    continue
                pair = f"{feature_name(lk.a, key)} - {feature_name(lk.b, key)}"
                if lk.kind == "flaw-boundary":
                    pair += " (boundary)"
                label = f"{pair}, {lk.route}"
                counts.setdefault((a, label), []).append(lk.mode)
    rows = ["| alpha [deg] | link (route) | meshes with it | its mode on them |",
            "|---|---|---|---|"]
    for a in alphas:
        here = sorted(((lab, modes) for (x, lab), modes in counts.items() if x == a),
                      key=lambda t: -len(t[1]))
        for lab, modes in here:
            mc = ", ".join(f"{m} {modes.count(m)}" for m in sorted(set(modes)))
            rows.append(f"| {a:g} | {lab} | {len(modes)}/{n} | {mc} |")
        if not here:
            rows.append(f"| {a:g} | no link | 0/{n} | |")
    return rows


def stresses_ensemble_figure(sweeps: Sequence[tuple[str, Ensemble, dict[int, Any]]]) -> Any:
    """The initiation, coalescence and through-going stresses and the peak against alpha
    over the meshes: the mean with its 95 % interval, each mesh faint."""
    fig = Figure(figsize=(5.4 * len(sweeps) + 0.5, 4.9), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, len(sweeps), squeeze=False)[0])
    styles = {"initiation": ("o", "#2ca02c"), "flaw-flaw": ("s", "#d62728"),
              "flaw-boundary": ("^", "#9467bd"), "through": ("D", "#555555")}
    for ax, (name, ens, runs) in zip(axes, sweeps):
        a = ens.alpha()
        series = {"peak": ens.values("peak_axial_stress"), **event_stresses(runs, a)}
        labels = {"peak": "peak", **dict(EVENTS)}
        for k, (kind, vals) in enumerate(series.items()):
            marker, colour = styles.get(kind, ("*", "black"))
            ivs = [interval(v) for v in vals]
            mean = np.array([i.mean for i in ivs]) / 1e6
            lo = np.array([i.low for i in ivs]) / 1e6
            hi = np.array([i.high for i in ivs]) / 1e6
            off = (k - 2) * 0.8
            ax.plot(a + off, mean, marker=marker, color=colour, lw=1.2, ms=7,
                    label=labels[kind])
            ax.vlines(a + off, lo, hi, color=colour, lw=2, alpha=0.6)
            for j in range(vals.shape[1]):
                ax.plot(a + off, vals[:, j] / 1e6, ls="none", marker=".", ms=4,
                        color=colour, alpha=0.35)
        ax.set_xlabel("flaw inclination angle \u03b1 [\u00b0]")
        ax.set_xticks(range(0, 91, 15))
        ax.set_ylabel("axial stress [MPa]")
        ax.set_ylim(bottom=0)
        ax.grid(alpha=0.3)
        ax.set_title(f"{name} ({ens.n_meshes} meshes)", fontsize=9)
    handles, labels_ = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels_, fontsize=8, loc="outside lower center", ncols=5)
    fig.suptitle("Initiation, coalescence and failure stresses against \u03b1 over the "
                 "meshes: mean, 95 % interval (bar), each mesh (dots)", fontsize=10)
    return fig


def coalescence_figures(study: dict[str, Ensemble],
                         co: dict[str, dict[int, list[tuple[float, Any]]]],
                         figs: Figures) -> None:
    """Mesh 1's linking paths of each flaw sweep and the events' stresses over the
    meshes."""
    for key, e in study.items():
        first = e.ds.isel({R: 0})
        runs = [(lab, p) for lab, p in sweep_runs(first, e.folder) if p.is_file()]
        if runs:
            fig, _ = coalescence_grid(
                runs, name=lambda k, key=key: feature_name(k, key),
                title=f"{sweep_title(key)}, mesh {int(e.ds[R].values[0])}: broken joints "
                      "shortly after the peak with the linking paths formed by then")
            figs.save(f"{key}_coalescence.png", fig, dpi_max=110)
    figs.save("coalescence_stresses_ensemble.png", stresses_ensemble_figure(
        [(sweep_title(k), study[k], co[k]) for k in co]))


def coalescence_section(number: Iterator[int], study: dict[str, Ensemble],
                         co: dict[str, dict[int, list[tuple[float, Any]]]],
                         figs: Figures) -> list[str]:
    """The coalescence over the meshes: the events' stresses and the links' counts."""
    L = [f"## {next(number)}. Coalescence over the meshes (seed Figs. 6-20, their text)", "",
         "Measured on each run's `result.nc` (`fdem_analysis.coalescence`; the "
         "definitions are the single-mesh report's: a feature's initiation is the "
         "first break within r0 = 2.5 h of it; a link, the first break after which a "
         "path of broken joints joins two features; its mode, that of the path's "
         "length). Stresses are means with their 95 % intervals over the meshes that "
         "show the event; the count says how many do.", ""]
    for key, runs in co.items():
        e = study[key]
        L += [f"### {sweep_title(key)}", ""]
        L += figs.links(((f"{key}_coalescence.png", f"{key}: linking paths, mesh 1"),),
                        spaced=True)
        L += ["Stresses of the first events:", ""]
        L += coalescence_table(key, e, runs) + [""]
        L += ["How many meshes show each link (tips, centres and the flaws as wholes; "
              "direct or indirect route), and its mode on them:", ""]
        L += link_counts(key, runs, e.alpha()) + [""]
    L += figs.links((("coalescence_stresses_ensemble.png",
                      "Initiation and coalescence stresses over the meshes"),), spaced=True)
    return L


__all__ = ["EVENTS", "analyse_runs", "coalescence_figures", "coalescence_rows",
           "coalescence_section", "coalescence_table", "event_stresses", "link_counts",
           "stresses_ensemble_figure"]
