"""The calibration and convergence commands: their pure parts by hand, and a real
calibration at h = 5 mm (small, fast runs) for the files, the coupled keys and the
resume."""

from __future__ import annotations

import json
import math
import tomllib
from pathlib import Path

import pytest

from fdem_analysis import cli
from fdem_analysis.studies.calibrate import MAX_STEP_FACTOR, next_value, round_sig
from fdem_analysis.studies.convergence import (describe, observed, parse_limits,
                                               realization_stats)
from fdem_analysis.studies.study import run_cost
from fdem_analysis.sweeps.sweepfile import RunSpec, SweepError

REPO = Path(__file__).resolve().parents[2]


def test_round_sig() -> None:
    assert round_sig(6216543.2) == 6.217e6
    assert round_sig(10.9638) == 10.96
    assert round_sig(0.0) == 0.0


def test_next_value_power_law_then_secant() -> None:
    # one point, exponent 1: x (target / y)
    assert math.isclose(next_value([(9.2e6, 12.7e6)], 9.2e6, 1e6, 5e7, 1.0),
                        9.2e6 * 9.2 / 12.7, rel_tol=1e-12)
    # exponent 0.25: x (target / y)^4
    assert math.isclose(next_value([(300.0, 200e6)], 209e6, 1.0, 1e5, 0.25),
                        300.0 * (209 / 200) ** 4, rel_tol=1e-12)
    # two points on y = 2 x^0.5 (log-log slope 0.5): the secant lands on the target
    pts = [(4.0, 4.0), (9.0, 6.0)]
    assert math.isclose(next_value(pts, 5.0, 0.1, 100.0, 1.0), 6.25, rel_tol=1e-12)
    # a flat response would throw the search far: the step is limited
    assert math.isclose(next_value([(10.0, 5.0)], 50.0, 0.1, 1e9, 0.01),
                        10.0 * MAX_STEP_FACTOR, rel_tol=1e-12)
    # and kept in bounds
    assert next_value([(10.0, 5.0)], 50.0, 0.1, 12.0, 1.0) == 12.0


def test_observed_order_by_hand() -> None:
    # f(h) = 10 + 2 h^2 at h = 0.5, 1, 2: changes 1.5 and 6, order ln(4)/ln(2) = 2
    hs = [2.0, 0.5, 1.0]
    vals = [10 + 2 * h * h for h in hs]
    o = observed(hs, vals)
    assert math.isclose(o["order"], 2.0, rel_tol=1e-12)
    f = [10.5, 12.0, 18.0]
    assert math.isclose(o["spread_finest3"], (18 - 10.5) / (sum(f) / 3), rel_tol=1e-12)
    # not monotone: no order
    assert observed([0.5, 1.0, 2.0], [10.0, 11.0, 10.5])["order"] is None
    text = describe(o)
    assert "observed order 2.00" in text and "changed it by -12.5 %" in text
    # changes that grow as the mesh refines: a negative formal order, not asymptotic
    grow = describe(observed([1e-3, 1.5e-3, 2.5e-3], [107.58, 105.28, 104.82]))
    assert "the changes grow as the mesh refines" in grow, grow
    # a last change near zero: a huge formal order, not asymptotic either
    flat = describe(observed([0.5e-3, 0.7e-3, 1e-3], [10.19, 10.16, 9.24]))
    assert "small against the one before" in flat, flat


def test_realization_stats_by_hand() -> None:
    def run(h: float, v: float | None) -> dict:
        return {"h_m": h, "value": v}

    nominal = [run(0.7e-3, 10.0), run(1e-3, 9.0), run(2.5e-3, 8.0)]
    others = [run(0.68e-3, 8.0), run(0.72e-3, 9.0), run(0.97e-3, 9.5), run(1.03e-3, None),
              run(1.2e-3, 1.0)]
    st = realization_stats(nominal, others)
    # 2.5 mm has no realisation; 1.03 mm has no value; 1.2 mm is 20 % away: not counted
    assert [x["h_m"] for x in st] == [0.7e-3, 1e-3]
    a, b = st
    assert (a["n"], a["mean"], a["min"], a["max"]) == (3, 9.0, 8.0, 10.0)
    assert math.isclose(a["std"], 1.0, rel_tol=1e-12)  # sample std of 8, 9, 10
    assert b["n"] == 2 and math.isclose(b["mean"], 9.25) and math.isclose(
        b["std"], math.sqrt(0.125), rel_tol=1e-12)


def test_realization_table_sets_the_scatter_beside_the_change() -> None:
    """The 45-degree flaw's realisations: 100, 102, 99 MPa at 1 mm (mean 100.33, sample
    std 1.53 = 1.5 %, range 3 MPa = 3.0 %) against the 2.0 % change from 98 MPa at 1.5 mm;
    the realisations' own group is not a row of the nominal table."""
    from fdem_analysis.studies.convergence import _table

    def run(h: float, v: float) -> dict:
        return {"h_m": h, "value": v * 1e6, "triangles": 1, "wall_time_s": 1.0}

    nominal = [run(1e-3, 100.0), run(1.5e-3, 98.0)]
    others = [run(0.97e-3, 102.0), run(1.03e-3, 99.0)]
    g = {"key": "flaw45", "label": "45-degree single flaw, peak axial stress", "runs": nominal,
         "observed": observed([r["h_m"] for r in nominal], [r["value"] for r in nominal]),
         "realizations": realization_stats(nominal, others)}
    extra = {"key": "flaw45_realizations", "label": "x", "runs": others,
             "observed": observed([r["h_m"] for r in others], [r["value"] for r in others])}
    text = _table([g, extra])
    assert "45-degree single flaw, peak stress over mesh realisations" in text
    assert "| 1 | 3 | 102.00 (0.97), 100.00 (1), 99.00 (1.03) | 100.33 | 1.53 (1.5 %) |" in text
    assert ("At 1 mm one mesh scatters by 1.5 % (std, 3 meshes; range 3.0 %), against the "
            "2.0 % change from 1.5 mm.") in text
    assert "flaw45_realizations" not in text
    # the first breaks are the Brazilian disc's validity measure: no empty column for the flaw
    assert "first breaks" not in text and "| 1.53 (1.5 %) | 99.00-102.00 |\n" in text
    fb = {"first_abs_y_over_r": 0.21, "platen_breaks_before_initiation": 0, "events": 10,
          "max_abs_y_over_r": 0.25, "mean_damage_type": 0.1}
    disc = [dict(run(1e-3, 9.0), first_breaks=fb), dict(run(1.5e-3, 9.5), first_breaks=fb)]
    more = [dict(run(1.02e-3, 9.4), first_breaks=dict(fb, first_abs_y_over_r=0.29))]
    b = {"key": "brazilian", "label": "Brazilian", "runs": disc,
         "observed": observed([r["h_m"] for r in disc], [r["value"] for r in disc]),
         "realizations": realization_stats(disc, more)}
    disc_text = _table([b])
    assert "range [MPa] | first breaks |" in disc_text
    assert ("| 9.20 | 0.28 (3.1 %) | 9.00-9.40 | first at \\|y\\| <= 0.29 R; 0 at the "
            "platens before the initiation |") in disc_text


def test_min_element_size_per_test() -> None:
    assert parse_limits(None) == {}
    assert parse_limits(["1e-3", "brazilian=5e-4"]) == {"": 1e-3, "brazilian": 5e-4}
    assert parse_limits(["ucs=2e-3", "ucs=1e-3"]) == {"ucs": 1e-3}
    with pytest.raises(SweepError, match="unknown test 'disc'"):
        parse_limits(["disc=1e-3"])
    for bad in ("ucs=", "-1e-3", "nan", "ucs=abc"):
        with pytest.raises(SweepError, match="positive number"):
            parse_limits([bad])


def test_run_cost_by_hand() -> None:
    def spec(text: str) -> RunSpec:
        return RunSpec("s", "r", {}, text, Path("."))

    rect = spec('[geometry]\nwidth = 0.06\nheight = 0.12\n[mesh]\nelement_size = 1e-3\n')
    disc = spec('[geometry]\nshape = "disc"\nradius = 0.0254\n[mesh]\nelement_size = 5e-4\n')
    assert math.isclose(run_cost(rect), 0.06 * 0.12 / 1e-9, rel_tol=1e-12)
    assert math.isclose(run_cost(disc), math.pi * 0.0254 ** 2 / 1.25e-10, rel_tol=1e-12)
    assert run_cost(disc) > run_cost(rect)


def test_calibrate_runs_couples_and_resumes(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "cal"
    argv = ["calibrate", "-o", str(out), "--element-size", "5e-3", "--threads", "1",
            "--max-runs", "2", "--start-tensile-strength", "7e6", "--brazilian-tolerance", "0.5", "--ucs-tolerance", "0.5"]
    code = cli.main(argv)
    text = capsys.readouterr().out
    result = json.loads((out / "calibration.json").read_text())
    assert code == 0, text
    assert "| stage | parameter |" in text and (out / "calibration.md").read_text() in text
    b_case = tomllib.loads((REPO / "cases" / "brazilian.toml").read_text())["material"]
    br, ucs = result["stages"]
    assert br["key"] == "material.tensile_strength" and 1 <= len(br["runs"]) <= 2
    assert br["runs"][0]["value"] == 7e6
    for run in br["runs"]:
        case = tomllib.loads((Path(run["folder"]) / "case.toml").read_text())
        ft, gi = case["material"]["tensile_strength"], case["material"]["fracture_energy_i"]
        # G_I follows f_t^2 (4 significant digits)
        want = b_case["fracture_energy_i"] * (ft / b_case["tensile_strength"]) ** 2
        assert math.isclose(gi, want, rel_tol=1e-3), (gi, want)
        assert case["mesh"]["element_size"] == 5e-3
        assert abs(run["measured"] / 9.2e6 - 1) == pytest.approx(abs(run["relative_error"]))
    # the UCS runs carry stage 1's values
    for run in ucs["runs"]:
        case = tomllib.loads((Path(run["folder"]) / "case.toml").read_text())
        for key, v in br["set"].items():
            sec, name = key.split(".")
            assert case[sec][name] == v
    assert result["calibrated"]["material.tensile_strength"] == br["value"]
    # a second invocation reuses every run
    assert cli.main(argv) == 0
    again = json.loads((out / "calibration.json").read_text())
    assert all(r["reused"] for st in again["stages"] for r in st["runs"])
    assert again["calibrated"] == result["calibrated"]
