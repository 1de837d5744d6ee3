"""Mutants of notebook 03: the circle's J and J_dot q_dot, the planar arm's Jacobian."""

import numpy as np

LENGTHS = np.array([0.5, 0.4, 0.4])


def circle_jacobian_transposed(q):
    """A column instead of a row: (2, 1)."""
    return np.array([[2 * q[0]], [2 * q[1]]])


def circle_jacobian_missing_two(q):
    """d(x^2)/dx = x."""
    return np.array([[q[0], q[1]]])


def circle_jacobian_flat(q):
    """Forgets that J_f is a matrix even with one constraint; also swaps x and y."""
    return np.array([[2 * q[1], 2 * q[0]]])


def circle_curvature_is_velocity(q, dq):
    """Returns J_f q_dot (f_dot) instead of J_dot q_dot."""
    return np.array([2 * q @ dq])


def circle_curvature_missing_two(q, dq):
    """q_dot^T q_dot: forgets that the Hessian of x^2 + y^2 is 2 I."""
    return np.array([dq @ dq])


def circle_curvature_sign(q, dq):
    """A sign error."""
    return np.array([-2 * dq @ dq])


def arm_jacobian_transposed(q):
    """(3, 2) instead of (2, 3)."""
    return _arm_jacobian(q).T


def arm_jacobian_absolute_angles(q):
    """Treats the joint angles as absolute link angles (no cumulative sum)."""
    J = np.zeros((2, 3))
    J[0] = -LENGTHS * np.sin(q)
    J[1] = LENGTHS * np.cos(q)
    return J


def arm_jacobian_sign(q):
    """d cos(u)/du = +sin(u)."""
    J = _arm_jacobian(q)
    J[0] *= -1
    return J


def arm_jacobian_only_own_link(q):
    """Column i only counts link i, not the links after it."""
    a = np.cumsum(q)
    return np.stack((-LENGTHS * np.sin(a), LENGTHS * np.cos(a)))


def _arm_jacobian(q):
    a = np.cumsum(q)
    x_terms, y_terms = -LENGTHS * np.sin(a), LENGTHS * np.cos(a)
    return np.stack((np.cumsum(x_terms[::-1])[::-1], np.cumsum(y_terms[::-1])[::-1]))


MUTANTS = {
    "check_circle_jacobian": [circle_jacobian_transposed, circle_jacobian_missing_two, circle_jacobian_flat],
    "check_circle_curvature": [circle_curvature_is_velocity, circle_curvature_missing_two, circle_curvature_sign],
    "check_planar_arm_jacobian": [
        arm_jacobian_transposed,
        arm_jacobian_absolute_angles,
        arm_jacobian_sign,
        arm_jacobian_only_own_link,
    ],
}
