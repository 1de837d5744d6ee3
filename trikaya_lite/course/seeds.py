"""How many seeds a verdict needs (notebook 09), on the course's own pilot runs.

The protocol's power analysis (:mod:`trikaya_lite.experiment.power`, docs/protocol.md) sizes each claim from the
committed five-seed pilot: the SD of the paired difference, its 95 % upper confidence bound, and the power of the
protocol's t test (:func:`trikaya_lite.experiment.stats.t_power`) at the thesis's effect and at half of it.
:func:`plot_power_curves` draws that power against the number of seeds; :func:`plot_cross_task_aggregates` draws the
pilot's rliable-style aggregates (:func:`trikaya_lite.experiment.aggregates.plot_aggregates`); :func:`plot_rerun_gaps`
sets a finished re-run (as many seeds as the power analysis asked for, held-out scores) beside the pilot, one panel
per task; :func:`plot_task_reruns` does it for one task, one panel per claim (notebooks 06-08).
"""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np

from ..experiment import stats
from ..experiment.power import LABEL, power_rows
from ..experiment.protocol import load_protocol

__all__ = [
    "power_curves",
    "plot_power_curves",
    "plot_cross_task_aggregates",
    "rerun_gaps",
    "plot_rerun_gaps",
    "task_reruns",
    "plot_task_reruns",
    "describe_task_reruns",
    "rerun_progress",
]


def power_curves(claim: str = "ticket_beats_short", n_max: int = 80, rows=None) -> dict:
    """``{task: {n, power_full, power_half, effect, sd, sd_bound, needed, n_pilot}}`` for a 'greater' claim of the
    protocol (``n_pilot``: the pilot's seeds the SD was estimated from).

    The power of the protocol's two-sided paired t test at n = 2 ... ``n_max`` seeds when the truth is the thesis's
    effect (``power_full``) or half of it (``power_half``), with the SD at its upper bound from the pilot, as the
    power analysis sizes the re-runs; ``needed`` is the analysis's own count (the first n reaching the power)."""
    protocol = load_protocol()
    kinds = {c.name: c.kind for c in protocol.claims.values()}
    if claim not in kinds:
        raise ValueError(f"unknown claim {claim!r}; the protocol's claims: {sorted(kinds)}")
    if kinds[claim] != "greater":
        raise ValueError(f"power_curves draws 'greater' claims; {claim!r} is a {kinds[claim]} claim")
    if not (isinstance(n_max, (int, np.integer)) and n_max >= 3):
        raise ValueError(f"n_max must be an integer of at least 3, got {n_max!r}")
    n = np.arange(2, n_max + 1)
    curves = {}
    for row in power_rows() if rows is None else rows:
        if row.claim != claim or row.effect is None or row.sd_bound <= 0:
            continue
        effect = abs(row.effect)
        curves[row.task] = {
            "n": n,
            "power_full": stats.t_power(effect, row.sd_bound, n, protocol.alpha, "greater", two_sample=row.two_sample),
            "power_half": stats.t_power(
                effect / 2, row.sd_bound, n, protocol.alpha, "greater", two_sample=row.two_sample
            ),
            "effect": effect,
            "sd": row.sd,
            "sd_bound": row.sd_bound,
            "needed": row.needed,
            "n_pilot": row.n_pilot,
        }
    return curves


def plot_power_curves(claim: str = "ticket_beats_short", n_max: int = 80, rows=None):
    """Power against seeds, one panel per task: at the thesis's effect (solid) and half of it (dashed); the pilot's
    seeds and the protocol's power marked. Returns the figure."""
    import matplotlib.pyplot as plt

    protocol = load_protocol()
    curves = power_curves(claim, n_max, rows)
    fig, axes = plt.subplots(1, len(curves), figsize=(3.2 * len(curves), 3.2), sharey=True, squeeze=False)
    for ax, (task, c) in zip(axes[0], curves.items()):
        ax.plot(c["n"], c["power_full"], color="tab:blue", label="at the thesis's Δ")
        ax.plot(c["n"], c["power_half"], color="tab:blue", ls="--", label="at half of it")
        ax.axhline(protocol.power, color="0.4", lw=1)
        ax.axvline(c["n_pilot"], color="tab:red", lw=1, ls=":", label=f"the pilot's {c['n_pilot']} seeds")
        for key, marker, offset in (("full", "o", (-6, 8)), ("half", "s", (4, -14))):
            needed = c["needed"].get(key)
            if needed is not None and needed <= n_max:
                ax.plot(needed, protocol.power, marker, color="tab:blue", ms=6)
                ax.annotate(
                    f"n = {needed}", (needed, protocol.power), textcoords="offset points", xytext=offset, fontsize=8
                )
        ax.set_title(
            f"{LABEL.get(task, task)}: Δ = {c['effect']:.3g}\nσ ≤ {c['sd_bound']:.3g} (pilot's SD {c['sd']:.3g})",
            fontsize=9,
        )
        ax.set_xscale("log")
        ticks = [t for t in (2, 5, 10, 20, 50, 100, 200) if t <= n_max]
        ax.set_xticks(ticks, [str(t) for t in ticks])
        ax.minorticks_off()
        ax.set_xlabel("seeds n (log scale)")
        ax.set_ylim(0, 1.02)
    axes[0][0].set_ylabel(f"power of the paired t test (α = {protocol.alpha:g})")
    axes[0][0].legend(fontsize=7, loc="lower right")
    fig.suptitle(f"claim {claim!r}: how often n seeds would detect the effect", fontsize=10)
    fig.tight_layout()
    return fig


def plot_cross_task_aggregates(metric: str = "score_J"):
    """The committed main sweep's runs pooled over the tasks with reference policies (zero = 0, scripted = 1):
    :func:`trikaya_lite.experiment.aggregates.plot_aggregates`. Returns the figure."""
    from ..experiment.aggregates import plot_aggregates
    from ..experiment.results import RESULTS_DIR, csm_on_cells

    protocol = load_protocol()
    cells = csm_on_cells(RESULTS_DIR / "main")
    usable = {t: d for t, d in cells.items() if {"zero", protocol.scripted[t]} <= set(d["reference"])}
    if not usable:
        raise ValueError("no task of the main sweep has the reference policies to normalise by")
    return plot_aggregates(usable, metric, protocol=protocol)


def _paired_claims(protocol) -> list[str]:
    """The protocol's claims on one cell's branches (Hypothesis 1 compares two cells and is left out)."""
    return [n for n, c in protocol.claims.items() if not c.a.startswith("csm_")]


def _check_paired_claim(claim: str, protocol) -> None:
    if claim not in _paired_claims(protocol):
        raise ValueError(
            f"a paired claim of the protocol is needed, one of {sorted(_paired_claims(protocol))}; got {claim!r}"
        )


@functools.lru_cache(maxsize=2)
def _rerun_state(root: str) -> tuple[dict, dict, dict]:
    """({task: {"pilot": cell, "re-run": cell}} for the finished re-runs, {side: {(claim, task): decision}}, {(claim,
    task): (label, number format)}): the results page's decisions
    (:func:`~trikaya_lite.experiment.results.protocol_decisions`) with the pilot alone and with the finished re-runs
    in, computed once for every claim."""
    from ..experiment.results import csm_off_cells, csm_on_cells, protocol_decisions, rerun_cells

    protocol = load_protocol()
    root = Path(root)
    pilot, off = csm_on_cells(root / "main"), csm_off_cells(root / "csm_off")
    finished = {t: r["data"] for t, r in rerun_cells(root).items() if "data" in r and t in pilot}
    decided, formats = {}, {}
    for side, cells in (("pilot", pilot), ("re-run", {**pilot, **finished})):
        rows = protocol_decisions(cells, off, protocol, csm_on=pilot)[0]
        decided[side] = {(d["claim"], t): d for _, t, d, _ in rows}
        formats |= {(d["claim"], t): (label, fmt) for label, t, d, fmt in rows}
    return {t: {"pilot": pilot[t], "re-run": data} for t, data in finished.items()}, decided, formats


def _root(results_dir) -> str:
    from ..experiment.results import RESULTS_DIR

    return str(Path(RESULTS_DIR if results_dir is None else results_dir).resolve())


def _sides(claim: str, cells: dict, decided: dict, task: str) -> dict:
    from ..experiment.analysis import claim_values

    c = load_protocol().claims[claim]
    return {
        side: {
            "diffs": np.subtract(claim_values(cell, c.a, c.metric), claim_values(cell, c.b, c.metric)),
            "decision": decided[side][claim, task],
        }
        for side, cell in cells.items()
    }


def rerun_gaps(claim: str = "ticket_beats_short", results_dir=None) -> dict:
    """Per task whose decisive re-run has finished (:func:`trikaya_lite.experiment.results.rerun_cells`), the
    claim's per-seed paired differences a − b in the pilot and in the re-run, each with its decision as the results
    page makes it (:func:`~trikaya_lite.experiment.results.protocol_decisions`, Holm within the claim's family):
    ``{task: {"pilot": {"diffs", "decision"}, "re-run": {...}}}``; ``{}`` while no re-run has finished."""
    _check_paired_claim(claim, load_protocol())
    finished, decided, _ = _rerun_state(_root(results_dir))
    return {task: _sides(claim, cells, decided, task) for task, cells in finished.items()}


def task_reruns(task: str, results_dir=None) -> dict:
    """One task's pilot and finished re-run, every paired claim of the protocol: ``{claim: {"pilot": {"diffs",
    "decision"}, "re-run": {...}}}`` as :func:`rerun_gaps` gives them; ``{}`` while its re-run has not finished
    (:func:`rerun_progress` says how far it is)."""
    from ..experiment.results import TASK_LABEL, rerun_cells

    if task not in TASK_LABEL:
        raise ValueError(f"unknown task {task!r}; the tasks: {sorted(TASK_LABEL)}")
    if "data" not in rerun_cells(Path(_root(results_dir))).get(task, {}):  # unfinished: no decisions to compute
        return {}
    finished, decided, _ = _rerun_state(_root(results_dir))
    return {claim: _sides(claim, finished[task], decided, task) for claim in _paired_claims(load_protocol())}


def describe_task_reruns(task: str, results_dir=None) -> str:
    """One task's claims in the pilot and in its finished re-run, as rows of the results page's protocol table
    (:func:`~trikaya_lite.experiment.results.protocol_row`: the same numbers, intervals and verdicts), in markdown;
    the re-run's progress while it has not finished."""
    from ..experiment.results import protocol_header, protocol_row

    claims = task_reruns(task, results_dir)
    if not claims:
        return rerun_progress(task, results_dir)
    protocol = load_protocol()
    _, _, formats = _rerun_state(_root(results_dir))
    lines = list(protocol_header(where="run"))
    for claim, sides in claims.items():
        label, fmt = formats[claim, task]
        lines += [protocol_row(protocol, g["decision"], label, task, fmt, where=side) for side, g in sides.items()]
    return "\n".join(lines)


def rerun_progress(task: str, results_dir=None) -> str:
    """A sentence: how many of the task's planned re-run seeds are committed, or that it has no re-run folder yet."""
    from ..experiment.results import TASK_LABEL, rerun_cells

    r = rerun_cells(Path(_root(results_dir))).get(task)
    name = TASK_LABEL.get(task, task)
    if r is None:
        return f"{name}'s decisive re-run has not started: docs/protocol.md, 'The re-runs', says how to run it."
    if r["complete"] == r["planned"]:
        return f"{name}'s decisive re-run is complete: {r['complete']} seeds."
    return (
        f"{name}'s decisive re-run has {r['complete']} of its {r['planned']} seeds committed; its verdicts wait for all "
        f"of them (deciding on the seeds that happen to be done would be optional stopping), so the pilot's stand."
    )


def _draw_rerun_panel(ax, claim: str, sides: dict, title: str) -> None:
    """One claim on one task: the pilot's and the re-run's per-seed differences, each mean with its interval, 0 and
    the thesis's Δ (or the parity margins), the verdict under each column."""
    from ..experiment.analysis import BRANCH_LABELS

    c = load_protocol().claims[claim]
    rng = np.random.default_rng(0)  # the dots' horizontal jitter only
    labels = []
    for x, (side, g) in enumerate(sides.items()):
        d = g["decision"]
        ax.plot(x + rng.uniform(-0.12, 0.12, len(g["diffs"])), g["diffs"], "o", alpha=0.45, color="tab:blue")
        ax.errorbar(
            x + 0.25,
            d["mean"],
            yerr=[[d["mean"] - d["ci"][0]], [d["ci"][1] - d["mean"]]],
            fmt="s",
            color="black",
            capsize=4,
        )
        excluded = "\nthesis's Δ excluded" if d.get("thesis_excluded") else ""
        labels.append(f"{side}, n = {d['n']}\n{d['verdict']}{excluded}")
    ax.axhline(0.0, color="0.5", lw=1)
    d = sides["re-run"]["decision"]
    if c.kind == "parity":
        for m in (-d["margin"], d["margin"]):
            ax.axhline(m, color="tab:green", ls="--", lw=1)
    elif c.kind == "noninferior":
        ax.axhline(d["margin"], color="tab:green", ls="--", lw=1, label="the margin")
        ax.legend(fontsize=7)
    elif d["thesis_delta"] is not None:
        ax.axhline(d["thesis_delta"], color="tab:red", ls="--", lw=1, label="the thesis's Δ")
        ax.legend(fontsize=7)
    ax.set_xticks([0, 1], labels, fontsize=8)
    ax.set_xlim(-0.5, 1.6)
    ax.set_title(title, fontsize=9)
    ax.set_ylabel(f"{c.metric} per seed: {BRANCH_LABELS[c.a]} − {BRANCH_LABELS[c.b]}", fontsize=8)


def plot_rerun_gaps(claim: str = "ticket_beats_short", results_dir=None):
    """The pilot and the finished re-run of each task side by side, one panel per task (:func:`_draw_rerun_panel`):
    one dot per seed (the paired difference of the claim), the mean and its t interval (95 %; 90 % for the parity
    and C_max claims, as the protocol tests them), 0 and the thesis's Δ (or the margins) as lines, the verdict under
    each. Returns the figure."""
    import matplotlib.pyplot as plt

    gaps = rerun_gaps(claim, results_dir)
    if not gaps:
        raise ValueError("no task's re-run has finished yet: docs/protocol.md, 'The re-runs', says how to run them")
    label = load_protocol().claims[claim].label
    fig, axes = plt.subplots(1, len(gaps), figsize=(4.2 * len(gaps), 3.6), squeeze=False)
    for ax, (task, sides) in zip(axes[0], gaps.items()):
        _draw_rerun_panel(ax, claim, sides, f"{LABEL.get(task, task)}: {label}\nthe pilot and the decisive re-run")
    fig.tight_layout()
    return fig


def plot_task_reruns(task: str, results_dir=None):
    """One task's pilot beside its finished re-run, one panel per paired claim of the protocol (as
    :func:`plot_rerun_gaps` draws each). Returns the figure; a ValueError with the re-run's progress if unfinished."""
    import matplotlib.pyplot as plt

    claims = task_reruns(task, results_dir)
    if not claims:
        raise ValueError(rerun_progress(task, results_dir))
    protocol = load_protocol()
    fig, axes = plt.subplots(1, len(claims), figsize=(3.6 * len(claims), 3.8), squeeze=False)
    for ax, (claim, sides) in zip(axes[0], claims.items()):
        _draw_rerun_panel(ax, claim, sides, protocol.claims[claim].label)
    fig.suptitle(f"{LABEL.get(task, task)}: the pilot and the decisive re-run, claim by claim", fontsize=10)
    fig.tight_layout()
    return fig
