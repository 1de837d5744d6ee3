"""Control steps per second and microseconds per ATACOM projection, per task, backend and CSM.

    python benchmarks/env_throughput.py [--steps 20000] [--tasks circular_track ...] [--copies 1 8 25 200]
                                        [--backends pymunk] [--cpu-time] [--rounds 5]

Runs on one core. Steps/s is end to end: ``env.step`` with random actions, resets included. For tasks
with a vectorised version (``trikaya_lite.fast.vector``) a second table gives copy-steps per second
of K copies in one ``VectorManifoldEnv`` next to the plain env, in the same process. ``--cpu-time``
counts this thread's CPU seconds instead of wall seconds, which other processes on a shared machine
inflate less. A last table times the Circular Track's step on the reference env and on its compiled step
(``make("circular_track", step_kernel="compiled")``, and K copies of each vectorised env), alternating rounds
in this process, best of ``--rounds``.
Two checkouts compare by running this file with each on ``PYTHONPATH`` in turn
(docs/speed.md, "The environment step").
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np
from _common import pin_to_one_core

clock = time.perf_counter  # --cpu-time: time.thread_time


def steps_per_second(env, steps: int, seed: int = 0) -> float:
    rng = np.random.default_rng(seed)
    actions = rng.uniform(-1, 1, (steps,) + env.action_space.shape)
    env.reset(seed=seed)
    env.step(actions[0])  # warm-up, untimed: the first step loads compiled kernels (numba's cache, ~1 s)
    env.reset(seed=seed)
    start = clock()
    for action in actions:
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()
    return steps / (clock() - start)


def microseconds_per_projection(env, calls: int = 20000) -> tuple[float, float]:
    """(Atacom.project, the whole controller step incl. truncation and slack) in µs per call."""
    env.reset(seed=1)
    controller, state = env.unwrapped.controller, env.unwrapped.state
    q, dq = state.q.copy(), state.dq.copy()
    alpha = np.full(controller.action_dim, 0.3)
    mu = controller.mu.copy()
    start = clock()
    for _ in range(calls):
        controller.project(q, dq, alpha)
    project = (clock() - start) / calls * 1e6
    start = clock()
    for _ in range(calls):
        controller.mu[:] = mu
        controller.step(q, dq, alpha)
    return project, (clock() - start) / calls * 1e6


def copy_steps_per_second(venv, steps: int, seed: int = 0) -> float:
    """K copies stepped together: K * steps / seconds, random actions, finished copies restarted."""
    rng = np.random.default_rng(seed)
    actions = rng.uniform(-1, 1, (steps,) + venv.action_space.shape)
    venv.reset(seed=seed)
    venv.step(actions[0])  # warm-up, untimed (as steps_per_second)
    venv.reset(seed=seed)
    start = clock()
    for action in actions:
        _, _, terminated, truncated, _ = venv.step(action)
        done = terminated | truncated
        if done.any():
            venv.reset(options={"reset_mask": done})
    return venv.num_envs * steps / (clock() - start)


def vector_table(tasks, copies, steps: int) -> None:
    import trikaya_lite as tl
    from trikaya_lite.fast.vector import make_vector, supports_vector

    print(f"\n{'task':<16} {'csm':<5} {'copies':>6} {'copy-steps/s':>13} {'x plain env':>12}")
    for task in tasks:
        for csm in (True, False):
            env = tl.make(task, csm=csm)
            if not supports_vector(env.task):
                break
            plain = steps_per_second(env, steps)
            for k in copies:
                rate = copy_steps_per_second(make_vector(task, k, csm=csm), max(steps // k, 200))
                print(f"{task:<16} {str(csm):<5} {k:>6} {rate:>13.0f} {rate / plain:>11.1f}x")


def compiled_step_table(steps: int, rounds: int, copies) -> None:
    """µs per Circular Track step (CSM, pymunk, random actions, resets included): reference vs compiled step.

    The plain env and K copies of the vectorised env (µs per copy-step), on ``step_kernel`` 'reference' and
    'compiled', alternating round by round in this process, so load moves both alike; best of ``rounds``."""
    import trikaya_lite as tl
    from trikaya_lite.fast.vector import make_vector

    kernels = ("reference", "compiled")
    cases = {("plain", kernel): tl.make("circular_track", step_kernel=kernel) for kernel in kernels}
    for k in copies:
        cases.update(
            {(f"{k} copies", kernel): make_vector("circular_track", k, step_kernel=kernel) for kernel in kernels}
        )
    best = dict.fromkeys(cases, float("inf"))
    for _ in range(rounds):
        for (env_name, kernel), env in cases.items():
            if env_name == "plain":
                us = 1e6 / steps_per_second(env, steps)
            else:
                us = 1e6 / copy_steps_per_second(env, max(steps // env.num_envs, 200))
            best[env_name, kernel] = min(best[env_name, kernel], us)
    print(f"\nCircular Track, CSM, pymunk: µs per (copy-)step, best of {rounds} rounds of {steps} steps, alternating")
    print(f"{'env':<12} {'reference':>10} {'compiled':>10} {'ratio':>7}")
    for env_name in dict.fromkeys(name for name, _ in cases):
        ref, fast = best[env_name, "reference"], best[env_name, "compiled"]
        print(f"{env_name:<12} {ref:>10.1f} {fast:>10.1f} {ref / fast:>6.1f}x")
    print(f"load average {os.getloadavg()[0]:.2f}")


def main() -> None:
    import trikaya_lite as tl
    from trikaya_lite.tasks import TASKS

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20000)
    parser.add_argument("--tasks", nargs="*", default=sorted(TASKS))
    parser.add_argument(
        "--copies",
        nargs="*",
        type=int,
        default=[1, 8, 25, 200],
        help="K for the vectorised env's table (default %(default)s)",
    )
    parser.add_argument("--backends", nargs="*", default=["pymunk", "mujoco"], choices=["pymunk", "mujoco"])
    parser.add_argument("--cpu-time", action="store_true", help="time this thread's CPU seconds, not wall seconds")
    parser.add_argument("--rounds", type=int, default=5, help="rounds of the compiled-step table (default %(default)s)")
    args = parser.parse_args()
    global clock
    clock = time.thread_time if args.cpu_time else time.perf_counter
    print(
        f"machine: {pin_to_one_core()} (pinned to one core); {'thread CPU' if args.cpu_time else 'wall'} time; "
        f"trikaya_lite from {Path(tl.__file__).parent}"
    )
    print(f"{'task':<16} {'backend':<8} {'csm':<5} {'steps/s':>9} {'µs/projection':>14} {'µs/controller':>14}")
    for task in args.tasks:
        for backend in args.backends:
            for csm in (True, False):
                env = tl.make(task, backend=backend, csm=csm)
                rate = steps_per_second(env, args.steps)
                project, step = microseconds_per_projection(env) if csm else (float("nan"), float("nan"))
                print(f"{task:<16} {backend:<8} {str(csm):<5} {rate:>9.0f} {project:>14.1f} {step:>14.1f}")
                env.close()
    vector_table(args.tasks, args.copies, args.steps)
    if "circular_track" in args.tasks and "pymunk" in args.backends:
        compiled_step_table(args.steps, args.rounds, args.copies)


if __name__ == "__main__":
    main()
