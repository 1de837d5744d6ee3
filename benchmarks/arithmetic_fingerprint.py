"""Fingerprints of the arithmetic: sha256 of rollouts and of short training runs, to compare two checkouts.

    python benchmarks/arithmetic_fingerprint.py > new.txt                      # this checkout
    PYTHONPATH=/path/to/old python benchmarks/arithmetic_fingerprint.py > old.txt
    diff old.txt new.txt                                                       # empty: the same numbers
    ... --pipeline                                                             # also train (a few minutes)
    ... --atacom-kernel numpy                                                  # rollouts on ATACOM's numpy path
    ... --step-kernel compiled                                                 # the Circular Track's compiled step

A change that is meant to make a step cheaper without changing its numbers (docs/speed.md, "How the fast paths
keep the numbers") must leave every line equal on one machine. Rollouts: every task, both engines, CSM on
and off, random actions in [-1.2, 1.2] (so clipping is exercised) with resets, hashing observations, rewards, flags
and every numeric ``info`` entry; for the tasks with a vectorised env also 3 copies with masked resets.
``--pipeline`` adds the test-preset pipeline per task, plain (``update_backend='auto'``) and two seeds in lockstep
(numpy), hashing each log's learning columns (epoch ... actor_loss; the wall-time columns differ run to run).
``--step-kernel compiled`` rolls the Circular Track with CSM on pymunk out on its compiled step, plain and 3 copies
(``make(..., step_kernel="compiled")``, not a default); it equals the reference bit for bit, so every line stays.
Hashes are of one machine's floating point: compare checkouts on the same machine, not across machines.
"""

from __future__ import annotations

import argparse
import csv
import hashlib
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

LEARNING_COLUMNS = 10  # epoch, J, R, C_avg, C_max, C_dq_max, env_steps, updates, critic_loss, actor_loss


def _feed(digest, *values) -> None:
    for value in values:
        if isinstance(value, dict):
            for key in sorted(value):
                item = value[key]
                if isinstance(item, (np.ndarray, float, int, np.floating, np.integer, bool, np.bool_)):
                    digest.update(key.encode())
                    digest.update(np.asarray(item, dtype=np.float64).tobytes())
        else:
            digest.update(np.asarray(value, dtype=np.float64).tobytes())


def rollout_fingerprints(steps: int, env_kwargs: dict, step_kernel: str = "reference") -> None:
    import trikaya_lite as tl
    from trikaya_lite.tasks import TASKS
    from trikaya_lite.fast.vector import make_vector, supports_vector

    for task in sorted(TASKS):
        for backend in ("pymunk", "mujoco"):
            for csm in (True, False):
                compiled = step_kernel == "compiled" and (task, backend, csm) == ("circular_track", "pymunk", True)
                kernel = {"step_kernel": "compiled"} if compiled else {}  # the only env the compiled step has
                env = tl.make(task, backend=backend, csm=csm, **env_kwargs, **kernel)
                rng = np.random.default_rng(1)
                digest = hashlib.sha256()
                _feed(digest, *env.reset(seed=3))
                for action in rng.uniform(-1.2, 1.2, (steps,) + env.action_space.shape):
                    obs, reward, terminated, truncated, info = env.step(action)
                    _feed(digest, obs, reward, terminated, truncated, info)
                    if terminated or truncated:
                        _feed(digest, *env.reset())
                print(
                    f"rollout  {task:<15} {backend:<7} csm={csm!s:<5} plain     {digest.hexdigest()[:16]}", flush=True
                )
                if backend == "pymunk" and supports_vector(env.task):
                    venv = make_vector(task, 3, csm=csm, **env_kwargs, **kernel)
                    digest = hashlib.sha256()
                    _feed(digest, venv.reset(seed=3)[0])
                    for action in rng.uniform(-1.2, 1.2, (steps // 3,) + venv.action_space.shape):
                        obs, reward, terminated, truncated, _ = venv.step(action)
                        _feed(digest, obs, reward, terminated, truncated)
                        done = terminated | truncated
                        if done.any():
                            _feed(digest, venv.reset(options={"reset_mask": done})[0])
                    print(
                        f"rollout  {task:<15} {backend:<7} csm={csm!s:<5} 3 copies  {digest.hexdigest()[:16]}",
                        flush=True,
                    )
                env.close()


def pipeline_fingerprints() -> None:
    from trikaya_lite.tasks import TASKS

    runs = {
        "plain": ["--update-backend", "auto"],
        "lockstep": ["--update-backend", "numpy", "--seeds", "0", "1", "--lockstep"],
    }
    with tempfile.TemporaryDirectory() as tmp:
        for task in sorted(TASKS):
            for name, flags in runs.items():
                out = Path(tmp) / f"{task}_{name}"
                subprocess.run(
                    [
                        sys.executable,
                        "-m",
                        "trikaya_lite",
                        "pipeline",
                        "--task",
                        task,
                        "--preset",
                        "test",
                        *flags,
                        "--out",
                        str(out),
                        "--quiet",
                    ],
                    check=True,
                    stdout=subprocess.DEVNULL,
                    cwd=tmp,
                )  # not the checkout: PYTHONPATH (or the installed package) decides
                for log in sorted(out.glob("seed_*/*/log.csv")):
                    with open(log, newline="") as handle:
                        rows = [",".join(row[:LEARNING_COLUMNS]) for row in csv.reader(handle)]
                    digest = hashlib.sha256("\n".join(rows).encode()).hexdigest()[:16]
                    print(
                        f"pipeline {task:<15} {name:<8} {log.parent.parent.name}/{log.parent.name:<13} {digest}",
                        flush=True,
                    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=1500, help="random-action steps per rollout (default %(default)s)")
    parser.add_argument("--pipeline", action="store_true", help="also hash test-preset pipeline logs (minutes)")
    parser.add_argument(
        "--atacom-kernel",
        choices=("compiled", "numpy"),
        help="the rollouts' ATACOM kernel (default: make()'s; a checkout older than the kernel "
        "has only the numpy path, so compare it against --atacom-kernel numpy)",
    )
    parser.add_argument(
        "--step-kernel",
        choices=("reference", "compiled"),
        default="reference",
        help="the Circular Track's CSM rollout on its compiled step (the other rollouts have the reference only)",
    )
    args = parser.parse_args()
    import trikaya_lite

    print(f"trikaya_lite from {Path(trikaya_lite.__file__).parent}", file=sys.stderr)  # not in the diffed output
    rollout_fingerprints(
        args.steps, {"atacom_kernel": args.atacom_kernel} if args.atacom_kernel else {}, args.step_kernel
    )
    if args.pipeline:
        pipeline_fingerprints()


if __name__ == "__main__":
    main()
