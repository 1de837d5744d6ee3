"""A point mass in a pymunk space, driven by the ATACOM acceleration as a force (F = m q_ddot)."""
from __future__ import annotations

import numpy as np
import pymunk

from ..base import Physics, State


class PymunkPointMass(Physics):
    """A 2-D point mass without gravity or damping, pushed by the force m q_ddot.

    Chipmunk moves positions *before* it applies forces (p += v dt, then v += a dt), an
    explicit Euler step. The position callback below makes it exact for the constant force of
    a control step, p += v dt + a dt^2 / 2, the double integrator of the ATACOM reference; the
    MuJoCo model integrates the same motion exactly with RK4, so both engines agree to rounding.
    """

    def __init__(self, dt: float, substeps: int = 1, mass: float = 1.0):
        self.dt, self.substeps, self.mass = dt / substeps, substeps, mass
        self.space = pymunk.Space()
        self.space.gravity = (0.0, 0.0)
        self.space.damping = 1.0
        self.body = pymunk.Body(mass, pymunk.moment_for_circle(mass, 0.0, 0.02))
        self.body.position_func = _exact_position_update
        self.space.add(self.body, pymunk.Circle(self.body, 0.02))

    def reset(self, state: State) -> None:
        self.body.position = tuple(state.q)
        self.body.velocity = tuple(state.dq)
        self.body.force = (0.0, 0.0)
        self.space.reindex_shapes_for_body(self.body)

    def step(self, ddq: np.ndarray) -> State:
        force = (self.mass * float(ddq[0]), self.mass * float(ddq[1]))
        for _ in range(self.substeps):
            self.body.force = force  # pymunk clears forces after every step
            self.space.step(self.dt)
        p, v = self.body.position, self.body.velocity
        return State(q=np.array((p.x, p.y)), dq=np.array((v.x, v.y)))


def _exact_position_update(body: pymunk.Body, dt: float) -> None:
    """p += v dt + (F / m) dt^2 / 2: exact for the force held over the step (called before v += a dt)."""
    half = 0.5 * dt * dt / body.mass
    p, v, f = body.position, body.velocity, body.force
    body.position = (p.x + v.x * dt + f.x * half, p.y + v.y * dt + f.y * half)
