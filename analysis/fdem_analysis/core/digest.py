"""Run digests: a finished run kept as a few small files that a study can commit.

A 1 mm run's ``result.nc`` is 10-30 MB, too big to commit, and the run folders of a study
of hours do not outlast the machine they ran on. The *digest* of a run folder is what
the study's reports read from that run, in about 100 KB:

* ``case.toml``, ``summary.json`` and (when a sweep ran it) ``sweep_run.json``, as the
  run wrote them;
* ``digest.nc``, which holds

  - the global attributes of ``result.nc`` (the case, the model's numbers, the summary);
  - the scalar series the reports read, every sample, at full precision:
    ``series_time``, the platen's displacement, velocity and friction, ``axial_force``,
    the broken joints and crack lengths by class, ``damaged_joints``, ``fragments`` and
    ``series_steps``. ``axial_stress`` and ``axial_strain`` are the force over the
    specimen's width and the displacement over its height: they are recomputed (when
    that gives the run's own bits, which writing checks; else they are stored). The
    energies are kept at the samples of the frames and at the last sample (NaN between):
    the summary's energy balance reads the last;
  - the break-event catalogue, whole;
  - the time, kind and series sample of every field frame;
  - the joint fields (damage, damage type, broken, break time) at the *kept frames*
    (the first, the event frames, the frame shortly after the peak, the last), without
    loss: a joint that is intact and undamaged is not stored; a broken joint is stored
    once, with its break time, damage and type, which hold from its break on; an
    intact damaged joint is stored at each kept frame;
  - with ``fields="frames"``, the fields the pattern figures draw (node displacement,
    maximum principal stress, fragment) at every kept frame, as the run wrote them
    (its ``output.precision``); with ``fields="none"``, only at the first frame;
  - the fingerprints: the mesh's (:func:`mesh_fingerprint`), the case's (SHA-256 of
    ``case.toml``) and the commit of the solver that ran it.

The mesh is not stored: :func:`open_digest` regenerates it from ``case.toml`` (``fdem
mesh --netcdf``) and refuses, by name, a digest whose mesh no longer matches its
fingerprint. It returns a dataset laid out as ``result.nc``: the frames are all there,
the fields hold NaN at the frames the digest did not keep, and the fields no report reads
(velocities, the stress tensor, the face crack fields) are absent.

:func:`run_result` is the file a report reads for a run folder: ``result.nc`` if the run
is there, else its ``digest.nc``; :func:`fdem_analysis.core.io.open_result` opens either.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import shutil
import subprocess
import tempfile
import time
import zlib
from pathlib import Path
from collections.abc import Sequence
from typing import Any, Literal

import numpy as np
import xarray as xr

from . import repo
from .io import PathLike, event_frames, has, open_result
from .summary import after_peak_frame

#: The digest's file name in a run (or digest) folder.
DIGEST = "digest.npz"
#: The files of a digest folder besides :data:`DIGEST` (``sweep_run.json`` when a sweep
#: ran the run).
TEXT_FILES = ("case.toml", "summary.json", "sweep_run.json")
#: The format tag of ``digest.nc``.
FORMAT = "fdem-run-digest-1"
#: Series kept as they are.
SERIES = ("series_time", "platen_displacement", "platen_velocity", "platen_friction",
          "axial_force", "broken_tensile", "broken_shear", "broken_mixed", "damaged_joints",
          "fragments", "crack_length_tensile", "crack_length_shear", "crack_length_mixed",
          "series_steps")
#: Series recomputed from others: name -> (numerator, the attribute it is divided by).
DERIVED = {"axial_stress": ("axial_force", "specimen_width_m"),
           "axial_strain": ("platen_displacement", "specimen_height_m")}
#: Series kept at the frames' samples and the last sample only (the summary reads their
#: last values; the energy figure of one run is drawn at the frames).
SAMPLED = ("kinetic_energy", "elastic_energy", "fracture_energy", "joint_coupling_energy",
           "contact_residual_energy", "friction_energy", "damping_energy", "external_work")
#: The joint fields kept without loss at the kept frames.
JOINT_FIELDS = ("joint_damage", "joint_damage_type", "joint_broken", "joint_break_time")
#: The fields the pattern figures draw, at the figure frames.
FIGURE_FIELDS = ("node_ux", "node_uy", "stress_max_principal", "fragment_id")
#: The static mesh variables (regenerated, never stored).
MESH_VARS = ("mesh", "joints", "node_x", "node_y", "face_x", "face_y", "face_nodes",
             "face_area", "joint_x", "joint_y", "joint_nodes", "joint_nodes_b",
             "joint_faces", "joint_length")
#: The arrays the mesh fingerprint is taken over.
FINGERPRINT_VARS = ("node_x", "node_y", "face_nodes", "joint_nodes", "joint_nodes_b",
                    "joint_faces")
#: The step of the stored node displacements [m]: 1 um, a two-hundredth of a pixel of
#: the pattern figures (a 60 mm specimen across about 300 pixels).
DISPLACEMENT_STEP = 1e-6
#: The step of the stored maximum principal stress [Pa]: 10 kPa, a thousandth of the
#: colour scale of the progression figure (tens of MPa).
STRESS_STEP = 1e4
#: The figure fields stored in steps, with their steps.
FIGURE_STEPS = {"node_ux": DISPLACEMENT_STEP, "node_uy": DISPLACEMENT_STEP,
                "stress_max_principal": STRESS_STEP}

Fields = Literal["frames", "after_peak", "none"]


class DigestError(Exception):
    """A digest cannot be written or read, or no longer matches its case or mesh."""


def run_result(folder: Path) -> Path:
    """The file a report reads for the run in ``folder``: ``result.nc`` when it is there,
    else the folder's digest (``digest.nc``); ``folder/result.nc`` (which does not exist)
    when it has neither."""
    full = folder / "result.nc"
    if full.is_file():
        return full
    dig = folder / DIGEST
    return dig if dig.is_file() else full


def is_digest(path: Path) -> bool:
    return Path(path).name == DIGEST


def mesh_fingerprint(ds: xr.Dataset) -> str:
    """SHA-256 over the mesh's node coordinates and its face and joint connectivity."""
    h = hashlib.sha256()
    for name in FINGERPRINT_VARS:
        a = np.asarray(ds[name].values)
        a = a.astype("<f8") if a.dtype.kind == "f" else a.astype("<i8")
        h.update(f"{name}{a.shape}".encode())
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()


def text_fingerprint(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def kept_frames(ds: xr.Dataset) -> list[int]:
    """The frames a digest keeps the joint fields of: the first, the event frames, the
    frame shortly after the peak and the last."""
    n = int(ds.sizes.get("time", 0))
    if n == 0:
        return []
    return sorted({0, n - 1, after_peak_frame(ds), *event_frames(ds).values()})


def figure_frames(ds: xr.Dataset, frames: list[int], fields: Fields) -> list[int]:
    """The frames whose figure fields a digest keeps: every kept frame (``"frames"``),
    the first and the one shortly after the peak (``"after_peak"``), or the first alone
    (``"none"``: the reference figures draw it)."""
    if fields not in ("frames", "after_peak", "none"):
        raise DigestError(f"fields must be frames, after_peak or none, not {fields!r}")
    if not frames or fields == "frames":
        return frames
    if fields == "after_peak":
        return sorted({frames[0], after_peak_frame(ds)})
    return frames[:1]


def _series_part(ds: xr.Dataset) -> tuple[dict[str, Any], list[str]]:
    """The stored series and the names of the series recomputed at reading."""
    data: dict[str, Any] = {}
    for name in SERIES:
        if has(ds, name):
            data[name] = ds[name].variable.copy()
    n = int(ds.sizes.get("series_time", 0))
    if n:
        idx = np.asarray(ds["frame_series_index"].values) if has(ds, "frame_series_index") \
            else np.zeros(0, np.int64)
        at = np.unique(np.concatenate([idx.astype(np.int64), [n - 1]]))
        data["sampled_index"] = xr.Variable(("sampled",), at.astype(np.int32))
        for name in SAMPLED:
            if has(ds, name):
                v = ds[name]
                data[f"sampled_{name}"] = xr.Variable(("sampled",), np.asarray(v.values)[at],
                                                      v.attrs)
    derived = []
    for name, (num, attr) in DERIVED.items():
        if not has(ds, name):
            continue
        den = float(ds.attrs.get(attr, math.nan))
        src = np.asarray(ds[num].values) if has(ds, num) else None
        if src is not None and math.isfinite(den) and den != 0 and np.array_equal(
                src / den, np.asarray(ds[name].values), equal_nan=True):
            derived.append(name)
        else:
            data[name] = ds[name].variable.copy()
    return data, derived


def _background_type(ds: xr.Dataset, frames: list[int]) -> float:
    """The damage type of an undamaged joint (the most common value among them)."""
    k = frames[0]
    d = np.asarray(ds["joint_damage"].isel(time=k).values)
    ty = np.asarray(ds["joint_damage_type"].isel(time=k).values)
    quiet = ty[(d == 0) & np.isfinite(ty)]
    if quiet.size == 0:
        return 0.5
    vals, counts = np.unique(quiet, return_counts=True)
    return float(vals[np.argmax(counts)])


def _joint_frame(ds: xr.Dataset, k: int) -> dict[str, np.ndarray]:
    return {n: np.asarray(ds[n].isel(time=k).values) for n in JOINT_FIELDS}


def _active(f: dict[str, np.ndarray], bg_type: float) -> np.ndarray:
    """Joints differing from an intact undamaged joint (damage 0, the background type,
    not broken, no break time)."""
    ty = f["joint_damage_type"]
    same_type = (ty == bg_type) | (np.isnan(ty) & math.isnan(bg_type))
    return ((f["joint_damage"] != 0) | ~same_type | (f["joint_broken"] != 0)
            | ~np.isnan(f["joint_break_time"].astype(float)))


def _rebuild_joints(n_joint: int, dtypes: dict[str, np.dtype], bg: tuple[float, float],
                    t: float, broken: dict[str, np.ndarray] | None,
                    entries: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The joint fields of one frame at time ``t``: the background (damage and type
    ``bg`` of an intact joint: NaN where the digest does not keep them), the broken joints
    of ``broken`` that broke by ``t``, then the frame's ``entries``."""
    out = {
        "joint_damage": np.full(n_joint, bg[0], dtypes["joint_damage"]),
        "joint_damage_type": np.full(n_joint, bg[1], dtypes["joint_damage_type"]),
        "joint_broken": np.zeros(n_joint, dtypes["joint_broken"]),
        "joint_break_time": np.full(n_joint, np.nan, dtypes["joint_break_time"]),
    }
    if broken is not None:
        by_now = broken["time"] <= t
        j = broken["joint"][by_now]
        out["joint_damage"][j] = broken["damage"][by_now]
        out["joint_damage_type"][j] = broken["type"][by_now]
        out["joint_broken"][j] = 1
        out["joint_break_time"][j] = broken["time"][by_now]
    j = entries["joint"]
    for name, key in (("joint_damage", "damage"), ("joint_damage_type", "type"),
                      ("joint_broken", "broken"), ("joint_break_time", "break_time")):
        out[name][j] = entries[key]
    return out


def _same_joints(got: dict[str, np.ndarray], f: dict[str, np.ndarray]) -> bool:
    """Whether the rebuilt joint fields ``got`` are the run's ``f`` wherever ``got`` is
    not NaN (the intact joints' damage and type where the digest does not keep them)."""
    for n in JOINT_FIELDS:
        a, b = np.asarray(got[n]), np.asarray(f[n])
        if n in ("joint_damage", "joint_damage_type"):
            known = ~np.isnan(a.astype(float)) | (np.asarray(f["joint_broken"]) == 1)
            a, b = a[known], b[known]
        if not np.array_equal(a, b, equal_nan=True):
            return False
    return True


def _broken_set(ds: xr.Dataset, last: dict[str, np.ndarray]) -> tuple[dict[str, Any], bool]:
    """The broken joints at the last frame (joint, break time, damage, type), and whether
    the break-event catalogue gives them (then the digest does not store them again)."""
    jb = np.nonzero(last["joint_broken"] == 1)[0]
    broken = {"joint": jb.astype(np.int32), "time": last["joint_break_time"][jb],
              "damage": last["joint_damage"][jb], "type": last["joint_damage_type"][jb]}
    if not has(ds, "event_joint", "event_time", "event_damage_type"):
        return broken, False
    ej = np.asarray(ds["event_joint"].values, np.int64)
    _, first = np.unique(ej, return_index=True)
    ev = _from_events(ds, np.sort(first), last["joint_damage"].dtype,
                      last["joint_damage_type"].dtype, last["joint_break_time"].dtype)
    order = np.argsort(ev["joint"], kind="stable")
    same = (np.array_equal(ev["joint"][order], jb)
            and all(np.array_equal(ev[k][order], broken[k]) for k in ("time", "damage", "type")))
    return broken, bool(same)


def _from_events(ds: xr.Dataset, rows: np.ndarray, d_dt: np.dtype, t_dt: np.dtype,
                 bt_dt: np.dtype) -> dict[str, np.ndarray]:
    """The broken set from the event catalogue's ``rows`` (each joint's first event)."""
    return {"joint": np.asarray(ds["event_joint"].values, np.int64)[rows].astype(np.int32),
            "time": np.asarray(ds["event_time"].values)[rows].astype(bt_dt),
            "damage": np.ones(len(rows), d_dt),
            "type": np.asarray(ds["event_damage_type"].values)[rows].astype(t_dt)}


def _joint_part(ds: xr.Dataset, frames: list[int], intact: bool
                ) -> tuple[dict[str, Any], dict[str, Any]]:
    """The joint fields at ``frames`` in the digest's sparse form (variables, attrs);
    ``intact``: also the damage and type of the intact joints (the progression figure
    draws those of damage >= 0.1), else NaN."""
    if not frames or not all(has(ds, n) for n in JOINT_FIELDS):
        return {}, {"digest_joint_fields": 0}
    n_joint = int(ds.sizes["n_joint"])
    dtypes = {n: ds[n].dtype for n in JOINT_FIELDS}
    bg = (0.0, _background_type(ds, frames)) if intact else (math.nan, math.nan)
    times = np.asarray(ds["time"].values, dtype=float)
    broken, from_events = _broken_set(ds, _joint_frame(ds, frames[-1]))
    cols: dict[str, list[np.ndarray]] = {k: [] for k in
                                         ("frame", "joint", "damage", "type", "broken",
                                          "break_time")}
    explicit = np.zeros(len(frames), np.int8)
    for pos, k in enumerate(frames):
        f = _joint_frame(ds, k)
        act = _active(f, bg[1]) if intact else np.zeros(n_joint, bool)
        sel = act & (f["joint_broken"] != 1)
        ent = {"joint": np.nonzero(sel)[0], "damage": f["joint_damage"][sel],
               "type": f["joint_damage_type"][sel], "broken": f["joint_broken"][sel],
               "break_time": f["joint_break_time"][sel]}
        if not _same_joints(_rebuild_joints(n_joint, dtypes, bg, times[k], broken, ent), f):
            # a frame the broken set cannot give: every joint that differs from the
            # background, stored as it is
            explicit[pos] = 1
            sel = _active(f, bg[1]) if intact else (f["joint_broken"] != 0) | ~np.isnan(
                f["joint_break_time"].astype(float))
            ent = {"joint": np.nonzero(sel)[0], "damage": f["joint_damage"][sel],
                   "type": f["joint_damage_type"][sel], "broken": f["joint_broken"][sel],
                   "break_time": f["joint_break_time"][sel]}
        cols["frame"].append(np.full(len(ent["joint"]), pos, np.int32))
        for key in ("joint", "damage", "type", "broken", "break_time"):
            cols[key].append(np.asarray(ent[key]))
    cat = {k: np.concatenate(v) for k, v in cols.items()}
    data: dict[str, Any] = {
        "kept_frame": ("kept", np.asarray(frames, np.int32)),
        "kept_explicit": ("kept", explicit),
        "entry_frame": ("entry", cat["frame"]),
        "entry_joint": ("entry", cat["joint"].astype(np.int32)),
        "entry_damage": ("entry", cat["damage"].astype(dtypes["joint_damage"])),
        "entry_type": ("entry", cat["type"].astype(dtypes["joint_damage_type"])),
        "entry_broken": ("entry", cat["broken"].astype(dtypes["joint_broken"])),
        "entry_break_time": ("entry", cat["break_time"].astype(dtypes["joint_break_time"])),
    }
    if not from_events:
        data.update({"broken_joint": ("broken", broken["joint"]),
                     "broken_time": ("broken", broken["time"]),
                     "broken_damage": ("broken", broken["damage"]),
                     "broken_type": ("broken", broken["type"])})
    attrs = {"digest_joint_fields": 1, "digest_background_damage": bg[0],
             "digest_background_damage_type": bg[1], "digest_intact_damage": int(intact),
             "digest_broken_from_events": int(from_events),
             "digest_joint_dtypes": json.dumps({n: str(d) for n, d in dtypes.items()})}
    return data, attrs


def vertices(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The mesh vertex of each node of the split mesh (the nodes at one reference
    position), numbered in the order of their first node, and each vertex's first node."""
    _, first, inv = np.unique(np.stack([x, y], axis=1), axis=0, return_index=True,
                              return_inverse=True)
    order = np.argsort(first, kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    return rank[np.asarray(inv).ravel()], first[order]


def _int32(q: np.ndarray, what: str) -> np.ndarray:
    if q.size and (q.min() < -2**31 or q.max() >= 2**31):
        raise DigestError(f"{what}: too large for the digest's steps")
    return q.astype(np.int32)


def _figure_part(ds: xr.Dataset, frames: list[int], stress: bool) -> dict[str, Any]:
    """The figure fields at ``frames``: node displacements in steps of
    :data:`DISPLACEMENT_STEP`, as each vertex's value (differenced along the vertices) and
    each node's offset from the vertex's first node, rounded on its own (zero but across
    an opened joint: within a step of the run's); with ``stress``, the maximum principal
    stress in steps of :data:`STRESS_STEP`, differenced along the faces; the fragment of
    each face, differenced, exactly."""
    data: dict[str, Any] = {"field_frame": ("fields", np.asarray(frames, np.int32))}
    if not frames:
        return data
    vid, first = vertices(np.asarray(ds["node_x"].values), np.asarray(ds["node_y"].values))
    for name in ("node_ux", "node_uy"):
        if not has(ds, name):
            continue
        u = np.asarray(ds[name].isel(time=frames).values, dtype=np.float64)
        if not np.all(np.isfinite(u)):
            raise DigestError(f"{name}: not finite at a figure frame")
        base = np.rint(u[:, first] / DISPLACEMENT_STEP).astype(np.int64)
        off = np.rint((u - u[:, first][:, vid]) / DISPLACEMENT_STEP).astype(np.int64)
        data[f"field_{name}_vertex"] = (("fields", "vertex"),
                                        _int32(np.diff(base, axis=1, prepend=0), name))
        data[f"field_{name}_offset"] = (("fields", "n_node"), _int32(off, name))
    for name, step in (("stress_max_principal", STRESS_STEP), ("fragment_id", 1.0)):
        if not has(ds, name) or (name == "stress_max_principal" and not stress):
            continue
        v = np.asarray(ds[name].isel(time=frames).values, dtype=np.float64)
        if not np.all(np.isfinite(v)):
            raise DigestError(f"{name}: not finite at a figure frame")
        q = np.rint(v / step).astype(np.int64)
        data[f"field_{name}"] = (("fields", "n_face"),
                                 _int32(np.diff(q, axis=1, prepend=0), name))
    return data


def _figure_fields(d: xr.Dataset, mesh: xr.Dataset, specs: dict[str, Any],
                   sizes: dict[str, int]) -> dict[str, Any]:
    """The figure fields of a digest on all frames (NaN where it has none)."""
    frames = [int(k) for k in d["field_frame"].values] if "field_frame" in d else []
    out: dict[str, Any] = {}
    if not frames:
        return out
    vid, _ = vertices(np.asarray(mesh["node_x"].values), np.asarray(mesh["node_y"].values))
    for name in FIGURE_FIELDS:
        if name not in specs:
            continue
        if name in ("node_ux", "node_uy"):
            if f"field_{name}_vertex" not in d:
                continue
            base = np.cumsum(np.asarray(d[f"field_{name}_vertex"].values, np.int64), axis=1)
            q = base[:, vid] + np.asarray(d[f"field_{name}_offset"].values, np.int64)
            vals = q * DISPLACEMENT_STEP
        else:
            if f"field_{name}" not in d:
                continue
            q = np.cumsum(np.asarray(d[f"field_{name}"].values, np.int64), axis=1)
            vals = q * (STRESS_STEP if name == "stress_max_principal" else 1)
        arr = _field(specs[name], sizes)
        arr[frames] = vals
        out[name] = xr.Variable(tuple(specs[name]["dims"]), arr, specs[name]["attrs"])
    return out


def _var_attrs(ds: xr.Dataset) -> dict[str, Any]:
    """Each kept variable's attributes and dtype (the sparse ones are rebuilt with them)."""
    out = {}
    for name in (*JOINT_FIELDS, *FIGURE_FIELDS, *DERIVED, "time", "frame_kind",
                 "frame_series_index"):
        if has(ds, name):
            out[name] = {"dtype": str(ds[name].dtype), "dims": list(ds[name].dims),
                         "attrs": {k: _jsonable(v) for k, v in ds[name].attrs.items()}}
    return out


def _jsonable(v: Any) -> Any:
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, np.generic):
        return v.item()
    return v


def run_solver_commit(folder: Path) -> str:
    """The commit of the solver a run was computed with: its ``sweep_run.json``'s
    ``solver_commit``, else ``$FDEM_SOLVER_COMMIT``, else ``unknown``."""
    try:
        rec = json.loads((folder / "sweep_run.json").read_text(encoding="utf-8"))
        if rec.get("solver_commit"):
            return str(rec["solver_commit"])
    except (OSError, ValueError):
        pass
    return os.environ.get("FDEM_SOLVER_COMMIT", "unknown")


def progression_alpha(alphas: Sequence[float]) -> float | None:
    """The flaw angle whose run the ensemble report draws the progression of: 45 degrees
    when the sweep has it, else its middle value (``ensemble_report._flaw_figures``)."""
    a = [float(x) for x in alphas]
    if not a:
        return None
    return 45.0 if 45.0 in a else a[len(a) // 2]


def digest_fields(coords: dict[str, Any], alphas: Sequence[float] | None = None) -> Fields:
    """The figure fields a sweep run's digest keeps, from the run's coordinates and the
    sweep's flaw angles ``alphas`` (its ``alpha_deg`` axis), as the reports draw them:
    every kept frame (the progression too) for a run of no ensemble (no
    ``realisation``) and for the first mesh's run at :func:`progression_alpha`; the
    pattern shortly after the peak for the first mesh's other runs (the fracture-pattern
    grids, Figs. 4-5); none on the other meshes (the reports read their numbers only)."""
    r = coords.get("realisation")
    if r is None:
        return "frames"
    if int(r) != 1:
        return "none"
    a = coords.get("alpha_deg")
    if a is None:
        return "after_peak"
    return "frames" if float(a) == progression_alpha(alphas or [45.0]) else "after_peak"


def write_digest(folder: Path, dest: Path | None = None, fields: Fields = "frames",
                 commit: str | None = None, check: bool = True,
                 fdem: str | None = None) -> Path:
    """Write the digest of the finished run in ``folder`` into ``dest`` (default: the
    run folder itself, beside ``result.nc``); returns the path of ``digest.nc``. With
    ``check`` (the default), the digest is read back (mesh regenerated) and every value
    it holds compared with the run's: a digest that would not give the run's numbers is
    never left behind."""
    folder, dest = Path(folder), Path(dest or folder)
    src = folder / "result.nc"
    case = folder / "case.toml"
    if not src.is_file() or not case.is_file() or not (folder / "summary.json").is_file():
        raise DigestError(f"{folder}: not a finished run (needs result.nc, case.toml and "
                          "summary.json)")
    dest.mkdir(parents=True, exist_ok=True)
    for name in TEXT_FILES:
        if (folder / name).is_file() and dest.resolve() != folder.resolve():
            shutil.copy2(folder / name, dest / name)
    with open_result(src) as ds:
        frames = kept_frames(ds)
        series, derived = _series_part(ds)
        joints, jattrs = _joint_part(ds, frames, intact=fields == "frames")
        figs = _figure_part(ds, figure_frames(ds, frames, fields), stress=fields == "frames")
        data: dict[str, Any] = {**series, **joints, **figs}
        for name in ("time", "frame_kind", "frame_series_index"):
            if has(ds, name):
                data[f"frame_{name}" if name == "time" else name] = ds[name].variable.copy()
        for name in ds.data_vars:
            if ds[name].dims == ("event",):
                data[name] = ds[name].variable.copy()
        out = xr.Dataset(data)
        out.attrs = dict(ds.attrs)
        out.attrs.update(jattrs)
        out.attrs.update({
            "digest_format": FORMAT,
            "digest_mesh_sha256": mesh_fingerprint(ds),
            "digest_case_sha256": text_fingerprint(case.read_text(encoding="utf-8")),
            "digest_solver_commit": commit or run_solver_commit(folder),
            "digest_fields": fields,
            "digest_derived_series": json.dumps(derived),
            "digest_variables": json.dumps(_var_attrs(ds)),
            "digest_sizes": json.dumps({k: int(v) for k, v in ds.sizes.items()}),
            "digest_created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        })
        target = dest / DIGEST
        tmp = target.with_name(target.name + ".tmp")
        save(tmp, out)
        os.replace(tmp, target)
        if check:
            compare(ds, open_digest(target, fdem), frames)
    return target


def compare(full: xr.Dataset, dig: xr.Dataset, frames: list[int]) -> None:
    """Raise :class:`DigestError` naming the first variable where ``dig`` differs from
    the run ``full`` at what it holds: every series and event value, the mesh, the joint
    fields at the kept ``frames`` and the figure fields at the digest's figure frames."""
    field_frames = list(dig.attrs.get("digest_field_frames", []))
    for name in dig.variables:
        if name not in full.variables:
            raise DigestError(f"the digest has {name!r}, which the run has not")
        a, b = full[name], dig[name]
        if "time" in a.dims and a.dims != ("time",):
            sel = frames if name in JOINT_FIELDS else field_frames
            a, b = a.isel(time=sel), b.isel(time=sel)
        if name in SAMPLED:
            at = np.nonzero(np.isfinite(np.asarray(b.values, dtype=float)))[0]
            a, b = a.isel(series_time=at), b.isel(series_time=at)
        va, vb = np.asarray(a.values), np.asarray(b.values)
        if va.dtype.kind in "iuf" and vb.dtype.kind in "iuf":
            va = va.astype(vb.dtype)
        step = FIGURE_STEPS.get(name)
        if step is not None:  # stored in steps: within a step (and the field's width)
            tol = step * (1.0 if name in ("node_ux", "node_uy") else 0.5) \
                + 1e-6 * np.abs(va.astype(float))
            same = va.shape == vb.shape and bool(np.all(np.abs(va - vb) <= tol))
        elif name in ("joint_damage", "joint_damage_type"):  # where the digest keeps them
            known = ~np.isnan(vb)
            broken = np.asarray(full["joint_broken"].isel(time=frames).values) == 1
            same = (va.shape == vb.shape and bool(np.all(known[broken]))
                    and np.array_equal(va[known], vb[known]))
        else:
            same = va.shape == vb.shape and np.array_equal(va, vb,
                                                           equal_nan=vb.dtype.kind == "f")
        if not same:
            raise DigestError(f"the digest's {name!r} differs from the run's")


def open_run(path: PathLike) -> xr.Dataset:
    """A run's dataset from its ``result.nc`` or its digest (``digest.nc``, or a folder
    holding either: :func:`run_result`), laid out alike."""
    p = Path(path)
    if p.is_dir():
        p = run_result(p)
    return open_digest(p) if is_digest(p) else open_result(p)


_MESHES: dict[str, xr.Dataset] = {}


def regenerate_mesh(case: Path, fdem: str | None = None) -> xr.Dataset:
    """The mesh of ``case`` as ``fdem mesh --netcdf`` writes it (kept for the process)."""
    text = case.read_text(encoding="utf-8")
    key = text_fingerprint(text)
    if key in _MESHES:
        return _MESHES[key]
    binary = fdem or repo.fdem_binary()
    with tempfile.TemporaryDirectory(prefix="fdem-digest-") as tmp:
        path = Path(tmp) / "mesh.nc"
        cmd = [binary, "mesh", str(case), "--threads", "1", "--netcdf", str(path)]
        try:
            proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
        except OSError as e:
            raise DigestError(f"{case}: cannot regenerate the mesh: cannot run {binary}: "
                              f"{e}") from e
        if proc.returncode != 0 or not path.is_file():
            raise DigestError(f"{case}: cannot regenerate the mesh ({' '.join(cmd)}): "
                              f"{proc.stderr.strip()[-400:]}")
        with open_result(path) as m:
            mesh = xr.Dataset({n: m[n].variable for n in MESH_VARS if n in m}).load()
            mesh.attrs = {}
    _MESHES[key] = mesh
    return mesh


#: The codings :func:`save` chooses from, per variable: the values, or the differences
#: (first or second) of their bit patterns along the last axis, as integers of the same
#: width (exact: the integers wrap).
CODINGS = ("raw", "delta", "delta2")


def _encode(a: np.ndarray, coding: str) -> np.ndarray:
    """``a`` (little-endian, contiguous) coded, then shuffled by byte position."""
    bits = a.view(np.dtype(f"<i{a.itemsize}")) if a.itemsize > 1 else a.view(np.int8)
    for _ in range(CODINGS.index(coding)):
        bits = np.diff(bits, axis=-1, prepend=np.zeros_like(bits[..., :1]))
    b = np.ascontiguousarray(bits)
    return b.view(np.uint8).reshape(-1, a.itemsize).T.copy().ravel()


def _decode(raw: np.ndarray, dtype: np.dtype, shape: list[int], coding: str) -> np.ndarray:
    ints = np.dtype(f"<i{dtype.itemsize}") if dtype.itemsize > 1 else np.dtype(np.int8)
    bits = raw.reshape(dtype.itemsize, -1).T.copy().view(ints).reshape(shape)
    for _ in range(CODINGS.index(coding)):
        bits = np.cumsum(bits, axis=-1, dtype=ints)
    return np.ascontiguousarray(bits).view(dtype)


def save(path: Path, ds: xr.Dataset) -> None:
    """Write ``ds`` as a digest file: a NumPy ``.npz`` archive (zip, deflate) holding each
    variable's bytes in the coding of :data:`CODINGS` that deflates smallest, shuffled by
    byte position (as HDF5's shuffle filter does), and one ``meta.json`` with the dims,
    dtypes, shapes, codings and attributes. Exact, and about half the size of the same
    data as NetCDF-4 (whose metadata alone is about 4 KB a variable)."""
    meta: dict[str, Any] = {"attrs": {k: _jsonable(v) for k, v in ds.attrs.items()},
                            "variables": {}}
    arrays: dict[str, np.ndarray] = {}
    for name, v in ds.variables.items():
        a = np.ascontiguousarray(np.asarray(v.values))
        if a.dtype.kind not in "iuf":
            raise DigestError(f"{name}: a digest holds numbers only, not {a.dtype}")
        a = np.ascontiguousarray(a.astype(a.dtype.newbyteorder("<")))
        best = None
        for coding in CODINGS if a.ndim and a.size > 1 else CODINGS[:1]:
            enc = _encode(a, coding)
            n = len(zlib.compress(enc.tobytes(), 6))
            if best is None or n < best[0]:
                best = (n, coding, enc)
        assert best is not None
        meta["variables"][name] = {"dims": list(v.dims), "dtype": a.dtype.str,
                                   "shape": list(a.shape), "coding": best[1],
                                   "attrs": {k: _jsonable(x) for k, x in v.attrs.items()}}
        arrays[name] = best[2]
    arrays["meta.json"] = np.frombuffer(json.dumps(meta).encode("utf-8"), np.uint8)
    with open(path, "wb") as f:
        np.savez_compressed(f, **arrays)


def _read(path: Path) -> xr.Dataset:
    try:
        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(bytes(z["meta.json"]).decode("utf-8"))
            data = {}
            for name, spec in meta["variables"].items():
                a = _decode(z[name], np.dtype(spec["dtype"]), spec["shape"],
                            spec.get("coding", "raw"))
                data[name] = xr.Variable(tuple(spec["dims"]), a, spec["attrs"])
        ds = xr.Dataset(data)
        ds.attrs = meta["attrs"]
    except (OSError, ValueError, KeyError, TypeError, EOFError) as e:
        raise DigestError(f"{path}: not a readable digest ({type(e).__name__}: {e})") from e
    except Exception as e:  # zipfile.BadZipFile and zlib.error of a damaged archive
        raise DigestError(f"{path}: a damaged digest ({type(e).__name__}: {e})") from e
    if ds.attrs.get("digest_format") != FORMAT:
        raise DigestError(f"{path}: not an fdem run digest (digest_format is "
                          f"{ds.attrs.get('digest_format')!r}, not {FORMAT!r})")
    return ds


def _check_case(path: Path, d: xr.Dataset) -> Path:
    case = path.parent / "case.toml"
    try:
        text = case.read_text(encoding="utf-8")
    except OSError as e:
        raise DigestError(f"{path}: its case.toml cannot be read ({e})") from e
    if text_fingerprint(text) != d.attrs.get("digest_case_sha256"):
        raise DigestError(f"{case}: the case does not match the digest's case fingerprint "
                          "(digest_case_sha256): the digest is of another case")
    return case


def _field(spec: dict[str, Any], sizes: dict[str, int]) -> np.ndarray:
    dtype = np.dtype(spec["dtype"])
    shape = tuple(sizes[d] for d in spec["dims"])
    # missing frames are NaN: integer fields become floats of their width or wider
    fdt = dtype if dtype.kind == "f" else np.float64
    return np.full(shape, np.nan, fdt)


def open_digest(path: Path, fdem: str | None = None) -> xr.Dataset:
    """The run of the digest ``path`` (a ``digest.nc``, or the folder holding it) as a
    dataset laid out as its ``result.nc`` (see the module's docstring). Raises
    :class:`DigestError`, naming the file, for a damaged digest, one whose ``case.toml``
    is not its case, or one whose regenerated mesh does not match its fingerprint."""
    path = Path(path)
    if path.is_dir():
        path = path / DIGEST
    d = _read(path)
    case = _check_case(path, d)
    mesh = regenerate_mesh(case, fdem)
    if mesh_fingerprint(mesh) != d.attrs.get("digest_mesh_sha256"):
        raise DigestError(f"{path}: the mesh regenerated from {case.name} does not match "
                          "the digest's mesh fingerprint (digest_mesh_sha256): the mesher "
                          "has changed since the run, so its joints are not the digest's")
    try:
        return _assemble(d, mesh)
    except (KeyError, ValueError, IndexError, TypeError) as e:
        raise DigestError(f"{path}: a damaged digest ({type(e).__name__}: {e})") from e


def _assemble(d: xr.Dataset, mesh: xr.Dataset) -> xr.Dataset:
    sizes = json.loads(d.attrs["digest_sizes"])
    specs = json.loads(d.attrs["digest_variables"])
    for dim in ("n_node", "n_face", "n_joint"):
        if int(mesh.sizes[dim]) != int(sizes[dim]):
            raise ValueError(f"{dim} is {mesh.sizes[dim]} in the mesh, {sizes[dim]} in the "
                             "digest")
    data: dict[str, Any] = {n: mesh[n].variable for n in mesh.variables}
    for name in SERIES:
        if name in d:
            data[name] = d[name].variable
    for name in json.loads(d.attrs["digest_derived_series"]):
        num, attr = DERIVED[name]
        spec = specs[name]
        data[name] = xr.Variable(("series_time",),
                                 np.asarray(d[num].values) / float(d.attrs[attr]),
                                 spec["attrs"])
    for name in DERIVED:
        if name in d:
            data[name] = d[name].variable
    if "sampled_index" in d:
        at = np.asarray(d["sampled_index"].values, np.int64)
        for name in SAMPLED:
            if f"sampled_{name}" in d:
                v = d[f"sampled_{name}"]
                arr = np.full(int(sizes["series_time"]), np.nan, v.dtype)
                arr[at] = v.values
                data[name] = xr.Variable(("series_time",), arr, v.attrs)
    for name in d.data_vars:
        if d[name].dims == ("event",):
            data[name] = d[name].variable
    n_time = int(sizes.get("time", 0))
    if "frame_time" in d:
        data["time"] = xr.Variable(("time",), d["frame_time"].values, d["frame_time"].attrs)
    for name in ("frame_kind", "frame_series_index"):
        if name in d:
            data[name] = d[name].variable
    times = np.asarray(d["frame_time"].values, dtype=float) if "frame_time" in d else []
    if int(d.attrs.get("digest_joint_fields", 0)) and n_time:
        data.update(_joint_fields(d, specs, sizes, times))
    data.update(_figure_fields(d, mesh, specs, sizes))
    frames = [int(k) for k in d["field_frame"].values] if "field_frame" in d else []
    out = xr.Dataset(data)
    out.attrs = {k: v for k, v in d.attrs.items() if not k.startswith("digest_")
                 or k in ("digest_solver_commit", "digest_fields", "digest_mesh_sha256")}
    out.attrs["fdem_digest"] = FORMAT
    out.attrs["digest_kept_frames"] = [int(k) for k in d["kept_frame"].values] \
        if "kept_frame" in d else []
    out.attrs["digest_field_frames"] = frames
    return out


def _joint_fields(d: xr.Dataset, specs: dict[str, Any], sizes: dict[str, int],
                  times: np.ndarray) -> dict[str, Any]:
    dtypes = {n: np.dtype(v) for n, v in json.loads(d.attrs["digest_joint_dtypes"]).items()}
    bg = (float(d.attrs.get("digest_background_damage", 0.0)),
          float(d.attrs["digest_background_damage_type"]))
    n_joint = int(sizes["n_joint"])
    arrays = {n: _field(specs[n], sizes) for n in JOINT_FIELDS}
    if int(d.attrs.get("digest_broken_from_events", 0)):
        ej = np.asarray(d["event_joint"].values, np.int64)
        _, first = np.unique(ej, return_index=True)
        broken = _from_events(d, np.sort(first), dtypes["joint_damage"],
                              dtypes["joint_damage_type"], dtypes["joint_break_time"])
    else:
        broken = {"joint": np.asarray(d["broken_joint"].values, np.int64),
                  "time": np.asarray(d["broken_time"].values),
                  "damage": np.asarray(d["broken_damage"].values),
                  "type": np.asarray(d["broken_type"].values)}
    ef = np.asarray(d["entry_frame"].values)
    for pos, k in enumerate(np.asarray(d["kept_frame"].values)):
        m = ef == pos
        ent = {"joint": np.asarray(d["entry_joint"].values, np.int64)[m]}
        for key in ("damage", "type", "broken", "break_time"):
            ent[key] = np.asarray(d[f"entry_{key}"].values)[m]
        explicit = bool(d["kept_explicit"].values[pos])
        f = _rebuild_joints(n_joint, dtypes, bg, float(times[k]),
                            None if explicit else broken, ent)
        for n in JOINT_FIELDS:
            arrays[n][int(k)] = f[n]
    return {n: xr.Variable(tuple(specs[n]["dims"]), arrays[n], specs[n]["attrs"])
            for n in JOINT_FIELDS}


__all__ = ["DIGEST", "DigestError", "FORMAT", "compare", "digest_fields", "is_digest",
           "kept_frames", "mesh_fingerprint", "open_digest", "open_run", "progression_alpha",
           "regenerate_mesh", "run_result", "run_solver_commit", "write_digest"]
