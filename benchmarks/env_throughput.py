"""Control steps per second and microseconds per ATACOM projection, per task, backend and CSM.

    python benchmarks/env_throughput.py [--steps 20000] [--tasks circular_track ...]

Runs on one core. Steps/s is end to end: ``env.step`` with random actions, resets included.
"""
from __future__ import annotations

import argparse
import time

from _common import pin_to_one_core

import numpy as np


def steps_per_second(env, steps: int, seed: int = 0) -> float:
    rng = np.random.default_rng(seed)
    actions = rng.uniform(-1, 1, (steps,) + env.action_space.shape)
    env.reset(seed=seed)
    start = time.perf_counter()
    for action in actions:
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()
    return steps / (time.perf_counter() - start)


def microseconds_per_projection(env, calls: int = 20000) -> tuple[float, float]:
    """(Atacom.project, the whole controller step incl. truncation and slack) in µs per call."""
    env.reset(seed=1)
    controller, state = env.unwrapped.controller, env.unwrapped.state
    q, dq = state.q.copy(), state.dq.copy()
    alpha = np.full(controller.action_dim, 0.3)
    mu = controller.mu.copy()
    start = time.perf_counter()
    for _ in range(calls):
        controller.project(q, dq, alpha)
    project = (time.perf_counter() - start) / calls * 1e6
    start = time.perf_counter()
    for _ in range(calls):
        controller.mu[:] = mu
        controller.step(q, dq, alpha)
    return project, (time.perf_counter() - start) / calls * 1e6


def main() -> None:
    import trikaya_lite as tl
    from trikaya_lite.tasks import TASKS

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20000)
    parser.add_argument("--tasks", nargs="*", default=sorted(TASKS))
    args = parser.parse_args()
    print(f"machine: {pin_to_one_core()} (pinned to one core)")
    print(f"{'task':<16} {'backend':<8} {'csm':<5} {'steps/s':>9} {'µs/projection':>14} {'µs/controller':>14}")
    for task in args.tasks:
        for backend in ("pymunk", "mujoco"):
            for csm in (True, False):
                env = tl.make(task, backend=backend, csm=csm)
                rate = steps_per_second(env, args.steps)
                project, step = microseconds_per_projection(env) if csm else (float("nan"), float("nan"))
                print(f"{task:<16} {backend:<8} {str(csm):<5} {rate:>9.0f} {project:>14.1f} {step:>14.1f}")
                env.close()


if __name__ == "__main__":
    main()
