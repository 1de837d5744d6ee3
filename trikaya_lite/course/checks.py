"""Graders of the exercise notebooks.

Each ``check_*`` function takes the student's function, calls it on a few inputs and compares
with the package's reference (or with a property every correct answer has). It prints one line
when everything matches and raises ``AssertionError`` otherwise, with a hint: which input, what
was expected, what came back, and, for the usual mistakes, what probably went wrong. It never
shows the solution's code.

Conventions: arrays are numpy float arrays (CasADi ``DM``, torch tensors and lists are accepted
and converted), Jacobians have one row per constraint and one column per coordinate, vectors are
1-D. The checkers of notebooks 02 (DDPG) and 05 (pruning) pass torch tensors and networks and
import ``torch`` inside the checker, so that importing this module stays cheap.
"""
from __future__ import annotations

import functools
from typing import Callable, Iterable

import numpy as np

__all__ = ["CHECKERS", "check_discounted_returns", "check_bellman_backup", "check_horizon_seconds",
           "check_circle_jacobian", "check_circle_curvature", "check_planar_arm_jacobian",
           "check_constraint_jacobian", "check_null_space", "check_tangent_acceleration",
           "check_canonical_slack_step", "check_bellman_target",
           "check_soft_update", "check_actor_loss", "check_per_round_fraction", "check_row_scores",
           "check_prune_mask", "check_slice_ticket"]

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
def _is_tensor(value) -> bool:
    return type(value).__module__.startswith("torch") and hasattr(value, "detach")


def _is_network(value) -> bool:
    return hasattr(value, "parameters") and hasattr(value, "state_dict") and not _is_tensor(value)


def _fmt(value) -> str:
    if _is_tensor(value):
        value = value.detach().cpu().numpy()
    if _is_network(value):
        return _fmt_network(value)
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
    copies = [np.array(v, copy=True) if isinstance(v, np.ndarray) else v.detach().clone() if _is_tensor(v) else v
              for v in args.values()]
    try:
        return student(*copies)
    except NotImplementedError:
        raise AssertionError(f"{name} is not implemented yet (it still raises NotImplementedError): replace "
                             f"that line with your code, run its cell, then this one again.") from None
    except Exception as error:
        raise AssertionError(f"{_describe(name, args)} raised {type(error).__name__}: {error}") from error


def _as_array(value, call: str) -> np.ndarray:
    if _is_tensor(value):
        value = value.detach().cpu().numpy()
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


@checker("Exercise: the canonical slack step (Algorithm 2.1, line 10; Eqs. 3.28, 3.30)")
def check_canonical_slack_step(canonical_slack_step) -> int:
    """``canonical_slack_step(mu, mu_dot, dt)`` -> mu_{k+1} = |mu_k + mu_dot_k dt| (G,).

    Line 10 of Algorithm 2.1 as printed (mu in R^G) lets mu cross zero; only mu^2 / 2 enters c
    (Eq. 3.28) but J_c holds diag(mu) (Eq. 3.30), so the sign would flip alpha's meaning unseen.
    The cases cross zero in both directions, stay positive, start at 0, and have G = 0.
    """
    from ..atacom import integrate_slack

    cases = [
        (np.array([0.5]), np.array([-1.0]), 0.1),             # stays positive: the plain Euler step
        (np.array([0.05]), np.array([-2.0]), 0.1),            # crosses zero: reflected to 0.15
        (np.array([0.3, 0.02, 1.2]), np.array([0.5, -0.9, -20.0]), 0.1),
        (np.array([0.0]), np.array([-3.0]), 0.004),           # starts on the boundary
        (np.array([0.0, 0.4]), np.array([2.0, -150.0]), 0.004),
        (np.zeros(0), np.zeros(0), 0.004),                    # no inequality constraints
    ]
    for mu, dmu, dt in cases:
        args = {"mu": mu, "mu_dot": dmu, "dt": dt}
        call = _describe("canonical_slack_step", args)
        expected = integrate_slack(mu, dmu, dt, "canonical")
        euler = mu + dmu * dt
        hints = [(lambda got: (euler < 0).any() and _close(got, euler),
                  "this is line 10 as printed: mu crossed zero and stayed negative. Only mu^2 / 2 enters c, so "
                  "reflect it to |mu|: the same constraint state, with the sign the reset (line 2) chose."),
                 (lambda got: (euler < 0).any() and _close(got, np.maximum(euler, 0.0)),
                  "clamping at 0 is not reflecting: mu^2 / 2 changes, so c jumps (Eq. 3.28). Take |mu| instead."),
                 (lambda got: _close(got, np.abs(mu) + dmu * dt),
                  "the absolute value goes on the new slack, after the Euler step, not on the old one."),
                 (lambda got: _close(got, np.abs(mu - dmu * dt)),
                  "the Euler step adds mu_dot dt (the slack moves with its rate)."),
                 (lambda got: _close(got, np.abs(mu + dmu)),
                  "mu_dot is a rate: multiply it by the control period dt.")]
        _expect(call, _call(canonical_slack_step, "canonical_slack_step", args), expected, vector=True,
                hints=hints)
    return len(cases)


# ---------------------------------------------------------------------------------- torch helpers (02, 05)
def _fmt_network(net) -> str:
    """A one-line description of an Actor or Critic (their parameters are not printed)."""
    hidden, name = getattr(net, "hidden", None), type(net).__name__
    if hidden is None:
        return f"<{name}>"
    if hasattr(net, "action_layer"):
        return (f"<{name}: state {net.obs_dim} + action {net.action_dim} (joins layer {net.action_layer}) "
                f"-> hidden {list(hidden)} -> Q>")
    return f"<{name}: state {net.obs_dim} -> hidden {list(hidden)} -> action {net.action_dim}>"


def _numpy(tensor) -> np.ndarray:
    return tensor.detach().cpu().numpy().astype(float)


def _ddpg_case(seed: int, action_dim: int = 1, hidden=(8, 6), gamma: float = 0.99, critic_action_layer: int = 2,
               action_scale: float = 1.0, obs_dim: int = 4):
    """A small DDPG agent whose four networks all differ and whose outputs are of order 1.

    A fresh agent's targets are copies of its networks and its output layers are U(+-3e-3), which
    would hide most mistakes; every parameter is therefore moved by N(0, 0.3^2) noise.
    """
    import torch

    from ..agents import DDPG, DDPGConfig
    config = DDPGConfig(hidden=hidden, gamma=gamma, warmup=0, batch_size=8, replay_capacity=64,
                        critic_action_layer=critic_action_layer)
    agent = DDPG(obs_dim, action_dim, -np.ones(obs_dim), np.ones(obs_dim), config, seed=seed,
                 action_scale=action_scale)
    generator = torch.Generator().manual_seed(1000 + seed)
    with torch.no_grad():
        for net in (agent.actor, agent.critic, agent.actor_target, agent.critic_target):
            for parameter in net.parameters():
                parameter.add_(0.3 * torch.randn(parameter.shape, generator=generator))
    return agent


# ---------------------------------------------------------------------------------- 02: DDPG
@checker("Exercise: the Bellman target with terminal masking (Eq. 3.45)")
def check_bellman_target(bellman_target) -> int:
    """``bellman_target(reward, next_obs_n, terminated, truncated, actor_target, critic_target, gamma)`` -> y (batch,).

    Compared with ``DDPG.bellman_target``: y = r + gamma (1 - terminated) Q'(s_k, pi'(s_k)); a
    truncated transition (time limit) keeps its bootstrap.
    """
    import torch

    rng = torch.Generator().manual_seed(21)
    flags16 = (torch.rand(16, generator=rng) < 0.3).float(), (torch.rand(16, generator=rng) < 0.3).float()
    cases = [  # (seed, terminated, truncated, gamma, action_dim, critic_action_layer)
        (0, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], 0.99, 1, 2),            # no episode ends here
        (1, [0.0, 1.0, 0.0, 1.0], [0.0, 0.0, 0.0, 0.0], 0.9, 1, 2),   # two terminal transitions
        (2, [0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], 0.99, 1, 2),  # one time limit
        (3, flags16[0], torch.maximum(flags16[1] - flags16[0], torch.zeros(16)), 0.95, 2, 1),
        (4, [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], 0.0, 1, 2),             # gamma = 0: y = r
    ]
    for seed, terminated, truncated, gamma, action_dim, layer in cases:
        agent = _ddpg_case(seed, action_dim=action_dim, gamma=gamma, critic_action_layer=layer)
        terminated = torch.as_tensor(terminated, dtype=torch.float32)
        truncated = torch.as_tensor(truncated, dtype=torch.float32)
        batch = terminated.numel()
        generator = torch.Generator().manual_seed(100 + seed)
        reward = torch.rand(batch, generator=generator)
        next_obs_n = 2 * torch.rand(batch, 4, generator=generator) - 1
        expected = _numpy(agent.bellman_target(reward, next_obs_n, terminated))
        with torch.no_grad():
            next_q = _numpy(agent.critic_target(next_obs_n, agent.actor_target(next_obs_n)))
        r, d, t = _numpy(reward), _numpy(terminated), _numpy(truncated)
        args = {"reward": reward, "next_obs_n": next_obs_n, "terminated": terminated, "truncated": truncated,
                "actor_target": agent.actor_target, "critic_target": agent.critic_target, "gamma": gamma}
        call = _describe("bellman_target", args)
        hints = [
            (lambda got: d.any() and _close(got, r + gamma * next_q, atol=1e-5),
             "a terminated transition has no successor state, so it gets no bootstrap: multiply "
             "gamma Q'(s_k, pi'(s_k)) by (1 - terminated)."),
            (lambda got: t.any() and _close(got, r + gamma * (1 - np.maximum(d, t)) * next_q, atol=1e-5),
             "truncated is not terminal: the time limit cut the episode off, but s_k still has a future, so its "
             "bootstrap stays. Only terminated masks it (the replay buffer does not even store truncated)."),
            (lambda got: _close(got, (1 - d) * (r + gamma * next_q), atol=1e-5),
             "the reward of the last step still counts: the mask multiplies only the bootstrap term, not r."),
            (lambda got: _close(got, r + gamma * d * next_q, atol=1e-5),
             "the mask is inverted: (1 - terminated) is 1 for an ordinary transition and 0 for a terminal one."),
            (lambda got: _close(got, r + (1 - d) * next_q, atol=1e-5), "the discount factor gamma is missing."),
            (lambda got: _close(got, gamma * (1 - d) * next_q, atol=1e-5), "the reward r is missing."),
        ]
        _expect(call, _call(bellman_target, "bellman_target", args), expected, atol=1e-5, rtol=1e-5, hints=hints)
    return len(cases)


@checker("Exercise: the soft (Polyak) update of a target network (Eq. 3.10)")
def check_soft_update(soft_update) -> int:
    """``soft_update(target, source, tau)`` moves every parameter of ``target`` a fraction tau towards ``source``.

    In place; compared with ``DDPG.polyak_update``. The source must not change.
    """
    import copy

    cases = [(0, "actor", 0.1, 2), (1, "critic", 0.005, 2), (2, "actor", 1.0, 2), (3, "critic", 0.25, 1)]
    for seed, which, tau, layer in cases:
        agent = _ddpg_case(seed, critic_action_layer=layer)
        reference = copy.deepcopy(agent)
        reference.polyak_update(tau)
        expected = {n: _numpy(p) for n, p in getattr(reference, f"{which}_target").named_parameters()}
        target, source = getattr(agent, f"{which}_target"), getattr(agent, which)
        target_before = {n: _numpy(p) for n, p in target.named_parameters()}
        source_before = {n: _numpy(p) for n, p in source.named_parameters()}
        args = {"target": target, "source": source, "tau": tau}
        call = _describe("soft_update", args)
        _call(soft_update, "soft_update", args)
        for name, parameter in source.named_parameters():
            if not np.array_equal(_numpy(parameter), source_before[name]):
                raise AssertionError(f"{call}\n  expected the source (online) network to stay as it was, got a "
                                     f"changed source.{name}\n  hint: only the target moves; the online network "
                                     f"is trained by its optimiser.")
        for name, parameter in target.named_parameters():
            theta, theta_target = source_before[name].ravel(), target_before[name].ravel()
            hints = [
                (lambda got: _close(got, (1 - tau) * theta + tau * theta_target, atol=1e-6),
                 "tau is on the wrong side: tau is the (small) weight of the online parameters, so the target "
                 "keeps 1 - tau of itself and moves only a little each update."),
                (lambda got: _close(got, theta, atol=1e-6),
                 "that is a hard copy of the online parameters (tau = 1): the target should only move a "
                 "fraction tau of the way."),
                (lambda got: _close(got, theta_target, atol=1e-7),
                 "this parameter of the target did not change. Change the target's own tensors in place (under "
                 "torch.no_grad()); binding a new tensor to a loop variable leaves the network as it was. "
                 "Biases are parameters too."),
            ]
            _expect(f"{call}\n  then target.{name} (flattened)", _numpy(parameter).ravel(), expected[name].ravel(),
                    atol=1e-6, rtol=1e-5, hints=hints)
    return len(cases)


@checker("Exercise: the actor loss (Eq. 3.42)")
def check_actor_loss(actor_loss) -> int:
    """``actor_loss(actor, critic, obs_n)`` -> L = -mean_s Q(s, pi(s)), a scalar tensor the actor can be trained on.

    Compared with ``DDPG.actor_loss``: the value, then the gradient for every actor parameter (Eq. 3.43).
    """
    import torch

    cases = [(0, 1, 1, 2, 1.0), (1, 8, 1, 2, 1.0), (2, 32, 2, 1, 1.0), (3, 16, 1, 2, 2.0)]
    for seed, batch, action_dim, layer, scale in cases:   # seed, batch, action_dim, critic_action_layer, sc_a
        agent = _ddpg_case(seed, action_dim=action_dim, critic_action_layer=layer, action_scale=scale)
        obs_n = 2 * torch.rand(batch, 4, generator=torch.Generator().manual_seed(200 + seed)) - 1
        reference = agent.actor_loss(obs_n)
        names, params = zip(*agent.actor.named_parameters())
        expected_grads = [_numpy(g) for g in torch.autograd.grad(reference, params)]
        expected = float(reference.detach())
        args = {"actor": agent.actor, "critic": agent.critic, "obs_n": obs_n}
        call = _describe("actor_loss", args)
        got = _call(actor_loss, "actor_loss", args)
        hints = [
            (lambda value: _close(value, -expected) and abs(expected) > 1e-9,
             "the sign is flipped: the actor maximises Q, so its loss (which the optimiser minimises) is -Q."),
            (lambda value: batch > 1 and _close(value, expected * batch),
             "that is the sum over the batch: L_actor is an expectation over s ~ D, the mean."),
            (lambda value: value.size == batch > 1,
             "return one number: the mean over the batch (one value per state is the critic's Q, not the loss)."),
        ]
        _expect(call, got, np.array(expected), atol=1e-6, rtol=1e-5, vector=True, hints=hints)
        if not (_is_tensor(got) and got.requires_grad):
            raise AssertionError(f"{call}\n  expected a torch tensor that the actor's parameters can be "
                                 f"differentiated through, got {type(got).__name__} without a gradient\n  hint: "
                                 f"compute it with torch operations on the networks' outputs (no .item(), "
                                 f"numpy or torch.no_grad()).")
        try:
            grads = torch.autograd.grad(got.sum(), params, allow_unused=True)
        except RuntimeError as error:
            raise AssertionError(f"{call}\n  expected a loss that can still be differentiated, got an error when "
                                 f"differentiating it: {error}\n  hint: return the loss; the update calls "
                                 f"backward on it.") from None
        for name, grad, expected_grad in zip(names, grads, expected_grads):
            value = np.zeros_like(expected_grad) if grad is None else _numpy(grad)
            _expect(f"{call}\n  the gradient of the loss with respect to actor.{name} (Eq. 3.43, flattened)",
                    value.ravel(), expected_grad.ravel(), atol=1e-6, rtol=1e-4,
                    hints=[(lambda g: not np.any(g),
                            "no gradient reaches the actor: the action the critic scores must be the actor's own "
                            "output, still attached to the actor (not detached, not converted to numpy)."),
                           (lambda g, e=expected_grad.ravel(): _close(g, -e, atol=1e-6),
                            "the gradient points the wrong way.")])
    return len(cases)


# ---------------------------------------------------------------------------------- 05: pruning
@checker("Exercise: the IMP per-round fraction q (Eq. 3.60)")
def check_per_round_fraction(per_round_fraction) -> int:
    """``per_round_fraction(zeta, rounds)`` -> q = 1 - (1 - zeta)^(1/R), compared with ``pruning.per_round_fraction``."""
    from ..pruning import per_round_fraction as reference

    cases = [(0.75, 2), (0.5, 1), (0.99, 5), (0.9, 3), (0.97, 10), (0.2, 4)]
    for zeta, rounds in cases:
        args = {"zeta": zeta, "rounds": rounds}
        call = _describe("per_round_fraction", args)
        hints = [
            (lambda got: np.isclose(got, 1 - (1 - zeta) ** rounds),
             "the exponent is 1/R, not R: R rounds that each keep 1 - q leave (1 - q)^R, and that must equal "
             "1 - zeta; solve for q."),
            (lambda got: np.isclose(got, zeta / rounds),
             "pruning compounds: each round removes a fraction q of what is still alive, so the surviving "
             "fractions multiply, they do not add."),
            (lambda got: np.isclose(got, (1 - zeta) ** (1 / rounds)),
             "that is 1 - q, the fraction that survives a round; q is the fraction removed."),
            (lambda got: np.isclose(got, zeta ** (1 / rounds)),
             "(1 - q)^R must equal the surviving fraction 1 - zeta, not zeta."),
        ]
        _expect(call, _call(per_round_fraction, "per_round_fraction", args), np.array(reference(zeta, rounds)),
                vector=True, hints=hints)
    return len(cases)


@checker("Exercise: row scores with the bias folded in (Eq. 3.59, Algorithm 4.4 line 17)")
def check_row_scores(row_scores) -> int:
    """``row_scores(weight, bias)`` -> s (n,), s_i = sqrt(||W[i, :]||_2^2 + b_i^2), compared with ``pruning.row_scores``."""
    import torch

    from ..pruning import row_scores as reference

    generator = torch.Generator().manual_seed(5)
    cases = [(torch.tensor([[3.0, 4.0], [1.0, -1.0]]), torch.tensor([12.0, 0.0])),
             (torch.randn(5, 3, generator=generator), torch.randn(5, generator=generator)),
             (torch.randn(3, 6, generator=generator), torch.randn(3, generator=generator)),
             (torch.randn(8, 8, generator=generator), torch.randn(8, generator=generator))]
    for weight, bias in cases:
        layer = torch.nn.Linear(weight.shape[1], weight.shape[0])
        with torch.no_grad():
            layer.weight.copy_(weight)
            layer.bias.copy_(bias)
        expected = _numpy(reference(layer, p=2.0, include_bias=True))
        W, b = _numpy(weight), _numpy(bias)
        rows = np.linalg.norm(W, axis=1)
        args = {"weight": weight, "bias": bias}
        call = _describe("row_scores", args)
        hints = [
            (lambda got: got.shape != expected.shape and got.size in (W.shape[1], W.shape[1] + 1),
             "one score per row: row i of W holds the weights into unit i, so reduce over the columns (dim=1); "
             "this has one score per column (per input)."),
            (lambda got: _close(got, np.linalg.norm(W, axis=0)) or _close(got, np.sqrt((W ** 2).sum(0) + b ** 2)),
             "these are column norms: row i of W holds the weights into unit i, so reduce over dim=1."),
            (lambda got: _close(got, rows), "the bias is part of a unit's score here: s_i = sqrt(||W_i||^2 + b_i^2)."),
            (lambda got: _close(got, expected ** 2), "take the square root: the score is a norm, not its square."),
            (lambda got: _close(got, rows + np.abs(b)),
             "combine in quadrature: the score is the L2 norm of the row [W_i, b_i], sqrt(||W_i||^2 + b_i^2)."),
            (lambda got: _close(got, np.abs(W).sum(1) + np.abs(b)) or _close(got, np.abs(W).sum(1)),
             "that is the L1 norm; Eq. 3.59 uses the L2 norm."),
        ]
        _expect(call, _call(row_scores, "row_scores", args), expected, atol=1e-6, rtol=1e-5, hints=hints)
    return len(cases)


@checker("Exercise: the mask after one pruning round (Section 4.3)")
def check_prune_mask(prune_mask) -> int:
    """``prune_mask(scores, mask, q)`` -> the new 0/1 mask without the k lowest-scoring alive units,

    k = min(ceil(q |A|), |A| - 1) for |A| alive units; compared with ``pruning.prune_rows`` / ``prune_count``.
    """
    import math

    import torch

    from ..pruning import per_round_fraction, prune_count, prune_rows

    generator = torch.Generator().manual_seed(9)
    cases = [
        (torch.tensor([0.1, 5.0, 0.2, 3.0, 0.05, 4.0]), torch.ones(6), 0.5),
        (torch.tensor([0.1, 5.0, 0.2, 3.0, 0.05, 4.0, 2.5, 0.3]), torch.tensor([1.0, 1, 1, 1, 0, 1, 1, 0]), 0.5),
        (torch.tensor([0.1, 5.0, 0.2, 3.0, 0.05, 4.0, 2.5, 0.3]), torch.tensor([1.0, 1, 1, 1, 0, 1, 1, 0]), 0.4),
        (3 * torch.rand(100, generator=generator), torch.ones(100), per_round_fraction(0.99, 5)),
        (torch.tensor([0.7, 0.2, 0.9, 0.4, 0.1]), torch.tensor([1.0, 0, 1, 1, 0]), 0.9),
        (torch.tensor([0.3, 0.8, 0.5]), torch.tensor([0.0, 1, 0]), 0.6),
    ]
    for scores, mask, q in cases:
        alive = int(mask.sum())
        k = min(prune_count(alive, q), alive - 1)
        expected = _numpy(prune_rows(scores, mask, k))
        m = _numpy(mask)

        def removing(count, order=None):
            """The mask with ``count`` alive units removed, lowest scores first (or in ``order``)."""
            ranking = np.argsort(np.where(m > 0, _numpy(scores), np.inf), kind="stable") if order is None else order
            out = m.copy()
            out[[i for i in ranking if m[i] > 0][:count]] = 0.0
            return out

        highest_first = np.argsort(-_numpy(scores), kind="stable")
        args = {"scores": scores, "mask": mask, "q": q}
        call = _describe("prune_mask", args)
        hints = [
            (lambda got: np.any(got[m == 0] != 0),
             "a pruned unit stays pruned: where the mask is 0 the new mask must be 0 too."),
            (lambda got: alive > 1 and not got.any(),
             "at least one unit must survive: remove at most |A| - 1 units."),
            (lambda got: _close(got, removing(min(math.floor(q * alive), alive - 1))),
             f"round the count up: k = ceil(q |A|) (here ceil({q:.4g} x {alive}) = {k}), so a round never "
             f"removes fewer units than the schedule asks for."),
            (lambda got: _close(got, removing(min(math.ceil(q * m.size), alive - 1))),
             f"q is a fraction of the {alive} alive units |A|, not of all {m.size} units."),
            (lambda got: _close(got, removing(k, highest_first)),
             "that removed the highest scores: magnitude pruning removes the units with the lowest scores."),
            (lambda got: got.sum() > alive - k and np.isin(np.argsort(_numpy(scores), kind="stable")[:k],
                                                            np.flatnonzero(m == 0)).any(),
             "rank only the alive units: an already pruned unit may still have a low score, and counting it "
             "again leaves fewer units removed than k."),
            (lambda got: got.shape == m.shape and got.sum() != alive - k,
             f"the number of units removed is off: of the {alive} alive units this round removes k = {k}."),
        ]
        _expect(call, _call(prune_mask, "prune_mask", args), expected, hints=hints)
    return len(cases)


@checker("Exercise: slice a ticket that computes what its masked network computes (Eq. 4.11)")
def check_slice_ticket(slice_ticket) -> int:
    """``slice_ticket(W1, b1, W2, b2, W3, b3, keep1, keep2)`` -> (W1', b1', W2', b2', W3', b3') of Eq. 4.11.

    The inputs are a masked actor's parameters (pruned rows zeroed, Eq. 3.58); compared with
    ``pruning.slice_ticket``, then the actor built from the answer must act like the masked one.
    """
    import torch

    from ..agents.networks import Actor
    from ..pruning import apply_masks, osmp, slice_ticket as reference

    cases = [(2, 1, (3, 3), [0, 2], [1]), (4, 2, (6, 5), [1, 2, 4], [0, 3]), (3, 1, (5, 5), [0, 1, 3], [1, 2, 4]),
             (4, 1, (100, 100), None, None)]   # the last: OSMP to zeta = 0.99, the [1, 1] ticket of Table 5.1
    names = ("W1'", "b1'", "W2'", "b2'", "W3'", "b3'")
    for seed, (obs_dim, action_dim, hidden, keep1, keep2) in enumerate(cases):
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(300 + seed)
            net = Actor(obs_dim, action_dim, hidden)
            with torch.no_grad():   # output weights of order 1, so that every unit shows in the actions
                net.l3.weight.uniform_(-1.0, 1.0)
                net.l3.bias.uniform_(-0.5, 0.5)
        if keep1 is None:
            osmp(net, 0.99)
            keep1, keep2 = net.alive()
        else:
            masks = [torch.zeros(n) for n in hidden]
            masks[0][keep1], masks[1][keep2] = 1.0, 1.0
            net.set_row_masks(*masks)
            apply_masks(net)
        ticket = reference(net, (keep1, keep2))
        layers = (net.l1, net.l2, net.l3)
        inputs = [t.detach().clone() for layer in layers for t in (layer.weight, layer.bias)]
        expected = [_numpy(t) for layer in (ticket.l1, ticket.l2, ticket.l3) for t in (layer.weight, layer.bias)]
        W1, b1, W2, b2, W3, b3 = (_numpy(t) for t in inputs)
        k1, k2 = np.array(keep1), np.array(keep2)
        args = {"W1": inputs[0], "b1": inputs[1], "W2": inputs[2], "b2": inputs[3], "W3": inputs[4], "b3": inputs[5],
                "keep1": list(keep1), "keep2": list(keep2)}
        call = _describe("slice_ticket", args)
        got = _call(slice_ticket, "slice_ticket", args)
        if not isinstance(got, (tuple, list)) or len(got) != 6:
            size = f" of length {len(got)}" if hasattr(got, "__len__") else ""
            raise AssertionError(f"{call}\n  expected 6 arrays (W1', b1', W2', b2', W3', b3'), got "
                                 f"{type(got).__name__}{size}")
        hints = {
            "W1'": [(lambda g: g.shape == W1.shape, "W1' keeps only the rows of the surviving units of layer 1.")],
            "b1'": [(lambda g: g.shape == b1.shape, "slice the biases like the rows: a removed unit takes its bias "
                                                     "with it."),
                    (lambda g: not g.any(), "the surviving units keep their biases.")],
            "W2'": [(lambda g: _close(g, W2[k1][:, k2]),
                     "rows and columns are swapped: row i of W2 holds the weights into unit i of layer 2, column j "
                     "the weights out of unit j of layer 1."),
                    (lambda g: g.shape == (len(k1), W2.shape[1]),
                     "that selected rows of W2 by layer 1's survivors: the units of layer 1 are W2's columns "
                     "(their outgoing weights); W2's rows are layer 2's units."),
                    (lambda g: g.shape == (len(k2), W2.shape[1]),
                     "the columns of W2 that come from removed layer-1 units must go too: a unit is removed from "
                     "the rows of its own layer and from the columns of the next."),
                    (lambda g: g.shape == (W2.shape[0], len(k1)),
                     "W2' keeps only the rows of layer 2's surviving units.")],
            "b2'": [(lambda g: g.shape == b2.shape, "slice the biases like the rows: a removed unit takes its bias "
                                                     "with it."),
                    (lambda g: not g.any(), "the surviving units keep their biases.")],
            "W3'": [(lambda g: g.shape == W3.shape,
                     "the columns of W3 belong to the units of layer 2: keep only the survivors' columns "
                     "(the output layer loses no rows).")],
            "b3'": [(lambda g: not g.any() and b3.any(), "b3' = b3: the output layer loses no units, so its bias "
                                                          "stays as it is.")],
        }
        for name, answer, want in zip(names, got, expected):
            _expect(f"{call}\n  returned {name}", answer, want, atol=1e-7, rtol=1e-6, hints=hints[name])
        small = Actor(obs_dim, action_dim, (len(keep1), len(keep2)))
        with torch.no_grad():
            for parameter, answer in zip([t for layer in (small.l1, small.l2, small.l3)
                                          for t in (layer.weight, layer.bias)], got):
                parameter.copy_(torch.as_tensor(_as_array(answer, call), dtype=parameter.dtype))
            states = 2 * torch.rand(64, obs_dim, generator=torch.Generator().manual_seed(seed)) - 1
            _expect(f"{call}\n  the actions of the actor built from your slices on 64 random states",
                    _numpy(small(states)), _numpy(net(states)), atol=1e-6)
    return len(cases)


# ---- notebook 06
# The Circular Track study: the resource columns of Tables 5.6-5.12 from the shipped logs and agents, and
# reading Fig. 5.2's box plot. Each checker recomputes its answers from the data it passes (the shipped
# pretrained runs of all four tasks and hand-made cases), never from stored numbers.
__all__ += ["check_relative_speed_up", "check_parameter_reduction", "check_read_box_plot"]

_STUDY_TASKS = ("circular_track", "planar_hit", "planar_defend", "iiwa_hit")


def _epoch_seconds(seeds: dict) -> float:
    """Mean train_time_s + eval_time_s over the trained epochs (epoch >= 1) of every seed."""
    return float(np.mean([r["train_time_s"] + r["eval_time_s"] for rows in seeds.values() for r in rows
                          if r["epoch"] >= 1]))


def _mean_of(seeds: dict, key, first: int = 1) -> float:
    """Mean of ``key(row)`` over the epochs >= ``first`` of every seed (the usual mistakes' versions)."""
    return float(np.mean([key(r) for rows in seeds.values() for r in rows if r["epoch"] >= first]))


def _synthetic_logs() -> dict:
    """Hand-made logs in which each usual mistake gives a different number: an expensive epoch 0 (the
    untrained evaluation), evaluation as long as training, and a wall time with a fixed overhead."""
    def rows(train: float, evaluate: float, epochs: int = 3, seed: int = 0) -> list[dict]:
        jitter = np.random.default_rng(seed).uniform(-0.05, 0.05, epochs + 1)
        out = [{"epoch": 0, "train_time_s": 0.0, "eval_time_s": 5.0, "wall_time_s": 5.5}]
        for epoch in range(1, epochs + 1):
            t, e = train + jitter[epoch], evaluate
            out.append({"epoch": epoch, "train_time_s": t, "eval_time_s": e, "wall_time_s": t + e + 0.5})
        return out
    return {"full": {0: rows(2.0, 1.0, seed=0), 1: rows(2.2, 1.0, seed=1)},
            "ticket": {0: rows(0.5, 1.0, seed=2), 1: rows(0.6, 1.0, seed=3)},
            "random_short": {0: rows(0.4, 1.1, seed=4), 1: rows(0.45, 1.1, seed=5)}}


@checker("Exercise: the relative speed-up per epoch (Tables 5.6-5.12)")
def check_relative_speed_up(relative_speed_up) -> int:
    """``relative_speed_up(logs, branch)`` -> 100 (t_full / t_branch - 1), t = mean seconds per trained epoch.

    Checked on hand-made logs and on the shipped logs of all four tasks, recomputed here from the rows.
    """
    import copy

    from ..pretrained import load_logs

    cases = [("hand-made logs", _synthetic_logs())] + [(f"pretrained.load_logs({t!r})", load_logs(t))
                                                       for t in _STUDY_TASKS]
    count = 0
    for name, logs in cases:
        for branch in ("ticket", "random_short", "full"):
            call = f"relative_speed_up(logs=<{name}>, branch={branch!r})"
            full, mine = logs["full"], logs[branch]
            t_full, t_branch = _epoch_seconds(full), _epoch_seconds(mine)
            expected = 100.0 * (t_full / t_branch - 1.0)

            def speed_up(key, first=1, f=full, b=mine):
                return 100.0 * (_mean_of(f, key, first) / _mean_of(b, key, first) - 1.0)
            hints = [
                (lambda got: branch != "full" and np.isclose(got, 100.0 * (t_branch / t_full - 1.0)),
                 "the ratio is upside down: a branch that needs less time per epoch than Full has a positive "
                 "speed-up, 100 (t_full / t_branch - 1)."),
                (lambda got: np.isclose(got, 100.0 * t_full / t_branch),
                 "that is the ratio t_full / t_branch in percent; the speed-up is the change, "
                 "100 (t_full / t_branch - 1), so Full itself scores 0 %."),
                (lambda got: branch != "full" and np.isclose(got, 100.0 * (1.0 - t_branch / t_full)),
                 "that is the share of time saved, 100 (1 - t_branch / t_full); Table 5.6's speed-up is "
                 "100 (t_full / t_branch - 1) (7.4 min vs 2.5 min per epoch: +197 %)."),
                (lambda got: branch != "full" and np.isclose(got, expected / 100.0),
                 "return a percentage, not a fraction."),
                (lambda got: np.isclose(got, speed_up(lambda r: r["train_time_s"])),
                 "an epoch of Algorithm 4.1 ends with its evaluation: its time is train_time_s + eval_time_s."),
                (lambda got: np.isclose(got, speed_up(lambda r: r["train_time_s"] + r["eval_time_s"], first=0)),
                 "row 0 is the evaluation of the untrained agent, not a training epoch: average over the rows "
                 "with epoch >= 1."),
                (lambda got: np.isclose(got, speed_up(lambda r: r["wall_time_s"])),
                 "use train_time_s + eval_time_s (the time of the epoch's work); wall_time_s also counts "
                 "checkpoints and logging."),
            ]
            got = _call(relative_speed_up, "relative_speed_up", {"logs": copy.deepcopy(logs), "branch": branch})
            _expect(call, got, np.array(expected), vector=True, hints=hints)
            count += 1
    return count


def _synthetic_agents() -> list[tuple[str, object, object]]:
    """(name, full agent, small agent) pairs in which the critic is pruned too, so that counting only the
    actor, only weights, or hidden units gives a different number from counting every parameter."""
    from ..agents import DDPG, DDPGConfig

    def agent(obs_dim, action_dim, hidden, critic_hidden):
        config = DDPGConfig(hidden=hidden, critic_hidden=critic_hidden, replay_capacity=10, warmup=10)
        return DDPG(obs_dim, action_dim, -np.ones(obs_dim), np.ones(obs_dim), config)
    return [("DDPG(obs 4, action 1, actor [20, 10], critic [30, 30])", agent(4, 1, (20, 10), (30, 30)),
             "DDPG(obs 4, action 1, actor [2, 1], critic [6, 3])", agent(4, 1, (2, 1), (6, 3))),
            ("DDPG(obs 12, action 3, actor [50, 40], critic [60, 50])", agent(12, 3, (50, 40), (60, 50)),
             "DDPG(obs 12, action 3, actor [5, 4], critic [60, 50])", agent(12, 3, (5, 4), (60, 50)))]


def _count(net, weights_only: bool = False) -> int:
    return sum(p.numel() for name, p in net.named_parameters() if not (weights_only and name.endswith("bias")))


@checker("Exercise: the parameter reduction against Full (Tables 5.6-5.12)")
def check_parameter_reduction(parameter_reduction) -> int:
    """``parameter_reduction(full_agent, branch_agent)`` -> 100 (1 - N_branch / N_full), N = actor + critic parameters.

    Checked on hand-made agents (critic pruned too) and on the shipped agents of all four tasks.
    """
    from ..pretrained import load_agent

    cases = []
    for full_name, full, small_name, small in _synthetic_agents():
        cases += [(full_name, full, small_name, small), (full_name, full, full_name, full)]
    for task in _STUDY_TASKS:
        full = load_agent(task, "full")
        cases += [(f"pretrained.load_agent({task!r}, 'full')", full, f"pretrained.load_agent({task!r}, {b!r})",
                   load_agent(task, b)) for b in ("ticket", "random_short")]
    for full_name, full, small_name, small in cases:
        call = f"parameter_reduction(full_agent=<{full_name}>, branch_agent=<{small_name}>)"
        n_full, n_small = _count(full.actor) + _count(full.critic), _count(small.actor) + _count(small.critic)
        expected = 100.0 * (1.0 - n_small / n_full)
        same = small is full
        units = sum(small.actor.hidden) / sum(full.actor.hidden)
        hints = [
            (lambda got: not same and np.isclose(got, 100.0 * (1.0 - _count(small.actor) / _count(full.actor))),
             "that counts the actor only; the agent trains its critic too: count the parameters of actor and "
             "critic (the pipeline's 'parameters' column)."),
            (lambda got: not same and np.isclose(got, 100.0 * (1.0 - units)),
             "that is the reduction in hidden units (Table 5.1's layer sizes); count the parameters, weights "
             "and biases of every layer of actor and critic."),
            (lambda got: not same and np.isclose(got, 100.0 * (1.0 - (_count(small.actor, True)
                                                                      + _count(small.critic, True))
                                                               / (_count(full.actor, True)
                                                                  + _count(full.critic, True)))),
             "the biases are parameters too."),
            (lambda got: np.isclose(got, 100.0 * n_small / n_full),
             "that is the share that is kept; the reduction is the share removed, 100 (1 - N_branch / N_full)."),
            (lambda got: not same and np.isclose(got, 100.0 * (n_full / n_small - 1.0)),
             "the reduction compares with Full's count: 100 (1 - N_branch / N_full), at most 100 %."),
            (lambda got: not same and np.isclose(got, expected / 100.0), "return a percentage, not a fraction."),
        ]
        got = _call(parameter_reduction, "parameter_reduction", {"full_agent": full, "branch_agent": small})
        _expect(call, got, np.array(expected), vector=True, hints=hints)
    return len(cases)


def _box(values) -> tuple[float, float]:
    """(median, IQR) as a box plot draws them (numpy's linear-interpolation percentiles, as matplotlib)."""
    q1, median, q3 = np.percentile(np.asarray(values, dtype=float), [25, 50, 75])
    return float(median), float(q3 - q1)


def _box_cases() -> list[tuple[str, dict]]:
    """Hand-made boxes (mean and median disagree; range and IQR disagree; the ticket far below) and the final
    J per seed of the shipped runs of all four tasks."""
    from ..pretrained import load_logs

    cases = [
        ("hand-made: one outlier lifts Full's mean", {"full": np.array([1.0, 2.0, 3.0, 100.0]),
                                                     "ticket": np.array([10.0, 11.0, 12.0, 13.0, 14.0]),
                                                     "random_short": np.array([9.0, 9.5, 10.0, 30.0])}),
        ("hand-made: narrow boxes, long whiskers", {"full": np.array([15.0, 16.0, 18.0]),
                                                   "ticket": np.array([20.0, 21.0, 21.5, 22.0, 40.0]),
                                                   "random_short": np.array([0.0, 17.0, 17.5, 18.0, 19.0])}),
        ("hand-made: the ticket far below", {"full": np.array([5.0, 6.0, 7.0]), "ticket": np.array([1.0, 2.0, 3.0]),
                                            "random_short": np.array([10.0, 11.0, 12.0])}),
    ]
    for task in _STUDY_TASKS:
        logs = load_logs(task)
        cases.append((f"final J per seed of pretrained.load_logs({task!r})",
                      {b: np.array([seeds[s][-1]["J"] for s in sorted(seeds)]) for b, seeds in logs.items()}))
    return cases


@checker("Exercise: read Fig. 5.2's box plot (median, gap, IQR)")
def check_read_box_plot(read_box_plot) -> int:
    """``read_box_plot(values)`` -> (branch with the highest median, median gap ticket - random short,
    whether that gap is larger than the larger of the two boxes' IQRs)."""
    cases = _box_cases()
    for name, values in cases:
        call = f"read_box_plot(values=<{name}: " + ", ".join(f"{b}={_fmt(v)}" for b, v in values.items()) + ">)"
        got = _call(read_box_plot, "read_box_plot", {"values": values})
        if not isinstance(got, (tuple, list)) or len(got) != 3:
            raise AssertionError(f"{call}\n  expected a tuple (branch, gap, gap_exceeds_iqr), got "
                                 f"{type(got).__name__} {got!r}")
        best, gap, exceeds = got
        medians = {b: _box(v)[0] for b, v in values.items()}
        means = {b: float(np.mean(v)) for b, v in values.items()}
        top = max(medians.values())
        winners = sorted(b for b, m in medians.items() if np.isclose(m, top, rtol=0, atol=1e-12))
        if best not in winners:
            hint = ("\n  hint: that branch has the highest mean; the box's middle line is the median."
                    if best == max(means, key=means.get) else "")
            raise AssertionError(f"{call} returned the branch {best!r} first\n  expected {' or '.join(map(repr, winners))}"
                                 f" (the highest median line: {', '.join(f'{b} {m:.4g}' for b, m in medians.items())})"
                                 f"\n  got      {best!r}{hint}")
        (m_t, iqr_t), (m_s, iqr_s) = _box(values["ticket"]), _box(values["random_short"])
        expected_gap = m_t - m_s
        t, s = values["ticket"], values["random_short"]
        _expect(f"{call}\n  returned the gap (second item)", gap, np.array(expected_gap), vector=True, hints=[
            (lambda g: np.isclose(g, -expected_gap) and expected_gap != 0,
             "the gap is ticket minus random short: positive when the ticket's median is higher."),
            (lambda g: np.isclose(g, np.mean(t) - np.mean(s)), "compare the medians (the boxes' middle lines), "
                                                               "not the means."),
        ])
        expected_exceeds = bool(abs(expected_gap) > max(iqr_t, iqr_s))
        if not isinstance(exceeds, (bool, np.bool_)) or bool(exceeds) != expected_exceeds:
            spans = {b: float(np.ptp(v)) for b, v in (("ticket", t), ("random_short", s))}
            if not isinstance(exceeds, (bool, np.bool_)):
                hint = "\n  hint: the third item is True or False."
            elif bool(exceeds) == (abs(expected_gap) > min(iqr_t, iqr_s)):
                hint = "\n  hint: compare with the larger of the two IQRs: the gap must clear the wider box."
            elif bool(exceeds) == (abs(expected_gap) > max(spans.values())):
                hint = ("\n  hint: the IQR is the height of the box, Q3 - Q1, not the span of the whiskers or "
                        "of all values.")
            elif bool(exceeds) == (expected_gap > max(iqr_t, iqr_s)):
                hint = "\n  hint: a gap counts whichever branch is ahead: compare its size, |gap|."
            else:
                hint = ""
            raise AssertionError(f"{call} returned gap_exceeds_iqr (third item)\n  expected {expected_exceeds} "
                                 f"(|gap| {abs(expected_gap):.4g}, IQR ticket {iqr_t:.4g}, random short "
                                 f"{iqr_s:.4g})\n  got      {exceeds!r}{hint}")
    return len(cases)


# ---- notebook 09
# A controlled comparison (practice 09, Section 5.7): the design of two arms that differ in exactly one
# factor, the paired differences of their final J, and the percentile bootstrap CI of their mean. The
# design checker compares every run with the base it was made from; the statistics are recomputed here
# (``experiment.stats.bootstrap_ci``) from the same inputs.
__all__ += ["check_design_comparison", "check_paired_differences", "check_bootstrap_ci"]

_RUN_FACTORS = ("task", "backend", "csm")


def _design_cases() -> list[tuple]:
    """(base RunSpec, factor, value_a, value_b, seeds): a RunSpec factor, config factors, unsorted seeds."""
    from dataclasses import replace

    from ..experiment import RunSpec, preset_config
    small = preset_config("test", hidden=(4, 4), update_backend="numpy")
    return [(RunSpec(small, "circular_track", "pymunk", True, 0, 777), "csm", True, False, [0, 1, 2]),
            (RunSpec(replace(small, tau=2e-3), "circular_track", "pymunk", True, 0, 12345), "tau", 1e-3, 1e-2,
             [3, 1, 4]),
            (RunSpec(small, "planar_hit", "pymunk", True, 5, 99), "hidden", (100, 100), (4, 4), [0, 1]),
            (RunSpec(small, "circular_track", "pymunk", False, 0, 5), "backend", "pymunk", "mujoco", [7])]


def _settings(spec) -> dict:
    """Everything a run is, but its seed: the RunSpec's fields and its config's, in one flat dict."""
    from dataclasses import fields
    flat = {name: getattr(spec, name) for name in (*_RUN_FACTORS, "eval_seed", "algo")}
    flat.update({f.name: getattr(spec.config, f.name) for f in fields(spec.config)})
    return flat


def _spec_text(spec) -> str:
    c = spec.config
    return (f"RunSpec(task={spec.task!r}, backend={spec.backend!r}, csm={spec.csm}, seed={spec.seed}, "
            f"eval_seed={spec.eval_seed}, config=<hidden {tuple(c.hidden)}, tau {c.tau:g}, {c.epochs} epochs>)")


def _check_arm(call: str, name: str, arm, base, factor: str, value, seeds: list, other_seeds) -> None:
    """One arm of a design: RunSpecs, exactly the given seeds, the base's eval_seed, only ``factor`` changed."""
    from ..experiment import RunSpec
    if not isinstance(arm, (list, tuple)) or not arm or not all(isinstance(s, RunSpec) for s in arm):
        raise AssertionError(f"{call}\n  expected arm {name} as a list of RunSpec, one per seed, got "
                             f"{type(arm).__name__} {arm!r:.200}")
    got_seeds = [s.seed for s in arm]
    if sorted(got_seeds) != sorted(seeds):
        hint = ("the two arms must run the same seeds: run s of arm A and run s of arm B then draw from the same "
                "random streams (initialisation, exploration noise, start states), so what differs between them is "
                "the factor, not the luck of the draw (and exercise 2 pairs them by seed)."
                if name == "B" and sorted(other_seeds) == sorted(seeds) else
                "one run per seed in `seeds`, each seed once.")
        raise AssertionError(f"{call}\n  expected arm {name} to run the seeds {sorted(seeds)}, got seeds "
                             f"{got_seeds}\n  hint: {hint}")
    eval_seeds = sorted({s.eval_seed for s in arm})
    if eval_seeds != [base.eval_seed]:
        raise AssertionError(f"{call}\n  expected every run of arm {name} to evaluate with eval_seed "
                             f"{base.eval_seed} (the base's), got eval seeds {eval_seeds}\n  hint: eval_seed picks "
                             f"the start states of the evaluation episodes that give J; keep the base's in every "
                             f"run of both arms, so that both arms are scored on the same start states.")
    wanted = {**_settings(base), factor: value}
    for spec in arm:
        have = _settings(spec)
        if have[factor] != value:
            raise AssertionError(f"{call}\n  expected arm {name}'s runs to have {factor} = {value!r}, got "
                                 f"{factor} = {have[factor]!r} (seed {spec.seed})\n  hint: arm A takes value_a, "
                                 f"arm B value_b. If both arms ended with the same value, they share one object: "
                                 f"build a new RunSpec (and a new config) for each arm instead of changing one.")
        others = {k: (wanted[k], have[k]) for k in wanted if k != factor and have[k] != wanted[k]}
        if others:
            changes = ", ".join(f"{k}: base {a!r}, this run {b!r}" for k, (a, b) in others.items())
            hint = ("exactly one factor may differ from the base, or a difference between the arms could come from "
                    "any of them.")
            if factor == "csm" and "hidden" in others:
                hint = ("that is how Table 5.4 compares CSM on and off (larger networks without the manifold): "
                        "a second factor, so a difference could come from either. Change the CSM only.")
            raise AssertionError(f"{call}\n  expected arm {name}'s run of seed {spec.seed} to differ from base in "
                                 f"{factor} only, got other changes: {changes}\n  hint: {hint}")


@checker("Exercise: a controlled design, one factor changed (Section 5.7)")
def check_design_comparison(design_comparison) -> int:
    """``design_comparison(base, factor, value_a, value_b, seeds)`` -> (arm A, arm B), lists of RunSpec.

    Controlled: both arms run exactly ``seeds`` with the base's eval_seed (the same evaluation start
    states), arm A has ``factor`` = value_a and arm B value_b, and nothing else differs from ``base``;
    ``base`` itself stays as it was.
    """
    import copy

    cases = _design_cases()
    for base, factor, value_a, value_b, seeds in cases:
        args = {"base": copy.deepcopy(base), "factor": factor, "value_a": value_a, "value_b": value_b,
                "seeds": list(seeds)}
        call = (f"design_comparison(base={_spec_text(base)}, factor={factor!r}, value_a={value_a!r}, "
                f"value_b={value_b!r}, seeds={seeds})")
        got = _call(design_comparison, "design_comparison", args)
        if _settings(args["base"]) != _settings(base) or args["base"].seed != base.seed:
            raise AssertionError(f"{call}\n  expected base to stay as it was, got it changed to "
                                 f"{_spec_text(args['base'])}\n  hint: the arms are new RunSpecs made from base; "
                                 f"changing base (or its config) in place changes every spec that shares it.")
        if not isinstance(got, (tuple, list)) or len(got) != 2:
            raise AssertionError(f"{call}\n  expected a pair (arm_a, arm_b), got {type(got).__name__} {got!r:.200}")
        arm_a, arm_b = got
        _check_arm(call, "A", arm_a, base, factor, value_a, seeds, seeds)
        _check_arm(call, "B", arm_b, base, factor, value_b, seeds, [s.seed for s in arm_a])
    return len(cases)


def _paired_cases() -> list[tuple[dict, dict]]:
    rng = np.random.default_rng(9)
    return [({0: 50.0, 1: 52.0, 2: 47.5}, {0: 55.0, 1: 51.0, 2: 49.5}),
            ({2: 41.0, 0: 44.5, 1: 39.0}, {1: 47.0, 2: 40.0, 0: 52.0}),        # the same seeds, other orders
            (dict(zip([11, 3, 7, 5], rng.normal(50, 5, 4).tolist())),
             dict(zip([5, 7, 3, 11], rng.normal(53, 5, 4).tolist()))),
            ({4: 60.0}, {4: 58.5})]


@checker("Exercise: the paired differences B - A, seed by seed")
def check_paired_differences(paired_differences) -> int:
    """``paired_differences(final_a, final_b)`` -> [b[s] - a[s] for s in sorted seeds] as an array; ValueError when
    the arms ran different seeds."""
    cases = _paired_cases()
    for a, b in cases:
        args = {"final_a": dict(a), "final_b": dict(b)}
        call = _describe("paired_differences", args)
        expected = np.array([b[s] - a[s] for s in sorted(a)])
        by_position = np.array(list(b.values())) - np.array(list(a.values()))
        hints = [
            (lambda got: expected.any() and _close(got, -expected), "that is A - B: the effect of the factor is "
                                                                    "arm B minus arm A."),
            (lambda got: _close(got, by_position) and not _close(by_position, expected),
             "the two dictionaries list their seeds in different orders: pair the values by seed, b[s] - a[s] for "
             "the same s, not by position."),
            (lambda got: got.size == expected.size > 1 and _close(np.sort(got), np.sort(expected)),
             "the differences are right, but not in increasing seed order; exercise 3 resamples them by "
             "position, so the order is fixed: sorted seeds."),
            (lambda got: got.size == 1 and expected.size > 1 and _close(got.ravel(), [expected.mean()]),
             "return one difference per seed (an array), not their mean: exercise 3 resamples them."),
        ]
        _expect(call, _call(paired_differences, "paired_differences", args), expected, vector=True, hints=hints)
    a, b = {0: 1.0, 1: 2.0, 2: 3.0}, {0: 1.5, 1: 2.5, 3: 3.5}
    call = _describe("paired_differences", {"final_a": a, "final_b": b})
    try:
        got = paired_differences(dict(a), dict(b))
    except ValueError:
        return len(cases) + 1
    except Exception as error:
        raise AssertionError(f"{call}\n  expected a ValueError naming the seeds that differ, got "
                             f"{type(error).__name__}: {error}") from error
    raise AssertionError(f"{call}\n  expected a ValueError (arm A ran the seeds [0, 1, 2], arm B [0, 1, 3]: they are "
                         f"not paired), got {_fmt(got)}\n  hint: differences of the common seeds only would hide "
                         f"that the design was not controlled; raise ValueError instead.")


def _symmetric(got: np.ndarray, centre: float, scale: float, z: float) -> bool:
    """True for centre +- k scale with k within 0.1 of z (so 1.96 for any confidence near 95 % counts too)."""
    half = (got[1] - got[0]) / 2
    return bool(scale > 0 and np.isclose((got[0] + got[1]) / 2, centre, atol=1e-9) and abs(half / scale - z) < 0.1)


def _bootstrap_means(d: np.ndarray, n_boot: int, seed: int) -> np.ndarray:
    return d[np.random.default_rng(seed).integers(0, d.size, size=(n_boot, d.size))].mean(axis=1)


@checker("Exercise: the percentile bootstrap CI of the mean difference")
def check_bootstrap_ci(bootstrap_ci) -> int:
    """``bootstrap_ci(differences, n_boot, confidence, seed)`` -> (lower, upper), compared with
    ``experiment.stats.bootstrap_ci(differences, np.mean, confidence, n_boot, seed)``."""
    from statistics import NormalDist

    from ..experiment.stats import bootstrap_ci as reference

    rng = np.random.default_rng(13)
    cases = [(np.array([5.0, -1.0, 2.0]), 1000, 0.95, 0), (rng.normal(1.0, 2.0, 5), 10_000, 0.95, 7),
             (rng.normal(-0.5, 1.0, 8), 2000, 0.9, 3), (np.array([4.2]), 500, 0.95, 1),
             (rng.normal(0.0, 3.0, 4), 5000, 0.8, 11)]
    for d, n_boot, confidence, seed in cases:
        args = {"differences": d, "n_boot": n_boot, "confidence": confidence, "seed": seed}
        call = _describe("bootstrap_ci", args)
        expected = np.array(reference(d, np.mean, confidence, n_boot, seed))
        means = _bootstrap_means(d, n_boot, seed)
        z = NormalDist().inv_cdf((1 + confidence) / 2)
        tail = 100 * (1 - confidence) / 2
        hints = [
            (lambda got: d.size > 1 and _close(got, expected[::-1]), "return (lower, upper), the lower end first."),
            (lambda got: d.size > 1 and _symmetric(got, means.mean(), means.std(), z),
             "that is mean +- z std of the resampled means (a normal approximation); the percentile bootstrap "
             "takes the percentiles of the resampled means themselves."),
            (lambda got: d.size > 1 and _symmetric(got, d.mean(), d.std(ddof=1) / np.sqrt(d.size), z),
             "that is the normal-theory interval mean +- z s / sqrt(n), not the bootstrap."),
            (lambda got: _close(got, np.percentile(means, [100 * (1 - confidence), 100 * confidence])),
             f"the interval leaves (1 - confidence) / 2 on each side: for {confidence:.0%} the {tail:g}th and "
             f"{100 - tail:g}th percentiles."),
            (lambda got: d.size > 1 and _close(got, np.percentile(d, [tail, 100 - tail])),
             "these are percentiles of the differences themselves; take them of the n_boot resampled means."),
            (lambda got: d.size > 1 and _close(got, [d.mean(), d.mean()]),
             "resample with replacement: a resample that holds every value once always has the same mean."),
            (lambda got: d.size > 1 and got[0] <= d.mean() <= got[1],
             "the interval is plausible but comes from other draws: one generator numpy.random.default_rng(seed), "
             "one call of its integers(0, n, size=(n_boot, n)) for the indices, the mean of each row, then "
             "numpy.percentile."),
        ]
        _expect(call, _call(bootstrap_ci, "bootstrap_ci", args), expected, atol=1e-9, rtol=1e-9, hints=hints)
    return len(cases)
