"""Does Full learn? Train dense agents and score them on start states the training never saw (docs/learning.md).

    python -m trikaya_lite.experiment.learning --task circular_track --seeds 0 1 2 --preset classroom \\
        --set update_backend=numpy --out runs/learning          # --lockstep: the seeds in one process

For each seed: Algorithm 4.1 at the preset (resumable, in ``OUT/<task>/seed_<s>``), then the best-J
and the last agent are evaluated (Algorithm 4.2) on ``--episodes`` held-out start states
(``reset(seed=held_out_seed + i)``; the training evaluates on ``eval_seed + i``), next to the task's
reference policies on the same start states. ``OUT/<task>/held_out.json`` keeps every number and
``--markdown`` prints the table that docs/learning.md records.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from .. import make
from ..tasks import TASKS
from .evaluate import evaluate
from .protocol import load_protocol
from .train import config_for, load_run_agent, train

__all__ = ["HELD_OUT_SEED", "held_out_scores", "reference_scores", "learning_table", "main"]

HELD_OUT_SEED = load_protocol().start_seed  # the protocol's held-out states, disjoint from eval_seed 12345 + i


def _scores(metrics) -> dict:
    return {"J": float(metrics.J), "R": float(metrics.R), "C_max": float(metrics.C_max)}


def reference_scores(
    task: str, backend: str = "pymunk", csm: bool = True, episodes: int = 25, seed: int = HELD_OUT_SEED
) -> dict:
    """J, R, C_max of each of the task's reference policies on the held-out start states."""
    env = make(task, backend=backend, csm=csm)
    return {
        name: _scores(evaluate(env, policy, episodes, seed=seed))
        for name, policy in env.task.reference_policies(env).items()
    }


def held_out_scores(
    run_dir: str | Path,
    task: str,
    backend: str = "pymunk",
    csm: bool = True,
    episodes: int = 25,
    seed: int = HELD_OUT_SEED,
) -> dict:
    """J, R, C_max of a run's best-J and last agents on the held-out start states."""
    env = make(task, backend=backend, csm=csm)
    return {
        which: _scores(evaluate(env, load_run_agent(run_dir, which).frozen_policy(), episodes, seed=seed))
        for which in ("best", "last")
    }


def learning_table(result: dict) -> str:
    """A markdown table of one task's ``held_out.json``: each seed's agents, then the reference policies."""
    refs = result["reference"]
    lines = [
        f"| {result['task']} ({result['preset']}{', ' + result['overrides'] if result['overrides'] else ''})"
        " | J best | J last | R best | R last | s per run |",
        "|---|---|---|---|---|---|",
    ]
    for seed, row in result["seeds"].items():
        lines.append(
            f"| seed {seed} | {row['best']['J']:.1f} | {row['last']['J']:.1f} | {row['best']['R']:.0f} "
            f"| {row['last']['R']:.0f} | {row['seconds']:.0f} |"
        )
    for name, row in refs.items():
        lines.append(f"| {name} policy | {row['J']:.1f} | | {row['R']:.0f} | | |")
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m trikaya_lite.experiment.learning",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--task", required=True, choices=sorted(TASKS))
    parser.add_argument("--backend", default="pymunk")
    parser.add_argument("--no-csm", dest="csm", action="store_false")
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    parser.add_argument("--preset", default="classroom")
    parser.add_argument(
        "--set",
        nargs="*",
        default=[],
        metavar="FIELD=VALUE",
        help="config overrides, e.g. update_backend=numpy tau=1e-3 (values parsed as JSON)",
    )
    parser.add_argument("--episodes", type=int, default=25)
    parser.add_argument("--held-out-seed", type=int, default=HELD_OUT_SEED)
    parser.add_argument("--out", required=True)
    parser.add_argument(
        "--lockstep",
        action="store_true",
        help="train the seeds together (experiment.lockstep: the same runs, numpy update, cheaper)",
    )
    parser.add_argument("--markdown", action="store_true", help="print the table of OUT/<task>/held_out.json")
    args = parser.parse_args(argv)
    overrides = {}
    for item in args.set:
        key, _, text = item.partition("=")
        try:
            overrides[key] = json.loads(text)
        except json.JSONDecodeError:
            overrides[key] = text
    out = Path(args.out) / args.task
    summary_file = out / "held_out.json"
    if args.markdown:
        print(learning_table(json.loads(summary_file.read_text())))
        return 0
    config = config_for("ddpg", args.preset, **overrides)
    result = {
        "task": args.task,
        "backend": args.backend,
        "csm": args.csm,
        "preset": args.preset,
        "overrides": " ".join(args.set),
        "episodes": args.episodes,
        "held_out_seed": args.held_out_seed,
        "reference": reference_scores(args.task, args.backend, args.csm, args.episodes, args.held_out_seed),
        "seeds": {},
    }
    if args.lockstep:
        from .lockstep import train_lockstep

        t0 = time.perf_counter()
        train_lockstep(config, out, args.seeds, task=args.task, backend=args.backend, csm=args.csm, quiet=True)
        seconds = (time.perf_counter() - t0) / len(args.seeds)  # per seed, for the "s per run" column
    for seed in args.seeds:
        run_dir = out / f"seed_{seed}"
        t0 = time.perf_counter()
        if not args.lockstep:
            train(config, run_dir, task=args.task, backend=args.backend, csm=args.csm, seed=seed, quiet=True)
            seconds = time.perf_counter() - t0
        result["seeds"][str(seed)] = {
            **held_out_scores(run_dir, args.task, args.backend, args.csm, args.episodes, args.held_out_seed),
            "seconds": seconds,
        }
        out.mkdir(parents=True, exist_ok=True)
        summary_file.write_text(json.dumps(result, indent=1))
    print(learning_table(result))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
