"""Figures of coalescence (:mod:`.coalescence`): the fracture pattern with the flaw
features marked and the linking paths drawn over the cracks, for one run and as the
grid of a sweep (the seed's Figs. 7-12 and 16-20), the time line of initiations and links,
and the initiation and coalescence stresses against the flaw angle (as Lee & Jeon report
them)."""

from __future__ import annotations

import math
import textwrap
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
import xarray as xr
from matplotlib.axes import Axes
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle

from ..core.io import node_positions
from ..plot.plots import damage_type_colorbar, draw_fracture_pattern
from ..plot.sweepplots import panel_grid
from .coalescence import Coalescence, Link, analyse
from .crackgraph import Initiation

#: Colours of the linking paths (none of them the cracks' blue or orange).
PATH_COLOURS = ("#2ca02c", "#d62728", "#9467bd", "#17becf", "#8c564b", "#e377c2", "#bcbd22",
                "#7f7f7f")
_TIP_MARK = "#444444"
_CENTRE_MARK = "#e6b800"


def _short(key: str) -> str:
    """``flaw0.centre`` -> ``F0 centre``; ``top`` -> ``top``."""
    if key.startswith("flaw"):
        head, _, tail = key.partition(".")
        return f"F{head[4:]} {tail}".strip()
    return key


def link_label(lk: Link, name: Callable[[str], str] = _short) -> str:
    """A short label of a link: pair, stress and share of the peak, mode and route."""
    route = "" if lk.route in ("direct", "cracks only") else f", {lk.route}"
    return (f"{name(lk.a)} - {name(lk.b)}: {lk.stress / 1e6:.0f} MPa "
            f"({lk.share_of_peak * 100:.0f} %), {lk.mode}{route}")


def drawn_links(c: Coalescence, time: float, limit: int = 6) -> list[Link]:
    """The links drawn at ``time``: the links between tips and centres of two flaws formed
    by then (the flaws as wholes left out), then those of tips and centres with the outer
    boundary, ``limit`` at most in time order, and the through-going one."""
    def formed(kind: str) -> list[Link]:
        rows = [lk for lk in c.links if lk.linked and lk.time <= time and lk.kind == kind
                and "." in lk.a]
        return sorted(rows, key=lambda lk: lk.time)

    rows = (formed("flaw-flaw") + formed("flaw-boundary"))[:limit]
    tg = c.through_going()
    if tg is not None and tg.time <= time:
        rows.append(tg)
    return rows


def path_runs(c: Coalescence, lk: Link) -> list[list[int]]:
    """The linking path of ``lk`` as polylines of vertices: a new one starts where the
    path runs through a flaw or the boundary (its next joint does not continue it)."""
    jv = c.graph.joint_vertices
    runs: list[list[int]] = []
    for j in lk.path_joint_ids:
        a, b = (int(v) for v in jv[j])
        if runs and runs[-1][-1] in (a, b):
            runs[-1].append(b if runs[-1][-1] == a else a)
        elif runs and len(runs[-1]) == 2 and runs[-1][0] in (a, b):
            # the first joint of the run was taken the other way round
            runs[-1].reverse()
            runs[-1].append(b if runs[-1][-1] == a else a)
        else:
            runs.append([a, b])
    return runs


def draw_features(ax: Axes, c: Coalescence, labels: bool = True) -> None:
    """The tips' zones (circles of r0) and the centre regions (the middle third of the
    faces, yellow) of every flaw, in mm."""
    g = c.graph
    for f in g.flaws:
        for end, name in zip(("a", "b"), f.tip_names()):
            p = f.tip(end) * 1e3
            ax.add_patch(Circle(tuple(p), g.r0 * 1e3 + 0.5 * f.aperture * 1e3, fill=False,
                                ls=":", lw=0.8, color=_TIP_MARK, zorder=6))
            if labels:
                out = f.outward(end) * (g.r0 * 1e3 + 1.5)
                ax.text(p[0] + out[0], p[1] + out[1], name[0].upper(), fontsize=6,
                        ha="center", va="center", color=_TIP_MARK, zorder=7)
        a = (f.centre - f.direction * f.length / 6.0) * 1e3
        b = (f.centre + f.direction * f.length / 6.0) * 1e3
        ax.plot([a[0], b[0]], [a[1], b[1]], color=_CENTRE_MARK, lw=3.0, zorder=6,
                solid_capstyle="butt")


def draw_links(ax: Axes, ds: xr.Dataset, c: Coalescence, frame: int, time: float,
               legend: bool = True, fontsize: float = 6.5,
               name: Callable[[str], str] = _short) -> list[Link]:
    """The linking paths formed by ``time`` over the pattern of ``frame`` (the deformed
    positions of the path's vertices), and the initiation points (numbered in time
    order); returns the links drawn."""
    g = c.graph
    x, y = node_positions(ds, frame)
    pos = np.stack([x[g.vertex_node], y[g.vertex_node]], axis=1) * 1e3
    shown = drawn_links(c, time)
    handles = []
    for k, lk in enumerate(shown):
        colour = "black" if lk.kind == "through-going" else PATH_COLOURS[k % len(PATH_COLOURS)]
        style = "-" if lk.route in ("direct", "cracks only") or lk.kind == "through-going" \
            else "--"
        lines = [pos[run] for run in path_runs(c, lk) if len(run) >= 2]
        if lines:
            ax.add_collection(LineCollection(lines, colors=colour, linewidths=3.2, alpha=0.55,
                                             linestyles=style, zorder=8, capstyle="round"))
        handles.append(Line2D([], [], color=colour, lw=3, alpha=0.7, ls=style,
                              label=("through-going: " if lk.kind == "through-going" else "")
                              + link_label(lk, name)))
    inits = sorted((i for i in c.initiations if i.joint >= 0 and i.time <= time),
                   key=lambda i: i.time)
    for n, i in enumerate(inits, start=1):
        a, b = g.joint_vertices[i.joint]
        p = 0.5 * (pos[a] + pos[b])
        ax.plot(*p, marker="o", ms=7, mfc="white", mec="black", mew=0.8, zorder=9)
        ax.text(*p, str(n), fontsize=5.5, ha="center", va="center", zorder=10)
    if legend and handles:
        ax.legend(handles=handles, fontsize=fontsize, loc="upper center",
                  bbox_to_anchor=(0.5, -0.06), frameon=False)
    return shown


def timeline(ax: Axes, c: Coalescence) -> None:
    """Axial stress against time with the initiations (numbered) and the links marked."""
    g = c.graph
    ax.plot(g.series_time * 1e3, g.series_stress / 1e6, color="#555555", lw=1.2)
    inits = sorted((i for i in c.initiations if i.joint >= 0), key=lambda i: i.time)
    for n, i in enumerate(inits, start=1):
        ax.plot(i.time * 1e3, i.stress / 1e6, "o", ms=7, mfc="white", mec="black", zorder=5)
        # alternately left above and right below, so that neighbours do not overlap
        left = n % 2 == 1
        ax.annotate(f"{n}: {_short(i.feature)} ({i.mode})", (i.time * 1e3, i.stress / 1e6),
                    xytext=(-5, 6) if left else (6, -10), textcoords="offset points",
                    fontsize=6.5, ha="right" if left else "left")
    shown = drawn_links(c, math.inf)
    for k, lk in enumerate(shown):
        colour = "black" if lk.kind == "through-going" else PATH_COLOURS[k % len(PATH_COLOURS)]
        ax.plot(lk.time * 1e3, lk.stress / 1e6, "s", ms=6, color=colour, zorder=5)
    if math.isfinite(g.peak_time):
        ax.axvline(g.peak_time * 1e3, color="#d62728", lw=0.8, ls=":", label="peak")
    ax.set_xlabel("time [ms]")
    ax.set_ylabel("axial stress [MPa]")
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    ax.set_title("initiations (circles, numbered) and links (squares)", fontsize=9)


def coalescence_figure(ds: xr.Dataset, c: Coalescence) -> Figure:
    """One run: the pattern shortly after the peak with the features, initiations and
    links, and the time line."""
    fig = Figure(figsize=(11.5, 8.2), layout="constrained")
    ax2, ax = fig.subplots(1, 2, width_ratios=[1.25, 1.0])
    frame = c.stage_frames.get("after_peak", -1)
    t = c.stage_times.get("after_peak", c.graph.end_time)
    lc = draw_fracture_pattern(ax, ds, frame, threshold=1.0, title="", by_fragment=False)
    draw_features(ax, c)
    draw_links(ax, ds, c, frame, t)
    damage_type_colorbar(fig, lc, ax, ds)
    ax.set_title(textwrap.fill(f"{c.title}: broken joints shortly after the peak, the "
                               "linking paths formed by then and the initiations", 60),
                 fontsize=9)
    timeline(ax2, c)
    return fig


def coalescence_grid(runs: Sequence[tuple[str, Path]], title: str | None = None,
                     ncols: int | None = None, name: Callable[[str], str] = _short
                     ) -> tuple[Figure, dict[str, Coalescence]]:
    """The fracture pattern of every run shortly after its peak with the features, the
    initiations and the linking paths formed by then (the seed's Figs. 7-12 and 16-20).
    Returns the figure and each run's :class:`Coalescence` by label."""
    results: dict[str, Coalescence] = {}

    def draw(ax: Axes, label: str, ds: xr.Dataset) -> LineCollection:
        c = analyse(ds)
        results[label] = c
        frame = c.stage_frames.get("after_peak", -1)
        t = c.stage_times.get("after_peak", c.graph.end_time)
        lc = draw_fracture_pattern(ax, ds, frame, threshold=1.0, title=label,
                                   by_fragment=False)
        draw_features(ax, c, labels=False)
        draw_links(ax, ds, c, frame, t, fontsize=5.5, name=name)
        return lc

    fig = panel_grid(runs, draw, title or "Linking paths shortly after the peak", ncols,
                     panel=(2.6, 6.4))
    return fig, results


def stresses_vs_alpha(sweeps: Sequence[tuple[str, Sequence[tuple[float, Coalescence]]]],
                      title: str | None = None) -> Figure:
    """Initiation, coalescence and through-going failure stresses [MPa] against the flaw
    angle, with the peak, one panel per sweep (as Lee & Jeon report their experiments'
    initiation and coalescence stresses). Filled markers: before the peak; open: after
    it, on the softening branch."""
    fig = Figure(figsize=(5.2 * len(sweeps) + 0.5, 4.8), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, len(sweeps), squeeze=False)[0])
    kinds = (("first initiation at a flaw", "o", "#2ca02c", first_initiation),
             ("first direct flaw - flaw link (coalescence)", "s", "#d62728",
              lambda c: first_link(c, "flaw-flaw")),
             ("first flaw - boundary link", "^", "#9467bd",
              lambda c: first_link(c, "flaw-boundary")),
             ("through-going failure", "D", "#555555", lambda c: c.through_going()))
    for ax, (name, runs) in zip(axes, sweeps):
        a = np.array([r[0] for r in runs], dtype=float)
        ax.plot(a, [c.graph.peak_stress / 1e6 for _, c in runs], "k*-", ms=9, lw=1,
                label="peak")
        for label, marker, colour, fn in kinds:
            events = [fn(c) for _, c in runs]
            y = np.array([e.stress / 1e6 if e is not None else math.nan for e in events])
            after = np.array([e is not None and not e.before_peak for e in events])
            ax.plot(a, y, "-", color=colour, lw=1.3)
            ax.plot(a[~after], y[~after], marker, color=colour, ms=7, ls="none", label=label)
            ax.plot(a[after], y[after], marker, color=colour, mfc="white", ms=7, ls="none")
        ax.set_xlabel("flaw inclination angle \u03b1 [\u00b0]")
        ax.set_xticks(range(0, 91, 15))
        ax.set_ylabel("axial stress [MPa]")
        ax.set_ylim(bottom=0)
        ax.grid(alpha=0.3)
        ax.set_title(name, fontsize=9)
    handles, labels = axes[0].get_legend_handles_labels()
    handles.append(Line2D([], [], marker="o", color="#555555", mfc="white", ls="none"))
    labels.append("open marker: after the peak (softening branch)")
    fig.legend(handles, labels, fontsize=8, loc="outside lower center", ncols=3)
    fig.suptitle(title or "Initiation and coalescence stresses against \u03b1", fontsize=10)
    return fig


def first_initiation(c: Coalescence) -> Initiation | None:
    """The first initiation at any flaw feature (None without one)."""
    t = [i for i in c.initiations if i.joint >= 0]
    if not t:
        return None
    return min(t, key=lambda i: i.time)


def first_link(c: Coalescence, kind: str) -> Link | None:
    """The first direct link of ``kind`` (None without one)."""
    t = [lk for lk in c.links if lk.kind == kind and lk.linked and lk.route == "direct"]
    return min(t, key=lambda lk: lk.time) if t else None


__all__ = ["coalescence_figure", "coalescence_grid", "draw_features", "draw_links",
           "first_initiation", "first_link", "link_label", "stresses_vs_alpha", "timeline"]
