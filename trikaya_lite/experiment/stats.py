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

All functions are pure: they take array-likes and return floats; bad input raises ValueError.
"""
from __future__ import annotations

from collections.abc import Callable

import numpy as np

__all__ = [
    "as_sample",
    "bootstrap_ci",
    "bootstrap_coverage",
    "bootstrap_difference_ci",
    "bootstrap_prob_greater",
    "describe",
    "iqm",
    "iqr",
    "median",
    "paired_prob_greater",
    "prob_greater",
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
    return float(x[cut:x.size - cut].mean())


def _check_bootstrap(n_boot: int, confidence: float = 0.95) -> None:
    if not isinstance(n_boot, (int, np.integer)) or n_boot < 1:
        raise ValueError(f"n_boot must be a positive integer, got {n_boot!r}")
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must lie in (0, 1), got {confidence!r}")


def _resample(x: np.ndarray, n_boot: int, rng: np.random.Generator) -> np.ndarray:
    """``n_boot`` bootstrap samples of ``x`` as the rows of an (n_boot, n) array."""
    return x[rng.integers(0, x.size, size=(n_boot, x.size))]


def bootstrap_ci(values, statistic: Callable = np.mean, confidence: float = 0.95, n_boot: int = 10_000,
                 seed: int = 0) -> tuple[float, float]:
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


def bootstrap_coverage(n: int, trials: int = 2000, confidence: float = 0.95, n_boot: int = 2000,
                       seed: int = 0) -> float:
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


def bootstrap_difference_ci(a, b, confidence: float = 0.95, n_boot: int = 10_000,
                            seed: int = 0) -> tuple[float, float]:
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
    return {"n": int(x.size), "mean": float(x.mean()), "median": median(x), "iqr": iqr(x), "iqm": iqm(x),
            "ci95_mean": [lo, hi], "values": x.tolist()}
