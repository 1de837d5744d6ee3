"""Where a thesis epoch goes, per task and branch: updates, physics, ATACOM, exploration, replay, evaluation,
checkpoints, logging (issue 17, section 1).

    python benchmarks/epoch_profile.py                        # every task, Full and both tickets, numpy update
    python benchmarks/epoch_profile.py --quick                # 500 steps + 3 episodes (a smoke run)
    python benchmarks/epoch_profile.py --tasks circular_track --update-backend torch
    python benchmarks/epoch_profile.py --update-backend numpy compiled   # before / after, side by side
    python benchmarks/epoch_profile.py --tasks circular_track --update-backend compiled --critic pruned \
        --step-kernel reference compiled                                 # the Circular Track's compiled step

One epoch as every training run has it: ``Trainer.run_epoch`` (LEARN: ``steps_per_epoch`` env steps,
one update each, then ``episodes_per_test`` evaluation episodes) followed by ``Trainer.end_epoch`` (log
row, best-J checkpoint, resume state with the replay buffer), after an untimed 1,000-step warm-up, in a
temporary run folder, on one pinned core with one torch and one BLAS thread. The training part is split
by wrapping the calls it makes (exclusive times: a wrapped call inside another is not counted twice):

    updates            DDPG.update minus the replay sampling inside it (Eqs. 3.10, 3.42-3.45)
    replay sample      ReplayBuffer.sample_indices + the minibatch gather is in updates
    replay store       DDPG.store (checks + ring-buffer write)
    exploration fwd    DDPG.act / the numpy actor forward used by DDPG.explore (Eq. 4.10); on the compiled
                       backend the one kernel call (forward, + noise, clip: explore_kernel)
    exploration noise  the noise draw + clip (rest of DDPG.explore)
    env physics        Physics.step (pymunk)
    ATACOM             controller.step (Eq. 3.40 and the slack dynamics)
    env other          the rest of ManifoldEnv.step and reset: observation, reward, step_info, checks; with
                       ``--step-kernel compiled`` the whole step (ATACOM and physics are inside its one call)
    loop               what is left of Trainer.collect: Python loop, progress bar, ready()
    evaluation         Trainer.evaluate (its own physics and ATACOM included)
    checkpoint write   end_epoch's save_agent (best) and save_state (resume state: agent + replay, read back)
    logging            EpochLog.append (log.csv and log.jsonl)

``--cpu-time`` times this thread's CPU seconds instead of wall seconds (parts and total), which other processes on
a shared machine inflate less; a clock read then costs ~2 µs instead of ~0.1 µs (EPYC), which the wrapped parts absorb.
The parts are measured independently of the wall time (perf_counter around run_epoch + end_epoch); the
residual (wall - sum) is printed and must stay within 5 %. A last line per task times one resume-state
write with the replay buffer full (200,000 transitions, Table 5.2), the size it reaches from epoch 40 on.
"""

from __future__ import annotations

import argparse
import contextlib
import itertools
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import torch
from _common import pin_to_one_core
from branch_costs import TASKS, branches

from trikaya_lite.fast import make
from trikaya_lite.fast.envs import STEP_KERNELS
from trikaya_lite.fast.numpy_update import single_threaded_blas
from trikaya_lite.experiment import RunSpec, Trainer, preset_config

PARTS = (
    "updates",
    "replay sample",
    "replay store",
    "exploration fwd",
    "exploration noise",
    "env physics",
    "ATACOM",
    "env other",
    "loop",
    "evaluation",
    "checkpoint write",
    "logging",
)


# exploration + environment + ATACOM of a training step (docs/speed.md's target: <= 60 µs on the Circular Track)
STEP_PARTS = ("exploration fwd", "exploration noise", "env physics", "ATACOM", "env other")


clock = time.perf_counter  # --cpu-time: time.thread_time


class Profile:
    """Exclusive seconds per part: a stack of running parts, each call's time minus its wrapped children's."""

    def __init__(self):
        self.seconds = dict.fromkeys(PARTS, 0.0)
        self._stack: list[list] = []  # [part, start, children seconds]
        self._undo: list[tuple] = []

    def wrap(self, obj, method: str, part: str) -> None:
        inner = getattr(obj, method)
        profile = self

        def timed(*args, **kwargs):
            entry = [part, clock(), 0.0]
            profile._stack.append(entry)
            try:
                return inner(*args, **kwargs)
            finally:
                profile._stack.pop()
                total = clock() - entry[1]
                profile.seconds[part] += total - entry[2]
                if profile._stack:
                    profile._stack[-1][2] += total

        self._undo.append((obj, method, obj.__dict__.get(method) if isinstance(obj, type(os)) else None))
        setattr(obj, method, timed)

    def unwrap(self) -> None:
        """Put back the module functions wrapped (instances are thrown away after one epoch)."""
        for obj, method, original in reversed(self._undo):
            if original is not None:
                setattr(obj, method, original)


@contextlib.contextmanager
def training_env(step_kernel: str):
    """The Trainer's envs on ``step_kernel`` (``make(..., step_kernel=...)``), for this benchmark only: no run
    option selects the compiled step. The evaluation's vectorised env is unchanged."""
    original = RunSpec.make_env

    def make_env(spec):
        return make(
            spec.task, backend=spec.backend, csm=spec.csm, atacom_rate=spec.atacom_rate, step_kernel=step_kernel
        )

    RunSpec.make_env = make_env
    try:
        yield
    finally:
        RunSpec.make_env = original


def profile_epoch(
    task: str, hidden, critic_hidden, backend: str, steps: int, episodes: int, out: Path, step_kernel: str = "reference"
) -> dict:
    """Seconds per part of one epoch (and the wall time) for one branch, as in the module docstring."""
    config = preset_config(
        "thesis",
        hidden=hidden,
        critic_hidden=critic_hidden,
        warmup=1000,
        steps_per_epoch=steps,
        episodes_per_test=episodes,
        update_backend=backend,
    )
    with training_env(step_kernel):
        trainer = Trainer(RunSpec(config, task=task, backend="pymunk", csm=True), out, quiet=True)
    trainer.start(overwrite=True)
    trainer.collect(config.warmup, learn=False, desc="")
    agent, env = trainer.agent, trainer.env.unwrapped
    p = Profile()
    p.wrap(trainer, "collect", "loop")
    p.wrap(agent, "update", "updates")
    p.wrap(agent.replay, "sample_indices", "replay sample")
    p.wrap(agent, "store", "replay store")
    p.wrap(agent, "explore", "exploration noise")
    numpy_update = getattr(agent, "_numpy_update", None)
    if numpy_update is not None and numpy_update.kernel == "compiled":  # one call: forward, + noise, clip
        p.wrap(numpy_update, "_explore_kernel", "exploration fwd")
    elif numpy_update is not None:  # DDPG.explore's numpy forward pass
        p.wrap(numpy_update, "policy", "exploration fwd")
    else:
        p.wrap(agent, "act", "exploration fwd")
    p.wrap(trainer.env, "step", "env other")
    p.wrap(trainer.env, "reset", "env other")
    p.wrap(env.physics, "step", "env physics")
    p.wrap(env.controller, "step", "ATACOM")
    p.wrap(trainer, "evaluate", "evaluation")
    train_module = sys.modules["trikaya_lite.experiment.train"]
    p.wrap(train_module, "save_agent", "checkpoint write")
    p.wrap(trainer, "save_state", "checkpoint write")
    p.wrap(trainer.log, "append", "logging")
    t0 = clock()
    row = trainer.run_epoch(3)  # a training epoch (not a rewind epoch: those also write epoch_00k)
    trainer.end_epoch(row)
    wall = clock() - t0
    p.unwrap()
    return {"wall": wall, **p.seconds}


def full_replay_write(task: str, hidden, out: Path, capacity: int = 200_000) -> float:
    """Seconds of one ``Trainer.save_state`` (write + read back) with a full replay buffer."""
    config = preset_config("thesis", hidden=hidden, warmup=0, update_backend="numpy")
    trainer = Trainer(RunSpec(config, task=task, backend="pymunk", csm=True), out, quiet=True)
    trainer.start(overwrite=True)
    replay = trainer.agent.replay
    rng = np.random.default_rng(0)
    for name in ("obs", "action", "reward", "next_obs"):
        getattr(replay, name)[:] = rng.standard_normal(getattr(replay, name).shape).astype(np.float32)
    replay.size, replay.position = capacity, 0
    trainer.history, trainer.best = [{"epoch": 0, "J": 0.0}], {"epoch": 0, "J": 0.0}
    t = time.perf_counter()
    trainer.save_state(40)
    return time.perf_counter() - t


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="500 training steps + 3 episodes")
    parser.add_argument("--tasks", nargs="+", choices=TASKS, default=list(TASKS), help="default: all four")
    parser.add_argument(
        "--update-backend",
        nargs="+",
        choices=("numpy", "compiled", "torch"),
        default=["numpy"],
        help="one or more: each branch is profiled with each, side by side in this process",
    )
    parser.add_argument("--critic", choices=("kept", "pruned", "both"), default="both")
    parser.add_argument(
        "--step-kernel",
        nargs="+",
        choices=STEP_KERNELS,
        default=["reference"],
        help="the training env's step (the Circular Track only for 'compiled'), each side by side",
    )
    parser.add_argument("--cpu-time", action="store_true", help="time this thread's CPU seconds, not wall seconds")
    args = parser.parse_args()
    global clock
    clock = time.thread_time if args.cpu_time else time.perf_counter
    described = pin_to_one_core()
    torch.set_num_threads(1)
    single_threaded_blas()
    steps, episodes = (500, 3) if args.quick else (5000, 25)
    started = time.perf_counter()
    print(
        f"machine: {described}; torch {torch.__version__}, 1 thread, 1 BLAS thread; "
        f"load average at start {os.getloadavg()[0]:.2f}"
    )
    print(
        f"epoch = {steps} training steps (1 update each, batch 64) + {episodes} evaluation episodes + "
        f"end_epoch (log, best, resume state); pymunk, ATACOM, {' / '.join(args.update_backend)} update; "
        f"{'thread CPU' if args.cpu_time else 'wall'} seconds; speed-ups against Full with the same update"
    )
    short = ("upd", "smpl", "store", "x-fwd", "noise", "phys", "ATAC", "env+", "loop", "eval", "ckpt", "log")
    header = f"{'task':<15}{'branch':<8}{'actor':<11}{'critic':<11}{'update':<9}"
    header += f"{'step':<10}" if len(args.step_kernel) > 1 else ""
    header += "".join(f"{s:>7}" for s in short)
    print(header + f"{'sum':>7}{'wall':>7}{'resid':>7}")
    root = Path(tempfile.mkdtemp())
    if "compiled" in args.update_backend:  # compile (or load) the kernel before anything is timed
        from trikaya_lite.fast.compiled_update import compile_kernel

        compile_kernel()
    for task in args.tasks:
        full_rows = {}
        for label, hidden, critic_hidden in branches(task, args.critic):
            name = "Full" if label == "Full" else "ticket"
            for backend, kernel in itertools.product(args.update_backend, args.step_kernel):
                r = profile_epoch(
                    task,
                    hidden,
                    critic_hidden,
                    backend,
                    steps,
                    episodes,
                    root / f"{task}_{name}_{critic_hidden[0]}_{backend}_{kernel}",
                    kernel,
                )
                parts = sum(r[k] for k in PARTS)
                full = full_rows.setdefault((backend, kernel), r)
                per_step = sum(r[k] for k in STEP_PARTS) / steps * 1e6
                print(
                    f"{task:<15}{name:<8}{str(list(hidden)):<11}{str(list(critic_hidden)):<11}{backend:<9}"
                    + (f"{kernel:<10}" if len(args.step_kernel) > 1 else "")
                    + "".join(f"{r[k]:>7.2f}" for k in PARTS)
                    + f"{parts:>7.2f}{r['wall']:>7.2f}{100 * (r['wall'] - parts) / r['wall']:>6.1f}%"
                    + f"  x+env+ATACOM {per_step:.0f} µs/step"
                    + ("" if r is full else f"  {full['wall'] / r['wall']:.2f}x faster than Full"),
                    flush=True,
                )
        full_s = full_replay_write(task, branches(task, args.critic)[0][1], root / f"{task}_full_replay")
        print(f"{task:<15}resume-state write with a full replay buffer (200,000 transitions): {full_s:.2f} s")
    print(f"load average at end {os.getloadavg()[0]:.2f}; wall time {time.perf_counter() - started:.0f} s")


if __name__ == "__main__":
    main()
