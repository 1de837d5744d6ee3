"""Statistics for few seeds (docs/sweeps.md): robust location, spread and uncertainty of a final score.

With three to ten seeds per cell the mean and the standard deviation say little, so a sweep
reports, per cell and branch,

* the median and the interquartile range (numpy's linear-interpolation percentiles),
* the interquartile mean (IQM): the mean of the middle half, i.e. the 25 % trimmed mean with
  ``floor(n / 4)`` values cut from each end (``scipy.stats.trim_mean(x, 0.25)``; Agarwal et al.,
  "Deep RL at the edge of the statistical precipice", 2021),
* a percentile bootstrap 95 % confidence interval of a statistic (the mean by default) over the
  seeds, from a seeded numpy generator so that it is reproducible, and of the difference of two
  independent samples' means,
* the probability that one branch beats another, P(X > Y): over all pairs of seeds (the
  Mann-Whitney U statistic divided by n m, ties counted one half), over seeds paired by index, and
  as the bootstrap probability that the resampled mean of X exceeds that of Y,
* how often the percentile bootstrap's interval holds the true mean at a given number of seeds
  (:func:`bootstrap_coverage`): with few seeds it is narrower than its nominal level.

The inference that decides the claims (docs/protocol.md) is scipy.stats', called here once each so that every
statistic has one home; what scipy lacks is written out:

* paired / one-sample t intervals and p-values (:func:`t_test`, ``scipy.stats.ttest_1samp``), Welch's two-sample
  t (:func:`welch_test`, ``scipy.stats.ttest_ind``), exact sign-flip and permutation p-values
  (:func:`sign_flip_p`, :func:`permutation_p`, ``scipy.stats.permutation_test``), BCa bootstrap intervals
  (:func:`bca_ci`, ``scipy.stats.bootstrap``), two one-sided tests against a margin (:func:`tost`) and the
  one-sided non-inferiority test (:func:`noninferiority_p`), both ``ttest_1samp`` with a shifted null;
* Holm's step-down adjustment (:func:`holm`; scipy has Benjamini-Hochberg only, statsmodels' ``multipletests``
  would add pandas and patsy to the course);
* power and sample size of the t tests from the noncentral t distribution (:func:`t_power`, :func:`seeds_needed`,
  :func:`min_detectable_effect`) and the chi-square upper confidence bound of a standard deviation
  (:func:`sd_upper_bound`);
* interval coverage on simulated normal data, vectorised (:func:`interval_coverage`);
* rliable's cross-task aggregates (Agarwal et al., 2021): scores normalised to zero = 0 and scripted = 1
  (:func:`normalise`), the IQM over all runs of all tasks with a stratified bootstrap interval
  (:func:`aggregate_iqm`), the run-score distribution (:func:`performance_profile`) and the probability of
  improvement (:func:`probability_of_improvement`). rliable itself installs arch, statsmodels, pandas, seaborn
  and absl-py, so these four are written out with numpy and checked against rliable 1.2.0's numbers in the tests.

All functions are pure: they take array-likes and return floats; bad input raises ValueError.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy import stats as sps

__all__ = [
    "aggregate_iqm",
    "as_sample",
    "bca_ci",
    "bootstrap_ci",
    "bootstrap_coverage",
    "bootstrap_difference_ci",
    "bootstrap_prob_greater",
    "describe",
    "holm",
    "interval_coverage",
    "iqm",
    "iqr",
    "median",
    "min_detectable_effect",
    "noninferiority_p",
    "normalise",
    "paired_prob_greater",
    "performance_profile",
    "permutation_p",
    "prob_greater",
    "probability_of_improvement",
    "sd_upper_bound",
    "seeds_needed",
    "sign_flip_p",
    "t_power",
    "t_test",
    "tost",
    "welch_test",
]


def as_sample(values, name: str = "values") -> np.ndarray:
    """``values`` as a 1-D float array; ValueError naming ``name`` if it is empty or not finite."""
    try:
        x = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a sequence of numbers, got {values!r}") from None
    if x.ndim != 1:
        raise ValueError(f"{name} must be one-dimensional, got shape {x.shape}")
    if x.size == 0:
        raise ValueError(f"{name} is empty; need at least one value")
    if not np.all(np.isfinite(x)):
        raise ValueError(f"{name} contains non-finite values: {x.tolist()}")
    return x


def median(values) -> float:
    """The sample median."""
    return float(np.median(as_sample(values)))


def iqr(values) -> float:
    """The interquartile range Q3 - Q1 (linear interpolation between order statistics)."""
    q1, q3 = np.percentile(as_sample(values), [25, 75])
    return float(q3 - q1)


def iqm(values) -> float:
    """The interquartile mean: the mean after cutting ``floor(n / 4)`` values from each end.

    Equal to ``scipy.stats.trim_mean(values, 0.25)``; for fewer than four values nothing is cut
    and it is the mean.
    """
    x = np.sort(as_sample(values))
    cut = x.size // 4
    return float(x[cut : x.size - cut].mean())


def _check_bootstrap(n_boot: int, confidence: float = 0.95) -> None:
    if not isinstance(n_boot, (int, np.integer)) or n_boot < 1:
        raise ValueError(f"n_boot must be a positive integer, got {n_boot!r}")
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must lie in (0, 1), got {confidence!r}")


def _resample(x: np.ndarray, n_boot: int, rng: np.random.Generator) -> np.ndarray:
    """``n_boot`` bootstrap samples of ``x`` as the rows of an (n_boot, n) array."""
    return x[rng.integers(0, x.size, size=(n_boot, x.size))]


def bootstrap_ci(
    values, statistic: Callable = np.mean, confidence: float = 0.95, n_boot: int = 10_000, seed: int = 0
) -> tuple[float, float]:
    """Percentile bootstrap confidence interval of ``statistic`` (default: the mean).

    Draws ``n_boot`` resamples with replacement from ``numpy.random.default_rng(seed)``, applies
    ``statistic`` to each (it must accept ``axis=1``, as numpy's reductions do, or is applied row
    by row) and returns the (1 - confidence) / 2 and (1 + confidence) / 2 percentiles. One value
    gives the degenerate interval (x, x).
    """
    x = as_sample(values)
    _check_bootstrap(n_boot, confidence)
    samples = _resample(x, n_boot, np.random.default_rng(seed))
    try:
        stats = np.asarray(statistic(samples, axis=1), dtype=float)
    except TypeError:
        stats = np.array([statistic(row) for row in samples], dtype=float)
    alpha = (1.0 - confidence) / 2.0
    lo, hi = np.percentile(stats, [100 * alpha, 100 * (1 - alpha)])
    return float(lo), float(hi)


def bootstrap_coverage(
    n: int, trials: int = 2000, confidence: float = 0.95, n_boot: int = 2000, seed: int = 0
) -> float:
    """The fraction of ``trials`` samples of ``n`` standard-normal values whose :func:`bootstrap_ci` of the
    mean holds the true mean 0: the interval's actual coverage, against its nominal ``confidence``.

    The percentile bootstrap resamples the sample's own spread (the plug-in standard deviation, divisor n)
    and ignores the t distribution's wider tails at n - 1 degrees of freedom, so with few values it is too
    narrow: on normal data it covers about three samples in four at n = 3 and five in six at n = 5 for a
    nominal 95 %.
    """
    if not (isinstance(n, (int, np.integer)) and n >= 2):
        raise ValueError(f"n must be an integer of at least 2, got {n!r}")
    if not (isinstance(trials, (int, np.integer)) and trials >= 1):
        raise ValueError(f"trials must be a positive integer, got {trials!r}")
    rng = np.random.default_rng(seed)
    held = 0
    for trial in range(trials):
        lo, hi = bootstrap_ci(rng.standard_normal(n), np.mean, confidence, n_boot, seed=trial)
        held += lo <= 0.0 <= hi
    return held / trials


def bootstrap_difference_ci(a, b, confidence: float = 0.95, n_boot: int = 10_000, seed: int = 0) -> tuple[float, float]:
    """Percentile bootstrap confidence interval of mean(A) - mean(B) for two independent samples.

    Each of the ``n_boot`` rounds draws a resample of A, then one of B (``Generator.choice`` with
    replacement, from ``numpy.random.default_rng(seed)``), and takes the difference of their means.
    """
    x, y = as_sample(a, "a"), as_sample(b, "b")
    _check_bootstrap(n_boot, confidence)
    rng = np.random.default_rng(seed)
    diffs = [rng.choice(x, x.size).mean() - rng.choice(y, y.size).mean() for _ in range(n_boot)]
    lo, hi = np.percentile(diffs, [(100 - 100 * confidence) / 2, (100 + 100 * confidence) / 2])
    return float(lo), float(hi)


def prob_greater(a, b) -> float:
    """P(A > B) over all pairs (a_i, b_j), ties counted 1/2: the Mann-Whitney U of A over n m."""
    x, y = as_sample(a, "a"), as_sample(b, "b")
    diff = x[:, None] - y[None, :]
    return float(((diff > 0).sum() + 0.5 * (diff == 0).sum()) / diff.size)


def paired_prob_greater(a, b) -> float:
    """The fraction of paired seeds i with a_i > b_i (ties 1/2); ``a`` and ``b`` must be equally long."""
    x, y = as_sample(a, "a"), as_sample(b, "b")
    if x.size != y.size:
        raise ValueError(f"paired samples need equal lengths, got {x.size} and {y.size}")
    return float(np.mean((x > y) + 0.5 * (x == y)))


def bootstrap_prob_greater(a, b, n_boot: int = 10_000, seed: int = 0) -> float:
    """The fraction of bootstrap resamples in which mean(A*) > mean(B*) (ties 1/2).

    A and B are resampled independently from ``numpy.random.default_rng(seed)``.
    """
    x, y = as_sample(a, "a"), as_sample(b, "b")
    _check_bootstrap(n_boot)
    rng = np.random.default_rng(seed)
    mx, my = _resample(x, n_boot, rng).mean(1), _resample(y, n_boot, rng).mean(1)
    return float(np.mean((mx > my) + 0.5 * (mx == my)))


def describe(values, n_boot: int = 10_000, seed: int = 0) -> dict:
    """n, mean, median, IQR, IQM and the bootstrap 95 % CI of the mean of ``values``, as a dict."""
    x = as_sample(values)
    lo, hi = bootstrap_ci(x, np.mean, 0.95, n_boot, seed)
    return {
        "n": int(x.size),
        "mean": float(x.mean()),
        "median": median(x),
        "iqr": iqr(x),
        "iqm": iqm(x),
        "ci95_mean": [lo, hi],
        "values": x.tolist(),
    }


# ---------------------------------------------------------------------- inference for the claims (docs/protocol.md)
def _two_or_more(values, name: str = "values") -> np.ndarray:
    x = as_sample(values, name)
    if x.size < 2:
        raise ValueError(f"{name} needs at least 2 values for a t interval, got {x.size}")
    return x


def _check_confidence(confidence: float) -> None:
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must lie in (0, 1), got {confidence!r}")


def t_test(values, confidence: float = 0.95) -> dict:
    """The one-sample (for paired differences: the paired) Student t interval of the mean and its two-sided p
    against 0 (``scipy.stats.ttest_1samp``): n, mean, sd (divisor n - 1), se, df, ci, p.

    Values that are all equal have no spread: the interval is the point and p is 0 (or 1 if they are all 0).
    """
    x = _two_or_more(values)
    _check_confidence(confidence)
    mean, sd = float(x.mean()), float(x.std(ddof=1))
    out = {"n": int(x.size), "mean": mean, "sd": sd, "se": float(sd / np.sqrt(x.size)), "df": int(x.size - 1)}
    if sd == 0.0:
        return {**out, "ci": (mean, mean), "p": 1.0 if mean == 0.0 else 0.0}
    res = sps.ttest_1samp(x, 0.0)
    ci = res.confidence_interval(confidence)
    return {**out, "ci": (float(ci.low), float(ci.high)), "p": float(res.pvalue)}


def welch_test(a, b, confidence: float = 0.95) -> dict:
    """Welch's two-sample t interval of mean(A) - mean(B) and its two-sided p (``scipy.stats.ttest_ind``,
    ``equal_var=False``): diff, ci, p, df."""
    x, y = _two_or_more(a, "a"), _two_or_more(b, "b")
    _check_confidence(confidence)
    diff = float(x.mean() - y.mean())
    if x.std() == 0.0 and y.std() == 0.0:
        return {"diff": diff, "ci": (diff, diff), "p": 1.0 if diff == 0.0 else 0.0, "df": float(x.size + y.size - 2)}
    res = sps.ttest_ind(x, y, equal_var=False)
    ci = res.confidence_interval(confidence)
    return {"diff": diff, "ci": (float(ci.low), float(ci.high)), "p": float(res.pvalue), "df": float(res.df)}


def _mean_last(x, axis=-1):
    return np.mean(x, axis=axis)


def _diff_of_means(x, y, axis=-1):
    return np.mean(x, axis=axis) - np.mean(y, axis=axis)


def sign_flip_p(values, n_resamples: int = 100_000, seed: int = 0) -> float:
    """The two-sided sign-flip (paired permutation) p-value of mean(values) = 0 (``scipy.stats.permutation_test``,
    ``permutation_type='samples'``): exact, over all 2^n sign patterns, while 2^n <= ``n_resamples``; else
    ``n_resamples`` random ones from ``seed``. With n paired seeds it is never below 2 / 2^n (0.0625 at n = 5)."""
    x = as_sample(values)
    res = sps.permutation_test(
        (x,),
        _mean_last,
        permutation_type="samples",
        vectorized=True,
        n_resamples=n_resamples,
        alternative="two-sided",
        rng=seed,
    )
    return float(res.pvalue)


def permutation_p(a, b, n_resamples: int = 100_000, seed: int = 0) -> float:
    """The two-sided permutation p-value of mean(A) = mean(B) for independent samples (``scipy.stats.
    permutation_test``, ``permutation_type='independent'``; exact while the relabellings fit in ``n_resamples``)."""
    x, y = as_sample(a, "a"), as_sample(b, "b")
    res = sps.permutation_test(
        (x, y),
        _diff_of_means,
        permutation_type="independent",
        vectorized=True,
        n_resamples=n_resamples,
        alternative="two-sided",
        rng=seed,
    )
    return float(res.pvalue)


def bca_ci(values, confidence: float = 0.95, n_resamples: int = 9999, seed: int = 0) -> tuple[float, float]:
    """The BCa bootstrap interval of the mean (``scipy.stats.bootstrap``, ``method='BCa'``, ``rng=seed``).

    It too covers less than its nominal level with few values (:func:`interval_coverage`: about 84 % at n = 5,
    92 % at n = 20 for a nominal 95 % on normal data), so the protocol shows it from ``bootstrap_min_n`` seeds on
    and lets the t interval decide. All-equal values give the point interval.
    """
    x = _two_or_more(values)
    _check_confidence(confidence)
    if np.ptp(x) == 0.0:
        return float(x[0]), float(x[0])
    ci = sps.bootstrap(
        (x,), _mean_last, vectorized=True, method="BCa", confidence_level=confidence, n_resamples=n_resamples, rng=seed
    ).confidence_interval
    return float(ci.low), float(ci.high)


def _shifted_p(x: np.ndarray, null: float, alternative: str) -> float:
    """``ttest_1samp(x, null, alternative)``'s p; for values without spread, 0 or 1 by which side they lie."""
    if np.ptp(x) == 0.0:
        side = x[0] > null if alternative == "greater" else x[0] < null
        return 0.0 if side else 1.0
    return float(sps.ttest_1samp(x, null, alternative=alternative).pvalue)


def tost(values, margin: float, alpha: float = 0.05) -> dict:
    """Two one-sided t tests (TOST) of |mean(values)| < ``margin``: p_lower of H0 mean <= -margin, p_upper of
    H0 mean >= margin, p = max of the two (equivalence at level alpha when p < alpha), and the (1 - 2 alpha) t
    interval, which lies inside (-margin, margin) exactly when p < alpha."""
    x = _two_or_more(values)
    if not (np.isfinite(margin) and margin > 0):
        raise ValueError(f"margin must be a positive number, got {margin!r}")
    if not 0.0 < alpha < 0.5:
        raise ValueError(f"alpha must lie in (0, 0.5), got {alpha!r}")
    lower, upper = _shifted_p(x, -margin, "greater"), _shifted_p(x, margin, "less")
    return {
        "p_lower": lower,
        "p_upper": upper,
        "p": max(lower, upper),
        "ci": t_test(x, 1 - 2 * alpha)["ci"],
        "margin": float(margin),
    }


def noninferiority_p(values, margin: float) -> float:
    """The one-sided t test of mean(values) < ``margin`` (H0: mean >= margin): its p-value."""
    x = _two_or_more(values)
    if not (np.isfinite(margin) and margin >= 0):
        raise ValueError(f"margin must be a number >= 0, got {margin!r}")
    return _shifted_p(x, margin, "less")


def holm(pvalues) -> np.ndarray:
    """Holm's step-down adjusted p-values (Holm 1979): the i-th smallest p times (m - i + 1), made monotone,
    capped at 1. Rejecting where the adjusted p < alpha controls the family-wise error rate at alpha."""
    p = as_sample(pvalues, "pvalues")
    if np.any((p < 0) | (p > 1)):
        raise ValueError(f"p-values must lie in [0, 1], got {p.tolist()}")
    order = np.argsort(p, kind="stable")
    adjusted = np.minimum(1.0, np.maximum.accumulate((p.size - np.arange(p.size)) * p[order]))
    out = np.empty_like(p)
    out[order] = adjusted
    return out


# ---------------------------------------------------------------------- power and sample size
KINDS = ("greater", "parity", "noninferior")


def _nct_sf(x, df, ncp):
    """``scipy.stats.nct.sf``, with the normal limit sf(x - ncp) where scipy's series returns NaN (large df and
    ncp; there the noncentral t is normal to many digits)."""
    with np.errstate(all="ignore"):
        value = np.asarray(sps.nct.sf(x, df, ncp), dtype=float)
    return np.where(np.isnan(value), sps.norm.sf(np.asarray(x) - np.asarray(ncp)), value)


def t_power(
    effect: float,
    sd: float,
    n,
    alpha: float = 0.05,
    kind: str = "greater",
    margin: float | None = None,
    two_sample: bool = False,
):
    """The power of the protocol's t tests at ``n`` seeds (an int or an array), from the noncentral t.

    ``kind`` 'greater': the two-sided paired t test at ``alpha`` when the true mean difference is ``effect``
    (exact). 'noninferior': the one-sided test of mean < ``margin`` at ``alpha`` when the truth is ``effect``
    (exact). 'parity': TOST against ``margin`` when the truth is ``effect``, by the usual bound
    P(both one-sided tests reject) >= P(first) + P(second) - 1 (the exact power needs Owen's Q; at n >= 5 the
    bound is within a few points). ``two_sample``: two independent groups of ``n`` each, ``sd`` the SD of one
    draw's difference, sqrt(sd_a^2 + sd_b^2); df = 2n - 2 (Welch's df at equal spreads).
    """
    if kind not in KINDS:
        raise ValueError(f"kind must be one of {KINDS}, got {kind!r}")
    if not (np.isfinite(sd) and sd > 0):
        raise ValueError(f"sd must be a positive number, got {sd!r}")
    if kind != "greater" and not (margin is not None and margin > 0):
        raise ValueError(f"a {kind} claim needs a positive margin, got {margin!r}")
    n = np.asarray(n, dtype=float)
    if np.any(n < 2):
        raise ValueError(f"n must be at least 2, got {n.tolist()}")
    df = 2 * n - 2 if two_sample else n - 1
    scale = np.sqrt(n) / sd
    if kind == "greater":
        crit = sps.t.ppf(1 - alpha / 2, df)
        ncp = effect * scale
        power = _nct_sf(crit, df, ncp) + 1.0 - _nct_sf(-crit, df, ncp)
    else:
        crit = sps.t.ppf(1 - alpha, df)
        power = _nct_sf(crit, df, (margin - effect) * scale)
        if kind == "parity":
            power = np.maximum(0.0, power + _nct_sf(crit, df, (margin + effect) * scale) - 1.0)
    return float(power) if power.ndim == 0 else power


def seeds_needed(
    effect: float,
    sd: float,
    alpha: float = 0.05,
    power: float = 0.8,
    kind: str = "greater",
    margin: float | None = None,
    two_sample: bool = False,
    n_max: int = 100_000,
) -> int | None:
    """The smallest n >= 2 (per group if ``two_sample``) whose :func:`t_power` reaches ``power``; None if even
    ``n_max`` does not (an effect of 0 on a 'greater' claim never does)."""
    if not 0.0 < power < 1.0:
        raise ValueError(f"power must lie in (0, 1), got {power!r}")
    lo = 2
    while lo <= n_max:  # scan in blocks so that typical answers cost one vectorised call
        ns = np.arange(lo, min(n_max, 4 * lo + 200) + 1)
        reached = np.flatnonzero(np.atleast_1d(t_power(effect, sd, ns, alpha, kind, margin, two_sample)) >= power)
        if reached.size:
            return int(ns[reached[0]])
        lo = int(ns[-1]) + 1
    return None


def min_detectable_effect(
    n: int, sd: float, alpha: float = 0.05, power: float = 0.8, kind: str = "greater", two_sample: bool = False
) -> float:
    """What ``n`` seeds can decide with ``power``: for 'greater' the smallest true effect the test detects, for
    'parity' / 'noninferior' the smallest margin it can show when the truth is 0 (``scipy.optimize.brentq``)."""
    from scipy.optimize import brentq

    high = sd * 1.0

    def gap(x):  # noqa: E306
        return (
            t_power(x, sd, n, alpha, "greater", None, two_sample)
            if kind == "greater"
            else t_power(0.0, sd, n, alpha, kind, x, two_sample)
        ) - power

    while gap(high) < 0:
        high *= 2
    return float(brentq(gap, 1e-12 * sd, high, xtol=1e-9 * sd))


def sd_upper_bound(sd: float, n: int, confidence: float = 0.95) -> float:
    """The one-sided chi-square upper confidence bound of a normal standard deviation from a sample SD ``sd``
    (divisor n - 1) of ``n`` values: sd sqrt((n - 1) / chi2_{1 - confidence}(n - 1))."""
    _check_confidence(confidence)
    if not (isinstance(n, (int, np.integer)) and n >= 2):
        raise ValueError(f"n must be an integer of at least 2, got {n!r}")
    return float(sd * np.sqrt((n - 1) / sps.chi2.ppf(1 - confidence, n - 1)))


def interval_coverage(
    method: str, n: int, trials: int = 4000, confidence: float = 0.95, seed: int = 0, n_resamples: int = 2000
) -> float:
    """The fraction of ``trials`` samples of ``n`` standard-normal values whose interval of the mean holds 0.

    ``method``: 't' (:func:`t_test`), 'bca' or 'percentile' (``scipy.stats.bootstrap``, all trials in one
    vectorised call). The t interval is exact on normal data; the bootstraps fall short with few values.
    """
    if not (isinstance(n, (int, np.integer)) and n >= 2):
        raise ValueError(f"n must be an integer of at least 2, got {n!r}")
    if not (isinstance(trials, (int, np.integer)) and trials >= 1):
        raise ValueError(f"trials must be a positive integer, got {trials!r}")
    x = np.random.default_rng(seed).standard_normal((trials, n))
    if method == "t":
        ci = sps.ttest_1samp(x, 0.0, axis=-1).confidence_interval(confidence)
    elif method in ("bca", "percentile"):
        ci = sps.bootstrap(
            (x,),
            _mean_last,
            vectorized=True,
            axis=-1,
            method="BCa" if method == "bca" else method,
            confidence_level=confidence,
            n_resamples=n_resamples,
            batch=500,
            rng=seed + 1,
        ).confidence_interval
    else:
        raise ValueError(f"method must be 't', 'bca' or 'percentile', got {method!r}")
    return float(np.mean((ci.low <= 0.0) & (0.0 <= ci.high)))


# ---------------------------------------------------------------------- rliable's cross-task aggregates
def normalise(values, zero: float, scripted: float) -> np.ndarray:
    """Scores on the scale zero policy = 0, scripted policy = 1: (x - zero) / (scripted - zero)."""
    x = as_sample(values)
    if not np.isfinite(scripted - zero) or scripted == zero:
        raise ValueError(f"normalising needs distinct finite zero and scripted scores, got {zero!r}, {scripted!r}")
    return (x - zero) / (scripted - zero)


def _tasks(per_task, name: str = "per_task") -> list[np.ndarray]:
    items = list(per_task.values()) if isinstance(per_task, dict) else list(per_task)
    if not items:
        raise ValueError(f"{name} needs at least one task's scores")
    return [as_sample(v, f"{name}[{i}]") for i, v in enumerate(items)]


def aggregate_iqm(per_task, confidence: float = 0.95, n_boot: int = 2000, seed: int = 0) -> tuple[float, float, float]:
    """IQM over all runs of all tasks (``scipy.stats.trim_mean(all, 0.25)``, rliable's ``aggregate_iqm``) and its
    stratified percentile bootstrap interval: each round resamples every task's runs with replacement within that
    task (rliable's ``StratifiedBootstrap``). ``per_task``: one array of (normalised) run scores per task.
    Returns (iqm, low, high)."""
    tasks = _tasks(per_task)
    _check_bootstrap(n_boot, confidence)
    rng = np.random.default_rng(seed)
    point = float(sps.trim_mean(np.concatenate(tasks), 0.25))
    boot = np.concatenate([_resample(x, n_boot, rng) for x in tasks], axis=1)
    iqms = sps.trim_mean(boot, 0.25, axis=1)
    lo, hi = np.percentile(iqms, [50 * (1 - confidence), 50 * (1 + confidence)])
    return point, float(lo), float(hi)


def performance_profile(per_task, taus) -> np.ndarray:
    """rliable's run-score distribution: for each threshold tau, the fraction of runs scoring above tau, averaged
    over tasks (each task weighs the same whatever its number of runs)."""
    tasks = _tasks(per_task)
    t = np.atleast_1d(np.asarray(taus, dtype=float))
    return np.mean([np.mean(x[:, None] > t[None, :], axis=0) for x in tasks], axis=0)


def probability_of_improvement(per_task_x, per_task_y) -> float:
    """rliable's probability of improvement P(X > Y): per task the Mann-Whitney P(x > y) over all pairs of runs
    (:func:`prob_greater`, ties one half), averaged over tasks."""
    xs, ys = _tasks(per_task_x, "per_task_x"), _tasks(per_task_y, "per_task_y")
    if len(xs) != len(ys):
        raise ValueError(f"X and Y need the same tasks, got {len(xs)} and {len(ys)}")
    return float(np.mean([prob_greater(x, y) for x, y in zip(xs, ys)]))
