"""The planar air-hockey table in pymunk: a kinematic mallet on the arm, a dynamic puck, static rims.

The arm has no dynamics here: its joints follow the ATACOM acceleration exactly,
q += q_dot h + q_ddot h^2 / 2, q_dot += q_ddot h per physics step h, and the mallet is a kinematic
body that moves from FK(q_k) to FK(q_k+1) over the step (its velocity is the chord's, so the
puck feels the mallet's motion). The links do not touch the puck (in the reference they sit
0.189 m above the table; only the mallet reaches down), so they are drawn, not simulated.

The rims are static segments whose inner faces lie on the table's edges, with openings of
half-width 0.25 for the goals; Chipmunk multiplies the elasticities and frictions of a pair, as
PyBullet does, so the puck-rim restitution is the reference's 0.9698 (ends) and 0.8468 (sides).
Table friction is applied to the puck after every step as velocity damping
(:func:`~trikaya_lite.tasks.hockey_table.table_friction`), the same code as in MuJoCo.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np
import pymunk

from ..base import Physics, State, check_substeps
from ..hockey_table import CONTACT_FAR_END, CONTACT_MALLET, CONTACT_OWN_END, CONTACT_SIDE, HockeyModel, table_friction

_PUCK, _MALLET, _OWN_END, _FAR_END, _SIDE = 1, 2, 3, 4, 5
_BITS = {_MALLET: CONTACT_MALLET, _OWN_END: CONTACT_OWN_END, _FAR_END: CONTACT_FAR_END, _SIDE: CONTACT_SIDE}
RIM_THICKNESS = 0.02  # segment radius: thick enough that a puck at 5 m/s cannot pass in one 4 ms step


class PymunkHockey(Physics):
    """pymunk adapter of the planar hockey tasks: state in, q_ddot in, state out.

    Parameters
    ----------
    model : the table, arm and puck (:class:`~trikaya_lite.tasks.hockey_table.HockeyModel`).
    dt : control period; substeps : physics steps per control period (q_ddot held).
    mallet_positions : q [M, n] -> the mallet's centres [M, 2] (the task's compiled CasADi kinematics,
        mapped over rows: :class:`~trikaya_lite.constraints.RowwiseFunction`).

    A step is two parts, so that K copies can share the first (``trikaya_lite.fast.copies.PymunkHockeyCopies``): the arm's
    path over the substeps (:func:`arm_path`, :meth:`mallet_poses`), computed on arrays, and
    :meth:`advance`, which drives the kinematic mallet along it through pymunk's substeps.
    """

    def __init__(
        self, model: HockeyModel, dt: float, substeps: int, mallet_positions: Callable[[np.ndarray], np.ndarray]
    ):
        if substeps < 1:
            raise ValueError(f"substeps must be at least 1, got {substeps}")
        self.model = model
        self.h = dt / substeps
        self.substeps = substeps
        self.mallet_positions = mallet_positions
        self.q = np.zeros(3)
        self.dq = np.zeros(3)
        self._contacts = 0
        self._puck_vel = np.zeros((substeps, 2))
        self._build_space()

    # ------------------------------------------------------------------ the world
    def _build_space(self) -> None:
        """A fresh space: no contact caches survive a reset, so episodes are reproducible."""
        m = self.model
        space = pymunk.Space()
        space.gravity = (0.0, 0.0)
        space.damping = 1.0
        space.collision_slop = 1e-4  # default 0.1 is in metres here: far too much overlap
        space.iterations = 20
        puck = pymunk.Body(m.puck_mass, m.puck_inertia)
        puck_shape = pymunk.Circle(puck, m.puck_radius)
        puck_shape.elasticity, puck_shape.friction = m.restitution_puck, m.friction_puck
        puck_shape.collision_type = _PUCK
        mallet = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        mallet_shape = pymunk.Circle(mallet, m.mallet_radius)
        mallet_shape.elasticity, mallet_shape.friction = m.restitution_mallet, m.friction_mallet
        mallet_shape.collision_type = _MALLET
        space.add(puck, puck_shape, mallet, mallet_shape)
        t = RIM_THICKNESS
        X, Y, G = m.x_end + t, m.y_side + t, m.goal_half_width + t
        rims = [((-X - t, Y), (X + t, Y), _SIDE), ((-X - t, -Y), (X + t, -Y), _SIDE)]
        for x, kind in ((X, _FAR_END), (-X, _OWN_END)):
            rims += [((x, G), (x, Y), kind), ((x, -G), (x, -Y), kind)]
        for a, b, kind in rims:
            segment = pymunk.Segment(space.static_body, a, b, t)
            segment.elasticity = m.restitution_end_rim if kind != _SIDE else m.restitution_side_rim
            segment.friction = m.friction_rim
            segment.collision_type = kind
            space.add(segment)
        for kind in _BITS:
            space.on_collision(_PUCK, kind, pre_solve=self._touch, data=_BITS[kind])
        self.space, self.puck, self.mallet = space, puck, mallet

    def _touch(self, arbiter, space, bit) -> None:
        self._contacts |= bit

    # ------------------------------------------------------------------ Physics API
    def reset(self, state: State) -> None:
        self._build_space()
        self.q = np.array(state.q, dtype=float)
        self.dq = np.array(state.dq, dtype=float)
        puck, vel = state.extra["puck"], state.extra["puck_vel"]
        self.puck.position = (float(puck[0]), float(puck[1]))
        self.puck.angle = float(puck[2])
        self.puck.velocity = (float(vel[0]), float(vel[1]))
        self.puck.angular_velocity = float(vel[2])
        pose = self.mallet_pose(self.q)
        self.mallet.position = (pose[0], pose[1])
        self.mallet.angle = pose[2]
        self.space.reindex_shapes_for_body(self.puck)
        self.space.reindex_shapes_for_body(self.mallet)

    def mallet_poses(self, q: np.ndarray) -> np.ndarray:
        """(x, y, heading) of the mallet at states q [..., n]: [..., 3]. The planar arm's mallet turns
        with link 3 (heading q1 + q2 + q3)."""
        rows = q.reshape(-1, q.shape[-1])
        poses = np.concatenate((self.mallet_positions(rows), rows.sum(axis=-1, keepdims=True)), axis=-1)
        return poses.reshape(*q.shape[:-1], poses.shape[-1])

    def mallet_pose(self, q: np.ndarray) -> tuple:
        """:meth:`mallet_poses` of one state q, as a tuple of floats."""
        return tuple(self.mallet_poses(q[None])[0].tolist())

    def drive_mallet(self, pose: tuple, pose_next: tuple, h: float) -> None:
        """Put the kinematic mallet at ``pose``, moving to ``pose_next`` over h (the chord's velocity)."""
        mallet = self.mallet
        mallet.position = (pose[0], pose[1])
        mallet.velocity = ((pose_next[0] - pose[0]) / h, (pose_next[1] - pose[1]) / h)
        mallet.angular_velocity = math.remainder(pose_next[2] - pose[2], 2.0 * math.pi) / h

    def step(self, ddq: np.ndarray) -> State:
        """One control period: q_ddot [n] held, or [S, n] one per physics substep (ATACOM at the physics rate)."""
        qs, dq = arm_motion(self.q, self.dq, np.asarray(ddq, dtype=float), self.h, self.substeps)
        return self.advance(self.mallet_poses(qs).tolist(), qs[-1], dq)

    def advance(self, poses: list, q: np.ndarray, dq: np.ndarray) -> State:
        """Drive the mallet through the substeps' S + 1 poses (:meth:`mallet_poses`); the arm ends at (q, q_dot)."""
        h, space, mallet, puck, model, puck_vel = self.h, self.space, self.mallet, self.puck, self.model, self._puck_vel
        self._contacts = 0
        for i in range(self.substeps):
            self.drive_mallet(poses[i], poses[i + 1], h)
            space.step(h)
            vx, vy = puck.velocity
            vx, vy, w = table_friction(vx, vy, puck.angular_velocity, h, model)
            puck.velocity = (vx, vy)
            puck.angular_velocity = w
            puck_vel[i] = vx, vy
        mallet.position = (poses[-1][0], poses[-1][1])
        self.q, self.dq = q, dq  # never written in place: arm_path makes new arrays
        pos, vel = puck.position, puck.velocity
        return State(
            q=q.copy(),
            dq=dq.copy(),
            extra={
                "puck": np.array((pos.x, pos.y, puck.angle)),
                "puck_vel": np.array((vel.x, vel.y, puck.angular_velocity)),
                "puck_vel_substeps": puck_vel.copy(),
                "contacts": self._contacts,
            },
        )


def arm_path(q: np.ndarray, dq: np.ndarray, ddq: np.ndarray, h: float, substeps: int):
    """The arm's exact motion under a held q_ddot: q += q_dot h + q_ddot h^2 / 2, q_dot += q_ddot h per substep.

    q, q_dot, q_ddot [..., n] (one state or K); returns (q at the S + 1 substep boundaries [..., S + 1, n],
    q_dot at the end [..., n]). Elementwise, so row k of K states is the single state's path bit for bit.
    """
    ddq_h, ddq_hh = ddq * h, (0.5 * h * h) * ddq
    path = [q]
    for _ in range(substeps):
        q = q + dq * h + ddq_hh
        dq = dq + ddq_h
        path.append(q)
    return np.stack(path, axis=-2), dq


def arm_motion(q: np.ndarray, dq: np.ndarray, ddq: np.ndarray, h: float, substeps: int):
    """The arm's path over a control period: :func:`arm_path` for q_ddot [..., n] held, or
    :func:`arm_path_per_substep` for q_ddot [..., S, n] (one axis more than q: ATACOM at the physics rate)."""
    if ddq.ndim == q.ndim + 1:
        return arm_path_per_substep(q, dq, check_substeps(ddq, substeps), h)
    return arm_path(q, dq, ddq, h, substeps)


def arm_path_per_substep(q: np.ndarray, dq: np.ndarray, ddq: np.ndarray, h: float):
    """:func:`arm_path` with one q_ddot per substep, ddq [..., S, n]: each held for its substep h (its arithmetic,
    so a constant sequence gives :func:`arm_path`'s path bit for bit)."""
    path = [q]
    for i in range(ddq.shape[-2]):
        a = ddq[..., i, :]
        q = q + dq * h + (0.5 * h * h) * a
        dq = dq + a * h
        path.append(q)
    return np.stack(path, axis=-2), dq
