"""The analysis layer: every statistic and verdict this project derives from the logs of the three branches.

One home per number. The results page (:mod:`.results`), the pipeline and sweep summaries
(:mod:`.report`, :mod:`.sweep`), the course's notebooks and widgets (``course.studies``,
``course.tickets``) read runs and call these functions; none of them recomputes a statistic.

* The branches of Table 5.1 (:data:`BRANCHES`) with one label and one colour each (the thesis's
  colours of Figs. 5.2-5.13).
* Per run: its trained epochs (epoch >= 1; epoch 0 is the untrained evaluation), its final and best
  J, and the mean seconds per trained epoch (:func:`epoch_seconds`, the "Avg. Time per Epoch" of
  Tables 5.6-5.12: training plus its evaluation, Algorithm 4.1 ends every epoch with one).
* Relative speed-up and size reductions (Tables 5.6-5.12): :func:`relative_speed_up`,
  :func:`reduction_percent`; the quartiles and whiskers of a box (:func:`box_stats`, Section 5.2.1.2).
* Per pipeline folder and sweep cell: :func:`branch_logs`, :func:`cell_data`.
* Learning dynamics (Section 5.2.1.1's sample efficiency and convergence stability, Section 5.3's coinciding
  trajectories): :func:`plateau_epoch`, :func:`late_std`, :func:`trajectory_gap`; the costs of a run
  (Tables 5.6-5.12): :func:`run_resources`; what the agent does (hit, goal, save rates): the evaluation's
  outcome means, logged per epoch (:func:`trikaya_lite.metrics.outcome_means`).
* Verdicts: :func:`judge` for a paired claim about two branches of the same seeds (Sections 5.3-5.6),
  :func:`hypothesis_1` for Section 5.7's comparison of the ticket gap with and without the
  constraint manifold. The bootstraps are :mod:`.stats`'s.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from . import stats
from .logs import read_log

__all__ = ["BRANCHES", "BRANCH_COLOURS", "BRANCH_LABELS", "COINCIDE_FROM", "LATE_EPOCHS", "MIN_SEEDS", "N_BOOT",
           "PLATEAU_FRACTION", "TIE_RELATIVE", "WHISKER", "box_stats", "branch_logs", "cell_data", "compare_boxes", "epoch_cpu_seconds",
           "epoch_seconds", "hypothesis_1", "judge", "late_std", "late_window", "plateau_epoch", "reduction_percent",
           "relative_speed_up", "run_resources", "trained_rows", "trajectory_gap"]

BRANCHES = ("full", "ticket", "random_short")
BRANCH_LABELS = {"full": "Full", "ticket": "Ticket (LTH)", "random_short": "Random Short"}
BRANCH_COLOURS = {"full": "tab:green", "ticket": "tab:blue", "random_short": "tab:orange"}   # the thesis's colours
N_BOOT = 10_000
MIN_SEEDS = 3
TIE_RELATIVE = 1e-3      # A and B within 0.1 % of their size on every seed: a tie (judge)
WHISKER = 1.5   # matplotlib's default: whiskers reach the furthest point within 1.5 IQR of the box
PLATEAU_FRACTION = 0.9   # "reaches its plateau": 90 % of the way from the untrained J to the late level
LATE_EPOCHS = 10         # the late window of convergence stability: the thesis's 10-epoch moving window
COINCIDE_FROM = 11       # Section 5.3: "after about 11 epochs, the Baseline (Full) and Ticket branches" coincide


def trained_rows(rows: list[dict]) -> list[dict]:
    """The rows of the trained epochs (epoch >= 1) of one run's log; epoch 0 evaluates the untrained agent."""
    return [row for row in rows if row["epoch"] >= 1]


def epoch_seconds(runs) -> float:
    """Mean seconds per trained epoch, training plus its evaluation (Algorithm 4.1), all runs pooled.

    ``runs`` is a list of per-seed log rows (or a ``{seed: rows}`` mapping, taken in its order).
    The "Avg. Time per Epoch" of Tables 5.6-5.12. No trained epoch at all is a ValueError.
    """
    runs = list(runs.values()) if isinstance(runs, dict) else list(runs)
    times = [row["train_time_s"] + row["eval_time_s"] for rows in runs for row in trained_rows(rows)]
    if not times:
        raise ValueError("no trained epochs (epoch >= 1) in these rows")
    return float(np.mean(times))


def epoch_cpu_seconds(runs) -> float:
    """Mean CPU seconds per trained epoch (the process's CPU time, all runs pooled), like :func:`epoch_seconds`.

    On shared cores the wall time of an epoch measures the neighbours as much as the run; its CPU time
    (wall time x the process's CPU share, both logged per epoch) is the cost of the run's own work.
    """
    runs = list(runs.values()) if isinstance(runs, dict) else list(runs)
    times = [row["wall_time_s"] * row["cpu_percent"] / 100.0 for rows in runs for row in trained_rows(rows)]
    if not times:
        raise ValueError("no trained epochs (epoch >= 1) in these rows")
    return float(np.mean(times))


def relative_speed_up(full_seconds: float, seconds: float) -> float:
    """How much faster per epoch than Full, in percent (Tables 5.6-5.12): 100 (t_Full / t - 1)."""
    return 100.0 * (full_seconds / seconds - 1.0)


def reduction_percent(part: float, whole: float) -> float:
    """How much smaller ``part`` is than ``whole``, in percent: 100 (1 - part / whole).

    Of parameters (actor and critic) or of layer sizes (the sum of the actor's hidden sizes, the
    "size reduction" of Table 5.1 and the resource tables: 99 % for [1, 1] out of [100, 100]).
    """
    return 100.0 * (1.0 - part / whole)


def late_window(n_trained: int) -> int:
    """How many last trained epochs form the late window: :data:`LATE_EPOCHS`, at most half of training.

    The cap keeps a 15-epoch classroom run's window (7) clear of its first rise, as 10 of the thesis's
    50 epochs are.
    """
    if n_trained < 2:
        raise ValueError(f"a late window needs at least 2 trained epochs, got {n_trained}")
    return max(2, min(LATE_EPOCHS, n_trained // 2))


def plateau_epoch(rows: list[dict], fraction: float = PLATEAU_FRACTION) -> int:
    """Sample efficiency (Section 5.2.1.1): the first trained epoch whose J reaches its plateau.

    The plateau is the mean J over the late window (:func:`late_window`); the run reaches it at the
    first trained epoch with J >= J_0 + fraction (plateau - J_0), J_0 the untrained agent's J (epoch 0).
    A run that ends below J_0 may "reach" it at epoch 1 (or, if no epoch does, at its last): read the
    number with the J it plateaus at.
    """
    if not 0.0 < fraction <= 1.0:
        raise ValueError(f"fraction must lie in (0, 1], got {fraction!r}")
    trained = trained_rows(rows)
    start = [row["J"] for row in rows if row["epoch"] == 0]
    if not start:
        raise ValueError("plateau_epoch needs the untrained evaluation (epoch 0) in the rows")
    J = np.array([row["J"] for row in trained])
    plateau = J[-late_window(len(J)):].mean()
    target = start[0] + fraction * (plateau - start[0])
    return int(trained[int(np.argmax(J >= target))]["epoch"]) if (J >= target).any() else int(trained[-1]["epoch"])


def late_std(rows: list[dict]) -> float:
    """Convergence stability (Section 5.2.1.1): the standard deviation of J over the late window."""
    J = np.array([row["J"] for row in trained_rows(rows)])
    return float(J[-late_window(len(J)):].std())


def trajectory_gap(rows_a: list[dict], rows_b: list[dict], start: int = COINCIDE_FROM) -> float:
    """How far two runs' J trajectories lie apart: mean |J_a,e - J_b,e| over the epochs e >= ``start`` both have.

    Section 5.3 reads coinciding curves of Full and Ticket as winning-ticket behaviour; with a budget
    shorter than ``start`` epochs, the last half of training is used instead.
    """
    a = {row["epoch"]: row["J"] for row in trained_rows(rows_a)}
    b = {row["epoch"]: row["J"] for row in trained_rows(rows_b)}
    common = sorted(set(a) & set(b))
    if not common:
        raise ValueError("the two runs share no trained epoch")
    epochs = [e for e in common if e >= start] or common[len(common) // 2:]
    return float(np.mean([abs(a[e] - b[e]) for e in epochs]))


def run_resources(rows: list[dict]) -> dict:
    """A run's costs as Tables 5.6-5.12 report them, from its log (every epoch, the warm-up's included).

    total_time_s: the sum of the epochs' wall times; cpu_time_s: the process's CPU seconds over them;
    cpu_percent: their ratio (this process's share of one core, the tables' "Avg. CPU Load");
    peak_rss_mb: the process's peak memory.
    """
    wall = np.array([row["wall_time_s"] for row in rows])
    cpu = wall * np.array([row["cpu_percent"] for row in rows]) / 100.0
    return {"total_time_s": float(wall.sum()), "cpu_time_s": float(cpu.sum()),
            "cpu_percent": float(100.0 * cpu.sum() / wall.sum()) if wall.sum() > 0 else 0.0,
            "peak_rss_mb": float(max(row["peak_rss_mb"] for row in rows))}


def branch_logs(folder: str | Path, seeds) -> dict:
    """``{branch: {seed: rows}}`` of a pipeline folder (``seed_<s>/<branch>/log.jsonl``).

    The same layout as ``pretrained.load_logs`` returns for the shipped runs.
    """
    folder = Path(folder)
    return {b: {int(s): read_log(folder / f"seed_{s}" / b) for s in seeds} for b in BRANCHES}


def box_stats(values) -> dict:
    """What a box of a box plot shows: quartiles (numpy's linear percentiles, as matplotlib), IQR, whiskers.

    The whiskers end at the furthest values within 1.5 IQR of the box (matplotlib's default, Section 5.2.1.2).
    """
    v = np.asarray(values, dtype=float).ravel()
    if v.size == 0 or not np.isfinite(v).all():
        raise ValueError(f"box_stats needs finite values, got {v!r}")
    q1, median, q3 = np.percentile(v, [25, 50, 75])
    iqr = q3 - q1
    inside = v[(v >= q1 - WHISKER * iqr) & (v <= q3 + WHISKER * iqr)]
    return {"n": int(v.size), "q1": float(q1), "median": float(median), "q3": float(q3), "iqr": float(iqr),
            "whisker_low": float(inside.min()), "whisker_high": float(inside.max()), "mean": float(v.mean()),
            "outliers": v[(v < inside.min()) | (v > inside.max())].tolist()}


def compare_boxes(values: dict, a: str = "ticket", b: str = "random_short") -> dict:
    """Branch ``a`` against ``b`` as their boxes show it: medians, gap, IQRs, and paired wins.

    ``exceeds_iqr`` is True when the gap between the medians is larger than the larger of the two IQRs;
    ``wins`` counts the seeds (paired by position) where ``a`` beat ``b``.
    """
    for name in (a, b):
        if name not in values:
            raise ValueError(f"no values for branch {name!r}; have {sorted(values)}")
    sa, sb = box_stats(values[a]), box_stats(values[b])
    gap = sa["median"] - sb["median"]
    paired = len(values[a]) == len(values[b])
    wins = int(np.sum(np.asarray(values[a]) > np.asarray(values[b]))) if paired else None
    return {"a": a, "b": b, "median_a": sa["median"], "median_b": sb["median"], "gap": gap,
            "iqr_a": sa["iqr"], "iqr_b": sb["iqr"], "larger_iqr": max(sa["iqr"], sb["iqr"]),
            "exceeds_iqr": bool(abs(gap) > max(sa["iqr"], sb["iqr"])), "n_a": sa["n"], "n_b": sb["n"],
            "wins": wins}


def judge(a, b, claim: str) -> tuple[str, dict]:
    """The verdict on a paired claim about per-seed scores ``a`` vs ``b`` (seed i of both shares start states).

    ``claim`` is ``"greater"`` (the thesis says A > B) or ``"parity"`` (A is on par with B). With the
    percentile bootstrap 95 % CI [lo, hi] of the mean paired difference A - B:
    greater: reproduced if lo > 0, contradicted if hi < 0, else inconclusive;
    parity: contradicted if the CI excludes 0 (either way: name the side), else "not contradicted"
    (few seeds cannot show equality, only fail to show a difference). Below ``MIN_SEEDS`` seeds the
    bootstrap is falsely confident (two values give a CI that excludes 0 whenever they agree in sign),
    so the verdict is "too few seeds (n)" whatever the numbers say. When A and B agree on every seed
    to ``TIE_RELATIVE`` of their size (e.g. two tiny networks ending at the same saturated policy,
    J 48.3533 vs 48.3536), a CI of width 0.001 would still exclude 0: that is a tie, not a
    difference, so "greater" is "contradicted (a tie)" and "parity" is "not contradicted".
    """
    diff = np.asarray(a, dtype=float) - np.asarray(b, dtype=float)
    scale = max(1.0, float(np.max(np.abs(a), initial=0.0)), float(np.max(np.abs(b), initial=0.0)))
    tie = diff.size > 0 and bool(np.all(np.abs(diff) <= TIE_RELATIVE * scale))
    lo, hi = stats.bootstrap_ci(diff, np.mean, 0.95, N_BOOT, seed=0)
    detail = {"mean_diff": float(diff.mean()), "ci95": [lo, hi], "n": int(diff.size),
              "p_paired": stats.paired_prob_greater(a, b)}
    if claim not in ("greater", "parity"):
        raise ValueError(f"claim must be 'greater' or 'parity', got {claim!r}")
    if diff.size < MIN_SEEDS:
        verdict = f"too few seeds ({diff.size})"
    elif tie:
        verdict = "contradicted (a tie)" if claim == "greater" else "not contradicted"
    elif claim == "greater":
        verdict = "reproduced" if lo > 0 else "contradicted" if hi < 0 else "inconclusive"
    elif claim == "parity":
        verdict = ("contradicted (lower)" if hi < 0 else "contradicted (higher)" if lo > 0
                   else "not contradicted")
    return verdict, detail


def hypothesis_1(gap_on, gap_off, n_boot: int = N_BOOT, seed: int = 0, min_seeds: int = MIN_SEEDS) -> dict:
    """Hypothesis 1 (Sections 4.1, 5.7) as a number: D = mean ticket gap without CSM - mean gap with it.

    Hypothesis 1: lottery tickets are found more effectively when the action space is the tangent
    space of the constraint manifold (ATACOM). Section 5.7 tests it by the ticket's gap to the full
    network it was pruned from: per seed s, g_s = J_full,s - J_ticket,s (final epoch; same seed,
    hence paired), and

        D = mean(g | CSM off) - mean(g | CSM on)            (H1 predicts D > 0)

    with the two-sample percentile bootstrap 95 % CI of :func:`.stats.bootstrap_difference_ci`
    (the sides resampled independently). The rule: fewer than ``min_seeds`` seeds on a side:
    "too few seeds"; the CI above 0: "supported"; below 0: "not supported (the opposite)";
    otherwise "inconclusive".
    """
    on, off = stats.as_sample(gap_on, "gap_on"), stats.as_sample(gap_off, "gap_off")
    if not (isinstance(min_seeds, int) and min_seeds >= 2):
        raise ValueError(f"min_seeds must be an integer >= 2, got {min_seeds!r}")
    lo, hi = stats.bootstrap_difference_ci(off, on, 0.95, n_boot, seed)
    verdict = ("too few seeds" if min(on.size, off.size) < min_seeds else
               "supported" if lo > 0 else "not supported (the opposite)" if hi < 0 else "inconclusive")
    return {"verdict": verdict, "D": float(off.mean() - on.mean()), "ci": (lo, hi), "n_on": int(on.size),
            "n_off": int(off.size), "mean_gap_on": float(on.mean()), "mean_gap_off": float(off.mean())}


def cell_data(cell_dir: Path, seeds: list[int]) -> dict:
    """Per branch: per-seed final J, best J, final R and C_max, all trained-epoch J, mean seconds per epoch,
    the learning dynamics (:func:`plateau_epoch`, :func:`late_std`, :func:`trajectory_gap` to Full), the
    run's costs (:func:`run_resources`) and the last evaluation's outcome means (``final_outcomes``).

    Per seed, from its ``pruning.json``: the small branches' actor (``hidden``) and critic
    (``critic_hidden``) sizes; Ticket and Random Short share both (``PipelineSpec.small_config``).
    ``reference``: the cell's reference policies (its ``summary.json``), if the cell has a report.
    """
    cell_dir = Path(cell_dir)
    data = {}
    all_logs = branch_logs(cell_dir, seeds)
    full_logs = list(all_logs["full"].values())
    for branch, per_seed in all_logs.items():
        logs = list(per_seed.values())
        trained = [trained_rows(rows) for rows in logs]
        data[branch] = {
            "final_J": [rows[-1]["J"] for rows in logs], "best_J": [max(r["J"] for r in t) for t in trained],
            "final_R": [rows[-1]["R"] for rows in logs], "final_C_max": [rows[-1]["C_max"] for rows in logs],
            "all_J": [r["J"] for t in trained for r in t], "epoch_s": epoch_seconds(logs),
            "epoch_cpu_s": epoch_cpu_seconds(logs),
            "plateau_epoch": [plateau_epoch(rows) for rows in logs], "late_std": [late_std(rows) for rows in logs],
            "gap_to_full": [trajectory_gap(rows, full) for rows, full in zip(logs, full_logs)],
            "resources": [run_resources(rows) for rows in logs],
            "final_outcomes": [rows[-1].get("outcomes", {}) for rows in logs]}
    found = {s: json.loads((cell_dir / f"seed_{s}" / "pruning.json").read_text()) for s in seeds}
    data["hidden"] = {s: found[s]["actor_hidden"] for s in seeds}
    data["critic_hidden"] = {s: found[s]["critic_hidden"] for s in seeds}
    summary = json.loads((cell_dir / "summary.json").read_text()) if (cell_dir / "summary.json").exists() else {}
    data["reference"] = summary.get("reference_policies", {})
    # actor + critic of the report's agents (report.branch_summary counts the live networks' tensors)
    data["parameters"] = {b: row["parameters"] for b, row in summary.get("branches", {}).items()}
    return data
