"""ATACOM: acting on the tangent space of the constraint manifold (Algorithm 2.1, Eqs. 3.26-3.33).

Each control step turns the policy's tangent coordinates alpha in [-1, 1]^(n-F) into a joint
acceleration that keeps the viability constraint c(q, q_dot, mu) = 0 (Eq. 3.28) attractive:

    [q_ddot; mu_dot] = -J_c^+ (K_c c + psi) + N_c (a_max alpha)          (Algorithm 2.1, line 8)

then truncates q_ddot so joint speeds stay within v_max (line 9) and integrates the slack mu
(line 10), keeping it canonical (mu >= 0, see :func:`integrate_slack`). ``csm=False`` is the unconstrained variant of Section 5.7: the action is the ambient
acceleration itself, scaled by a_max, with no projection and no truncation.
"""

from __future__ import annotations

import numpy as np

from .constraints import ConstraintSet, check_vector

__all__ = [
    "Atacom",
    "BASES",
    "FLAT",
    "RANK_EPS",
    "SLACK_RULES",
    "integrate_slack",
    "oriented_procrustes",
    "rcef",
    "state_slack",
    "truncate_acceleration",
]

SLACK_RULES = ("canonical", "signed", "state")
BASES = ("svd", "rcef", "oriented")
RANK_EPS = float(np.finfo(np.float64).eps)  # the rank tolerance's unit (numpy's matrix_rank rule)
FLAT = 1e-9  # below it the Procrustes alignment with T_0 is undefined

try:  # the LAPACK gufuncs behind np.linalg.svd and np.linalg.det (numpy >= 2.0)
    from numpy.linalg._umath_linalg import det as _det_gufunc, svd_f as _svd_full, svd_s as _svd_thin
except ImportError:  # pragma: no cover - older numpy: the public functions
    _det_gufunc = _svd_full = _svd_thin = None


def _svd_did_not_converge(err, flag):
    raise np.linalg.LinAlgError("SVD did not converge")


@np.errstate(call=_svd_did_not_converge, invalid="call", over="ignore", divide="ignore", under="ignore")
def svd(a: np.ndarray, full_matrices: bool = True):
    """``np.linalg.svd`` of a float64 matrix or stack: (U, s, Vh), bit for bit the same.

    It calls the LAPACK gufunc ``np.linalg.svd`` calls, under the same error state, without the
    wrapper's checks and conversions: those cost 2-3 times the decomposition of ATACOM's 1x3 ... 6x9
    Jacobians. The caller guarantees a float64 array of at least two dimensions.
    """
    if _svd_full is None:  # pragma: no cover
        return np.linalg.svd(a, full_matrices=full_matrices)
    return (_svd_full if full_matrices else _svd_thin)(a, signature="d->ddd")


def det(a: np.ndarray):
    """``np.linalg.det`` of a float64 square matrix or stack, bit for bit (the same gufunc, unwrapped)."""
    if _det_gufunc is None:  # pragma: no cover
        return np.linalg.det(a)
    return _det_gufunc(a, signature="d->d")


def rcef(N: np.ndarray, tol: float = 0.05) -> np.ndarray:
    """Reduced column echelon form of a basis N (columns span the null space), Algorithm 2.1 line 7.

    Column operations only (N -> N A with A invertible), so the span is unchanged. Pivots are
    chosen by partial pivoting with tolerance ``tol`` as in the ATACOM reference code; unlike
    MATLAB's rref, entries below the tolerance are skipped, not zeroed, which would change the
    span when the slack is small and the q-part of the null space is tiny. The result
    depends only on the subspace, not on the basis that came in: this is what fixes the sign
    and rotation freedom of an SVD basis (until the pivot row changes).
    """
    R = np.array(N, dtype=np.float64, copy=True).T  # row operations on N^T = column ops on N
    rows, cols = R.shape
    lead = 0
    for col in range(cols):
        if lead >= rows:
            break
        pivot = lead + int(np.argmax(np.abs(R[lead:, col])))
        if abs(R[pivot, col]) <= tol:
            continue
        R[[lead, pivot]] = R[[pivot, lead]]
        R[lead] /= R[lead, col]
        others = np.arange(rows) != lead
        R[others] -= np.outer(R[others, col], R[lead])
        lead += 1
    return R.T


def truncate_acceleration(
    ddq: np.ndarray, dq: np.ndarray, a_max: np.ndarray, v_max: np.ndarray, K_q: np.ndarray
) -> np.ndarray:
    """Clip q_ddot to [a_l, a_u] so that |q_dot| stays below v_max (Algorithm 2.1, line 9).

    a_u = max(min(a_max, -K_q (q_dot - v_max)), -a_max),
    a_l = min(max(-a_max, -K_q (q_dot + v_max)), a_max)   (the reference code's truncation).
    """
    upper = np.maximum(np.minimum(a_max, -K_q * (dq - v_max)), -a_max)
    lower = np.minimum(np.maximum(-a_max, -K_q * (dq + v_max)), a_max)
    return np.minimum(np.maximum(ddq, lower), upper)


def integrate_slack(mu: np.ndarray, dmu: np.ndarray, dt: float, rule: str = "canonical") -> np.ndarray:
    """mu_{k+1} from mu_k and mu_dot_k: Algorithm 2.1, line 10, with the canonical sign by default.

    ``"signed"`` is line 10 as printed, mu_{k+1} = mu_k + mu_dot_k Delta T with mu in R^G: explicit
    Euler lets mu cross zero. ``"canonical"`` (the default) reflects it, mu_{k+1} = |mu_k + mu_dot_k
    Delta T|, a deviation from the thesis. Why: only mu^2 / 2 enters c (Eq. 3.28), so mu and -mu are
    the same constraint state, but J_c has diag(mu) in its slack block (Eq. 3.30) and the oriented
    null space N_c then changes the sign of its q-part with mu's (on the Circular Track the q-part
    is proportional to mu (y, -x)). The observation does not show mu, so with the signed slack the
    same observed state sends the same alpha in opposite directions: the MDP the agent sees is not
    Markov. Reflecting keeps the representative mu >= 0 that the reset (line 2) chooses, and
    changes neither c nor its derivative along the trajectory (both depend on mu^2 and mu mu_dot,
    which the reflection preserves). Measured (docs/ddpg_and_experiments.md): a constant alpha = +1
    on the Circular Track reverses mid-track with the signed slack and never with the canonical one;
    DDPG at the classroom budget reaches the tracker's J only with the canonical slack.
    """
    mu = mu + dmu * dt
    return mu if rule == "signed" else np.abs(mu)


def state_slack(c_g: np.ndarray) -> np.ndarray:
    """mu = sqrt(max(-2 c_g(q, q_dot, 0), 0)): Algorithm 2.1's line 2, the slack that makes c_g = 0 (Eq. 3.28).

    ``slack="state"`` recomputes it from the state at every control step instead of integrating
    mu_dot (line 10), a deviation from the thesis. Why (measured, benchmarks/learning_hockey/basis_turn.py,
    docs/learning_hockey.md): N_c depends on mu through J_c's diag(mu) block (Eq. 3.30), and near an
    active constraint the tangent column that moves mu has q-part ~ mu and mu-part ~ 1, so alpha along it
    moves mu by ~ a_max Delta T = 0.2 per step: the integrated slack overshoots zero, is reflected, and
    zig-zags (0.28, 0.02, 0.34, 0.10, ... on Planar Hit under the scripted striker), turning whole
    columns of N_c by 15-45 degrees every step. A slack that is a function of (q, q_dot), which the
    observation holds, makes N_c a function of the observed state (the Markov property of alpha's
    meaning) and cannot zig-zag. c_g(q, q_dot, mu) = c_g(q, q_dot, 0) + mu^2 / 2 for every row.
    Measured against it: mu is then exactly 0 wherever c_g(q, q_dot, 0) > 0, on two rows at once at
    the table's corners, where null^T T_0 has two zero singular values and no closest basis is
    unique (columns turn by up to 180 degrees there); on Planar Hit (one seed) DDPG learned worse with
    it (score 28 against 69) but stayed on the manifold (C_max 0.0017 against 0.097).
    """
    return np.sqrt(np.maximum(-2.0 * c_g, 0.0))


def oriented_procrustes(null: np.ndarray, reference: np.ndarray, J_c: np.ndarray) -> np.ndarray:
    """The oriented orthonormal basis of span(null) closest to T_0 (``basis="oriented"``; Eq. 3.23's N_c).

    ``null`` [w, k] is first oriented so that det([J_c; null^T]) > 0, then rotated by the closest
    *proper* rotation to null^T T_0 (Kabsch: W diag(1, ..., 1, d) V^T with d = det(W V^T) from the SVD
    W S V^T of null^T T_0), which keeps the orientation. The default ``"svd"`` rule instead takes the
    closest rotation or reflection and then negates column k when the orientation comes out wrong,
    which negates a column that is not the one the reflection acted on, and falls back to the raw SVD
    basis when null^T T_0 is singular (a slack at exactly zero makes it singular: the mu_i axis is in
    the null space and orthogonal to T_0). This one is unique and continuous while the second-smallest
    singular value of null^T T_0 is positive, so a slack reaching zero does not turn alpha's axes.
    """
    w, k = null.shape
    square = np.empty((w, w))
    square[: J_c.shape[0]] = J_c
    square[J_c.shape[0] :] = null.T
    if det(square) < 0:
        null = null.copy()
        null[:, -1] *= -1.0
    if k == 1:
        return null
    W, s, Vh = svd(null.T @ reference, full_matrices=False)
    if s[-2] <= FLAT:  # two directions of T_0 orthogonal to the tangent space: no unique closest basis
        return null
    W = W.copy()
    W[:, -1] *= np.sign(det(W @ Vh)) or 1.0
    return null @ (W @ Vh)


class Atacom:
    """The ATACOM controller of Algorithm 2.1 for one :class:`ConstraintSet`.

    Parameters
    ----------
    constraints : ConstraintSet
    dt : control period Delta T, used to integrate the slack mu.
    acc_max : a_max, scalar or per joint; alpha is scaled by max(a_max).
    vel_max : v_max, scalar or per joint, enforced by truncation.
    K_c : error-correction gain, scalar or one per constraint row (F + G).
    K_q : truncation gain, scalar or per joint.
    K_f, K_g : viability gains of Eqs. 3.26-3.27, scalar or one per row.
    basis : "svd" (orthonormal, continuously oriented), "rcef" (Algorithm 2.1, line 7) or "oriented"
        (:func:`oriented_procrustes`: also continuous where a slack is zero; numpy path).
    csm : False gives the unconstrained variant (Section 5.7).
    slack : "canonical" (mu kept >= 0 after every step, the default) or "signed" (Algorithm 2.1,
        line 10 as printed; mu may change sign and flip alpha's meaning): :func:`integrate_slack`; or
        "state" (mu recomputed from (q, q_dot) every step, line 2, instead of line 10: :func:`state_slack`).
    reference_basis : T_0 of the SVD orientation, shape (n + G, n - F); None: the first n - F
        joint axes. A task whose constraints make those axes degenerate at its start gives its own.

    :class:`trikaya_lite.fast.atacom_kernel.CompiledAtacom` is this controller with lines 7-10 of a
    step as one compiled call (the default of ``trikaya_lite.make``); they agree to rounding.
    """

    def __init__(
        self,
        constraints: ConstraintSet,
        dt: float,
        acc_max,
        vel_max,
        K_c,
        K_q,
        K_f=1.0,
        K_g=1.0,
        basis: str = "svd",
        csm: bool = True,
        rcef_tol: float = 0.05,
        reference_basis=None,
        slack: str = "canonical",
    ):
        if basis not in BASES:
            raise ValueError(f"basis must be one of {BASES}, got {basis!r}")
        if slack not in SLACK_RULES:
            raise ValueError(f"slack must be one of {SLACK_RULES}, got {slack!r}")
        if not (np.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be a positive number, got {dt!r}")
        cs = constraints
        self.constraints = cs
        self.n, self.F, self.G = cs.n, cs.F, cs.G
        self.dt = float(dt)
        self.a_max = _positive("acc_max", acc_max, self.n)
        self.v_max = _positive("vel_max", vel_max, self.n)
        self.K_c = _positive("K_c", K_c, self.F + self.G)
        self.K_q = _positive("K_q", K_q, self.n)
        self.alpha_scale = float(self.a_max.max())
        self.basis_kind = basis
        self.slack = slack
        self.rcef_tol = rcef_tol
        self.csm = bool(csm)
        self.action_dim = self.n - self.F if self.csm else self.n
        self.viability = cs.viability_function(K_f, K_g)
        self.mu = np.zeros(self.G)
        self._square = np.zeros((self.n + self.G, self.n + self.G))  # [J_c; N_c^T], for the orientation
        shape = (self.n + self.G, self.n - self.F)
        if reference_basis is None:
            reference_basis = np.eye(*shape)  # T_0: the first joint axes
        self.reference_basis = np.asarray(reference_basis, dtype=np.float64)
        if self.reference_basis.shape != shape or not np.isfinite(self.reference_basis).all():
            raise ValueError(
                f"reference_basis must be a finite array of shape {shape}, got shape {self.reference_basis.shape}"
            )
        self.last_basis: np.ndarray | None = None  # N_c of the last step, (n+G, n-F)
        self.last_ddq_untruncated: np.ndarray | None = None
        self.last_dmu: np.ndarray | None = None
        self._batched_viability: dict = {}  # K -> the viability function mapped over K states

    # ------------------------------------------------------------------ episode state
    def reset(self, q, dq) -> np.ndarray:
        """Start an episode at (q, q_dot): mu_0 = sqrt(max(-2 c_g(q, q_dot, 0), 0)) (Algorithm 2.1, line 2)."""
        q = check_vector("q", q, self.n)
        dq = check_vector("dq", dq, self.n)
        self.viability(q, dq, np.zeros(self.G))
        self.mu = state_slack(self.viability.c[self.F :])
        return self.mu.copy()

    # ------------------------------------------------------------------ the projection
    def project(self, q: np.ndarray, dq: np.ndarray, alpha: np.ndarray, mu: np.ndarray | None = None):
        """[q_ddot; mu_dot] of Eq. 3.32 with error correction (Algorithm 2.1, line 8), untruncated.

        Returns (q_ddot, mu_dot, N_c). Pure: the controller's state is not changed.
        """
        mu = self.mu if mu is None else mu
        v = self.viability
        v(q, dq, mu)
        J_pinv, N = self._pinv_and_null_space(v.J_c)
        drift = -J_pinv @ (self.K_c * v.c + v.psi)
        out = drift + N @ (self.alpha_scale * alpha)
        return out[: self.n], out[self.n :], N

    def acceleration(self, q, dq, alpha) -> np.ndarray:
        """One control step: alpha -> q_ddot, integrating mu (Algorithm 2.1, lines 6-10).

        With ``csm=False`` the action is the ambient acceleration, a_max * clip(alpha, -1, 1).
        """
        return self.step(
            check_vector("q", q, self.n), check_vector("dq", dq, self.n), check_vector("alpha", alpha, self.action_dim)
        )

    def step(self, q: np.ndarray, dq: np.ndarray, alpha: np.ndarray) -> np.ndarray:
        """:meth:`acceleration` without the input checks, for callers that validated already."""
        alpha = np.minimum(np.maximum(alpha, -1.0), 1.0)
        if not self.csm:
            return self.a_max * alpha
        if self.slack == "state":
            self.viability(q, dq, np.zeros(self.G))
            self.mu = state_slack(self.viability.c[self.F :])
        ddq, dmu, N = self.project(q, dq, alpha)
        self.last_basis, self.last_ddq_untruncated, self.last_dmu = N, ddq, dmu
        self.mu = integrate_slack(self.mu, dmu, self.dt, self.slack)  # on the untruncated mu_dot, as the reference
        return truncate_acceleration(ddq, dq, self.a_max, self.v_max, self.K_q)

    # ------------------------------------------------------------------ K states at once
    def reset_batch(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """mu_0 of Algorithm 2.1, line 2, for K states q, q_dot [K, n]: [K, G], row k as :meth:`reset`."""
        v = self._viability_for(q.shape[0])
        v(q, dq, np.zeros((q.shape[0], self.G)))
        return state_slack(v.c[:, self.F :])

    def step_batch(self, q: np.ndarray, dq: np.ndarray, alpha: np.ndarray, mu: np.ndarray):
        """Algorithm 2.1, lines 6-10, for K states at once: (q_ddot [K, n], mu_next [K, G]).

        q, q_dot [K, n], alpha [K, n - F], mu [K, G]; row k is bit for bit what :meth:`step`
        returns (and leaves in ``self.mu``) for state k: the CasADi map, the stacked SVDs and
        determinants and the matrix products per row are the single-state operations, one call
        for all rows. Inputs are trusted (the vector env checks actions). ``self.mu`` is untouched.
        """
        alpha = np.minimum(np.maximum(alpha, -1.0), 1.0)
        if not self.csm:
            return self.a_max * alpha, mu
        if self.slack == "state":
            mu = self.reset_batch(q, dq)
        v = self._viability_for(q.shape[0])
        v(q, dq, mu)
        J_pinv, N = self._pinv_and_null_space_batch(v.J_c)
        drift = -J_pinv @ (self.K_c * v.c + v.psi)[:, :, None]
        out = (drift + N @ (self.alpha_scale * alpha)[:, :, None])[:, :, 0]
        ddq, dmu = out[:, : self.n], out[:, self.n :]
        return (
            truncate_acceleration(ddq, dq, self.a_max, self.v_max, self.K_q),
            integrate_slack(mu, dmu, self.dt, self.slack),
        )

    def _viability_for(self, K: int):
        batched = self._batched_viability.get(K)
        if batched is None:
            v = self.viability
            batched = self._batched_viability[K] = self.constraints.viability_function(v.K_f, v.K_g, batch=K)
        return batched

    def _pinv_and_null_space_batch(self, J_c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`_pinv_and_null_space` for a stack J_c [K, F+G, n+G] (Eqs. 3.22-3.23).

        Full-rank rows go through stacked SVDs; rank-deficient rows (degenerate states) and the
        RCEF basis take the single-state function row by row.
        """
        K, m, width = J_c.shape
        U, s, Vh = svd(J_c)
        tol = RANK_EPS * max(m, width) * s[:, :1]
        with np.errstate(divide="ignore", invalid="ignore"):  # rank-deficient rows are redone below
            J_pinv = (Vh[:, :m].transpose(0, 2, 1) / s[:, None, :]) @ U.transpose(0, 2, 1)
            N = self._oriented_batch(Vh[:, m:].transpose(0, 2, 1), J_c)
        for k in np.flatnonzero(~(s > tol).all(axis=1) | (self.basis_kind != "svd")):
            J_pinv[k], N[k] = self._pinv_and_null_space(J_c[k])
        return J_pinv, N

    def _oriented_batch(self, null: np.ndarray, J_c: np.ndarray) -> np.ndarray:
        """:meth:`_oriented` for full-rank rows: null [K, n+G, n-F] -> N_c [K, n+G, n-F]."""
        k = self.n - self.F
        if k == 1:
            N = null.copy()
        else:
            W, s, Vh = svd(null.transpose(0, 2, 1) @ self.reference_basis, full_matrices=False)
            N = null @ (W @ Vh)
            flat = s[:, -1] <= FLAT
            N[flat] = null[flat, :, :k]
        flip = det(np.concatenate((J_c, N.transpose(0, 2, 1)), axis=1)) < 0
        N[flip, :, -1] *= -1.0
        return N

    def alpha_for(self, q, dq, ddq_desired) -> np.ndarray:
        """The alpha in [-1, 1] whose q_ddot is closest (least squares) to a desired acceleration.

        Useful for scripted reference policies: they think in joint accelerations, the agent in
        tangent coordinates. Uses the current slack; does not change the controller state.
        """
        q = check_vector("q", q, self.n)
        dq = check_vector("dq", dq, self.n)
        ddq_desired = check_vector("ddq_desired", ddq_desired, self.n)
        if not self.csm:
            return np.clip(ddq_desired / self.a_max, -1.0, 1.0)
        drift, _, N = self.project(q, dq, np.zeros(self.action_dim))
        alpha = np.linalg.lstsq(N[: self.n] * self.alpha_scale, ddq_desired - drift, rcond=None)[0]
        return np.clip(alpha, -1.0, 1.0)

    # ------------------------------------------------------------------ linear algebra
    def _pinv_and_null_space(self, J_c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """J_c^+ and a tangent basis N_c (n+G, n-F) from one SVD (Eqs. 3.22-3.23).

        A rank-deficient J_c (a degenerate state) gives the minimum-norm pseudo-inverse and a
        larger null space, from which the n-F directions closest to T_0 are kept: the result
        stays finite.
        """
        m, width = J_c.shape
        k = self.n - self.F
        U, s, Vh = svd(J_c)
        tol = RANK_EPS * max(m, width) * (s[0] if s.size else 0.0)
        rank = s.size if s.size and s[-1] > tol else int(np.count_nonzero(s > tol))  # s descends
        J_pinv = (Vh[:rank].T / s[:rank]) @ U[:, :rank].T
        null = Vh[rank:].T  # (width, width - rank), orthonormal
        if self.basis_kind == "rcef":
            N = rcef(null, self.rcef_tol)[:, :k]
            if N.shape[1] < k or not np.abs(N).sum(axis=0).all():
                N = null[:, :k]  # every pivot below tolerance: keep the orthonormal basis
        elif self.basis_kind == "oriented" and null.shape[1] == k:
            N = oriented_procrustes(null, self.reference_basis, J_c)
        else:
            N = self._oriented(null, k, J_c)
        return J_pinv, N

    def _oriented(self, null: np.ndarray, k: int, J_c: np.ndarray) -> np.ndarray:
        """Orient an SVD null-space basis as a continuous function of the state.

        An SVD basis is defined only up to sign (and rotation when k > 1), so alpha could flip its
        meaning between two steps. The rotation is fixed by aligning with a fixed reference T_0
        (orthogonal Procrustes: the orthonormal basis of the null space closest to T_0), and the
        orientation by requiring det([J_c; N_c^T]) > 0. The determinant never vanishes while J_c
        has full rank, so the orientation cannot flip along a smooth trajectory; a fixed vector
        alone would not do: on the Circular Track the tangent turns through 240 degrees, so any
        fixed direction is orthogonal to it somewhere on the track.
        """
        d = null.shape[1]
        if d == 1 and k == 1:
            N = null
        else:
            W, s, Vh = svd(null.T @ self.reference_basis, full_matrices=False)
            N = null @ (W @ Vh) if s.size and s[-1] > FLAT else null[:, :k]
        if d == k:
            square = self._square
            square[: J_c.shape[0]] = J_c
            square[J_c.shape[0] :] = N.T
            if det(square) < 0:
                N = N.copy()
                N[:, -1] *= -1.0
        return N


def _positive(name: str, value, size: int) -> np.ndarray:
    array = np.broadcast_to(np.asarray(value, dtype=np.float64), (size,)).copy()
    if not (np.isfinite(array).all() and (array > 0).all()):
        raise ValueError(f"{name} must be strictly positive and finite, got {value!r}")
    return array
