"""The 45-degree flaw under confinement (fdem_analysis.studies.confined_flaw): the tip
crack's growth on a hand-made crack graph, and the table over meshes on synthetic rows."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from fdem_analysis.studies import confined_flaw as cf


def _graph():
    """A tip at the origin; joints along x on the nodes 0-1-2-3 (each 1 mm long, broken
    at t = 1, 2, 3 s) and a separate joint on the nodes 5-6 far off (broken at t = 1.5
    s). Joint midpoints at 0.5, 1.5, 2.5 mm and (10, 0) mm."""
    jv = np.array([[0, 1], [1, 2], [2, 3], [5, 6]])
    mid = np.array([[0.5e-3, 0.0], [1.5e-3, 0.0], [2.5e-3, 0.0], [10e-3, 0.0]])
    flaw = SimpleNamespace(tip=lambda end: np.array([0.0, 0.0]))
    feat = SimpleNamespace(flaw=0, end="a", kind="tip")
    return SimpleNamespace(joint_vertices=jv, joint_mid=mid,
                           joint_length=np.full(4, 1e-3),
                           break_joint=np.array([0, 3, 1, 2]),
                           break_time=np.array([1.0, 1.5, 2.0, 3.0]),
                           flaws=[flaw], feature=lambda key: feat)


def test_the_tip_crack_is_the_broken_set_connected_to_its_first_joint():
    g = _graph()
    length, reach = cf.wing_growth(g, "flaw0.a", 0, 2.5)
    # joints 0 and 1 (broken by t = 2.5 s) connect through node 1; joint 3 is apart
    assert length == pytest.approx(2e-3) and reach == pytest.approx(1.5e-3)
    length, reach = cf.wing_growth(g, "flaw0.a", 0, 10.0)
    assert length == pytest.approx(3e-3) and reach == pytest.approx(2.5e-3)
    assert cf.wing_growth(g, "flaw0.a", 0, 0.5) == (0.0, 0.0)


def test_the_table_over_meshes():
    """Two pressures x three meshes: the means, the t interval of q (mean 110, sd 10:
    110 +- 4.303 x 10 / sqrt 3), the modes counted, and the report's rows."""
    rows = []
    for p, q0 in ((0.0, 90e6), (10e6, 110e6)):
        for m, dq in zip((1, 2, 3), (-10e6, 0.0, 10e6)):
            rows.append({"confining_pa": p, "realisation": m, "status": "done",
                         "sigma1_pa": q0 + dq + p, "q_pa": q0 + dq,
                         "tip_initiation_share": 0.3, "tip_initiation_mode": "tensile",
                         "tip_modes": ["tensile", "shear" if p else "tensile"],
                         "tip_crack_reach_at_q_m": 0.02 if p == 0 else 0.005,
                         "through_going_mode": "shear" if p else "tensile"})
    by_p = cf.analyse(rows)
    assert [e["n_done"] for e in by_p] == [3, 3]
    q = by_p[1]["q_pa"]
    assert q["mean"] == pytest.approx(110e6)
    assert q["high"] - q["mean"] == pytest.approx(4.302652729911275 * 10e6 / math.sqrt(3),
                                                  rel=1e-6)
    assert by_p[0]["tip_modes"] == {"tensile": 6}
    assert by_p[1]["tip_modes"] == {"tensile": 3, "shear": 3}
    assert by_p[1]["through_going_mode"] == {"shear": 3}
    assert math.isnan(by_p[0]["tip_shear_share"]["mean"])
    text = cf.report(by_p, 2.5e-3, 1.0, 3600.0)
    assert "| 0 MPa | 10 MPa |" in text
    assert "| q at the peak [MPa] | 90.0 [" in text
    assert "tensile 3, shear 3" in text
    assert "Tang & Kou" in text
