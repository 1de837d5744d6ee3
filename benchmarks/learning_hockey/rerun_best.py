"""Issue 32's "steady" target on a decisive re-run, with the best epoch re-scored on the protocol's held-out states.

    python benchmarks/learning_hockey/rerun_best.py SWEEP_FOLDER [--branch full]

``SWEEP_FOLDER`` is a ``verdicts_<task>`` re-run in the folder it trained in (the committed records keep no
checkpoints). For every complete seed whose ``best`` checkpoint is still there, the agent of the best training
epoch (chosen on the 10-episode training evaluation) is evaluated on the protocol's held-out start states
(docs/protocol.md), the states the run's score uses. The target "score >= 0.8 x the best epoch's J" is then
counted twice: against the best epoch's training J (a maximum over 50 noisy evaluations, biased up:
docs/learning_hockey.md, section 3) and against the same agent's held-out J (no selection bias). One candidate
remedy is measured beside it at no training cost: the actor whose weights are the mean of the last k kept actors'
(the agents the score averages in J), on the same states. Since that remedy was looked at on the protocol's
states, ``--confirm-seed S`` evaluates it again, beside the last k actors' mean J and the scripted policy, on 100
start states ``reset(seed=S + i)`` that no run, development or check has used. Written to
``trikaya_lite/pretrained/results/learning_hockey/reruns/best_<task>.json`` with the machine and commit; the docs
quote that file and notebook 07 reads it (``course.hockey_learning.describe_weight_averaging``).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent.parent))
from _common import machine  # noqa: E402

from trikaya_lite.course.hockey_learning import RERUNS, SCRIPTED, STEADY_SHARE  # noqa: E402
from trikaya_lite.experiment.report import reference_table  # noqa: E402
from trikaya_lite.experiment.heldout import heldout_evaluator, read_score  # noqa: E402
from trikaya_lite.experiment.protocol import load_protocol  # noqa: E402
from trikaya_lite.experiment.sweep import complete_cells  # noqa: E402
from trikaya_lite.experiment.train import (  # noqa: E402
    RunSpec,
    kept_actors,
    load_run_agent,
    read_run_spec,
    weight_averaged_actor,
)


def rescored(sweep: Path, branch: str, confirm_seed: int | None = None) -> dict:
    """``{"task", "branch", "protocol", "seeds": {seed: {...}}, "skipped"[, "confirm"]}`` for one re-run folder."""
    ((_, spec, cell_dir, seeds),) = complete_cells(sweep)
    protocol = load_protocol()
    rows, skipped, confirm = {}, [], {}
    for seed in seeds:
        run = cell_dir / f"seed_{seed}" / branch
        best_file = run / "checkpoints" / "best.json"
        if not best_file.exists():
            skipped.append(seed)
            continue
        best = json.loads(best_file.read_text())
        evaluate = heldout_evaluator(RunSpec.from_dict(read_run_spec(run)), protocol.episodes, protocol.start_seed)
        heldout = evaluate(load_run_agent(run, "best").frozen_policy())
        score = read_score(run)["J"]
        last = [agent for _, agent in sorted(kept_actors(run).items())[-protocol.last_k :]]
        averaged = evaluate(weight_averaged_actor(last).frozen_policy())
        if confirm_seed is not None:
            fresh = heldout_evaluator(RunSpec.from_dict(read_run_spec(run)), protocol.episodes, confirm_seed)
            last = [agent for _, agent in sorted(kept_actors(run).items())[-protocol.last_k :]]  # unaveraged again
            confirm[seed] = {
                "last_k_mean_J": float(np.mean([fresh(agent.frozen_policy())["J"] for agent in last])),
                "averaged_J": fresh(weight_averaged_actor(last).frozen_policy())["J"],
            }
        rows[seed] = {
            "best_epoch": best["epoch"],
            "best_training_J": best["metrics"]["J"],
            "best_heldout_J": heldout["J"],
            "score": score,
            "steady_training": score >= STEADY_SHARE * best["metrics"]["J"],
            "steady_heldout": score >= STEADY_SHARE * heldout["J"],
            "averaged_heldout_J": averaged["J"],
            "steady_averaged": averaged["J"] >= STEADY_SHARE * heldout["J"],
        }
    result = {
        "task": spec.task,
        "branch": branch,
        "protocol": {"version": protocol.version, "episodes": protocol.episodes, "start_seed": protocol.start_seed},
        "steady_share": STEADY_SHARE,
        "seeds": rows,
        "skipped": skipped,
    }
    if confirm_seed is not None:
        scripted = reference_table(spec.task, spec.backend, spec.csm, protocol.episodes, confirm_seed, spec.atacom_rate)
        result["confirm"] = {
            "start_seed": confirm_seed,
            "episodes": protocol.episodes,
            "scripted_J": scripted[SCRIPTED[spec.task]]["J"],
            "seeds": confirm,
        }
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("sweep", type=Path)
    parser.add_argument("--branch", default="full")
    parser.add_argument("--confirm-seed", type=int, help="also evaluate on 100 fresh start states from this seed")
    args = parser.parse_args()
    start = time.process_time()
    result = rescored(args.sweep, args.branch, args.confirm_seed)
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
    result.update(machine=machine(), commit=commit, cpu_s=round(time.process_time() - start, 1))
    out = RERUNS / f"best_{result['task']}.json"
    out.write_text(json.dumps(result, indent=1, sort_keys=True) + "\n")
    rows = result["seeds"].values()
    n = len(result["seeds"])
    print(
        f"{result['task']} {args.branch}: {n} seeds re-scored ({len(result['skipped'])} without checkpoints here); "
        f"steady against the best epoch's training J {sum(r['steady_training'] for r in rows)}/{n}, against its "
        f"held-out J {sum(r['steady_heldout'] for r in rows)}/{n}, the weight-averaged last actors against it "
        f"{sum(r['steady_averaged'] for r in rows)}/{n}; {result['cpu_s']} CPU s -> {out}"
    )
    if "confirm" in result:
        c = result["confirm"]
        pairs = c["seeds"].values()
        print(
            f"fresh states {c['start_seed']}+i: last {len(pairs)} runs' median J, last-k mean "
            f"{np.median([r['last_k_mean_J'] for r in pairs]):.1f}, weight-averaged "
            f"{np.median([r['averaged_J'] for r in pairs]):.1f}; scripted {c['scripted_J']:.1f}"
        )


if __name__ == "__main__":
    main()
