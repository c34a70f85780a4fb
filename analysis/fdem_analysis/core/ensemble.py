"""Statistics of an ensemble of mesh realisations (``mesh.seed``) and the verdicts on the
seed paper's statements that rest on them.

Every number of one run carries the scatter of its mesh (about 12 % for a flawed peak at
1 mm, ``docs/convergence/``). Over N meshes per configuration this module gives

* :func:`interval`: the mean, the standard deviation and a 95 % confidence interval of
  the mean: Student's t, or a percentile bootstrap when the sample is skewed (|sample
  skewness| > 1 with at least 8 values; the interval says which);
* :func:`ensemble_stats`: those along the realisation dimension of a ``sweep.nc``;
* the verdicts, each from an interval of the quantity a statement is about and a
  *margin*, the smallest effect that counts:

  - :func:`verdict_positive` ("it rises", "A is below B"): **agrees** when the whole
    interval is above 0, **differs** when the whole interval is below the margin (no
    effect of the size that counts), else **not resolved**;
  - :func:`verdict_within` ("about 90 MPa"): **agrees** when the interval lies inside
    the tolerance band, **differs** when it lies wholly outside it, else **not resolved**;
  - :func:`trend` (a rise with alpha over every run): the least-squares slope with its t
    interval, and Spearman's rho with its p-value;
  - :func:`difference` (A below B): Welch's interval of mean(A) - mean(B), and
    :func:`overall_difference` over several configurations;
  - :func:`lack_of_fit` ("about linearly"): the lack-of-fit F test of a line through
    replicated points;
  - :func:`share_verdict` (a statement tested on every mesh): the share of meshes where
    it holds, against one half by its Clopper-Pearson bounds (:func:`clopper_pearson`).

  A **not resolved** verdict gives the number of meshes that would resolve it at the
  measured scatter (:attr:`Verdict.n_to_resolve`): the interval's half width falls as
  1 / sqrt(N), so N' = N (half width / distance to the nearer threshold)^2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np
import xarray as xr
from scipy import stats

#: Confidence level of every interval.
LEVEL = 0.95
#: A sample at least this large and this skewed gets a bootstrap interval.
BOOTSTRAP_MIN_N = 8
BOOTSTRAP_SKEW = 1.0
BOOTSTRAP_RESAMPLES = 10_000

VERDICTS = ("agrees", "differs", "not resolved")
#: A statement tested on every mesh (coalescence) holds on the ensemble when the one-sided
#: 95 % Clopper-Pearson lower bound of the share of meshes where it holds is above this
SHARE_MAJORITY = 0.5


@dataclass(frozen=True)
class Interval:
    """A mean, its standard deviation, N, and a confidence interval of the mean."""

    mean: float
    sd: float
    n: int
    low: float
    high: float
    method: str  # "t", "bootstrap" or "none" (fewer than 2 values)

    @property
    def half_width(self) -> float:
        return 0.5 * (self.high - self.low)


def _finite(x: Sequence[float] | np.ndarray) -> np.ndarray:
    a = np.asarray(x, dtype=float).ravel()
    return a[np.isfinite(a)]


def interval(x: Sequence[float] | np.ndarray, level: float = LEVEL, method: str = "auto",
             seed: int = 0) -> Interval:
    """The confidence interval of the mean of the finite values of ``x``.

    ``method``: ``"t"`` (Student), ``"bootstrap"`` (percentile, ``BOOTSTRAP_RESAMPLES``
    resamples from ``seed``) or ``"auto"`` (bootstrap when at least
    :data:`BOOTSTRAP_MIN_N` values are skewed beyond :data:`BOOTSTRAP_SKEW`, else t).
    """
    a = _finite(x)
    n = len(a)
    if n == 0:
        return Interval(math.nan, math.nan, 0, math.nan, math.nan, "none")
    mean = float(a.mean())
    if n < 2:
        return Interval(mean, math.nan, n, math.nan, math.nan, "none")
    sd = float(a.std(ddof=1))
    if method == "auto":
        skew = float(stats.skew(a)) if sd > 0 else 0.0
        method = "bootstrap" if n >= BOOTSTRAP_MIN_N and abs(skew) > BOOTSTRAP_SKEW else "t"
    if method == "t":
        q = float(stats.t.ppf(0.5 + 0.5 * level, n - 1))
        hw = q * sd / math.sqrt(n)
        return Interval(mean, sd, n, mean - hw, mean + hw, "t")
    if method == "bootstrap":
        boot = stats.bootstrap((a,), np.mean, n_resamples=BOOTSTRAP_RESAMPLES,
                               confidence_level=level, method="percentile",
                               rng=np.random.default_rng(seed))
        lo, hi = boot.confidence_interval
        return Interval(mean, sd, n, float(lo), float(hi), "bootstrap")
    raise ValueError(f"unknown interval method {method!r}")


def ensemble_stats(ds: xr.Dataset, dim: str = "realisation",
                   variables: Sequence[str] | None = None,
                   level: float = LEVEL) -> xr.Dataset:
    """Per configuration (every dimension but ``dim``): ``<v>_mean``, ``<v>_sd``,
    ``<v>_n``, ``<v>_low``, ``<v>_high`` of each numeric variable ``v`` over ``dim`` (t
    intervals; a failed run, NaN, is left out)."""
    if dim not in ds.dims:
        raise ValueError(f"the dataset has no dimension {dim!r} (dims: {', '.join(ds.dims)})")
    names = variables if variables is not None else [v for v in ds.data_vars
                                                     if dim in ds[v].dims]
    out = xr.Dataset()
    for v in names:
        da = ds[v]
        if dim not in da.dims or not np.issubdtype(da.dtype, np.number):
            continue
        moved = da.transpose(..., dim)
        flat = np.asarray(moved.values, dtype=float).reshape(-1, moved.shape[-1])
        ivs = [interval(row, level, method="t") for row in flat]
        shape = moved.shape[:-1]
        dims = moved.dims[:-1]
        coords = {d: moved.coords[d] for d in dims if d in moved.coords}
        for part in ("mean", "sd", "n", "low", "high"):
            vals = np.array([getattr(i, part) for i in ivs], dtype=float).reshape(shape)
            out[f"{v}_{part}"] = xr.DataArray(vals, dims=dims, coords=coords)
    out.attrs["confidence_level"] = level
    out.attrs["interval"] = "Student t of the mean over the realisations"
    return out


@dataclass(frozen=True)
class Verdict:
    """A statement tested on the ensemble: its verdict, the interval it rests on, and,
    when not resolved, the meshes per configuration that would resolve it."""

    statement: str
    verdict: str
    estimate: float
    low: float
    high: float
    n: int
    test: str
    n_to_resolve: int | None = None
    p_value: float | None = None

    def text(self) -> str:
        s = (f"{self.verdict}: {self.statement} ({self.test}: {self.estimate:.4g}, "
             f"95 % interval {self.low:.4g} to {self.high:.4g}")
        if self.p_value is not None:
            s += f", p = {self.p_value:.2g}"
        s += f"; N = {self.n})"
        if self.n_to_resolve is not None:
            s += f"; about {self.n_to_resolve} meshes per configuration would resolve it"
        return s


def _n_to_resolve(n: int, half_width: float, distance: float) -> int | None:
    if not (n > 0 and half_width > 0 and distance > 0):
        return None
    return max(n + 1, math.ceil(n * (half_width / distance) ** 2))


def verdict_positive(statement: str, estimate: float, low: float, high: float, n: int,
                     margin: float, test: str, p_value: float | None = None) -> Verdict:
    """An effect claimed to be positive: agrees when ``low > 0``, differs when ``high <
    margin`` (any effect is smaller than the margin that counts), else not resolved."""
    if not (math.isfinite(low) and math.isfinite(high)):
        return Verdict(statement, "not resolved", estimate, low, high, n, test, None, p_value)
    if low > 0:
        v, need = "agrees", None
    elif high < margin:
        v, need = "differs", None
    else:
        v = "not resolved"
        need = _n_to_resolve(n, 0.5 * (high - low), max(estimate, margin - estimate))
    return Verdict(statement, v, estimate, low, high, n, test, need, p_value)


def verdict_within(statement: str, iv: Interval, target: float, tolerance: float) -> Verdict:
    """A value claimed to be ``target`` within ``tolerance``: agrees when the interval is
    inside the band, differs when it is wholly outside, else not resolved."""
    lo_b, hi_b = target - tolerance, target + tolerance
    test = f"mean against {target:.4g} +- {tolerance:.3g}"
    if not (math.isfinite(iv.low) and math.isfinite(iv.high)):
        return Verdict(statement, "not resolved", iv.mean, iv.low, iv.high, iv.n, test)
    if lo_b <= iv.low and iv.high <= hi_b:
        v, need = "agrees", None
    elif iv.high < lo_b or iv.low > hi_b:
        v, need = "differs", None
    else:
        v = "not resolved"
        inside = lo_b <= iv.mean <= hi_b
        d = min(iv.mean - lo_b, hi_b - iv.mean) if inside else max(lo_b - iv.mean,
                                                                     iv.mean - hi_b)
        need = _n_to_resolve(iv.n, iv.half_width, d)
    return Verdict(statement, v, iv.mean, iv.low, iv.high, iv.n, test, need)


def trend(x: Sequence[float], y: Sequence[float], statement: str, margin: float,
          level: float = LEVEL) -> Verdict:
    """"``y`` rises with ``x``" over every run (pairs with a finite ``y``): the
    least-squares slope with its t interval (n - 2 degrees of freedom) tested by
    :func:`verdict_positive` against ``margin`` (a slope in units of y per unit x), and
    Spearman's rho with its one-sided p-value for a rise."""
    xa, ya = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    ok = np.isfinite(xa) & np.isfinite(ya)
    xa, ya = xa[ok], ya[ok]
    n = len(xa)
    if n < 3 or np.ptp(xa) == 0:
        return Verdict(statement, "not resolved", math.nan, math.nan, math.nan, n,
                       "least-squares slope")
    fit = stats.linregress(xa, ya)
    q = float(stats.t.ppf(0.5 + 0.5 * level, n - 2))
    lo, hi = fit.slope - q * fit.stderr, fit.slope + q * fit.stderr
    rho = stats.spearmanr(xa, ya, alternative="greater")
    # N per configuration: the runs are spread over the distinct x values
    per = max(1, round(n / len(np.unique(xa))))
    v = verdict_positive(statement, float(fit.slope), float(lo), float(hi), per, margin,
                         f"least-squares slope over {n} runs, Spearman rho = "
                         f"{float(rho.statistic):.2f}", float(rho.pvalue))
    return v


def difference(a: Sequence[float], b: Sequence[float], statement: str, margin: float,
               level: float = LEVEL) -> Verdict:
    """"``a`` is below ``b``": Welch's interval of mean(b) - mean(a) tested by
    :func:`verdict_positive` against ``margin``, with Welch's one-sided p-value."""
    aa, bb = _finite(a), _finite(b)
    na, nb = len(aa), len(bb)
    if na < 2 or nb < 2:
        return Verdict(statement, "not resolved", math.nan, math.nan, math.nan,
                       min(na, nb), "Welch difference of the means")
    d = float(bb.mean() - aa.mean())
    low, high = stats.ttest_ind(bb, aa, equal_var=False).confidence_interval(level)
    p = float(stats.ttest_ind(bb, aa, equal_var=False, alternative="greater").pvalue)
    return verdict_positive(statement, d, float(low), float(high), min(na, nb), margin,
                            "Welch difference of the means", p)


def clopper_pearson(k: int, n: int, level: float = LEVEL) -> tuple[float, float]:
    """One-sided ``level`` Clopper-Pearson bounds (lower, upper) of a share ``k / n``
    (scipy's exact binomial interval, one side each)."""
    if n == 0:
        return math.nan, math.nan
    lo = stats.binomtest(k, n, alternative="greater").proportion_ci(level, "exact").low
    hi = stats.binomtest(k, n, alternative="less").proportion_ci(level, "exact").high
    return float(lo), float(hi)


def share_verdict(k: int, n: int, level: float = LEVEL) -> tuple[str, int | None, float,
                                                                 float]:
    """A statement that holds on ``k`` of ``n`` meshes: agrees when the one-sided lower
    bound of the share is above :data:`SHARE_MAJORITY` (it holds on most meshes), differs
    when the upper bound is below it, else not resolved with the meshes that would
    resolve it at the same share (the smallest N' whose bound clears one half)."""
    lo, hi = clopper_pearson(k, n, level)
    if lo > SHARE_MAJORITY:
        return "agrees", None, lo, hi
    if hi < SHARE_MAJORITY:
        return "differs", None, lo, hi
    share = k / n if n else math.nan
    need = None
    if n and share != SHARE_MAJORITY:
        for m in range(n + 1, 501):
            km = round(share * m)
            lo_m, hi_m = clopper_pearson(km, m, level)
            if lo_m > SHARE_MAJORITY or hi_m < SHARE_MAJORITY:
                need = m
                break
    return "not resolved", need, lo, hi


def lack_of_fit(x: np.ndarray, y: np.ndarray) -> tuple[float, float, float]:
    """The lack-of-fit F test of a straight line through replicated points: (F, p, R^2 of
    the configuration means). The pure error is the scatter between the meshes of one
    angle."""
    ok = np.isfinite(x) & np.isfinite(y)
    x, y = x[ok], y[ok]
    levels = np.unique(x)
    k, n = len(levels), len(x)
    if k < 3 or n <= k:
        return math.nan, math.nan, math.nan
    fit = stats.linregress(x, y)
    resid = y - (fit.intercept + fit.slope * x)
    ss_res = float((resid ** 2).sum())
    means = np.array([y[x == v].mean() for v in levels])
    ss_pe = float(sum(((y[x == v] - m) ** 2).sum() for v, m in zip(levels, means)))
    ss_lof = ss_res - ss_pe
    df_lof, df_pe = k - 2, n - k
    if ss_pe <= 0:
        return math.inf, 0.0, math.nan
    f = (ss_lof / df_lof) / (ss_pe / df_pe)
    p = float(stats.f.sf(f, df_lof, df_pe))
    pred = fit.intercept + fit.slope * levels
    r2 = 1 - float(((means - pred) ** 2).sum()) / float(((means - means.mean()) ** 2).sum())
    return float(f), p, r2


def overall_difference(a: Sequence[np.ndarray], b: Sequence[np.ndarray], margin: float,
                       level: float = LEVEL) -> Verdict:
    """"``a`` below ``b`` over the configurations": the mean over the configurations of
    mean(b) - mean(a), its standard error from each mean's own variance and the
    Welch-Satterthwaite degrees of freedom; tested against ``margin``."""
    diffs, var_terms, dof_terms = [], [], []
    n_min = None
    for aa, bb in zip(a, b):
        aa, bb = aa[np.isfinite(aa)], bb[np.isfinite(bb)]
        if len(aa) < 2 or len(bb) < 2:
            continue
        diffs.append(bb.mean() - aa.mean())
        for s in (aa, bb):
            v = s.var(ddof=1) / len(s)
            var_terms.append(v)
            dof_terms.append(v ** 2 / (len(s) - 1))
        n = min(len(aa), len(bb))
        n_min = n if n_min is None else min(n_min, n)
    k = len(diffs)
    if not k:
        return Verdict("", "not resolved", math.nan, math.nan, math.nan, 0, "")
    d = float(np.mean(diffs))
    var = float(sum(var_terms)) / k ** 2
    se = math.sqrt(var)
    dof = (sum(var_terms) ** 2 / sum(dof_terms)) if sum(dof_terms) > 0 else 1.0
    q = float(stats.t.ppf(0.5 + 0.5 * level, dof))
    p = float(stats.t.sf(d / se, dof)) if se > 0 else math.nan
    return verdict_positive("", d, d - q * se, d + q * se, n_min or 0, margin,
                            "mean of the Welch differences", p)
