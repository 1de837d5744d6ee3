"""A task is defined once; an engine only moves bodies.

:class:`Task` holds everything a task *means*: its configuration q, its CasADi constraint set,
its ATACOM gains, observation, reward, termination, outcome measures, reset distribution and
reference policies. :class:`Physics` (pymunk or MuJoCo) only receives an acceleration q_ddot each
control step and reports the state back. :class:`ManifoldEnv` is the one place where they meet:

    step(alpha) -> Atacom.acceleration(q, q_dot, alpha) -> Physics.step(q_ddot) -> Task.observe/reward/done
"""

from __future__ import annotations

import functools
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any, Callable

import gymnasium as gym
import numpy as np
from gymnasium.error import ResetNeeded

from ..atacom import Atacom
from ..constraints import ConstraintSet
from ..metrics import step_violations

__all__ = [
    "State",
    "AtacomGains",
    "Task",
    "Physics",
    "ManifoldEnv",
    "make_controller",
    "check_flag",
    "EpisodeOver",
    "ATACOM_RATES",
    "atacom_substeps",
    "held_motion",
    "ddq_per_substep",
    "check_substeps",
]


def check_flag(name: str, value) -> bool:
    """``value`` if it is a real boolean; anything else (``"no"``, 0, None) is a ValueError naming it.

    ``bool("no")`` is True: a truthiness test would silently turn a misspelt False into True.
    """
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name} must be True or False, got {value!r}")
    return bool(value)


class EpisodeOver(ResetNeeded, RuntimeError):
    """``step`` called before ``reset`` or after the episode ended (gymnasium's ``ResetNeeded``).

    gymnasium's ``OrderEnforcing`` wrapper raises ``ResetNeeded`` for a step before the first
    reset; its ``Env.step`` documents further steps after ``terminated`` or ``truncated`` as
    undefined. Here both are this error (a RuntimeError too).
    """


@dataclass
class State:
    """The state a physics engine reports: joint positions/velocities plus task extras (a puck)."""

    q: np.ndarray
    dq: np.ndarray
    extra: dict[str, np.ndarray] = field(default_factory=dict)


@dataclass(frozen=True)
class AtacomGains:
    """ATACOM gains and limits of one task (reference facts §2; thesis Eqs. 3.26-3.32)."""

    K_f: Any
    K_g: Any
    K_c: Any
    K_q: Any
    acc_max: Any
    vel_max: Any


ATACOM_RATES = ("control", "physics")


def check_substeps(ddq: np.ndarray, substeps: int) -> np.ndarray:
    """``ddq`` [..., S, n], one q_ddot per physics substep, refused unless S is the engine's ``substeps``."""
    if ddq.shape[-2] != substeps:
        raise ValueError(
            f"one q_ddot per physics substep needs {substeps} rows, got shape {ddq.shape} "
            "(a single q_ddot [n] is held over the whole control period)"
        )
    return ddq


def held_motion(q: np.ndarray, dq: np.ndarray, ddq: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """(q, q_dot) after h with q_ddot held: q + q_dot h + q_ddot h^2 / 2, q_dot + q_ddot h.

    The reference motion every hockey engine drives its arm along within a control period (pymunk's kinematic
    arm exactly, MuJoCo's PD-tracked arm up to its tracking error), in the same arithmetic as the engines."""
    return q + dq * h + (0.5 * h * h) * ddq, dq + ddq * h


def ddq_per_substep(atacom_step: Callable, q: np.ndarray, dq: np.ndarray, substeps: int, h: float) -> np.ndarray:
    """ATACOM at the physics rate: Algorithm 2.1, lines 6-10, once per physics substep with alpha held for the
    control period; ``atacom_step(q, q_dot) -> q_ddot`` is called at each substep's state along the arm's reference
    motion (:func:`held_motion`); returns [..., S, n]."""
    rows = []
    for _ in range(substeps):
        ddq = atacom_step(q, dq)
        rows.append(ddq)
        q, dq = held_motion(q, dq, ddq, h)
    return np.stack(rows, axis=-2)


class Physics(ABC):
    """One engine adapter: state in, q_ddot in, state out. Knows nothing about rewards."""

    @abstractmethod
    def reset(self, state: State) -> None: ...

    @abstractmethod
    def step(self, ddq: np.ndarray) -> State:
        """Advance one control period with the joint acceleration held at ``ddq`` [n].

        The hockey engines also take ``ddq`` [S, n], one q_ddot per physics substep (``atacom_rate="physics"``).
        """

    def render(self, width: int, height: int) -> np.ndarray | None:
        """An RGB frame from the engine's own renderer, or None when it has none."""
        return None

    def close(self) -> None:
        pass


class Task(ABC):
    """Everything a task means, independent of the engine that moves its bodies."""

    name: str
    dt: float  # control period (s)
    horizon: int  # control steps per episode
    gamma: float  # discount factor per control step
    constraints: ConstraintSet
    gains: AtacomGains
    observation_low: np.ndarray  # bounds of the states near the manifold, for min-max normalisation
    observation_high: np.ndarray  # (Algorithm 4.1, line 4); see normalisation_bounds

    @property
    def n(self) -> int:
        return self.constraints.n

    def observation_limits(self, csm: bool) -> tuple[np.ndarray, np.ndarray]:
        """Bounds of the gymnasium observation space: every observation the env can produce."""
        low = np.asarray(self.observation_low, float)
        return np.full(low.shape, -np.inf), np.full(low.shape, np.inf)

    def normalisation_bounds(self, csm: bool) -> tuple[np.ndarray, np.ndarray]:
        """The (low, high) the agent min-max maps to [-1, 1] (Algorithm 4.1, line 4) for this CSM setting.

        Default: ``observation_low/high`` for both. A task whose states leave those bounds far behind
        when ATACOM is off (the Circular Track: nothing holds the point on the track) gives wider
        ones for ``csm=False``, so that the agent's inputs keep the same scale in both settings.
        """
        return np.asarray(self.observation_low, float), np.asarray(self.observation_high, float)

    @abstractmethod
    def initial_state(self, rng: np.random.Generator) -> State: ...

    @abstractmethod
    def observe(self, state: State) -> np.ndarray: ...

    @abstractmethod
    def reward(self, state: State, action: np.ndarray) -> float: ...

    def terminated(self, state: State) -> bool:
        return False

    def step_info(self, state: State) -> dict[str, Any]:
        """Task-specific measures recorded at every step (beside the constraint values)."""
        return {}

    def episode_info(self) -> dict[str, Any]:
        """Outcome measures reported in ``info`` when an episode ends."""
        return {}

    def on_reset(self, state: State) -> None:
        """Clear per-episode bookkeeping (e.g. time near the goal, whether the puck was hit)."""

    def after_step(self, state: State) -> None:
        """Update per-episode bookkeeping after each control step."""

    def tangent_reference(self) -> np.ndarray | None:
        """T_0, the fixed reference that orients ATACOM's tangent basis (``Atacom.reference_basis``).

        None keeps the controller's default, the first n - F joint axes. A task whose equality
        constraint lies in the span of those axes at its start (IIWA Hit) must give its own: the
        orientation is then undefined there, and alpha means something else at every reset.
        Shape (n + G, n - F).
        """
        return None

    def make_physics(self, backend: str) -> Physics:
        """The engine adapter that moves this task's bodies: :meth:`pymunk_physics` or :meth:`mujoco_physics`."""
        if backend == "pymunk":
            return self.pymunk_physics()
        if backend == "mujoco":
            return self.mujoco_physics()
        raise ValueError(f"backend must be 'pymunk' or 'mujoco', got {backend!r}")

    @abstractmethod
    def pymunk_physics(self) -> Physics:
        """The planar (pymunk) engine adapter; imported lazily, so a task loads without its engine."""

    @abstractmethod
    def mujoco_physics(self) -> Physics:
        """The MuJoCo engine adapter; imported lazily."""

    # ------------------------------------------------------------------ K copies at once (fast/vector.py)
    # A task that implements these runs in :class:`~trikaya_lite.fast.vector.VectorManifoldEnv`. Each
    # takes a State of K copies (q, q_dot [K, n], every extra [K, ...]) and the per-episode ``counters``
    # ([K] arrays), and must compute, row by row, exactly what the single-state methods compute: the
    # same operations in the same order (elementwise numpy, stacked matmul for a dot product, CasADi's
    # ``map`` for a compiled function). The simplest way to be sure is to write those with these.
    def make_vector_physics(self, backend: str, num_envs: int):
        """An engine for ``num_envs`` copies: ``reset(k, state)``, ``step(q_ddot [K, n]) -> State`` of K copies,
        ``state`` (the K copies' current State); or None, and the vectorised env steps ``num_envs`` engines of
        :meth:`make_physics` side by side."""
        raise NotImplementedError(f"the {self.name} task has no vectorised version (backend {backend!r})")

    def observe_batch(self, state: State, counters: dict[str, np.ndarray]) -> np.ndarray:
        raise NotImplementedError(f"the {self.name} task has no vectorised version")

    def reward_batch(self, state: State, action: np.ndarray, counters: dict[str, np.ndarray]) -> np.ndarray:
        raise NotImplementedError(f"the {self.name} task has no vectorised version")

    def terminated_batch(self, state: State, counters: dict[str, np.ndarray]) -> np.ndarray:
        return np.zeros(state.q.shape[:-1], dtype=bool)

    def step_info_batch(self, state: State, counters: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """:meth:`step_info` for K states: one array of K values per measure."""
        return {}

    def new_counters(self, shape=()) -> dict[str, np.ndarray]:
        """Per-episode bookkeeping for copies of ``shape`` (() for one env): arrays, zeroed at reset."""
        return {}

    def count_batch(self, counters: dict[str, np.ndarray], state: State) -> None:
        """Update ``counters`` after a control step of K copies (:meth:`after_step` for arrays)."""

    def episode_info_of(self, counters: dict[str, np.ndarray], k=()) -> dict[str, Any]:
        """The outcome measures of copy ``k`` from its counters (:meth:`episode_info` for arrays)."""
        return {}

    def draw(self, ax, state: State) -> None:
        """Draw the task in a matplotlib axes (used by ``render`` and the course's animations)."""
        raise NotImplementedError

    def reference_policies(self, env: "ManifoldEnv") -> dict[str, Callable[[np.ndarray], np.ndarray]]:
        """Baseline policies obs -> action for this env: at least 'zero' and 'random'."""
        rng = np.random.default_rng(0)
        shape = env.action_space.shape
        return {"zero": lambda obs: np.zeros(shape), "random": lambda obs: rng.uniform(-1.0, 1.0, size=shape)}


def atacom_substeps(task: Task, atacom_rate: str) -> int:
    """How many times ATACOM runs per control period: 1 at ``"control"`` (Algorithm 2.1 once per Delta T, the
    thesis), the task's physics substeps at ``"physics"`` (as the reference code R runs its ATACOM step in every
    1/240 s sub-step; a deviation from the thesis, measured in docs/learning_hockey.md, section 8)."""
    if atacom_rate not in ATACOM_RATES:
        raise ValueError(f"atacom_rate must be one of {ATACOM_RATES}, got {atacom_rate!r}")
    if atacom_rate == "control":
        return 1
    substeps = getattr(task, "substeps", None)
    if substeps is None:
        raise ValueError(f"atacom_rate='physics' needs a task with physics substeps; {task.name} has none")
    return int(substeps)


def make_controller(
    task: Task,
    csm: bool = True,
    basis: str = "svd",
    slack: str = "canonical",
    controller_class: type[Atacom] = Atacom,
    atacom_rate: str = "control",
) -> Atacom:
    """The task's ATACOM controller (Algorithm 2.1) with its gains; ``csm=False``: the raw acceleration.

    ``slack``: "canonical" (mu >= 0) or "signed" (Algorithm 2.1 line 10 as printed), see
    :func:`~trikaya_lite.atacom.integrate_slack`. ``controller_class``: :class:`~trikaya_lite.atacom.Atacom`
    or a subclass with the same arithmetic (``trikaya_lite.fast.atacom_kernel.CompiledAtacom``).
    ``atacom_rate="physics"``: the controller's period is the physics step Delta T / S and K_c is S times the
    task's, so the one-step correction K_c Delta T of each ATACOM step stays the task's (:func:`atacom_substeps`).
    """
    g = task.gains
    substeps = atacom_substeps(task, atacom_rate)
    return controller_class(
        task.constraints,
        dt=task.dt / substeps if substeps > 1 else task.dt,
        acc_max=g.acc_max,
        vel_max=g.vel_max,
        K_c=np.asarray(g.K_c, dtype=float) * substeps if substeps > 1 else g.K_c,
        K_q=g.K_q,
        K_f=g.K_f,
        K_g=g.K_g,
        basis=basis,
        csm=csm,
        reference_basis=task.tangent_reference(),
        slack=slack,
    )


class ManifoldEnv(gym.Env):
    """A :class:`Task` moved by a :class:`Physics` engine, acting through ATACOM (Algorithm 2.1).

    With ``csm=True`` the action is the tangent coordinate alpha in [-1, 1]^(n-F); with
    ``csm=False`` it is the ambient acceleration in [-1, 1]^n scaled by a_max (Section 5.7).
    Actions outside [-1, 1] are clipped; NaN, inf, None or a wrong shape raise ``ValueError``. After
    an episode ended (``terminated`` or ``truncated``), ``step`` raises :class:`EpisodeOver`
    until ``reset()``, as it does before the first reset.

    ``atacom_rate="physics"`` re-projects the held alpha at every physics substep (:func:`atacom_substeps`;
    hockey tasks; a deviation from the thesis). ``violations`` computes the per-step ``c``, ``c_dq``.

    ``info`` at every step holds ``f`` and ``g`` (the constraint values), ``c`` = max(|f|, g)
    and ``c_dq`` = max(|q_dot| - v_max), the per-step violations the metrics use, and the task's
    own measures; at the end of an episode also its outcome measures.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 50}

    def __init__(
        self,
        task: Task,
        backend: str = "pymunk",
        csm: bool = True,
        render_mode: str | None = None,
        basis: str = "svd",
        render_size: tuple[int, int] = (480, 480),
        slack: str = "canonical",
        controller_class: type[Atacom] = Atacom,
        atacom_rate: str = "control",
        violations: Callable = step_violations,
    ):
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.task = task
        self.backend = backend
        self.render_mode = render_mode
        self.render_size = render_size
        self.csm = check_flag("csm", csm)
        self.controller = make_controller(task, csm, basis, slack, controller_class, atacom_rate)
        self.atacom_rate, self.atacom_substeps = atacom_rate, atacom_substeps(task, atacom_rate)
        self.physics = task.make_physics(backend)
        k = self.controller.action_dim
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(k,), dtype=np.float32)
        self.observation_space = gym.spaces.Box(*task.observation_limits(csm), dtype=np.float64)
        self.observation_low, self.observation_high = task.normalisation_bounds(self.csm)  # for the agent
        self.metadata = {**self.metadata, "render_fps": round(1.0 / task.dt)}
        self._v_max = self.controller.v_max
        self._violations = violations  # metrics.step_violations, or its compiled twin (trikaya_lite.fast)
        self.state: State | None = None
        self.steps = 0
        self._ended = False  # the episode terminated or was truncated: step needs a reset first
        self._figure = None

    # ------------------------------------------------------------------ gymnasium API
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.state = self.task.initial_state(self.np_random)
        self.physics.reset(self.state)
        self.controller.reset(self.state.q, self.state.dq)
        self.task.on_reset(self.state)
        self.steps = 0
        self._ended = False
        return self._observation(self.state), self._info(self.state)

    def step(self, action):
        if self.state is None:
            raise EpisodeOver("call reset() before step()")
        if self._ended:
            raise EpisodeOver(
                f"the episode ended after {self.steps} steps (terminated or truncated); call reset() before step()"
            )
        action = self._checked_action(action)
        state = self.state
        if self.atacom_substeps == 1:
            ddq = self.controller.step(state.q, state.dq, action)
        else:
            step = functools.partial(self.controller.step, alpha=action)
            ddq = ddq_per_substep(step, state.q, state.dq, self.atacom_substeps, self.controller.dt)
        self.state = state = self.physics.step(ddq)
        self.steps += 1
        self.task.after_step(state)
        reward = float(self.task.reward(state, action))  # Python float and bools, as gymnasium's API
        terminated = bool(self.task.terminated(state))  # and SB3's check_env require (not numpy scalars)
        truncated = not terminated and self.steps >= self.task.horizon
        info = self._info(state)
        if terminated or truncated:
            self._ended = True
            info.update(self.task.episode_info())
        return self._observation(state), reward, terminated, truncated, info

    def _observation(self, state: State) -> np.ndarray:
        """The task's observation in the observation space's dtype (a no-op when it already is)."""
        return np.asarray(self.task.observe(state), dtype=self.observation_space.dtype)

    def _checked_action(self, action) -> np.ndarray:
        if action is None:  # np.asarray(None, float) is nan: "must be finite, got [nan]" would mislead
            raise ValueError(f"action must be an array of shape {self.action_space.shape}, got None")
        action = np.asarray(action, dtype=np.float64)
        shape = self.action_space.shape
        if action.shape != shape:
            if action.size == shape[0] and action.ndim <= 1:
                action = action.reshape(shape)
            else:
                raise ValueError(f"action must have shape {shape}, got shape {action.shape}: {action!r}")
        if not np.isfinite(action).all():
            raise ValueError(f"action must be finite, got {action}")
        return np.minimum(np.maximum(action, -1.0), 1.0)

    def _info(self, state: State) -> dict[str, Any]:
        f, g = self.task.constraints.values(state.q)
        c, c_dq = self._violations(f, g, state.dq, self._v_max)
        return {"f": f, "g": g, "c": c, "c_dq": c_dq, **self.task.step_info(state)}

    # ------------------------------------------------------------------ rendering
    def render(self):
        if self.render_mode != "rgb_array":
            return None
        if self.state is None:
            raise RuntimeError("call reset() before render()")
        width, height = self.render_size
        frame = self.physics.render(width, height)
        return frame if frame is not None else self.render_matplotlib()

    def render_matplotlib(self) -> np.ndarray:
        """The task drawn with matplotlib (always available, no display needed)."""
        from ..render import draw_frame

        self._figure, frame = draw_frame(self.task, self.state, self.render_size, self._figure)
        return frame

    def close(self):
        self.physics.close()
        if self._figure is not None:
            import matplotlib.pyplot as plt

            plt.close(self._figure)
            self._figure = None
