"""The three branches' returns and constraint violations, from logs (notebooks 06-08): Figs. 5.2 and 5.4.

One of the course's study modules, split by theme: what the logs of a pipeline say (this module), the
resources a run used (:mod:`.resources`), episodes played, animated and compared across engines
(:mod:`.replays`), and a live pipeline run (:mod:`.live_runs`). Notebooks 06, 07 and 08 each use all four on a
different task, so a module per notebook would hold the same code three times.

* final and trained-epoch values, learning curves, seconds per epoch (:func:`final_values`, ...);
* Fig. 5.2: box plots of J per branch (:func:`plot_returns`, :func:`plot_final_returns`) with the task's
  reference policies on the same start states as dashed lines (:func:`draw_references`); 10-epoch moving
  means with a +-1 sd band over seeds (Section 5.2.1.1);
* what a verdict on the ticket is about: its paired differences to Full and to Random Short with the
  analysis layer's CIs, on their own scale (:func:`final_differences`, :func:`draw_paired_differences`);
* how firm a verdict is: the same seeds run twice on two arithmetic paths (:func:`rerun_final_values`,
  :func:`plot_paired_gaps`);
* Fig. 5.4: box plots of C_max per branch (:func:`plot_constraint`).

Logs are ``{branch: {seed: [epoch rows]}}``, as ``pretrained.load_logs`` returns them (row 0 is the
untrained agent's evaluation). Statistics and verdicts are :mod:`trikaya_lite.experiment.analysis`'s.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..experiment.analysis import BRANCH_COLOURS, BRANCH_LABELS, BRANCHES, WHISKER, epoch_seconds
from ..experiment.analysis import cell_data, compare_boxes, judge
from ..experiment.report import moving_average
from ..experiment.results import RESULTS_DIR
from ..experiment.sweep import complete_cells

__all__ = [
    "BRANCHES",
    "BRANCH_COLOURS",
    "BRANCH_LABELS",
    "COLOURS",
    "LABELS",
    "PAIRED_CLAIMS",
    "compare",
    "describe_comparison",
    "draw_paired_differences",
    "draw_references",
    "final_differences",
    "final_values",
    "learning_curves",
    "paired_difference",
    "plot_constraint",
    "plot_final_returns",
    "plot_paired_gaps",
    "plot_returns",
    "rerun_final_values",
    "time_per_epoch",
    "trained_values",
]


LABELS = BRANCH_LABELS  # the analysis layer's branches, labels and colours, under the names notebooks use
COLOURS = BRANCH_COLOURS
compare = compare_boxes  # the analysis layer's comparison of two boxes, under the notebooks' name


# ---------------------------------------------------------------------------------- logs
def _checked_logs(logs) -> dict:
    """The logs in the thesis's branch order, after checking that every branch has seeds with rows."""
    if not isinstance(logs, dict) or not logs:
        raise ValueError(f"logs must be a non-empty {{branch: {{seed: rows}}}} dict, got {type(logs).__name__}")
    unknown = sorted(set(logs) - set(BRANCHES))
    if unknown:
        raise ValueError(f"unknown branches {unknown}; expected some of {list(BRANCHES)}")
    for branch, seeds in logs.items():
        if not isinstance(seeds, dict) or not seeds:
            raise ValueError(f"branch {branch!r} has no seeds: got {seeds!r}")
        for seed, rows in seeds.items():
            if not rows:
                raise ValueError(f"branch {branch!r}, seed {seed!r} has no epoch rows")
    return {b: logs[b] for b in BRANCHES if b in logs}


def _value(row: dict, metric: str) -> float:
    if metric not in row:
        raise ValueError(f"the log rows have no column {metric!r}; they have {sorted(row)}")
    return float(row[metric])


def final_values(logs, metric: str = "J") -> dict[str, np.ndarray]:
    """The last epoch's ``metric`` of every seed, per branch (seeds in sorted order, so branches pair up)."""
    return {
        b: np.array([_value(seeds[s][-1], metric) for s in sorted(seeds)]) for b, seeds in _checked_logs(logs).items()
    }


def trained_values(logs, metric: str = "J") -> dict[str, np.ndarray]:
    """``metric`` of every trained epoch (epoch >= 1) of every seed, per branch: what Fig. 5.2's boxes summarise."""
    return {
        b: np.array([_value(r, metric) for s in sorted(seeds) for r in seeds[s] if r["epoch"] >= 1])
        for b, seeds in _checked_logs(logs).items()
    }


def learning_curves(logs, metric: str = "J", window: int = 10) -> dict[str, dict]:
    """Per branch: every seed's ``window``-epoch trailing moving mean, their mean and sd over seeds (Fig. 5.2, right)."""
    if window < 1:
        raise ValueError(f"window must be a positive number of epochs, got {window!r}")
    curves = {}
    for branch, seeds in _checked_logs(logs).items():
        lengths = {s: len(rows) for s, rows in seeds.items()}
        if len(set(lengths.values())) != 1:
            raise ValueError(
                f"branch {branch!r}: the seeds have different numbers of epochs {lengths}; "
                f"finish the interrupted runs first"
            )
        raw = np.array([[_value(r, metric) for r in seeds[s]] for s in sorted(seeds)])
        smooth = np.array([moving_average(run, window) for run in raw])
        epochs = np.array([r["epoch"] for r in seeds[min(seeds)]])
        curves[branch] = {"epochs": epochs, "raw": raw, "curves": smooth, "mean": smooth.mean(0), "std": smooth.std(0)}
    return curves


def time_per_epoch(rows_by_seed) -> float:
    """Mean seconds per trained epoch (training plus its evaluation, epochs >= 1, all seeds pooled).

    The "Avg. Time per Epoch" column of Tables 5.6-5.12: :func:`.analysis.epoch_seconds`, as the
    pipeline summary computes it.
    """
    return epoch_seconds(rows_by_seed)


def describe_comparison(
    values: dict, a: str = "ticket", b: str = "random_short", what: str = "final J", pairs: str = "paired seeds"
) -> str:
    """One sentence comparing two boxes, worded from the numbers (true whichever way they come out).

    ``pairs`` names what position i of the two arrays shares (the seed; for pooled epochs, seed and epoch).
    """
    c = compare_boxes(values, a, b)
    name_a, name_b = LABELS.get(a, a), LABELS.get(b, b)
    if c["gap"] > 0:
        head = f"{name_a}'s median {what} ({c['median_a']:.2f}) is above {name_b}'s ({c['median_b']:.2f}) by {c['gap']:.2f}"
    elif c["gap"] < 0:
        head = (
            f"{name_a}'s median {what} ({c['median_a']:.2f}) is below {name_b}'s ({c['median_b']:.2f}) by "
            f"{-c['gap']:.2f}"
        )
    else:
        head = f"{name_a} and {name_b} have the same median {what} ({c['median_a']:.2f})"
    n = f"{c['n_a']} values" if c["n_a"] != c["n_b"] else f"{c['n_a']} value{'s' if c['n_a'] != 1 else ''} each"
    if c["exceeds_iqr"]:
        spread = (
            f"that gap is larger than the wider of the two boxes (IQR {c['larger_iqr']:.2f}), so the "
            f"difference stands out from the spread ({n})"
        )
    else:
        spread = (
            f"that gap is not larger than the wider of the two boxes (IQR {c['larger_iqr']:.2f}), so it "
            f"lies within the spread ({n}) and does not separate the two"
        )
    wins = "" if c["wins"] is None else f"; {name_a} is ahead in {c['wins']} of {c['n_a']} {pairs}"
    return f"{head}; {spread}{wins}."


# ---------------------------------------------------------------------------------- figures 5.2 and 5.4
def _figure(width: float, height: float, ncols: int = 1):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), layout="constrained")
    return fig, fig.subplots(1, ncols)


def _boxes(ax, values: dict, points: bool = False) -> None:
    branches = list(values)
    parts = ax.boxplot(
        [values[b] for b in branches],
        tick_labels=[LABELS[b] for b in branches],
        patch_artist=True,
        widths=0.55,
        whis=WHISKER,
    )
    for patch, b in zip(parts["boxes"], branches):
        patch.set_facecolor(COLOURS[b])
        patch.set_alpha(0.45)
    for median in parts["medians"]:
        median.set_color("black")
    if points:  # few values: show every one of them beside its box
        for i, b in enumerate(branches, start=1):
            v = np.asarray(values[b])
            offsets = np.linspace(-0.12, 0.12, v.size) if v.size > 1 else np.zeros(1)
            ax.scatter(i + 0.36 + offsets, v, s=14, color=COLOURS[b], edgecolor="black", lw=0.4, zorder=3)


def draw_references(
    ax, references: dict | None, metric: str = "J", label: bool = True, ls: str = "--", suffix: str = ""
) -> None:
    """The reference policies' ``metric`` on the same start states, as dashed lines named at the right edge.

    Lines closer than about a label's height share their labels without overlapping them (Fig. 5.2's "random
    policy" and "zero policy" were once drawn on top of each other): of two, the lower is named below its line and
    the upper above; three or more get one label above the highest."""
    lines = sorted(((float(m[metric]), name) for name, m in (references or {}).items() if metric in m))
    for value, _ in lines:
        ax.axhline(value, color="0.45", ls=ls, lw=0.9, zorder=1)
    if not label or not lines:
        return
    low, high = ax.get_ylim()
    close = 0.05 * max(high - low, 1e-12)
    clusters = [[lines[0]]]
    for value, name in lines[1:]:
        if value - clusters[-1][-1][0] < close:
            clusters[-1].append((value, name))
        else:
            clusters.append([(value, name)])

    def name_at(text: str, value: float, above: bool = True) -> None:
        ax.annotate(
            text,
            (1.0, value),
            xycoords=("axes fraction", "data"),
            xytext=(-3, 2 if above else -2),
            textcoords="offset points",
            ha="right",
            va="bottom" if above else "top",
            fontsize=7,
            color="0.35",
        )

    for cluster in clusters:
        if len(cluster) == 2:
            (lower, lower_name), (upper, upper_name) = cluster
            name_at(f"{lower_name} policy{suffix}", lower, above=False)
            name_at(f"{upper_name} policy{suffix}", upper)
        elif len(cluster) > 2:
            name_at(" / ".join(name for _, name in reversed(cluster)) + f" policies{suffix}", cluster[-1][0])
        else:
            name_at(f"{cluster[0][1]} policy{suffix}", cluster[0][0])


def plot_returns(logs, references: dict | None = None, metric: str = "J", window: int = 10, title: str | None = None):
    """Fig. 5.2: box plots of ``metric`` over every trained epoch of every seed (left) and the ``window``-epoch
    moving means, mean over seeds with a +-1 sd band and the raw evaluations as dots (right)."""
    fig, (box, curve) = _figure(11.0, 4.0, ncols=2)
    _boxes(box, trained_values(logs, metric))
    draw_references(box, references, metric)
    box.set_ylabel(f"{metric} per evaluation (all trained epochs)")
    box.set_title("every trained epoch of every seed (box: IQR, line: median)", fontsize=9)
    curves = learning_curves(logs, metric, window)
    for b, c in curves.items():
        curve.plot(c["epochs"], c["mean"], color=COLOURS[b], lw=2, label=f"{LABELS[b]} ({len(c['raw'])} seeds)")
        curve.fill_between(c["epochs"], c["mean"] - c["std"], c["mean"] + c["std"], color=COLOURS[b], alpha=0.2)
        for run in c["raw"]:
            curve.scatter(c["epochs"], run, color=COLOURS[b], s=7, alpha=0.45)
    draw_references(curve, references, metric)
    curve.xaxis.get_major_locator().set_params(integer=True)
    curve.set_xlabel("epoch (0: before training)")
    curve.set_ylabel(f"{metric}, {window}-epoch moving mean")
    curve.set_title(f"learning curves (band: +-1 sd over seeds; dots: raw {metric})", fontsize=9)
    curve.legend(fontsize=8, loc="best")
    if title:
        fig.suptitle(title, fontsize=10)
    return fig


PAIRED_CLAIMS = {  # the ticket's two claims, as paired differences of a seed's final score (analysis.judge)
    "full": ("Ticket − Full", "parity", "on par?"),  # it matches the network it came from
    "random_short": ("Ticket − Random Short", "greater", "ticket ahead?"),  # it beats a fresh network of its shape
}


def paired_difference(ticket, other, claim: str) -> dict:
    """Ticket - other per seed (paired by position), its mean, 95 % CI and verdict under ``claim``
    (``analysis.judge``: "greater" or "parity")."""
    verdict, detail = judge(ticket, other, claim)
    return {
        "per_seed": np.asarray(ticket, dtype=float) - np.asarray(other, dtype=float),
        "mean": detail["mean_diff"],
        "ci": tuple(detail["ci95"]),
        "n": detail["n"],
        "verdict": verdict,
        "claim": claim,
    }


def draw_paired_differences(ax, differences: dict, metric: str = "J") -> None:
    """Every seed's difference (dots), the mean and its 95 % CI (a diamond with bars) per comparison
    (``{"full" | "random_short": paired_difference(...)}``), on the differences' own scale with 0 as a line."""
    jitter = np.random.default_rng(0)
    names = list(differences)
    for k, other in enumerate(names):
        diff, colour = differences[other], COLOURS[other]
        ax.scatter(
            k + jitter.uniform(-0.1, 0.1, len(diff["per_seed"])),
            diff["per_seed"],
            color=colour,
            edgecolor="k",
            lw=0.5,
            s=26,
            zorder=3,
            alpha=0.8,
        )
        lo, hi = diff["ci"]
        ax.errorbar(
            [k + 0.28],
            [diff["mean"]],
            yerr=[[diff["mean"] - lo], [hi - diff["mean"]]],
            fmt="D",
            color=colour,
            mec="k",
            ms=6,
            capsize=5,
            lw=2,
            zorder=4,
        )
    ax.axhline(0.0, color="black", lw=0.8)
    ax.set_xticks(
        range(len(names)),
        [f"{PAIRED_CLAIMS[o][0]}\n{PAIRED_CLAIMS[o][2]} {differences[o]['verdict']}" for o in names],
        fontsize=8,
    )
    ax.set_xlim(-0.5, len(names) - 0.3)
    ax.set_ylabel(f"paired difference of final {metric}")


def final_differences(logs, metric: str = "J") -> dict:
    """:func:`paired_difference` of the final ``metric``: Ticket against Full and against Random Short, over the
    seeds both branches have."""
    logs = _checked_logs(logs)
    out = {}
    for other, (_, claim, _) in PAIRED_CLAIMS.items():
        if "ticket" in logs and other in logs:
            seeds = sorted(set(logs["ticket"]) & set(logs[other]))
            out[other] = paired_difference(
                [_value(logs["ticket"][s][-1], metric) for s in seeds],
                [_value(logs[other][s][-1], metric) for s in seeds],
                claim,
            )
    return out


def plot_final_returns(logs, references: dict | None = None, metric: str = "J", title: str | None = None):
    """Left: box plots of the final epoch's ``metric``, one value per seed, every value drawn beside its box,
    with the reference policies. Right: what a verdict on the ticket is about, the paired differences Ticket −
    Full and Ticket − Random Short per seed with their mean and 95 % CI (:func:`final_differences`), on their
    own scale: a gap of a fraction of a point is invisible on the left and readable here."""
    fig, (ax, right) = _figure(11.0, 4.0, ncols=2)
    _boxes(ax, final_values(logs, metric), points=True)
    draw_references(ax, references, metric)
    ax.set_ylabel(f"final {metric} (last epoch), one dot per seed")
    ax.set_title(title or f"final {metric} per seed", fontsize=9)
    draw_paired_differences(right, final_differences(logs, metric), metric)
    right.set_title("the ticket's paired differences: per seed, mean and 95 % CI", fontsize=9)
    return fig


def rerun_final_values(task: str, sweeps: tuple[str, ...] = ("main", "main_auto"), results_dir=None) -> dict:
    """Per committed sweep (default: the main sweep on the numpy update and its re-run on
    ``update_backend='auto'``), the task's final J per branch over the seeds every sweep completed:
    ``{sweep: {branch: array over seeds}}``, plus ``"seeds"``. Read from ``pretrained/results``."""
    root = Path(results_dir) if results_dir is not None else RESULTS_DIR
    cells = {}
    for name in sweeps:
        found = [
            (cell_dir, seeds)
            for _, spec, cell_dir, seeds in complete_cells(root / name)
            if spec.task == task and spec.csm and seeds
        ]
        if not found:
            raise ValueError(f"sweep {name!r} under {root} has no complete run of task {task!r}")
        cells[name] = found[0]
    seeds = sorted(set.intersection(*(set(s) for _, s in cells.values())))
    if not seeds:
        raise ValueError(f"the sweeps {list(sweeps)} share no complete seed of task {task!r}")
    out = {
        name: {b: np.array(v["final_J"]) for b, v in cell_data(cell_dir, seeds).items() if b in BRANCHES}
        for name, (cell_dir, _) in cells.items()
    }
    return {**out, "seeds": seeds}


def plot_paired_gaps(runs: dict, a: str = "ticket", b: str = "random_short", title: str | None = None):
    """Each seed's final-J gap a − b in several runs of the same seeds (``runs``: as :func:`rerun_final_values`
    returns), one line per seed across the runs, with each run's verdict on 'a beats b' (:func:`judge`)."""
    names = [k for k in runs if k != "seeds"]
    gaps = np.array([runs[n][a] - runs[n][b] for n in names])  # [run, seed]
    fig, ax = _figure(6.2, 4.0)
    x = np.arange(len(names))
    for k, seed in enumerate(runs["seeds"]):
        ax.plot(x, gaps[:, k], "o-", alpha=0.7, label=f"seed {seed}")
    ax.axhline(0.0, color="0.5", lw=1)
    labels = []
    for n in names:
        verdict, detail = judge(list(runs[n][a]), list(runs[n][b]), "greater")
        lo, hi = detail["ci95"]
        labels.append(f"{n}\nmean {detail['mean_diff']:+.1f} [{lo:+.1f}, {hi:+.1f}]\n{verdict}")
    ax.set_xticks(x, labels, fontsize=8)
    ax.set_ylabel(f"final J: {LABELS.get(a, a)} − {LABELS.get(b, b)}, per seed")
    ax.legend(fontsize=7, ncols=2)
    ax.set_title(title or f"{LABELS.get(a, a)} − {LABELS.get(b, b)} in each run of the same seeds", fontsize=9)
    return fig


def plot_constraint(logs, metric: str = "C_max", title: str | None = None):
    """Fig. 5.4: box plots of ``metric`` (default the maximum violation C_max) over the trained epochs, log scale."""
    values = trained_values(logs, metric)
    fig, ax = _figure(6.2, 4.0)
    positive = {b: np.maximum(np.abs(v), 1e-12) for b, v in values.items()}  # log axis; C_max >= 0 here
    _boxes(ax, positive)
    ax.set_yscale("log")
    ax.set_ylabel(f"{metric} per evaluation (all trained epochs)")
    ax.set_title(
        title or f"constraint violation {metric}, every trained epoch of every seed (lower is safer)", fontsize=9
    )
    return fig
