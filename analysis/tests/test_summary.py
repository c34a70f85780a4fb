"""The summary recomputed from the series equals the Rust summary.json."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np

from fdem_analysis import open_result, rust_summary, summary
from fdem_analysis.core.summary import flattened_disc_factor

FLOATS = ("peak_axial_stress_pa", "axial_strain_at_peak", "peak_time_s", "youngs_modulus_pa",
          "tensile_strength_pa", "initiation_axial_stress_pa", "initiation_time_s",
          "initiation_tensile_strength_pa", "end_time_s", "dt_s", "element_size_m")
COUNTS = ("damaged_joints", "triangles", "joints", "steps")


def close(a: float | None, b: float | None, rel: float = 1e-9) -> bool:
    if a is None or b is None:
        return a is None and b is None
    return math.isclose(a, b, rel_tol=rel, abs_tol=0.0)


def test_summary_equals_rust(run_dir: Path) -> None:
    rust = json.loads((run_dir / "summary.json").read_text())
    with open_result(run_dir / "result.nc") as ds:
        s = summary(ds)
        assert rust_summary(ds) == rust
    for key in FLOATS:
        assert close(s[key], rust[key]), (key, s[key], rust[key])
    for key in COUNTS:
        assert s[key] == rust[key], (key, s[key], rust[key])
    assert s["broken_joints"] == rust["broken_joints"]
    assert s["case"] == rust["case"]
    assert s["stop_reason"] == rust["stop_reason"]
    e, re = s["energies"], rust["energies"]
    for key in ("kinetic", "fracture", "joint_coupling", "contact_residual", "friction",
                "damping", "external_work"):
        assert close(e[key], re[key]), key
    assert close(e["elastic"], re["elastic_triangles"] + re["elastic_joints"] + re["contact"])
    assert close(s["energy_balance_error"], rust["energy_balance_error"], rel=1e-6)


def test_disc_has_tensile_strength_only(run_dirs: dict[str, Path]) -> None:
    for name, d in run_dirs.items():
        with open_result(d / "result.nc") as ds:
            s = summary(ds)
        assert (s["tensile_strength_pa"] is not None) == (name == "brazilian"), name
    with open_result(run_dirs["brazilian"] / "result.nc") as ds:
        s = summary(ds)
        r = 0.0254
        assert ds.attrs["disc_radius_m"] == r
        force = s["peak_axial_force_n_per_m"]
        # the shipped disc is flattened (2 alpha = 20 deg): Wang et al.'s k = 0.9603
        k = flattened_disc_factor(math.radians(10.0))
        assert ds.attrs["case.geometry.flat_angle_deg"] == 20.0
        assert close(s["tensile_strength_pa"], k * 2 * force / (math.pi * 2 * r))
        # crack initiation: at or before the peak, with its own k 2 P_c / (pi D)
        assert s["initiation_time_s"] is not None and s["initiation_time_s"] <= s["peak_time_s"]
        assert s["initiation_tensile_strength_pa"] <= s["tensile_strength_pa"]
        # the seed's coarse-mesh range (cases/README.md: 11.3 MPa at h = 2.5 mm)
        assert 5e6 < s["tensile_strength_pa"] < 20e6


def test_flaw_attributes(run_dirs: dict[str, Path]) -> None:
    for name, angle in (("flaw45", 45.0), ("flaw75", 75.0)):
        with open_result(run_dirs[name] / "result.nc") as ds:
            s = summary(ds)
            assert s["flaw_count"] == 1 and s["flaw_angle_deg"] == angle
            assert ds.attrs["case.geometry.flaws.0.angle_deg"] == angle
    with open_result(run_dirs["brazilian"] / "result.nc") as ds:
        assert summary(ds)["flaw_angle_deg"] is None


def test_series_equals_csv(run_dir: Path) -> None:
    with open(run_dir / "series.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    with open_result(run_dir / "result.nc") as ds:
        assert ds.sizes["series_time"] == len(rows)
        for var, col in (("series_time", "time_s"), ("axial_stress", "axial_stress_pa"),
                         ("axial_strain", "axial_strain"),
                         ("axial_force", "axial_force_n_per_m")):
            np.testing.assert_allclose(ds[var].values, [float(r[col]) for r in rows],
                                       rtol=1e-12, atol=0)
        for var in ("broken_tensile", "broken_shear", "broken_mixed", "damaged_joints"):
            np.testing.assert_array_equal(ds[var].values, [int(r[var]) for r in rows])


def test_killed_run_summary(killed_result: Path) -> None:
    with open_result(killed_result) as ds:
        s = summary(ds)
        assert rust_summary(ds) is None
        stress = ds["axial_stress"].values
        assert s["stop_reason"] is None
        assert s["peak_axial_stress_pa"] == np.nanmax(stress)
        assert s["peak_index"] == int(np.nanargmax(stress))
        assert s["end_time_s"] == ds["series_time"].values[-1]


def test_few_fields_summary(few_fields_result: Path) -> None:
    rust = json.loads((few_fields_result.parent / "summary.json").read_text())
    with open_result(few_fields_result) as ds:
        s = summary(ds)
    for key in FLOATS:
        assert close(s[key], rust[key]), key
    assert s["broken_joints"] == rust["broken_joints"]


def test_flattened_disc_factor_matches_the_hand_value() -> None:
    from fdem_analysis.core.summary import flattened_disc_factor

    assert flattened_disc_factor(0.0) == 1.0
    # 2 alpha = 20 deg, by hand as in the Rust unit test run::flattened_disc_factor_by_hand
    assert abs(flattened_disc_factor(math.radians(10.0)) - 0.960285) < 1e-5
