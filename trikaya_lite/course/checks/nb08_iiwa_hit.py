"""Graders of practice 08 (IIWA Hit, Section 5.6, Table 5.11): the iiwa14's forward kinematics to the rod tip,
the on-table equality constraint's Jacobian J_f from CasADi, and its curvature term b_f = q_dot^T H_f q_dot
(Eq. 3.31).

The kinematics checker compares with ``tasks.iiwa_kinematics.iiwa_forward_kinematics`` (compiled once
with CasADi); the constraint checkers with the ``ConstraintSet`` of ``tasks.iiwa_hit.iiwa_hit_constraints``
(its ``evaluate``), at the start pose and at random poses.
"""

from __future__ import annotations

import functools

import numpy as np

from .framework import _call, _close, _describe, _expect, checker

__all__ = ["check_rod_tip", "check_on_table_jacobian", "check_on_table_curvature"]


@functools.lru_cache(maxsize=1)
def _robot():
    """(IIWA14, the rod tip and R_7 as CasADi functions of the 7 joint angles, the start pose)."""
    import casadi as ca

    from ...tasks.iiwa_hit import start_configuration
    from ...tasks.iiwa_kinematics import IIWA14, iiwa_forward_kinematics

    robot = IIWA14()
    q = ca.SX.sym("q", 7)
    frames = iiwa_forward_kinematics(q, robot)
    tip, R7 = ca.Function("tip", [q], [frames["tip"]]), ca.Function("R7", [q], [frames["R7"]])
    return robot, tip, R7, start_configuration(robot=robot)


def _poses(count: int, seed: int) -> list[np.ndarray]:
    robot, _, _, q0 = _robot()
    rng = np.random.default_rng(seed)
    return [q0.copy(), np.zeros(7)] + [rng.uniform(-0.8, 0.8, 7) * np.asarray(robot.q_max) for _ in range(count)]


@checker("Exercise: the iiwa14's rod tip by forward kinematics (Section 5.6)")
def check_rod_tip(rod_tip) -> int:
    """``rod_tip(q, offsets, axes, rod)`` -> the rod tip (3,) in the robot frame, compared with
    ``iiwa_forward_kinematics(q)["tip"]``: p_i = p_{i-1} + R_{i-1} [0, 0, d_i], R_i = R_{i-1} Rot(axis_i, q_i),
    tip = p_7 + R_7 [0, 0, rod]."""
    robot, tip, R7, _ = _robot()
    poses = _poses(3, seed=5)
    for q in poses:
        args = {"q": q, "offsets": tuple(robot.offsets), "axes": tuple(robot.axes), "rod": robot.rod}
        expected = np.asarray(tip(q)).ravel()
        flipped = np.where([a.startswith("-") for a in robot.axes], -q, q)
        hints = [
            (
                lambda got: _close(got, np.asarray(tip(flipped)).ravel(), atol=1e-9),
                "the axis '-y' turns the other way: Rot(-y, q) = Rot(y, -q).",
            ),
            (
                lambda got: _close(got, expected - robot.rod * np.asarray(R7(q))[:, 2], atol=1e-9),
                "the rod: the tip lies rod metres along joint 7's z axis beyond the last joint, tip = p_7 + R_7 [0, 0, rod].",
            ),
            (
                lambda got: np.isclose(got[2], sum(robot.offsets) + robot.rod) and not np.isclose(expected[2], got[2]),
                "every offset is added along the z axis of the frame before it (R_{i-1} [0, 0, d_i]), not along the "
                "base's z axis.",
            ),
        ]
        _expect(
            _describe("rod_tip", args), _call(rod_tip, "rod_tip", args), expected, atol=1e-9, vector=True, hints=hints
        )
    return len(poses)


@functools.lru_cache(maxsize=4)
def _constraints(q7: float):
    """The ConstraintSet of Table 5.11 with joint 7 held at ``q7``."""
    from ...tasks.iiwa_hit import iiwa_hit_constraints

    return iiwa_hit_constraints(q7)


def _table_cases(seed: int) -> list[tuple[np.ndarray, np.ndarray, float]]:
    """(q (6,), q_dot (6,), q7): the start pose at rest and moving, random poses and speeds, two q7."""
    robot, _, _, q0 = _robot()
    rng = np.random.default_rng(seed)
    v_max = np.asarray(robot.v_max)[:6]
    cases = [
        (q0[:6].copy(), np.zeros(6), float(q0[6])),
        (q0[:6].copy(), 0.5 * v_max * np.sign(np.arange(6) - 2.5), float(q0[6])),
    ]
    for q7 in (float(q0[6]), 0.4):
        q = q0[:6] + rng.uniform(-0.4, 0.4, 6)
        cases.append((q, rng.uniform(-1, 1, 6) * v_max, q7))
    return cases


@checker("Exercise: the on-table constraint's Jacobian J_f(q) from CasADi (Table 5.11)")
def check_on_table_jacobian(on_table_jacobian) -> int:
    """``on_table_jacobian(q, q7)`` -> J_f (1, 6) of f(q) = z_tip(q, q7) - 0.1505, compared with
    ``iiwa_hit_constraints(q7).evaluate(q, 0).J_f``."""
    cases = _table_cases(seed=2)
    for q, _, q7 in cases:
        expected = _constraints(q7).evaluate(q, np.zeros(6)).J_f
        args = {"q": q, "q7": q7}
        hints = [
            (
                lambda got: got.shape == (1, 7) or got.shape == (7,),
                "differentiate with respect to the six controlled joints q1..q6 only: joint 7 is held at q7.",
            ),
            (
                lambda got: got.shape == (3, 6),
                "that is the Jacobian of the whole tip position; f is its height (the z row) minus 0.1505.",
            ),
            (
                lambda got: got.size == 6 and _close(got.reshape(1, 6), expected, atol=1e-4),
                "close but not exact: a finite difference? ca.jacobian gives the exact derivative.",
            ),
        ]
        _expect(
            _describe("on_table_jacobian", args),
            _call(on_table_jacobian, "on_table_jacobian", args),
            expected,
            atol=1e-9,
            hints=hints,
        )
    return len(cases)


@checker("Exercise: the on-table constraint's curvature term b_f = q_dot^T H_f q_dot (Eq. 3.31)")
def check_on_table_curvature(on_table_curvature) -> int:
    """``on_table_curvature(q, dq, q7)`` -> b_f (1,), the second-order term of d^2 f / dt^2 = J_f q_ddot + b_f,
    compared with ``iiwa_hit_constraints(q7).evaluate(q, dq).b_f``."""
    cases = _table_cases(seed=4)
    for q, dq, q7 in cases:
        values = _constraints(q7).evaluate(q, dq)
        expected = values.b_f
        args = {"q": q, "dq": dq, "q7": q7}
        hints = [
            (
                lambda got: np.any(dq) and _close(got, expected / 2, atol=1e-9),
                "that is half of it: d^2 f / dt^2 = J_f q_ddot + q_dot^T H_f q_dot, without the 1/2 of a Taylor series.",
            ),
            (
                lambda got: np.any(dq) and _close(got, values.J_f @ dq, atol=1e-9),
                "that is df/dt = J_f q_dot, the first derivative; b_f is the part of the second that q_ddot does not "
                "multiply.",
            ),
            (
                lambda got: got.shape == (6, 6) or got.shape == (1, 6, 6),
                "that is the Hessian H_f itself; b_f = q_dot^T H_f q_dot is one number per equality.",
            ),
        ]
        _expect(
            _describe("on_table_curvature", args),
            _call(on_table_curvature, "on_table_curvature", args),
            expected,
            atol=1e-8,
            vector=True,
            hints=hints,
        )
    return len(cases)
