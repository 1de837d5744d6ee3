"""How many seeds a verdict needs (notebook 09), on the course's own pilot runs.

The protocol's power analysis (:mod:`trikaya_lite.experiment.power`, docs/protocol.md) sizes each claim from the
committed five-seed pilot: the SD of the paired difference, its 95 % upper confidence bound, and the power of the
protocol's t test (:func:`trikaya_lite.experiment.stats.t_power`) at the thesis's effect and at half of it.
:func:`plot_power_curves` draws that power against the number of seeds; :func:`plot_cross_task_aggregates` draws the
pilot's rliable-style aggregates (:func:`trikaya_lite.experiment.aggregates.plot_aggregates`); :func:`plot_rerun_gaps`
sets a finished re-run (as many seeds as the power analysis asked for, held-out scores) beside the pilot.
"""

from __future__ import annotations

import numpy as np

from ..experiment import stats
from ..experiment.power import LABEL, power_rows
from ..experiment.protocol import load_protocol

__all__ = ["power_curves", "plot_power_curves", "plot_cross_task_aggregates", "rerun_gaps", "plot_rerun_gaps"]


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


def rerun_gaps(claim: str = "ticket_beats_short", results_dir=None) -> dict:
    """Per task whose decisive re-run has finished (:func:`trikaya_lite.experiment.results.rerun_cells`), the
    claim's per-seed paired differences a − b in the pilot and in the re-run, each with its decision as the results
    page makes it (:func:`~trikaya_lite.experiment.results.protocol_decisions`, Holm within the claim's family):
    ``{task: {"pilot": {"diffs", "decision"}, "re-run": {...}}}``; ``{}`` while no re-run has finished."""
    from ..experiment.analysis import claim_values
    from ..experiment.results import RESULTS_DIR, csm_off_cells, csm_on_cells, protocol_decisions, rerun_cells

    protocol = load_protocol()
    if claim not in protocol.claims or protocol.claims[claim].a.startswith("csm_"):
        paired = sorted(n for n, c in protocol.claims.items() if not c.a.startswith("csm_"))
        raise ValueError(f"rerun_gaps takes a paired claim of the protocol, one of {paired}; got {claim!r}")
    c = protocol.claims[claim]
    root = RESULTS_DIR if results_dir is None else results_dir
    pilot, off = csm_on_cells(root / "main"), csm_off_cells(root / "csm_off")
    finished = {t: r["data"] for t, r in rerun_cells(root).items() if "data" in r and t in pilot}
    decided = {
        side: {(d["claim"], t): d for _, t, d, _ in protocol_decisions(cells, off, protocol, csm_on=pilot)[0]}
        for side, cells in (("pilot", pilot), ("re-run", {**pilot, **finished}))
    }
    return {
        task: {
            side: {
                "diffs": np.subtract(claim_values(cell, c.a, c.metric), claim_values(cell, c.b, c.metric)),
                "decision": decided[side][claim, task],
            }
            for side, cell in (("pilot", pilot[task]), ("re-run", data))
        }
        for task, data in finished.items()
    }


def plot_rerun_gaps(claim: str = "ticket_beats_short", results_dir=None):
    """The pilot and the finished re-run of each task side by side: one dot per seed (the paired difference of the
    claim), the mean and its t interval (95 %; 90 % for the parity and C_max claims, as the protocol tests them),
    0 and the thesis's Δ (or the parity margins) as lines, the verdict under each. Returns the figure."""
    import matplotlib.pyplot as plt

    from ..experiment.analysis import BRANCH_LABELS

    protocol = load_protocol()
    gaps = rerun_gaps(claim, results_dir)
    if not gaps:
        raise ValueError("no task's re-run has finished yet: docs/protocol.md, 'The re-runs', says how to run them")
    c = protocol.claims[claim]
    fig, axes = plt.subplots(1, len(gaps), figsize=(4.2 * len(gaps), 3.6), squeeze=False)
    rng = np.random.default_rng(0)  # the dots' horizontal jitter only
    for ax, (task, sides) in zip(axes[0], gaps.items()):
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
            labels.append(f"{side}, n = {d['n']}\n{d['verdict']}")
        ax.axhline(0.0, color="0.5", lw=1)
        d = sides["re-run"]["decision"]
        if c.kind == "parity":
            for m in (-d["margin"], d["margin"]):
                ax.axhline(m, color="tab:green", ls="--", lw=1)
        elif d["thesis_delta"] is not None:
            ax.axhline(d["thesis_delta"], color="tab:red", ls="--", lw=1, label="the thesis's Δ")
            ax.legend(fontsize=7)
        ax.set_xticks([0, 1], labels, fontsize=8)
        ax.set_xlim(-0.5, 1.6)
        ax.set_title(f"{LABEL.get(task, task)}: {c.label}\nthe pilot and the decisive re-run", fontsize=9)
        ax.set_ylabel(f"{c.metric} score per seed: {BRANCH_LABELS[c.a]} − {BRANCH_LABELS[c.b]}", fontsize=8)
    fig.tight_layout()
    return fig
