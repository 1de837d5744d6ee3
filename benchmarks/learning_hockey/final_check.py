"""Issue 32's final check: score the held-out runs and write the tables of docs/learning_hockey.md.

    python benchmarks/learning_hockey/final_check.py [--variant NAME] [--runs runs] [--doc docs/learning_hockey.md]

With ``--runs``: every ``RUNS/heldout_[NAME_]<task>_s<seed>/`` (written by ``run.py ... --score heldout``) is first
kept in compact form under ``records/NAME/<task>_s<seed>/`` (run.json, options.json, log.jsonl, score_heldout.json and
the best-J checkpoint re-scored on the held-out states; no weights), so that the table can be rebuilt from the
repository alone. Then the scripted and the zero policy are evaluated on the same held-out start states (heldout.yaml)
and the block ``<!-- heldout[-NAME]:begin -->`` ... ``<!-- heldout[-NAME]:end -->`` of the doc is replaced with the
tables, naming the machine and the commit. The variant ``default`` (the default ATACOM and classroom preset) also
rewrites the budget block (training J against env steps of ``RUNS/base100k_*``). Regenerating a run:
``python benchmarks/learning_hockey/run.py TASK SEED runs/heldout_[NAME_]TASK_sSEED --score heldout [--env ...]
[--config ...]`` for each training seed of heldout.yaml (1.5-4 min each on a free core).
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
from run import HERE, PROTOCOL, states, summary, vector_env  # noqa: E402
from _common import machine  # noqa: E402

import trikaya_lite  # noqa: E402
from trikaya_lite.experiment.evaluate import evaluate, rollout_vector  # noqa: E402
from trikaya_lite.experiment.train import load_run_agent  # noqa: E402
from trikaya_lite.metrics import compute_metrics  # noqa: E402

from trikaya_lite.course.hockey_learning import SCRIPTED, STEADY_SHARE  # noqa: E402
from trikaya_lite.course.hockey_learning import TARGET_SHARE as TARGET  # noqa: E402

UNSAFE = {"iiwa_hit": ("mallet_out", "puck_lifted")}  # outcomes that end an episode unsafely


def reference(task: str, cache: Path, env_options: dict | None = None) -> dict:
    """The scripted and the zero policy on the held-out states, in the env the runs trained in (``env_options``,
    e.g. the ATACOM rate), cached in ``cache`` under the task (and its options when there are any)."""
    env_options = env_options or {}
    key = task if not env_options else f"{task} {json.dumps(env_options, sort_keys=True)}"
    data = json.loads(cache.read_text()) if cache.exists() else {}
    if key not in data:
        episodes, seed = states("heldout")
        env = trikaya_lite.make(task, **env_options)
        policies = env.unwrapped.task.reference_policies(env)
        data[key] = {
            name: summary(evaluate(env, policies[name], episodes, seed=seed), env.unwrapped.task)
            for name in (SCRIPTED[task], "zero")
        }
        cache.write_text(json.dumps(data, indent=1, default=float))
    return data[key]


def best_rescored(run: Path, task: str, options: dict) -> float | None:
    """J of the run's best-J checkpoint (chosen on the 10-episode training evaluation) on the held-out states."""
    if not (run / "checkpoints" / "best.json").exists():
        return None
    episodes, seed = states("heldout")
    venv = vector_env(task, episodes, options)
    return compute_metrics(
        rollout_vector(venv, load_run_agent(run, "best").frozen_policy(), seed=seed), venv.task.gamma
    ).J


def keep_records(runs: Path, variant: str) -> Path:
    """Copy the compact part of each held-out run of ``variant`` into ``records/<variant>/<task>_s<seed>/``."""
    prefix = "heldout_" if variant == "default" else f"heldout_{variant}_"
    kept = HERE / "records" / variant
    for task in SCRIPTED:
        for run in sorted(runs.glob(f"{prefix}{task}_s*")):
            if not (run / "score_heldout.json").exists():
                continue
            out = kept / f"{task}_s{run.name.rsplit('_s', 1)[1]}"
            out.mkdir(parents=True, exist_ok=True)
            options_file = run / "options.json"
            options = json.loads(options_file.read_text()) if options_file.exists() else {"env": {}, "config": {}}
            (out / "options.json").write_text(json.dumps(options, indent=1) + "\n")
            for name in ("run.json", "log.jsonl", "score_heldout.json"):
                (out / name).write_text((run / name).read_text())
            rescored = best_rescored(run, task, options["env"])
            (out / "best_rescored.json").write_text(json.dumps({"J": rescored}) + "\n")
    return kept


def table(records: Path) -> str:
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
    lines = [
        f"Machine: {machine()}; table written at commit {commit}. Held-out protocol: `benchmarks/learning_hockey/heldout.yaml` "
        f"(training seeds {PROTOCOL['training_seeds']}, {PROTOCOL['evaluation']['episodes']} start states "
        f"`reset(seed={PROTOCOL['evaluation']['first_seed']} + i)`); a run's score is the mean J of its last 5 "
        f"epochs' actors on them. Steady: score >= {STEADY_SHARE} x the run's best training-evaluation J (10 episodes unless the options set episodes_per_test, biased up "
        f"by the maximum over epochs; 'best re-scored' is that checkpoint on the held-out states). Unsafe: episodes "
        f"whose C_max exceeds the bound a_max dT^2 (per cent), and for IIWA Hit the episodes ended by the mallet "
        f"leaving the table or the puck lifting.",
        "",
    ]
    for task in SCRIPTED:
        if not any(records.glob(f"{task}_s*/score_heldout.json")):
            continue  # a variant may hold some tasks only
        options = sorted(
            {(p.parent / "options.json").read_text() for p in records.glob(f"{task}_s*/score_heldout.json")}
        )
        if options:
            shown = "; ".join(f"`{json.dumps(json.loads(o))}`" for o in options)
            lines += [f"{task}: options of its runs (run.py's options and the commit it trained at): {shown}.", ""]
        envs = {json.dumps(json.loads(o)["env"], sort_keys=True) for o in options}
        if len(envs) > 1:
            raise SystemExit(f"{task}: its runs trained in different envs {sorted(envs)}; one variant per table")
        env_options = json.loads(envs.pop()) if envs else {}
        scores = sorted(records.glob(f"{task}_s*/score_heldout.json"))
        ref = reference(task, HERE / "records" / "heldout_reference.json", env_options)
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
            steady, ok = r["score"] >= STEADY_SHARE * r["best_train_J"], r["score"] >= goal
            n_goal, n_steady = n_goal + ok, n_steady + steady
            unsafe = np.mean([e["violating"] for e in epochs]) * 100
            extra = "".join(
                f", {k} {100 * np.mean([e['outcomes'].get(k, 0) for e in epochs]):.0f} %" for k in UNSAFE.get(task, ())
            )
            per_epoch = " / ".join(f"{e['J']:.0f}" for e in epochs)
            rescored = json.loads((path.parent / "best_rescored.json").read_text())["J"]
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


SUMMARY = Path(trikaya_lite.__file__).parent / "pretrained" / "results" / "learning_hockey" / "heldout.json"


def course_summary(records_root: Path) -> dict:
    """Every variant's held-out runs in compact form, for notebook 07 (``trikaya_lite.course.hockey_learning``).

    Per variant, task and seed: the score, the best training-evaluation J (for "steady"), the kept epochs' largest C_max, the share of episodes whose C_max is above
    the bound a_max dT^2, and the outcome rates (IIWA Hit's mallet_out and puck_lifted among them); per
    variant and task the scripted and the zero policy in the same env, and the target."""
    variants = {}
    cache = records_root / "heldout_reference.json"
    for folder in sorted(p for p in records_root.iterdir() if p.is_dir() and p.name != "dev"):
        tasks = {}
        for task in SCRIPTED:
            scores = sorted(folder.glob(f"{task}_s*/score_heldout.json"))
            if not scores:
                continue
            options = json.loads((scores[0].parent / "options.json").read_text())
            ref = reference(task, cache, options["env"])
            seeds = {}
            for path in scores:
                r = json.loads(path.read_text())
                epochs = list(r["per_epoch"].values())
                outcomes = sorted({k for e in epochs for k in e["outcomes"]})
                seeds[path.parent.name.rsplit("_s", 1)[1]] = {
                    "score": r["score"],
                    "best_train_J": r["best_train_J"],
                    "C_max": max(e["C_max"] for e in epochs),
                    "above_bound": float(np.mean([e["violating"] for e in epochs])),
                    "outcomes": {k: float(np.mean([e["outcomes"].get(k, 0) for e in epochs])) for k in outcomes},
                }
            tasks[task] = {
                "options": options,
                "scripted": {"name": SCRIPTED[task], "J": ref[SCRIPTED[task]]["J"]},
                "zero_J": ref["zero"]["J"],
                "target": TARGET[task] * ref[SCRIPTED[task]]["J"],
                "target_share": TARGET[task],
                "seeds": seeds,
            }
        variants[folder.name] = tasks
    return {
        "protocol": {
            "training_seeds": PROTOCOL["training_seeds"],
            "episodes": PROTOCOL["evaluation"]["episodes"],
            "first_seed": PROTOCOL["evaluation"]["first_seed"],
        },
        "written_by": "python benchmarks/learning_hockey/final_check.py (from benchmarks/learning_hockey/records)",
        "variants": variants,
    }


def replace_block(text: str, name: str, body: str) -> str:
    begin, end = f"<!-- {name}:begin -->", f"<!-- {name}:end -->"
    if begin not in text or end not in text:
        raise SystemExit(f"the doc has no {begin} ... {end} block to replace")
    head, rest = text.split(begin, 1)
    return head + begin + "\n" + body + "\n" + end + rest.split(end, 1)[1]


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--variant", default="default", help="which held-out runs: 'default' or a run-name prefix")
    p.add_argument("--runs", type=Path, help="keep the compact records of the runs in RUNS first")
    p.add_argument("--doc", type=Path, default=Path("docs/learning_hockey.md"))
    a = p.parse_args(argv)
    records = keep_records(a.runs, a.variant) if a.runs else HERE / "records" / a.variant
    if not any(records.glob("*/score_heldout.json")):
        raise SystemExit(f"no held-out records in {records}: pass --runs with the run folders")
    text = a.doc.read_text()
    if a.variant == "default" and a.runs:
        text = replace_block(text, "budget100k", budget(a.runs))
    block = "heldout" if a.variant == "default" else f"heldout-{a.variant}"
    a.doc.write_text(replace_block(text, block, table(records)))
    print(f"wrote the {block} table into {a.doc} from {records}")
    SUMMARY.parent.mkdir(parents=True, exist_ok=True)
    SUMMARY.write_text(json.dumps(course_summary(HERE / "records"), indent=1, sort_keys=True) + "\n")
    print(f"wrote every variant's summary into {SUMMARY}")


if __name__ == "__main__":
    main()
