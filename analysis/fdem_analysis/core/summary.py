"""The run summary recomputed from the scalar series of a result file.

The arithmetic follows the Rust code (``src/run/driver/summary.rs``: ``find_peak``,
``secant_modulus``, ``brazilian_tensile_strength``, ``summarize``) step by step, so
that the numbers equal the run's ``summary.json`` to rounding.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import xarray as xr

from .io import attr_float, case_title, event_frames, has, n_frames


@dataclass(frozen=True)
class Peak:
    """The peak of the axial stress: the first sample with the largest value."""

    index: int
    stress: float
    strain: float
    time: float
    force: float


def find_peak(ds: xr.Dataset) -> Peak | None:
    """The first sample with the largest ``axial_stress`` (NaN skipped); ``None`` if the
    series is empty or NaN throughout."""
    stress = np.asarray(ds["axial_stress"].values, dtype=float)
    ok = ~np.isnan(stress)
    if not ok.any():
        return None
    # argmax returns the first of equal maxima
    i = int(np.argmax(np.where(ok, stress, -np.inf)))
    return Peak(
        index=i,
        stress=float(stress[i]),
        strain=_value(ds, "axial_strain", i),
        time=float(ds["series_time"].values[i]),
        force=_value(ds, "axial_force", i),
    )


#: A load drop of this fraction of the running maximum, after the first broken joint,
#: marks the crack initiation (:func:`find_initiation`), as the Rust ``INITIATION_DROP``.
INITIATION_DROP = 0.01


def find_initiation(ds: xr.Dataset) -> Peak | None:
    """The crack initiation, as the Rust ``run::find_initiation``: the running maximum of
    ``axial_stress`` at the first sample that falls below ``(1 - INITIATION_DROP)`` of it,
    counted from the first sample with a broken joint on; ``None`` without such a drop."""
    stress = np.asarray(ds["axial_stress"].values, dtype=float)
    broken = np.zeros(len(stress), dtype=np.int64)
    for name in ("broken_tensile", "broken_shear", "broken_mixed"):
        if has(ds, name):
            broken = broken + np.asarray(ds[name].values, dtype=np.int64)
    best: int | None = None
    seen_break = False
    for i, s in enumerate(stress):
        if math.isnan(s):
            continue
        seen_break = seen_break or bool(broken[i] > 0)
        if (best is not None and seen_break and stress[best] > 0.0
                and s < (1.0 - INITIATION_DROP) * stress[best]):
            return Peak(index=best, stress=float(stress[best]),
                        strain=_value(ds, "axial_strain", best),
                        time=float(ds["series_time"].values[best]),
                        force=_value(ds, "axial_force", best))
        if best is None or s > stress[best]:
            best = i
    return None


def _value(ds: xr.Dataset, name: str, i: int) -> float:
    return float(ds[name].values[i]) if has(ds, name) else math.nan


def first_crossing(strain: np.ndarray, stress: np.ndarray, level: float) -> float | None:
    """Strain at which ``stress`` first reaches ``level`` from below, interpolated linearly
    between the two samples around the crossing; ``None`` if the first sample is already at
    or above the level or the level is never reached."""
    n = min(len(strain), len(stress))
    if n == 0 or stress[0] >= level:
        return None
    hits = np.nonzero(stress[1:n] >= level)[0]
    if len(hits) == 0:
        return None
    i = int(hits[0]) + 1
    s0, s1 = float(stress[i - 1]), float(stress[i])
    e0, e1 = float(strain[i - 1]), float(strain[i])
    w = (level - s0) / (s1 - s0)
    return e0 + w * (e1 - e0)


def secant_modulus(strain: np.ndarray, stress: np.ndarray, peak_stress: float) -> float | None:
    """Secant modulus between 20 % and 50 % of ``peak_stress`` on the branch ``strain``,
    ``stress`` (ending at the peak); ``None`` if the peak is not positive and finite, a
    level is not crossed from below, or the strains do not increase."""
    if not math.isfinite(peak_stress) or peak_stress <= 0.0:
        return None
    lo, hi = 0.2 * peak_stress, 0.5 * peak_stress
    e_lo = first_crossing(strain, stress, lo)
    e_hi = first_crossing(strain, stress, hi)
    if e_lo is None or e_hi is None:
        return None
    de = e_hi - e_lo
    if math.isnan(de) or de <= 0.0:
        return None
    e = (hi - lo) / de
    return e if math.isfinite(e) else None


def youngs_modulus(ds: xr.Dataset, peak: Peak | None = None) -> float | None:
    """Secant modulus of the pre-peak branch (samples ``0..=peak``) of the series."""
    peak = peak or find_peak(ds)
    if peak is None or not has(ds, "axial_strain"):
        return None
    k = peak.index + 1
    strain = np.asarray(ds["axial_strain"].values[:k], dtype=float)
    stress = np.asarray(ds["axial_stress"].values[:k], dtype=float)
    return secant_modulus(strain, stress, peak.stress)


def flattened_disc_factor(alpha: float) -> float:
    """Wang et al. (2004)'s ``k`` of a flattened disc of loading angle ``2 alpha`` [rad]
    (1 for a full disc): ``(2 cos^3 a + cos a + sin a / a)^2 / (8 (cos a + sin a / a))
    * a / sin a``, as the Rust ``run::flattened_disc_factor``."""
    if not alpha > 0.0:
        return 1.0
    c, q = math.cos(alpha), math.sin(alpha) / alpha
    return (2.0 * c * c * c + c + q) ** 2 / (8.0 * (c + q)) / q


def tensile_strength(ds: xr.Dataset, peak: Peak | None = None) -> float | None:
    """Brazilian tensile strength ``k 2 P / (pi D)`` for a disc (``D = 2 disc_radius_m``,
    ``P`` the axial force at the peak, ``k`` :func:`flattened_disc_factor` of the case's
    ``geometry.flat_angle_deg``, 1 without flats); ``None`` for other shapes."""
    peak = peak or find_peak(ds)
    radius = attr_float(ds, "disc_radius_m")
    if peak is None or ds.attrs.get("shape") != "disc" or not radius > 0.0:
        return None
    flat = attr_float(ds, "case.geometry.flat_angle_deg")
    k = flattened_disc_factor(0.5 * math.radians(flat)) if flat is not None and flat > 0 else 1.0
    return k * 2.0 * peak.force / (math.pi * (2.0 * radius))


def _last_int(ds: xr.Dataset, name: str) -> int | None:
    if not has(ds, name) or ds.sizes["series_time"] == 0:
        return None
    return int(ds[name].values[-1])


def _last_float(ds: xr.Dataset, name: str) -> float | None:
    if not has(ds, name) or ds.sizes["series_time"] == 0:
        return None
    return float(ds[name].values[-1])


def energy_balance_error(energies: dict[str, float | None]) -> float | None:
    """``|W_ext - (stored + dissipated)| / max(|W_ext|, |stored + dissipated|, 1e-300)``
    from the series energies (``stored`` = kinetic + elastic; ``joint_coupling``, the
    joints' work neither stored nor released by damage, and ``contact_residual``, the
    contacts' work not stored in their potential, count as 0 in files that predate
    them)."""
    keys = ("external_work", "kinetic", "elastic", "fracture", "friction", "damping")
    vals = [energies.get(k) for k in keys]
    if any(v is None for v in vals):
        return None
    w, kin, el, fr, fric, damp = (float(v) for v in vals)  # type: ignore[arg-type]
    extra = 0.0
    for key in ("joint_coupling", "contact_residual"):
        v = energies.get(key)
        extra += float(v) if v is not None else 0.0
    rhs = kin + el + fr + fric + damp + extra
    scale = max(abs(w), abs(rhs), 1e-300)
    return abs(w - rhs) / scale


def summary(ds: xr.Dataset) -> dict[str, Any]:
    """The run summary recomputed from the series, with the keys of the Rust
    ``summary.json`` that the series determines, plus a few more.

    Same as Rust: ``case``, ``stop_reason`` (``None`` for a killed run's file),
    ``peak_axial_stress_pa``, ``axial_strain_at_peak``, ``peak_time_s`` (0 without a
    peak), ``youngs_modulus_pa``, ``tensile_strength_pa``, ``initiation_axial_stress_pa``,
    ``initiation_time_s``, ``initiation_tensile_strength_pa``, ``broken_joints``,
    ``damaged_joints``, ``end_time_s``, ``triangles``, ``joints``, ``dt_s``,
    ``element_size_m``, ``steps`` (from ``series_steps``), ``energy_balance_error``.
    Different: ``energies`` holds the series' energies at the last sample (``elastic`` is
    triangles + joints + contact). Extra: ``peak_index``, ``peak_axial_force_n_per_m``,
    ``fragments``, ``events``, ``frames``, ``series_samples``, ``shape``,
    ``flaw_count``, ``flaw_angle_deg``.
    """
    peak = find_peak(ds)
    initiation = find_initiation(ds)
    n_series = int(ds.sizes.get("series_time", 0))
    times = np.asarray(ds["series_time"].values, dtype=float)
    energies = {
        "kinetic": _last_float(ds, "kinetic_energy"),
        "elastic": _last_float(ds, "elastic_energy"),
        "fracture": _last_float(ds, "fracture_energy"),
        "joint_coupling": _last_float(ds, "joint_coupling_energy"),
        "contact_residual": _last_float(ds, "contact_residual_energy"),
        "friction": _last_float(ds, "friction_energy"),
        "damping": _last_float(ds, "damping_energy"),
        "external_work": _last_float(ds, "external_work"),
    }
    steps = None
    if has(ds, "series_steps") and n_series > 0:
        s = np.asarray(ds["series_steps"].values)
        steps = int(s[-1] - s[0])
    flaw_angle = attr_float(ds, "flaw_angle_deg")
    stop_reason = ds.attrs.get("stop_reason")
    return {
        "case": case_title(ds),
        "stop_reason": str(stop_reason) if stop_reason is not None else None,
        "peak_axial_stress_pa": peak.stress if peak else 0.0,
        "axial_strain_at_peak": peak.strain if peak else 0.0,
        "peak_time_s": peak.time if peak else 0.0,
        "youngs_modulus_pa": youngs_modulus(ds, peak),
        "tensile_strength_pa": tensile_strength(ds, peak),
        "initiation_axial_stress_pa": initiation.stress if initiation else None,
        "initiation_time_s": initiation.time if initiation else None,
        "initiation_tensile_strength_pa": (tensile_strength(ds, initiation)
                                           if initiation else None),
        "broken_joints": {
            "tensile": _last_int(ds, "broken_tensile") or 0,
            "shear": _last_int(ds, "broken_shear") or 0,
            "mixed": _last_int(ds, "broken_mixed") or 0,
        },
        "damaged_joints": _last_int(ds, "damaged_joints") or 0,
        "energy_balance_error": energy_balance_error(energies),
        "energies": energies,
        "triangles": int(ds.sizes["n_face"]),
        "joints": int(ds.sizes.get("n_joint", 0)),
        "steps": steps,
        "dt_s": attr_float(ds, "dt_s"),
        "end_time_s": float(times[-1]) if n_series else 0.0,
        "element_size_m": attr_float(ds, "element_size_m"),
        "peak_index": peak.index if peak else None,
        "peak_axial_force_n_per_m": peak.force if peak else None,
        "fragments": _last_int(ds, "fragments"),
        "events": int(ds.sizes.get("event", 0)),
        "frames": n_frames(ds),
        "series_samples": n_series,
        "shape": ds.attrs.get("shape"),
        "flaw_count": int(attr_float(ds, "flaw_count", 0.0)),
        "flaw_angle_deg": flaw_angle if math.isfinite(flaw_angle) else None,
    }


def rust_summary(ds: xr.Dataset) -> dict[str, Any] | None:
    """The run's own ``summary.json`` (global attribute ``summary_json``); ``None`` in a
    killed run's file."""
    text = ds.attrs.get("summary_json")
    return json.loads(text) if isinstance(text, str) else None


def to_json(obj: Any) -> str:
    """JSON text of a summary: NaN and infinities become ``null`` (as serde_json does)."""

    def clean(v: Any) -> Any:
        if isinstance(v, dict):
            return {k: clean(x) for k, x in v.items()}
        if isinstance(v, (list, tuple)):
            return [clean(x) for x in v]
        if isinstance(v, (float, np.floating)):
            return float(v) if math.isfinite(v) else None
        if isinstance(v, np.integer):
            return int(v)
        return v

    return json.dumps(clean(obj), indent=2) + "\n"


def after_peak_frame(ds: xr.Dataset) -> int:
    """The frame "shortly after the peak" (the seed's Figs. 7-12): the first frame below
    90 % of the peak (``post_peak_90``), else the first frame after the peak sample, else
    the last frame.

    The peak is the series' largest stress. The solver flags ``post_peak_90`` below 90 %
    of the largest stress *seen so far*, so when the stress recovers from an early drop
    to a higher peak later, its ``post_peak_90`` frame comes before the peak: the frame
    is then the first one after the peak below 90 % of it, found from the series."""
    ev = event_frames(ds)
    peak = find_peak(ds)
    idx = np.asarray(ds["frame_series_index"].values) if "frame_series_index" in ds else None
    if "post_peak_90" in ev and (peak is None or idx is None
                                 or int(idx[ev["post_peak_90"]]) > peak.index):
        return ev["post_peak_90"]
    if peak is not None and idx is not None:
        later = np.nonzero(idx > peak.index)[0]
        if len(later):
            stress = np.asarray(ds["axial_stress"].values, dtype=float)[idx[later]]
            below = later[stress < 0.9 * peak.stress]
            return int(below[0]) if len(below) else int(later[0])
    return n_frames(ds) - 1
