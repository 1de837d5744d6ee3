"""What a branch costs, side by side: Full [100,100] against tickets [9,9] and [1,1] (issue 9, section 4).

    python benchmarks/branch_costs.py            # thesis epoch: 5,000 steps + 25 episodes per row
    python benchmarks/branch_costs.py --quick    # 500 steps + 3 episodes (a minute or so)

Prints for the Circular Track (pymunk, ATACOM), on one pinned core and one torch thread:
  * actor / critic parameters and FLOPs per forward (trikaya_lite.pruning.parameter_count, flops);
  * microseconds per DDPG update (batch 64) on the torch path and on the numpy path (agents/fast.py);
  * seconds per thesis epoch (training steps + evaluation episodes) with either update path;
  * inference microseconds per step: torch actor (DDPG.act), DDPG.frozen_policy, the numpy export;
  * speed-ups against Full, next to the thesis's Table 5.6 (Full 7.4 min per epoch, Random Short
    2.5 min, LTH ticket 2.6 min: +196 % and +185 %, which the thesis rounds to +197 % / +186 %).
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

for _variable in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ.setdefault(_variable, "1")  # before numpy loads OpenBLAS: one BLAS thread on the pinned core

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import filled_agent, pin_to_one_core, timed

import trikaya_lite as tl
from trikaya_lite import deploy, pruning
from trikaya_lite.experiment import RunSpec, Trainer, preset_config

BRANCHES = (("Full", (100, 100)), ("Ticket", (9, 9)), ("Ticket", (1, 1)))
THESIS_MIN_PER_EPOCH = {"Full": 7.4, "Random Short": 2.5, "LTH ticket": 2.6}  # Table 5.6


def epoch_seconds(hidden, backend: str, steps: int, episodes: int) -> float:
    config = preset_config("thesis", hidden=hidden, warmup=1000, steps_per_epoch=steps, episodes_per_test=episodes,
                           update_backend=backend)
    trainer = Trainer(RunSpec(config), None, quiet=True)
    trainer.collect(config.warmup, learn=False, desc="")
    t = time.perf_counter()
    trainer.collect(steps, learn=True, desc="")
    trainer.evaluate()
    return time.perf_counter() - t


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="500 training steps + 3 episodes per epoch row")
    args = parser.parse_args()
    described = pin_to_one_core()
    torch.set_num_threads(1)
    steps, episodes, updates = (500, 3, 100) if args.quick else (5000, 25, 500)
    print(f"machine: {described}; torch {torch.__version__}, 1 thread; "
          f"load average at start {os.getloadavg()[0]:.2f}")
    env = tl.make("circular_track", backend="pymunk", csm=True)
    obs = np.array([0.5, 0.5, 0.1, -0.1])
    rows, tmp = [], Path(tempfile.mkdtemp())
    for name, hidden in BRANCHES:
        row = {"branch": f"{name} {list(hidden)}"}
        for backend in ("torch", "numpy"):
            agent = filled_agent(env, hidden, backend)
            agent.update()
            row[f"us_update_{backend}"] = timed(agent.update, updates) * 1e6
        row["actor_params"], row["critic_params"] = (pruning.parameter_count(agent.actor),
                                                     pruning.parameter_count(agent.critic))
        row["actor_flops"], row["critic_flops"] = pruning.flops(agent.actor), pruning.flops(agent.critic)
        frozen, exported = agent.frozen_policy(), deploy.load_policy(deploy.export_actor(agent, tmp / "a.npz"))
        row["us_act_torch"] = timed(lambda a=agent: a.act(obs), 3000) * 1e6
        row["us_act_frozen"] = timed(lambda f=frozen: f(obs), 3000) * 1e6
        row["us_act_export"] = timed(lambda f=exported: f(obs), 3000) * 1e6
        for backend in ("torch", "numpy"):
            row[f"epoch_s_{backend}"] = epoch_seconds(hidden, backend, steps, episodes)
        rows.append(row)
        print(f"  measured {row['branch']}", flush=True)

    full = rows[0]
    print(f"\nCircular Track, pymunk, ATACOM; epoch = {steps} training steps (1 update each, batch 64) "
          f"+ {episodes} evaluation episodes")
    print(f"{'branch':<16}{'actor p':>8}{'critic p':>9}{'actor FLOPs':>12}{'critic FLOPs':>13}"
          f"{'us/upd torch':>13}{'us/upd numpy':>13}{'epoch s torch':>14}{'epoch s numpy':>14}")
    for r in rows:
        print(f"{r['branch']:<16}{r['actor_params']:>8}{r['critic_params']:>9}{r['actor_flops']:>12}"
              f"{r['critic_flops']:>13}{r['us_update_torch']:>13.0f}{r['us_update_numpy']:>13.0f}"
              f"{r['epoch_s_torch']:>14.2f}{r['epoch_s_numpy']:>14.2f}")
    print(f"\ninference per step (one observation): {'torch act':>10}{'frozen_policy':>14}{'numpy export':>13} us")
    for r in rows:
        print(f"{r['branch']:<37}{r['us_act_torch']:>10.1f}{r['us_act_frozen']:>14.1f}{r['us_act_export']:>13.1f}")

    print("\nspeed-up against Full (Full / branch; the thesis's epoch ratios from Table 5.6 alongside)")
    print(f"{'branch':<16}{'FLOPs':>8}{'upd torch':>10}{'upd numpy':>10}{'epoch torch':>12}{'epoch numpy':>12}"
          f"{'epoch numpy/Full torch':>23}{'thesis epoch':>13}")
    thesis = THESIS_MIN_PER_EPOCH["Full"] / THESIS_MIN_PER_EPOCH["LTH ticket"]
    for r in rows:
        fl = (full["actor_flops"] + full["critic_flops"]) / (r["actor_flops"] + r["critic_flops"])
        print(f"{r['branch']:<16}{fl:>7.1f}x{full['us_update_torch'] / r['us_update_torch']:>9.2f}x"
              f"{full['us_update_numpy'] / r['us_update_numpy']:>9.2f}x"
              f"{full['epoch_s_torch'] / r['epoch_s_torch']:>11.2f}x{full['epoch_s_numpy'] / r['epoch_s_numpy']:>11.2f}x"
              f"{full['epoch_s_torch'] / r['epoch_s_numpy']:>22.2f}x"
              f"{(1.0 if r is full else thesis):>12.2f}x")
    print(f"thesis, Table 5.6 (MacBook i5): Full {THESIS_MIN_PER_EPOCH['Full']} min/epoch, Random Short "
          f"{THESIS_MIN_PER_EPOCH['Random Short']} min (x{7.4 / 2.5:.2f}), LTH {THESIS_MIN_PER_EPOCH['LTH ticket']} min "
          f"(x{7.4 / 2.6:.2f}); reported as +197 % / +186 %")
    print("numpy path vs torch path, epoch: " + ", ".join(
        f"{r['branch']} x{r['epoch_s_torch'] / r['epoch_s_numpy']:.2f}" for r in rows))
    print(f"load average at end {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
