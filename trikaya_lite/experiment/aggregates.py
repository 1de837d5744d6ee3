"""Cross-task aggregates in rliable's manner (Agarwal et al., 2021): every run's score on one scale, pooled.

Each task's score is normalised so that its zero policy scores 0 and its scripted policy 1 (the protocol's
``scripted``, reference policies scored on the same start states as the agents: :func:`.stats.normalise`). Then,
per branch, over all runs of all tasks: the IQM with a stratified bootstrap interval (:func:`.stats.aggregate_iqm`),
the run-score distribution (:func:`.stats.performance_profile`), and the probability that a run of one branch
beats a run of another on the same task (:func:`.stats.probability_of_improvement`). :func:`plot_aggregates`
draws the three; the results page prints :func:`aggregate_table`.
"""

from __future__ import annotations

import numpy as np

from . import stats
from .analysis import BRANCH_COLOURS, BRANCH_LABELS, BRANCHES

__all__ = ["aggregate_table", "normalised_scores", "plot_aggregates", "summary"]

PAIRS = (("ticket", "random_short"), ("ticket", "full"), ("full", "random_short"))


def normalised_scores(cells: dict, metric: str = "score_J", protocol=None) -> dict:
    """``{branch: {task: normalised per-seed values}}`` from ``cells`` (task -> :func:`.analysis.cell_data`)."""
    from .protocol import load_protocol

    protocol = protocol or load_protocol()
    out = {b: {} for b in BRANCHES}
    for task, data in cells.items():
        zero, scripted = protocol.j_range(task, data["reference"])
        for b in BRANCHES:
            out[b][task] = stats.normalise(data[b][metric], zero, scripted)
    return out


def summary(cells: dict, metric: str = "score_J", n_boot: int = 2000, seed: int = 0, protocol=None) -> dict:
    """Per branch the IQM (point, low, high) of the normalised scores, and P(A > B) for the pairs of :data:`PAIRS`."""
    scores = normalised_scores(cells, metric, protocol)
    tasks = sorted(next(iter(scores.values())))
    iqm = {b: stats.aggregate_iqm([scores[b][t] for t in tasks], n_boot=n_boot, seed=seed) for b in BRANCHES}
    poi = {
        (a, b): stats.probability_of_improvement([scores[a][t] for t in tasks], [scores[b][t] for t in tasks])
        for a, b in PAIRS
    }
    return {"tasks": tasks, "iqm": iqm, "poi": poi, "scores": scores}


def aggregate_table(cells: dict, metric: str = "score_J", protocol=None) -> list[str]:
    """The aggregates as markdown lines: IQM per branch and the probabilities of improvement. Tasks whose
    reference policies are missing (a cell without its report) cannot be normalised and are left out, by name."""
    from .protocol import load_protocol

    protocol = protocol or load_protocol()
    usable = {t: d for t, d in cells.items() if {"zero", protocol.scripted[t]} <= set(d["reference"])}
    left_out = [t for t in cells if t not in usable]
    note = f" Left out (no reference policies to normalise by): {', '.join(left_out)}." if left_out else ""
    if not usable:
        return [f"No task has the reference policies to normalise by.{note}", ""]
    s = summary(usable, metric, protocol=protocol)
    n = sum(len(v) for v in s["scores"]["full"].values())
    lines = ["| branch | IQM of the normalised score, 95 % stratified bootstrap CI |", "|---|---|"]
    lines += [
        f"| {BRANCH_LABELS[b]} | {s['iqm'][b][0]:.2f} [{s['iqm'][b][1]:.2f}, {s['iqm'][b][2]:.2f}] |" for b in BRANCHES
    ]
    poi = "; ".join(f"P({BRANCH_LABELS[a]} > {BRANCH_LABELS[b]}) = {p:.2f}" for (a, b), p in s["poi"].items())
    return [
        *lines,
        "",
        f"Over {n} runs per branch on {len(s['tasks'])} tasks. Probability of improvement (a run "
        f"of the first beats a run of the second on the same task, averaged over tasks): {poi}.{note}",
        "",
    ]


def plot_aggregates(cells: dict, metric: str = "score_J", taus=None, protocol=None):
    """Three panels: IQM with its stratified bootstrap interval per branch, the performance profiles (fraction
    of runs above each normalised score tau), and the probabilities of improvement. Returns the figure."""
    import matplotlib.pyplot as plt

    s = summary(cells, metric, protocol=protocol)
    taus = np.linspace(-0.25, 1.25, 61) if taus is None else np.asarray(taus, dtype=float)
    fig, (ax_iqm, ax_prof, ax_poi) = plt.subplots(1, 3, figsize=(12.0, 3.6))
    for i, b in enumerate(BRANCHES):
        point, lo, hi = s["iqm"][b]
        ax_iqm.errorbar(point, i, xerr=[[point - lo], [hi - point]], fmt="o", color=BRANCH_COLOURS[b], capsize=4)
        profile = stats.performance_profile([s["scores"][b][t] for t in s["tasks"]], taus)
        ax_prof.plot(taus, profile, color=BRANCH_COLOURS[b], label=BRANCH_LABELS[b])
    ax_iqm.set_yticks(range(len(BRANCHES)), [BRANCH_LABELS[b] for b in BRANCHES])
    ax_iqm.set_xlabel("IQM of normalised score (zero policy 0, scripted 1)")
    ax_prof.set_xlabel("normalised score τ")
    ax_prof.set_ylabel("fraction of runs with score > τ")
    ax_prof.legend(fontsize=8)
    labels = [f"{BRANCH_LABELS[a]} > {BRANCH_LABELS[b]}" for a, b in s["poi"]]
    ax_poi.barh(range(len(labels)), list(s["poi"].values()), color="0.6")
    ax_poi.axvline(0.5, color="0.3", lw=1, ls="--")
    ax_poi.set_yticks(range(len(labels)), labels, fontsize=8)
    ax_poi.set_xlim(0, 1)
    ax_poi.set_xlabel("probability of improvement")
    fig.suptitle(f"{len(s['tasks'])} tasks: {', '.join(s['tasks'])}", fontsize=9)
    fig.tight_layout()
    return fig
