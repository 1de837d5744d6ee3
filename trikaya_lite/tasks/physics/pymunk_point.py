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


class PymunkPointMasses:
    """K copies of :class:`PymunkPointMass` stepped as [K, 2] arrays, for the vectorised env.

    One chipmunk step of a lone body without gravity or damping (``cpSpaceStep``: the position
    callback above, then ``cpBodyUpdateVelocity``), written out in the same double-precision
    operations in the same order, for K bodies per numpy call:

        p <- (p + v dt) + F (dt^2 / 2 / m)        v <- v * 1 + (0 + F m^-1) dt,    F = m q_ddot

    Nothing collides with a free point mass, so this is the whole step, and row k equals
    ``PymunkPointMass`` bit for bit (``tests/test_vector_env.py`` steps both side by side).
    """

    def __init__(self, dt: float, num_envs: int, substeps: int = 1, mass: float = 1.0):
        self.dt, self.substeps, self.mass = dt / substeps, substeps, float(mass)
        self.inverse_mass = 1.0 / self.mass  # chipmunk's m_inv
        self.q, self.dq = np.zeros((num_envs, 2)), np.zeros((num_envs, 2))

    def reset(self, k: int, state: State) -> None:
        self.q[k], self.dq[k] = state.q, state.dq

    @property
    def state(self) -> State:
        """The K bodies' current State (q, q_dot [K, 2], copies)."""
        return State(q=self.q.copy(), dq=self.dq.copy())

    def step(self, ddq: np.ndarray) -> State:
        """Advance every body one control period with q_ddot [K, 2] held; returns their State."""
        dt, half = self.dt, 0.5 * self.dt * self.dt / self.mass
        force = self.mass * ddq
        for _ in range(self.substeps):
            self.q = self.q + self.dq * dt + force * half
            self.dq = self.dq * 1.0 + (0.0 + force * self.inverse_mass) * dt
        return self.state
