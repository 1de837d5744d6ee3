"""What learning the hockey tasks took (notebook 07): the held-out check of docs/learning_hockey.md, drawn.

The data is ``pretrained/results/learning_hockey/heldout.json``, written by
``python benchmarks/learning_hockey/final_check.py`` from the committed records of every variant: training seeds
101-105 and 100 start states ``reset(seed=9_000_000 + i)`` that no development run used; a run's score is the mean
J of its last five epochs' actors on them (issue 32's protocol, ``benchmarks/learning_hockey/heldout.yaml``).
Each variant is one way of training Full (DDPG + ATACOM): the thesis's Algorithm 2.1 once per control period at the
classroom budget, or ATACOM at the physics rate (``atacom_rate="physics"``) with a per-task budget.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

__all__ = [
    "load_heldout_check",
    "variant_label",
    "target_counts",
    "plot_heldout_check",
    "describe_heldout_check",
    "rerun_targets",
    "describe_rerun_targets",
    "load_rerun_rescore",
    "describe_weight_averaging",
    "steady_counts",
    "load_averaged_pairs",
    "describe_averaged_training",
]

DATA = Path(__file__).parents[1] / "pretrained" / "results" / "learning_hockey" / "heldout.json"
RERUNS = DATA.parent / "reruns"  # best_<task>.json (rerun_best.py), averaged_<task>.json (averaged_pairs.py)
TASK_NAMES = {"planar_hit": "Planar Hit", "planar_defend": "Planar Defend", "iiwa_hit": "IIWA Hit"}
# issue 32's targets (benchmarks/learning_hockey/heldout.yaml): Full's score against the scripted policy's J on the
# same states, and 'steady', the score against the run's best training-evaluation J
SCRIPTED = {"planar_hit": "striker", "planar_defend": "goalkeeper", "iiwa_hit": "striker"}
TARGET_SHARE = {"planar_hit": 0.6, "planar_defend": 0.5, "iiwa_hit": 0.5}
STEADY_SHARE = 0.8


def load_heldout_check(path: Path | str = DATA) -> dict:
    """The shipped summary: ``{"protocol", "variants": {variant: {task: {options, scripted, zero_J, target,
    seeds: {seed: {score, best_train_J, C_max, above_bound, outcomes}}}}}}``."""
    data = json.loads(Path(path).read_text())
    if not isinstance(data, dict) or not isinstance(data.get("variants"), dict):
        raise ValueError(f"{path}: not a held-out summary (no 'variants' mapping); rebuild it with final_check.py")
    return data


def _learner(cell: dict) -> str:
    """'TD3' when a variant's config turned on any of TD3's options, else '' (the thesis's DDPG); 'torch update'
    added when it ran the reference update instead of the default one (the arithmetic differs in the last bit), and
    'mean of W actors' when it evaluated the weight mean of the last W epochs' actors (``policy_average_epochs``)."""
    config = cell["options"].get("config", {})
    td3 = config.get("twin_critics") is True or config.get("target_noise", 0) > 0 or config.get("policy_delay", 1) > 1
    learner = "TD3" if td3 else ""
    if config.get("update_backend") == "torch":
        learner = f"{learner}, torch update" if learner else "torch update"
    window = config.get("policy_average_epochs", 1)
    if window > 1:  # the evaluated policy is the weight mean of the last W epochs' actors
        learner = f"{learner}, mean of {window} actors" if learner else f"mean of {window} actors"
    return learner


def variant_label(cell: dict) -> str:
    """How a variant trained, from its recorded options: the ATACOM rate, the env steps after the warm-up, and
    TD3 when its options were on."""
    rate = cell["options"]["env"].get("atacom_rate", "control")
    where = "ATACOM at the physics rate" if rate == "physics" else "Alg. 2.1 once per ΔT (thesis)"
    learner = _learner(cell)
    return f"{where}, {cell['options']['steps'] // 1000}k steps" + (f", {learner}" if learner else "")


def target_counts(cell: dict) -> tuple[int, int]:
    """(seeds whose score reaches the task's target, seeds) of one variant's task."""
    scores = [s["score"] for s in cell["seeds"].values()]
    return sum(score >= cell["target"] for score in scores), len(scores)


def steady_counts(cell: dict) -> tuple[int, int]:
    """(seeds whose score is at least STEADY_SHARE x their best training-evaluation J, seeds) of one variant's task."""
    seeds = cell["seeds"].values()
    return sum(s["score"] >= STEADY_SHARE * s["best_train_J"] for s in seeds), len(seeds)


def _short_label(cell: dict) -> str:
    rate = cell["options"]["env"].get("atacom_rate", "control")
    learner = _learner(cell)
    return f"{'physics rate' if rate == 'physics' else 'once per ΔT'}\n{cell['options']['steps'] // 1000}k" + (
        f" {learner}" if learner else ""
    )


def _cells(data: dict, task: str) -> list[tuple[str, dict]]:
    """(variant, cell) of every variant that ran ``task``, the thesis's form first, then by budget."""
    cells = [(name, tasks[task]) for name, tasks in data["variants"].items() if task in tasks]
    return sorted(
        cells,
        key=lambda c: (
            c[1]["options"]["env"].get("atacom_rate", "control") != "control",
            c[1]["options"]["steps"],
            _learner(c[1]),
        ),
    )


def plot_heldout_check(data: dict):
    """Top: each run's held-out score (one dot per training seed) per variant, against the scripted policy, the
    target and the zero policy in the same env. Bottom: the share of evaluation episodes whose largest constraint
    value is above the bound a_max ΔT². Returns the figure."""
    from matplotlib.figure import Figure

    tasks = [t for t in TASK_NAMES if any(t in v for v in data["variants"].values())]
    if not tasks:
        raise ValueError("the summary holds no hockey task")
    fig = Figure(figsize=(4.2 * len(tasks), 6.4), layout="constrained")
    axes = fig.subplots(2, len(tasks), squeeze=False, sharex="col")
    for col, task in enumerate(tasks):
        cells = _cells(data, task)
        top, bottom = axes[0, col], axes[1, col]
        for x, (_, cell) in enumerate(cells):
            scores = np.array([s["score"] for s in cell["seeds"].values()])
            above = 100 * np.array([s["above_bound"] for s in cell["seeds"].values()])
            jitter = np.linspace(-0.12, 0.12, len(scores))
            reached = scores >= cell["target"]
            top.scatter(x + jitter[reached], scores[reached], color="tab:green", zorder=3)
            top.scatter(x + jitter[~reached], scores[~reached], color="tab:red", zorder=3)
            for y, style, color in (
                (cell["scripted"]["J"], "-", "black"),
                (cell["target"], "--", "tab:green"),
                (cell["zero_J"], ":", "grey"),
            ):
                top.hlines(y, x - 0.3, x + 0.3, linestyles=style, colors=color)
            bottom.bar(x + jitter, above, width=0.05, color="tab:purple")
        labels = [_short_label(cell) for _, cell in cells]
        top.set_title(TASK_NAMES[task])
        top.set_ylabel("held-out score (J)" if col == 0 else "")
        bottom.set_ylabel("episodes above the bound (%)" if col == 0 else "")
        bottom.set_xticks(range(len(cells)), labels, fontsize=7)
        bottom.set_ylim(0, 100)
        top.set_ylim(0, None)
    legend = axes[0, 0]
    legend.plot([], [], "k-", label="scripted policy")
    legend.plot([], [], "--", color="tab:green", label="target")
    legend.plot([], [], ":", color="grey", label="zero policy")
    legend.scatter([], [], color="tab:green", label="a run at the target")
    legend.scatter([], [], color="tab:red", label="a run below it")
    fig.legend(loc="outside lower center", ncols=5, fontsize=8)
    fig.suptitle(
        f"Full on {len(data['protocol']['training_seeds'])} held-out training seeds, "
        f"{data['protocol']['episodes']} held-out start states (x axis: the ATACOM rate, the env steps)",
        fontsize=10,
    )
    return fig


def describe_heldout_check(data: dict) -> str:
    """One markdown line per task and variant: seeds at the target, steady seeds (score >= STEADY_SHARE x the run's best
    training J), the score range, the episodes above the bound."""
    lines = []
    for task, name in TASK_NAMES.items():
        for _, cell in _cells(data, task):
            reached, n = target_counts(cell)
            scores = [s["score"] for s in cell["seeds"].values()]
            above = [100 * s["above_bound"] for s in cell["seeds"].values()]
            steady, _ = steady_counts(cell)
            lines.append(
                f"- **{name}**, {variant_label(cell)}: {reached} of {n} seeds reach the target "
                f"({cell['target']:.1f} = {cell['target_share']} × the {cell['scripted']['name']}'s {cell['scripted']['J']:.1f}), "
                f"{steady} of {n} are steady; "
                f"scores {min(scores):.1f}–{max(scores):.1f}; {min(above):.0f}–{max(above):.0f} % of episodes "
                "above the bound."
            )
    return "\n".join(lines)


def rerun_targets(task: str, results_dir=None) -> dict | None:
    """Issue 32's targets on a hockey task's decisive re-run (``verdicts_<task>``, docs/protocol.md): fresh training
    seeds that no development run used, each Full run scored by the protocol (its last k actors on the held-out
    start states), the scripted policy on the same states. ``None`` until the re-run's folder exists.

    ``{"seeds": {seed: {"score", "best_training_J", "steady", "reached"}}, "scripted_J", "target", "complete",
    "planned"}``, over the seeds complete so far (a count, not a verdict: the protocol's claims wait for all);
    without the cell's report yet (no scripted policy on the held-out states), no seeds and ``"no_reference"``."""
    from ..experiment.analysis import cell_data
    from ..experiment.results import RESULTS_DIR, rerun_cells
    from ..experiment.sweep import complete_cells

    if task not in TASK_NAMES:
        raise ValueError(f"rerun_targets takes a hockey task, one of {sorted(TASK_NAMES)}; got {task!r}")
    entry = rerun_cells(Path(RESULTS_DIR if results_dir is None else results_dir)).get(task)
    if entry is None:
        return None
    ((_, _, cell_dir, seeds),) = complete_cells(entry["folder"])
    if not seeds:
        return {"seeds": {}, "complete": 0, "planned": entry["planned"]}
    data = entry.get("data") or cell_data(cell_dir, seeds)
    if SCRIPTED[task] not in data["reference"]:  # the cell's report scores it on the held-out states at the end
        return {"seeds": {}, "complete": len(seeds), "planned": entry["planned"], "no_reference": True}
    scripted_J = data["reference"][SCRIPTED[task]]["J"]
    target = TARGET_SHARE[task] * scripted_J
    full = data["full"]
    rows = {
        seed: {
            "score": score,
            "best_training_J": best,
            "steady": score >= STEADY_SHARE * best,
            "reached": score >= target,
        }
        for seed, score, best in zip(seeds, full["score_J"], full["best_J"])
    }
    return {
        "seeds": rows,
        "scripted_J": scripted_J,
        "target": target,
        "complete": len(seeds),
        "planned": entry["planned"],
    }


def describe_rerun_targets(task: str, results_dir=None) -> str:
    """One markdown line: how many of the re-run's fresh seeds reach issue 32's target and are steady."""
    found = rerun_targets(task, results_dir)
    name = TASK_NAMES[task]
    if found is None or not found["complete"]:
        return f"- **{name}**: no seed of its decisive re-run is committed yet."
    if found.get("no_reference"):
        return (
            f"- **{name}**: {found['complete']} of {found['planned']} seeds of its decisive re-run committed; the "
            f"target waits for the cell's report, which scores the {SCRIPTED[task]} on the held-out states."
        )
    rows = found["seeds"].values()
    scores = [r["score"] for r in rows]
    so_far = "" if found["complete"] == found["planned"] else f" (of {found['planned']} planned)"
    return (
        f"- **{name}**, {found['complete']} fresh seeds{so_far}: {sum(r['reached'] for r in rows)} reach the target "
        f"({found['target']:.1f} = {TARGET_SHARE[task]} × the {SCRIPTED[task]}'s {found['scripted_J']:.1f} on the "
        f"protocol's held-out states), {sum(r['steady'] for r in rows)} are steady (score ≥ {STEADY_SHARE} × the "
        f"run's best training J); scores {min(scores):.1f}–{max(scores):.1f}, median {np.median(scores):.1f}."
    )


def load_rerun_rescore(task: str, folder=None) -> dict | None:
    """``reruns/best_<task>.json`` (``benchmarks/learning_hockey/rerun_best.py``): per re-run seed with checkpoints,
    the best epoch re-scored and the weight-averaged last actors, on the protocol's states and on fresh ones
    (``confirm``). None when it was not measured for ``task``."""
    path = Path(RERUNS if folder is None else folder) / f"best_{task}.json"
    if not path.exists():
        return None
    data = json.loads(path.read_text())
    if not isinstance(data, dict) or not isinstance(data.get("seeds"), dict):
        raise ValueError(f"{path}: not a re-run re-score (no 'seeds' mapping); rebuild it with rerun_best.py")
    return data


def load_averaged_pairs(task: str, folder=None) -> dict | None:
    """``reruns/averaged_<task>.json`` (``benchmarks/learning_hockey/averaged_pairs.py``): re-run seeds trained again
    with ``policy_average_epochs`` W, per seed both sides of the pair (the epochs' own actors, ``own``, and their running
    weight means, ``averaged``) and whether the learning was the re-run's. None when it was not measured for ``task``."""
    path = Path(RERUNS if folder is None else folder) / f"averaged_{task}.json"
    if not path.exists():
        return None
    data = json.loads(path.read_text())
    if not isinstance(data, dict) or not isinstance(data.get("seeds"), dict) or "window" not in data:
        raise ValueError(f"{path}: not a record of averaged_pairs.py (no 'seeds' or 'window'); rebuild it")
    return data


def describe_averaged_training(task: str, folder=None) -> str:
    """One markdown line: the same runs evaluated on their own actors and on the running weight mean of the last W
    (``policy_average_epochs``, not in the thesis), steady and target counts and median scores, from
    :func:`load_averaged_pairs`."""
    name = TASK_NAMES[task]
    data = load_averaged_pairs(task, folder)
    if data is None or not data["seeds"]:
        return f"- **{name}**: training with the averaged actor evaluated was not measured."
    rows = list(data["seeds"].values())
    n, identical = len(rows), sum(r["learning_identical"] for r in rows)

    def side(key: str) -> tuple[int, int, float]:
        scores = [r[key]["score_J"] for r in rows]
        return sum(r[key]["steady"] for r in rows), sum(x >= data["target"] for x in scores), float(np.median(scores))

    from ..experiment.stats import t_test

    (steady_own, reached_own, median_own), (steady_avg, reached_avg, median_avg) = side("own"), side("averaged")
    gains = [r["averaged"]["score_J"] - r["own"]["score_J"] for r in rows]
    paired = f", paired t p = {t_test(gains)['p']:.2g}" if n >= 2 else ""
    above = sum(r["averaged"]["score_J"] > data["scripted_J"] for r in rows)
    return (
        f"- **{name}**, {n} re-run seeds trained again evaluating the mean of the last {data['window']} epochs' actors "
        f"(the same learning as the re-run's on {identical} of {n}): steady on {steady_avg} of {n} against "
        f"{steady_own} of {n} with the epochs' own actors, the target ({data['target']:.1f}) on {reached_avg} against "
        f"{reached_own}; median score {median_avg:.1f} against {median_own:.1f}, {np.mean(gains):+.1f} J on average, "
        f"higher on {sum(g > 0 for g in gains)} of {n}{paired}; above the {SCRIPTED[task]}'s "
        f"{data['scripted_J']:.1f} on {above}."
    )


def describe_weight_averaging(task: str, folder=None) -> str:
    """One markdown line: the weight-averaged last actors (``experiment.train.weight_averaged_actor``, not in the
    thesis) against the mean J of the same actors, on fresh start states, from :func:`load_rerun_rescore`."""
    name = TASK_NAMES[task]
    data = load_rerun_rescore(task, folder)
    if data is None or "confirm" not in data:
        return f"- **{name}**: the averaged actors were not measured."
    confirm = data["confirm"]
    pairs = list(confirm["seeds"].values())
    averaged = np.array([p["averaged_J"] for p in pairs])
    mean = np.array([p["last_k_mean_J"] for p in pairs])
    return (
        f"- **{name}**, {len(pairs)} re-run seeds, {confirm['episodes']} fresh start states: the averaged actor "
        f"{np.median(averaged):.1f} against {np.median(mean):.1f} for the mean J of the same last actors (medians), {np.mean(averaged - mean):+.1f} J on average, higher on {int(np.sum(averaged > mean))} of "
        f"{len(pairs)} seeds; above the {SCRIPTED[task]}'s {confirm['scripted_J']:.1f} on "
        f"{int(np.sum(averaged > confirm['scripted_J']))}."
    )
