"""The ``sweep`` and ``report-sweep`` commands: a sweep run on dask, combined into
``sweep.nc``, and its figures.

Layout of a sweep folder ``DIR``::

    DIR/sweep.toml            the sweep file as given (a copy)
    DIR/<run name>/           one fdem run: case.toml, result.nc, summary.json, series.csv,
                              fdem.log, sweep_run.json
    DIR/sweep.nc              the combined results (fdem_analysis.sweeps.sweepdata)
    DIR/sweep_table.json      one row per run: status, error, wall time, peak
    DIR/sweep_table.csv       the same, with the summary numbers, as CSV
    DIR/figures/*.png         report-sweep's figures
"""

from __future__ import annotations

import csv
import math
import shutil
import sys
import time
import tomllib
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from ..core.ensemble import ensemble_stats
from ..core.digest import open_run, run_result
from ..fracture import coalescence_plots
from ..fracture.crackgraph import CrackGraphError
from ..plot import plots, sweepplots
from ..sweeps.runner import ClusterOptions, SweepLock, run_sweeps, write_table
from ..sweeps.sweepdata import SCALARS, combine, open_sweep, run_folder, write_sweep_nc
from ..sweeps.sweepfile import RunSpec, Sweep, SweepError, parse_axis
from . import coalescence_study

#: Figures of ``report-sweep``.
SWEEP_FIGURES = ("stress_strain.png", "peak_stress.png", "fracture_patterns.png",
                 "damage_shares.png", "progression.png")


def write_sweep_outputs(sweep: Sweep, records: Sequence[dict[str, Any]], out: Path) -> xr.Dataset:
    """``sweep.nc``, ``sweep_table.json`` and ``sweep_table.csv`` of a sweep in ``out``."""
    ds = combine(sweep, records, root=out)
    write_sweep_nc(ds, out / "sweep.nc")
    write_table(records, out / "sweep_table.json")
    dims = [a.name for a in sweep.axes]
    cols = ["run", *dims, "status", "stop_reason", *SCALARS, "error"]
    with open(out / "sweep_table.csv", "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(cols)
        flat = ds.stack(run=dims) if dims else ds.expand_dims("run")
        for k in range(flat.sizes["run"]):
            r = flat.isel(run=k)
            row = [str(r["run_name"].values.item())]
            row += [r[d].values.item() for d in dims]
            row += [str(r["status"].values.item()), str(r["stop_reason"].values.item())]
            for name in SCALARS:
                v = float(r[name].values)
                row.append("" if not math.isfinite(v) else repr(v))
            row.append(str(r["error"].values.item()))
            w.writerow(row)
    return ds


def failed_runs(records: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    return [r for r in records if r.get("status") != "done"]


def print_failures(records: Sequence[dict[str, Any]], stream: Any = None) -> None:
    stream = stream or sys.stderr
    bad = failed_runs(records)
    if not bad:
        return
    print(f"fdem_analysis sweep: {len(bad)} run(s) failed:", file=stream)
    for r in bad:
        print(f"  {r.get('sweep')}/{r.get('name')}: {r.get('error')}", file=stream)


def _base_named(doc: dict[str, Any]) -> dict[str, Any]:
    """A sweep file's data with its base case named by its file name alone: the same
    sweep whose cases folder moved (a study rebuilt from its digests in another clone) is
    the same sweep (each run's case text is still compared with the folder's)."""
    if isinstance(doc.get("base"), str):
        return {**doc, "base": Path(doc["base"]).name}
    return doc


def _same_sweep(a: str, b: str) -> bool:
    try:
        return _base_named(tomllib.loads(a)) == _base_named(tomllib.loads(b))
    except tomllib.TOMLDecodeError:
        return a == b


def extension(old: str, new: str) -> list[str] | None:
    """What ``new`` adds when it is the sweep ``old`` with more values on its axes (the
    same base, [set], axes and axis names; every old value kept), as "KEY: VALUES"
    texts; None when it is another sweep (or the same one)."""
    try:
        a, b = _base_named(tomllib.loads(old)), _base_named(tomllib.loads(new))
    except tomllib.TOMLDecodeError:
        return None
    if a == b or {k: v for k, v in a.items() if k != "axes"} != {
            k: v for k, v in b.items() if k != "axes"}:
        return None
    axes_a, axes_b = a.get("axes"), b.get("axes")
    if not isinstance(axes_a, dict) or not isinstance(axes_b, dict) or list(axes_a) != list(
            axes_b):
        return None
    added = []
    for key in axes_a:
        try:  # the sweep file's own axis parser: the default names, the checks
            pa = parse_axis(Path("old"), key, axes_a[key])
            pb = parse_axis(Path("new"), key, axes_b[key])
        except SweepError:
            return None
        if pa.name != pb.name or any(v not in pb.values for v in pa.values):
            return None
        more = [v for v in pb.values if v not in pa.values]
        if more:
            added.append(f"{key}: {', '.join(str(v) for v in more)}")
    return added or None


def prepare_folder(sweep: Sweep, out: Path) -> None:
    """Create ``out`` and keep a copy of the sweep file as ``out/sweep.toml`` (a sweep
    folder holds one sweep: a different sweep file there is refused, except the same
    sweep with more values on its axes, whose finished runs are kept)."""
    out.mkdir(parents=True, exist_ok=True)
    copy = out / "sweep.toml"
    text = sweep.file_text()
    if copy.is_file():
        held = copy.read_text(encoding="utf-8")
        if _same_sweep(held, text):
            return
        added = extension(held, text)
        if added is None:
            raise SweepError(f"{out} holds another sweep (its sweep.toml differs from "
                             f"{sweep.source} in more than added axis values): choose "
                             "another output folder")
        print(f"[sweep] {sweep.source} extends the sweep of {out} (added {'; '.join(added)}):"
              " its finished runs are kept", flush=True)
    copy.write_text(text, encoding="utf-8")


def run_sweep_command(sweep: Sweep, out: Path, opts: ClusterOptions, binary: str | None,
                      element_size: float | None, report: bool, dpi: int = 120) -> int:
    """``python -m fdem_analysis sweep``: run, combine, draw; the exit code."""
    t0 = time.time()
    with SweepLock(out):
        prepare_folder(sweep, out)
        records = run_sweeps([(sweep, out)], opts, binary=binary, element_size=element_size)
        write_sweep_outputs(sweep, records, out)
    print(f"[sweep] wrote {out / 'sweep.nc'} and {out / 'sweep_table.csv'} "
          f"({time.time() - t0:.0f} s in all)", flush=True)
    if report and any(r.get("status") == "done" for r in records):
        report_sweep(out, dpi=dpi)
    print_failures(records)
    return 1 if failed_runs(records) else 0


def _progression_run(ds: xr.Dataset) -> dict[str, int] | None:
    """Index of the run whose time progression is drawn: alpha = 45 (the seed's Figs. 6
    and 15) when the first axis is ``alpha_deg``, else the middle run of the first axis."""
    dims = list(ds["peak_axial_stress"].dims)
    if not dims:
        return {}
    d = dims[0]
    vals = np.asarray(ds[d].values)
    idx = len(vals) // 2
    if d == "alpha_deg" and np.issubdtype(vals.dtype, np.number) and np.any(vals == 45):
        idx = int(np.nonzero(vals == 45)[0][0])
    sel = {d: idx, **{e: 0 for e in dims[1:]}}
    if str(ds["status"].isel(sel).values.item()) != "done":
        done = np.nonzero(np.asarray(ds["status"].values == "done").ravel())[0]
        if not len(done):
            return None
        flat = np.unravel_index(int(done[0]), ds["status"].shape)
        sel = dict(zip(dims, (int(i) for i in flat)))
    return sel


def sweep_runs(ds: xr.Dataset, root: Path) -> list[tuple[str, Path]]:
    """(label, result.nc) of every run of a sweep, in the order of its points."""
    dims = list(ds["peak_axial_stress"].dims)
    out = []
    shape = ds["status"].shape
    for flat in range(int(np.prod(shape)) if shape else 1):
        idx = dict(zip(dims, (int(i) for i in np.unravel_index(flat, shape)))) if dims else {}
        label = ", ".join(
            (f"\u03b1 = {ds[d].values[i]}\u00b0" if d == "alpha_deg" else f"{d} = {ds[d].values[i]}")
            for d, i in idx.items()) or str(ds["run_name"].values.item())
        out.append((label, run_result(run_folder(ds, root, **idx))))
    return out


def report_sweep(folder: Path, out: Path | None = None, dpi: int = 120,
                 references: Sequence[sweepplots.Reference] = (),
                 stream: Any = None) -> dict[str, Path]:
    """The figures of the sweep in ``folder`` (its ``sweep.nc`` and runs) into
    ``out`` (default ``folder/figures``); returns name -> path."""
    stream = stream or sys.stdout
    out = out or folder / "figures"
    out.mkdir(parents=True, exist_ok=True)
    ds = open_sweep(folder / "sweep.nc")
    title = str(ds.attrs.get("sweep_title", ds.attrs.get("sweep_name", "")))
    written: dict[str, Path] = {}

    def save(name: str, fig: Any) -> None:
        written[name] = plots.save(fig, out / name, dpi=dpi)
        print(f"[report-sweep] {out / name}", file=stream, flush=True)

    save("stress_strain.png", sweepplots.stress_strain_curves(
        ds, title=f"Stress-strain curves: {title} (* = peak)"))
    save("peak_stress.png", sweepplots.peak_vs_axis(
        [(title, ds)], references, title=f"Peak axial stress: {title}"))
    runs = [(label, path) for label, path in sweep_runs(ds, folder)]
    save("fracture_patterns.png", sweepplots.fracture_grid(
        runs, title=f"{title}: broken joints shortly after the peak "
                    "(blue shear, orange tensile)"))
    save("damage_shares.png", sweepplots.damage_shares(ds))
    if sweepplots.REALISATION in ds.dims and len(ds.dims) > 1:
        # an ensemble of meshes: the statistics per configuration and the peaks with
        # their intervals

        st = ensemble_stats(ds, dim=sweepplots.REALISATION)
        st.to_netcdf(out / "ensemble.nc")
        print(f"[report-sweep] {out / 'ensemble.nc'}", file=stream, flush=True)
        written["ensemble.nc"] = out / "ensemble.nc"
        save("stress_strain_ensemble.png", sweepplots.stress_strain_band(
            ds, title=f"Stress-strain curves over {ds.sizes[sweepplots.REALISATION]} "
                      f"meshes: {title}\nmean and 95 % interval to the first peak; faint: "
                      "each mesh, * its peak"))
        save("damage_shares_ensemble.png", sweepplots.damage_shares_ensemble(ds))
        save("peak_stress_ensemble.png", sweepplots.peak_ensemble(
            ds, references=references,
            title=f"Peak axial stress over {ds.sizes[sweepplots.REALISATION]} meshes: "
                  f"{title}"))
    sel = _progression_run(ds)
    if sel is not None:
        path = run_result(run_folder(ds, folder, **sel))
        if path.is_file():
            with open_run(path) as run:
                save("progression.png", plots.damage_progression(run))
    _coalescence(ds, folder, out, runs, dpi, written, stream)
    return written


def _coalescence(ds: xr.Dataset, folder: Path, out: Path, runs: list[tuple[str, Path]],
                 dpi: int, written: dict[str, Path], stream: Any) -> None:
    """The coalescence of the sweep's runs into ``out``: with one axis ``alpha_deg`` (the
    seed's sweeps), ``COALESCENCE.md`` with its CSV tables, the grid
    ``<name>_coalescence.png`` and ``coalescence_stresses.png`` (and the seed's statements
    for the sweeps named ``single_flaw`` and ``double_flaw``); otherwise the grid of the
    linking paths, ``coalescence.png``."""
    done = [(label, path) for label, path in runs if path.is_file()]
    if not done:
        return
    dims = list(ds["peak_axial_stress"].dims)
    name = str(ds.attrs.get("sweep_name", "sweep"))
    try:
        if dims != ["alpha_deg"]:
            fig, _ = coalescence_plots.coalescence_grid(done, title="Linking paths shortly "
                                                                    "after the peak")
            written["coalescence.png"] = plots.save(fig, out / "coalescence.png", dpi=dpi)
            print(f"[report-sweep] {out / 'coalescence.png'}", file=stream, flush=True)
            return
        alphas = [float(a) for a, (_, p) in zip(ds["alpha_deg"].values, runs) if p.is_file()]
        study, figures, checks = coalescence_study.study_coalescence(
            {name: (alphas, done)}, out, dpi)
        if name not in ("single_flaw", "double_flaw"):
            checks = []
        path = coalescence_study.write_standalone(out, study, figures, checks, None,
                                                  figures_dir="")
    except CrackGraphError as e:  # a run without breaks: no coalescence to measure
        print(f"[report-sweep] no coalescence: {e}", file=stream, flush=True)
        return
    written["COALESCENCE.md"] = path
    for fig_name in figures:
        written[fig_name] = out / fig_name
    print(f"[report-sweep] {path}", file=stream, flush=True)


def copy_tree(src: Path, dst: Path) -> None:
    """Copy the files of ``src`` into ``dst`` (created), replacing what is there."""
    dst.mkdir(parents=True, exist_ok=True)
    for p in src.iterdir():
        if p.is_file():
            shutil.copy2(p, dst / p.name)


def run_cost(spec: RunSpec) -> float:
    """A run's relative cost for the order of submission: the specimen's area over h^3
    (triangles ~ area / h^2, steps ~ 1 / h)."""
    data = tomllib.loads(spec.case_text)
    g, h = data["geometry"], float(data["mesh"]["element_size"])
    if g.get("shape") == "disc":
        area = math.pi * float(g["radius"]) ** 2
    else:
        area = float(g["width"]) * float(g["height"])
    return area / h ** 3
