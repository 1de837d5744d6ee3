"""Mutants of practice 08: the rod tip's forward kinematics, the on-table J_f and b_f from CasADi."""

import casadi as ca
import numpy as np

from trikaya_lite.tasks.iiwa_hit import IIWA_HIT
from trikaya_lite.tasks.iiwa_kinematics import iiwa_forward_kinematics


def _rotation(axis, angle, signed=True):
    c, s = np.cos(angle), np.sin(angle)
    if signed and axis.startswith("-"):
        s = -s
    if axis.endswith("z"):
        return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def tip_ignoring_the_minus(q, offsets, axes, rod):
    """Treats '-y' as 'y': joint 4 turns the wrong way."""
    p, R = np.zeros(3), np.eye(3)
    for d, axis, angle in zip(offsets, axes, q):
        p = p + R @ np.array([0.0, 0.0, d])
        R = R @ _rotation(axis, angle, signed=False)
    return p + R @ np.array([0.0, 0.0, rod])


def tip_without_the_rod(q, offsets, axes, rod):
    """Stops at joint 7: forgets the rod."""
    p, R = np.zeros(3), np.eye(3)
    for d, axis, angle in zip(offsets, axes, q):
        p = p + R @ np.array([0.0, 0.0, d])
        R = R @ _rotation(axis, angle)
    return p


def tip_rotating_before_the_offset(q, offsets, axes, rod):
    """p_i = p_{i-1} + R_i [0, 0, d_i]: turns the body before moving along it."""
    p, R = np.zeros(3), np.eye(3)
    for d, axis, angle in zip(offsets, axes, q):
        R = R @ _rotation(axis, angle)
        p = p + R @ np.array([0.0, 0.0, d])
    return p + R @ np.array([0.0, 0.0, rod])


def _height(q7):
    s = ca.SX.sym("q", 6)
    return s, iiwa_forward_kinematics(ca.vertcat(s, q7))["tip"][2] - IIWA_HIT.universal_height


def jacobian_over_seven_joints(q, q7):
    """Differentiates with respect to all seven joints, joint 7 included."""
    s = ca.SX.sym("q", 7)
    f = iiwa_forward_kinematics(s)["tip"][2] - IIWA_HIT.universal_height
    return np.array(ca.Function("J", [s], [ca.jacobian(f, s)])(np.append(q, q7)))


def jacobian_of_the_whole_tip(q, q7):
    """The Jacobian of the tip's position (3 x 6) instead of its height."""
    s = ca.SX.sym("q", 6)
    tip = iiwa_forward_kinematics(ca.vertcat(s, q7))["tip"]
    return np.array(ca.Function("J", [s], [ca.jacobian(tip, s)])(q))


def jacobian_by_coarse_differences(q, q7):
    """Forward finite differences with a step of 1e-4 instead of CasADi's exact derivative."""
    s, f = _height(q7)
    height = ca.Function("f", [s], [f])
    h = 1e-4
    return np.array([[float(height(q + h * e)) - float(height(q)) for e in np.eye(6)]]) / h


def curvature_halved(q, dq, q7):
    """q_dot^T H q_dot / 2, the Taylor-series half."""
    s, f = _height(q7)
    H = np.array(ca.Function("H", [s], [ca.hessian(f, s)[0]])(q))
    return np.array([dq @ H @ dq / 2])


def curvature_first_derivative(q, dq, q7):
    """J_f q_dot, the first time derivative, instead of the second-order term."""
    s, f = _height(q7)
    J = np.array(ca.Function("J", [s], [ca.jacobian(f, s)])(q))
    return J @ dq


def curvature_hessian_only(q, dq, q7):
    """Returns H_f itself, not q_dot^T H_f q_dot."""
    s, f = _height(q7)
    return np.array(ca.Function("H", [s], [ca.hessian(f, s)[0]])(q))


MUTANTS = {
    "check_rod_tip": [tip_ignoring_the_minus, tip_without_the_rod, tip_rotating_before_the_offset],
    "check_on_table_jacobian": [jacobian_over_seven_joints, jacobian_of_the_whole_tip, jacobian_by_coarse_differences],
    "check_on_table_curvature": [curvature_halved, curvature_first_derivative, curvature_hessian_only],
}
