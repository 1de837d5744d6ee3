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

__all__ = ["BRANCHES", "BRANCH_COLOURS", "BRANCH_LABELS", "MIN_SEEDS", "N_BOOT", "WHISKER", "box_stats",
           "branch_logs", "cell_data", "epoch_seconds", "hypothesis_1", "judge", "reduction_percent",
           "relative_speed_up", "trained_rows"]

BRANCHES = ("full", "ticket", "random_short")
BRANCH_LABELS = {"full": "Full", "ticket": "Ticket (LTH)", "random_short": "Random Short"}
BRANCH_COLOURS = {"full": "tab:green", "ticket": "tab:blue", "random_short": "tab:orange"}   # the thesis's colours
N_BOOT = 10_000
MIN_SEEDS = 3
WHISKER = 1.5   # matplotlib's default: whiskers reach the furthest point within 1.5 IQR of the box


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


def relative_speed_up(full_seconds: float, seconds: float) -> float:
    """How much faster per epoch than Full, in percent (Tables 5.6-5.12): 100 (t_Full / t - 1)."""
    return 100.0 * (full_seconds / seconds - 1.0)


def reduction_percent(part: float, whole: float) -> float:
    """How much smaller ``part`` is than ``whole``, in percent: 100 (1 - part / whole).

    Of parameters (actor and critic) or of layer sizes (the sum of the actor's hidden sizes, the
    "size reduction" of Table 5.1 and the resource tables: 99 % for [1, 1] out of [100, 100]).
    """
    return 100.0 * (1.0 - part / whole)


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


def judge(a, b, claim: str) -> tuple[str, dict]:
    """The verdict on a paired claim about per-seed scores ``a`` vs ``b`` (seed i of both shares start states).

    ``claim`` is ``"greater"`` (the thesis says A > B) or ``"parity"`` (A is on par with B). With the
    percentile bootstrap 95 % CI [lo, hi] of the mean paired difference A - B:
    greater: reproduced if lo > 0, contradicted if hi < 0, else inconclusive;
    parity: contradicted if the CI excludes 0 (either way: name the side), else "not contradicted"
    (few seeds cannot show equality, only fail to show a difference). Below ``MIN_SEEDS`` seeds the
    bootstrap is falsely confident (two values give a CI that excludes 0 whenever they agree in sign),
    so the verdict is "too few seeds (n)" whatever the numbers say.
    """
    diff = np.asarray(a, dtype=float) - np.asarray(b, dtype=float)
    lo, hi = stats.bootstrap_ci(diff, np.mean, 0.95, N_BOOT, seed=0)
    detail = {"mean_diff": float(diff.mean()), "ci95": [lo, hi], "n": int(diff.size),
              "p_paired": stats.paired_prob_greater(a, b)}
    if claim not in ("greater", "parity"):
        raise ValueError(f"claim must be 'greater' or 'parity', got {claim!r}")
    if diff.size < MIN_SEEDS:
        verdict = f"too few seeds ({diff.size})"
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
    """Per branch: per-seed final J, best J, final R and C_max, all trained-epoch J, mean seconds per epoch.

    Per seed, from its ``pruning.json``: the small branches' actor (``hidden``) and critic
    (``critic_hidden``) sizes; Ticket and Random Short share both (``PipelineSpec.small_config``).
    ``reference``: the cell's reference policies (its ``summary.json``), if the cell has a report.
    """
    cell_dir = Path(cell_dir)
    data = {}
    for branch, per_seed in branch_logs(cell_dir, seeds).items():
        logs = list(per_seed.values())
        trained = [trained_rows(rows) for rows in logs]
        data[branch] = {
            "final_J": [rows[-1]["J"] for rows in logs], "best_J": [max(r["J"] for r in t) for t in trained],
            "final_R": [rows[-1]["R"] for rows in logs], "final_C_max": [rows[-1]["C_max"] for rows in logs],
            "all_J": [r["J"] for t in trained for r in t], "epoch_s": epoch_seconds(logs)}
    found = {s: json.loads((cell_dir / f"seed_{s}" / "pruning.json").read_text()) for s in seeds}
    data["hidden"] = {s: found[s]["actor_hidden"] for s in seeds}
    data["critic_hidden"] = {s: found[s]["critic_hidden"] for s in seeds}
    summary = cell_dir / "summary.json"
    data["reference"] = json.loads(summary.read_text())["reference_policies"] if summary.exists() else {}
    return data
