"""Graders of the exercise notebooks.

Each ``check_*`` function takes the student's function, calls it on a few inputs and compares
with the package's reference (or with a property every correct answer has). It prints one line
when everything matches and raises ``AssertionError`` otherwise, with a hint: which input, what
was expected, what came back, and, for the usual mistakes, what probably went wrong. It never
shows the solution's code.

Conventions: arrays are numpy float arrays (CasADi ``DM`` and lists are accepted and converted),
Jacobians have one row per constraint and one column per coordinate, vectors are 1-D.
"""
from __future__ import annotations

import functools
from typing import Callable, Iterable

import numpy as np

__all__ = ["CHECKERS", "check_discounted_returns", "check_bellman_backup", "check_horizon_seconds",
           "check_circle_jacobian", "check_circle_curvature", "check_planar_arm_jacobian",
           "check_constraint_jacobian", "check_null_space", "check_tangent_acceleration"]

CHECKERS: dict[str, Callable] = {}
"""Every checker by name, with its ``title`` (used by the grade table and the tests)."""

Hint = tuple[Callable[[np.ndarray], bool], str]


def checker(title: str):
    """Register a checker under its function name, with a human title for the grade table."""
    def register(function):
        @functools.wraps(function)
        def wrapped(student_function, *args, **kwargs):
            if not callable(student_function):
                raise AssertionError(f"{title}: pass your function itself (without calling it), "
                                     f"got {type(student_function).__name__} {student_function!r}")
            cases = function(student_function, *args, **kwargs)
            last_failure.clear()
            print(f"\u2714 {title}: passed ({cases} cases)")
        wrapped.title = title
        CHECKERS[function.__name__] = wrapped
        return wrapped
    return register


# ---------------------------------------------------------------------------------- machinery
def _fmt(value) -> str:
    if isinstance(value, np.ndarray):
        if value.ndim >= 2 and value.size > 16:
            return f"<{'x'.join(map(str, value.shape))} array>"
        if value.dtype == bool:
            return np.array2string(value.astype(int), separator=" ", threshold=12)
        return np.array2string(value, precision=4, suppress_small=True, threshold=12, max_line_width=100)
    if isinstance(value, float):
        return f"{value:.6g}"
    return repr(value)


def _describe(name: str, args: dict) -> str:
    shown = ", ".join(f"{k}={_fmt(v)}" for k, v in args.items())
    call = f"{name}({shown})"
    if "array>" in shown:
        call += "\n  (the full inputs are in trikaya_lite.course.checks.last_failure['args'])"
    return call


last_failure: dict = {}
"""The inputs of the last failed case, to reproduce it: ``student_function(*last_failure["args"].values())``."""


def _call(student, name: str, args: dict):
    """Call the student's function positionally; turn every failure into a readable AssertionError."""
    last_failure.clear()
    last_failure.update(function=name, args=args)
    copies = [np.array(v, copy=True) if isinstance(v, np.ndarray) else v for v in args.values()]
    try:
        return student(*copies)
    except NotImplementedError:
        raise AssertionError(f"{name} is not implemented yet (it still raises NotImplementedError): replace "
                             f"that line with your code, run its cell, then this one again.") from None
    except Exception as error:
        raise AssertionError(f"{_describe(name, args)} raised {type(error).__name__}: {error}") from error


def _as_array(value, call: str) -> np.ndarray:
    try:
        array = np.array(value, dtype=float)  # also takes casadi.DM, lists and numpy scalars
    except (TypeError, ValueError):
        raise AssertionError(f"{call} returned {type(value).__name__} {value!r}, "
                             f"which is not an array of numbers") from None
    return array


def _expect(call: str, got, expected: np.ndarray, *, atol: float = 1e-8, rtol: float = 1e-6,
            vector: bool = False, hints: Iterable[Hint] = ()) -> None:
    """Compare shapes, then values; on a mismatch say what came back and, if recognised, why.

    ``vector=True`` accepts a scalar for a one-entry vector (shape () for (1,)); matrices must have
    exactly the expected shape, so a transposed Jacobian is never accepted.
    """
    got = _as_array(got, call)
    expected = np.asarray(expected, dtype=float)
    if vector and got.size == expected.size and got.ndim != expected.ndim and np.squeeze(got).ndim <= 1:
        got = got.reshape(expected.shape)
    if got.shape != expected.shape:
        message = f"{call}\n  expected an array of shape {expected.shape}, got shape {got.shape}: {_fmt(got)}"
        if got.ndim == 2 and got.shape == expected.shape[::-1]:
            message += ("\n  hint: it looks transposed. Rows are constraints (or outputs), "
                        "columns are coordinates (or inputs).")
        else:
            message += _first_hint(hints, got)
        raise AssertionError(message)
    if not np.isfinite(got).all():
        raise AssertionError(f"{call}\n  expected {_fmt(expected)}\n  got      {_fmt(got)} (not finite)")
    if not np.allclose(got, expected, atol=atol, rtol=rtol):
        raise AssertionError(f"{call}\n  expected {_fmt(expected)}\n  got      {_fmt(got)}" + _first_hint(hints, got))


def _first_hint(hints: Iterable[Hint], got: np.ndarray) -> str:
    """The hint of the first known mistake that reproduces ``got``, or nothing."""
    for recognises, hint in hints:
        try:
            if recognises(got):
                return f"\n  hint: {hint}"
        except Exception:  # a recogniser that does not apply to this shape
            continue
    return ""


def _close(a, b, atol=1e-8, rtol=1e-6) -> bool:
    a, b = np.asarray(a, float), np.asarray(b, float)
    return a.shape == b.shape and np.allclose(a, b, atol=atol, rtol=rtol)


# ---------------------------------------------------------------------------------- 01: returns and Bellman
@checker("Exercise: discounted return per episode (Algorithm 4.2)")
def check_discounted_returns(discounted_returns) -> int:
    """``discounted_returns(rewards, episode_ends, gamma)`` -> one discounted return per episode."""
    from ..metrics import episode_returns

    rng = np.random.default_rng(7)
    long_rewards = rng.uniform(0.0, 1.0, 1000)
    long_ends = np.zeros(1000, dtype=bool)
    long_ends[[249, 499, 749, 999]] = True
    cases = [
        (np.array([1.0, 1.0, 1.0]), np.array([False, False, True]), 0.5),
        (np.array([1.0, 2.0, 3.0, 4.0, 5.0]), np.array([False, True, False, False, True]), 0.9),
        (np.array([1.0, 2.0, 3.0, 4.0, 5.0]), np.array([False, True, False, False, True]), 1.0),
        (np.array([0.5, 0.5, 2.0, 1.0]), np.array([False, True, False, False]), 0.8),
        (np.array([]), np.array([], dtype=bool), 0.99),
        (long_rewards, long_ends, 0.99),
    ]
    for rewards, ends, gamma in cases:
        args = {"rewards": rewards, "episode_ends": ends, "gamma": gamma}
        call = _describe("discounted_returns", args)
        expected = episode_returns(rewards, ends, gamma)
        hints = [
            (lambda got: _close(got, [episode_returns(rewards, np.r_[np.zeros(ends.size - 1, bool), True], gamma)[0]])
             and expected.size > 1,
             "you returned one sum for the whole dataset: the running return and the discount restart at the "
             "first step of every episode (Algorithm 4.2, line 8, applied at each episode's end)."),
            (lambda got: _close(got, expected * gamma),
             "every return is gamma times too small: the first reward of an episode is weighted by gamma^0 = 1."),
            (lambda got: _close(got, episode_returns(rewards, ends, 1.0)),
             "these are the undiscounted returns R: weight the reward of step t by gamma^t."),
            (lambda got: expected.size > 1 and _close(got, expected[:-1]),
             "the last episode is missing: a dataset that ends mid-episode still counts that episode."),
            (lambda got: got.size == 0 or (rewards.size == 0 and not _close(got, [0.0])),
             "an empty dataset has no episodes; Algorithm 4.2 (lines 9-10) returns [0] then."),
        ]
        _expect(call, _call(discounted_returns, "discounted_returns", args), expected, vector=True, hints=hints)
    return len(cases)


@checker("Exercise: a Bellman backup for a deterministic policy (Eq. 3.9)")
def check_bellman_backup(bellman_backup) -> int:
    """``bellman_backup(Q, P, R, policy, gamma)`` -> the right-hand side of Eq. 3.9 for every (s, a)."""
    from .examples import bellman_backup as reference, ring_mdp, ring_policies

    rng = np.random.default_rng(3)
    cases = []
    ring = ring_mdp(n_states=6, slip=0.0, gamma=0.9)
    cases.append((np.zeros((6, 3)), ring.P, ring.R, ring_policies(ring)["to goal"], 0.9))
    slippery = ring_mdp(n_states=5, slip=0.25, gamma=0.8)
    cases.append((rng.normal(size=(5, 3)), slippery.P, slippery.R, np.array([0, 2, 1, 0, 2]), 0.8))
    P = rng.uniform(size=(4, 2, 4))
    P /= P.sum(axis=2, keepdims=True)
    cases.append((rng.normal(size=(4, 2)), P, rng.normal(size=(4, 2)), np.array([1, 0, 0, 1]), 0.95))
    for Q, P, R, policy, gamma in cases:
        args = {"Q": Q, "P": P, "R": R, "policy": policy, "gamma": gamma}
        call = _describe("bellman_backup", args)
        expected = reference(Q, P, R, policy, gamma)
        states = np.arange(Q.shape[0])
        hints = [
            (lambda got: _close(got, R + gamma * P @ Q.max(axis=1)),
             "you took max_a Q(s_k, a): that is the optimality backup of Q-learning. Eq. 3.9 follows the "
             "policy: use Q(s_k, pi(s_k))."),
            (lambda got: _close(got, R + gamma * Q[states, policy][:, None]),
             "the bootstrap must be the value of the next state s_k, averaged over P(s_k | s, a), "
             "not of the current state s."),
            (lambda got: _close(got, R + gamma * np.einsum("sat,ts->sa", P, Q[:, policy])),
             "the action at the next state is pi(s_k), the policy's action there, not pi(s)."),
            (lambda got: _close(got, R + P @ Q[states, policy]),
             "the discount factor gamma is missing."),
            (lambda got: _close(got, gamma * P @ Q[states, policy]),
             "the reward r(s, a) is missing."),
        ]
        _expect(call, _call(bellman_backup, "bellman_backup", args), expected, hints=hints)
    return len(cases)


@checker("Exercise: the effective horizon in seconds")
def check_horizon_seconds(horizon_seconds) -> int:
    """``horizon_seconds(gamma, dt)`` -> the effective horizon 1 / (1 - gamma) steps, in seconds."""
    cases = [(0.99, 1 / 250), (0.9, 0.1), (0.995, 1 / 60), (0.5, 0.02), (0.999, 0.001)]
    for gamma, dt in cases:
        args = {"gamma": gamma, "dt": dt}
        call = _describe("horizon_seconds", args)
        expected = dt / (1.0 - gamma)
        hints = [
            (lambda got: np.isclose(got, 1.0 / (1.0 - gamma)),
             "that is the horizon in control steps: convert steps to seconds with the control period dt."),
            (lambda got: np.isclose(got, 1.0 / ((1.0 - gamma) * dt)),
             "dt is the period in seconds per step; dividing by it goes the wrong way."),
            (lambda got: np.isclose(got, dt / gamma) or np.isclose(got, dt * (1.0 - gamma)),
             "the horizon grows as gamma approaches 1: it is 1 / (1 - gamma) steps."),
        ]
        _expect(call, _call(horizon_seconds, "horizon_seconds", args), np.array(expected), vector=True,
                hints=hints)
    return len(cases)


# ---------------------------------------------------------------------------------- 03: manifolds
def _circle():
    from ..tasks.circular_track import circular_track_constraints
    return circular_track_constraints()


_CIRCLE_STATES = [
    (np.array([1.0, 0.0]), np.array([0.0, 1.0])),
    (np.array([0.6, 0.8]), np.array([-0.4, 0.3])),
    (np.array([-0.28, 0.96]), np.array([0.5, 0.7])),
    (np.array([1.1, -0.3]), np.array([0.2, -0.9])),   # off the circle: the formulas hold anywhere
]


@checker("Exercise: the circle's Jacobian J_f(q)")
def check_circle_jacobian(circle_jacobian) -> int:
    """``circle_jacobian(q)`` -> J_f (1, 2) of f(q) = x^2 + y^2 - 1."""
    cs = _circle()
    for q, dq in _CIRCLE_STATES:
        args = {"q": q}
        call = _describe("circle_jacobian", args)
        expected = cs.evaluate(q, dq).J_f
        hints = [(lambda got: _close(got, expected / 2), "d(x^2)/dx = 2x: a factor 2 is missing."),
                 (lambda got: _close(got, -expected), "the sign is flipped."),
                 (lambda got: _close(got, expected[:, ::-1]), "the columns are swapped: column i is df/dq_i.")]
        _expect(call, _call(circle_jacobian, "circle_jacobian", args), expected, hints=hints)
    return len(_CIRCLE_STATES)


@checker("Exercise: the circle's curvature term J_dot(q) q_dot (Eq. 3.31)")
def check_circle_curvature(circle_curvature) -> int:
    """``circle_curvature(q, dq)`` -> b_f (1,) = q_dot^T H_f q_dot = d/dt(J_f) q_dot."""
    cs = _circle()
    for q, dq in _CIRCLE_STATES:
        args = {"q": q, "dq": dq}
        call = _describe("circle_curvature", args)
        values = cs.evaluate(q, dq)
        expected = values.b_f
        hints = [(lambda got: _close(got, values.J_f @ dq),
                  "that is J_f q_dot = f_dot, the velocity of the constraint; the curvature term is the part of "
                  "f_ddot that does not depend on q_ddot: d/dt(J_f) q_dot."),
                 (lambda got: _close(got, expected / 2), "the Hessian of x^2 + y^2 is 2 I: a factor 2 is missing."),
                 (lambda got: _close(got, -expected), "the sign is flipped: q_dot^T H q_dot >= 0 for a circle.")]
        _expect(call, _call(circle_curvature, "circle_curvature", args), expected, vector=True, hints=hints)
    return len(_CIRCLE_STATES)


@checker("Exercise: the planar arm's end-effector Jacobian")
def check_planar_arm_jacobian(planar_arm_jacobian) -> int:
    """``planar_arm_jacobian(q)`` -> d p_ee / d q (2, 3), links 0.5, 0.4, 0.4, angles relative to the previous link."""
    from .examples import finite_difference_jacobian, planar_arm_end_effector

    configurations = [np.array([0.3, -0.5, 0.8]), np.array([1.2, 0.4, -1.0]), np.array([-2.0, 1.5, 0.2]),
                      np.array([0.0, 0.0, 0.0])]
    for q in configurations:
        args = {"q": q}
        call = _describe("planar_arm_jacobian", args)
        expected = finite_difference_jacobian(planar_arm_end_effector, q)
        absolute = finite_difference_jacobian(
            lambda a: np.array([0.5 * np.cos(a[0]) + 0.4 * np.cos(a[1]) + 0.4 * np.cos(a[2]),
                                0.5 * np.sin(a[0]) + 0.4 * np.sin(a[1]) + 0.4 * np.sin(a[2])]), q)
        hints = [(lambda got: _close(got, absolute, atol=1e-6),
                  "the joint angles are relative: link i points at q_1 + ... + q_i, so joint 1 moves all three links."),
                 (lambda got: _close(np.abs(got), np.abs(expected), atol=1e-6),
                  "the magnitudes are right but a sign is off: d cos(u)/du = -sin(u)."),
                 (lambda got: _close(got[:, ::-1], expected, atol=1e-6),
                  "the columns are in reverse order: column i is d p_ee / d q_i.")]
        _expect(call, _call(planar_arm_jacobian, "planar_arm_jacobian", args), expected, atol=1e-6, hints=hints)
    return len(configurations)


# ---------------------------------------------------------------------------------- 04: ATACOM
def _atacom_cases():
    """(ConstraintSet, q, dq, mu, K_f, K_g) cases: the Circular Track, and a 3-DoF set with F=1, G=2."""
    import casadi as ca

    from ..constraints import ConstraintSet

    circle = _circle()
    q = ca.SX.sym("q", 3)
    arm_like = ConstraintSet(q, f=[q[0] + 0.5 * ca.sin(q[1]) - 0.2 * q[2] ** 2],
                             g=[q[1] ** 2 + q[2] - 1.0, -q[0] - 0.3 * q[2]])
    no_inequality = ConstraintSet(q, f=[q[0] ** 2 + q[1] ** 2 + q[2] ** 2 - 1.0])
    return [
        (circle, np.array([0.6, 0.8]), np.array([-0.4, 0.3]), np.array([0.9]), np.array([0.1]), np.array([2.0])),
        (circle, np.array([1.05, -0.2]), np.array([0.3, 0.5]), np.array([0.4]), np.array([0.1]), np.array([2.0])),
        (arm_like, np.array([0.2, 0.5, -0.3]), np.array([0.1, -0.4, 0.6]), np.array([0.7, 1.3]),
         np.array([0.5]), np.array([0.25, 3.0])),
        (no_inequality, np.array([0.6, 0.0, 0.8]), np.array([0.0, 1.0, 0.0]), np.zeros(0), np.array([0.3]),
         np.zeros(0)),
    ]


@checker("Exercise: assemble the viability Jacobian J_c (Eq. 3.30)")
def check_constraint_jacobian(constraint_jacobian) -> int:
    """``constraint_jacobian(J_f, J_g, mu, K_f, K_g)`` -> J_c (F+G, n+G); K_f, K_g hold the diagonal gains."""
    cases = _atacom_cases()
    for cs, q, dq, mu, K_f, K_g in cases:
        values = cs.evaluate(q, dq)
        viability = cs.viability_function(K_f, K_g)
        viability(q, dq, mu)
        expected = viability.J_c.copy()
        J_f, J_g = values.J_f, values.J_g
        args = {"J_f": J_f, "J_g": J_g, "mu": mu, "K_f": K_f, "K_g": K_g}
        call = _describe("constraint_jacobian", args)
        F, G, n = cs.F, cs.G, cs.n
        plain = np.block([[J_f, np.zeros((F, G))], [J_g, np.diag(mu)]])
        hints = [(lambda got: _close(got, plain),
                  "that is J_c of the position-level constraint (Eq. 3.21). The viability constraint (Eq. 3.28) "
                  "scales J_f by K_f and J_g by K_g."),
                 (lambda got: _close(got[:, n:], np.vstack((np.zeros((F, G)), np.diag(mu ** 2 / 2)))) or
                  _close(got[:, n:], np.vstack((np.zeros((F, G)), np.diag(mu ** 2)))),
                  "the slack block is the derivative of mu^2 / 2 with respect to mu: diag(mu)."),
                 (lambda got: got.shape == expected.shape and _close(got[:F, n:], np.diag(mu)[:F]) and G > 0,
                  "the slack block belongs to the inequality rows (bottom right); equality rows have no slack.")]
        _expect(call, _call(constraint_jacobian, "constraint_jacobian", args), expected, hints=hints)
    return len(cases)


@checker("Exercise: an orthonormal null-space basis N_c (Eqs. 3.22-3.23)")
def check_null_space(null_space) -> int:
    """``null_space(J_c)`` -> N (width, width - rank) with J_c N = 0 and N^T N = I. Any such basis passes."""
    rng = np.random.default_rng(11)
    matrices = [np.array([[0.12, 0.16, 0.0], [0.0, -2.0, 0.9]]), rng.normal(size=(3, 5)),
                np.array([[1.0, 2.0, 2.0]]), rng.normal(size=(2, 6))]
    for J_c in matrices:
        args = {"J_c": J_c}
        call = _describe("null_space", args)
        m, width = J_c.shape
        got = _as_array(_call(null_space, "null_space", args), call)
        k = width - np.linalg.matrix_rank(J_c)
        if got.shape != (width, k):
            message = (f"{call}\n  expected shape ({width}, {k}): one column per free direction "
                       f"(width {width} - rank {width - k}), got shape {got.shape}")
            if got.shape == (k, width):
                message += "\n  hint: it looks transposed: the basis vectors are the columns of N."
            elif got.ndim == 2 and got.shape[0] == m:
                message += "\n  hint: N multiplies vectors of length n+G from the left of J_c N; rows of U live in the wrong space."
            raise AssertionError(message)
        residual = np.abs(J_c @ got).max()
        if residual > 1e-8:
            raise AssertionError(f"{call}\n  expected J_c @ N = 0, got max |J_c @ N| = {residual:.3g}"
                                 "\n  hint: the null space is spanned by the right-singular vectors whose singular "
                                 "values are zero: the rows of V^T after the first rank(J_c).")
        gram = got.T @ got
        if not np.allclose(gram, np.eye(k), atol=1e-8):
            raise AssertionError(f"{call}\n  expected orthonormal columns, N^T N = I, got N^T N =\n{_fmt(gram)}")
    return len(matrices)


@checker("Exercise: the tangent-space acceleration (Algorithm 2.1, line 8)")
def check_tangent_acceleration(tangent_acceleration) -> int:
    """``tangent_acceleration(J_c, c, psi, N_c, alpha, K_c, a_max)`` -> [q_ddot; mu_dot] (n+G,), untruncated."""
    from ..atacom import Atacom

    cases = _atacom_cases()
    alphas = [np.array([0.5]), np.array([-1.0]), np.array([0.3, -0.7]), np.array([0.8, 0.1])]
    for (cs, q, dq, mu, K_f, K_g), alpha in zip(cases, alphas):
        K_c = np.linspace(40.0, 120.0, cs.F + cs.G)
        a_max = 7.5
        controller = Atacom(cs, dt=0.01, acc_max=a_max, vel_max=2.0, K_c=K_c, K_q=10.0, K_f=K_f, K_g=K_g)
        ddq, dmu, N = controller.project(q, dq, alpha, mu)
        v = controller.viability
        J_c, c, psi = v.J_c.copy(), v.c.copy(), v.psi.copy()
        expected = np.concatenate((ddq, dmu))
        args = {"J_c": J_c, "c": c, "psi": psi, "N_c": N, "alpha": alpha, "K_c": K_c, "a_max": a_max}
        call = _describe("tangent_acceleration", args)
        J_pinv = np.linalg.pinv(J_c)
        tangent = N @ (a_max * alpha)
        hints = [(lambda got: _close(got, J_pinv @ (K_c * c + psi) + tangent),
                  "the drift term has the wrong sign: it must cancel K_c c + psi, so it is -J_c^+ (K_c c + psi)."),
                 (lambda got: _close(got, -J_pinv @ psi + tangent),
                  "the error correction K_c c is missing (Eq. 3.32 alone does not pull the state back "
                  "onto the manifold)."),
                 (lambda got: _close(got, -J_c.T @ (K_c * c + psi) + tangent),
                  "J_c^T is not the pseudo-inverse: use the Moore-Penrose pseudo-inverse J_c^+."),
                 (lambda got: _close(got, -J_pinv @ (K_c * c + psi) + N @ alpha),
                  "alpha lies in [-1, 1]: scale it by a_max before mapping it through N_c."),
                 (lambda got: _close(got, -J_pinv @ (K_c * c + psi)),
                  "the learned part N_c (a_max alpha) is missing.")]
        _expect(call, _call(tangent_acceleration, "tangent_acceleration", args), expected, atol=1e-7, hints=hints)
    return len(cases)
