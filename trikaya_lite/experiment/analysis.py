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
  constraint manifold, both on t intervals (:mod:`.stats`); :func:`decide` and :func:`decide_family` for the
  claims of the protocol (docs/protocol.md), corrected within their family.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from . import stats
from .logs import read_log

__all__ = [
    "BRANCHES",
    "BRANCH_COLOURS",
    "BRANCH_LABELS",
    "COINCIDE_FROM",
    "LATE_EPOCHS",
    "MIN_SEEDS",
    "N_BOOT",
    "PLATEAU_FRACTION",
    "TIE_RELATIVE",
    "WHISKER",
    "box_stats",
    "branch_logs",
    "cell_data",
    "compare_boxes",
    "csm_off_full_gain",
    "decide",
    "decide_family",
    "epoch_cpu_seconds",
    "epoch_seconds",
    "hypothesis_1",
    "judge",
    "last_k_mean",
    "late_std",
    "late_window",
    "plateau_epoch",
    "reduction_percent",
    "relative_speed_up",
    "run_resources",
    "trained_rows",
    "trajectory_gap",
]

BRANCHES = ("full", "ticket", "random_short")
BRANCH_LABELS = {"full": "Full", "ticket": "Ticket (LTH)", "random_short": "Random Short"}
BRANCH_COLOURS = {"full": "tab:green", "ticket": "tab:blue", "random_short": "tab:orange"}  # the thesis's colours
N_BOOT = 10_000
MIN_SEEDS = 3
TIE_RELATIVE = 1e-3  # A and B within 0.1 % of their size on every seed: a tie (judge)
WHISKER = 1.5  # matplotlib's default: whiskers reach the furthest point within 1.5 IQR of the box
PLATEAU_FRACTION = 0.9  # "reaches its plateau": 90 % of the way from the untrained J to the late level
LATE_EPOCHS = 10  # the late window of convergence stability: the thesis's 10-epoch moving window
COINCIDE_FROM = 11  # Section 5.3: "after about 11 epochs, the Baseline (Full) and Ticket branches" coincide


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
    plateau = J[-late_window(len(J)) :].mean()
    target = start[0] + fraction * (plateau - start[0])
    return int(trained[int(np.argmax(J >= target))]["epoch"]) if (J >= target).any() else int(trained[-1]["epoch"])


def late_std(rows: list[dict]) -> float:
    """Convergence stability (Section 5.2.1.1): the standard deviation of J over the late window."""
    J = np.array([row["J"] for row in trained_rows(rows)])
    return float(J[-late_window(len(J)) :].std())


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
    epochs = [e for e in common if e >= start] or common[len(common) // 2 :]
    return float(np.mean([abs(a[e] - b[e]) for e in epochs]))


def run_resources(rows: list[dict]) -> dict:
    """A run's costs as Tables 5.6-5.12 report them, from its log (every epoch, the warm-up's included).

    total_time_s: the sum of the epochs' wall times; cpu_time_s: the process's CPU seconds over them;
    cpu_percent: their ratio (this process's share of one core, the tables' "Avg. CPU Load");
    peak_rss_mb: the process's peak memory.
    """
    wall = np.array([row["wall_time_s"] for row in rows])
    cpu = wall * np.array([row["cpu_percent"] for row in rows]) / 100.0
    return {
        "total_time_s": float(wall.sum()),
        "cpu_time_s": float(cpu.sum()),
        "cpu_percent": float(100.0 * cpu.sum() / wall.sum()) if wall.sum() > 0 else 0.0,
        "peak_rss_mb": float(max(row["peak_rss_mb"] for row in rows)),
    }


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
    return {
        "n": int(v.size),
        "q1": float(q1),
        "median": float(median),
        "q3": float(q3),
        "iqr": float(iqr),
        "whisker_low": float(inside.min()),
        "whisker_high": float(inside.max()),
        "mean": float(v.mean()),
        "outliers": v[(v < inside.min()) | (v > inside.max())].tolist(),
    }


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
    return {
        "a": a,
        "b": b,
        "median_a": sa["median"],
        "median_b": sb["median"],
        "gap": gap,
        "iqr_a": sa["iqr"],
        "iqr_b": sb["iqr"],
        "larger_iqr": max(sa["iqr"], sb["iqr"]),
        "exceeds_iqr": bool(abs(gap) > max(sa["iqr"], sb["iqr"])),
        "n_a": sa["n"],
        "n_b": sb["n"],
        "wins": wins,
    }


def judge(a, b, claim: str, confidence: float = 0.95) -> tuple[str, dict]:
    """The verdict on a paired claim about per-seed scores ``a`` vs ``b`` (seed i of both shares start states).

    ``claim`` is ``"greater"`` (the thesis says A > B) or ``"parity"`` (A is on par with B). The interval is the
    paired Student t interval of the mean difference A - B (:func:`.stats.t_test`), which holds its nominal
    level at any n on normal data; a percentile bootstrap over five seeds holds about 84 % for a nominal 95 %
    (:func:`.stats.interval_coverage`). With the t interval [lo, hi] at ``confidence``:
    greater: reproduced if lo > 0, contradicted if hi < 0, else inconclusive;
    parity: contradicted if the interval excludes 0 (either way: name the side), else "not contradicted" (few
    seeds cannot show equality, only fail to show a difference; the protocol's claims test parity against a
    margin, :func:`decide`). Below ``MIN_SEEDS`` seeds the verdict is "too few seeds (n)" whatever the numbers say. When A and B agree on
    every seed to ``TIE_RELATIVE`` of their size (e.g. two tiny networks ending at the same saturated policy,
    J 48.3533 vs 48.3536), an interval of width 0.001 would still exclude 0: that is a tie, not a difference, so
    "greater" is "contradicted (a tie)" and "parity" is "not contradicted".
    The detail also gives the exact sign-flip p (:func:`.stats.sign_flip_p`) and the t test's p.
    """
    if claim not in ("greater", "parity"):
        raise ValueError(f"claim must be 'greater' or 'parity', got {claim!r}")
    diff = np.asarray(a, dtype=float) - np.asarray(b, dtype=float)
    scale = max(1.0, float(np.max(np.abs(a), initial=0.0)), float(np.max(np.abs(b), initial=0.0)))
    tie = diff.size > 0 and bool(np.all(np.abs(diff) <= TIE_RELATIVE * scale))
    detail = {
        "mean_diff": float(diff.mean()) if diff.size else float("nan"),
        "n": int(diff.size),
        "p_paired": stats.paired_prob_greater(a, b),
        "ci95": [float("nan"), float("nan")],
        "p": float("nan"),
        "p_sign_flip": float("nan"),
    }
    if diff.size < MIN_SEEDS:
        return f"too few seeds ({diff.size})", detail
    t = stats.t_test(diff, confidence)
    lo, hi = t["ci"]
    detail.update(ci95=[lo, hi], p=t["p"], sd=t["sd"], p_sign_flip=stats.sign_flip_p(diff))
    if tie:
        verdict = "contradicted (a tie)" if claim == "greater" else "not contradicted"
    elif claim == "greater":
        verdict = "reproduced" if lo > 0 else "contradicted" if hi < 0 else "inconclusive"
    else:
        verdict = "contradicted (lower)" if hi < 0 else "contradicted (higher)" if lo > 0 else "not contradicted"
    return verdict, detail


def hypothesis_1(gap_on, gap_off, min_seeds: int = MIN_SEEDS, confidence: float = 0.95) -> dict:
    """Hypothesis 1 (Sections 4.1, 5.7) as a number: D = mean ticket gap without CSM - mean gap with it.

    Hypothesis 1: lottery tickets are found more effectively when the action space is the tangent
    space of the constraint manifold (ATACOM). Section 5.7 tests it by the ticket's gap to the full
    network it was pruned from: per seed s, g_s = J_full,s - J_ticket,s (same seed, hence paired), and

        D = mean(g | CSM off) - mean(g | CSM on)            (H1 predicts D > 0)

    with Welch's two-sample t interval at ``confidence`` (:func:`.stats.welch_test`; the two sides are separate
    runs) and the exact two-sample permutation p (:func:`.stats.permutation_p`). The rule: fewer than
    ``min_seeds`` seeds on a side: "too few seeds"; the interval above 0: "supported"; below 0: "not supported
    (the opposite)"; otherwise "inconclusive".
    """
    on, off = stats.as_sample(gap_on, "gap_on"), stats.as_sample(gap_off, "gap_off")
    if not (isinstance(min_seeds, int) and min_seeds >= 2):
        raise ValueError(f"min_seeds must be an integer >= 2, got {min_seeds!r}")
    out = {
        "D": float(off.mean() - on.mean()),
        "n_on": int(on.size),
        "n_off": int(off.size),
        "mean_gap_on": float(on.mean()),
        "mean_gap_off": float(off.mean()),
    }
    if min(on.size, off.size) < min_seeds:
        return {
            **out,
            "verdict": "too few seeds",
            "ci": (float("nan"), float("nan")),
            "p": float("nan"),
            "p_permutation": float("nan"),
        }
    w = stats.welch_test(off, on, confidence)
    lo, hi = w["ci"]
    verdict = "supported" if lo > 0 else "not supported (the opposite)" if hi < 0 else "inconclusive"
    return {**out, "verdict": verdict, "ci": (lo, hi), "p": w["p"], "p_permutation": stats.permutation_p(off, on)}


def last_k_mean(rows: list[dict], key: str = "J", k: int | None = None) -> float:
    """The protocol's score of a run (docs/protocol.md) on what its log holds: the mean of ``key`` over its last
    ``k`` trained epochs' evaluations (``k``: the protocol's ``last_k``). The protocol evaluates those agents on
    held-out start states; a log's rows are their evaluations on the training's own start states, the pilot's
    stand-in. A run of fewer than ``k`` trained epochs (the test preset's two) scores over all of them."""
    if k is None:
        from .protocol import load_protocol

        k = load_protocol().last_k
    trained = trained_rows(rows)
    if not trained or k < 1:
        raise ValueError(f"a last-{k} score needs k >= 1 and a trained epoch, the log has {len(trained)}")
    return float(np.mean([row[key] for row in trained[-k:]]))


def csm_off_full_gain(off: dict) -> float:
    """Hypothesis 1's effect as the thesis describes it (Sec. 5.7, Fig. 5.14): without CSM the ticket stays at its
    initial return while Full learns, and with CSM the ticket matches Full, so D = mean over seeds of Full's
    (CSM off) score minus its untrained J. ``off``: :func:`cell_data` of the CSM-off cell."""
    return float(np.mean(np.subtract(off["full"]["score_J"], off["full"]["initial_J"])))


def claim_values(data: dict, arm: str, metric: str) -> list:
    """One branch's per-seed values of a claim's metric in a cell (:func:`cell_data`): the run's score for J, R
    and C_max (the protocol's last-k mean, held-out where the runs have it), else the named statistic."""
    return data[arm][f"score_{metric}" if metric in ("J", "R", "C_max") else metric]


def decide(
    a,
    b,
    claim,
    task: str,
    protocol=None,
    reference: dict | None = None,
    thesis_delta: float | None = None,
    paired: bool = True,
) -> dict:
    """One claim of the protocol (:class:`.protocol.Claim`) on one task, before the family's correction.

    ``a``, ``b``: per-seed values of the claim's two arms (paired by seed, or two independent groups if
    ``paired`` is False, as Hypothesis 1's CSM-on and CSM-off gaps). 'greater': the two-sided t test of
    mean(a - b) = 0 (paired t, or Welch); 'parity': TOST of |mean(a - b)| < margin; 'noninferior': the one-sided
    t test of mean(a - b) < margin (margins: :meth:`.protocol.Protocol.margin`, ``reference`` the task's
    reference policies). Gives the t interval (1 - alpha for 'greater', the (1 - 2 alpha) interval the one-sided
    tests use otherwise), the exact sign-flip (paired) or permutation p, the BCa interval from
    ``bootstrap_min_n`` seeds on, and ``thesis_excluded``: the 95 % t interval excludes the thesis's effect
    ``thesis_delta`` (default: :meth:`.protocol.Protocol.thesis_delta`), at 1 - alpha. :func:`decide_family` turns the p-values
    into verdicts.
    """
    from .protocol import load_protocol

    protocol = protocol or load_protocol()
    x, y = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if paired and x.size != y.size:
        raise ValueError(f"{claim.name} on {task}: paired values need equal lengths, got {x.size} and {y.size}")
    n = int(min(x.size, y.size))
    delta = protocol.thesis_delta(claim, task) if thesis_delta is None else thesis_delta
    margin = protocol.margin(claim, task, reference)
    out = {
        "claim": claim.name,
        "task": task,
        "kind": claim.kind,
        "n": n,
        "margin": margin,
        "thesis_delta": delta,
        "paired": paired,
        "mean": float(x.mean() - y.mean()) if n else float("nan"),
    }
    if n < protocol.min_seeds:
        return {
            **out,
            "p": float("nan"),
            "ci": (float("nan"), float("nan")),
            "ci95": (float("nan"), float("nan")),
            "p_exact": float("nan"),
            "bca": None,
            "thesis_excluded": False,
            "tie": False,
        }
    alpha = protocol.alpha
    if paired:
        d = x - y
        t95, t2a = stats.t_test(d, 1 - alpha), stats.t_test(d, 1 - 2 * alpha)
        ci95, p_t = t95["ci"], t95["p"]
        p_exact = stats.sign_flip_p(d)
        bca = stats.bca_ci(d) if n >= protocol.bootstrap_min_n else None
        scale = max(1.0, float(np.abs(x).max()), float(np.abs(y).max()))
        tie = bool(np.all(np.abs(d) <= TIE_RELATIVE * scale))
        sd = t95["sd"]
    else:
        w95, w2a = stats.welch_test(x, y, 1 - alpha), stats.welch_test(x, y, 1 - 2 * alpha)
        t2a, ci95, p_t = w2a, w95["ci"], w95["p"]
        p_exact, bca, tie = stats.permutation_p(x, y), None, False
        sd = float(np.sqrt(x.var(ddof=1) + y.var(ddof=1)))
        d = None
    if claim.kind == "greater":
        p, ci = p_t, ci95
    elif claim.kind == "parity":
        p, ci = stats.tost(d, margin, alpha)["p"], t2a["ci"]
    else:
        p, ci = stats.noninferiority_p(d, margin), t2a["ci"]
    excluded = delta is not None and (ci95[1] < delta if delta > 0 else ci95[0] > delta)
    return {
        **out,
        "p": float(p),
        "ci": tuple(ci),
        "ci95": tuple(ci95),
        "p_exact": p_exact,
        "bca": bca,
        "thesis_excluded": bool(excluded),
        "tie": tie,
        "sd": sd,
    }


def decide_family(decisions: list[dict], protocol=None) -> list[dict]:
    """The verdicts of one family of :func:`decide` results, their p-values corrected together (the protocol's
    ``correction``: Holm, :func:`.stats.holm`; claims below ``min_seeds`` seeds are left out of it).

    greater: "reproduced" (adjusted p < alpha, a - b > 0), "contradicted" (adjusted p < alpha, a - b < 0; a tie,
    every seed equal to 0.1 %, is "contradicted (a tie)"), else "inconclusive". parity: "equivalent" (adjusted
    TOST p < alpha), "not equivalent" (the (1 - 2 alpha) interval wholly outside the margins), else "undecided".
    noninferior: "not above" (adjusted p < alpha), "above" (the interval wholly above the margin), else
    "undecided". Each verdict adds "thesis-sized effect excluded" when the 95 % interval excludes the thesis's
    effect (the ``thesis_excluded`` key, at 1 - alpha); exact p (sign-flip / permutation) above alpha while t decides is flagged in
    ``exact_agrees``.
    """
    from .protocol import load_protocol

    protocol = protocol or load_protocol()
    alpha = protocol.alpha
    judged = [i for i, d in enumerate(decisions) if d["n"] >= protocol.min_seeds]
    p = np.array([decisions[i]["p"] for i in judged])
    adjusted = stats.holm(p) if (protocol.correction == "holm" and p.size) else p
    out = []
    for i, d in enumerate(decisions):
        d = dict(d)
        if i not in judged:
            out.append({**d, "p_adjusted": float("nan"), "verdict": f"too few seeds ({d['n']})", "exact_agrees": None})
            continue
        q = float(adjusted[judged.index(i)])
        lo, hi = d["ci"]
        if d["kind"] == "greater":
            verdict = (
                "contradicted (a tie)"
                if d["tie"]
                else "inconclusive"
                if q >= alpha
                else "reproduced"
                if d["mean"] > 0
                else "contradicted"
            )
        elif d["kind"] == "parity":
            m = d["margin"]
            verdict = "equivalent" if q < alpha else "not equivalent" if (lo > m or hi < -m) else "undecided"
        else:
            verdict = "not above" if q < alpha else "above" if lo > d["margin"] else "undecided"
        decided = q < alpha and not d["tie"]
        agrees = None if d["kind"] != "greater" else (not decided) or d["p_exact"] < alpha
        out.append({**d, "p_adjusted": q, "verdict": verdict, "exact_agrees": agrees})
    return out


def _scores(cell_dir: Path, branch: str, seeds: list[int], logs: list, k: int) -> dict:
    """``score_J``, ``score_R``, ``score_C_max`` per seed and ``score_source``: the protocol's held-out score
    (each run's ``score.json``, :mod:`.heldout`) when the cell's runs have one, else :func:`last_k_mean` of the
    logs, the pilot's stand-in. A cell where some runs have it and others not is a ValueError naming them."""
    from .heldout import read_score

    held = {seed: read_score(cell_dir / f"seed_{seed}" / branch) for seed in seeds}
    missing = [seed for seed, score in held.items() if score is None]
    if missing and len(missing) < len(seeds):
        raise ValueError(
            f"{cell_dir}: {branch} has a held-out score.json for seeds {[s for s in seeds if s not in missing]} "
            f"but not for {missing}; score them all (rerun the sweep) or none"
        )
    if not missing:
        scores = {f"score_{key}": [held[seed][key] for seed in seeds] for key in ("J", "R", "C_max")}
        return {**scores, "score_source": "held-out"}
    scores = {f"score_{key}": [last_k_mean(rows, key, k) for rows in logs] for key in ("J", "R", "C_max")}
    return {**scores, "score_source": "training evaluations"}


def cell_data(cell_dir: Path, seeds: list[int]) -> dict:
    """Per branch: per-seed final J, best J, final R and C_max, the protocol's last-k score of J, R and C_max
    (``score_J`` ...: the runs' held-out ``score.json`` when they have one, else :func:`last_k_mean` of the logs;
    ``score_source`` says which, :func:`_scores`), the untrained J, all trained-epoch J, mean seconds per epoch,
    the learning dynamics (:func:`plateau_epoch`, :func:`late_std`, :func:`trajectory_gap` to Full), the
    run's costs (:func:`run_resources`) and the last evaluation's outcome means (``final_outcomes``).

    Per seed, from its ``pruning.json``: the small branches' actor (``hidden``) and critic
    (``critic_hidden``) sizes; Ticket and Random Short share both (``PipelineSpec.small_config``).
    ``reference``: the cell's reference policies (its ``summary.json``), if the cell has a report: on the
    protocol's held-out states when the runs' scores are (``reference_policies_heldout``), else on the training's.
    """
    from .protocol import load_protocol

    cell_dir = Path(cell_dir)
    data = {}
    k = load_protocol().last_k
    all_logs = branch_logs(cell_dir, seeds)
    full_logs = list(all_logs["full"].values())
    for branch, per_seed in all_logs.items():
        logs = list(per_seed.values())
        trained = [trained_rows(rows) for rows in logs]
        data[branch] = {
            "final_J": [rows[-1]["J"] for rows in logs],
            "best_J": [max(r["J"] for r in t) for t in trained],
            "final_R": [rows[-1]["R"] for rows in logs],
            "final_C_max": [rows[-1]["C_max"] for rows in logs],
            "all_J": [r["J"] for t in trained for r in t],
            "epoch_s": epoch_seconds(logs),
            "epoch_cpu_s": epoch_cpu_seconds(logs),
            "plateau_epoch": [plateau_epoch(rows) for rows in logs],
            "late_std": [late_std(rows) for rows in logs],
            "gap_to_full": [trajectory_gap(rows, full) for rows, full in zip(logs, full_logs)],
            "resources": [run_resources(rows) for rows in logs],
            "final_outcomes": [rows[-1].get("outcomes", {}) for rows in logs],
            "initial_J": [rows[0]["J"] for rows in logs],
            **_scores(cell_dir, branch, list(per_seed), logs, k),
        }
    found = {s: json.loads((cell_dir / f"seed_{s}" / "pruning.json").read_text()) for s in seeds}
    data["hidden"] = {s: found[s]["actor_hidden"] for s in seeds}
    data["critic_hidden"] = {s: found[s]["critic_hidden"] for s in seeds}
    summary = json.loads((cell_dir / "summary.json").read_text()) if (cell_dir / "summary.json").exists() else {}
    # margins and normalised scores compare a run's score with the references on the same start states
    held_out = all(data[b]["score_source"] == "held-out" for b in all_logs)
    if held_out and summary and "reference_policies_heldout" not in summary:
        raise ValueError(
            f"{cell_dir}: its runs are scored on the protocol's held-out states but its summary.json has no "
            f"reference policies there; rewrite the cell report (sweep FILE --report-only, where one seed's "
            f"agents are)"
        )
    data["reference"] = summary.get("reference_policies_heldout" if held_out else "reference_policies", {})
    # actor + critic of the report's agents (report.branch_summary counts the live networks' tensors)
    data["parameters"] = {b: row["parameters"] for b, row in summary.get("branches", {}).items()}
    return data
