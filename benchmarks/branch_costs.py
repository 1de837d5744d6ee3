"""What a branch costs, side by side for every task: Full [100, 100] against its Table 5.1 ticket (issue 9, section 4).

    python benchmarks/branch_costs.py                          # thesis epoch: 5,000 steps + 25 episodes per row
    python benchmarks/branch_costs.py --quick                  # 500 steps + 3 episodes (a smoke run)
    python benchmarks/branch_costs.py --tasks planar_hit       # one task (or several)
    python benchmarks/branch_costs.py --critic kept            # only the ticket the pipeline trains by default

Prints for circular_track, planar_hit, planar_defend and iiwa_hit (pymunk, ATACOM), on one pinned
core with one torch thread and one BLAS thread:
  * actor / critic parameters and FLOPs per forward (trikaya_lite.pruning.parameter_count, flops);
  * microseconds per DDPG update (batch 64) on the torch path and on the numpy path (fast/numpy_update.py);
  * seconds per thesis epoch (training steps + evaluation episodes, through ``Trainer``, after an untimed
    1,000-step warm-up) with either path. An episode lasts each task's ``horizon`` (the header prints it);
    ``Trainer.evaluate`` runs the Circular Track's episodes side by side in the vectorised env
    (fast/vector.py) and the other tasks' episode by episode, as every training run does;
  * inference microseconds per step: torch actor (DDPG.act), DDPG.frozen_policy, the numpy export;
  * the ratios against Full, next to the thesis's Full/Ticket and Full/Random-Short epoch ratios
    (``trikaya_lite.experiment.thesis_numbers.THESIS``: Tables 5.6, 5.8, 5.10, 5.12).

The ticket's hidden sizes come from the pipeline's own rule: zeta of Table 5.1
(``pipeline.default_sparsity``) turned into surviving units per layer by ``pruning.short_hidden``
(Algorithm 4.5 line 2; OSMP and IMP stop at the same floor, ``pruning.prune_round``). One row stands
for both the Ticket and Random Short: the ticket is sliced to a dense network of its size (Eq. 4.11)
and Random Short is a dense network of the same size with fresh weights (Algorithm 4.5), so the two
run the same arithmetic on the same shapes; only the weights' values differ, and they do not change
what a step costs. Measuring the shape twice would only show the machine's noise.

What the pipeline does to the critic is a choice (``PipelineSpec.prune_critic``, CLI ``--prune-critic``):
by default only the actor is pruned and the ticket's critic stays [100, 100]. ``--critic both`` (the
default here) prints a row for that ticket and one for a ticket whose critic is cut to the same size.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import torch
from _common import filled_agent, pin_to_one_core, timed

import trikaya_lite as tl
from trikaya_lite import deploy, pruning
from trikaya_lite.fast.numpy_update import single_threaded_blas
from trikaya_lite.experiment import RunSpec, Trainer, preset_config
from trikaya_lite.experiment.pipeline import TABLE_5_1, PipelineSpec, default_sparsity
from trikaya_lite.experiment.thesis_numbers import THESIS
from trikaya_lite.tasks import TASKS as TASK_CLASSES
from trikaya_lite.fast.vector import supports_vector

TASKS = tuple(TABLE_5_1)
BACKEND, CSM = "pymunk", True
CRITIC_CHOICES = {"kept": (False,), "pruned": (True,), "both": (False, True)}


def branches(task: str, critic: str) -> list[tuple[str, tuple, tuple]]:
    """(label, actor hidden, critic hidden) of Full and of the Table 5.1 ticket (= Random Short) of ``task``."""
    full, zeta = default_sparsity(task, CSM)
    ticket = pruning.short_hidden(full, zeta)
    reduction = [round(100 * (1 - t / f)) for t, f in zip(ticket, full)]
    if reduction != [THESIS[task]["size_reduction"]] * 2:  # Table 5.1's "layer size reduction (%)" column
        raise ValueError(
            f"{task}: ticket {list(ticket)} of {list(full)} is a {reduction} % reduction, "
            f"Table 5.1 says {THESIS[task]['size_reduction']} %"
        )
    rows = [("Full", full, full)]
    for prune_critic in CRITIC_CHOICES[critic]:
        rows.append(("Ticket = Random Short", ticket, ticket if prune_critic else full))
    return rows


def epoch_seconds(task: str, hidden, critic_hidden, backend: str, steps: int, episodes: int) -> tuple[float, float]:
    """(training s, evaluation s) of one epoch after a 1,000-step warm-up, as ``Trainer.run_epoch`` runs it."""
    config = preset_config(
        "thesis",
        hidden=hidden,
        critic_hidden=critic_hidden,
        warmup=1000,
        steps_per_epoch=steps,
        episodes_per_test=episodes,
        update_backend=backend,
    )
    trainer = Trainer(RunSpec(config, task=task, backend=BACKEND, csm=CSM), None, quiet=True)
    trainer.collect(config.warmup, learn=False, desc="")
    t0 = time.perf_counter()
    trainer.collect(steps, learn=True, desc="")
    t1 = time.perf_counter()
    trainer.evaluate()
    return t1 - t0, time.perf_counter() - t1


def measure(
    task: str,
    env,
    label: str,
    hidden,
    critic_hidden,
    steps: int,
    episodes: int,
    updates: int,
    tmp: Path,
    inference: bool = True,
) -> dict:
    """Every cost of one branch of one task (see the module docstring); inference only if asked (actor only)."""
    row = {"task": task, "branch": label, "actor": list(hidden), "critic": list(critic_hidden)}
    for backend in ("torch", "numpy"):
        agent = filled_agent(env, hidden, backend, critic_hidden=critic_hidden)
        agent.update()
        row[f"us_update_{backend}"] = timed(agent.update, updates) * 1e6
    row["actor_params"], row["critic_params"] = (
        pruning.parameter_count(agent.actor),
        pruning.parameter_count(agent.critic),
    )
    row["actor_flops"], row["critic_flops"] = pruning.flops(agent.actor), pruning.flops(agent.critic)
    if inference:
        row.update(inference_us(agent, env, tmp))
    for backend in ("torch", "numpy"):
        train_s, eval_s = epoch_seconds(task, hidden, critic_hidden, backend, steps, episodes)
        row[f"epoch_s_{backend}"], row[f"eval_s_{backend}"] = train_s + eval_s, eval_s
    return row


def inference_us(agent, env, tmp: Path) -> dict:
    """Microseconds per observation: torch actor, frozen_policy, the numpy export (the critic plays no part)."""
    obs = env.reset(seed=1)[0]
    frozen, exported = agent.frozen_policy(), deploy.load_policy(deploy.export_actor(agent, tmp / "a.npz"))
    return {
        "us_act_torch": timed(lambda: agent.act(obs), 3000) * 1e6,
        "us_act_frozen": timed(lambda: frozen(obs), 3000) * 1e6,
        "us_act_export": timed(lambda: exported(obs), 3000) * 1e6,
    }


def _name(r: dict) -> str:
    return f"{r['task']:<15}{r['branch']:<22}{r['actor']!s:<11}{r['critic']!s:<11}"


NAME_HEADER = f"{'task':<15}{'branch':<22}{'actor':<11}{'critic':<11}"


def print_tables(rows: list[dict], steps: int, episodes: int) -> None:
    print(
        f"\nepoch = {steps} training steps (1 update each, batch 64) + {episodes} evaluation episodes; pymunk, ATACOM"
    )
    print(f"\nsizes\n{NAME_HEADER}{'zeta':>6}{'actor p':>9}{'critic p':>9}{'actor FLOPs':>12}{'critic FLOPs':>13}")
    for r in rows:
        zeta = "" if r["branch"] == "Full" else f"{TABLE_5_1[r['task']]:.2f}"
        print(
            f"{_name(r)}{zeta:>6}{r['actor_params']:>9}{r['critic_params']:>9}{r['actor_flops']:>12}"
            f"{r['critic_flops']:>13}"
        )

    print(
        f"\ntraining cost (eval s: the evaluation part of the numpy-path epoch)\n"
        f"{NAME_HEADER}{'us/upd torch':>13}{'us/upd numpy':>13}{'epoch s torch':>14}{'epoch s numpy':>14}"
        f"{'eval s':>11}"
    )
    for r in rows:
        print(
            f"{_name(r)}{r['us_update_torch']:>13.0f}{r['us_update_numpy']:>13.0f}{r['epoch_s_torch']:>14.2f}"
            f"{r['epoch_s_numpy']:>14.2f}{r['eval_s_numpy']:>11.2f}"
        )

    print(
        f"\ninference per step, one observation (us): the actor alone, so once per task and actor shape\n"
        f"{NAME_HEADER}{'torch act':>10}{'frozen_policy':>14}{'numpy export':>13}"
    )
    for r in (r for r in rows if "us_act_torch" in r):
        print(f"{_name(r)}{r['us_act_torch']:>10.1f}{r['us_act_frozen']:>14.1f}{r['us_act_export']:>13.1f}")

    print(
        "\nspeed-up against Full (Full / branch, same task); thesis: Full / Ticket and Full / Random Short "
        "minutes per epoch"
    )
    print(
        f"{NAME_HEADER}{'FLOPs':>8}{'upd torch':>10}{'upd numpy':>10}{'ep torch':>9}{'ep numpy':>9}"
        f"{'ep numpy/Full torch':>20}{'thesis Ticket':>14}{'thesis Short':>13}"
    )
    full = {r["task"]: r for r in rows if r["branch"] == "Full"}
    for r in rows:
        f, minutes = full[r["task"]], THESIS[r["task"]]["minutes_per_epoch"]
        flops = (f["actor_flops"] + f["critic_flops"]) / (r["actor_flops"] + r["critic_flops"])
        thesis = (
            (1.0, 1.0) if r is f else (minutes["full"] / minutes["ticket"], minutes["full"] / minutes["random_short"])
        )
        print(
            f"{_name(r)}{flops:>7.1f}x{f['us_update_torch'] / r['us_update_torch']:>9.2f}x"
            f"{f['us_update_numpy'] / r['us_update_numpy']:>9.2f}x{f['epoch_s_torch'] / r['epoch_s_torch']:>8.2f}x"
            f"{f['epoch_s_numpy'] / r['epoch_s_numpy']:>8.2f}x{f['epoch_s_torch'] / r['epoch_s_numpy']:>19.2f}x"
            f"{thesis[0]:>13.2f}x{thesis[1]:>12.2f}x"
        )

    print("\nthe thesis's numbers (MacBook i5, minutes per epoch; reported speed-ups)")
    for task in full:
        t = THESIS[task]
        m, s = t["minutes_per_epoch"], t["speed_up"]
        print(
            f"  {task:<15}Full {m['full']} min, Ticket {m['ticket']} min (+{s['ticket']} %), Random Short "
            f"{m['random_short']} min (+{s['random_short']} %)  [{t['where']}]"
        )


def describe_tasks(tasks, episodes: int) -> None:
    """Per task: episode length and how ``Trainer.evaluate`` runs the evaluation episodes."""
    for task in tasks:
        definition = TASK_CLASSES[task]()
        side_by_side = episodes >= 2 and supports_vector(definition, BACKEND)
        how = "side by side in the vectorised env (fast/vector.py)" if side_by_side else "episode by episode"
        full, zeta = default_sparsity(task, CSM)
        horizon, dt = definition.horizon, definition.dt
        print(
            f"  {task:<15}horizon {horizon} steps ({horizon * dt:g} s at dt {dt:g}); "
            f"evaluation {how}; zeta {zeta} -> ticket {list(pruning.short_hidden(full, zeta))} "
            f"of {list(full)}"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="500 training steps + 3 episodes per epoch row")
    parser.add_argument("--tasks", nargs="+", choices=TASKS, default=list(TASKS), help="default: all four")
    parser.add_argument(
        "--critic",
        choices=sorted(CRITIC_CHOICES),
        default="both",
        help=f"the ticket's critic: kept at full size (the pipeline's default, prune_critic="
        f"{PipelineSpec.prune_critic}), pruned to the ticket's size, or both rows",
    )
    args = parser.parse_args()
    described = pin_to_one_core()
    torch.set_num_threads(1)
    blas = "1 BLAS thread" if single_threaded_blas() else "no BLAS pool found to limit"
    steps, episodes, updates = (500, 3, 100) if args.quick else (5000, 25, 500)
    started = time.perf_counter()
    print(
        f"machine: {described}; torch {torch.__version__}, 1 thread, {blas}; "
        f"load average at start {os.getloadavg()[0]:.2f}"
    )
    describe_tasks(args.tasks, episodes)
    rows, tmp = [], Path(tempfile.mkdtemp())
    for task in args.tasks:
        env = tl.make(task, backend=BACKEND, csm=CSM)
        for label, hidden, critic_hidden in branches(task, args.critic):
            t = time.perf_counter()
            new_actor = all(r["task"] != task or r["actor"] != list(hidden) for r in rows)
            rows.append(measure(task, env, label, hidden, critic_hidden, steps, episodes, updates, tmp, new_actor))
            print(f"  measured {_name(rows[-1]).rstrip()} ({time.perf_counter() - t:.0f} s)", flush=True)
    print_tables(rows, steps, episodes)
    print(f"load average at end {os.getloadavg()[0]:.2f}; wall time {time.perf_counter() - started:.0f} s")


if __name__ == "__main__":
    main()
