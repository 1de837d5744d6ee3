"""Issue 32's final check: score the held-out runs and write the tables of docs/learning_hockey.md.

Also writes the budget block (training J against env steps of ``RUNS/base100k_*``).

    python benchmarks/learning_hockey/final_check.py [--runs runs] [--doc docs/learning_hockey.md]

Reads every ``RUNS/heldout_<task>_s<seed>/score_heldout.json`` (written by ``run.py ... --score heldout``),
evaluates the scripted and the zero policy on the same held-out start states (heldout.yaml), and
replaces the block between ``<!-- heldout:begin -->`` and ``<!-- heldout:end -->`` of the doc with the
tables, naming the machine and the commit. Regenerating the runs themselves:
``python benchmarks/learning_hockey/run.py TASK SEED runs/heldout_TASK_sSEED --score heldout`` for each
training seed of heldout.yaml (about 10 min each on the shared 2-core machine, 2-3 min on a free core).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
sys.path.insert(0, str(Path(__file__).parent.parent))
from run import PROTOCOL, states, summary, vector_env  # noqa: E402
from _common import machine  # noqa: E402

import trikaya_lite  # noqa: E402
from trikaya_lite.experiment.evaluate import evaluate, rollout_vector  # noqa: E402
from trikaya_lite.experiment.train import load_run_agent  # noqa: E402
from trikaya_lite.metrics import compute_metrics  # noqa: E402

SCRIPTED = {"planar_hit": "striker", "planar_defend": "goalkeeper", "iiwa_hit": "striker"}
TARGET = {"planar_hit": 0.6, "planar_defend": 0.5, "iiwa_hit": 0.5}
UNSAFE = {"iiwa_hit": ("mallet_out", "puck_lifted")}  # outcomes that end an episode unsafely


def reference(task: str, cache: Path) -> dict:
    """The scripted and the zero policy on the held-out states (cached in ``cache``)."""
    data = json.loads(cache.read_text()) if cache.exists() else {}
    if task not in data:
        episodes, seed = states("heldout")
        env = trikaya_lite.make(task)
        policies = env.unwrapped.task.reference_policies(env)
        data[task] = {
            name: summary(evaluate(env, policies[name], episodes, seed=seed), env.unwrapped.task)
            for name in (SCRIPTED[task], "zero")
        }
        cache.write_text(json.dumps(data, indent=1, default=float))
    return data[task]


def best_rescored(run: Path, task: str) -> float | None:
    """J of the run's best-J checkpoint (chosen on the 10-episode training evaluation) on the held-out states.

    The held-out runs use the default ATACOM and task (run.py without --env)."""
    if not (run / "checkpoints" / "best.json").exists():
        return None
    episodes, seed = states("heldout")
    venv = vector_env(task, episodes, {})
    return compute_metrics(
        rollout_vector(venv, load_run_agent(run, "best").frozen_policy(), seed=seed), venv.task.gamma
    ).J


def table(runs: Path) -> str:
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
    lines = [
        f"Machine: {machine()}; commit {commit}. Held-out protocol: `benchmarks/learning_hockey/heldout.yaml` "
        f"(training seeds {PROTOCOL['training_seeds']}, {PROTOCOL['evaluation']['episodes']} start states "
        f"`reset(seed={PROTOCOL['evaluation']['first_seed']} + i)`); a run's score is the mean J of its last 5 "
        f"epochs' actors on them. Steady: score >= 0.8 x the run's best training-evaluation J (10 episodes, biased up "
        f"by the maximum over epochs; 'best re-scored' is that checkpoint on the held-out states). Unsafe: episodes "
        f"whose C_max exceeds the bound a_max dT^2 (per cent), and for IIWA Hit the episodes ended by the mallet "
        f"leaving the table or the puck lifting.",
        "",
    ]
    for task in SCRIPTED:
        scores = sorted(runs.glob(f"heldout_{task}_s*/score_heldout.json"))
        ref = reference(task, runs / "heldout_reference.json")
        s_ref, z_ref = ref[SCRIPTED[task]], ref["zero"]
        goal = TARGET[task] * s_ref["J"]
        lines += [
            f"**{task}**: {SCRIPTED[task]} J {s_ref['J']:.1f} (C_max {s_ref['C_max']:.4f}, unsafe "
            f"{100 * s_ref['violating']:.0f} %"
            + "".join(f", {k} {100 * s_ref['outcomes'].get(k, 0):.0f} %" for k in UNSAFE.get(task, ()))
            + f"), zero J {z_ref['J']:.1f}; target {TARGET[task]} x {SCRIPTED[task]} = {goal:.1f}.",
            "",
            "| seed | score (last 5) | per-epoch J | best training J | best re-scored | steady | >= target | C_max "
            "| unsafe % |",
            "|---|---|---|---|---|---|---|---|---|",
        ]
        n_goal = n_steady = 0
        for path in scores:
            r = json.loads(path.read_text())
            seed = path.parent.name.rsplit("_s", 1)[1]
            epochs = list(r["per_epoch"].values())
            steady, ok = r["score"] >= 0.8 * r["best_train_J"], r["score"] >= goal
            n_goal, n_steady = n_goal + ok, n_steady + steady
            unsafe = np.mean([e["violating"] for e in epochs]) * 100
            extra = "".join(
                f", {k} {100 * np.mean([e['outcomes'].get(k, 0) for e in epochs]):.0f} %" for k in UNSAFE.get(task, ())
            )
            per_epoch = " / ".join(f"{e['J']:.0f}" for e in epochs)
            rescored = best_rescored(path.parent, task)
            rescored = "—" if rescored is None else f"{rescored:.1f}"
            lines.append(
                f"| {seed} | **{r['score']:.1f}** | {per_epoch} | "
                f"{r['best_train_J']:.1f} | {rescored} | {'yes' if steady else 'no'} | {'yes' if ok else 'no'} | "
                f"{max(e['C_max'] for e in epochs):.3f} | {unsafe:.0f}{extra} |"
            )
        lines += ["", f"{task}: target on {n_goal}/{len(scores)} seeds, steady on {n_steady}/{len(scores)}.", ""]
    return "\n".join(lines)


def budget(runs: Path) -> str:
    """Training J against env steps of the long runs ``RUNS/base100k_<task>_s<seed>`` (10-episode evaluations)."""
    lines = []
    for log in sorted(runs.glob("base100k_*/log.jsonl")):
        rows = [json.loads(line) for line in log.read_text().splitlines()]
        marks = [r for r in rows if r["epoch"] and r["epoch"] % 5 == 0]
        header = " | ".join(f"{2 * r['epoch']}k" for r in marks)
        lines += [
            f"`{log.parent.name}` ({len(rows) - 1} epochs of 2,000 steps after the 5,000-step warm-up; training J, 10 episodes; "
            f"mean of each block of 5 epochs in brackets):",
            "",
            f"| {header} |",
            "|" + "---|" * len(marks),
            "| "
            + " | ".join(
                f"{r['J']:.0f} ({np.mean([x['J'] for x in rows[r['epoch'] - 4 : r['epoch'] + 1]]):.0f})" for r in marks
            )
            + " |",
            "",
        ]
        score = log.parent / "score_dev.json"
        if score.exists():
            lines.append(
                f"Score (last 5 epochs' actors, 30 development states): {json.loads(score.read_text())['score']:.1f}."
            )
    return "\n".join(lines)


def replace_block(text: str, name: str, body: str) -> str:
    begin, end = f"<!-- {name}:begin -->", f"<!-- {name}:end -->"
    if begin not in text or end not in text:
        raise SystemExit(f"the doc has no {begin} ... {end} block to replace")
    head, rest = text.split(begin, 1)
    return head + begin + "\n" + body + "\n" + end + rest.split(end, 1)[1]


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--runs", type=Path, default=Path("runs"))
    p.add_argument("--doc", type=Path, default=Path("docs/learning_hockey.md"))
    a = p.parse_args(argv)
    text = replace_block(a.doc.read_text(), "budget100k", budget(a.runs))
    a.doc.write_text(replace_block(text, "heldout", table(a.runs)))
    print(f"wrote the budget and held-out tables into {a.doc}")


if __name__ == "__main__":
    main()
