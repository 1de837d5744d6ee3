"""The course's tasks and :func:`make`, which composes a Task, an engine and ATACOM into an env."""

from __future__ import annotations

import math
import numbers
from typing import Callable

from ..atacom import Atacom
from ..metrics import step_violations
from .base import AtacomGains, ManifoldEnv, Physics, State, Task
from .circular_track import CircularTrack
from .iiwa_hit import IiwaHit
from .planar_hockey import PlanarDefend, PlanarHit

__all__ = [
    "TASKS",
    "BACKENDS",
    "make",
    "register_task",
    "check_task_config",
    "ManifoldEnv",
    "Task",
    "Physics",
    "State",
    "AtacomGains",
    "CircularTrack",
    "PlanarHit",
    "PlanarDefend",
    "IiwaHit",
]

BACKENDS = ("pymunk", "mujoco")
TASKS: dict[str, Callable[..., Task]] = {
    "circular_track": CircularTrack,
    "planar_hit": PlanarHit,
    "planar_defend": PlanarDefend,
    "iiwa_hit": IiwaHit,
}


def register_task(name: str, factory: Callable[..., Task]) -> None:
    """Make a task available to :func:`make` under ``name``."""
    TASKS[name] = factory


def check_task_config(config: dict) -> None:
    """Refuse a control period ``dt`` that is not a positive finite number, before a task divides by it."""
    if "dt" in config:
        dt = config["dt"]
        if isinstance(dt, bool) or not isinstance(dt, numbers.Real) or not (math.isfinite(dt) and dt > 0):
            raise ValueError(f"dt (the control period in seconds) must be a positive finite number, got {dt!r}")


def make(
    task: str,
    backend: str = "pymunk",
    csm: bool = True,
    seed: int | None = None,
    render_mode: str | None = None,
    basis: str = "svd",
    slack: str = "canonical",
    controller_class: type[Atacom] = Atacom,
    atacom_rate: str = "control",
    violations: Callable = step_violations,
    env_class: type[ManifoldEnv] = ManifoldEnv,
    **config,
) -> ManifoldEnv:
    """Build a task as a ``gymnasium.Env``: ``make("circular_track", backend="mujoco", csm=True)``.

    ``config`` goes to the task (e.g. ``dt``, ``duration``, gains); ``seed`` seeds the first reset;
    ``slack="signed"`` integrates ATACOM's slack as Algorithm 2.1 prints it (see ``atacom.integrate_slack``);
    ``controller_class`` is :class:`~trikaya_lite.atacom.Atacom` (Algorithm 2.1 in numpy) or a subclass
    with the same arithmetic. ``atacom_rate="physics"`` (hockey tasks) re-projects the held alpha at every physics
    substep, as the reference code does (``tasks.base.atacom_substeps``). ``env_class`` is :class:`ManifoldEnv` or a
    subclass taking the same arguments (the Circular Track's compiled step). ``trikaya_lite.make`` is this function with
    ATACOM's compiled step (:func:`trikaya_lite.fast.make`).
    """
    if task not in TASKS:
        raise ValueError(f"unknown task {task!r}; choose one of {sorted(TASKS)}")
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
    check_task_config(config)
    env = env_class(
        TASKS[task](**config),
        backend=backend,
        csm=csm,
        render_mode=render_mode,
        basis=basis,
        slack=slack,
        controller_class=controller_class,
        atacom_rate=atacom_rate,
        violations=violations,
    )
    if seed is not None:
        env.reset(seed=seed)
    return env
