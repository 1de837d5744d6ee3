"""The re-run's Full runs trained again with ``policy_average_epochs`` W: the same learning, another evaluated policy.

    python benchmarks/learning_hockey/averaged_pairs.py TASK --seeds 1006 1007 ... [--window 5] [--runs runs/averaged]

For each seed of the decisive re-run ``verdicts_<task>`` (docs/protocol.md), Full is trained again from the re-run's
own ``run.json`` with ``policy_average_epochs=W`` added (trikaya_lite.experiment.train: the policy each epoch
evaluates, saves as best and keeps is the weight mean of the last W epochs' actors), and scored by the protocol
(``experiment.heldout.score_run``: the last k kept actors on the protocol's held-out states, the states the re-run's
``score.json`` used). Averaging changes no update, so the run's critic losses must be the re-run's, epoch for epoch:
the record says whether they were (``learning_identical``), which makes each seed an exact pair: one learning run,
its own last actors against their running averages. Issue 32's "steady" (score >= 0.8 x the run's best training J)
and target are counted on both. One JSON record per task, rewritten after every seed (a stopped run resumes at the
next seed): ``trikaya_lite/pretrained/results/learning_hockey/reruns/averaged_<task>.json``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import torch

from trikaya_lite.course.hockey_learning import STEADY_SHARE, rerun_targets
from trikaya_lite.experiment.heldout import score_run
from trikaya_lite.experiment.protocol import load_protocol
from trikaya_lite.experiment.results import RESULTS_DIR
from trikaya_lite.experiment.train import RunSpec, read_run_spec, train

RECORDS = RESULTS_DIR / "learning_hockey" / "reruns"


def rerun_full(task: str, seed: int) -> Path:
    """The re-run's Full folder of ``seed`` (its one cell)."""
    (folder,) = (RESULTS_DIR / f"verdicts_{task}").glob(f"*/seed_{seed}/full")
    return folder


def losses(folder: Path) -> list:
    return [json.loads(line)["critic_loss"] for line in (folder / "log.jsonl").read_text().splitlines()]


def best_training_J(folder: Path) -> float:
    return max(json.loads(line)["J"] for line in (folder / "log.jsonl").read_text().splitlines())


def pair(task: str, seed: int, window: int, runs: Path) -> dict:
    """Train the re-run's Full of ``seed`` again with the window W, score it; the pair's record."""
    original = rerun_full(task, seed)
    spec = RunSpec.from_dict(read_run_spec(original))
    spec.config.policy_average_epochs = window
    out = runs / f"{task}_s{seed}"
    k = load_protocol().last_k
    started = time.process_time()
    train(
        spec.config,
        out,
        task=spec.task,
        backend=spec.backend,
        csm=spec.csm,
        seed=spec.seed,
        eval_seed=spec.eval_seed,
        quiet=True,
        keep_last_actors=k,
        atacom_rate=spec.atacom_rate,
    )
    averaged = score_run(out, spec)["score"]
    raw = json.loads((original / "score.json").read_text())["score"]
    sides = {}
    for name, score, best in (
        ("own", raw, best_training_J(original)),
        ("averaged", averaged, best_training_J(out)),
    ):
        sides[name] = {
            "score_J": score["J"],
            "C_max": score["C_max"],
            "best_training_J": best,
            "steady": score["J"] >= STEADY_SHARE * best,
        }
    return {
        **sides,
        "learning_identical": losses(out) == losses(original),
        "cpu_s": round(time.process_time() - started, 1),
    }


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("task")
    p.add_argument("--seeds", type=int, nargs="+", required=True)
    p.add_argument("--window", type=int, default=5)
    p.add_argument("--runs", type=Path, default=Path("runs/averaged"))
    a = p.parse_args(argv)
    torch.set_num_threads(1)
    path = RECORDS / f"averaged_{a.task}.json"
    record = json.loads(path.read_text()) if path.exists() else {"task": a.task, "window": a.window, "seeds": {}}
    if record["window"] != a.window:
        raise SystemExit(f"{path} holds window {record['window']}, not {a.window}: use another record")
    targets = rerun_targets(a.task)
    record["target"], record["scripted_J"] = targets["target"], targets["scripted_J"]
    record["written_by"] = "python benchmarks/learning_hockey/averaged_pairs.py " + a.task
    for seed in a.seeds:
        if str(seed) in record["seeds"]:
            continue
        record["seeds"][str(seed)] = row = pair(a.task, seed, a.window, a.runs)
        path.write_text(json.dumps(record, indent=1, sort_keys=True) + "\n")
        print(seed, json.dumps(row), flush=True)


if __name__ == "__main__":
    main()
