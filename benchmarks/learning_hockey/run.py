"""One Full (DDPG) run of issue 32's protocol: train, keep the last 5 epochs' actors, score them.

    python benchmarks/learning_hockey/run.py TASK SEED OUT [--steps 30000] [--epochs 15] [--env JSON]
        [--config JSON] [--score dev|heldout|none]

``--env`` is a JSON dict of ``make`` options (task config such as ``end_at_bounce``, or ``basis``) used for
training and scoring; ``--config`` overrides the classroom preset (``steps_per_epoch`` follows from
--steps / --epochs). The score (mean J of the kept actors) goes to OUT/score_<which>.json; 'dev' is the
development states reset(seed=777 + i), i < 30, 'heldout' the protocol's (heldout.yaml), read only by the
final check.
"""

from __future__ import annotations

import argparse
import functools
import json
import subprocess
import time
from pathlib import Path

import numpy as np
import torch
import yaml

import importlib

import trikaya_lite
from trikaya_lite.experiment.evaluate import rollout_vector
from trikaya_lite.experiment.presets import preset_config
from trikaya_lite.fast.vector import VectorManifoldEnv
from trikaya_lite.metrics import compute_metrics
from trikaya_lite.tasks import TASKS

train_module = importlib.import_module("trikaya_lite.experiment.train")

HERE = Path(__file__).parent
PROTOCOL = yaml.safe_load((HERE / "heldout.yaml").read_text())


def states(which: str) -> tuple[int, int]:
    """(episodes, first seed) of the development or the held-out start states."""
    ev = PROTOCOL["development"]["evaluation"] if which == "dev" else PROTOCOL["evaluation"]
    return ev["episodes"], ev["first_seed"]


ENV_KEYS = ("basis", "slack", "atacom_rate")  # make's ATACOM options; the others go to the task


def vector_env(task: str, episodes: int, options: dict) -> VectorManifoldEnv:
    """``episodes`` copies of ``make(task, **options)`` side by side (pymunk, CSM on)."""
    atacom = {k: v for k, v in options.items() if k in ENV_KEYS}
    config = {k: v for k, v in options.items() if k not in ENV_KEYS}
    return VectorManifoldEnv(TASKS[task](**config), episodes, **atacom)


def with_env_options(options: dict):
    """Make training build its envs (and its vectorised evaluation env) with ``options``."""
    train_module.make = functools.partial(trikaya_lite.make, **options)
    train_module.vector_eval_env = lambda spec, copies=1: vector_env(spec.task, spec.config.episodes_per_test, options)


def violation_bound(task) -> float:
    """The C_max bound stated for a task: a_max Delta T^2, what one control period's zero-order hold of the
    largest acceleration moves a point by (twice the a Delta T^2 / 2 of one step): ATACOM keeps c = 0 only at
    the instants it computes, so this is the discretisation error the manifold allows."""
    return float(np.max(task.gains.acc_max)) * task.dt**2


def summary(m, task) -> dict:
    """J, R, C_max, outcome means, and the fraction of episodes whose C_max exceeds :func:`violation_bound`."""
    bound = violation_bound(task)
    return {
        "J": m.J,
        "R": m.R,
        "C_max": m.C_max,
        "outcomes": m.outcomes,
        "bound": bound,
        "violating": float(np.mean(m.per_episode["C_max"] > bound)),
    }


def score_run(out: Path, task: str, options: dict, which: str) -> dict:
    """Mean J (and per-epoch J, R, C_max, outcomes) of the run's kept actors on ``which`` start states."""
    episodes, seed = states(which)
    venv = vector_env(task, episodes, options)
    gamma = venv.task.gamma
    per_epoch = {}
    for epoch, agent in sorted(train_module.kept_actors(out).items()):
        m = compute_metrics(rollout_vector(venv, agent.frozen_policy(), seed=seed), gamma)
        per_epoch[epoch] = summary(m, venv.task)
    log = [json.loads(line) for line in (out / "log.jsonl").read_text().splitlines()]
    result = {
        "which": which,
        "score": float(np.mean([e["J"] for e in per_epoch.values()])),
        "per_epoch": per_epoch,
        "best_train_J": max(r["J"] for r in log),
        "train_J": [r["J"] for r in log],
    }
    (out / f"score_{which}.json").write_text(json.dumps(result, indent=1, default=float))
    return result


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("task")
    p.add_argument("seed", type=int)
    p.add_argument("out", type=Path)
    p.add_argument("--steps", type=int, default=30_000)
    p.add_argument("--epochs", type=int, default=15)
    p.add_argument("--env", type=json.loads, default={})
    p.add_argument("--config", type=json.loads, default={})
    p.add_argument("--score", choices=("dev", "heldout", "none"), default="dev")
    a = p.parse_args(argv)
    # one thread per run: two torch-update runs with torch's default two threads each on the two cores took
    # 80-105 s per IIWA Hit epoch instead of 7-10 s (the numpy update is single-threaded by itself)
    torch.set_num_threads(1)
    if a.seed in PROTOCOL["training_seeds"] and a.score == "dev":
        raise SystemExit(f"seed {a.seed} is a held-out training seed (heldout.yaml); develop on others")
    cfg = preset_config(
        "classroom", steps_per_epoch=a.steps // a.epochs, epochs=a.epochs, **{"update_backend": "auto", **a.config}
    )
    with_env_options(a.env)
    a.out.mkdir(parents=True, exist_ok=True)  # what the run was trained with beyond run.json (final_check reads it)
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, cwd=HERE)
    options = {"env": a.env, "config": a.config, "steps": a.steps, "commit": commit.stdout.strip() or None}
    (a.out / "options.json").write_text(json.dumps(options, indent=1))
    t0 = time.perf_counter()
    train_module.train(cfg, a.out, task=a.task, seed=a.seed, quiet=True, keep_last_actors=5)
    wall = time.perf_counter() - t0
    if a.score == "heldout":  # written to OUT/score_heldout.json, not printed: read by final_check.py only
        score_run(a.out, a.task, a.env, a.score)
    elif a.score == "dev":
        r = score_run(a.out, a.task, a.env, a.score)
        print(
            json.dumps(
                {
                    "task": a.task,
                    "seed": a.seed,
                    "env": a.env,
                    "config": a.config,
                    "steps": a.steps,
                    "train_wall_s": round(wall, 1),
                    "score": round(r["score"], 2),
                    "best_train_J": round(r["best_train_J"], 2),
                    "kept_J": [round(e["J"], 1) for e in r["per_epoch"].values()],
                    "C_max": max(e["C_max"] for e in r["per_epoch"].values()),
                }
            ),
            flush=True,
        )


if __name__ == "__main__":
    main()
