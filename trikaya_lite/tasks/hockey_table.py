"""The air-hockey table, mallet and puck that every engine and every hockey task share (thesis Section 5.4).

What the engine adapters (``physics/pymunk_hockey.py``, ``physics/mujoco_hockey.py`` and the IIWA
ones) need to know of the table, and nothing of a task: the dimensions and contact coefficients
(:class:`HockeyModel`), the contact events they report (``CONTACT_*``, bits of
``State.extra["contacts"]``) and the table friction applied after each physics step
(:func:`table_friction`). The tasks (``planar_hockey.py``, ``iiwa_hit.py``) import it too, so
the engines never import a task.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = [
    "HockeyModel",
    "HOCKEY",
    "apply_table_friction",
    "table_friction",
    "GRAVITY",
    "CONTACT_MALLET",
    "CONTACT_OWN_END",
    "CONTACT_FAR_END",
    "CONTACT_SIDE",
]

# Contact events a physics adapter reports per control step, as bits of ``State.extra["contacts"]``.
CONTACT_MALLET = 1  # the puck touched the mallet
CONTACT_OWN_END = 2  # ... the end rim beside our goal (x = -0.98)
CONTACT_FAR_END = 4  # ... the end rim beside the opponent's goal (x = +0.98)
CONTACT_SIDE = 8  # ... a long side rim (y = +-0.51)

GRAVITY = 9.81


@dataclass(frozen=True)
class HockeyModel:
    """The arm, table and puck of the planar tasks (reference facts §1b/1c; MushroomRL URDFs).

    Restitution and friction of a pair are the products of the two bodies' coefficients (how both
    PyBullet and Chipmunk combine them): puck-end rim 0.9698, puck-side rim 0.8468, puck-mallet 1.0.
    Table friction acts on the puck as velocity damping: a Coulomb deceleration mu_table * g of the
    linear velocity and mu_spin * m g / I of the spin (Bullet's spinning friction is a torque
    mu_spin * normal force).
    """

    base: tuple[float, float] = (-1.51, 0.0)
    link_lengths: tuple[float, float, float] = (0.5, 0.4, 0.4)
    link_masses: tuple[float, float, float] = (3.0, 2.4, 2.4)
    joint_limits: tuple[float, float, float] = (2.9671, 2.0944, 2.0944)
    velocity_limit: float = 2.3562
    mallet_radius: float = 0.05
    table_length: float = 1.96
    table_width: float = 1.02
    goal_half_width: float = 0.25
    puck_radius: float = 0.03165
    puck_mass: float = 0.01
    restitution_puck: float = 1.0
    restitution_end_rim: float = 0.9698
    restitution_side_rim: float = 0.8468
    restitution_mallet: float = 1.0
    friction_puck: float = 1.0
    friction_rim: float = 0.1293
    friction_mallet: float = 1.0
    friction_table: float = 0.000296
    spinning_friction: float = 0.0021

    @property
    def x_end(self) -> float:
        """Half the table length: the end rims' inner faces are at x = +-0.98."""
        return 0.5 * self.table_length

    @property
    def y_side(self) -> float:
        """Half the table width: the side rims' inner faces are at y = +-0.51."""
        return 0.5 * self.table_width

    @property
    def puck_inertia(self) -> float:
        """Moment of inertia of the puck (a disc) about its axis, m r^2 / 2."""
        return 0.5 * self.puck_mass * self.puck_radius**2

    @property
    def linear_deceleration(self) -> float:
        """Table friction on the puck's velocity, mu_table * g (m/s^2)."""
        return self.friction_table * GRAVITY

    @property
    def spin_deceleration(self) -> float:
        """Spinning friction on the puck's yaw rate, mu_spin * m g / I (rad/s^2)."""
        return self.spinning_friction * self.puck_mass * GRAVITY / self.puck_inertia

    @property
    def puck_reach(self) -> float:
        """Centre distance of the puck and the mallet when they touch, r_puck + r_mallet."""
        return self.puck_radius + self.mallet_radius


HOCKEY = HockeyModel()


def table_friction(vx: float, vy: float, omega: float, h: float, model: HockeyModel = HOCKEY):
    """Table friction over one physics step h, the same in both engines (reference facts §1b).

    The linear speed drops by mu_table g h and the spin by mu_spin m g h / I, never past zero.
    Returns the new (vx, vy, omega) as floats.
    """
    speed = float(np.hypot(vx, vy))
    if speed > 0.0:
        scale = max(speed - model.linear_deceleration * h, 0.0) / speed
        vx, vy = vx * scale, vy * scale
    drop = model.spin_deceleration * h
    omega = 0.0 if abs(omega) <= drop else omega - math.copysign(drop, omega)
    return float(vx), float(vy), float(omega)


def apply_table_friction(v: np.ndarray, omega: float, h: float, model: HockeyModel = HOCKEY):
    """:func:`table_friction` of a velocity array v = (vx, vy): returns (v, omega) as new values."""
    vx, vy, omega = table_friction(float(v[0]), float(v[1]), omega, h, model)
    return np.array((vx, vy)), omega
