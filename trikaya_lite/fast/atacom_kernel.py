"""ATACOM's control step after the CasADi call, compiled (numba): Algorithm 2.1, lines 7-10, in one call.

:class:`~trikaya_lite.atacom.Atacom` (Algorithm 2.1 in numpy) evaluates c, J_c and psi with CasADi (Eqs. 3.28, 3.30, 3.31), then
does a few dozen numpy calls on arrays of 2-9 elements: the SVD of J_c, its pseudo-inverse and null
space (Eqs. 3.22-3.23), the null space's orientation, the projection (Eq. 3.32 with error correction),
the slack's integration and the truncation. Each call does almost nothing, so on the Circular Track
that chain costs ~110 us per step, nearly all of it Python and numpy dispatch. :func:`tangent_step` is
the same chain, step by step, as one compiled function; :class:`CompiledAtacom` is ``Atacom`` taking it
(``trikaya_lite.make(..., atacom_kernel='compiled')``, the default).

Same algorithm, not the same bits: the SVD and the determinant are LAPACK's (``gesdd``, ``getrf``
through numba's binding to SciPy's LAPACK, not numpy's), and the small products are summed in loops
where numpy calls BLAS, so a step agrees with ``Atacom``'s (``atacom_kernel='numpy'``) to rounding (1e-15 relative,
measured in tests/test_atacom_kernel.py), and a trajectory to what its dynamics make of that.

Rank-deficient Jacobians (degenerate states) and the RCEF basis are not handled here: the kernel
says so and :class:`CompiledAtacom` takes :class:`Atacom`'s numpy path for that state.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..atacom import FLAT, RANK_EPS, Atacom, integrate_slack, state_slack, truncate_acceleration

__all__ = ["ATACOM_KERNELS", "CompiledAtacom", "controller_class", "tangent_step", "tangent_step_rows"]

ATACOM_KERNELS = ("compiled", "numpy")  # CompiledAtacom, or Atacom's own numpy calls


def controller_class(kernel: str) -> type[Atacom]:
    """The ATACOM controller of ``kernel``: :class:`CompiledAtacom` ('compiled') or :class:`Atacom` ('numpy')."""
    if kernel not in ATACOM_KERNELS:
        raise ValueError(f"atacom_kernel must be one of {ATACOM_KERNELS}, got {kernel!r}")
    return CompiledAtacom if kernel == "compiled" else Atacom


class CompiledAtacom(Atacom):
    """:class:`~trikaya_lite.atacom.Atacom` whose steps after the CasADi call are :func:`tangent_step` (one call).

    The SVD basis only: with ``basis='rcef'``, without CSM, and for a rank-deficient J_c the step is
    ``Atacom``'s own. ``step_batch`` row k is bit for bit ``step`` of state k, as ``Atacom``'s is.
    """

    def step(self, q: np.ndarray, dq: np.ndarray, alpha: np.ndarray) -> np.ndarray:
        """Algorithm 2.1, lines 6-10, lines 7-10 compiled (:func:`tangent_step`)."""
        if self.csm and self.basis_kind == "svd":
            alpha = np.minimum(np.maximum(alpha, -1.0), 1.0)
            if self.slack == "state":  # line 2 instead of line 10, as Atacom.step
                self.viability(q, dq, np.zeros(self.G))
                self.mu = state_slack(self.viability.c[self.F :])
            v = self.viability
            v(q, dq, self.mu)
            ddq, mu_next = np.empty(self.n), np.empty(self.G)
            N, raw = np.empty((self.n + self.G, self.action_dim)), np.empty(self.n + self.G)
            if tangent_step(
                v.J_c,
                v.c,
                v.psi,
                alpha,
                dq,
                self.mu,
                self.K_c,
                self.alpha_scale,
                self.a_max,
                self.v_max,
                self.K_q,
                self.reference_basis,
                self.dt,
                self.slack == "canonical",
                ddq,
                mu_next,
                N,
                raw,
            ):
                self.last_basis, self.last_ddq_untruncated, self.last_dmu = N, raw[: self.n], raw[self.n :]
                self.mu = mu_next
                return ddq
        return super().step(q, dq, alpha)  # a rank-deficient state: the numpy path (clipping twice changes nothing)

    def step_batch(self, q: np.ndarray, dq: np.ndarray, alpha: np.ndarray, mu: np.ndarray):
        """:meth:`Atacom.step_batch` on :func:`tangent_step_rows`: row k is bit for bit :meth:`step` of state k."""
        if not (self.csm and self.basis_kind == "svd"):
            return super().step_batch(q, dq, alpha, mu)
        alpha = np.minimum(np.maximum(alpha, -1.0), 1.0)
        if self.slack == "state":  # line 2 instead of line 10, as Atacom.step_batch
            mu = self.reset_batch(q, dq)
        v = self._viability_for(q.shape[0])
        v(q, dq, mu)
        K = q.shape[0]
        ddq, mu_next = np.empty((K, self.n)), np.empty((K, self.G))
        N, raw = np.empty((K, self.n + self.G, self.action_dim)), np.empty((K, self.n + self.G))
        ok = np.empty(K, dtype=np.bool_)
        tangent_step_rows(
            v.J_c,
            v.c,
            v.psi,
            alpha,
            dq,
            mu,
            self.K_c,
            self.alpha_scale,
            self.a_max,
            self.v_max,
            self.K_q,
            self.reference_basis,
            self.dt,
            self.slack == "canonical",
            ddq,
            mu_next,
            N,
            raw,
            ok,
        )
        for k in np.flatnonzero(~ok):  # rank-deficient rows: the numpy path, as step takes it
            ddq_k, dmu_k, _ = self.project(q[k], dq[k], alpha[k], mu[k])
            mu_next[k] = integrate_slack(mu[k], dmu_k, self.dt, self.slack)
            ddq[k] = truncate_acceleration(ddq_k, dq[k], self.a_max, self.v_max, self.K_q)
        return ddq, mu_next


@njit(cache=True)
def tangent_step(
    J_c, c, psi, alpha, dq, mu, K_c, alpha_scale, a_max, v_max, K_q, T0, dt, canonical, ddq, mu_next, N, raw
):
    """One ATACOM control step from the viability terms of one state (Algorithm 2.1, lines 7-10).

    In:  J_c [m, w], c [m], psi [m] (Eqs. 3.28-3.31, m = F + G, w = n + G), alpha [n - F] clipped to [-1, 1]
         by the caller (as ``Atacom.step`` does), q_dot [n],
         mu [G]; the gains K_c [m], a_max, v_max, K_q [n]; T_0 [w, n - F]; Delta T; ``canonical``.
    Out: q_ddot [n] (line 9, as :func:`~trikaya_lite.atacom.truncate_acceleration`), mu_{k+1} [G] (line 10, as
         :func:`~trikaya_lite.atacom.integrate_slack`), N_c [w, n - F] and the untruncated [q_ddot; mu_dot] [w],
         written in place. Returns False, writing nothing, if J_c is rank deficient (numpy's rank rule, as
         ``Atacom._pinv_and_null_space``): the caller takes the numpy path.

        [q_ddot; mu_dot] = -J_c^+ (K_c c + psi) + N_c (a_max alpha)          (line 8, Eq. 3.32)

    J_c^+ = V S^-1 U^T and N_c's columns from one SVD of J_c (Eqs. 3.22-3.23), N_c aligned with T_0
    (orthogonal Procrustes) and oriented by det([J_c; N_c^T]) > 0, as ``Atacom._oriented``.
    """
    m, w = J_c.shape
    n = dq.shape[0]
    k = w - m
    U, s, Vh = np.linalg.svd(J_c)  # full: Vh [w, w], its last k rows span the null space
    if not s[m - 1] > RANK_EPS * max(m, w) * s[0]:
        return False
    # the drift -J_c^+ (K_c c + psi) = -V_m S^-1 U^T e, without forming J_c^+
    e = K_c * c + psi
    y = np.zeros(m)
    for r in range(m):
        acc = 0.0
        for i in range(m):
            acc += U[i, r] * e[i]
        y[r] = acc / s[r]
    # the null-space basis, aligned with T_0 (Procrustes: null W Vh2 with W S2 Vh2 = svd(null^T T_0))
    null = Vh[m:].T.copy()
    if k == 1:
        N[:, :] = null
    else:
        W, s2, Vh2 = np.linalg.svd(null.T @ T0)
        if s2[k - 1] > FLAT:
            N[:, :] = null @ (W @ Vh2)
        else:
            N[:, :] = null
    square = np.empty((w, w))
    square[:m] = J_c
    square[m:] = N.T
    if np.linalg.det(square) < 0.0:
        for i in range(w):
            N[i, k - 1] = -N[i, k - 1]
    scaled = alpha_scale * alpha
    # line 8, then line 10 on the untruncated mu_dot (as the reference), then line 9
    for i in range(w):
        drift = 0.0
        for r in range(m):
            drift -= Vh[r, i] * y[r]
        tangent = 0.0
        for j in range(k):
            tangent += N[i, j] * scaled[j]
        out = drift + tangent
        raw[i] = out
        if i < n:
            upper = max(min(a_max[i], -K_q[i] * (dq[i] - v_max[i])), -a_max[i])
            lower = min(max(-a_max[i], -K_q[i] * (dq[i] + v_max[i])), a_max[i])
            ddq[i] = min(max(out, lower), upper)
        else:
            nxt = mu[i - n] + out * dt
            mu_next[i - n] = abs(nxt) if canonical else nxt
    return True


@njit(cache=True)
def tangent_step_rows(
    J_c, c, psi, alpha, dq, mu, K_c, alpha_scale, a_max, v_max, K_q, T0, dt, canonical, ddq, mu_next, N, raw, ok
):
    """:func:`tangent_step` for K states: J_c [K, m, w], ...; out ddq [K, n], mu_next [K, G], N [K, w, k], raw [K, w].

    ``ok[k]`` is False for a rank-deficient row, which is left for the caller's numpy path.
    """
    for row in range(J_c.shape[0]):
        ok[row] = tangent_step(
            J_c[row],
            c[row],
            psi[row],
            alpha[row],
            dq[row],
            mu[row],
            K_c,
            alpha_scale,
            a_max,
            v_max,
            K_q,
            T0,
            dt,
            canonical,
            ddq[row],
            mu_next[row],
            N[row],
            raw[row],
        )
