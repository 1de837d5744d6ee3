"""Notebook 09, section 5: the sparsity slider over the shipped sweep (docs/pretrained.md).

One module per view of the shipped data, as ``course/checks/`` has one per practice notebook: this one is
the slider; Section 5.7's CSM toggle is :mod:`.csm_toggle` and notebook 10's deployment figures are
:mod:`.deployment`. :func:`sparsity_sweep_data` / :func:`plot_sparsity_sweep` at one shipped zeta
(the paired differences Ticket - Full and Ticket - Random Short its verdicts are about, with the
analysis layer's CIs, and the learning curves as context), :func:`zeta_slider` a ``SelectionSlider``
over the shipped zetas for ``course.widgets.interact``, and :func:`sweep_comparison` the verdicts per zeta.
Nothing here knows a result: everything is read from :mod:`trikaya_lite.pretrained`.
"""

from __future__ import annotations

import math

import numpy as np

from ..experiment.analysis import BRANCH_COLOURS, BRANCH_LABELS, BRANCHES
from .sweeps import _band, _check_metric, _curves, _dims, _figure, _sizes_text, actor_parameters

__all__ = [
    "BRANCHES",
    "BRANCH_COLOURS",
    "BRANCH_LABELS",
    "COMPARISONS",
    "SWEEP_VERDICTS",
    "default_zeta",
    "plot_sparsity_sweep",
    "sparsity_sweep_data",
    "sweep_comparison",
    "sweep_zetas",
    "zeta_slider",
]


# ---------------------------------------------------------------------------------- the sparsity slider
def sweep_zetas(task: str = "circular_track") -> list[float]:
    """The sparsities zeta of the shipped sweep of ``task``, increasing."""
    from .. import pretrained

    return sorted(pretrained.load_sparsity_sweep(task))


def default_zeta(task: str = "circular_track") -> float:
    """Table 5.1's zeta of ``task`` if the sweep has it, else the sweep's largest zeta."""
    from ..experiment.pipeline import TABLE_5_1

    zetas = sweep_zetas(task)
    table = TABLE_5_1.get(task)
    return next((z for z in zetas if table is not None and math.isclose(z, table)), zetas[-1])


def _full_hidden(task: str) -> tuple[int, int]:
    from .. import pretrained

    return tuple(pretrained.manifest()["agents"][task]["full"]["actor_hidden"])


def sparsity_sweep_data(task: str = "circular_track", zeta: float | None = None, metric: str = "J") -> dict:
    """The shipped sweep at one sparsity zeta: learning curves, final scores and layer sizes.

    For the Ticket and the Random-Short branch (and the Full network they come from) at ``zeta``
    (None: :func:`default_zeta`): the epochs, the per-seed curves of ``metric`` (J or R, Algorithm
    4.2) as a (seeds, epochs) array, the final value of each seed, the ticket's hidden sizes per seed
    and the random short's (1 - zeta) [n_1, n_2] (Algorithm 4.5, line 2), their actor parameters,
    the median final value at every shipped zeta (``overview``), and what the verdicts are about:
    ``differences`` at ``zeta`` (``ticket_vs_full``, ``ticket_vs_short``: the paired per-seed difference
    of the final values, its mean, 95 % CI and verdict, ``analysis.judge``) and ``differences_over_zeta``
    (their means, CIs and verdicts at every shipped zeta).
    """
    from .. import pretrained
    from ..pruning import short_hidden

    _check_metric(metric)
    sweep = pretrained.load_sparsity_sweep(task)
    zetas = sorted(sweep)
    zeta = default_zeta(task) if zeta is None else zeta
    found = [z for z in zetas if math.isclose(z, float(zeta), abs_tol=1e-9)]
    if not found:
        raise ValueError(f"zeta {zeta!r} is not in the shipped sweep of {task!r}; shipped: {zetas}")
    cell = sweep[found[0]]
    branches = [b for b in BRANCHES if b in cell]
    seeds = sorted(set.intersection(*(set(cell[b]) for b in branches)))
    curves, final = {}, {}
    for b in branches:
        epochs, curves[b] = _curves(cell[b], seeds, metric)
        final[b] = curves[b][:, -1]
    full_hidden = _full_hidden(task)
    obs_dim, action_dim = _dims(task, True)
    ticket_hidden = {s: tuple(cell["ticket_hidden"][s]) for s in seeds}
    short = short_hidden(full_hidden, found[0])
    overview = {
        b: np.array([np.median([sweep[z][b][s][-1][metric] for s in sweep[z][b]]) for z in zetas])
        for b in ("ticket", "random_short")
    }
    from .returns import PAIRED_CLAIMS, paired_difference

    differences = {
        name: paired_difference(final["ticket"], final[other], PAIRED_CLAIMS[other][1])
        for name, other in COMPARISONS.items()
        if other in final
    }
    over_zeta = {
        name: [paired_difference(*_finals(sweep[z], other, metric), PAIRED_CLAIMS[other][1]) for z in zetas]
        for name, other in COMPARISONS.items()
        if all(other in sweep[z] for z in zetas)
    }
    return {
        "task": task,
        "zeta": found[0],
        "zetas": zetas,
        "metric": metric,
        "seeds": seeds,
        "epochs": epochs,
        "differences": differences,
        "differences_over_zeta": {
            name: {
                "mean": np.array([r["mean"] for r in rows]),
                "ci": np.array([r["ci"] for r in rows]),
                "verdict": [r["verdict"] for r in rows],
            }
            for name, rows in over_zeta.items()
        },
        "curves": curves,
        "final": final,
        "full_hidden": full_hidden,
        "ticket_hidden": ticket_hidden,
        "short_hidden": short,
        "sizes_text": _sizes_text(ticket_hidden),
        "parameters": {
            "full": actor_parameters(obs_dim, action_dim, full_hidden),
            "ticket": {s: actor_parameters(obs_dim, action_dim, h) for s, h in ticket_hidden.items()},
            "random_short": actor_parameters(obs_dim, action_dim, short),
        },
        "overview": overview,
        "references": _shipped_references(task, metric),
    }


COMPARISONS = {"ticket_vs_full": "full", "ticket_vs_short": "random_short"}  # Ticket - X: returns.PAIRED_CLAIMS
COMPARISON_COLOURS = {"ticket_vs_full": BRANCH_COLOURS["full"], "ticket_vs_short": BRANCH_COLOURS["random_short"]}


def _finals(cell: dict, other: str, metric: str) -> tuple[np.ndarray, np.ndarray]:
    """(final ticket, final ``other``) of one sweep cell over the seeds both have, paired by seed."""
    seeds = sorted(set(cell["ticket"]) & set(cell[other]))
    return (
        np.array([cell["ticket"][s][-1][metric] for s in seeds], dtype=float),
        np.array([cell[other][s][-1][metric] for s in seeds], dtype=float),
    )


def _shipped_references(task: str, metric: str) -> dict:
    """The reference policies' ``metric`` on the sweep's start states (the main sweep's summary of ``task``).

    The sparsity sweep shares the main sweep's preset, backend and evaluation seed, hence its start
    states. {} if the task has no shipped summary.
    """
    from .. import pretrained

    try:
        references = pretrained.load_summary(task)["reference_policies"]
    except ValueError:
        return {}
    return {name: {metric: float(m[metric])} for name, m in references.items() if metric in m}


def _honest_range(ax, values, references: dict, metric: str) -> None:
    """A y-range holding zero, every value drawn and the random and zero policies: a gap of a few J stays small."""
    marks = [float(m[metric]) for name, m in references.items() if name in ("random", "zero")]
    low, high = min(0.0, *values, *marks), max(0.0, *values, *marks)
    pad = 0.05 * (high - low or 1.0)
    ax.set_ylim(low - pad, high + pad)


def plot_sparsity_sweep(task: str = "circular_track", zeta: float | None = None, metric: str = "J"):
    """What the sweep's verdicts are about (left, middle) and the runs they come from (right).

    Left: at ``zeta``, the paired differences Ticket - Full and Ticket - Random Short of every seed (dots),
    their mean and its 95 % bootstrap CI (``analysis.judge``, the verdict in the tick label). Middle: the
    same means and CIs at every shipped zeta, the selected one marked. Both are drawn on the scale of the
    differences, with 0 (no difference) as a line, so a gap of 1 J is as visible as the verdict it decides.
    Right, for context: the learning curves at ``zeta`` (median and range over seeds; Full dashed) and the
    reference policies on the same start states, on the scale of the returns. The figure's label (printed
    above it by ``widgets.show``) names the layer sizes at this zeta.
    """
    from .returns import PAIRED_CLAIMS, draw_paired_differences, draw_references

    d = sparsity_sweep_data(task, zeta, metric)
    fig, ((left, middle, right),) = _figure(1, 3, width=4.3, height=3.9)
    n = len(d["seeds"])
    fig.set_label(
        f"zeta = {d['zeta']:g}: ticket {d['sizes_text']}, random short {list(d['short_hidden'])}, "
        f"of the full {list(d['full_hidden'])}; {n} seed{'s' if n > 1 else ''}"
    )
    draw_paired_differences(left, {COMPARISONS[name]: diff for name, diff in d["differences"].items()}, metric)
    left.set_title(f"zeta = {d['zeta']:g}: per seed (dots), mean and 95 % CI", fontsize=9)
    for k, (name, over) in enumerate(d["differences_over_zeta"].items()):
        shift = (k - 0.5) * 0.004  # the two comparisons side by side at each zeta
        mean, ci = over["mean"], over["ci"]
        middle.errorbar(
            np.array(d["zetas"]) + shift,
            mean,
            yerr=[mean - ci[:, 0], ci[:, 1] - mean],
            fmt="-o",
            color=COMPARISON_COLOURS[name],
            lw=1.5,
            ms=4,
            capsize=3,
            label=f"{PAIRED_CLAIMS[COMPARISONS[name]][0]}: mean, 95 % CI",
        )
    middle.axhline(0.0, color="black", lw=0.8)
    middle.axvline(d["zeta"], color="0.4", ls=":", lw=1)
    middle.set_xlabel(r"sparsity $\zeta$")
    middle.set_title(f"the same differences at every zeta ({n} seeds)", fontsize=9)
    middle.legend(fontsize=7, loc="best")
    if "full" in d["curves"]:
        right.plot(
            d["epochs"],
            np.median(d["curves"]["full"], axis=0),
            color=BRANCH_COLOURS["full"],
            lw=1,
            ls="--",
            label=f"{BRANCH_LABELS['full']} {list(d['full_hidden'])}",
        )
    for b in ("ticket", "random_short"):
        if b in d["curves"]:
            _band(right, d["epochs"], d["curves"][b], BRANCH_COLOURS[b], f"{BRANCH_LABELS[b]} {_short_sizes(d, b)}")
    right.set_xlabel("epoch")
    right.set_ylabel(metric)
    right.set_title(f"context: {metric} per epoch at zeta = {d['zeta']:g}", fontsize=9)
    _honest_range(right, np.concatenate([c.ravel() for c in d["curves"].values()]), d["references"], metric)
    draw_references(right, d["references"], metric)
    right.legend(fontsize=6, loc="lower right")
    return fig


def _short_sizes(d: dict, branch: str) -> str:
    if branch == "random_short":
        return str(list(d["short_hidden"]))
    sizes = sorted({tuple(h) for h in d["ticket_hidden"].values()})
    return ", ".join(str(list(s)) for s in sizes)


SWEEP_VERDICTS = {"reproduced": "ticket ahead", "contradicted": "random short ahead"}


def sweep_comparison(task: str = "circular_track", metric: str = "J") -> dict:
    """Ticket vs Random Short and Ticket vs Full at every shipped zeta: paired differences and verdicts.

    Per zeta, d_s = final ticket - final random short of seed s (both start from seed s: the ticket
    from the full run of seed s, Algorithm 4.4; the random short from a seed-s initialisation,
    Algorithm 4.5), judged by the results page's rule (``experiment.analysis.judge``, claim "ticket
    beats random short"): "ticket ahead" if the 95 % paired t interval of the mean of d lies above 0,
    "random short ahead" if below, "no difference shown at n seeds" otherwise or below three seeds
    (``n``, ``mean``, ``ci``, ``verdict``). ``vs_full`` holds the same for ticket - full under the claim
    "the ticket is on par with its full network" (``judge``'s parity verdict).
    """
    out = {}
    for zeta in sweep_zetas(task):
        d = sparsity_sweep_data(task, zeta, metric)
        short, full = d["differences"]["ticket_vs_short"], d["differences"].get("ticket_vs_full")
        out[zeta] = {
            "n": short["n"],
            "mean": short["mean"],
            "ci": short["ci"],
            "verdict": SWEEP_VERDICTS.get(short["verdict"], f"no difference shown at {short['n']} seeds"),
            "ticket_hidden": d["sizes_text"],
            "short_hidden": d["short_hidden"],
            "vs_full": None if full is None else {k: full[k] for k in ("n", "mean", "ci", "verdict")},
        }
    return out


def zeta_slider(task: str = "circular_track", value: float | None = None):
    """An ``ipywidgets.SelectionSlider`` over the shipped zetas of ``task`` (value: :func:`default_zeta`)."""
    import ipywidgets as W

    zetas = sweep_zetas(task)
    value = default_zeta(task) if value is None else value
    if value not in zetas:
        raise ValueError(f"zeta {value!r} is not in the shipped sweep of {task!r}; shipped: {zetas}")
    return W.SelectionSlider(
        options=[(f"{z:g}", z) for z in zetas], value=value, description="zeta", continuous_update=False
    )
