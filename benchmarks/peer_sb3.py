"""Peer check: Stable-Baselines3's TD3 and SAC beside this project's DDPG, same envs, budgets and start states.

    python benchmarks/peer_sb3.py --tasks planar_hit planar_defend iiwa_hit --seeds 11 --out runs.jsonl
    python benchmarks/peer_sb3.py --report runs.jsonl other.jsonl      # the table of earlier runs, no training
    python benchmarks/peer_sb3.py --test --tasks planar_hit             # tiny budget, end to end (seconds)

Needs ``stable-baselines3`` (environment.txt). The budget is the project's preset, taken by name (``--preset``,
default classroom): W warm-up env steps of uniform random actions, then E epochs of S env steps, one update after
each: W + E*S env steps and E*S updates. SB3 gets the same: ``learning_starts=W`` (uniform random actions, no
updates) and W + E*S env steps with its ``train_freq=1, gradient_steps=1``, run as E calls of ``learn`` of S steps
each (the first with the W in front), which continue the same episode and replay buffer. Everything else is SB3's
default (TD3: no exploration noise, as ``action_noise=None``; ``--td3-noise SIGMA`` adds SB3's Gaussian noise), on
SB3's ``MlpPolicy`` and the raw observations; this project's DDPG runs the preset through
:class:`trikaya_lite.experiment.Trainer`, in the same process, on the same task, engine and CSM setting.

Scored alike for every algorithm by :func:`trikaya_lite.experiment.evaluate` (deterministic policy, the task's gamma):

* after every epoch, J on the training evaluation's start states (``reset(seed=12345 + i)``, the preset's
  ``episodes_per_test``): the per-epoch curve and the best epoch J (this project's own log column J);
* after each of the last five epochs, J on held-out start states ``reset(seed=HELDOUT + i)`` (default 30 states
  from 424242, the protocol of issue 32's first peer check; not the hockey protocol's final-check states):
  **score** = the mean of those five J, **last** = the last one, **steady** = score / best epoch J.

Wall time is the training alone (env steps and updates, evaluations excluded), with µs per env step and the CPU share
the process got; the machine, its load average and the commit are printed with the table. ``--steps N`` replaces
E*S by N (E = N / S). Records are appended to ``--out`` (JSON lines) as each run ends, so a long run keeps what it
finished and several runs (e.g. one per task, in parallel) merge with ``--report``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

from _common import machine

import numpy as np

ALGOS = ("ddpg", "sb3-td3", "sb3-sac", "sb3-ddpg")  # ddpg: this project's (trikaya_lite.agents.DDPG)
HOCKEY = ("planar_hit", "planar_defend", "iiwa_hit")
TRAIN_EVAL_SEED = 12345  # RunSpec.eval_seed's default: the states training's own evaluation uses
LAST = 5  # the score averages the last five epochs' agents


def budget(preset: str, steps: int | None) -> dict:
    """The env-step budget of the project's preset ``preset`` (DDPG's config): warm-up, epochs, steps per epoch."""
    from trikaya_lite.experiment.train import config_for

    config = config_for("ddpg", preset)
    epochs, per_epoch = config.epochs, config.steps_per_epoch
    if steps is not None:
        if steps < per_epoch or steps % per_epoch:
            raise ValueError(
                f"--steps must be a positive multiple of preset {preset!r}'s steps_per_epoch {per_epoch}, got {steps}"
            )
        epochs = steps // per_epoch
    return {
        "preset": preset,
        "warmup": config.warmup,
        "epochs": epochs,
        "steps_per_epoch": per_epoch,
        "episodes_per_test": config.episodes_per_test,
    }


class Scorer:
    """The evaluations every algorithm gets (the module docstring): per-epoch J and the last epochs' held-out J."""

    def __init__(
        self,
        task: str,
        backend: str,
        csm: bool,
        plan: dict,
        heldout_seed: int,
        heldout_episodes: int,
        label: str = "",
        env_options: dict | None = None,
    ):
        import trikaya_lite as tl

        self.label = label
        self.env = tl.make(task, backend=backend, csm=csm, **(env_options or {}))
        self.plan, self.heldout_seed, self.heldout_episodes = plan, heldout_seed, heldout_episodes
        self.curve: list[float] = []
        self.heldout: list[float] = []

    def after_epoch(self, epoch: int, policy) -> None:
        from trikaya_lite.experiment import evaluate

        self.curve.append(evaluate(self.env, policy, self.plan["episodes_per_test"], seed=TRAIN_EVAL_SEED).J)
        if epoch > self.plan["epochs"] - LAST:
            self.heldout.append(evaluate(self.env, policy, self.heldout_episodes, seed=self.heldout_seed).J)
        held = f", held-out J {self.heldout[-1]:.1f}" if epoch > self.plan["epochs"] - LAST else ""
        print(f"  {self.label} epoch {epoch}: J {self.curve[-1]:.1f}{held}", file=sys.stderr, flush=True)

    def summary(self) -> dict:
        best = int(np.argmax(self.curve))
        score = float(np.mean(self.heldout))
        return {
            "score": score,
            "last": self.heldout[-1],
            "best_epoch_J": self.curve[best],
            "best_epoch": best + 1,
            "steady": score / self.curve[best] if self.curve[best] > 0 else float("nan"),
            "curve": self.curve,
            "heldout_J": self.heldout,
        }


class Clock:
    """Training wall and CPU time, accumulated over the intervals between evaluations."""

    def __init__(self):
        import psutil

        self.process, self.wall, self.cpu = psutil.Process(), 0.0, 0.0

    def __enter__(self):
        times = self.process.cpu_times()
        self._t, self._cpu = time.perf_counter(), times.user + times.system
        return self

    def __exit__(self, *exc):
        times = self.process.cpu_times()
        self.wall += time.perf_counter() - self._t
        self.cpu += times.user + times.system - self._cpu


def run_ddpg(
    task: str,
    backend: str,
    csm: bool,
    seed: int,
    plan: dict,
    scorer: Scorer,
    update_backend: str | None,
    env_options: dict | None = None,
):
    """This project's DDPG: the preset's config through ``Trainer`` (Algorithm 4.1), scored by ``scorer``.

    Of the env options only ``atacom_rate`` reaches training (it is a :class:`RunSpec` field); others are refused.
    """
    from trikaya_lite.experiment import RunSpec, Trainer
    from trikaya_lite.experiment.train import config_for, learn_phase

    options = dict(env_options or {})
    atacom_rate = options.pop("atacom_rate", "control")
    if options:
        raise ValueError(f"ddpg takes only atacom_rate of the --env options, got {sorted(options)}")
    config = config_for("ddpg", plan["preset"], epochs=plan["epochs"], update_backend=update_backend)
    spec = RunSpec(config, task, backend, csm, seed, atacom_rate=atacom_rate)
    trainer = Trainer(spec, out=None, quiet=True)
    clock = Clock()
    for epoch in range(plan["epochs"] + 1):
        with clock:
            learn_phase(trainer, epoch, config)
        if epoch > 0:
            scorer.after_epoch(epoch, trainer.agent.frozen_policy())
    return clock, trainer.env_steps, trainer.agent.updates


def run_sb3(
    algo: str,
    task: str,
    backend: str,
    csm: bool,
    seed: int,
    plan: dict,
    scorer: Scorer,
    td3_noise: float | None,
    env_options: dict | None = None,
    network: str = "sb3",
):
    """SB3's ``algo`` with its defaults on the same env and budget: E ``learn`` calls of S steps (W in front).

    ``network="ddpg"`` gives SB3 this project's hidden layers and batch size (Table 5.2: [100, 100], 64) instead of
    its own ([400, 300] and 256 for TD3, [256, 256] and 256 for SAC), all else SB3's default: the same function
    class and data per update, and ~10x less arithmetic per update.
    """
    import stable_baselines3 as sb3
    from stable_baselines3.common.noise import NormalActionNoise

    import trikaya_lite as tl

    env = tl.make(task, backend=backend, csm=csm, **(env_options or {}))
    kwargs = {"learning_starts": plan["warmup"], "seed": seed, "device": "cpu"}
    if network == "ddpg":
        from trikaya_lite.experiment.train import config_for

        config = config_for("ddpg", plan["preset"])
        kwargs |= {"batch_size": config.batch_size, "policy_kwargs": {"net_arch": list(config.hidden)}}
    if algo == "sb3-td3" and td3_noise is not None:
        k = env.action_space.shape[0]
        kwargs["action_noise"] = NormalActionNoise(np.zeros(k), td3_noise * np.ones(k))
    model = {"sb3-td3": sb3.TD3, "sb3-sac": sb3.SAC, "sb3-ddpg": sb3.DDPG}[algo]("MlpPolicy", env, **kwargs)

    def policy(obs):
        return model.predict(obs, deterministic=True)[0]

    clock = Clock()
    for epoch in range(1, plan["epochs"] + 1):
        with clock:
            model.learn(plan["steps_per_epoch"] + (plan["warmup"] if epoch == 1 else 0), reset_num_timesteps=epoch == 1)
        scorer.after_epoch(epoch, policy)
    return clock, model.num_timesteps, model._n_updates


def scripted(
    task: str, backend: str, csm: bool, heldout_seed: int, episodes: int, env_options: dict | None = None
) -> dict:
    """J of the task's reference policies on the held-out start states."""
    import trikaya_lite as tl
    from trikaya_lite.experiment import evaluate

    env = tl.make(task, backend=backend, csm=csm, **(env_options or {}))
    return {
        name: evaluate(env, policy, episodes, seed=heldout_seed).J
        for name, policy in env.unwrapped.task.reference_policies(env).items()
    }


def one_run(algo: str, task: str, seed: int, plan: dict, args) -> dict:
    scorer = Scorer(
        task,
        args.backend,
        args.csm,
        plan,
        args.heldout_seed,
        args.heldout_episodes,
        label=f"{task} {algo} seed {seed}",
        env_options=args.env,
    )
    load = os.getloadavg()
    if algo == "ddpg":
        clock, env_steps, updates = run_ddpg(
            task, args.backend, args.csm, seed, plan, scorer, args.ddpg_update_backend, args.env
        )
    else:
        clock, env_steps, updates = run_sb3(
            algo, task, args.backend, args.csm, seed, plan, scorer, args.td3_noise, args.env, args.sb3_network
        )
    return {
        "task": task,
        "algo": algo,
        "seed": seed,
        "backend": args.backend,
        "csm": args.csm,
        "env": args.env,
        **plan,
        "heldout_seed": args.heldout_seed,
        "heldout_episodes": args.heldout_episodes,
        "td3_noise": args.td3_noise if algo == "sb3-td3" else None,
        "sb3_network": args.sb3_network if algo != "ddpg" else None,
        "ddpg_update_backend": args.ddpg_update_backend if algo == "ddpg" else None,
        "env_steps": int(env_steps),
        "updates": int(updates),
        "train_s": clock.wall,
        "us_per_step": 1e6 * clock.wall / env_steps,
        "cpu_us_per_step": 1e6 * clock.cpu / env_steps,
        "cpu_share": clock.cpu / clock.wall,
        "load_before": load[0],
        "load_after": os.getloadavg()[0],
        **scorer.summary(),
    }


def context() -> dict:
    """Machine, commit and torch/SB3 versions the records were measured with."""
    import torch

    try:
        commit = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"],
            capture_output=True,
            text=True,
            cwd=Path(__file__).parent,
            check=True,
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            cwd=Path(__file__).parent,
            check=True,
        ).stdout.strip()
        commit += " (uncommitted changes)" if dirty else ""
    except (OSError, subprocess.CalledProcessError):
        commit = "unknown"
    try:
        import stable_baselines3

        sb3 = stable_baselines3.__version__
    except ImportError:
        sb3 = "not installed"
    return {
        "machine": machine(),
        "commit": commit,
        "torch": torch.__version__,
        "sb3": sb3,
        "torch_threads": torch.get_num_threads(),
    }


def table(records: list[dict]) -> str:
    """Markdown: one row per (task, algorithm), per-seed scores, their median, and the costs."""
    lines = [
        (
            "| task | algorithm | seeds | score per seed (mean J, last 5 epochs, held-out) | median score "
            "| last J | best epoch J | steady | train s | µs / env step (wall, CPU) | CPU share |"
        ),
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    groups: dict[tuple, list[dict]] = {}
    for r in records:
        groups.setdefault((r["task"], r["algo"], r.get("sb3_network")), []).append(r)
    order = {a: i for i, a in enumerate(ALGOS)}
    for (task, algo, _), rows in sorted(
        groups.items(), key=lambda kv: (kv[0][0], order.get(kv[0][1], 99), kv[0][2] or "")
    ):
        rows = sorted(rows, key=lambda r: r["seed"])
        name = algo + (f" (noise {rows[0]['td3_noise']})" if rows[0].get("td3_noise") else "")
        name += " (DDPG's network and batch)" if rows[0].get("sb3_network") == "ddpg" else ""
        steps = rows[0]["epochs"] * rows[0]["steps_per_epoch"]

        def each(key, fmt="{:.1f}", rows=rows):
            return " / ".join(fmt.format(r[key]) for r in rows)

        costs = " / ".join(f"{r['us_per_step']:.0f}, {r['cpu_us_per_step']:.0f}" for r in rows)
        lines.append(
            f"| {task} ({steps:,} steps) | {name} | {' '.join(str(r['seed']) for r in rows)} "
            f"| {each('score')} | {np.median([r['score'] for r in rows]):.1f} | {each('last')} "
            f"| {each('best_epoch_J')} | {each('steady', '{:.2f}')} | {each('train_s', '{:.0f}')} "
            f"| {costs} "
            f"| {each('cpu_share', '{:.0%}')} |"
        )
    return "\n".join(lines)


def report(records: list[dict], refs: dict, info: dict) -> str:
    loads = [r[k] for r in records for k in ("load_before", "load_after")]
    out = [table(records), ""]
    for task, ref in sorted(refs.items()):
        out.append(
            f"reference policies on the same held-out states, {task}: "
            + ", ".join(f"{name} {J:.1f}" for name, J in ref.items())
        )
    for task in sorted({r["task"] for r in records}):
        r = next(r for r in records if r["task"] == task)  # check_comparable: one setup per task
        out.append(
            f"budget, {task}: preset {r['preset']!r}, warm-up {r['warmup']} + {r['epochs']} x {r['steps_per_epoch']} "
            f"env steps; held-out states reset(seed={r['heldout_seed']} + i), i < {r['heldout_episodes']}; "
            f"{r['backend']}, CSM {'on' if r['csm'] else 'off'}, env options {json.dumps(r.get('env') or {})}"
        )
    out.append(
        f"machine: {info.get('machine')}; load average (1 min) during the runs "
        f"{min(loads, default=float('nan')):.1f}-{max(loads, default=float('nan')):.1f}; commit "
        f"{info.get('commit')}; torch {info.get('torch')} ({info.get('torch_threads')} thread), "
        f"SB3 {info.get('sb3')}"
    )
    return "\n".join(out)


def hockey_records(folders) -> list[dict]:
    """This project's DDPG runs kept by ``benchmarks/learning_hockey/final_check.py`` as peer records.

    Each ``<task>_s<seed>/`` of a records folder (e.g. ``records/preset``) holds the run's run.json, options,
    log and its score on the hockey protocol's held-out states (``heldout.yaml``): the same score as this
    script's (mean J of the last five epochs' agents), so SB3 run with ``--heldout-seed`` and
    ``--heldout-episodes`` of that protocol, the same seeds, ``--steps`` and ``--env`` sits beside them without
    training DDPG again. Training time is the log's ``train_time_s`` (evaluations excluded, as here).
    """
    import yaml

    protocol = yaml.safe_load((Path(__file__).parent / "learning_hockey" / "heldout.yaml").read_text())
    records = []
    for folder in folders:
        runs = sorted(Path(folder).glob("*_s*/score_heldout.json"))
        if not runs:
            raise ValueError(f"{folder}: no <task>_s<seed>/score_heldout.json (a final_check.py records folder?)")
        for path in runs:
            run = path.parent
            spec = json.loads((run / "run.json").read_text())
            options = json.loads((run / "options.json").read_text())
            score = json.loads(path.read_text())
            log = [json.loads(line) for line in (run / "log.jsonl").read_text().splitlines() if line.strip()]
            wall = sum(e["train_time_s"] for e in log)
            cpu = sum(e["train_time_s"] * e["cpu_percent"] / 100 for e in log)
            env_steps = log[-1]["env_steps"]
            curve = [e["J"] for e in log if e["epoch"] > 0]
            best = int(np.argmax(curve))
            kept = [e["J"] for e in score["per_epoch"].values()]
            records.append(
                {
                    "task": spec["task"],
                    "algo": "ddpg",
                    "seed": spec["seed"],
                    "backend": spec["backend"],
                    "csm": spec["csm"],
                    "env": options["env"],
                    "preset": f"{folder} (run.py, commit {options.get('commit')})",
                    "warmup": spec["config"]["warmup"],
                    "epochs": spec["config"]["epochs"],
                    "steps_per_epoch": spec["config"]["steps_per_epoch"],
                    "episodes_per_test": spec["config"]["episodes_per_test"],
                    "heldout_seed": protocol["evaluation"]["first_seed"],
                    "heldout_episodes": protocol["evaluation"]["episodes"],
                    "td3_noise": None,
                    "ddpg_update_backend": spec["config"]["update_backend"],
                    "env_steps": env_steps,
                    "updates": log[-1]["updates"],
                    "train_s": wall,
                    "us_per_step": 1e6 * wall / env_steps,
                    "cpu_us_per_step": 1e6 * cpu / env_steps,
                    "cpu_share": cpu / wall,
                    "load_before": float("nan"),
                    "load_after": float("nan"),
                    "score": score["score"],
                    "last": kept[-1],
                    "best_epoch_J": curve[best],
                    "best_epoch": best + 1,
                    "steady": score["score"] / curve[best] if curve[best] > 0 else float("nan"),
                    "curve": curve,
                    "heldout_J": kept,
                }
            )
    return records


def check_comparable(records: list[dict]) -> None:
    """Refuse a table whose rows of one task differ in budget, env, held-out states, backend or CSM."""
    keys = ("warmup", "epochs", "steps_per_epoch", "heldout_seed", "heldout_episodes", "backend", "csm")
    for task in sorted({r["task"] for r in records}):
        rows = [r for r in records if r["task"] == task]
        setups = {json.dumps([r.get(k) for k in keys] + [r.get("env", {})], sort_keys=True) for r in rows}
        if len(setups) > 1:
            raise ValueError(f"{task}: the records differ in {keys + ('env',)}: {sorted(setups)}")


def read_records(paths) -> tuple[list[dict], dict, dict]:
    records, refs, info = [], {}, {}
    for path in paths:
        for n, line in enumerate(Path(path).read_text().splitlines(), 1):
            if not line.strip():
                continue
            try:
                item = json.loads(line)
            except json.JSONDecodeError as error:
                raise ValueError(f"{path}, line {n}: not JSON ({error})") from None
            kind = item.pop("kind", None)
            if kind == "run":
                records.append(item)
            elif kind == "reference":
                refs[item["task"]] = item["J"]
            elif kind == "context":
                info = item
            else:
                raise ValueError(f"{path}, line {n}: kind must be 'run', 'reference' or 'context', got {kind!r}")
    return records, refs, info


def main(argv=None) -> None:
    from trikaya_lite.experiment import PRESETS
    from trikaya_lite.tasks import TASKS

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--tasks",
        nargs="+",
        choices=sorted(TASKS),
        default=list(HOCKEY),
        metavar="TASK",
        help=f"tasks (default: the hockey ones; choices {sorted(TASKS)})",
    )
    parser.add_argument("--seeds", nargs="+", type=int, default=[11], help="training seeds (default 11)")
    parser.add_argument(
        "--algos",
        nargs="+",
        choices=ALGOS,
        default=list(ALGOS[:3]),
        help="ddpg is this project's; sb3-* are SB3's (default: ddpg sb3-td3 sb3-sac)",
    )
    parser.add_argument(
        "--preset",
        default="classroom",
        choices=sorted(PRESETS),
        help="the project's preset whose budget every algorithm gets (default %(default)s)",
    )
    parser.add_argument(
        "--steps",
        type=int,
        help="env steps after the warm-up (default: the preset's epochs x "
        "steps_per_epoch; a multiple of steps_per_epoch)",
    )
    parser.add_argument("--backend", default="pymunk", choices=("pymunk", "mujoco"))
    parser.add_argument("--no-csm", dest="csm", action="store_false", help="ATACOM off (the raw acceleration)")
    parser.add_argument(
        "--env",
        type=json.loads,
        default={},
        metavar="JSON",
        help='make() options for every algorithm\'s env, e.g. \'{"atacom_rate": "physics"}\' (ddpg: atacom_rate only)',
    )
    parser.add_argument("--heldout-seed", type=int, default=424242, help="held-out states reset(seed=this + i)")
    parser.add_argument("--heldout-episodes", type=int, default=30, help="number of held-out start states")
    parser.add_argument(
        "--td3-noise", type=float, metavar="SIGMA", help="SB3 TD3: Gaussian action noise (default: none, SB3's default)"
    )
    parser.add_argument(
        "--sb3-network",
        choices=("sb3", "ddpg"),
        default="sb3",
        help="SB3's networks and batch: its defaults (sb3) or this project's hidden layers and batch size (ddpg)",
    )
    parser.add_argument(
        "--ddpg-update-backend",
        choices=("torch", "numpy", "compiled", "auto"),
        help="this project's DDPG update (default: the preset's)",
    )
    parser.add_argument("--out", type=Path, help="append the records here (JSON lines)")
    parser.add_argument("--report", nargs="+", type=Path, metavar="JSONL", help="print the table of these records")
    parser.add_argument(
        "--hockey-records",
        nargs="+",
        type=Path,
        metavar="DIR",
        help="with --report: add this project's DDPG runs kept by benchmarks/learning_hockey/final_check.py "
        "(e.g. benchmarks/learning_hockey/records/preset)",
    )
    parser.add_argument("--test", action="store_true", help="tiny budget (preset 'test', 2 held-out states)")
    args = parser.parse_args(argv)
    if args.report or args.hockey_records:
        try:
            records, refs, info = read_records(args.report or [])
            records += hockey_records(args.hockey_records or [])
            check_comparable(records)
        except ValueError as error:
            parser.error(str(error))
        print(report(records, refs, info))
        return
    if args.test:
        args.preset, args.heldout_episodes = "test", 2
    if args.heldout_episodes < 1:
        parser.error(f"--heldout-episodes must be at least 1, got {args.heldout_episodes}")
    if any(a.startswith("sb3") for a in args.algos):
        try:
            import stable_baselines3  # noqa: F401
        except ImportError:
            parser.error("the sb3-* algorithms need stable-baselines3 (pip install stable-baselines3)")
    import torch

    torch.set_num_threads(1)
    try:
        plan = budget(args.preset, args.steps)
    except ValueError as error:
        parser.error(str(error))
    info = context()

    def save(kind: str, item: dict) -> None:
        if args.out is not None:
            with open(args.out, "a") as handle:
                handle.write(json.dumps({"kind": kind, **item}) + "\n")

    save("context", info)
    records, refs = [], {}
    for task in args.tasks:
        refs[task] = scripted(task, args.backend, args.csm, args.heldout_seed, args.heldout_episodes, args.env)
        save("reference", {"task": task, "J": refs[task]})
        for seed in args.seeds:
            for algo in args.algos:
                record = one_run(algo, task, seed, plan, args)
                records.append(record)
                save("run", record)
                print(
                    f"{task} {algo} seed {seed}: score {record['score']:.1f}, last {record['last']:.1f}, best "
                    f"epoch J {record['best_epoch_J']:.1f}, {record['train_s']:.0f} s "
                    f"({record['us_per_step']:.0f} µs/step, CPU {record['cpu_share']:.0%})",
                    file=sys.stderr,
                    flush=True,
                )
    print(report(records, refs, info))


if __name__ == "__main__":
    main()
