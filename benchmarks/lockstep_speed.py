"""Lockstep multi-seed training against one seed, side by side in one process (issue 9, section 1).

    nice -n 10 python benchmarks/lockstep_speed.py            # 1/5 of a thesis epoch per row (minutes)
    nice -n 10 python benchmarks/lockstep_speed.py --full     # whole thesis epochs: 5,000 steps + 25 episodes
    python benchmarks/lockstep_speed.py --skip-updates --tasks planar_hit iiwa_hit --update-backend compiled
    python benchmarks/lockstep_speed.py --quick               # a smoke run (seconds)

On one pinned core with one torch thread and one BLAS thread, for the Circular Track (pymunk,
ATACOM), hidden [100, 100], [9, 9] and [1, 1] (``--tasks``: sections 2 and 3 for other tasks too, at
[100, 100], their Table 5.1 ticket size and [1, 1]):
  1. microseconds for one DDPG update of K seeds (batch 64 each), five ways: a loop over K torch
     agents, a loop over K numpy agents (fast/numpy_update.py), torch.func (stack_module_state +
     functional_call + vmap of grad), batched torch matmuls (baddbmm on [K, ...] stacks, autograd,
     one fused Adam) and the batched numpy update that lockstep uses;
  2. seconds per thesis epoch (1,000 env steps with one update each, scaled x5 to 5,000, and the
     whole evaluation of 25 episodes, which the vectorised env runs side by side, so it does not
     scale with the episode count; ``--full`` measures all 5,000 steps) for one seed on
     the plain path (numpy and torch update) and for K seeds in lockstep, with the ratio against
     the issue's target (8 seeds <= 2.5x one seed);
  3. where those seconds go: env steps (of which ATACOM), updates, exploration, evaluation ("store,
     loop" and "policy, loop" are the rest, including the timing wrappers' ~1 us per call).
Times are this thread's CPU seconds (``time.thread_time``), which other processes on a shared core
inflate less than wall time (section 2 prints the wall time alongside); section 1 keeps the best of
three rounds, section 2 the best of ``--rounds`` interleaved rounds.
"""

from __future__ import annotations

import argparse
import copy
import os
import sys
import time
from pathlib import Path

for _variable in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ.setdefault(_variable, "1")  # before numpy loads OpenBLAS: one BLAS thread on the pinned core

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import filled_agent, pin_to_one_core

import trikaya_lite as tl
from trikaya_lite import pruning
from trikaya_lite.agents import DDPG
from trikaya_lite.experiment import RunSpec, Trainer, preset_config
from trikaya_lite.experiment.lockstep import BatchedDDPG, Lockstep
from trikaya_lite.experiment.pipeline import default_sparsity
from trikaya_lite.fast import accelerate
from trikaya_lite.fast.numpy_update import LAYERS
from trikaya_lite.tasks import TASKS as TASK_CLASSES

HIDDEN = ((100, 100), (9, 9), (1, 1))
THESIS_STEPS, THESIS_EPISODES = 5000, 25
TARGET_RATIO = 2.5


# ---------------------------------------------------------------------- 1. update implementations
def stacked_batch(agents, batch_size: int) -> list[torch.Tensor]:
    """One minibatch per seed, drawn as the agents draw them, as [K, B, ...] tensors."""
    rows = []
    for agent in agents:
        idx = agent.replay.sample_indices(batch_size)
        rows.append(
            [getattr(agent.replay, name)[idx] for name in ("obs", "action", "reward", "next_obs", "terminated")]
        )
    return [torch.from_numpy(np.stack(column)) for column in zip(*rows)]


class TorchFuncUpdate:
    """K DDPG updates with torch.func: stacked parameters, functional_call, vmap(grad(...)), fused Adam."""

    def __init__(self, agents):
        from torch.func import functional_call, grad, stack_module_state, vmap

        self.agents, cfg = agents, agents[0].config
        self.params, self.buffers = {}, {}
        for name in DDPG.NETWORKS:
            self.params[name], self.buffers[name] = stack_module_state([getattr(a, name) for a in agents])
        base = {name: copy.deepcopy(getattr(agents[0], name)).to("meta") for name in DDPG.NETWORKS}
        normalize, gamma = agents[0].normalize, cfg.gamma

        def call(name, params, buffers, *inputs):
            return functional_call(base[name], (params, buffers), inputs)

        def critic_loss(pc, bc, pat, bat, pct, bct, obs, action, reward, next_obs, terminated):
            s, s2 = normalize(obs), normalize(next_obs)
            y = reward + gamma * (1.0 - terminated) * call(
                "critic_target", pct, bct, s2, call("actor_target", pat, bat, s2)
            )
            return torch.mean((call("critic", pc, bc, s, action) - y.detach()) ** 2)

        def actor_loss(pa, ba, pc, bc, obs):
            s = normalize(obs)
            return -torch.mean(call("critic", pc, bc, s, call("actor", pa, ba, s)))

        self.critic_grad, self.actor_grad = vmap(grad(critic_loss)), vmap(grad(actor_loss))
        self.optims = {
            name: torch.optim.Adam(list(self.params[name].values()), lr=lr, fused=True)
            for name, lr in (("actor", cfg.actor_lr), ("critic", cfg.critic_lr))
        }
        self.targets = list(self.params["actor_target"].values()) + list(self.params["critic_target"].values())
        self.sources = list(self.params["actor"].values()) + list(self.params["critic"].values())
        self.tau, self.batch_size = cfg.tau, cfg.batch_size

    def update(self) -> None:
        obs, action, reward, next_obs, terminated = stacked_batch(self.agents, self.batch_size)
        p, b = self.params, self.buffers
        grads = self.critic_grad(
            p["critic"],
            b["critic"],
            p["actor_target"],
            b["actor_target"],
            p["critic_target"],
            b["critic_target"],
            obs,
            action,
            reward,
            next_obs,
            terminated,
        )
        self._step("critic", grads)
        self._step("actor", self.actor_grad(p["actor"], b["actor"], p["critic"], b["critic"], obs))
        with torch.no_grad():
            torch._foreach_lerp_(self.targets, self.sources, self.tau)

    def _step(self, name, grads) -> None:
        for key, value in self.params[name].items():
            value.grad = grads[key]
        self.optims[name].step()


class TorchBatchedMatmulUpdate:
    """K DDPG updates as one autograd graph over [K, ...] weight stacks (torch.baddbmm), one fused Adam."""

    def __init__(self, agents):
        self.agents, cfg = agents, agents[0].config
        self.p = {
            name: [
                torch.stack([_tensor(getattr(a, name), layer) for a in agents]).requires_grad_(
                    name in ("actor", "critic")
                )
                for layer in LAYERS
            ]
            for name in DDPG.NETWORKS
        }
        self.optims = {
            name: torch.optim.Adam(self.p[name], lr=lr, fused=True)
            for name, lr in (("actor", cfg.actor_lr), ("critic", cfg.critic_lr))
        }
        self.agent0, self.cfg = agents[0], cfg

    @staticmethod
    def mlp(params, x1, alpha=None, squash=False):
        W1, b1, W2, b2, W3, b3 = params
        h1 = torch.relu(torch.baddbmm(b1.unsqueeze(1), x1, W1.transpose(1, 2)))
        if alpha is not None:
            h1 = torch.cat((h1, alpha), dim=2)
        h2 = torch.relu(torch.baddbmm(b2.unsqueeze(1), h1, W2.transpose(1, 2)))
        out = torch.baddbmm(b3.unsqueeze(1), h2, W3.transpose(1, 2))
        return torch.tanh(out) if squash else out.squeeze(2)

    def update(self) -> None:
        obs, action, reward, next_obs, terminated = stacked_batch(self.agents, self.cfg.batch_size)
        s, s2 = self.agent0.normalize(obs), self.agent0.normalize(next_obs)
        p = self.p
        with torch.no_grad():
            y = reward + self.cfg.gamma * (1.0 - terminated) * self.mlp(
                p["critic_target"], s2, self.mlp(p["actor_target"], s2, squash=True)
            )
        critic_loss = torch.mean((self.mlp(p["critic"], s, action) - y) ** 2, dim=1).sum()
        self.optims["critic"].zero_grad(set_to_none=True)
        critic_loss.backward()
        self.optims["critic"].step()
        actor_loss = -torch.mean(self.mlp(p["critic"], s, self.mlp(p["actor"], s, squash=True)), dim=1).sum()
        for param, g in zip(p["actor"], torch.autograd.grad(actor_loss, p["actor"])):
            param.grad = g
        self.optims["actor"].step()
        with torch.no_grad():
            torch._foreach_lerp_(p["actor_target"] + p["critic_target"], p["actor"] + p["critic"], self.cfg.tau)


def _tensor(net, layer: str) -> torch.Tensor:
    module, kind = layer.split(".")
    return getattr(getattr(net, module), kind).detach().clone()


def filled_agents(filled: DDPG, env, k: int, backend: str) -> list[DDPG]:
    """k agents (seeds 0..k-1) with copies of ``filled``'s replay buffer."""
    config = preset_config("thesis", hidden=filled.config.hidden, warmup=1000, update_backend=backend)
    agents = [accelerate(DDPG.for_env(env, config, seed=seed)) for seed in range(k)]
    for agent in agents:
        agent.replay = copy.deepcopy(filled.replay)
    return agents


def update_costs(env, hidden, k: int, repeats: int) -> dict[str, float]:
    """Microseconds per update of k seeds, for each implementation."""
    filled = filled_agent(env, hidden)
    torch_agents, numpy_agents = filled_agents(filled, env, k, "torch"), filled_agents(filled, env, k, "numpy")
    ways = {
        "loop torch": lambda: [a.update() for a in torch_agents],
        "loop numpy": lambda: [a.update() for a in numpy_agents],
        "torch.func vmap": TorchFuncUpdate(filled_agents(filled, env, k, "torch")).update,
        "torch bmm": TorchBatchedMatmulUpdate(filled_agents(filled, env, k, "torch")).update,
        "numpy batched": BatchedDDPG(filled_agents(filled, env, k, "numpy")).update,
    }
    costs = {}
    for name, fn in ways.items():
        fn()
        costs[name] = cpu_timed(fn, repeats) * 1e6
    return costs


# ---------------------------------------------------------------------- 2. epochs, 3. profile
def cpu_timed(fn, repeats: int) -> float:
    """CPU seconds per call, best of three rounds."""
    best = float("inf")
    for _ in range(3):
        t = time.thread_time()
        for _ in range(repeats):
            fn()
        best = min(best, (time.thread_time() - t) / repeats)
    return best


class Clock:
    """CPU seconds spent in wrapped callables, by label (a wrapper costs about 1 us per call)."""

    def __init__(self):
        self.seconds: dict[str, float] = {}

    def wrap(self, label: str, fn):
        self.seconds.setdefault(label, 0.0)

        def timed_call(*args, **kwargs):
            t = time.thread_time()
            try:
                return fn(*args, **kwargs)
            finally:
                self.seconds[label] += time.thread_time() - t

        return timed_call


def instrument(clock: Clock, labelled_envs, updater) -> None:
    """Time env steps, ATACOM (inside env.step), updates and exploration; envs plain or vectorised."""
    for env, label in labelled_envs:
        env.step = clock.wrap(f"{label} env.step", env.step)
        step = "step_batch" if hasattr(env, "num_envs") else "step"
        setattr(env.controller, step, clock.wrap(f"{label} ATACOM", getattr(env.controller, step)))
    updater.update = clock.wrap("update", updater.update)
    updater.explore = clock.wrap("explore", updater.explore)


def envs_of(runner, trainers) -> list:
    """The envs a plain Trainer or a Lockstep steps, labelled: the vectorised ones where the task has them."""
    if isinstance(runner, Lockstep):
        train = [runner.train_vector] if runner.train_vector is not None else [t.env for t in trainers]
        evaluation = [runner.eval_vector] if runner.eval_vector is not None else [t.eval_env for t in trainers]
    else:
        train, evaluation = [runner.env], [runner.eval_vector if runner.eval_vector is not None else runner.eval_env]
    return [(env, "train") for env in train] + [(env, "eval") for env in evaluation]


def epoch_seconds(
    hidden,
    seeds: int,
    steps: int,
    episodes: int,
    backend: str = "numpy",
    lockstep: bool = True,
    scale: float = 1.0,
    task: str = "circular_track",
):
    """CPU (train s, eval s, parts), wall s: ``steps`` training steps (x ``scale``) + ``episodes`` episodes.

    Training times (and their parts) are scaled by ``scale``, evaluation times are not.
    """
    config = preset_config(
        "thesis", hidden=hidden, warmup=1000, steps_per_epoch=steps, episodes_per_test=episodes, update_backend=backend
    )
    trainers = [Trainer(RunSpec(config, task=task, seed=seed), None, quiet=True) for seed in range(seeds)]
    clock = Clock()
    if lockstep:
        runner = Lockstep(trainers)
        runner.collect(config.warmup, learn=False, desc="")
        instrument(clock, envs_of(runner, trainers), runner.batched)
        collect, evaluate = runner.collect, runner.evaluate
    else:
        (runner,) = trainers
        runner.collect(config.warmup, learn=False, desc="")
        instrument(clock, envs_of(runner, trainers), runner.agent)
        collect, evaluate = runner.collect, runner.evaluate
    wall, t0 = time.perf_counter(), time.thread_time()
    collect(steps, learn=True, desc="")
    t1, wall_train = time.thread_time(), time.perf_counter()
    evaluate()
    parts = {name: value * (scale if not name.startswith("eval") else 1.0) for name, value in clock.seconds.items()}
    wall = (wall_train - wall) * scale + time.perf_counter() - wall_train
    return (t1 - t0) * scale, time.thread_time() - t1, parts, wall


def task_hidden(task: str) -> tuple:
    """[100, 100], the task's Table 5.1 ticket size and [1, 1]; the Circular Track (ticket [1, 1]) adds [9, 9]."""
    if task == "circular_track":
        return HIDDEN
    return (100, 100), tuple(pruning.short_hidden(*default_sparsity(task, True))), (1, 1)


def section_2_and_3(
    task: str, hiddens, k: int, steps: int, episodes: int, backend: str, scale: float, rounds: int
) -> None:
    """Sections 2 and 3 of the module docstring for one task."""
    print(
        f"\n2. {task} thesis epoch: {steps} steps (1 update each, times scaled x{scale:g} to 5,000) + "
        f"{episodes} evaluation episodes"
    )
    print(
        f"{'hidden':>10} {'1 seed torch s':>15} {f'1 seed {backend} s':>15} {f'{k} seeds lockstep s':>20} "
        f"{'ratio':>7} {'target':>7} {f'vs {k} plain runs':>18}   wall s: torch, numpy, lockstep"
    )
    profiles = {}
    for hidden in hiddens:
        *torch_cpu, _, torch_wall = epoch_seconds(
            hidden, 1, steps, episodes, "torch", lockstep=False, scale=scale, task=task
        )
        runs = []
        for _ in range(rounds):  # interleaved, so that both see the same neighbours on the core
            runs.append(
                (
                    epoch_seconds(hidden, 1, steps, episodes, backend, lockstep=False, scale=scale, task=task),
                    epoch_seconds(hidden, k, steps, episodes, backend, scale=scale, task=task),
                )
            )
        *plain, plain_wall = min((run[0] for run in runs), key=lambda r: r[0] + r[1])
        *lock, lock_wall = min((run[1] for run in runs), key=lambda r: r[0] + r[1])
        torch_s, numpy_s, lock_s = sum(torch_cpu), sum(plain[:2]), sum(lock[:2])
        ratio = lock_s / numpy_s
        verdict = "met" if ratio <= TARGET_RATIO else f"missed by {ratio / TARGET_RATIO:.2f}x"
        print(
            f"{list(hidden)!s:>10} {torch_s:>15.2f} {numpy_s:>15.2f} {lock_s:>20.2f} {ratio:>6.2f}x "
            f"{TARGET_RATIO:>6.1f}x {numpy_s * k / lock_s:>10.2f}x faster   {torch_wall:.1f}, "
            f"{plain_wall:.1f}, {lock_wall:.1f}  {verdict}"
        )
        profiles[hidden] = (plain, lock)

    print(f"\n3. where the time goes (seconds per thesis epoch): 1 seed plain {backend} | {k} seeds lockstep")
    print(f"{'hidden':>10} {'part':>26} {'1 seed':>8} {f'{k} seeds':>9} {'x':>6}")
    for hidden, runs in profiles.items():
        parts = {}
        for i, (train_s, eval_s, clock) in enumerate(runs):
            train_env = clock["train env.step"]
            values = {
                "train: env.step": train_env,
                "train: ATACOM in env.step": clock["train ATACOM"],
                "train: update": clock["update"],
                "train: exploration": clock["explore"],
                "train: store, loop": train_s - train_env - clock["update"] - clock["explore"],
                "eval: env.step": clock["eval env.step"],
                "eval: ATACOM in env.step": clock["eval ATACOM"],
                "eval: policy, loop": eval_s - clock["eval env.step"],
                "total": train_s + eval_s,
            }
            for name, value in values.items():
                parts.setdefault(name, [0.0, 0.0])[i] = value
        for name, (one, many) in parts.items():
            print(f"{list(hidden)!s:>10} {name:>26} {one:>8.2f} {many:>9.2f} {many / one if one else 0:>5.1f}x")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--full", action="store_true", help="whole thesis epochs (5,000 steps + 25 episodes)")
    parser.add_argument("--quick", action="store_true", help="a smoke run: 200 steps + 1 episode, few repeats")
    parser.add_argument("--seeds", type=int, default=8, help="K, seeds in lockstep (default %(default)s)")
    parser.add_argument(
        "--update-backend",
        choices=("numpy", "compiled"),
        default="numpy",
        help="section 2's update, for the plain seed and the lockstep seeds (default %(default)s)",
    )
    parser.add_argument(
        "--tasks",
        nargs="+",
        default=["circular_track"],
        choices=sorted(TASK_CLASSES),
        help="section 2's tasks; a task other than the Circular Track adds its Table 5.1 ticket size",
    )
    parser.add_argument(
        "--skip-updates", action="store_true", help="leave out section 1 (the Circular Track's update costs, five ways)"
    )
    parser.add_argument(
        "--rounds",
        type=int,
        default=3,
        help="interleaved repetitions of section 2, the fastest kept (default %(default)s)",
    )
    args = parser.parse_args()
    described = pin_to_one_core()
    torch.set_num_threads(1)
    if args.quick:
        steps, episodes, repeats, args.rounds = 200, 2, 20, 1
    else:
        steps, episodes, repeats = (THESIS_STEPS if args.full else 1000), THESIS_EPISODES, 300
    scale = THESIS_STEPS / steps  # training scaled to 5,000 steps; the evaluation is measured whole
    k = args.seeds
    print(
        f"machine: {described}; torch {torch.__version__}, 1 thread; nice {os.nice(0)}; "
        f"load average at start {os.getloadavg()[0]:.2f}"
    )
    env = tl.make("circular_track", backend="pymunk", csm=True)

    if not args.skip_updates:
        print(
            f"\n1. one DDPG update of K = {k} seeds (batch 64 each: critic + actor + Polyak, replay draws included), us"
        )
        names = ("loop torch", "loop numpy", "torch.func vmap", "torch bmm", "numpy batched")
        print(f"{'hidden':>10} " + " ".join(f"{n:>15}" for n in names) + f" {'1 seed numpy':>13}")
        for hidden in HIDDEN:
            costs = update_costs(env, hidden, k, repeats)
            single = update_costs(env, hidden, 1, repeats)["loop numpy"]
            print(f"{list(hidden)!s:>10} " + " ".join(f"{costs[n]:>15.0f}" for n in names) + f" {single:>13.0f}")

    backend = args.update_backend
    for task in args.tasks:
        section_2_and_3(task, task_hidden(task), k, steps, episodes, backend, scale, args.rounds)
    print(
        f"target (issue 9): {k} seeds in <= {TARGET_RATIO}x the wall time of one seed, for [100, 100] and the "
        f"ticket size; load average at end {os.getloadavg()[0]:.2f}"
    )


if __name__ == "__main__":
    main()
