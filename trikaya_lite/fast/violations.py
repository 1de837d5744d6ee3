"""The per-step constraint violations (Section 5.1.3) compiled: :func:`trikaya_lite.metrics.step_violations`'s twin.

Every env step reports them: four numpy reductions on arrays of 1-12 entries cost about 15 µs of dispatch,
these loops about 1 µs. max, abs and one subtraction are exact, so the values are the numpy reference's bit for
bit (tests/test_metrics.py); a NaN anywhere makes the result NaN, as numpy's max does.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["step_violations", "step_violations_rows"]


@njit(cache=True, inline="always")
def _larger(a, b):
    """max(a, b), NaN if either is NaN (numpy's max; Python's and C's fmax drop a NaN)."""
    return a if (a >= b or a != a) else b


@njit(cache=True)
def step_violations(f, g, dq, v_max):
    """:func:`trikaya_lite.metrics.step_violations` as one compiled loop: ``(c, c_dq)`` of one step."""
    c = -np.inf
    for x in f:
        c = _larger(c, abs(x))
    for x in g:
        c = _larger(c, x)
    c_dq = -np.inf
    for i in range(dq.shape[0]):
        c_dq = _larger(c_dq, abs(dq[i]) - v_max[i])
    return c, c_dq


@njit(cache=True)
def step_violations_rows(f, g, dq, v_max):
    """:func:`step_violations` of K states, row by row: f [K, F], g [K, G], dq [K, n] -> c [K], c_dq [K]."""
    K = dq.shape[0]
    c, c_dq = np.empty(K), np.empty(K)
    for k in range(K):
        c[k], c_dq[k] = step_violations(f[k], g[k], dq[k], v_max)
    return c, c_dq
