"""The real files against the contract, docs/result-format.md: the semantics that the
figures and the summary rely on."""

from __future__ import annotations

import math
from pathlib import Path

import netCDF4
import numpy as np

from fdem_analysis import open_result
from fdem_analysis.core.io import damage_class, event_frames, selected_joints

SERIES = (
    "platen_displacement", "platen_velocity", "platen_friction", "axial_force",
    "axial_stress", "axial_strain", "broken_tensile", "broken_shear", "broken_mixed",
    "damaged_joints", "fragments", "crack_length_tensile", "crack_length_shear",
    "crack_length_mixed", "kinetic_energy", "elastic_energy", "fracture_energy",
    "friction_energy", "damping_energy", "external_work", "series_steps",
)
FIELDS = (
    "node_ux", "node_uy", "node_vx", "node_vy", "stress_xx", "stress_yy", "stress_xy",
    "stress_max_principal", "stress_min_principal", "fragment_id", "joint_damage",
    "joint_damage_type", "joint_broken", "joint_break_time", "face_crack_damage",
    "face_crack_type", "face_broken_joints",
)
EVENTS = ("event_time", "event_x", "event_y", "event_damage_type", "event_class",
          "event_energy", "event_joint")


def test_variables_dimensions_and_types(result_path: Path) -> None:
    with netCDF4.Dataset(result_path) as nc:
        for dim in ("series_time", "time", "event"):
            assert nc.dimensions[dim].isunlimited(), dim
        for name in SERIES:
            assert nc[name].dimensions == ("series_time",), name
        for name in FIELDS:
            assert nc[name].dimensions[0] == "time", name
        for name in EVENTS:
            assert nc[name].dimensions == ("event",), name
        assert nc["series_steps"].dtype == np.int64
        assert nc["joint_broken"].dtype == np.int8 and nc["event_class"].dtype == np.int8
        assert nc["face_broken_joints"].dtype == np.int8
        assert nc["fragment_id"].dtype == np.int32 and nc["broken_shear"].dtype == np.int32
        assert nc["node_ux"].dtype == np.float32  # default precision
        assert nc["joint_break_time"].dtype == np.float64
        loc = {"node_ux": "node", "stress_xx": "face", "joint_damage": "edge",
               "face_crack_damage": "face", "face_crack_type": "face",
               "face_broken_joints": "face"}
        for name, where in loc.items():
            assert nc[name].getncattr("location") == where, name
            mesh = "joints" if where == "edge" else "mesh"
            assert nc[name].getncattr("mesh") == mesh, name
        meaning = "regular first_break peak_stress post_peak_90 post_peak_70 end"
        assert nc["frame_kind"].getncattr("flag_meanings") == meaning
        np.testing.assert_array_equal(nc["frame_kind"].getncattr("flag_masks"),
                                      [1, 2, 4, 8, 16, 32])


def test_global_attributes(result_path: Path) -> None:
    with open_result(result_path) as ds:
        a = ds.attrs
        for key in ("title", "source", "history", "fdem_version", "case_toml", "case_json",
                    "case_source", "case_path", "dt_s", "element_size_m", "joint_penalty_pa",
                    "contact_penalty_pa", "platen_penalty_pa", "softening_integral",
                    "opening_elastic_limit_m_min", "opening_elastic_limit_m_max",
                    "opening_softening_range_m_min", "slip_softening_range_m_max",
                    "viscosity_pa_s_min", "contact_buffer_m", "series_interval_s",
                    "frame_interval_s", "field_precision", "deflate_level",
                    "case.material.youngs_modulus", "stop_reason", "summary_json"):
            assert key in a, key
        assert a["damage_type_tensile_min"] == 0.75 and a["damage_type_shear_max"] == 0.25
        disc = a["shape"] == "disc"
        assert ("disc_radius_m" in a) == disc
        assert (a["flaw_count"] == 0) == math.isnan(a["flaw_angle_deg"])


def test_series_relations(result_path: Path) -> None:
    with open_result(result_path) as ds:
        w, h = ds.attrs["specimen_width_m"], ds.attrs["specimen_height_m"]
        v = {n: ds[n].values for n in ("axial_force", "axial_stress", "axial_strain",
                                       "platen_displacement")}
        np.testing.assert_allclose(v["axial_stress"], v["axial_force"] / w, rtol=1e-12)
        np.testing.assert_allclose(v["axial_strain"], v["platen_displacement"] / h,
                                   rtol=1e-12)
        assert np.all(np.diff(ds["series_steps"].values) >= 0)


def test_event_frames_follow_their_definitions(result_path: Path) -> None:
    with open_result(result_path) as ds:
        stress = ds["axial_stress"].values
        broken = sum(ds[f"broken_{c}"].values for c in ("tensile", "shear", "mixed"))
        idx = ds["frame_series_index"].values
        ev = {name: int(idx[i]) for name, i in event_frames(ds).items()}
        assert ev["end"] == len(stress) - 1
        if (broken > 0).any():
            assert ev["first_break"] == int(np.argmax(broken > 0))
        # docs/result-format.md: a drop counts at a sample with a broken joint only (an
        # elastic start-up transient is not a peak)
        below = np.nonzero((stress < 0.9 * np.maximum.accumulate(stress)) & (broken > 0))[0]
        first_drop = int(below[0]) if len(below) else len(stress)
        peak = int(np.argmax(stress[:first_drop]))
        assert ev["peak_stress"] == peak
        # post_peak_90 / 70: below that fraction of the running peak at a sample with a
        # broken joint, once per peak (a later, higher peak, as a flawed specimen's after
        # its flaw cracks, starts over); the first flagged frame of each
        running, done, first = -np.inf, set(), {}
        for i, (s, b) in enumerate(zip(stress, broken)):
            if s > running:
                running, done = s, set()
                continue
            for name, frac in (("post_peak_90", 0.9), ("post_peak_70", 0.7)):
                if running > 0 and b > 0 and name not in done and s < frac * running:
                    done.add(name)
                    first.setdefault(name, i)
        for name in ("post_peak_90", "post_peak_70"):
            assert ev.get(name) == first.get(name), name


def test_frame_fields(result_path: Path) -> None:
    with open_result(result_path) as ds:
        t_min, s_max = ds.attrs["damage_type_tensile_min"], ds.attrs["damage_type_shear_max"]
        length = ds["joint_length"].values
        ev_joint, ev_time = ds["event_joint"].values, ds["event_time"].values
        for i in range(ds.sizes["time"]):
            k = int(ds["frame_series_index"].values[i])
            # principal stresses of the Cauchy stress (f32)
            sxx, syy, sxy = (ds[n].isel(time=i).values.astype(float)
                             for n in ("stress_xx", "stress_yy", "stress_xy"))
            c, r = 0.5 * (sxx + syy), np.hypot(0.5 * (sxx - syy), sxy)
            scale = np.abs(ds["stress_xx"].isel(time=i).values).max() + 1.0
            np.testing.assert_allclose(ds["stress_max_principal"].isel(time=i), c + r,
                                       atol=1e-5 * scale)
            np.testing.assert_allclose(ds["stress_min_principal"].isel(time=i), c - r,
                                       atol=1e-5 * scale)
            # fragments numbered 0.. by first triangle, as many as the series counts
            frag = ds["fragment_id"].isel(time=i).values
            _, first = np.unique(frag, return_index=True)
            assert frag[0] == 0 and np.all(np.diff(first) > 0)
            assert frag.max() + 1 == ds["fragments"].values[k]
            # broken joints: break time set, damage 1, crack lengths by class
            b = selected_joints(ds, i, 1.0)
            bt = ds["joint_break_time"].isel(time=i).values
            assert np.all(np.isfinite(bt[b])) and np.all(np.isnan(bt[~b]))
            assert np.all(bt[b] <= ds["time"].values[i])
            assert np.all(ds["joint_damage"].isel(time=i).values[b] == 1.0)
            cls = damage_class(ds["joint_damage_type"].isel(time=i).values[b], t_min, s_max)
            for c_k, name in enumerate(("tensile", "shear", "mixed")):
                np.testing.assert_allclose(length[b][cls == c_k].sum(),
                                           ds[f"crack_length_{name}"].values[k], rtol=1e-9)
        # the events: one per broken joint, in order, matching the last frame
        assert np.all(np.diff(ev_time) >= 0)
        assert len(np.unique(ev_joint)) == len(ev_joint)
        bt_end = ds["joint_break_time"].isel(time=-1).values
        np.testing.assert_array_equal(bt_end[ev_joint], ev_time)
        ety = ds["event_damage_type"].values
        np.testing.assert_array_equal(ds["event_class"].values, damage_class(ety, t_min, s_max))
