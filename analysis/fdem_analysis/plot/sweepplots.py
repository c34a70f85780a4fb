"""Figures of a sweep (``sweep.nc`` and the runs' ``result.nc``), in the seed's manner.

* :func:`stress_strain_curves`: every run's stress-strain curve (the seed's Figs. 13, 21);
* :func:`peak_vs_axis`: peak stress against the first axis, several sweeps and reference
  values on one axes (Figs. 14, 22);
* :func:`fracture_grid`: the fracture pattern of every run shortly after its peak, one
  panel each (Figs. 7-12, 16-20);
* :func:`damage_shares`: the tensile / shear / mixed share of the broken joints against the
  first axis at the first breaks, the peak and the end.

The time progression (Figs. 6, 15) is :func:`fdem_analysis.plot.plots.damage_progression` of
one run.
"""

from __future__ import annotations

import itertools
import math
import textwrap
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import xarray as xr
from matplotlib import colormaps
from matplotlib.axes import Axes
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure

from ..core.ensemble import ensemble_stats
from ..core.digest import open_run
from ..core.io import DAMAGE_CLASSES, event_frames, frame_flags, n_frames
from ..core.summary import after_peak_frame, find_peak
from .plots import (CLASS_COLOURS, damage_type_colorbar, draw_fracture_pattern,
                    stress_strain_axes)

#: Axis labels of known sweep dimensions.
AXIS_LABELS = {"alpha_deg": "flaw inclination angle \u03b1 [\u00b0]"}


def axis_label(name: str) -> str:
    return AXIS_LABELS.get(name, name)


def _first_dim(ds: xr.Dataset) -> str | None:
    dims = [d for d in ds["peak_axial_stress"].dims]
    return dims[0] if dims else None


def _lines(ds: xr.Dataset) -> list[tuple[str, xr.Dataset]]:
    """One 1-D slice per combination of the axes after the first, with a label."""
    dims = list(ds["peak_axial_stress"].dims)
    if len(dims) <= 1:
        return [("", ds)]
    rest = dims[1:]
    out = []
    for combo in itertools.product(*(range(ds.sizes[d]) for d in rest)):
        sel = dict(zip(rest, combo))
        part = ds.isel(sel)
        label = ", ".join(f"{d} = {part[d].values.item()}" for d in rest)
        out.append((label, part))
    return out


def stress_strain_curves(ds: xr.Dataset, title: str | None = None,
                         reference: tuple[str, np.ndarray, np.ndarray] | None = None) -> Figure:
    """The stress-strain curve of every run of a sweep, coloured by the first axis, each
    peak marked; ``reference`` = (label, strain, stress) draws one more curve in grey."""
    fig = Figure(figsize=(7.5, 5), layout="constrained")
    ax = fig.add_subplot()
    dim = _first_dim(ds)
    strain = np.asarray(ds["strain"].values) * 100
    cmap = colormaps["viridis"]
    if reference is not None:
        label, e, s = reference
        ax.plot(np.asarray(e) * 100, np.asarray(s) / 1e6, color="#888888", lw=1.2, ls="--",
                label=label)
    for suffix, part in _lines(ds):
        n = part.sizes[dim] if dim else 1
        for k in range(n):
            run = part.isel({dim: k}) if dim else part
            curve = np.asarray(run["axial_stress"].values, dtype=float)
            if not np.isfinite(curve).any():
                continue
            value = run[dim].values.item() if dim else ""
            colour = cmap(k / max(n - 1, 1))
            name = f"{dim} = {value}" if dim else str(run["run_name"].values.item())
            if suffix:
                name += f" ({suffix})"
            ax.plot(strain, curve / 1e6, color=colour, lw=1.3, label=name)
            peak = float(run["peak_axial_stress"].values)
            if math.isfinite(peak):
                ax.plot(float(run["axial_strain_at_peak"].values) * 100, peak / 1e6, "*",
                        ms=9, color=colour, mec="black", mew=0.4)
    stress_strain_axes(ax)
    ax.set_title(title or f"Stress-strain curves: {ds.attrs.get('sweep_title', '')} (* = peak)",
                 fontsize=10)
    return fig


@dataclass
class Reference:
    """Reference values on :func:`peak_vs_axis`: points (``x`` given) or a horizontal line
    (``x`` None), e.g. the seed's quoted numbers."""

    label: str
    y: Sequence[float]
    x: Sequence[float] | None = None
    style: str = "--"
    colour: str = "#555555"


def _draw_references(ax: Axes, references: Sequence[Reference]) -> None:
    """``references`` on a stress axis in MPa: a horizontal line (``x`` None) or points."""
    for ref in references:
        if ref.x is None:
            ax.axhline(ref.y[0] / 1e6, color=ref.colour, ls=ref.style, lw=1.2,
                       label=f"{ref.label} ({ref.y[0] / 1e6:.1f} MPa)")
        else:
            ax.plot(np.asarray(ref.x, dtype=float), np.asarray(ref.y, dtype=float) / 1e6,
                    ls="none" if ref.style == "none" else ref.style, marker="x", ms=9,
                    mew=2, color=ref.colour, label=ref.label)


def _alpha_ticks(ax: Axes) -> None:
    """A flaw-angle axis: 0-90 degrees in steps of 15."""
    ax.set_xlim(-5, 95)
    ax.set_xticks(range(0, 91, 15))


def peak_vs_axis(
    sweeps: Sequence[tuple[str, xr.Dataset]],
    references: Sequence[Reference] = (),
    title: str | None = None,
) -> Figure:
    """Peak axial stress [MPa] against the first axis of each sweep (one line per sweep and
    combination of its other axes), with ``references``; values annotated."""
    fig = Figure(figsize=(7.5, 5.6), layout="constrained")
    ax = fig.add_subplot()
    markers = itertools.cycle("os^Dv<>")
    xlabel = None
    for name, ds in sweeps:
        dim = _first_dim(ds)
        if dim is None:
            continue
        xlabel = xlabel or axis_label(dim)
        for suffix, part in _lines(ds):
            x = np.asarray(part[dim].values, dtype=float)
            y = np.asarray(part["peak_axial_stress"].values, dtype=float) / 1e6
            label = f"{name} ({suffix})" if suffix else name
            (line,) = ax.plot(x, y, marker=next(markers), ms=7, lw=1.4, label=label)
            for xi, yi in zip(x, y):
                if math.isfinite(yi):
                    ax.annotate(f"{yi:.0f}", (xi, yi), xytext=(0, 7),
                                textcoords="offset points", ha="center", fontsize=8,
                                color=line.get_color())
    _draw_references(ax, references)
    ax.set_xlabel(xlabel or "")
    if xlabel == axis_label("alpha_deg"):
        _alpha_ticks(ax)
    ax.set_ylabel("peak axial stress [MPa]")
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    # below the axes: inside, it hides points and their values (the double flaw's at 15
    # degrees, under the seed's references)
    fig.legend(fontsize=8, loc="outside lower center", ncols=2)
    ax.set_title(title or "Peak axial stress", fontsize=10)
    return fig


#: The dimension of a sweep's mesh realisations (`"mesh.seed" = { name = "realisation",
#: ... }`): the ensemble figures and statistics are taken along it.
REALISATION = "realisation"


def peak_ensemble(ds: xr.Dataset, dim: str = REALISATION, variable: str = "peak_axial_stress",
                  references: Sequence[Reference] = (), title: str | None = None) -> Figure:
    """``variable`` [MPa] against the sweep's first other axis: every mesh's value faint,
    the mean with its 95 % interval (Student t over the realisations), one line per
    combination of the remaining axes, with ``references``."""
    fig = Figure(figsize=(7.5, 5.6), layout="constrained")
    ax = fig.add_subplot()
    others = [d for d in ds[variable].dims if d != dim]
    if dim not in ds.dims or not others:
        ax.text(0.5, 0.5, f"no {dim} axis with another axis beside it", ha="center",
                transform=ax.transAxes)
        return fig
    x_dim = others[0]
    st = ensemble_stats(ds[[variable]], dim=dim)
    rest = others[1:]
    groups = [{}] if not rest else [
        dict(zip(rest, combo)) for combo in itertools.product(*(ds[d].values for d in rest))]
    markers = itertools.cycle("os^Dv<>")
    for sel in groups:
        part, stp = ds.sel(sel), st.sel(sel)
        x = np.asarray(part[x_dim].values, dtype=float)
        vals = np.asarray(part[variable].transpose(x_dim, dim).values, dtype=float) / 1e6
        label = ", ".join(f"{k} = {v}" for k, v in sel.items())
        mean = np.asarray(stp[f"{variable}_mean"].values, dtype=float) / 1e6
        lo = np.asarray(stp[f"{variable}_low"].values, dtype=float) / 1e6
        hi = np.asarray(stp[f"{variable}_high"].values, dtype=float) / 1e6
        n = np.asarray(stp[f"{variable}_n"].values, dtype=float)
        (line,) = ax.plot(x, mean, marker=next(markers), ms=7, lw=1.4,
                          label=f"{label}: mean and 95 % interval" if label
                          else "mean and 95 % interval")
        ax.vlines(x, lo, hi, color=line.get_color(), lw=2.5, alpha=0.6)
        # each mesh beside its mean's bar, spread a little along x so none hides another
        step = 0.012 * (np.ptp(x) if len(x) > 1 and np.ptp(x) > 0 else 1.0)
        for j in range(vals.shape[1]):
            ax.plot(x + step * (j + 1), vals[:, j], ls="none", marker=".", ms=6,
                    color=line.get_color(), alpha=0.45,
                    label="each mesh" if j == 0 and sel == groups[0] else None)
        for xi, mi, ni in zip(x, mean, n):
            if math.isfinite(mi):
                ax.annotate(f"{mi:.0f} (N={ni:.0f})", (xi, mi), xytext=(-7, -3),
                            textcoords="offset points", fontsize=7, ha="right",
                            color=line.get_color())
    _draw_references(ax, references)
    ax.set_xlabel(axis_label(x_dim))
    if x_dim == "alpha_deg":
        _alpha_ticks(ax)
    ax.set_ylabel("peak axial stress [MPa]" if variable == "peak_axial_stress"
                  else f"{axis_label(variable)} [MPa]")
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    fig.legend(fontsize=8, loc="outside lower center", ncols=2)
    ax.set_title(title or f"Peak axial stress over {ds.sizes[dim]} meshes", fontsize=10)
    return fig


def stress_strain_band(ds: xr.Dataset, dim: str = REALISATION,
                       title: str | None = None) -> Figure:
    """The stress-strain curves of an ensemble (seed Figs. 13 and 21 with their
    uncertainty): per value of the sweep's first other axis, the mean curve over the
    realisations with its 95 % t interval as a band up to the first of the meshes'
    peaks (beyond it a mean mixes broken and unbroken meshes), every mesh's own curve
    faint and its peak starred."""
    fig = Figure(figsize=(7.5, 5), layout="constrained")
    ax = fig.add_subplot()
    curves = ds["axial_stress"]
    others = [d for d in curves.dims if d not in (dim, "strain")]
    strain = np.asarray(ds["strain"].values) * 100
    if dim not in curves.dims or not others:
        ax.text(0.5, 0.5, f"no {dim} axis with another axis beside it", ha="center",
                transform=ax.transAxes)
        return fig
    x_dim = others[0]
    sel_rest = {d: 0 for d in others[1:]}
    part = curves.isel(sel_rest)
    peak_strain = ds["axial_strain_at_peak"].isel(sel_rest)
    peak_stress = ds["peak_axial_stress"].isel(sel_rest)
    st = ensemble_stats(part.to_dataset(name="axial_stress"), dim=dim)
    cmap = colormaps["viridis"]
    n_x = part.sizes[x_dim]
    n_mesh = part.sizes[dim]
    for k in range(n_x):
        colour = cmap(k / max(n_x - 1, 1))
        value = part[x_dim].values[k]
        runs = np.asarray(part.isel({x_dim: k}).transpose(dim, "strain").values, dtype=float)
        for run in runs:
            ax.plot(strain, run / 1e6, color=colour, lw=0.6, alpha=0.3)
        stk = st.isel({x_dim: k})
        # the pre-peak branch of every mesh: a mean across a peak would mix meshes that
        # have broken with meshes that have not
        peaks = np.asarray(peak_strain.isel({x_dim: k}).values, dtype=float)
        first_peak = np.nanmin(peaks) * 100 if np.isfinite(peaks).any() else -1.0
        every = (np.asarray(stk["axial_stress_n"].values) == n_mesh) & (strain <= first_peak)
        ax.plot(peaks * 100, np.asarray(peak_stress.isel({x_dim: k}).values, dtype=float) / 1e6,
                "*", ms=8, color=colour, mec="black", mew=0.4, alpha=0.8)
        mean = np.where(every, stk["axial_stress_mean"].values, np.nan) / 1e6
        lo = np.where(every, stk["axial_stress_low"].values, np.nan) / 1e6
        hi = np.where(every, stk["axial_stress_high"].values, np.nan) / 1e6
        ax.fill_between(strain, lo, hi, color=colour, alpha=0.3, lw=0)
        ax.plot(strain, mean, color=colour, lw=1.6,
                label=f"{axis_label(x_dim)} = {value}: mean of {n_mesh} meshes")
    stress_strain_axes(ax)
    ax.set_title(title or "Stress-strain curves over the meshes\nmean and 95 % interval to "
                          "the first peak; faint: each mesh, * its peak", fontsize=10)
    return fig


def panel_grid(
    runs: Sequence[tuple[str, Path]],
    draw: Callable[[Axes, str, xr.Dataset], LineCollection],
    title: str,
    ncols: int | None = None,
    panel: tuple[float, float] = (2.3, 4.6),
) -> Figure:
    """One panel per run (label, result.nc), ``ncols`` (at most 7) to a row: ``draw(ax,
    label, ds)`` draws a run's pattern and returns its joints' collection, for the shared
    damage-type colour bar; a run without its file gets a note."""
    n = len(runs)
    ncols = ncols or min(n, 7)
    nrows = max(1, math.ceil(n / ncols))
    fig = Figure(figsize=(panel[0] * ncols + 1.2, panel[1] * nrows + 0.6),
                 layout="constrained")
    axes = np.atleast_1d(fig.subplots(nrows, ncols, squeeze=False).ravel())
    lc = None
    last_attrs = None
    for ax, (label, path) in zip(axes, runs):
        if not Path(path).is_file():
            ax.text(0.5, 0.5, f"{label}\n(no result)", ha="center", va="center",
                    transform=ax.transAxes)
            ax.set_axis_off()
            continue
        with open_run(path) as ds:
            lc = draw(ax, label, ds)
            ax.title.set_fontsize(8)
            ax.set_xlabel("")
            ax.set_ylabel("")
            ax.tick_params(labelsize=6)
            last_attrs = ds.attrs.copy()
    for ax in axes[n:]:
        ax.set_axis_off()
    if lc is not None and last_attrs is not None:
        damage_type_colorbar(fig, lc, axes[:n], xr.Dataset(attrs=last_attrs))
    fig.suptitle(textwrap.fill(title, max(30, int(fig.get_figwidth() * 11))), fontsize=10)
    return fig


def fracture_grid(
    runs: Sequence[tuple[str, Path]],
    threshold: float = 1.0,
    ncols: int | None = None,
    title: str | None = None,
    frame: int | str | None = None,
) -> Figure:
    """The fracture pattern of every run in one grid: broken joints (``threshold = 1``)
    coloured by damage type, blue shear to orange tensile, flaws black, on the deformed
    mesh at the frame shortly after the peak (:func:`after_peak_frame`) unless ``frame``
    is given. ``runs`` = (label, result.nc)."""

    def draw(ax: Axes, label: str, ds: xr.Dataset) -> LineCollection:
        i = after_peak_frame(ds) if frame is None else frame
        ds_i = i if isinstance(i, int) else 0
        k = int(ds["frame_series_index"].values[ds_i]) if isinstance(i, int) else 0
        stress = float(ds["axial_stress"].values[k]) / 1e6
        peak = find_peak(ds)
        ratio = stress / (peak.stress / 1e6) * 100 if peak and peak.stress > 0 else math.nan
        flags = [f for f in frame_flags(ds)[ds_i] if f != "regular"]
        sel_note = f"{stress:.0f} MPa ({ratio:.0f} % of peak)"
        return draw_fracture_pattern(
            ax, ds, i, threshold=threshold,
            title=f"{label}\n{sel_note}" + (f"\n{', '.join(flags)}" if flags else ""))

    what = "broken joints" if threshold >= 1.0 else f"damage \u2265 {threshold:g}"
    return panel_grid(runs, draw, title or f"Fracture patterns shortly after the peak ({what})",
                      ncols)


def damage_shares(ds: xr.Dataset, title: str | None = None) -> Figure:
    """Share of tensile, shear and mixed joints among the broken ones against the first
    axis, one panel per stage (first breaks, peak, end)."""
    stages = [str(s) for s in ds["stage"].values]
    fig = Figure(figsize=(4.0 * len(stages) + 0.5, 4.2), layout="constrained")
    axes = fig.subplots(1, len(stages), sharey=True, squeeze=False)[0]
    dim = _first_dim(ds)
    counts = ds["broken_by_stage"]
    names = {"first_breaks": "first breaks", "peak": "at the peak", "end": "at the end"}
    comment = str(counts.attrs.get("comment", ""))
    for ax, st in zip(axes, stages):
        for suffix, part in _lines(ds):
            c = part["broken_by_stage"].sel(stage=st)
            total = c.sum("damage_class")
            x = np.asarray(part[dim].values, dtype=float) if dim else np.zeros(1)
            for cls in DAMAGE_CLASSES:
                share = np.asarray((c.sel(damage_class=cls) / total.where(total > 0)).values,
                                   dtype=float) * 100
                ax.plot(x, np.atleast_1d(share), marker="o", color=CLASS_COLOURS[cls],
                        ls="-" if not suffix else "--", label=f"{cls}" + (
                            f" ({suffix})" if suffix else ""))
        n_total = np.asarray(counts.sel(stage=st).sum("damage_class").values).ravel()
        finite = n_total[np.isfinite(n_total)]
        rng = f"{int(finite.min())}-{int(finite.max())}" if finite.size else "?"
        ax.set_title(f"{names.get(st, st)} ({rng} broken joints)", fontsize=9)
        ax.set_xlabel(axis_label(dim) if dim else "")
        if dim == "alpha_deg":
            ax.set_xticks(range(0, 91, 15))
        ax.set_ylim(0, 100)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("share of broken joints [%]")
    axes[0].legend(fontsize=8)
    fig.suptitle((title or f"Damage type of the broken joints: {ds.attrs.get('sweep_title', '')}")
                 + (f"\n{comment}" if comment else ""), fontsize=9)
    return fig


def damage_shares_ensemble(ds: xr.Dataset, dim: str = REALISATION,
                           title: str | None = None) -> Figure:
    """:func:`damage_shares` over an ensemble: each run's tensile, shear and mixed share
    of its broken joints, then per value of the first other axis the mean share with its
    95 % t interval over the realisations, one panel per stage."""
    stages = [str(s) for s in ds["stage"].values]
    fig = Figure(figsize=(4.0 * len(stages) + 0.5, 4.2), layout="constrained")
    axes = fig.subplots(1, len(stages), sharey=True, squeeze=False)[0]
    counts = ds["broken_by_stage"]
    others = [d for d in counts.dims if d not in (dim, "stage", "damage_class")]
    if dim not in counts.dims or not others:
        axes[0].text(0.5, 0.5, f"no {dim} axis with another axis beside it", ha="center",
                     transform=axes[0].transAxes)
        return fig
    x_dim = others[0]
    rest = {d: 0 for d in others[1:]}
    counts = counts.isel(rest)
    total = counts.sum("damage_class")
    shares = (counts / total.where(total > 0)) * 100
    st = ensemble_stats(shares.to_dataset(name="share"), dim=dim)
    x = np.asarray(counts[x_dim].values, dtype=float)
    names = {"first_breaks": "first breaks", "peak": "at the peak", "end": "at the end"}
    n_mesh = counts.sizes[dim]
    for ax, stage in zip(axes, stages):
        for cls in DAMAGE_CLASSES:
            pick = {"stage": stage, "damage_class": cls}
            mean = np.asarray(st["share_mean"].sel(pick).values, dtype=float)
            lo = np.asarray(st["share_low"].sel(pick).values, dtype=float)
            hi = np.asarray(st["share_high"].sel(pick).values, dtype=float)
            colour = CLASS_COLOURS[cls]
            ax.plot(x, mean, marker="o", color=colour, label=cls)
            ax.fill_between(x, np.clip(lo, 0, 100), np.clip(hi, 0, 100), color=colour,
                            alpha=0.2, lw=0)
            each = np.asarray(shares.sel(pick).transpose(x_dim, dim).values, dtype=float)
            for j in range(each.shape[1]):
                ax.plot(x, each[:, j], ls="none", marker=".", ms=4, color=colour, alpha=0.4)
        ax.set_title(f"{names.get(stage, stage)}", fontsize=9)
        ax.set_xlabel(axis_label(x_dim))
        if x_dim == "alpha_deg":
            _alpha_ticks(ax)
        ax.set_ylim(0, 100)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("share of broken joints [%]")
    axes[0].legend(fontsize=8)
    fig.suptitle(title or f"Damage type of the broken joints over {n_mesh} meshes: mean, "
                          "95 % interval (band) and each mesh (dots)", fontsize=9)
    return fig


__all__ = [
    "REALISATION",
    "Reference",
    "after_peak_frame",
    "damage_shares",
    "damage_shares_ensemble",
    "peak_ensemble",
    "stress_strain_band",
    "fracture_grid",
    "panel_grid",
    "peak_vs_axis",
    "stress_strain_curves",
]
