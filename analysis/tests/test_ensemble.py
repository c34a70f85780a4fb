"""The ensemble statistics and verdict rules on synthetic ensembles with known answers
(no runs): intervals against a hand computation, a clear rise, no rise, an overlap that
must give "not resolved", a difference, a value within a band."""

from __future__ import annotations

import math

import numpy as np
import pytest
import xarray as xr
from scipy import stats

from fdem_analysis.ensemble import (
    difference,
    ensemble_stats,
    interval,
    trend,
    verdict_within,
)


def test_t_interval_by_hand() -> None:
    x = [84.7, 97.2, 107.6, 101.0, 92.3]
    iv = interval(x)
    m = sum(x) / 5
    sd = math.sqrt(sum((v - m) ** 2 for v in x) / 4)
    hw = 2.7764451051977987 * sd / math.sqrt(5)  # t_{0.975, 4}
    assert iv.method == "t" and iv.n == 5
    assert iv.mean == pytest.approx(m, rel=1e-12)
    assert iv.sd == pytest.approx(sd, rel=1e-12)
    assert (iv.low, iv.high) == (pytest.approx(m - hw, rel=1e-12), pytest.approx(m + hw, rel=1e-12))
    # NaN (a failed run) is left out; one value has no interval
    assert interval(x + [math.nan]).n == 5
    one = interval([3.0])
    assert one.n == 1 and one.method == "none" and math.isnan(one.low)


def test_bootstrap_for_a_skewed_sample() -> None:
    rng = np.random.default_rng(1)
    x = rng.lognormal(0.0, 1.2, size=30)
    assert abs(stats.skew(x)) > 1
    iv = interval(x)
    assert iv.method == "bootstrap"
    assert iv.low < x.mean() < iv.high
    # the percentile interval of a right-skewed mean reaches further up than down
    assert iv.high - x.mean() > x.mean() - iv.low
    assert interval(x, method="t").method == "t"


def test_trend_rules() -> None:
    rng = np.random.default_rng(2)
    alpha = np.repeat([0, 15, 30, 45, 60, 75, 90], 5).astype(float)
    # a clear rise of 1 MPa per degree, scatter 5 MPa: agrees
    rise = 80 + 1.0 * alpha + rng.normal(0, 5, alpha.size)
    v = trend(alpha, rise, "the peak rises with alpha", margin=0.1)
    assert v.verdict == "agrees" and v.low > 0 and v.p_value < 1e-6
    assert v.n == 5 and v.n_to_resolve is None
    # flat, scatter 1 MPa: any rise is below 0.1 MPa per degree: differs
    flat = 100 + rng.normal(0, 1, alpha.size)
    v = trend(alpha, flat, "the peak rises with alpha", margin=0.1)
    assert v.verdict == "differs" and v.high < 0.1
    # a small rise under a large scatter on few meshes: the interval overlaps both
    # thresholds: not resolved, and more meshes would resolve it
    few = np.repeat([0, 45, 90], 2).astype(float)
    noisy = 100 + 0.1 * few + np.array([-12.0, 12.0, 9.0, -9.0, -11.0, 11.0])
    v = trend(few, noisy, "the peak rises with alpha", margin=0.2)
    assert v.verdict == "not resolved", v.text()
    assert v.low < 0 < 0.2 < v.high and v.n_to_resolve is not None and v.n_to_resolve > 2
    assert "not resolved" in v.text() and "meshes per configuration" in v.text()


def test_difference_rules() -> None:
    single = [95.0, 100.0, 105.0, 98.0, 102.0]
    lower = [70.0, 75.0, 80.0, 73.0, 77.0]
    v = difference(lower, single, "double below single", margin=2.0)
    assert v.verdict == "agrees" and v.estimate == pytest.approx(25.0)
    # Welch by hand: the interval of the difference
    se = math.sqrt(np.var(single, ddof=1) / 5 + np.var(lower, ddof=1) / 5)
    assert v.high - v.low == pytest.approx(2 * stats.t.ppf(0.975, 8) * se, rel=1e-9)
    same = [100.0, 100.5, 99.5, 100.2, 99.8]
    v = difference(same, [100.1, 99.9, 100.0, 100.3, 99.7], "double below single", margin=2.0)
    assert v.verdict == "differs"
    v = difference([90.0, 110.0], [95.0, 115.0], "double below single", margin=2.0)
    assert v.verdict == "not resolved" and v.n_to_resolve is not None


def test_within_rules() -> None:
    iv = interval([89.0, 90.5, 91.0, 90.0, 89.5])
    assert verdict_within("about 90 MPa", iv, 90.0, 5.0).verdict == "agrees"
    assert verdict_within("about 120 MPa", iv, 120.0, 5.0).verdict == "differs"
    wide = interval([80.0, 100.0, 90.0])
    v = verdict_within("about 90 MPa", wide, 90.0, 5.0)
    assert v.verdict == "not resolved" and v.n_to_resolve > 3


def test_ensemble_stats_by_hand() -> None:
    rng = np.random.default_rng(3)
    peak = rng.normal(100, 10, size=(2, 3))
    peak[1, 2] = np.nan  # a failed run
    ds = xr.Dataset({"peak_axial_stress": (("alpha_deg", "realisation"), peak),
                     "run_name": (("alpha_deg", "realisation"), np.full((2, 3), "x", object))},
                    coords={"alpha_deg": [30, 90], "realisation": [1, 2, 3]})
    st = ensemble_stats(ds)
    assert "run_name_mean" not in st
    for i in range(2):
        row = peak[i][np.isfinite(peak[i])]
        n = len(row)
        hw = stats.t.ppf(0.975, n - 1) * row.std(ddof=1) / math.sqrt(n)
        assert float(st["peak_axial_stress_mean"][i]) == pytest.approx(row.mean())
        assert float(st["peak_axial_stress_n"][i]) == n
        assert float(st["peak_axial_stress_high"][i]) == pytest.approx(row.mean() + hw)
    assert list(st["peak_axial_stress_mean"].coords["alpha_deg"].values) == [30, 90]
    with pytest.raises(ValueError, match="no dimension"):
        ensemble_stats(ds, dim="seed")
