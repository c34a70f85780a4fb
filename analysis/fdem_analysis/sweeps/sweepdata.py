"""The results of a sweep combined with xarray: ``sweep.nc``.

One variable per summary number along the sweep's axes (peak stress, strain at peak,
modulus, broken joints and crack lengths by type, wall time, ...), the broken joints by
damage-type class at three stages (the first breaks, the peak, the end), and every run's
stress-strain curve on one common strain axis (NaN past a run's last sample). Runs that
failed are NaN (``status`` and ``error`` say why). See :func:`combine`.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from ..core.digest import open_run, run_result
from ..core.io import DAMAGE_CLASSES, has
from ..core.summary import find_peak, summary
from .sweepfile import Sweep, format_value

#: The stages of :func:`stage_counts`.
STAGES: tuple[str, ...] = ("first_breaks", "peak", "end")
#: How many of the first break events make the ``first_breaks`` stage.
FIRST_BREAKS = 20
#: Points of the common strain axis.
N_STRAIN = 501

#: Scalar variables of ``sweep.nc``: name -> (units, long name).
SCALARS: dict[str, tuple[str, str]] = {
    "peak_axial_stress": ("Pa", "peak axial stress (platen force / width)"),
    "axial_strain_at_peak": ("1", "axial strain at the peak"),
    "peak_time": ("s", "simulated time of the peak"),
    "youngs_modulus": ("Pa", "secant modulus between 20 % and 50 % of the peak"),
    "tensile_strength": ("Pa", "Brazilian 2P/(pi D) at the peak (discs)"),
    "first_break_stress": ("Pa", "axial stress when the first joint broke"),
    "first_break_strain": ("1", "axial strain when the first joint broke"),
    "broken_tensile": ("1", "broken joints, tensile class, at the end"),
    "broken_shear": ("1", "broken joints, shear class, at the end"),
    "broken_mixed": ("1", "broken joints, mixed class, at the end"),
    "damaged_joints": ("1", "joints with damage >= 0.1 at the end"),
    "crack_length_tensile": ("m", "length of broken joints, tensile class, at the end"),
    "crack_length_shear": ("m", "length of broken joints, shear class, at the end"),
    "crack_length_mixed": ("m", "length of broken joints, mixed class, at the end"),
    "fragments": ("1", "fragments at the end"),
    "end_axial_strain": ("1", "axial strain at the last sample"),
    "end_time": ("s", "simulated time at the last sample"),
    "energy_balance_error": ("1", "relative energy balance error at the end"),
    "triangles": ("1", "triangles of the mesh"),
    "joints": ("1", "joints of the mesh"),
    "steps": ("1", "solver steps"),
    "dt": ("s", "time step"),
    "wall_time": ("s", "wall time of the run (fdem run)"),
    "triangle_steps_per_second": ("s-1", "solver speed of the run"),
}


def stage_counts(ds: xr.Dataset, first: int = FIRST_BREAKS) -> dict[str, dict[str, int]]:
    """Broken joints by class (tensile, shear, mixed) at three stages: the first ``first``
    break events (fewer if the run had fewer), the peak sample and the last sample."""
    out: dict[str, dict[str, int]] = {}
    if has(ds, "event_class") and ds.sizes.get("event", 0) > 0:
        cls = np.asarray(ds["event_class"].values[:first]).astype(int)
        out["first_breaks"] = {c: int((cls == k).sum()) for k, c in enumerate(DAMAGE_CLASSES)}
    else:
        out["first_breaks"] = {c: 0 for c in DAMAGE_CLASSES}
    peak = find_peak(ds)
    n = int(ds.sizes.get("series_time", 0))
    for stage, i in (("peak", peak.index if peak else None), ("end", n - 1 if n else None)):
        out[stage] = {c: (int(ds[f"broken_{c}"].values[i]) if i is not None else 0)
                      for c in DAMAGE_CLASSES}
    return out


def _last(ds: xr.Dataset, name: str) -> float:
    if not has(ds, name) or ds.sizes.get("series_time", 0) == 0:
        return math.nan
    return float(ds[name].values[-1])


def run_metrics(result: Path, record: dict[str, Any] | None = None) -> dict[str, Any]:
    """The numbers of one finished run, from its ``result.nc`` and its sweep record."""
    rec = record or {}
    rust = rec.get("summary") or {}
    with open_run(result) as ds:
        s = summary(ds)
        strain = np.asarray(ds["axial_strain"].values, dtype=float)
        stress = np.asarray(ds["axial_stress"].values, dtype=float)
        total = sum(np.asarray(ds[f"broken_{c}"].values, dtype=np.int64)
                    for c in DAMAGE_CLASSES)
        hit = np.nonzero(total > 0)[0]
        fb = int(hit[0]) if len(hit) else None
        m = {
            "peak_axial_stress": s["peak_axial_stress_pa"],
            "axial_strain_at_peak": s["axial_strain_at_peak"],
            "peak_time": s["peak_time_s"],
            "youngs_modulus": s["youngs_modulus_pa"],
            "tensile_strength": s["tensile_strength_pa"],
            "first_break_stress": float(stress[fb]) if fb is not None else math.nan,
            "first_break_strain": float(strain[fb]) if fb is not None else math.nan,
            "broken_tensile": s["broken_joints"]["tensile"],
            "broken_shear": s["broken_joints"]["shear"],
            "broken_mixed": s["broken_joints"]["mixed"],
            "damaged_joints": s["damaged_joints"],
            "crack_length_tensile": _last(ds, "crack_length_tensile"),
            "crack_length_shear": _last(ds, "crack_length_shear"),
            "crack_length_mixed": _last(ds, "crack_length_mixed"),
            "fragments": s["fragments"],
            "end_axial_strain": float(strain[-1]) if len(strain) else math.nan,
            "end_time": s["end_time_s"],
            "energy_balance_error": rust.get("energy_balance_error", s["energy_balance_error"]),
            "triangles": s["triangles"],
            "joints": s["joints"],
            "steps": rust.get("steps", s["steps"]),
            "dt": s["dt_s"],
            "wall_time": rust.get("wall_time_s", rec.get("wall_time_s")),
            "triangle_steps_per_second": rust.get("triangle_steps_per_second"),
        }
        stages = stage_counts(ds)
        stop_reason = s["stop_reason"]
    return {"metrics": m, "stages": stages, "strain": strain, "stress": stress,
            "stop_reason": stop_reason}


def _relative(path: Path, root: Path | None) -> str:
    if root is None:
        return str(path)
    try:
        return str(path.resolve().relative_to(root.resolve()))
    except ValueError:
        return str(path)


def run_folder(ds: xr.Dataset, root: Path, **index: int) -> Path:
    """The folder of one run of a ``sweep.nc`` opened from ``root``."""
    rel = Path(str(ds["run_folder"].isel(index).values.item()))
    return rel if rel.is_absolute() else root / rel


def _num(v: Any) -> float:
    try:
        f = float(v)
    except (TypeError, ValueError):
        return math.nan
    return f


def _coord(values: Sequence[Any]) -> np.ndarray:
    vals = list(values)
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in vals):
        return np.asarray(vals, dtype=float if any(isinstance(v, float) for v in vals)
                          else np.int64)
    return np.asarray([format_value(v) for v in vals], dtype=object)


def combine(sweep: Sweep, records: Sequence[dict[str, Any]], root: Path | None = None,
            n_strain: int = N_STRAIN, first_breaks: int = FIRST_BREAKS) -> xr.Dataset:
    """``sweep.nc`` of ``sweep`` from its run records (as :func:`run_sweeps` returns them,
    in the order of :meth:`Sweep.points`); ``run_folder`` is relative to ``root`` (the
    folder of ``sweep.nc``) where the run lies under it."""
    dims = tuple(a.name for a in sweep.axes)
    shape = sweep.shape
    points = sweep.points()
    if len(records) != len(points):
        raise ValueError(f"{len(records)} records for the {len(points)} runs of {sweep.name}")
    scal = {k: np.full(shape, np.nan) for k in SCALARS}
    stage = np.full(shape + (len(STAGES), len(DAMAGE_CLASSES)), np.nan)
    status = np.empty(shape, dtype=object)
    error = np.empty(shape, dtype=object)
    stop = np.empty(shape, dtype=object)
    names = np.empty(shape, dtype=object)
    folders = np.empty(shape, dtype=object)
    curves: list[tuple[tuple[int, ...], np.ndarray, np.ndarray]] = []
    for flat, (coords, rec) in enumerate(zip(points, records)):
        idx = np.unravel_index(flat, shape) if shape else ()
        names[idx] = rec.get("name") or sweep.run_name(coords)
        folders[idx] = _relative(Path(rec.get("out") or ""), root)
        status[idx] = rec.get("status", "missing")
        error[idx] = rec.get("error") or ""
        stop[idx] = ""
        result = run_result(Path(rec.get("out") or ""))
        if rec.get("status") != "done" or not result.is_file():
            if rec.get("status") == "done":
                status[idx] = "failed"
                error[idx] = f"{result}: no result.nc and no digest"
            if rec.get("wall_time_s") is not None:
                scal["wall_time"][idx] = _num(rec.get("wall_time_s"))
            continue
        m = run_metrics(result, rec)
        for k, v in m["metrics"].items():
            scal[k][idx] = _num(v)
        for i, st in enumerate(STAGES):
            for j, c in enumerate(DAMAGE_CLASSES):
                stage[idx + (i, j)] = m["stages"][st][c]
        stop[idx] = m["stop_reason"] or ""
        curves.append((idx, m["strain"], m["stress"]))
    top = max((float(np.nanmax(e)) for _, e, _ in curves if len(e)), default=0.0)
    strain_axis = np.linspace(0.0, top if top > 0 else 1e-3, n_strain)
    curve = np.full(shape + (n_strain,), np.nan)
    for idx, e, s in curves:
        ok = np.isfinite(e) & np.isfinite(s)
        e, s = e[ok], s[ok]
        if len(e) < 2:
            continue
        # the platen only advances, so strain does not decrease; keep the first sample of
        # any repeated strain so that np.interp sees an increasing abscissa
        keep = np.concatenate([[True], np.diff(e) > 0])
        e, s = e[keep], s[keep]
        inside = (strain_axis >= e[0]) & (strain_axis <= e[-1])
        row = np.full(n_strain, np.nan)
        row[inside] = np.interp(strain_axis[inside], e, s)
        curve[idx] = row
    coords_xr: dict[str, Any] = {a.name: (a.name, _coord(a.values), {"case_key": a.key})
                                 for a in sweep.axes}
    coords_xr["stage"] = ("stage", np.asarray(STAGES, dtype=object))
    coords_xr["damage_class"] = ("damage_class", np.asarray(DAMAGE_CLASSES, dtype=object))
    coords_xr["strain"] = ("strain", strain_axis,
                           {"units": "1", "long_name": "axial strain (common axis)"})
    data: dict[str, Any] = {}
    for k, (units, long_name) in SCALARS.items():
        data[k] = (dims, scal[k], {"units": units, "long_name": long_name})
    data["broken_by_stage"] = (dims + ("stage", "damage_class"), stage, {
        "units": "1",
        "long_name": "broken joints by damage-type class at each stage",
        "comment": f"first_breaks = the first {first_breaks} break events (fewer if the run "
                   "had fewer); peak = the sample of the peak stress; end = the last sample",
    })
    data["axial_stress"] = (dims + ("strain",), curve, {
        "units": "Pa", "long_name": "axial stress on the common strain axis",
        "comment": "linear interpolation of the run's series; NaN outside the run"})
    data["status"] = (dims, status, {"long_name": "done or failed"})
    data["error"] = (dims, error, {"long_name": "why the run failed (empty when done)"})
    data["stop_reason"] = (dims, stop, {"long_name": "the run's stop_reason"})
    data["run_name"] = (dims, names, {"long_name": "the run's folder name"})
    data["run_folder"] = (dims, folders, {"long_name": "the run's folder"})
    ds = xr.Dataset(data, coords=coords_xr)
    ds.attrs.update({
        "title": f"fdem sweep {sweep.name}: {sweep.title}",
        "sweep_name": sweep.name,
        "sweep_title": sweep.title,
        "sweep_file": str(sweep.source),
        "base_case": str(sweep.base),
        "axes_json": json.dumps([{"key": a.key, "name": a.name, "values": list(a.values)}
                                 for a in sweep.axes]),
        "set_json": json.dumps(sweep.fixed),
        "runs": len(points),
        "runs_done": int(sum(1 for r in records if r.get("status") == "done")),
        "Conventions": "CF-1.11",
    })
    return ds


def write_sweep_nc(ds: xr.Dataset, path: Path) -> Path:
    """Write ``ds`` (from :func:`combine`) to ``path`` (NetCDF-4), replacing it atomically."""
    tmp = path.with_name(path.name + ".tmp")
    enc = {k: {"dtype": str} for k, v in ds.variables.items() if v.dtype == object}
    ds.to_netcdf(tmp, engine="netcdf4", encoding=enc)
    tmp.replace(path)
    return path


def open_sweep(path: Path | str) -> xr.Dataset:
    """Open a ``sweep.nc`` (loaded into memory, the file closed)."""
    with xr.open_dataset(path, engine="netcdf4") as ds:
        return ds.load()
