"""IIWA Hit on the planar pymunk table: the 3-D arm's kinematics, the mallet projected onto the table.

The arm has no dynamics here, as in :class:`~trikaya_lite.tasks.physics.pymunk_hockey.PymunkHockey`
(whose table, puck, rims, friction and contact reporting this reuses): joints 1-6 follow the ATACOM
acceleration exactly (q += q_dot h + q_ddot h^2 / 2 per physics step h), joint 7 stays at q7_0 and
the universal joint keeps the mallet flat. The mallet is a kinematic circle at the rod tip's (x, y),
turning with the mallet's heading about the world's z.

Height. The MuJoCo scene's contact spheres (mallet 0.05, puck 0.03165) have their centres in one
plane while the mallet is on the table (f = 0). When the mallet is off that plane by |f| they touch
only while the horizontal distance is below sqrt((r_m + r_p)^2 - f^2); the planar mallet's radius is
set to that value minus r_p at every step, and the mallet stops colliding once
|f| >= sqrt((r_m + r_p)^2 - r_p^2) = 0.075 m (it passes above or below the puck). With ATACOM |f| is
typically 1e-4 (at most 4e-3 in 40 random-alpha episodes), so the radius is 0.05 to within 1e-4 m;
without it (csm=False) the mallet can leave the table and the puck no longer feels it, as in MuJoCo.
The puck never leaves the table here (``puck_z`` = 0).
"""

from __future__ import annotations

import math

import pymunk

from ..base import State
from ..hockey_table import HockeyModel
from .pymunk_hockey import PymunkHockey

_ALL = pymunk.ShapeFilter()
_NONE = pymunk.ShapeFilter(categories=0, mask=0)


class PymunkIiwa(PymunkHockey):
    """pymunk adapter of IIWA Hit: state in (q = q1..q6), q_ddot in, state out.

    ``arm`` is the task's compiled kinematics; ``arm.mallet_poses(q)`` gives (x, y, heading, f) of K states.
    """

    def __init__(self, model: HockeyModel, dt: float, substeps: int, arm):
        self.arm = arm
        super().__init__(model, dt, substeps, arm.ee_positions)
        self._mallet_shape = next(iter(self.mallet.shapes))
        self._reach = model.mallet_radius + model.puck_radius

    def _build_space(self) -> None:
        super()._build_space()
        self._mallet_shape = next(iter(self.mallet.shapes))
        self._radius = self.model.mallet_radius
        self._active = True

    def mallet_poses(self, q):
        """(x, y, heading, f) at states q [..., 6]: [..., 4], the mallet's centre and heading on the table
        and its height error."""
        rows = q.reshape(-1, q.shape[-1])
        return self.arm.mallet_poses(rows).reshape(*q.shape[:-1], 4)

    def drive_mallet(self, pose: tuple, pose_next: tuple, h: float) -> None:
        """Move the kinematic mallet (chord velocity) and size its contact circle by its height (module doc)."""
        super().drive_mallet(pose, pose_next, h)
        r_p = self.model.puck_radius
        horizontal = self._reach**2 - pose[3] ** 2
        radius = math.sqrt(horizontal) - r_p if horizontal > r_p**2 else 0.0
        if radius <= 0.0:
            if self._active:
                self._mallet_shape.filter = _NONE
                self._active = False
        else:
            if not self._active:
                self._mallet_shape.filter = _ALL
                self._active = True
            if abs(radius - self._radius) > 1e-7:
                self._mallet_shape.unsafe_set_radius(radius)
                self._radius = radius

    def step(self, ddq) -> State:
        state = super().step(ddq)
        state.extra["puck_z"] = 0.0
        return state
