"""K engine adapters of one task side by side, their states stacked, for the vectorised env (:mod:`.vector`).

A contact-rich engine (the hockey table in pymunk, any MuJoCo scene) cannot be written out on arrays
as the free point mass is (:class:`~trikaya_lite.tasks.physics.pymunk_point.PymunkPointMasses`): each
copy keeps its own space (``pymunk.Space``, ``MjData``), stepped by the very adapter a plain env uses,
so copy k moves, bit for bit, as a plain env's engine. What the vectorised env gains is everything
around the engine: ATACOM (``Atacom.step_batch``), observation, reward, termination and the constraint
values run once for all K copies on arrays.
"""

from __future__ import annotations

import numpy as np

from ..tasks.base import Physics, State

__all__ = ["EngineCopies", "PymunkHockeyCopies", "engine_copies", "stack_states"]


def stack_states(states: list[State]) -> State:
    """One State of K copies from K States: q, q_dot [K, n] and every extra all copies report, [K, ...]."""
    common = set(states[0].extra).intersection(*(s.extra for s in states[1:]))
    return State(
        q=np.stack([s.q for s in states]),
        dq=np.stack([s.dq for s in states]),
        extra={key: np.stack([np.asarray(s.extra[key]) for s in states]) for key in sorted(common)},
    )


class EngineCopies:
    """K :class:`~trikaya_lite.tasks.base.Physics` adapters stepped one after another: ``step(q_ddot [K, n]) -> State``.

    The engine's reports become arrays: ``extra["contacts"]`` [K] ints, ``extra["puck"]`` [K, 3], and so on
    (an extra that not every copy reports, e.g. the sub-step velocities before a copy's first step, is left out).
    """

    def __init__(self, engines: list[Physics]):
        if not engines:
            raise ValueError("EngineCopies needs at least one engine, got none")
        self.engines = list(engines)
        self._states: list[State | None] = [None] * len(self.engines)

    def reset(self, k: int, state: State) -> None:
        self.engines[k].reset(state)
        self._states[k] = state

    @property
    def state(self) -> State:
        """The K copies' current State (each copy's last reset or step)."""
        if any(s is None for s in self._states):
            raise RuntimeError("reset every copy before reading the state")
        return stack_states(self._states)

    def step(self, ddq: np.ndarray) -> State:
        self._states = [engine.step(row) for engine, row in zip(self.engines, ddq)]
        return stack_states(self._states)

    def close(self) -> None:
        for engine in self.engines:
            engine.close()


class PymunkHockeyCopies(EngineCopies):
    """K :class:`~trikaya_lite.tasks.physics.pymunk_hockey.PymunkHockey` engines whose arm paths and mallet poses
    are computed together, on arrays.

    :func:`~trikaya_lite.tasks.physics.pymunk_hockey.arm_path` of the K arms in one pass, the mallet poses of
    all K (S + 1) states in one CasADi map; then each copy's pymunk space is advanced as the plain engine's is. Copy k moves, bit
    for bit, as a plain engine (tests/test_vector_env.py).
    """

    def __init__(self, engines: list[Physics]):
        from ..tasks.physics.pymunk_hockey import arm_motion

        super().__init__(engines)
        self._arm_motion = arm_motion

    def step(self, ddq: np.ndarray) -> State:
        engines = self.engines
        first = engines[0]
        q, dq = np.stack([e.q for e in engines]), np.stack([e.dq for e in engines])
        qs, dq = self._arm_motion(q, dq, np.asarray(ddq, dtype=float), first.h, first.substeps)
        poses = first.mallet_poses(qs).tolist()
        self._states = [engine.advance(poses[k], qs[k, -1], dq[k]) for k, engine in enumerate(engines)]
        return stack_states(self._states)


def engine_copies(engines: list[Physics]) -> EngineCopies:
    """K engines side by side: :class:`PymunkHockeyCopies` for the pymunk hockey tables, else :class:`EngineCopies`."""
    from ..tasks.physics.pymunk_hockey import PymunkHockey  # pymunk only where a hockey table is asked for

    if engines and all(isinstance(engine, PymunkHockey) for engine in engines):
        return PymunkHockeyCopies(engines)
    return EngineCopies(engines)
