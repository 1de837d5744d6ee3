"""Graders of practice 04: J_c (Eq. 3.30), a null-space basis, the tangent-space acceleration (Eq. 3.32), the
canonical slack step (Algorithm 2.1).
"""

from __future__ import annotations

import numpy as np

from .framework import _as_array, _call, checker, _close, _describe, _expect, _fmt

__all__ = ["check_constraint_jacobian", "check_null_space", "check_tangent_acceleration", "check_canonical_slack_step"]


def _atacom_cases():
    """(ConstraintSet, q, dq, mu, K_f, K_g) cases: the Circular Track, and a 3-DoF set with F=1, G=2."""
    import casadi as ca

    from ...constraints import ConstraintSet
    from ...tasks.circular_track import circular_track_constraints

    circle = circular_track_constraints()
    q = ca.SX.sym("q", 3)
    arm_like = ConstraintSet(
        q, f=[q[0] + 0.5 * ca.sin(q[1]) - 0.2 * q[2] ** 2], g=[q[1] ** 2 + q[2] - 1.0, -q[0] - 0.3 * q[2]]
    )
    no_inequality = ConstraintSet(q, f=[q[0] ** 2 + q[1] ** 2 + q[2] ** 2 - 1.0])
    return [
        (circle, np.array([0.6, 0.8]), np.array([-0.4, 0.3]), np.array([0.9]), np.array([0.1]), np.array([2.0])),
        (circle, np.array([1.05, -0.2]), np.array([0.3, 0.5]), np.array([0.4]), np.array([0.1]), np.array([2.0])),
        (
            arm_like,
            np.array([0.2, 0.5, -0.3]),
            np.array([0.1, -0.4, 0.6]),
            np.array([0.7, 1.3]),
            np.array([0.5]),
            np.array([0.25, 3.0]),
        ),
        (
            no_inequality,
            np.array([0.6, 0.0, 0.8]),
            np.array([0.0, 1.0, 0.0]),
            np.zeros(0),
            np.array([0.3]),
            np.zeros(0),
        ),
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
        hints = [
            (
                lambda got: _close(got, plain),
                "that is J_c of the position-level constraint (Eq. 3.21). The viability constraint (Eq. 3.28) "
                "scales J_f by K_f and J_g by K_g.",
            ),
            (
                lambda got: (
                    _close(got[:, n:], np.vstack((np.zeros((F, G)), np.diag(mu**2 / 2))))
                    or _close(got[:, n:], np.vstack((np.zeros((F, G)), np.diag(mu**2))))
                ),
                "the slack block is the derivative of mu^2 / 2 with respect to mu: diag(mu).",
            ),
            (
                lambda got: got.shape == expected.shape and _close(got[:F, n:], np.diag(mu)[:F]) and G > 0,
                "the slack block belongs to the inequality rows (bottom right); equality rows have no slack.",
            ),
        ]
        _expect(call, _call(constraint_jacobian, "constraint_jacobian", args), expected, hints=hints)
    return len(cases)


@checker("Exercise: an orthonormal null-space basis N_c (Eqs. 3.22-3.23)")
def check_null_space(null_space) -> int:
    """``null_space(J_c)`` -> N (width, width - rank) with J_c N = 0 and N^T N = I. Any such basis passes."""
    rng = np.random.default_rng(11)
    matrices = [
        np.array([[0.12, 0.16, 0.0], [0.0, -2.0, 0.9]]),
        rng.normal(size=(3, 5)),
        np.array([[1.0, 2.0, 2.0]]),
        rng.normal(size=(2, 6)),
    ]
    for J_c in matrices:
        args = {"J_c": J_c}
        call = _describe("null_space", args)
        m, width = J_c.shape
        got = _as_array(_call(null_space, "null_space", args), call)
        k = width - np.linalg.matrix_rank(J_c)
        if got.shape != (width, k):
            message = (
                f"{call}\n  expected shape ({width}, {k}): one column per free direction "
                f"(width {width} - rank {width - k}), got shape {got.shape}"
            )
            if got.shape == (k, width):
                message += "\n  hint: it looks transposed: the basis vectors are the columns of N."
            elif got.ndim == 2 and got.shape[0] == m:
                message += "\n  hint: N multiplies vectors of length n+G from the left of J_c N; rows of U live in the wrong space."
            raise AssertionError(message)
        residual = np.abs(J_c @ got).max()
        if residual > 1e-8:
            raise AssertionError(
                f"{call}\n  expected J_c @ N = 0, got max |J_c @ N| = {residual:.3g}"
                "\n  hint: the null space is spanned by the right-singular vectors whose singular "
                "values are zero: the rows of V^T after the first rank(J_c)."
            )
        gram = got.T @ got
        if not _close(gram, np.eye(k), atol=1e-8, rtol=0.0):
            raise AssertionError(f"{call}\n  expected orthonormal columns, N^T N = I, got N^T N =\n{_fmt(gram)}")
    return len(matrices)


@checker("Exercise: the tangent-space acceleration (Algorithm 2.1, line 8)")
def check_tangent_acceleration(tangent_acceleration) -> int:
    """``tangent_acceleration(J_c, c, psi, N_c, alpha, K_c, a_max)`` -> [q_ddot; mu_dot] (n+G,), untruncated."""
    from ...atacom import Atacom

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
        hints = [
            (
                lambda got: _close(got, J_pinv @ (K_c * c + psi) + tangent),
                "the drift term has the wrong sign: it must cancel K_c c + psi, so it is -J_c^+ (K_c c + psi).",
            ),
            (
                lambda got: _close(got, -J_pinv @ psi + tangent),
                "the error correction K_c c is missing (Eq. 3.32 alone does not pull the state back "
                "onto the manifold).",
            ),
            (
                lambda got: _close(got, -J_c.T @ (K_c * c + psi) + tangent),
                "J_c^T is not the pseudo-inverse: use the Moore-Penrose pseudo-inverse J_c^+.",
            ),
            (
                lambda got: _close(got, -J_pinv @ (K_c * c + psi) + N @ alpha),
                "alpha lies in [-1, 1]: scale it by a_max before mapping it through N_c.",
            ),
            (lambda got: _close(got, -J_pinv @ (K_c * c + psi)), "the learned part N_c (a_max alpha) is missing."),
        ]
        _expect(call, _call(tangent_acceleration, "tangent_acceleration", args), expected, atol=1e-7, hints=hints)
    return len(cases)


@checker("Exercise: the canonical slack step (Algorithm 2.1, line 10; Eqs. 3.28, 3.30)")
def check_canonical_slack_step(canonical_slack_step) -> int:
    """``canonical_slack_step(mu, mu_dot, dt)`` -> mu_{k+1} = |mu_k + mu_dot_k dt| (G,).

    Line 10 of Algorithm 2.1 as printed (mu in R^G) lets mu cross zero; only mu^2 / 2 enters c
    (Eq. 3.28) but J_c holds diag(mu) (Eq. 3.30), so the sign would flip alpha's meaning unseen.
    The cases cross zero in both directions, stay positive, start at 0, and have G = 0.
    """
    from ...atacom import integrate_slack

    cases = [
        (np.array([0.5]), np.array([-1.0]), 0.1),  # stays positive: the plain Euler step
        (np.array([0.05]), np.array([-2.0]), 0.1),  # crosses zero: reflected to 0.15
        (np.array([0.3, 0.02, 1.2]), np.array([0.5, -0.9, -20.0]), 0.1),
        (np.array([0.0]), np.array([-3.0]), 0.004),  # starts on the boundary
        (np.array([0.0, 0.4]), np.array([2.0, -150.0]), 0.004),
        (np.zeros(0), np.zeros(0), 0.004),  # no inequality constraints
    ]
    for mu, dmu, dt in cases:
        args = {"mu": mu, "mu_dot": dmu, "dt": dt}
        call = _describe("canonical_slack_step", args)
        expected = integrate_slack(mu, dmu, dt, "canonical")
        euler = mu + dmu * dt
        hints = [
            (
                lambda got: (euler < 0).any() and _close(got, euler),
                "this is line 10 as printed: mu crossed zero and stayed negative. Only mu^2 / 2 enters c, so "
                "reflect it to |mu|: the same constraint state, with the sign the reset (line 2) chose.",
            ),
            (
                lambda got: (euler < 0).any() and _close(got, np.maximum(euler, 0.0)),
                "clamping at 0 is not reflecting: mu^2 / 2 changes, so c jumps (Eq. 3.28). Take |mu| instead.",
            ),
            (
                lambda got: _close(got, np.abs(mu) + dmu * dt),
                "the absolute value goes on the new slack, after the Euler step, not on the old one.",
            ),
            (
                lambda got: _close(got, np.abs(mu - dmu * dt)),
                "the Euler step adds mu_dot dt (the slack moves with its rate).",
            ),
            (lambda got: _close(got, np.abs(mu + dmu)), "mu_dot is a rate: multiply it by the control period dt."),
        ]
        _expect(call, _call(canonical_slack_step, "canonical_slack_step", args), expected, vector=True, hints=hints)
    return len(cases)
