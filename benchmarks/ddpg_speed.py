"""DDPG speed on one core, side by side: update cost, env steps/s, seconds per thesis epoch.

    python benchmarks/ddpg_speed.py            # full run (a few minutes)
    python benchmarks/ddpg_speed.py --quick    # a smoke run (seconds)
    python benchmarks/ddpg_speed.py --update-backends auto   # the default update only

Prints, in one process and with ``torch.set_num_threads(1)``, for each ``--update-backends`` side by side
(default: torch, the reference, and auto, the default of training, pipelines and sweeps):
  * microseconds per DDPG update (batch 64: critic + actor step + Polyak) for hidden [100,100],
    [9,9], [1,1], with parameter counts;
  * the same for TD3's options (twin critics, target noise, policy delay 2) on numpy and torch, [100, 100];
  * environment steps per second end to end (Circular Track, pymunk, ATACOM) for a zero action,
    for evaluation (frozen deterministic policy) and for training (noisy action + store + update);
  * seconds per ``thesis`` epoch: 5,000 training steps + 25 evaluation episodes (the thesis reports
    7.4 min per epoch for the full agent, Table 5.6; target here <= 15 s), as wall time and as this
    process's CPU time (on a loaded machine the wall time also counts the waiting).
"""

from __future__ import annotations

import argparse
import platform
import time

import numpy as np
import torch
from _common import filled_agent, timed

import trikaya_lite as tl
from trikaya_lite.experiment import RunSpec, Trainer, preset_config

HIDDEN = ((100, 100), (9, 9), (1, 1))


def machine() -> str:
    model = platform.processor() or "unknown CPU"
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import os

    return f"{model}, {os.cpu_count()} logical cores, torch {torch.__version__}, {torch.get_num_threads()} thread"


def env_steps_per_second(env, policy, steps: int) -> float:
    obs, _ = env.reset(seed=1)
    t = time.perf_counter()
    for _ in range(steps):
        obs, _, terminated, truncated, _ = env.step(policy(obs))
        if terminated or truncated:
            obs, _ = env.reset()
    return steps / (time.perf_counter() - t)


def thesis_epoch_seconds(hidden, steps: int, episodes: int, backend: str) -> tuple[float, float, float, float]:
    """(train s, eval s, epoch s, epoch CPU s) of one thesis epoch on ``backend``."""
    config = preset_config(
        "thesis", hidden=hidden, warmup=1000, steps_per_epoch=steps, episodes_per_test=episodes, update_backend=backend
    )
    trainer = Trainer(RunSpec(config), None, quiet=True)
    trainer.collect(config.warmup, learn=False, desc="")
    t0, c0 = time.perf_counter(), time.process_time()
    trainer.collect(steps, learn=True, desc="")
    t1 = time.perf_counter()
    trainer.evaluate()
    t2, c2 = time.perf_counter(), time.process_time()
    return t1 - t0, t2 - t1, t2 - t0, c2 - c0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="small repeat counts (a smoke test)")
    parser.add_argument(
        "--update-backends",
        nargs="+",
        choices=("torch", "numpy", "compiled", "auto"),
        default=("torch", "auto"),
        help="updates to time side by side (default: torch auto)",
    )
    args = parser.parse_args()
    backends = tuple(args.update_backends)
    torch.set_num_threads(1)
    updates, steps, epoch_steps, episodes = (50, 1000, 500, 2) if args.quick else (500, 10_000, 5000, 25)
    print(f"machine: {machine()}")
    env = tl.make("circular_track", backend="pymunk", csm=True)

    print("\nDDPG update, batch 64 (critic + actor + Polyak), one thread")
    print(
        f"{'hidden':>10} {'actor params':>13} {'critic params':>14}"
        + "".join(f"{'us/update ' + b:>20}" for b in backends)
        + f" {'us/act':>8} {'us/act frozen':>14}"
    )
    obs = np.array([0.5, 0.5, 0.1, -0.1])
    for hidden in HIDDEN:
        per_update = {}
        for backend in backends:
            agent = filled_agent(env, hidden, backend)
            agent.update()  # a compiled kernel compiles (or loads its cache) here, untimed
            per_update[backend] = timed(agent.update, updates) * 1e6
        per_act = timed(lambda: agent.act(obs), 2000) * 1e6
        frozen = agent.frozen_policy()
        per_frozen = timed(lambda: frozen(obs), 2000) * 1e6
        print(
            f"{str(list(hidden)):>10} {agent.actor.parameter_count():>13} {agent.critic.parameter_count():>14}"
            + "".join(f"{per_update[b]:>20.0f}" for b in backends)
            + f" {per_act:>8.1f} {per_frozen:>14.1f}"
        )

    print("\nTD3's options (twin critics, target noise 0.2, policy delay 2) against DDPG, [100, 100], us per update")
    td3 = {"twin_critics": True, "target_noise": 0.2, "policy_delay": 2}
    row = {}
    for label, backend, options in (
        ("DDPG numpy", "numpy", {}),
        ("TD3 numpy", "numpy", td3),
        ("DDPG torch", "torch", {}),
        ("TD3 torch", "torch", td3),
    ):
        agent = filled_agent(env, (100, 100), backend, **options)
        agent.update()
        row[label] = timed(agent.update, updates) * 1e6
    print("".join(f"{label:>14}: {us:6.0f}" for label, us in row.items()))
    print(
        f"TD3 numpy / DDPG numpy: {row['TD3 numpy'] / row['DDPG numpy']:.2f}; TD3 torch / TD3 numpy: "
        f"{row['TD3 torch'] / row['TD3 numpy']:.2f}"
    )

    print("\nenvironment steps per second, Circular Track, pymunk, ATACOM")
    agent = filled_agent(env, (100, 100))
    zero = np.zeros(env.action_space.shape)
    frozen = agent.frozen_policy()
    rates = {
        "env alone (zero action)": env_steps_per_second(env, lambda o: zero, steps),
        "evaluation ([100,100] frozen policy)": env_steps_per_second(env, frozen, steps),
    }
    for backend in backends:
        trainer = Trainer(RunSpec(preset_config("thesis", warmup=1000, update_backend=backend)), None, quiet=True)
        trainer.collect(1000, learn=False, desc="")
        t = time.perf_counter()
        trainer.collect(epoch_steps // 5, learn=True, desc="")
        seconds = time.perf_counter() - t
        rates[f"training ([100,100] {backend}: explore + store + update)"] = (epoch_steps // 5) / seconds
    for name, rate in rates.items():
        print(f"{name:>48}: {rate:9.0f} steps/s")

    print(f"\nseconds per thesis epoch ({epoch_steps} training steps + {episodes} evaluation episodes)")
    print(f"{'hidden':>10} {'update':>9} {'train s':>8} {'eval s':>7} {'epoch s':>8} {'epoch CPU s':>12}")
    for hidden in HIDDEN:
        for backend in backends:
            train_s, eval_s, total, cpu = thesis_epoch_seconds(hidden, epoch_steps, episodes, backend)
            print(
                f"{str(list(hidden)):>10} {backend:>9} {train_s:>8.1f} {eval_s:>7.1f} {total:>8.1f} {cpu:>12.1f}",
                flush=True,
            )
    print("thesis (Table 5.6, MacBook i5): 7.4 min per epoch for [100,100]; target here <= 15 s")


if __name__ == "__main__":
    main()
