"""Mesh convergence of the Brazilian, UCS and 45-degree single-flaw tests:
``python -m fdem_analysis convergence -o DIR``.

Runs the sweeps ``cases/sweeps/convergence_brazilian.toml``, ``convergence_ucs.toml``
and ``convergence_flaw45.toml`` (the element size swept, the material the shipped
cases') on one dask cluster, the finest meshes first so that the longest runs do not
come last, then writes ``DIR/convergence.md`` (the table and the observed convergence),
``DIR/convergence.json`` and ``DIR/figures/convergence.png``. Resumable like a sweep.
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

from matplotlib.figure import Figure

from ..core import repo
from ..core.digest import open_run
from ..sweeps.runner import ClusterOptions, SweepLock, default_binary, run_sweeps
from ..sweeps.sweepfile import SweepError, load_sweep
from .study import (failed_runs, prepare_folder, print_failures, run_cost,
                    write_sweep_outputs)

#: (key, sweep file under cases/sweeps/, summary key of the measure, its label)
GROUPS = (
    ("brazilian", "convergence_brazilian.toml", "initiation_tensile_strength_pa",
     "Brazilian strength at crack initiation, k 2P_c/(pi D)"),
    ("ucs", "convergence_ucs.toml", "peak_axial_stress_pa", "UCS peak axial stress"),
    ("flaw45", "convergence_flaw45.toml", "peak_axial_stress_pa",
     "45-degree single flaw, peak axial stress"),
    ("brazilian_realizations", "convergence_brazilian_realizations.toml",
     "initiation_tensile_strength_pa", "Brazilian strength, mesh realisations"),
    ("flaw45_realizations", "convergence_flaw45_realizations.toml", "peak_axial_stress_pa",
     "45-degree single flaw, mesh realisations"),
)

#: a test's group -> the group whose runs are further meshes of its resolutions
REALIZATIONS = {"brazilian": "brazilian_realizations", "flaw45": "flaw45_realizations"}

#: the realisations tables' titles
REALIZATION_TITLES = {"brazilian": "Brazilian strength",
                      "flaw45": "45-degree single flaw, peak stress"}

#: a realisation belongs to the nominal h within this relative distance
REALIZATION_BAND = 0.04


def realization_stats(nominal: list[dict[str, Any]],
                      others: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """At each nominal h (runs ``nominal``) with at least one realisation among ``others``
    within :data:`REALIZATION_BAND`: the values of all its meshes, their mean, sample
    standard deviation (n - 1), minimum and maximum."""
    out = []
    for r in nominal:
        h = r["h_m"]
        members = [x for x in [r, *others] if x["value"] is not None
                   and abs(x["h_m"] / h - 1) <= REALIZATION_BAND]
        if len(members) < 2 or r["value"] is None:
            continue
        vals = [x["value"] for x in members]
        mean = sum(vals) / len(vals)
        std = math.sqrt(sum((v - mean) ** 2 for v in vals) / (len(vals) - 1))
        out.append({"h_m": h, "n": len(vals), "mean": mean, "std": std,
                    "min": min(vals), "max": max(vals),
                    "meshes": [{"h_m": x["h_m"], "value": x["value"],
                                "first_breaks": x.get("first_breaks")} for x in members]})
    return out


def observed(hs: list[float], values: list[float | None]) -> dict[str, Any]:
    """The convergence seen in ``values`` against ``hs`` (any order): the spread of the
    three finest about their mean, the change from each mesh to the next finer, and the
    observed order ``p = ln(d_coarse / d_fine) / ln(r)`` of the three finest when they
    converge monotonically with a constant refinement ratio ``r`` (else ``None``)."""
    pts = sorted((h, v) for h, v in zip(hs, values) if v is not None and math.isfinite(v))
    out: dict[str, Any] = {"changes": [], "order": None, "spread_finest3": None}
    for (h0, v0), (h1, v1) in zip(pts, pts[1:]):
        out["changes"].append({"from_h": h1, "to_h": h0, "relative": v0 / v1 - 1.0})
    if len(pts) >= 3:
        three = [v for _, v in pts[:3]]
        mean = sum(three) / 3
        out["spread_finest3"] = (max(three) - min(three)) / mean
        (h0, f0), (h1, f1), (h2, f2) = pts[:3]
        d_fine, d_coarse = f1 - f0, f2 - f1
        r1, r2 = h1 / h0, h2 / h1
        if d_fine * d_coarse > 0 and abs(r1 - r2) < 0.25 * r1 and abs(d_fine) > 0:
            r = math.sqrt(r1 * r2)
            out["order"] = math.log(d_coarse / d_fine) / math.log(r)
    return out


#: the loading region of the disc for :func:`first_breaks`: |y| > PLATEN_ZONE R
PLATEN_ZONE = 0.8


def first_breaks(folder: Path, summary: dict[str, Any], n: int = 10) -> dict[str, Any] | None:
    """Where a disc starts to break: the largest ``|y| / R`` of its first ``n`` break
    events (``R`` the radius; the disc's centre is the origin) and their mean damage
    type (1 tensile), from the run's ``result.nc``; ``None`` without events."""
    try:
        with open_run(folder) as ds:
            if "event_y" not in ds or ds.sizes.get("event", 0) == 0:
                return None
            r = float(ds.attrs["disc_radius_m"])
            y_all = ds["event_y"].values
            t_all = ds["event_time"].values
            y = y_all[:n]
            kind = ds["event_damage_type"].values[:n]
            t_init = summary.get("initiation_time_s")
            # breaks near the platens (|y| > PLATEN_ZONE R) up to the crack initiation
            near = abs(y_all) > PLATEN_ZONE * r
            if t_init is not None:
                near &= t_all <= float(t_init)
            return {"max_abs_y_over_r": float(abs(y).max() / r),
                    "first_abs_y_over_r": float(abs(y[0]) / r),
                    "mean_damage_type": float(kind.mean()), "events": int(len(y)),
                    "platen_breaks_before_initiation": int(near.sum())}
    except (OSError, KeyError, ValueError):
        return None


def _realization_table(g: dict[str, Any]) -> list[str]:
    """The realisations of one test: each nominal h's meshes, their mean and scatter."""
    stats = g["realizations"]
    what = REALIZATION_TITLES.get(g["key"], g["label"])
    # the first breaks are the Brazilian test's validity measure: a column only where measured
    with_breaks = any(m.get("first_breaks") for st in stats for m in st["meshes"])
    lines = ["", f"{what} over mesh realisations (the nominal "
             f"mesh and the meshes within {100 * REALIZATION_BAND:g} % of its h; each is "
             "another unstructured mesh of that resolution):", "",
             "| nominal h [mm] | meshes | values [MPa] (h [mm]) | mean [MPa] | std [MPa] | "
             "range [MPa] |" + (" first breaks |" if with_breaks else ""),
             "|---|---|---|---|---|---|" + ("---|" if with_breaks else "")]
    for st in stats:
        vals = ", ".join(f"{m['value'] / 1e6:.2f} ({m['h_m'] * 1e3:g})"
                         for m in sorted(st["meshes"], key=lambda m: m["h_m"]))
        fbs = [m["first_breaks"] for m in st["meshes"] if m.get("first_breaks")]
        where = (f"first at \\|y\\| <= {max(f['first_abs_y_over_r'] for f in fbs):.2f} R; "
                 f"{sum(f['platen_breaks_before_initiation'] for f in fbs)} at the platens "
                 "before the initiation" if fbs else "")
        lines.append(f"| {st['h_m'] * 1e3:g} | {st['n']} | {vals} | "
                     f"{st['mean'] / 1e6:.2f} | {st['std'] / 1e6:.2f} "
                     f"({100 * st['std'] / st['mean']:.1f} %) | "
                     f"{st['min'] / 1e6:.2f}-{st['max'] / 1e6:.2f} |"
                     + (f" {where} |" if with_breaks else ""))
    lines.append("")
    means = [st["mean"] for st in stats]
    if len(means) >= 2:
        m = sum(means) / len(means)
        hs = ", ".join(f"{st['h_m'] * 1e3:g}" for st in stats)
        lines.append(f"- The means at h = {hs} mm are within "
                     f"{100 * (max(means) - min(means)) / m:.1f} % of each other.")
    for st in stats:
        nominal = next((r for r in g["runs"] if r["h_m"] == st["h_m"]), None)
        coarser = [r for r in g["runs"] if r["h_m"] > st["h_m"] and r["value"] is not None]
        if nominal and coarser and st["n"] >= 2:
            c = min(coarser, key=lambda r: r["h_m"])
            lines.append(f"- At {st['h_m'] * 1e3:g} mm one mesh scatters by "
                         f"{100 * st['std'] / st['mean']:.1f} % (std, {st['n']} meshes; range "
                         f"{100 * (st['max'] - st['min']) / st['mean']:.1f} %), against the "
                         f"{100 * abs(nominal['value'] / c['value'] - 1):.1f} % change from "
                         f"{c['h_m'] * 1e3:g} mm.")
    return lines


def _table(groups: list[dict[str, Any]]) -> str:
    lines = ["| test | h [mm] | triangles | measure [MPa] | vs the finest | wall time [s] |",
             "|---|---|---|---|---|---|"]
    for g in groups:
        if g["key"] in REALIZATIONS.values():
            continue  # in the realisations tables below
        finest = next((r["value"] for r in g["runs"] if r["value"] is not None), None)
        for r in g["runs"]:
            v = r["value"]
            rel = (f"{100 * (v / finest - 1):+.1f} %" if v is not None and finest else "")
            fb = r.get("first_breaks")
            where = (f" (first break at \\|y\\| = {fb['first_abs_y_over_r']:.2f} R, first "
                     f"{fb['events']} within {fb['max_abs_y_over_r']:.2f} R, type "
                     f"{fb['mean_damage_type']:.2f}; "
                     f"{fb['platen_breaks_before_initiation']} at \\|y\\| > {PLATEN_ZONE:g} R "
                     "before the initiation)" if fb else "")
            lines.append(f"| {g['key']} | {r['h_m'] * 1e3:g} | {r['triangles'] or ''} | "
                         f"{'' if v is None else f'{v / 1e6:.2f}'}{where} | {rel} | "
                         f"{r['wall_time_s'] or 0:.0f} |")
    lines.append("")
    for g in groups:
        if g["key"] not in REALIZATIONS.values():
            lines.append(f"- {g['key']} ({g['label']}): {describe(g['observed'])}")
    for g in groups:
        if g.get("realizations"):
            lines += _realization_table(g)
    return "\n".join(lines) + "\n"


#: observed orders outside this range are reported as not asymptotic
ORDER_RANGE = (0.5, 6.0)


def describe(o: dict[str, Any]) -> str:
    """One sentence on :func:`observed`'s numbers: the spread of the three finest, the
    change of the last refinement, and the observed order only where the changes shrink
    steadily (an order in :data:`ORDER_RANGE`); a negative order (changes that grow as the
    mesh refines) or a huge one (a last change near zero) is not an asymptotic range."""
    sp, order, changes = o["spread_finest3"], o["order"], o["changes"]
    parts = []
    if sp is not None:
        parts.append(f"the three finest meshes within {100 * sp:.1f} % of each other")
    if changes:
        c = changes[0]
        parts.append(f"the last refinement ({c['from_h'] * 1e3:g} to {c['to_h'] * 1e3:g} mm) "
                     f"changed it by {100 * c['relative']:+.1f} %")
    if order is None:
        parts.append("no observed order (the three finest are not monotone, or their "
                     "refinement ratios differ)")
    elif ORDER_RANGE[0] <= order <= ORDER_RANGE[1]:
        parts.append(f"observed order {order:.2f}")
    elif order < 0:
        parts.append(f"no asymptotic order: the changes grow as the mesh refines "
                     f"(formal order {order:.2f})")
    else:
        parts.append(f"no asymptotic order: the last change is small against the one "
                     f"before (formal order {order:.2f})")
    return "; ".join(parts) + "."


def _figure(groups: list[dict[str, Any]], path: Path, dpi: int) -> None:
    by_key = {g["key"]: g for g in groups}
    groups = [g for g in groups if g["key"] not in REALIZATIONS.values()]
    fig = Figure(figsize=(4.2 * len(groups), 3.8), layout="constrained")
    axes = fig.subplots(1, len(groups), squeeze=False)[0]
    for ax, g in zip(axes, groups):
        pts = [(r["h_m"] * 1e3, r["value"] / 1e6) for r in g["runs"] if r["value"] is not None]
        if pts:
            hs, vs = zip(*pts)
            ax.plot(hs, vs, "o-", color="#1f77b4", label="nominal meshes")
        extra = by_key.get(REALIZATIONS.get(g["key"], ""))
        if extra is not None:
            more = [(r["h_m"] * 1e3, r["value"] / 1e6) for r in extra["runs"]
                    if r["value"] is not None]
            if more:
                ax.plot(*zip(*more), "o", color="#7f7f7f", ms=4, label="other realisations")
            for st in g.get("realizations") or []:
                ax.errorbar(st["h_m"] * 1e3, st["mean"] / 1e6, yerr=st["std"] / 1e6,
                            fmt="s", color="#2ca02c", capsize=4, ms=6,
                            label="mean +- std" if st is g["realizations"][0] else None)
        if g.get("target"):
            ax.axhline(g["target"] / 1e6, color="#d62728", ls="--", lw=1,
                       label=f"measured {g['target'] / 1e6:g} MPa")
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8)
        ax.set_xscale("log")
        ax.invert_xaxis()
        ax.set_xlabel("element size h [mm]")
        ax.set_ylabel("MPa")
        ax.set_title(g["label"], fontsize=9)
        ax.grid(alpha=0.3, which="both")
    fig.savefig(path, dpi=dpi)


#: the measured values (Lee & Jeon 2011, via the seed) drawn in the figure
TARGETS = {"brazilian": 9.2e6, "ucs": 209e6}


def parse_limits(items: list[str] | None) -> dict[str, float]:
    """The ``--min-element-size`` options: ``{test key: H}``, the key ``""`` for the
    options without ``TEST=`` (every test); a later option overrides an earlier one.
    Raises :class:`SweepError` naming a bad option."""
    keys = [g[0] for g in GROUPS]
    out: dict[str, float] = {}
    for item in items or []:
        key, _, text = item.rpartition("=")
        key = key.strip()
        if key and key not in keys:
            raise SweepError(f"--min-element-size {item}: unknown test {key!r} "
                             f"(one of {', '.join(keys)})")
        try:
            h = float(text)
        except ValueError:
            h = math.nan
        if not (math.isfinite(h) and h > 0):
            raise SweepError(f"--min-element-size {item}: the element size must be a "
                             "positive number of metres")
        out[key] = h
    return out


def main(args: argparse.Namespace, opts: ClusterOptions) -> int:
    """The ``convergence`` command; the exit code."""
    if getattr(args, "element_size", None) is not None:
        raise SweepError("convergence sweeps the element size itself: --element-size does "
                         "not apply (--min-element-size leaves out the finest meshes)")
    t0 = time.time()
    cases: Path = args.cases or repo.CASES
    out: Path = args.out
    limits = parse_limits(getattr(args, "min_element_size", None))
    sweeps = []
    for key, rel, measure, label in GROUPS:
        sweep = load_sweep(cases / "sweeps" / rel)
        limit = limits.get(key, limits.get(""))
        if limit is not None:
            # the meshes finer than the limit are left out (a shorter, coarser study)
            axis = sweep.axes[0]
            keep = tuple(v for v in axis.values if float(v) >= limit * (1 - 1e-9))
            sweep = replace(sweep, axes=[replace(axis, values=keep)])
        sweeps.append((key, sweep, out / key, measure, label))
    binary = args.fdem or default_binary()
    with SweepLock(out):
        for _, sweep, folder, _, _ in sweeps:
            prepare_folder(sweep, folder)
        records = run_sweeps([(s, f) for _, s, f, _, _ in sweeps], opts, binary=binary,
                             priority=run_cost)
        groups = []
        k = 0
        for key, sweep, folder, measure, label in sweeps:
            recs = records[k:k + len(sweep.points())]
            k += len(sweep.points())
            write_sweep_outputs(sweep, recs, folder)
            runs = []
            for coords, rec in zip(sweep.points(), recs):
                s = rec.get("summary") or {}
                first = (first_breaks(Path(rec["out"]), s) if key.startswith("brazilian")
                         and rec.get("status") == "done" else None)
                runs.append({"h_m": float(coords["h_m"]), "value": s.get(measure),
                             "triangles": s.get("triangles"), "steps": s.get("steps"),
                             "wall_time_s": rec.get("wall_time_s"),
                             "status": rec.get("status"),
                             "youngs_modulus_pa": s.get("youngs_modulus_pa"),
                             "energy_balance_error": s.get("energy_balance_error"),
                             "first_breaks": first})
            runs.sort(key=lambda r: r["h_m"])
            groups.append({"key": key, "label": label, "measure": measure,
                           "target": TARGETS.get(key), "runs": runs,
                           "observed": observed([r["h_m"] for r in runs],
                                                [r["value"] for r in runs])})
    by_key = {g["key"]: g for g in groups}
    for key, extra in REALIZATIONS.items():
        if key in by_key and extra in by_key:
            by_key[key]["realizations"] = realization_stats(by_key[key]["runs"],
                                                            by_key[extra]["runs"])
    wall = time.time() - t0
    (out / "figures").mkdir(parents=True, exist_ok=True)
    _figure(groups, out / "figures" / "convergence.png", args.dpi)
    run_wall = sum(r["wall_time_s"] or 0.0 for g in groups for r in g["runs"])
    text = (f"Mesh convergence (`python -m fdem_analysis convergence`; the runs took "
            f"{run_wall / 60:.0f} min in all, one after another, this invocation "
            f"{wall / 60:.0f} min; {opts.threads_per_run} thread(s) per run unless "
            "reused):\n\n"
            + _table(groups))
    (out / "convergence.md").write_text(text, encoding="utf-8")
    (out / "convergence.json").write_text(
        json.dumps({"wall_time_s": wall, "groups": groups}, indent=2) + "\n",
        encoding="utf-8")
    if args.publish is not None:
        args.publish.mkdir(parents=True, exist_ok=True)
        shutil.copy2(out / "convergence.md", args.publish / "convergence.md")
        shutil.copy2(out / "convergence.json", args.publish / "convergence.json")
        shutil.copy2(out / "figures" / "convergence.png", args.publish / "convergence.png")
    print(text)
    print_failures(records)
    return 1 if failed_runs(records) else 0
