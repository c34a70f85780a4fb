"""Reading real result files: both xarray engines, UGRID conformance, xugrid topologies
and the layout of docs/result-format.md."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from fdem_analysis import ResultFileError, open_result, ugrid_view
from fdem_analysis.core.io import (
    EVENT_FLAGS,
    damage_class,
    event_frames,
    flaw_segments,
    flaws,
    frame_flags,
    frame_index,
    joint_segments,
    node_positions,
    selected_joints,
)

ENGINES = ("netcdf4", "h5netcdf")


@pytest.mark.parametrize("engine", ENGINES)
def test_opens_with_both_engines(result_path: Path, engine: str) -> None:
    with open_result(result_path, engine=engine) as ds:
        n_face = ds.sizes["n_face"]
        assert ds.sizes["n_node"] == 3 * n_face
        assert ds.sizes["n_face_nodes"] == 3 and ds.sizes["two"] == 2
        assert ds.sizes["series_time"] > 10 and ds.sizes["time"] >= 2
        # times are plain seconds, not datetimes or timedeltas
        for name in ("time", "series_time", "event_time"):
            assert ds[name].dtype == np.float64, name
        assert ds.attrs["Conventions"] == "CF-1.11 UGRID-1.0"
        assert np.all(np.diff(ds["series_time"].values) > 0)


def test_engines_agree(result_path: Path) -> None:
    with open_result(result_path, engine="netcdf4") as a, \
            open_result(result_path, engine="h5netcdf") as b:
        assert set(a.variables) == set(b.variables)
        for name in ("axial_stress", "face_nodes", "joint_damage", "node_ux", "event_time"):
            if name in a.variables:
                np.testing.assert_array_equal(a[name].values, b[name].values)
        assert a.attrs["summary_json"] == b.attrs["summary_json"]


def test_ugrid_checks_reports_no_errors(result_path: Path) -> None:
    from ugrid_checks.check import check_dataset

    checker = check_dataset(result_path, print_summary=False)
    assert checker.logger.N_FAILURES == 0, checker.checking_report()


def test_xugrid_builds_both_topologies(result_path: Path) -> None:
    import xugrid

    with open_result(result_path) as ds:
        uds = ugrid_view(ds)
        assert isinstance(uds, xugrid.UgridDataset)
        grids = {g.name: g for g in uds.grids}
        assert set(grids) == {"mesh", "joints"}
        mesh, joints = grids["mesh"], grids["joints"]
        assert isinstance(mesh, xugrid.Ugrid2d) and isinstance(joints, xugrid.Ugrid1d)
        assert mesh.n_face == ds.sizes["n_face"]
        assert mesh.n_node == ds.sizes["n_node"]
        assert joints.n_edge == ds.sizes["n_joint"]
        assert joints.n_node == ds.sizes["n_node"]
        assert "joint_damage" in uds and "stress_max_principal" in uds


def test_split_mesh_layout(result_path: Path) -> None:
    with open_result(result_path) as ds:
        fn = ds["face_nodes"].values
        np.testing.assert_array_equal(fn, np.arange(fn.size).reshape(-1, 3))
        x, y = ds["node_x"].values, ds["node_y"].values
        # anticlockwise triangles with the file's areas and centroids
        tx, ty = x[fn], y[fn]
        area = 0.5 * ((tx[:, 1] - tx[:, 0]) * (ty[:, 2] - ty[:, 0])
                      - (tx[:, 2] - tx[:, 0]) * (ty[:, 1] - ty[:, 0]))
        assert np.all(area > 0)
        np.testing.assert_allclose(area, ds["face_area"].values, rtol=1e-9)
        np.testing.assert_allclose(tx.mean(1), ds["face_x"].values, rtol=1e-9, atol=1e-15)
        # joint nodes a0, a1 on triangle A and b0, b1 on triangle B, coinciding
        a, b = ds["joint_nodes"].values, ds["joint_nodes_b"].values
        faces = ds["joint_faces"].values
        np.testing.assert_array_equal(a // 3, np.repeat(faces[:, :1], 2, axis=1))
        np.testing.assert_array_equal(b // 3, np.repeat(faces[:, 1:], 2, axis=1))
        np.testing.assert_allclose(x[a], x[b], rtol=0, atol=1e-12)
        np.testing.assert_allclose(y[a], y[b], rtol=0, atol=1e-12)
        length = np.hypot(x[a[:, 1]] - x[a[:, 0]], y[a[:, 1]] - y[a[:, 0]])
        np.testing.assert_allclose(length, ds["joint_length"].values, rtol=1e-9)
        assert ds.attrs["n_triangles"] == ds.sizes["n_face"]
        assert ds.attrs["n_joints"] == ds.sizes["n_joint"]


def test_frames(result_path: Path) -> None:
    with open_result(result_path) as ds:
        flags = frame_flags(ds)
        assert "end" in flags[-1]
        ev = event_frames(ds)
        assert set(ev) <= set(EVENT_FLAGS)
        assert {"peak_stress", "end"} <= set(ev)
        # the first break may come before or after the peak; the rest are in order
        order = [ev[f] for f in ("peak_stress", "post_peak_90", "post_peak_70", "end") if f in ev]
        assert order == sorted(order)
        k = ds["frame_series_index"].values
        np.testing.assert_array_equal(ds["series_time"].values[k], ds["time"].values)
        assert k[-1] == ds.sizes["series_time"] - 1
        assert frame_index(ds, -1) == ds.sizes["time"] - 1
        assert frame_index(ds, "peak_stress") == ev["peak_stress"]
        with pytest.raises(IndexError):
            frame_index(ds, ds.sizes["time"])


@pytest.mark.parametrize("engine", ENGINES)
def test_a_frame_cut_off_by_a_kill_is_left_out(
    result_path: Path, tmp_path: Path, engine: str
) -> None:
    """A frame whose fields reached the file but whose completeness mark did not (a kill
    before the frame's sync): the time dimension is one longer, open_result drops it."""
    import shutil

    import netCDF4

    p = tmp_path / "cut.nc"
    shutil.copy(result_path, p)
    with open_result(p) as ds:
        n = ds.sizes["time"]
        last = ds["node_ux"].isel(time=-1).values
    with netCDF4.Dataset(p, "a") as nc:
        nc["node_ux"][n, :] = last
        nc["time"][n] = 1.0
        assert len(nc.dimensions["time"]) == n + 1
    with open_result(p, engine=engine) as ds:
        assert ds.sizes["time"] == n
        assert frame_index(ds, -1) == n - 1
        k = ds["frame_series_index"].values
        np.testing.assert_array_equal(ds["series_time"].values[k], ds["time"].values)


def test_positions_and_segments(result_path: Path) -> None:
    with open_result(result_path) as ds:
        x0, y0 = node_positions(ds, 0, scale=0.0)
        np.testing.assert_array_equal(x0, ds["node_x"].values)
        x, y = node_positions(ds, -1)
        ux = ds["node_ux"].isel(time=-1).values.astype(float)
        np.testing.assert_allclose(x - x0, ux, rtol=1e-12, atol=1e-18)
        segs = joint_segments(ds, x0, y0, side="a")
        assert segs.shape == (ds.sizes["n_joint"], 2, 2)
        mid = segs.mean(axis=1)
        np.testing.assert_allclose(mid[:, 0], ds["joint_x"].values, rtol=1e-9, atol=1e-15)
        np.testing.assert_allclose(joint_segments(ds, x0, y0), segs, atol=1e-12)


def test_missing_file_raises(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError):
        open_result(tmp_path / "nope.nc")


def test_non_netcdf_file_raises(tmp_path: Path) -> None:
    p = tmp_path / "text.nc"
    p.write_text("not a netcdf file\n")
    with pytest.raises(ResultFileError):
        open_result(p)


@pytest.mark.parametrize("engine", ENGINES)
def test_foreign_netcdf_file_raises(tmp_path: Path, engine: str) -> None:
    p = tmp_path / "other.nc"
    xr.Dataset({"t": ("x", np.arange(3.0))}).to_netcdf(p, engine=engine)
    with pytest.raises(ResultFileError, match="not an fdem result file"):
        open_result(p, engine=engine)


def test_selected_joints_match_series(result_path: Path) -> None:
    with open_result(result_path) as ds:
        threshold = float(ds.attrs["damaged_threshold"])
        events = ds["event_time"].values
        for i in range(ds.sizes["time"]):
            k = int(ds["frame_series_index"].values[i])
            broken = selected_joints(ds, i, 1.0)
            counts = [int(ds[f"broken_{c}"].values[k]) for c in ("tensile", "shear", "mixed")]
            dtype = ds["joint_damage_type"].isel(time=i).values
            classes = np.bincount(damage_class(dtype[broken]), minlength=3).tolist()
            assert classes == counts, i
            assert selected_joints(ds, i, threshold).sum() == ds["damaged_joints"].values[k]
            assert (events <= ds["time"].values[i]).sum() == sum(counts)
        # a joint can show damage 1 at one end point and still be intact
        d = ds["joint_damage"].isel(time=-1).values
        assert selected_joints(ds, -1, 1.0).sum() <= (d >= 1.0).sum()


def test_flaws(run_dirs: dict[str, Path]) -> None:
    with open_result(run_dirs["flaw45"] / "result.nc") as ds:
        (f,) = flaws(ds)
        assert f["angle_deg"] == 45.0 and f["length"] == 0.012
        seg = flaw_segments(ds)[0]
        assert np.isclose(np.hypot(*(seg[1] - seg[0])), 0.012)
    with open_result(run_dirs["brazilian"] / "result.nc") as ds:
        assert flaws(ds) == [] and flaw_segments(ds).shape == (0, 2, 2)


@pytest.mark.parametrize("engine", ENGINES)
def test_few_fields_file(few_fields_result: Path, engine: str) -> None:
    with open_result(few_fields_result, engine=engine) as ds:
        assert "joint_damage" in ds and "joint_broken" in ds
        for name in ("node_ux", "stress_xx", "stress_max_principal", "joint_damage_type",
                     "fragment_id", "joint_break_time"):
            assert name not in ds, name
        x, y = node_positions(ds, -1)
        np.testing.assert_array_equal(x, ds["node_x"].values)
        assert ugrid_view(ds) is not None
    from ugrid_checks.check import check_dataset

    assert check_dataset(few_fields_result, print_summary=False).logger.N_FAILURES == 0


@pytest.mark.parametrize("engine", ENGINES)
def test_killed_run_file(killed_result: Path, engine: str) -> None:
    with open_result(killed_result, engine=engine) as ds:
        assert "stop_reason" not in ds.attrs and "summary_json" not in ds.attrs
        assert ds.sizes["time"] >= 2
        k = ds["frame_series_index"].values
        assert k[-1] < ds.sizes["series_time"]
        np.testing.assert_array_equal(ds["series_time"].values[k], ds["time"].values)
        assert np.isfinite(ds["node_ux"].isel(time=-1).values).all()
