"""Microseconds per DDPG update at batch 64, torch, numpy and compiled side by side, tiny tickets to Full.

    python benchmarks/update_speed.py              # 2,000 updates per row, best of three rounds
    python benchmarks/update_speed.py --quick      # 300 updates per row
    python benchmarks/update_speed.py --sizes 100,100 1024,1024 --backends numpy   # other rows, one backend

Per row (actor and critic of the same hidden sizes; Circular Track's observation and action sizes;
thesis preset, replay holding 2,000 random transitions): microseconds per ``DDPG.update`` on the torch
path, on the numpy path (``fast/numpy_update.py``) and on the compiled path (``fast/compiled_update.py``,
numba; compiled before timing), as wall time and as this process's CPU time
(``time.process_time``: on a shared, loaded machine the wall time also counts the waiting), and for
Full the arithmetic floor: FLOPs of one update (actor 4 forward passes' worth, critic 6, times the
batch; ``pruning.flops``) and the GFLOP/s the numpy and compiled paths reach. Target: <= 100 us for [1, 1] ... [9, 9].
"""

from __future__ import annotations

import argparse
import os
import time

import torch
from _common import filled_agent, pin_to_one_core

import trikaya_lite as tl
from trikaya_lite import pruning
from trikaya_lite.fast.numpy_update import single_threaded_blas

SIZES = ((1, 1), (3, 3), (5, 5), (9, 9), (100, 100))


def per_update(agent, updates: int) -> tuple[float, float]:
    """(wall us, CPU us) per update: the best of three rounds of each."""
    wall = cpu = float("inf")
    for _ in range(3):
        w, c = time.perf_counter(), time.process_time()
        for _ in range(updates):
            agent.update()
        wall = min(wall, (time.perf_counter() - w) / updates * 1e6)
        cpu = min(cpu, (time.process_time() - c) / updates * 1e6)
    return wall, cpu


def update_flops(agent) -> int:
    """Multiply-adds x 2 of one update: actor forward x 4 (target, actor step fwd + bwd), critic x 6."""
    batch = agent.config.batch_size
    return batch * (4 * pruning.flops(agent.actor) + 6 * pruning.flops(agent.critic))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument(
        "--sizes",
        nargs="+",
        type=lambda text: tuple(int(n) for n in text.split(",")),
        default=SIZES,
        help="hidden sizes of actor and critic, e.g. 9,9 1024,1024",
    )
    parser.add_argument(
        "--backends", nargs="+", choices=("torch", "numpy", "compiled"), default=("torch", "numpy", "compiled")
    )
    args = parser.parse_args()
    described = pin_to_one_core()
    torch.set_num_threads(1)
    single_threaded_blas()
    updates = 300 if args.quick else 2000
    print(
        f"machine: {described}; torch {torch.__version__}, 1 thread, 1 BLAS thread; "
        f"load average at start {os.getloadavg()[0]:.2f}"
    )
    env = tl.make("circular_track")
    backends = tuple(args.backends)
    print(
        f"{'hidden':<11}"
        + "".join(f"{b + ' wall':>14}{b + ' cpu':>13}" for b in backends)
        + f"{'MFLOP':>7}"
        + "".join(f"{'GFLOP/s ' + b:>18}" for b in backends)
    )
    for hidden in args.sizes:
        row = {}
        for backend in backends:
            agent = filled_agent(env, hidden, backend)
            agent.update()  # the compiled kernel compiles (or loads its cache) here, untimed
            row[backend] = per_update(agent, updates)
        flops = update_flops(agent)
        print(
            f"{str(list(hidden)):<11}"
            + "".join(f"{row[b][0]:>14.0f}{row[b][1]:>13.0f}" for b in backends)
            + f"{flops / 1e6:>7.2f}"
            + "".join(f"{flops / row[b][1] / 1e3:>18.2f}" for b in backends),
            flush=True,
        )
    print(f"us per update (batch 64); load average at end {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
