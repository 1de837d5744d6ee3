"""Steps per second of K plain envs against one vectorised env of K copies, per task, side by side.

    python benchmarks/vector_throughput.py [--steps 3000] [--copies 1 8] [--tasks planar_hit ...] [--backend pymunk]

Runs on one core. Both ways step K copies with the same random actions (alpha in [-1, 1]) and restart a
finished copy: "plain" loops over K ``make(task)`` envs, "vector" steps ``make_vector(task, K)`` once per
control step. The figure is copy-steps per second (K x control steps / wall seconds), best of three
rounds, measured in one process so that the load is the same for both. The vectorised env computes,
bit for bit, what the plain envs compute (tests/test_vector_env.py).
"""

from __future__ import annotations

import argparse
import time

from _common import pin_to_one_core

import numpy as np


def plain_rate(envs, actions) -> float:
    """K plain envs, one after another each control step: copy-steps per second."""
    for k, env in enumerate(envs):
        env.reset(seed=k)
    start = time.perf_counter()
    for step in actions:
        for env, action in zip(envs, step):
            _, _, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                env.reset()
    return actions.shape[0] * actions.shape[1] / (time.perf_counter() - start)


def vector_rate(venv, actions) -> float:
    """One vectorised env of K copies: copy-steps per second."""
    venv.reset(seed=0)
    start = time.perf_counter()
    for step in actions:
        _, _, terminated, truncated, _ = venv.step(step)
        done = terminated | truncated
        if done.any():
            venv.reset(options={"reset_mask": done})
    return actions.shape[0] * actions.shape[1] / (time.perf_counter() - start)


def main() -> None:
    import trikaya_lite as tl
    from trikaya_lite.tasks import TASKS
    from trikaya_lite.fast.vector import make_vector

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=3000, help="copy-steps per measurement (default %(default)s)")
    parser.add_argument("--copies", nargs="*", type=int, default=[1, 8], help="K (default %(default)s)")
    parser.add_argument("--tasks", nargs="*", default=sorted(TASKS))
    parser.add_argument("--backend", default="pymunk", choices=("pymunk", "mujoco"))
    args = parser.parse_args()
    print(
        f"machine: {pin_to_one_core()} (pinned to one core); backend {args.backend}, csm=True, "
        f"copy-steps per second, best of 3"
    )
    print(f"{'task':<16} {'K':>3} {'plain':>9} {'vector':>9} {'vector / plain':>15}")
    for task in args.tasks:
        for K in args.copies:
            rng = np.random.default_rng(0)
            envs = [tl.make(task, backend=args.backend) for _ in range(K)]
            venv = make_vector(task, K, backend=args.backend)
            actions = rng.uniform(-1.0, 1.0, (max(args.steps // K, 50), K) + venv.single_action_space.shape)
            plain = max(plain_rate(envs, actions) for _ in range(3))
            vector = max(vector_rate(venv, actions) for _ in range(3))
            print(f"{task:<16} {K:>3} {plain:>9.0f} {vector:>9.0f} {vector / plain:>14.2f}x", flush=True)
            venv.close()
            for env in envs:
                env.close()


if __name__ == "__main__":
    main()
