"""The ensemble statistics and verdict rules on synthetic ensembles with known answers
(no runs): intervals against a hand computation, a clear rise, no rise, an overlap that
must give "not resolved", a difference, a value within a band."""

from __future__ import annotations

import math

import numpy as np
import pytest
import xarray as xr
from scipy import stats

from fdem_analysis.core.ensemble import (
    BOOTSTRAP_RESAMPLES,
    clopper_pearson,
    difference,
    ensemble_stats,
    interval,
    lack_of_fit,
    overall_difference,
    share_verdict,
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


def test_bootstrap_equals_the_hand_written_percentile_bootstrap() -> None:
    """scipy's percentile bootstrap draws the same resamples from the same seed as the
    hand-written one it replaced (``rng.choice`` of the values, the means' quantiles), so
    the committed reports' bootstrap intervals are those it gives."""
    rng = np.random.default_rng(4)
    for n in (8, 15, 30):
        x = rng.lognormal(4.0, 0.8, size=n)
        iv = interval(x, method="bootstrap", seed=0)
        means = np.random.default_rng(0).choice(x, size=(BOOTSTRAP_RESAMPLES, n),
                                                replace=True).mean(axis=1)
        lo, hi = np.quantile(means, [0.025, 0.975])
        assert (iv.low, iv.high) == (pytest.approx(lo, rel=1e-12), pytest.approx(hi, rel=1e-12))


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
    # unequal variances and sizes: Welch-Satterthwaite's degrees of freedom
    a, b = np.array([70.0, 75.0, 81.0]), np.array([95.0, 100.0, 105.0, 90.0, 110.0, 99.0])
    v = difference(a, b, "", margin=2.0)
    va, vb = a.var(ddof=1) / 3, b.var(ddof=1) / 6
    dof = (va + vb) ** 2 / (va ** 2 / 2 + vb ** 2 / 5)
    hw = stats.t.ppf(0.975, dof) * math.sqrt(va + vb)
    d = b.mean() - a.mean()
    assert v.low == pytest.approx(d - hw, rel=1e-12)
    assert v.high == pytest.approx(d + hw, rel=1e-12)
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


# --- the ensemble report's rules: the shares of meshes, a line, over the angles ---------------


def test_clopper_pearson_by_hand() -> None:
    # k = n: the lower bound solves p^n = 1 - level; k = 0: the upper solves (1-p)^n = 1 - level
    lo, hi = clopper_pearson(5, 5)
    assert lo == pytest.approx(0.05 ** (1 / 5), rel=1e-9) and hi == 1.0
    lo, hi = clopper_pearson(0, 5)
    assert lo == 0.0 and hi == pytest.approx(1 - 0.05 ** (1 / 5), rel=1e-9)
    # 3 of 5: the binomial tail sums equal 5 % at the bounds
    lo, hi = clopper_pearson(3, 5)
    assert stats.binom.sf(2, 5, lo) == pytest.approx(0.05, abs=1e-9)
    assert stats.binom.cdf(3, 5, hi) == pytest.approx(0.05, abs=1e-9)


def test_share_verdicts() -> None:
    assert share_verdict(5, 5)[0] == "agrees"  # lower bound 0.549 > 1/2
    assert share_verdict(0, 5)[0] == "differs"
    v, need, lo, hi = share_verdict(4, 5)
    assert v == "not resolved" and lo < 0.5 < hi
    # the same share of 80 % on more meshes: the first N whose lower bound clears 1/2
    want = next(m for m in range(6, 100)
                if clopper_pearson(round(0.8 * m), m)[0] > 0.5)
    assert need == want
    # 2 of 2: not enough meshes to say (bound 0.22); 5 of 5 would be
    assert share_verdict(2, 2)[:2] == ("not resolved", 5)


def test_lack_of_fit_finds_a_bend_and_passes_a_line() -> None:
    rng = np.random.default_rng(3)
    x = np.repeat(np.arange(0.0, 91.0, 15.0), 5)
    noise = rng.normal(0, 2.0, x.size)
    f, p, r2 = lack_of_fit(x, 80 + 0.5 * x + noise)
    assert p > 0.05 and r2 > 0.95
    f, p, r2 = lack_of_fit(x, 80 + 0.01 * (x - 45) ** 2 + noise)
    assert p < 1e-6
    # by hand: the line's residual sum minus the pure error, over k - 2, against the pure
    # error over n - k
    y = 80 + 0.01 * (x - 45) ** 2 + noise
    slope, icpt = np.polyfit(x, y, 1)
    ss_res = ((y - icpt - slope * x) ** 2).sum()
    ss_pe = sum(((y[x == v] - y[x == v].mean()) ** 2).sum() for v in np.unique(x))
    want = ((ss_res - ss_pe) / 5) / (ss_pe / 28)
    assert f == pytest.approx(want, rel=1e-9)
    assert p == pytest.approx(stats.f.sf(want, 5, 28), rel=1e-9)


def test_overall_difference_by_hand() -> None:
    a = [np.array([60.0, 64.0, 62.0]), np.array([70.0, 72.0, 74.0])]
    b = [np.array([80.0, 84.0, 82.0]), np.array([75.0, 79.0, 77.0])]
    v = overall_difference(a, b, margin=3.0)
    # mean of (20, 5) = 12.5; var = (4/3 + 4/3 + 4/3 + 4/3) / 4 (each sample var 4)
    assert v.estimate == pytest.approx(12.5)
    se = math.sqrt(4 * (4.0 / 3) / 4)
    dof = (4 * 4.0 / 3) ** 2 / (4 * (4.0 / 3) ** 2 / 2)
    hw = stats.t.ppf(0.975, dof) * se
    assert v.low == pytest.approx(12.5 - hw) and v.high == pytest.approx(12.5 + hw)
    assert v.verdict == "agrees"
    # no difference at all: below a margin of 10 -> differs
    same = [np.array([60.0, 61.0, 59.0, 60.5])] * 2
    assert overall_difference(same, [s + 0.1 for s in same], margin=10.0).verdict == "differs"
