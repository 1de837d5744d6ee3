"""Notebook 09, sections 1-4, and practice 09: CSM on vs off (Section 5.7, Table 5.4) and the verdict on Hypothesis 1.

A view of the shipped data by theme (see :mod:`.sparsity_sweep`): :func:`csm_toggle_data`,
:func:`plot_csm_curves` (Figs. 5.14-5.15), :func:`plot_csm_toggle` and the verdict on Hypothesis 1 in a
sentence (:func:`hypothesis_1_verdict` / :func:`csm_verdict`, the results page's rule), the factors in which
the two sides differ (:func:`differing_factors`), how often a five-seed interval holds the truth
(:func:`plot_bootstrap_coverage`), and the controlled comparison of practice 09 (:func:`run_design`).
"""

from __future__ import annotations

import json

import numpy as np

from ..experiment import stats
from ..experiment.analysis import BRANCH_COLOURS, BRANCH_LABELS, BRANCHES, MIN_SEEDS, hypothesis_1
from .sweeps import _band, _check_metric, _curves, _dims, _dots_and_boxes, _figure, _sizes_text, actor_parameters

__all__ = [
    "SIDE_LABELS",
    "TABLE_5_4",
    "csm_tasks",
    "csm_toggle_data",
    "csm_verdict",
    "differing_factors",
    "hypothesis_1_verdict",
    "plot_bootstrap_coverage",
    "plot_csm_curves",
    "plot_csm_toggle",
    "run_design",
]


TABLE_5_4 = {  # Table 5.4: (full actor, ticket actor) hidden sizes of the CSM toggle models
    "circular_track": {"on": ((100, 100), (4, 4)), "off": ((200, 200), (20, 20))},
    "planar_hit": {"on": ((100, 100), (3, 3)), "off": ((1024, 1024), (102, 102))},
}


# ---------------------------------------------------------------------------------- the CSM toggle (Section 5.7)
def csm_tasks() -> list[str]:
    """The tasks whose CSM-on and CSM-off runs are shipped."""
    from .. import pretrained

    found = []
    for task in pretrained.tasks():
        try:
            pretrained.load_csm_comparison(task)
        except ValueError:
            continue
        found.append(task)
    return found


def csm_toggle_data(task: str = "circular_track", metric: str = "J") -> dict:
    """Section 5.7 from the shipped runs: per side ("on", "off"), curves, final values and sizes.

    Per side: the full hidden sizes and zeta that were run, the seeds (those with all three
    branches), per branch the (seeds, epochs) curves of ``metric`` and the final values, the
    ticket's sizes per seed, the random short's (Algorithm 4.5, line 2), the actor parameters of
    all of them (Section 4.3), and Table 5.4's sizes with their parameter counts where the thesis
    gives them. The ticket gap full - ticket per seed (paired: the ticket of seed s is pruned from
    the full run of seed s) is what :func:`hypothesis_1_verdict` compares.
    """
    from .. import pretrained
    from ..pruning import short_hidden

    _check_metric(metric)
    comparison = pretrained.load_csm_comparison(task)
    sides = {}
    for side in ("on", "off"):
        cell = comparison[side]
        seeds = sorted(set.intersection(*(set(cell["logs"][b]) for b in BRANCHES)))
        if not seeds:
            raise ValueError(f"{task}, CSM {side}: no seed has all three branches {BRANCHES}")
        obs_dim, action_dim = _dims(task, side == "on")
        full, zeta = tuple(cell["hidden"]), float(cell["sparsity"])
        curves, final = {}, {}
        for b in BRANCHES:
            epochs, curves[b] = _curves(cell["logs"][b], seeds, metric)
            final[b] = curves[b][:, -1]
        ticket_hidden = {s: tuple(cell["ticket_hidden"][s]) for s in seeds}
        short = short_hidden(full, zeta)
        table = TABLE_5_4.get(task, {}).get(side)
        sides[side] = {
            "csm": side == "on",
            "hidden": full,
            "zeta": zeta,
            "seeds": seeds,
            "epochs": epochs,
            "curves": curves,
            "final": final,
            "gap": final["full"] - final["ticket"],
            "ticket_hidden": ticket_hidden,
            "short_hidden": short,
            "sizes_text": _sizes_text(ticket_hidden),
            "obs_dim": obs_dim,
            "action_dim": action_dim,
            "parameters": {
                "full": actor_parameters(obs_dim, action_dim, full),
                "ticket": {s: actor_parameters(obs_dim, action_dim, h) for s, h in ticket_hidden.items()},
                "random_short": actor_parameters(obs_dim, action_dim, short),
            },
            "table_5_4": None
            if table is None
            else {
                "full": table[0],
                "ticket": table[1],
                "parameters": {
                    "full": actor_parameters(obs_dim, action_dim, table[0]),
                    "ticket": actor_parameters(obs_dim, action_dim, table[1]),
                },
            },
        }
    return {"task": task, "metric": metric, "sides": sides}


SIDE_LABELS = {"on": "CSM on (ATACOM)", "off": "CSM off"}


def plot_csm_curves(task: str = "circular_track", metric: str = "J"):
    """Learning curves of Full, Ticket and Random Short with CSM on and off, as Figs. 5.14-5.15."""
    d = csm_toggle_data(task, metric)
    fig, axes = _figure(1, 2, width=5.2, height=3.6)
    for ax, (side, s) in zip(axes[0], d["sides"].items()):
        sizes = {
            "full": str(list(s["hidden"])),
            "random_short": str(list(s["short_hidden"])),
            "ticket": ", ".join(str(list(h)) for h in sorted(set(s["ticket_hidden"].values()))),
        }
        for b in BRANCHES:
            _band(ax, s["epochs"], s["curves"][b], BRANCH_COLOURS[b], f"{BRANCH_LABELS[b]} {sizes[b]}")
        ax.set_xlabel("epoch")
        ax.set_ylabel(metric)
        n = len(s["seeds"])
        ax.set_title(
            f"{SIDE_LABELS[side]}: full {list(s['hidden'])}, zeta = {s['zeta']:g}\nmedian, band = range "
            f"over {n} seed{'s' if n > 1 else ''}",
            fontsize=9,
        )
        ax.legend(fontsize=7)
    fig.set_label(f"{task}: {metric} per epoch with CSM on and off (Section 5.7)")
    return fig


def plot_csm_toggle(task: str = "circular_track", metric: str = "J"):
    """Final values CSM on vs off (left), the ticket gaps behind the verdict (middle), actor parameters (right).

    Middle: per seed, the gap full - ticket that :func:`hypothesis_1_verdict` compares. Right: the
    parameters of the actors that were run, next to those of Table 5.4's sizes.
    """
    d = csm_toggle_data(task, metric)
    fig, ((left, middle, right),) = _figure(1, 3, width=4.4, height=3.8)
    samples, positions, colours = [], [], []
    for i, side in enumerate(("on", "off")):
        for j, b in enumerate(BRANCHES):
            samples.append(d["sides"][side]["final"][b])
            positions.append(4 * i + j)
            colours.append(BRANCH_COLOURS[b])
    _dots_and_boxes(left, samples, positions, colours, width=0.7)
    left.set_xticks([1, 5], [SIDE_LABELS["on"], SIDE_LABELS["off"]])
    for b in BRANCHES:
        left.scatter([], [], color=BRANCH_COLOURS[b], edgecolor="k", lw=0.5, label=BRANCH_LABELS[b])
    left.legend(fontsize=7, loc="best")
    left.set_ylabel(f"final {metric}")
    left.set_title(f"final {metric}: one dot per seed", fontsize=9)
    gaps = [d["sides"][side]["gap"] for side in ("on", "off")]
    _dots_and_boxes(middle, gaps, [0, 1], ["tab:purple", "tab:purple"], width=0.5)
    middle.axhline(0.0, color="0.4", lw=1, ls=":")
    middle.set_xticks([0, 1], [SIDE_LABELS["on"], SIDE_LABELS["off"]])
    middle.set_ylabel(f"{metric} full - {metric} ticket (same seed)")
    middle.set_title("the ticket gap per seed (Hypothesis 1:\nsmaller with CSM than without)", fontsize=9)
    _plot_parameters(right, d)
    fig.set_label(f"{task}: final {metric}, CSM on vs off, the ticket gaps and the actor parameters (Table 5.4)")
    return fig


def _plot_parameters(ax, d: dict) -> None:
    names, run, thesis = [], [], []
    for side in ("on", "off"):
        s = d["sides"][side]
        tickets = sorted(set(s["parameters"]["ticket"].values()))
        table = s["table_5_4"]
        names += [f"{side}: full", f"{side}: ticket"]
        run += [s["parameters"]["full"], tickets[0]]
        thesis += [np.nan, np.nan] if table is None else [table["parameters"]["full"], table["parameters"]["ticket"]]
    x = np.arange(len(names))
    ax.bar(x - 0.2, run, 0.4, color="0.3", label="run here (shipped data)")
    ax.bar(x + 0.2, thesis, 0.4, color="0.75", label="Table 5.4 sizes")
    for xi, value, other in zip(x, run, thesis):
        ax.text(xi - 0.2, value, f"{value:,}", ha="center", va="bottom", fontsize=6)
        if np.isfinite(other):
            ax.text(xi + 0.2, other, f"{int(other):,}", ha="center", va="bottom", fontsize=6, color="0.4")
    ax.set_yscale("log")
    ax.set_xticks(x, names, fontsize=8)
    ax.set_ylabel("actor parameters")
    ax.set_title("actor parameters (weights + biases)", fontsize=9)
    ax.legend(fontsize=7, loc="upper left")


def hypothesis_1_verdict(gap_on, gap_off, min_seeds: int = MIN_SEEDS) -> dict:
    """The verdict on Hypothesis 1 (Sections 4.1, 5.7) from the ticket gaps with CSM on and off, in a sentence.

    Per seed s the gap g_s = J_full,s - J_ticket,s (final epoch; same seed, hence paired), and
    D = mean(g | CSM off) - mean(g | CSM on), which Hypothesis 1 predicts to be > 0. D, its 95 %
    Welch t interval and the verdict are those of ``experiment.analysis.hypothesis_1``, the function the
    results page calls, so the notebook and ``docs/RESULTS.md`` print the same numbers:

    * fewer than ``min_seeds`` seeds on either side: "too few seeds";
    * the whole interval above 0: "supported";
    * the whole interval below 0: "not supported (the opposite)" (the tickets fall further behind *with*
      the manifold);
    * otherwise (the interval contains 0): "inconclusive".

    Returns the verdict, a one-line sentence, D, the interval, the seeds per side and the mean gaps.
    """
    result = hypothesis_1(gap_on, gap_off, min_seeds)
    lo, hi = result["ci"]
    why = {
        "too few seeds": f"fewer than {min_seeds} seeds on a side",
        "supported": "the tickets fall further behind their full networks without the manifold",
        "not supported (the opposite)": "the tickets fall further behind their full networks with the manifold",
        "inconclusive": "the 95% interval of D contains 0",
    }[result["verdict"]]
    n_on, n_off = result["n_on"], result["n_off"]
    seeds = f"{n_on} seed{'s' if n_on > 1 else ''} with CSM, {n_off} without"
    sentence = (
        f"Hypothesis 1 is {result['verdict']}: D = mean gap off - mean gap on = {result['D']:.3g}, 95% "
        f"Welch t interval [{lo:.3g}, {hi:.3g}] ({seeds}); {why}."
    )
    return {**result, "sentence": sentence, "confidence": 0.95}


def csm_verdict(task: str = "circular_track", metric: str = "J", **options) -> dict:
    """:func:`hypothesis_1_verdict` on the shipped CSM toggle of ``task`` (``options`` go to it)."""
    d = csm_toggle_data(task, metric)
    result = hypothesis_1_verdict(d["sides"]["on"]["gap"], d["sides"]["off"]["gap"], **options)
    return {
        **result,
        "task": task,
        "metric": metric,
        "gaps": {side: dict(zip(s["seeds"], s["gap"].tolist())) for side, s in d["sides"].items()},
    }


def differing_factors(task: str = "circular_track") -> dict:
    """What differs between the shipped CSM-on and CSM-off runs, besides the CSM itself: {factor: (on, off)}."""
    d = csm_toggle_data(task)
    on, off = d["sides"]["on"], d["sides"]["off"]
    candidates = {
        "csm": (True, False),
        "full hidden": (on["hidden"], off["hidden"]),
        "zeta": (on["zeta"], off["zeta"]),
        "action dimension": (on["action_dim"], off["action_dim"]),
        "ticket hidden": (on["sizes_text"], off["sizes_text"]),
        "seeds": (on["seeds"], off["seeds"]),
        "epochs": (int(on["epochs"][-1]), int(off["epochs"][-1])),
    }
    return {name: pair for name, pair in candidates.items() if pair[0] != pair[1]}


# ---------------------------------------------------------------------------------- how much a verdict says
def plot_bootstrap_coverage(ns=(3, 4, 5, 6, 8, 10), trials: int = 1000, confidence: float = 0.95):
    """How often the verdicts' percentile bootstrap interval holds the true mean, per number of seeds n
    (:func:`~trikaya_lite.experiment.stats.bootstrap_coverage` on normal samples), against its nominal level."""
    ns = [int(n) for n in ns]
    coverage = [stats.bootstrap_coverage(n, trials=trials, confidence=confidence, n_boot=1000) for n in ns]
    fig, ((ax,),) = _figure(1, 1, width=5.6, height=3.6)
    ax.plot(ns, [100 * c for c in coverage], "o-", color="C0", label="percentile bootstrap (simulated)")
    ax.axhline(100 * confidence, color="0.4", ls="--", label=f"nominal {100 * confidence:.0f} %")
    for n, c in zip(ns, coverage):
        ax.annotate(
            f"{100 * c:.0f} %", (n, 100 * c), textcoords="offset points", xytext=(0, -12), ha="center", fontsize=7
        )
    ax.set_ylim(100 * min(coverage) - 5, 100)  # room for the labels under the points
    ax.set_xlabel("seeds n")
    ax.set_ylabel("intervals that hold the true mean (%)")
    ax.set_xticks(ns)
    ax.legend(fontsize=7, loc="lower right")
    ax.set_title(f"{trials} normal samples per n; the page's verdicts use n = 3 (MuJoCo) and 5", fontsize=9)
    fig.set_label("coverage: " + ", ".join(f"n={n} {c:.3f}" for n, c in zip(ns, coverage)))
    return fig


# ---------------------------------------------------------------------------------- practice 09
def _spec_key(spec) -> str:
    return json.dumps(spec.to_dict(), sort_keys=True, default=str)


_RUNS: dict[str, float] = {}


def run_design(arms: dict, metric: str = "J") -> dict:
    """Train every run of every arm and return {arm: {seed: final metric}} (the last epoch's evaluation).

    ``arms`` is {name: [RunSpec, ...]}. Training is seeded and deterministic, so a spec that was
    already run in this process is not run again (the grader and the notebook share the runs).
    """
    from ..experiment import RunSpec, train

    _check_metric(metric)
    finals: dict = {}
    for name, specs in arms.items():
        if not specs or not all(isinstance(s, RunSpec) for s in specs):
            raise ValueError(f"arm {name!r} must be a non-empty list of RunSpec, got {specs!r}")
        finals[name] = {}
        for spec in specs:
            key = f"{metric}:{_spec_key(spec)}"
            if key not in _RUNS:
                result = train(
                    spec.config,
                    task=spec.task,
                    backend=spec.backend,
                    csm=spec.csm,
                    seed=spec.seed,
                    eval_seed=spec.eval_seed,
                    quiet=True,
                    algo=spec.algo,
                )
                _RUNS[key] = float(result.final[metric])
            finals[name][spec.seed] = _RUNS[key]
    return finals
