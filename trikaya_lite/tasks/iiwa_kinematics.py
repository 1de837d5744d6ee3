"""KUKA iiwa14 kinematics as CasADi expressions, written once (thesis Section 5.6, Table 5.11).

The chain follows the published kinematic facts (atacom reference facts §1d and §5): joint
offsets 0.1575, 0.2025, 0.2045, 0.2155, 0.1845, 0.2155, 0.081 along the arm, the flange 0.045
beyond joint 7 and a striker rod whose tip lies 0.585 along joint 7's axis. At q = 0 the arm
stands straight up and every body frame is aligned with the base frame; the joint axes alternate
z, y, z, -y, z, y, z (the sign pattern of the KUKA URDF, so that joints 2 and 4 bend the arm the
same way for the usual elbow-up pose). ``assets/iiwa14.xml`` is the same chain for MuJoCo; a test
checks both agree to 1e-6 m.

Frames (positions in the robot base frame): ``joint1`` ... ``joint7`` (the joint origins),
``elbow`` (= joint 4, link_4 in the reference), ``wrist`` (= joint 7, link_7), ``flange``, ``tip``
(the striker rod tip, which the on-table constraint keeps at the mallet height).

The striker (IIWA Hit): a universal joint at the rod tip, two hinges about link 7's x axis and then
the new y axis, carries the mallet. :func:`striker_angles` gives the two angles that keep the mallet
flat (its axis along the world's -z) whenever the rod points downwards, and :func:`striker_rotation`
the mallet's orientation; the rod tip itself does not depend on q7 (joint 7 turns the rod about its
own axis).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

__all__ = [
    "IIWA14",
    "iiwa_forward_kinematics",
    "inverse_kinematics",
    "rotation_error",
    "striker_angles",
    "striker_rotation",
]


@dataclass(frozen=True)
class IIWA14:
    """Published facts about the iiwa14 (reference facts §1d table and §5)."""

    offsets: tuple = (0.1575, 0.2025, 0.2045, 0.2155, 0.1845, 0.2155, 0.081)
    axes: tuple = ("z", "y", "z", "-y", "z", "y", "z")
    flange: float = 0.045
    rod: float = 0.585  # striker rod tip, along joint 7's axis from joint 7
    q_max: tuple = tuple(np.deg2rad([170, 120, 170, 120, 170, 120, 175]))
    v_max: tuple = tuple(np.deg2rad([85, 85, 100, 75, 130, 135, 135]))
    torque_max: tuple = (320, 320, 176, 176, 110, 40, 40)
    masses: tuple = (4.0, 4.0, 3.0, 2.7, 1.7, 1.8, 0.3)  # approximate link masses (kg)


def _rotation(axis: str, angle) -> ca.SX:
    c, s = ca.cos(angle), ca.sin(angle)
    sign = -1.0 if axis.startswith("-") else 1.0
    s = sign * s
    if axis.endswith("z"):
        return ca.vertcat(ca.horzcat(c, -s, 0), ca.horzcat(s, c, 0), ca.horzcat(0, 0, 1))
    if axis.endswith("y"):
        return ca.vertcat(ca.horzcat(c, 0, s), ca.horzcat(0, 1, 0), ca.horzcat(-s, 0, c))
    if axis.endswith("x"):
        return ca.vertcat(ca.horzcat(1, 0, 0), ca.horzcat(0, c, -s), ca.horzcat(0, s, c))
    raise ValueError(f"unsupported joint axis {axis!r}")


def iiwa_forward_kinematics(q: ca.SX, robot: IIWA14 = IIWA14()) -> dict[str, ca.SX]:
    """Positions (3-vectors) of the named frames and the rotation ``R7`` of link 7, in the base frame.

    Each body: p_i = p_{i-1} + R_{i-1} [0, 0, d_i], R_i = R_{i-1} Rot(axis_i, q_i) — the body-chain
    semantics of the MJCF model, so the two agree exactly.
    """
    if q.numel() != 7:
        raise ValueError(f"the iiwa14 has 7 joints, got q of size {q.numel()}")
    p, R = ca.SX.zeros(3), ca.SX.eye(3)
    frames: dict[str, ca.SX] = {}
    for i, (d, axis) in enumerate(zip(robot.offsets, robot.axes)):
        p = p + R @ ca.vertcat(0, 0, d)
        R = R @ _rotation(axis, q[i])
        frames[f"joint{i + 1}"] = p
    frames["elbow"], frames["wrist"] = frames["joint4"], frames["joint7"]
    frames["flange"] = p + R @ ca.vertcat(0, 0, robot.flange)
    frames["tip"] = p + R @ ca.vertcat(0, 0, robot.rod)
    frames["R7"] = R
    return frames


def striker_angles(R7: ca.SX) -> ca.SX:
    """Universal-joint angles (u1 about link 7's x, then u2 about the new y) that keep the mallet flat.

    The mallet is flat when its axis (its frame's z, which at u = 0 is the rod's) points along the
    world's -z: Rx(u1) Ry(u2) e_z = d with d = R7^T (0, 0, -1), i.e. u2 = asin(d_x) and
    u1 = atan2(-d_y, d_z). Smooth while the rod points downwards (d_z > 0); this is the job of the
    reference's ``_compute_universal_joint``, written for two hinges instead of one.
    """
    d = R7.T @ ca.vertcat(0, 0, -1)
    return ca.vertcat(ca.atan2(-d[1], d[2]), ca.asin(d[0]))


def striker_rotation(R7: ca.SX, u: ca.SX) -> ca.SX:
    """Orientation of the mallet, R7 Rx(u1) Ry(u2), in the base frame."""
    return R7 @ _rotation("x", u[0]) @ _rotation("y", u[1])


def rotation_error(R: ca.SX, R_target) -> ca.SX:
    """Orientation error 0.5 sum_i R[:, i] x R_target[:, i] (zero when R = R_target)."""
    R_target = ca.DM(R_target)
    return 0.5 * sum(ca.cross(R[:, i], R_target[:, i]) for i in range(3))


def inverse_kinematics(
    position,
    rotation=None,
    q_start=None,
    robot: IIWA14 = IIWA14(),
    damping: float = 1e-3,
    tolerance: float = 1e-9,
    max_iterations: int = 500,
) -> np.ndarray:
    """Joint angles putting the rod tip at ``position`` with link 7 at ``rotation`` (damped least squares).

    Damped least squares (Levenberg-Marquardt style): dq = J^T (J J^T + lambda^2 I)^-1 e on the
    6-D pose error e = [p_target - p_tip; rotation_error], clipped to the joint limits after every
    step. Raises ValueError when the pose is not reached to 1e-6 (unreachable or a bad start).
    The default rotation points the rod straight down, as the reference's CLIK target diag(-1, 1, -1).
    """
    rotation = np.diag([-1.0, 1.0, -1.0]) if rotation is None else rotation
    target = np.asarray(position, dtype=float)
    if target.shape != (3,) or not np.isfinite(target).all():
        raise ValueError(f"position must be a finite 3-vector, got {position!r}")
    q = ca.SX.sym("q", 7)
    frames = iiwa_forward_kinematics(q, robot)
    error = ca.vertcat(ca.DM(target) - frames["tip"], rotation_error(frames["R7"], rotation))
    fn = ca.Function("ik", [q], [error, ca.jacobian(error, q)])
    q_max = np.asarray(robot.q_max)
    x = np.array([0.0, 0.6, 0.0, -1.6, 0.0, 0.9, 0.0]) if q_start is None else np.asarray(q_start, float).copy()
    for _ in range(max_iterations):
        e, J = (np.asarray(v, dtype=float) for v in fn(x))
        e = e.ravel()
        if e @ e < tolerance**2:
            return x
        J = -J  # d(error)/dq = -d(pose)/dq
        x = np.clip(x + J.T @ np.linalg.solve(J @ J.T + damping**2 * np.eye(6), e), -q_max, q_max)
    residual = float(np.linalg.norm(np.asarray(fn(x)[0]).ravel()))
    if residual > 1e-6:
        raise ValueError(f"inverse kinematics did not reach {target.tolist()} (residual {residual:.2e})")
    return x
