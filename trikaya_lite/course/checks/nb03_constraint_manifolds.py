"""Graders of practice 03: the circle's Jacobian and curvature term, the planar arm's Jacobian (Section 3.2)."""

from __future__ import annotations

import numpy as np

from .framework import _call, checker, _close, _describe, _expect

__all__ = ["check_circle_jacobian", "check_circle_curvature", "check_planar_arm_jacobian"]


def _circle():
    from ...tasks.circular_track import circular_track_constraints

    return circular_track_constraints()


_CIRCLE_STATES = [
    (np.array([1.0, 0.0]), np.array([0.0, 1.0])),
    (np.array([0.6, 0.8]), np.array([-0.4, 0.3])),
    (np.array([-0.28, 0.96]), np.array([0.5, 0.7])),
    (np.array([1.1, -0.3]), np.array([0.2, -0.9])),  # off the circle: the formulas hold anywhere
]


@checker("Exercise: the circle's Jacobian J_f(q)")
def check_circle_jacobian(circle_jacobian) -> int:
    """``circle_jacobian(q)`` -> J_f (1, 2) of f(q) = x^2 + y^2 - 1."""
    cs = _circle()
    for q, dq in _CIRCLE_STATES:
        args = {"q": q}
        call = _describe("circle_jacobian", args)
        expected = cs.evaluate(q, dq).J_f
        hints = [
            (lambda got: _close(got, expected / 2), "d(x^2)/dx = 2x: a factor 2 is missing."),
            (lambda got: _close(got, -expected), "the sign is flipped."),
            (lambda got: _close(got, expected[:, ::-1]), "the columns are swapped: column i is df/dq_i."),
        ]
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
        hints = [
            (
                lambda got: _close(got, values.J_f @ dq),
                "that is J_f q_dot = f_dot, the velocity of the constraint; the curvature term is the part of "
                "f_ddot that does not depend on q_ddot: d/dt(J_f) q_dot.",
            ),
            (lambda got: _close(got, expected / 2), "the Hessian of x^2 + y^2 is 2 I: a factor 2 is missing."),
            (lambda got: _close(got, -expected), "the sign is flipped: q_dot^T H q_dot >= 0 for a circle."),
        ]
        _expect(call, _call(circle_curvature, "circle_curvature", args), expected, vector=True, hints=hints)
    return len(_CIRCLE_STATES)


@checker("Exercise: the planar arm's end-effector Jacobian")
def check_planar_arm_jacobian(planar_arm_jacobian) -> int:
    """``planar_arm_jacobian(q)`` -> d p_ee / d q (2, 3), links 0.5, 0.4, 0.4, angles relative to the previous link."""
    from ..examples import finite_difference_jacobian, planar_arm_end_effector

    configurations = [
        np.array([0.3, -0.5, 0.8]),
        np.array([1.2, 0.4, -1.0]),
        np.array([-2.0, 1.5, 0.2]),
        np.array([0.0, 0.0, 0.0]),
    ]
    for q in configurations:
        args = {"q": q}
        call = _describe("planar_arm_jacobian", args)
        expected = finite_difference_jacobian(planar_arm_end_effector, q)
        absolute = finite_difference_jacobian(
            lambda a: np.array(
                [
                    0.5 * np.cos(a[0]) + 0.4 * np.cos(a[1]) + 0.4 * np.cos(a[2]),
                    0.5 * np.sin(a[0]) + 0.4 * np.sin(a[1]) + 0.4 * np.sin(a[2]),
                ]
            ),
            q,
        )
        hints = [
            (
                lambda got: _close(got, absolute, atol=1e-6),
                "the joint angles are relative: link i points at q_1 + ... + q_i, so joint 1 moves all three links.",
            ),
            (
                lambda got: _close(np.abs(got), np.abs(expected), atol=1e-6),
                "the magnitudes are right but a sign is off: d cos(u)/du = -sin(u).",
            ),
            (
                lambda got: _close(got[:, ::-1], expected, atol=1e-6),
                "the columns are in reverse order: column i is d p_ee / d q_i.",
            ),
        ]
        _expect(call, _call(planar_arm_jacobian, "planar_arm_jacobian", args), expected, atol=1e-6, hints=hints)
    return len(configurations)
