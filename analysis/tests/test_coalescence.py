"""The crack graph, coalescence and network topology on hand-built meshes
(``crackmesh.Grid``) against hand-computed answers, and the ``coalescence`` command."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from crackmesh import Grid
from fdem_analysis import cli
from fdem_analysis.fracture import coalescence as co
from fdem_analysis.fracture.crackgraph import (NoBreaksError, crack_graph, first_links,
                                              initiations)
from fdem_analysis.fracture.network import network

D = 1e-3  # cell size [m]
UPPER = (4, 18, 16, 19)  # flaw 0: 12 mm x 1 mm, centre (10, 18.5) in cells
LOWER = (4, 10, 16, 11)  # flaw 1: under it, top face at y = 11
TENSILE, SHEAR = 1.0, 0.0


def grid(slots=(UPPER, LOWER)) -> Grid:
    return Grid(20, 30, D, slots)


def vertical(x: int, y0: int, y1: int) -> list[tuple[int, int]]:
    step = 1 if y1 >= y0 else -1
    return [(x, y) for y in range(y0, y1 + step, step)]


def horizontal(y: int, x0: int, x1: int) -> list[tuple[int, int]]:
    step = 1 if x1 >= x0 else -1
    return [(x, y) for x in range(x0, x1 + step, step)]


def breaks(joints: list[int], times: list[float], types: list[float] | float) -> list:
    if isinstance(types, float):
        types = [types] * len(joints)
    return list(zip(joints, times, types))


def bridge(g: Grid) -> list[int]:
    """The 7 vertical joints at x = 10 from the lower flaw's top face to the upper's
    bottom face (both centres)."""
    return g.chain(vertical(10, 11, 18))


# the chain breaks from its middle outwards: the link is made by the last break
BRIDGE_TIMES = [0.30, 0.20, 0.10, 0.15, 0.25, 0.35, 0.40]


def test_features_of_a_slot_are_its_faces_tips_and_middle_third() -> None:
    g = crack_graph(grid().dataset(breaks(bridge(grid()), BRIDGE_TIMES, TENSILE)))
    xy = np.round(g.xy / D).astype(int) + [10, 15]  # back to grid points
    f0 = g.feature("flaw0")
    # the slot's outline: 2 x 13 points on its long faces, none else (the ends' corners
    # are among them)
    assert len(f0.vertices) == 26
    centre = {tuple(p) for p in xy[g.feature("flaw0.centre").vertices]}
    assert centre == {(x, y) for x in range(8, 13) for y in (18, 19)}  # |s| <= L/6 = 2
    left = {tuple(p) for p in xy[g.feature("flaw0.left").vertices]}
    # within r0 + aperture/2 = 3 mm of the tip point (4, 18.5)
    assert left == {(x, y) for x in range(4, 7) for y in (18, 19)}
    assert {"top", "bottom", "left", "right", "boundary"} <= set(g.feature_keys())
    assert len(g.feature("top").vertices) == 21


def test_a_straight_chain_links_two_slots_at_its_last_break() -> None:
    m = grid()
    c = co.analyse(m.dataset(breaks(bridge(m), BRIDGE_TIMES, TENSILE)))
    lk = c.link("flaw0.centre", "flaw1.centre")
    assert lk.linked and lk.time == pytest.approx(0.40)
    assert lk.route == "direct" and lk.mode == "tensile"
    assert lk.path_joints == 7 and lk.path_length == pytest.approx(7 * D)
    assert lk.tensile_share == pytest.approx(1.0)
    # the stress then: the series rises linearly to 100 MPa at 0.5 s
    assert lk.stress == pytest.approx(80e6, rel=1e-9)
    assert lk.share_of_peak == pytest.approx(0.8) and lk.before_peak
    assert c.link("flaw0", "flaw1").time == pytest.approx(0.40)
    # no tip is linked, and nothing reaches the outer boundary
    for a in ("flaw0.left", "flaw0.right"):
        for b in ("flaw1.left", "flaw1.centre", "flaw1.right"):
            assert not c.link(a, b).linked
    assert not any(lk.linked for lk in c.links if lk.kind != "flaw-flaw")


def test_one_intact_joint_unlinks_them() -> None:
    m = grid()
    js = bridge(m)
    keep = [k for k in range(7) if k != 3]
    c = co.analyse(m.dataset(breaks([js[k] for k in keep], [BRIDGE_TIMES[k] for k in keep],
                                    TENSILE)))
    assert not c.link("flaw0.centre", "flaw1.centre").linked
    assert not c.link("flaw0", "flaw1").linked


@pytest.mark.parametrize("types, mode", [
    (TENSILE, "tensile"),
    (SHEAR, "shear"),
    ([1.0, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0], "mixed"),  # 4/7 tensile: below two thirds
    ([1.0, 1.0, 1.0, 1.0, 1.0, 0.0, 0.0], "tensile"),  # 5/7 tensile
    ([0.5] * 7, "mixed"),  # every joint of the mixed class
])
def test_the_mode_of_a_link_is_its_paths_length_share(types, mode) -> None:
    m = grid()
    c = co.analyse(m.dataset(breaks(bridge(m), BRIDGE_TIMES, types)))
    assert c.link("flaw0.centre", "flaw1.centre").mode == mode


def test_a_path_through_the_boundary_is_indirect() -> None:
    m = grid()
    up = m.chain(vertical(10, 19, 30))  # the upper flaw's top face to the top side
    down = m.chain(vertical(10, 10, 0))  # the lower flaw's bottom face to the bottom side
    ev = breaks(up, [0.1 + 0.01 * k for k in range(len(up))], TENSILE)
    ev += breaks(down, [0.3 + 0.01 * k for k in range(len(down))], SHEAR)
    c = co.analyse(m.dataset(ev))
    lk = c.link("flaw0.centre", "flaw1.centre")
    assert lk.linked and lk.route == co.INDIRECT_BOUNDARY
    assert lk.time == pytest.approx(0.3 + 0.01 * 9)  # the last break of the second crack
    assert math.isnan(lk.direct_time)
    # half of the path's length in each class: mixed
    assert lk.tensile_share == pytest.approx(11 / 21) and lk.mode == "mixed"
    b0 = c.link("flaw0", "boundary")
    assert b0.linked and b0.sides == "top" and b0.time == pytest.approx(0.1 + 0.01 * 10)
    # the platens are not joined: the flaws are not linked to each other by cracks
    assert not c.link("top", "bottom").linked


def test_the_platens_linked_through_both_flaws_is_a_through_going_failure() -> None:
    m = grid()
    up, down, mid = m.chain(vertical(10, 19, 30)), m.chain(vertical(10, 10, 0)), bridge(m)
    ev = breaks(up + down, [0.1] * len(up + down), TENSILE)
    ev += breaks(mid, BRIDGE_TIMES, TENSILE)
    c = co.analyse(m.dataset(ev))
    tg = c.link("top", "bottom")
    assert tg.linked and tg.time == pytest.approx(0.40)
    assert tg.route == "through flaw0, flaw1" or tg.route == "through flaw1, flaw0"
    assert tg.path_joints == len(up) + len(down) + len(mid)
    assert math.isnan(tg.direct_time)  # not by cracks alone
    assert c.through_going() is tg


def test_a_path_that_leaves_the_region_between_the_flaws_is_indirect() -> None:
    m = grid()
    pts = [(12, 18)] + horizontal(17, 12, 19)[:-1] + vertical(19, 17, 12)[:-1] \
        + horizontal(12, 19, 12) + [(12, 11)]
    js = m.chain(pts)
    c = co.analyse(m.dataset(breaks(js, [0.1 + 0.001 * k for k in range(len(js))], TENSILE)))
    lk = c.link("flaw0.centre", "flaw1.centre")
    assert lk.linked and lk.route == co.INDIRECT_OUTSIDE
    assert lk.direct_time == pytest.approx(lk.time)  # by cracks alone, but around
    assert lk.path_joints == len(js)


def test_a_single_straight_crack_has_two_i_nodes_and_one_branch() -> None:
    m = grid()
    js = m.chain(horizontal(5, 3, 8))
    g = crack_graph(m.dataset(breaks(js, [0.1] * len(js), TENSILE)))
    p = network(g, 1.0).parameters()
    assert (p["nodes_I"], p["nodes_Y"], p["nodes_X"], p["nodes_E"]) == (2, 0, 0, 0)
    assert p["branches_counted"] == 1 and p["branches_N_B"] == 1 and p["branches_I-I"] == 1
    assert p["traces_N_L"] == 1
    area = (20 * 30 - 2 * 12) * D * D
    assert p["area_m2"] == pytest.approx(area)
    assert p["P21_per_m"] == pytest.approx(5 * D / area)
    assert p["P20_per_m2"] == pytest.approx(1 / area)
    assert p["connections_per_branch_C_B"] == 0


def test_a_cross_has_one_x_node_four_i_nodes_and_four_branches() -> None:
    m = grid()
    js = m.chain(horizontal(5, 3, 9)) + m.chain(vertical(6, 2, 8))
    g = crack_graph(m.dataset(breaks(js, [0.1] * len(js), TENSILE)))
    net = network(g, 1.0)
    p = net.parameters()
    assert (p["nodes_I"], p["nodes_Y"], p["nodes_X"], p["nodes_E"]) == (4, 0, 1, 0)
    assert p["branches_counted"] == 4 and p["branches_N_B"] == 4
    assert p["branches_C-I"] == 4
    assert p["connections_per_branch_C_B"] == pytest.approx(1.0)
    assert p["clusters"] == 1
    assert sorted(round(b.length / D) for b in net.branches) == [3, 3, 3, 3]


def test_a_crack_ending_on_a_flaw_ends_in_an_e_node_and_a_y_node_joins_three() -> None:
    m = grid()
    js = bridge(m) + m.chain(horizontal(14, 10, 13))  # a T off the bridge
    g = crack_graph(m.dataset(breaks(js, [0.1] * len(js), TENSILE)))
    p = network(g, 1.0).parameters()
    assert (p["nodes_I"], p["nodes_Y"], p["nodes_X"], p["nodes_E"]) == (1, 1, 0, 2)
    assert p["branches_counted"] == 3
    assert p["branches_C-E"] == 2 and p["branches_C-I"] == 1


@pytest.mark.parametrize("points, angle, to_load", [
    ([(16, 19), (17, 20), (18, 21), (19, 22)], 45.0, 45.0),  # up and right at 45 degrees
    (vertical(16, 19, 24), 90.0, 0.0),  # straight up from the upper corner
    ([(16, 18), (16, 17), (16, 16), (16, 15), (16, 14)], -90.0, 0.0),  # straight down
])
def test_a_crack_at_a_known_angle_from_a_tip_gives_that_angle(points, angle, to_load) -> None:
    m = grid()
    js = m.chain(points)
    g = crack_graph(m.dataset(breaks(js, [0.1 + 0.01 * k for k in range(len(js))], TENSILE)))
    ini = {i.feature: i for i in initiations(g)}
    tip = ini["flaw0.right"]
    assert tip.time == pytest.approx(0.1)
    assert tip.angle_to_flaw_deg == pytest.approx(angle, abs=5.0)
    assert tip.angle_to_load_deg == pytest.approx(to_load, abs=5.0)
    assert tip.mode == "tensile" and tip.crack_joints == len(js)
    assert ini["flaw0.left"].joint == -1 and ini["flaw0.centre"].joint == -1


def test_a_crack_from_the_left_tip_has_the_same_angle_by_symmetry() -> None:
    m = grid()
    # down and left from the lower-left corner: the right tip's up-and-right turned by 180
    js = m.chain([(4, 18), (3, 17), (2, 16), (1, 15)])
    g = crack_graph(m.dataset(breaks(js, [0.1, 0.2, 0.3], TENSILE)))
    tip = {i.feature: i for i in initiations(g)}["flaw0.left"]
    assert tip.angle_to_flaw_deg == pytest.approx(45.0, abs=5.0)


def test_a_crack_from_the_centre_along_the_load() -> None:
    m = grid()
    js = m.chain(vertical(10, 19, 26))
    g = crack_graph(m.dataset(breaks(js, [0.2 + 0.01 * k for k in range(len(js))], TENSILE)))
    centre = {i.feature: i for i in initiations(g)}["flaw0.centre"]
    assert centre.time == pytest.approx(0.2) and centre.stress == pytest.approx(40e6)
    assert centre.angle_to_flaw_deg == pytest.approx(90.0, abs=5.0)
    assert centre.angle_to_load_deg == pytest.approx(0.0, abs=5.0)
    assert centre.crack_mode == "tensile"


def test_link_times_by_union_find_match_a_brute_force_search() -> None:
    """Random breaks on the grid: the first link of every pair of features equals the
    first break after which a breadth-first search joins them."""
    m = grid()
    rng = np.random.default_rng(7)
    nj = len(m.joints)
    chosen = rng.choice(nj, size=nj // 2, replace=False)
    ev = breaks(list(chosen), list(np.sort(rng.uniform(0, 1, len(chosen)))), TENSILE)
    g = crack_graph(m.dataset(ev))
    fast = first_links(g)
    keys = g.feature_keys()
    vsets = [set(f.vertices.tolist()) for f in g.features]
    pairs = [(i, j) for i in range(len(keys)) for j in range(i + 1, len(keys))
             if not (vsets[i] & vsets[j])]

    def joined(upto: int, i: int, j: int) -> bool:
        adj: dict[int, list[int]] = {}
        for jj in g.break_joint[:upto]:
            a, b = g.joint_vertices[jj]
            adj.setdefault(int(a), []).append(int(b))
            adj.setdefault(int(b), []).append(int(a))
        seen = set(vsets[i])
        todo = list(seen)
        while todo:
            v = todo.pop()
            if v in vsets[j]:
                return True
            for u in adj.get(v, []):
                if u not in seen:
                    seen.add(u)
                    todo.append(u)
        return False

    n = len(g.break_joint)
    for i, j in pairs:
        lo, hi = 0, n + 1  # the first count of breaks that joins them (n + 1: never)
        while lo < hi:
            mid = (lo + hi) // 2
            if mid <= n and joined(mid, i, j):
                hi = mid
            else:
                lo = mid + 1
        expect = None if lo > n else lo - 1
        assert fast.get((i, j)) == expect, (keys[i], keys[j])


def test_no_flaws_leaves_the_boundary_and_the_platens() -> None:
    m = Grid(10, 20, D, [])
    js = m.chain(vertical(5, 0, 20))
    c = co.analyse(m.dataset(breaks(js, [0.1 + 0.01 * k for k in range(len(js))], TENSILE)))
    assert {lk.kind for lk in c.links} == {"through-going"}
    assert c.initiations == []
    tg = c.link("top", "bottom")
    assert tg.linked and tg.route == "cracks only" and tg.time == pytest.approx(0.29)
    assert "No flaws" in co.text_report(c)


def test_no_break_is_a_named_error() -> None:
    with pytest.raises(NoBreaksError, match="no joint broke"):
        co.analyse(grid().dataset([]))


def _write(ds, path: Path) -> Path:
    ds.to_netcdf(path)
    return path


def test_the_command_writes_the_tables(tmp_path: Path, capsys) -> None:
    m = grid()
    path = _write(m.dataset(breaks(bridge(m), BRIDGE_TIMES, TENSILE)), tmp_path / "r.nc")
    out = tmp_path / "co"
    assert cli.main(["coalescence", str(path), "-o", str(out), "--no-export"]) == 0
    text = capsys.readouterr().out
    assert "flaw 0 centre - flaw 1 centre" in text and "Network topology" in text
    data = json.loads((out / "coalescence.json").read_text())
    row = next(r for r in data["links"] if {r["a"], r["b"]} == {"flaw0.centre", "flaw1.centre"})
    assert row["linked"] and row["time"] == pytest.approx(0.40) and row["mode"] == "tensile"
    assert (out / "coalescence.csv").read_text().count("\n") == 1 + len(data["links"])
    assert (out / "initiation.csv").is_file() and (out / "network.csv").is_file()


def test_the_command_names_bad_input(tmp_path: Path, capsys) -> None:
    empty = _write(grid().dataset([]), tmp_path / "none.nc")
    assert cli.main(["coalescence", str(empty)]) == cli.EXIT_USAGE
    assert "no joint broke" in capsys.readouterr().err
    other = tmp_path / "other.nc"
    import xarray as xr

    xr.Dataset({"a": ("x", [1.0])}).to_netcdf(other)
    assert cli.main(["coalescence", str(other)]) == cli.EXIT_USAGE
    assert "not an fdem result file" in capsys.readouterr().err
    text = tmp_path / "text.nc"
    text.write_text("not netcdf")
    assert cli.main(["coalescence", str(text)]) == cli.EXIT_USAGE
    assert "not a readable NetCDF file" in capsys.readouterr().err
    assert cli.main(["coalescence", str(tmp_path / "missing.nc")]) == cli.EXIT_USAGE
    assert "no such file" in capsys.readouterr().err


# --- real runs ------------------------------------------------------------------------------

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def double_flaw_result(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The double-flaw case (cases/double_flaw.toml, alpha = 45) at h = 3 mm."""
    from conftest import run_fdem, shared_folder

    def make(out: Path) -> None:
        run_fdem(REPO / "cases" / "double_flaw.toml", out, "--element-size", "3e-3")

    return shared_folder(tmp_path_factory, "double_flaw_3mm", make) / "result.nc"


def test_the_tables_of_a_real_run_agree_with_the_event_catalogue(double_flaw_result) -> None:
    from fdem_analysis.core.io import open_result

    with open_result(double_flaw_result) as ds:
        c = co.analyse(ds)
        ev_t = np.asarray(ds["event_time"].values)
        ev_j = np.asarray(ds["event_joint"].values)
        series_t = np.asarray(ds["series_time"].values)
        last = {n: float(ds[n].values[-1]) for n in (
            "crack_length_tensile", "crack_length_shear", "crack_length_mixed",
            "broken_tensile", "broken_shear", "broken_mixed")}
    g = c.graph
    first, end = float(ev_t.min()), float(series_t[-1])
    assert g.end_time == end
    break_time = dict(zip(ev_j.tolist(), ev_t.tolist()))
    linked = [lk for lk in c.links if lk.linked]
    assert any(lk.kind == "flaw-flaw" for lk in linked)
    for lk in linked:
        # every link time is the break time of the joint that made it
        assert break_time[lk.joint] == lk.time
        assert first <= lk.time <= end
        if math.isfinite(lk.direct_time):
            assert lk.direct_time >= lk.time
            assert lk.direct_time in set(ev_t.tolist())
        assert lk.path_joints >= 1 and lk.mode in ("tensile", "shear", "mixed")
        assert sum((lk.tensile_share, lk.shear_share, lk.mixed_share)) == pytest.approx(1.0)
        # a link's path is made of joints broken by then
        assert lk.path_length > 0
    for i in c.initiations:
        if i.joint >= 0:
            assert break_time[i.joint] == i.time and i.time >= first
    # the through-going failure, where it formed, comes no later than the post-peak stop
    tg = c.through_going()
    if tg is not None:
        assert first <= tg.time <= end
    t = c.stage_times
    assert t["first_break"] == first <= t["peak"] <= t["after_peak"] <= t["end"] == end
    net = c.networks["end"]
    assert net.breaks == len(ev_t)
    # the network's crack length by class is the series' at the last sample
    for k, cls in enumerate(("tensile", "shear", "mixed")):
        assert net.length_by_class[cls] == pytest.approx(last[f"crack_length_{cls}"],
                                                         rel=1e-9, abs=1e-12)
        assert int((g.break_class == k).sum()) == last[f"broken_{cls}"]


def test_a_closed_flaw_has_both_faces_and_its_tips(run_dirs) -> None:
    from fdem_analysis.core.io import open_result

    with open_result(run_dirs["flaw45"] / "result.nc") as ds:
        c = co.analyse(ds)
    g = c.graph
    f = g.flaws[0]
    assert f.aperture == 0 and f.angle_deg == 45
    verts = g.feature("flaw0").vertices
    # the crack's vertices lie on its segment, each on both faces (one merged vertex)
    s, t = f.local(g.xy[verts])
    assert np.all(np.abs(t) < 1e-9) and np.all(np.abs(s) <= 0.5 * f.length + 1e-9)
    assert len(verts) >= 4
    assert len(g.feature("flaw0.left").vertices) and len(g.feature("flaw0.right").vertices)
    assert len(g.feature("flaw0.centre").vertices)
    assert any(i.joint >= 0 for i in c.initiations)


def test_fractopo_reads_the_export_and_agrees(double_flaw_result, tmp_path, monkeypatch) -> None:
    pytest.importorskip("geopandas")
    monkeypatch.setenv("FRACTOPO_DISABLE_CACHE", "1")
    fractopo = pytest.importorskip("fractopo")
    import geopandas as gpd

    from fdem_analysis.fracture import traces
    from fdem_analysis.core.io import open_result

    with open_result(double_flaw_result) as ds:
        c = co.analyse(ds)
    path = traces.export(c, tmp_path / "traces.gpkg")
    area = gpd.read_file(path, layer="area")
    assert area.crs is None and area.geometry.iloc[0].area == pytest.approx(c.graph.area)
    for stage in ("peak", "end"):
        ours = c.networks[stage].parameters()
        tr = gpd.read_file(path, layer=f"traces_{stage}")
        assert len(tr) == ours["branches_counted"]
        assert tr["length_m"].sum() == pytest.approx(ours["crack_length_m"], rel=1e-12)
        assert set(tr["mode"]) <= {"tensile", "shear", "mixed"}
        if stage == "end":  # the linking paths are named on the branches they run along
            linked = {f"{lk.a}-{lk.b}" for lk in c.links if lk.linked}
            named = {n for v in tr["links"] for n in v.split()}
            assert named == linked
        net = fractopo.Network(tr, area, determine_branches_nodes=True,
                               snap_threshold=traces.SNAP_THRESHOLD_M, cache_results=False)
        nodes = net.node_counts
        assert {k: nodes[k] for k in "IYXE"} == {k: ours[f"nodes_{k}"] for k in "IYXE"}
        assert len(net.branch_gdf) == ours["branches_counted"]
        theirs = net.branch_counts
        for cls in ("I - I", "C - I", "C - C", "I - E", "C - E", "E - E"):
            assert theirs.get(cls, 0) == ours[f"branches_{cls.replace(' ', '')}"], cls
        p = net.parameters
        assert p["Fracture Intensity P21"] == pytest.approx(ours["P21_per_m"], rel=1e-9)
        assert p["Number of Branches"] == pytest.approx(ours["branches_N_B"])
        assert p["Areal Frequency P20"] == pytest.approx(ours["P20_per_m2"], rel=1e-9)
        assert p["Connections per Branch"] == pytest.approx(
            ours["connections_per_branch_C_B"], rel=1e-9)


def test_a_disc_without_flaws_has_only_its_sides(run_dirs) -> None:
    from fdem_analysis.core.io import open_result

    with open_result(run_dirs["brazilian"] / "result.nc") as ds:
        c = co.analyse(ds)
        radius = float(ds.attrs["disc_radius_m"])
    g = c.graph
    assert c.initiations == [] and {lk.kind for lk in c.links} == {"through-going"}
    # the platens bear on the flats at the top and bottom of the disc
    top, bottom = g.xy[g.feature("top").vertices], g.xy[g.feature("bottom").vertices]
    assert len(top) >= 2 and np.ptp(top[:, 1]) < 1e-9 and top[0, 1] > 0.9 * radius
    assert len(bottom) >= 2 and bottom[0, 1] < -0.9 * radius
    # every outer vertex is on the circle or a flat, and on exactly one side
    sides = [g.feature(k).vertices for k in ("top", "bottom", "left", "right")]
    assert sum(len(s) for s in sides) == len(g.feature("boundary").vertices)
    assert len(np.unique(np.concatenate(sides))) == len(g.feature("boundary").vertices)
    assert np.all(np.hypot(*g.xy[g.feature("boundary").vertices].T) <= radius * (1 + 1e-9))


def test_a_killed_run_is_measured_up_to_its_last_frame(killed_result) -> None:
    """A run killed before its peak: with breaks, the tables end at the file's last
    sample; without, the named error."""
    from fdem_analysis.core.io import open_result

    with open_result(killed_result) as ds:
        assert "stop_reason" not in ds.attrs
        n_events = int(ds.sizes.get("event", 0))
        end = float(ds["series_time"].values[-1])
        if n_events == 0:
            with pytest.raises(NoBreaksError, match="no joint broke"):
                co.analyse(ds)
            return
        c = co.analyse(ds)
    assert c.stage_times["end"] == end
    assert c.networks["end"].breaks == n_events
    assert all(lk.time <= end for lk in c.links if lk.linked)


def test_an_output_folder_that_cannot_be_written_is_named(tmp_path: Path, capsys) -> None:
    m = grid()
    path = _write(m.dataset(breaks(bridge(m), BRIDGE_TIMES, TENSILE)), tmp_path / "r.nc")
    blocker = tmp_path / "file"
    blocker.write_text("a file, not a folder")
    assert cli.main(["coalescence", str(path), "-o", str(blocker / "out"), "--no-export"]) == 1
    err = capsys.readouterr().err
    assert "writing the outputs" in err and str(blocker) in err


def test_a_path_through_both_flaws_is_drawn_as_three_polylines() -> None:
    from fdem_analysis.fracture.coalescence_plots import path_runs

    m = grid()
    up, down, mid = m.chain(vertical(10, 19, 30)), m.chain(vertical(10, 10, 0)), bridge(m)
    c = co.analyse(m.dataset(breaks(up + down + mid, [0.1] * (len(up) + len(down) + 7),
                                    TENSILE)))
    runs = path_runs(c, c.link("top", "bottom"))
    assert sorted(len(r) - 1 for r in runs) == sorted([len(up), len(down), len(mid)])
    # each polyline is a chain of neighbouring vertices
    for r in runs:
        steps = np.hypot(*np.diff(c.graph.xy[r], axis=0).T)
        assert np.allclose(steps, D)
