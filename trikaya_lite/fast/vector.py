"""K copies of a task's env stepping together on [K, ...] arrays (Algorithm 2.1 on arrays; docs/speed.md).

:class:`VectorManifoldEnv` is a ``gymnasium.vector.VectorEnv`` of K copies of
``ManifoldEnv(task, backend, csm)``: one CasADi call (``Function.map``) and one stack of SVDs per
control step for all copies (``Atacom.step_batch``), one call each for observation, reward,
termination and constraint values, instead of K of each. The engine is the task's
``make_vector_physics`` (the Circular Track's point masses on arrays, pymunk) or, where that gives
None, K engines side by side (:func:`~trikaya_lite.fast.copies.engine_copies`: the hockey tables,
every MuJoCo scene).
Copy k draws its start states from its own generator, as a plain env does, and computes, bit for
bit, what a plain env would: the same operations row by row. ``tests/test_vector_env.py`` steps
K plain envs beside it and compares every observation, reward and info value for equality.

Autoreset is ``DISABLED`` (gymnasium 1.x): a finished copy is restarted with
``reset(options={"reset_mask": mask})``, so training loops and evaluations decide when.
Only tasks that implement the batch hooks of :class:`~trikaya_lite.tasks.base.Task` can be
vectorised (the course's four tasks, both backends); :func:`supports_vector` tells.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space

from ..tasks.base import State, Task, atacom_substeps, check_flag, ddq_per_substep, make_controller
from .atacom_kernel import controller_class
from .violations import step_violations_rows
from .copies import engine_copies

__all__ = ["VectorManifoldEnv", "make_vector", "supports_vector", "vector_physics"]


def supports_vector(task: Task, backend: str = "pymunk") -> bool:
    """True when ``task`` has a vectorised version for ``backend``."""
    try:
        task.make_vector_physics(backend, 1)
    except NotImplementedError:
        return False
    return True


def vector_physics(task: Task, backend: str, num_envs: int):
    """The engine of ``num_envs`` copies: the task's own (``make_vector_physics``) or its engines side by side."""
    physics = task.make_vector_physics(backend, num_envs)
    if physics is None:
        physics = engine_copies([task.make_physics(backend) for _ in range(num_envs)])
    return physics


def make_vector(
    name: str,
    num_envs: int,
    backend: str = "pymunk",
    csm: bool = True,
    generators=None,
    slack: str = "canonical",
    basis: str = "svd",
    atacom_kernel: str = "compiled",
    atacom_rate: str = "control",
    step_kernel: str = "reference",
    **task_kwargs,
) -> "VectorManifoldEnv":
    """``num_envs`` copies of ``make(name, backend, csm, slack=..., **task_kwargs)`` as one :class:`VectorManifoldEnv`.

    ``task_kwargs`` go to the task as in ``make`` (``dt``, ``duration``, ``observe_memory``, gains);
    ``atacom_kernel`` and ``step_kernel`` as in :func:`trikaya_lite.fast.make` ('compiled': the Circular Track's
    :class:`~trikaya_lite.fast.circular_track_step.CompiledCircularTrackVectorEnv`, not a default).
    """
    from ..tasks import BACKENDS, TASKS, check_task_config
    from .envs import STEP_KERNELS

    if step_kernel not in STEP_KERNELS:
        raise ValueError(f"step_kernel must be one of {STEP_KERNELS}, got {step_kernel!r}")
    vector_class = VectorManifoldEnv
    if step_kernel == "compiled":
        from .circular_track_step import CompiledCircularTrackVectorEnv as vector_class

    if name not in TASKS:
        raise ValueError(f"unknown task {name!r}; choose one of {sorted(TASKS)}")
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
    check_task_config(task_kwargs)
    return vector_class(
        TASKS[name](**task_kwargs),
        num_envs,
        backend=backend,
        csm=csm,
        basis=basis,
        generators=generators,
        slack=slack,
        atacom_kernel=atacom_kernel,
        atacom_rate=atacom_rate,
    )


class VectorManifoldEnv(gym.vector.VectorEnv):
    """``num_envs`` copies of ``ManifoldEnv(task, backend, csm)`` stepping together (Algorithm 2.1 on arrays).

    ``step(actions)`` takes actions [K, n - F] (or [K, n] without CSM), clipped to [-1, 1] as a
    plain env clips them, and returns obs [K, d], rewards [K], terminations [K], truncations [K]
    and infos: ``f`` [K, F], ``g`` [K, G], ``c`` [K], ``c_dq`` [K], the task's step measures [K]
    and, for the copies whose episode ended at this step, the outcome measures, with gymnasium's
    ``_name`` masks. A finished copy keeps stepping until it is reset; its rows mean nothing. (Unlike
    :class:`~trikaya_lite.tasks.base.ManifoldEnv`, which refuses a step after its episode ended: the
    copies step together, and gymnasium's vector envs with autoreset disabled leave resetting to the
    caller's ``reset_mask``.)

    ``generators``: one ``numpy.random.Generator`` per copy for its start states (e.g. the
    ``np_random`` of K plain envs, which then see the same draws); default: seeded by ``reset``.
    """

    metadata = {"autoreset_mode": AutoresetMode.DISABLED}

    def __init__(
        self,
        task: Task,
        num_envs: int,
        backend: str = "pymunk",
        csm: bool = True,
        basis: str = "svd",
        generators=None,
        slack: str = "canonical",
        atacom_kernel: str = "compiled",
        atacom_rate: str = "control",
    ):
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
        self.task, self.num_envs, self.backend, self.csm = task, int(num_envs), backend, check_flag("csm", csm)
        self.physics = vector_physics(task, backend, self.num_envs)
        self.controller = make_controller(task, csm, basis, slack, controller_class(atacom_kernel), atacom_rate)
        self.atacom_substeps = atacom_substeps(task, atacom_rate)
        k = self.controller.action_dim
        self.single_action_space = gym.spaces.Box(-1.0, 1.0, shape=(k,), dtype=np.float32)
        self.single_observation_space = gym.spaces.Box(*task.observation_limits(csm), dtype=np.float64)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.generators = [None] * self.num_envs if generators is None else list(generators)
        if len(self.generators) != self.num_envs:
            raise ValueError(f"need one generator per copy: {len(self.generators)} for num_envs={self.num_envs}")
        K = self.num_envs
        self.state: State | None = None  # the K copies' current State (q, q_dot [K, n], extras [K, ...])
        self.mu = np.zeros((K, self.controller.G))
        self.steps = np.zeros(K, dtype=np.int64)
        self.counters = task.new_counters(K)
        self._v_max = self.controller.v_max
        self._started = False

    # ------------------------------------------------------------------ gymnasium VectorEnv API
    def reset(self, *, seed=None, options: dict | None = None):
        """Start new episodes in the copies of ``options["reset_mask"]`` (default: all).

        ``seed``: None, an int (copy k is seeded with seed + k, as gymnasium's vector envs do) or
        a list with one int or None per copy; a seeded copy draws as ``env.reset(seed=...)`` would.
        """
        mask = (
            np.ones(self.num_envs, bool)
            if not options or "reset_mask" not in options
            else np.asarray(options["reset_mask"], dtype=bool)
        )
        if mask.shape != (self.num_envs,):
            raise ValueError(f"reset_mask must have shape ({self.num_envs},), got {mask.shape}")
        seeds = self._seeds(seed)
        for k in np.flatnonzero(mask):
            if seeds[k] is not None or self.generators[k] is None:
                self.generators[k] = seeding.np_random(seeds[k])[0]
            self.physics.reset(k, self.task.initial_state(self.generators[k]))
        self.state = state = self.physics.state
        self.mu[mask] = self.controller.reset_batch(state.q, state.dq)[mask]
        self.steps[mask] = 0
        for counter in self.counters.values():
            counter[mask] = 0
        self._started = True
        return self.task.observe_batch(state, self.counters), {}

    def step(self, actions):
        if not self._started:
            raise RuntimeError("call reset() before step()")
        if actions is None:
            raise ValueError(f"actions must be an array of shape {self.action_space.shape}, got None")
        actions = self._checked_actions(actions)
        q, dq = self.state.q, self.state.dq
        if self.atacom_substeps == 1:
            ddq, self.mu = self.controller.step_batch(q, dq, actions, self.mu)
        else:  # ATACOM at the physics rate, as in ManifoldEnv.step: [K, S, n]

            def step(q, dq):
                ddq, self.mu = self.controller.step_batch(q, dq, actions, self.mu)
                return ddq

            ddq = ddq_per_substep(step, q, dq, self.atacom_substeps, self.controller.dt)
        self.state = state = self.physics.step(ddq)
        self.steps += 1
        task, counters = self.task, self.counters
        task.count_batch(counters, state)
        reward = task.reward_batch(state, actions, counters)
        terminated = task.terminated_batch(state, counters)
        truncated = ~terminated & (self.steps >= task.horizon)
        info = self._info(state)
        self._add_outcomes(info, terminated | truncated)
        return task.observe_batch(state, counters), reward, terminated, truncated, info

    def state_of(self, k: int) -> State:
        """Copy k's current state (for drawing it)."""
        s = self.state
        return State(q=s.q[k].copy(), dq=s.dq[k].copy(), extra={key: v[k].copy() for key, v in s.extra.items()})

    @property
    def q(self) -> np.ndarray:
        """The K copies' joint positions [K, n]."""
        return self.state.q

    @property
    def dq(self) -> np.ndarray:
        """The K copies' joint velocities [K, n]."""
        return self.state.dq

    def close(self, **kwargs):
        close = getattr(self.physics, "close", None)
        if close is not None:
            close()
        super().close(**kwargs)

    # ------------------------------------------------------------------ helpers
    def _seeds(self, seed) -> list:
        if seed is None:
            return [None] * self.num_envs
        if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
            return [int(seed) + k for k in range(self.num_envs)]
        seeds = list(seed)
        if len(seeds) != self.num_envs:
            raise ValueError(f"need one seed per copy: got {len(seeds)} seeds for num_envs={self.num_envs}")
        return seeds

    def _checked_actions(self, actions) -> np.ndarray:
        actions = np.asarray(actions, dtype=np.float64)
        shape = self.action_space.shape
        if actions.shape != shape:
            raise ValueError(f"actions must have shape {shape} (num_envs, action_dim), got {actions.shape}")
        bad = ~np.isfinite(actions).all(axis=1)
        if bad.any():
            k = int(np.argmax(bad))
            raise ValueError(f"actions must be finite, got {actions[k]} for copy {k}")
        return np.minimum(np.maximum(actions, -1.0), 1.0)

    def _add_outcomes(self, info: dict[str, Any], ended: np.ndarray) -> None:
        """The outcome measures of the copies whose episode ended at this step, with gymnasium's ``_name`` masks."""
        for e in np.flatnonzero(ended):
            for name, value in self.task.episode_info_of(self.counters, e).items():
                info.setdefault(name, np.zeros(self.num_envs, dtype=type(value)))[e] = value
                info.setdefault(f"_{name}", np.zeros(self.num_envs, dtype=bool))[e] = True

    def _info(self, state: State) -> dict[str, Any]:
        """What ``ManifoldEnv._info`` reports, one row per copy."""
        f, g = self.task.constraints.values_batch(state.q)
        c, c_dq = step_violations_rows(f, g, state.dq, self._v_max)
        return {"f": f, "g": g, "c": c, "c_dq": c_dq, **self.task.step_info_batch(state, self.counters)}
