"""The figures and shipped-data views of notebooks 09 and 10 (tickets with and without the manifold, deployed).

Everything reads the shipped runs of :mod:`trikaya_lite.pretrained`, so no number is typed into a
notebook: the figures and the verdict change by themselves when the data are rebuilt. Statistics and
verdicts are the analysis layer's (:mod:`trikaya_lite.experiment.analysis`), the ones the results
page prints; deployment itself is :mod:`trikaya_lite.deploy`. What is here:

* The sparsity slider (docs/pretrained.md): :func:`sparsity_sweep_data` / :func:`plot_sparsity_sweep` at one
  shipped zeta, :func:`zeta_slider` a ``SelectionSlider`` over the shipped zetas, for
  ``course.widgets.interact``; :func:`sweep_comparison` reads Ticket vs Random Short off it.
* The CSM toggle (Section 5.7, Table 5.4): :func:`csm_toggle_data`, :func:`plot_csm_curves` (Figs.
  5.14-5.15), :func:`plot_csm_toggle` and the verdict on Hypothesis 1 in a sentence,
  :func:`hypothesis_1_verdict` / :func:`csm_verdict`.
* How often a five-seed interval holds the truth: :func:`plot_bootstrap_coverage`.
* Deployment figures (Section 4.2.1, Eqs. 4.4-4.5): of ``deploy.deployment_costs``
  (:func:`plot_deployment_costs`) and of measured latencies (:func:`plot_latency`).
* What a ticket does not save (notebook 10, section 4): :func:`evaluation_step_costs` splits one
  evaluation step into the policy call, the ATACOM step and the rest of ``env.step``
  (:func:`plot_evaluation_step_costs`); :func:`vector_evaluation_speed` times E episodes one by one
  (``rollout``) against side by side (``rollout_vector``) and checks they agree bit for bit
  (:func:`plot_vector_evaluation_speed`).
* The controlled comparison of practice 09: :func:`run_design` trains the runs of two arms and
  returns their final J.
"""
from __future__ import annotations

import json
import math
from functools import cache

import numpy as np

from ..experiment import stats
from ..experiment.analysis import BRANCH_COLOURS, BRANCH_LABELS, BRANCHES, MIN_SEEDS, N_BOOT, hypothesis_1, judge

__all__ = ["BRANCHES", "BRANCH_COLOURS", "BRANCH_LABELS", "TABLE_5_4", "actor_parameters",
           "csm_tasks", "csm_toggle_data", "csm_verdict", "default_zeta", "differing_factors",
           "evaluation_step_costs", "hypothesis_1_verdict", "plot_csm_curves", "plot_csm_toggle",
           "plot_bootstrap_coverage", "plot_deployment_costs", "plot_evaluation_step_costs", "plot_latency",
           "plot_sparsity_sweep", "plot_vector_evaluation_speed", "run_design", "sparsity_sweep_data",
           "sweep_comparison", "sweep_zetas", "vector_evaluation_speed", "zeta_slider"]

METRICS = ("J", "R")

TABLE_5_4 = {   # Table 5.4: (full actor, ticket actor) hidden sizes of the CSM toggle models
    "circular_track": {"on": ((100, 100), (4, 4)), "off": ((200, 200), (20, 20))},
    "planar_hit": {"on": ((100, 100), (3, 3)), "off": ((1024, 1024), (102, 102))},
}


# ---------------------------------------------------------------------------------- shared
def _figure(nrows: int = 1, ncols: int = 1, width: float = 5.0, height: float = 4.0):
    from matplotlib.figure import Figure
    fig = Figure(figsize=(width * ncols, height * nrows), layout="constrained")
    return fig, fig.subplots(nrows, ncols, squeeze=False)


def actor_parameters(obs_dim: int, action_dim: int, hidden) -> int:
    """Weights and biases of the actor d_s -> n_1 -> n_2 -> d_a (Section 4.3), as ``pruning.parameter_count``."""
    n1, n2 = (int(n) for n in hidden)
    if min(obs_dim, action_dim, n1, n2) < 1:
        raise ValueError(f"sizes must be positive, got obs_dim {obs_dim}, action_dim {action_dim}, hidden {hidden}")
    return (obs_dim + 1) * n1 + (n1 + 1) * n2 + (n2 + 1) * action_dim


@cache
def _dims(task: str, csm: bool) -> tuple[int, int]:
    """(obs_dim, action_dim) of a task with CSM on or off (off: the ambient acceleration is the action)."""
    from .. import make
    env = make(task, csm=csm)
    dims = (int(env.observation_space.shape[0]), int(env.action_space.shape[0]))
    env.close()
    return dims


def _check_metric(metric: str) -> str:
    if metric not in METRICS:
        raise ValueError(f"metric must be one of {METRICS}, got {metric!r}")
    return metric


def _curves(per_seed: dict, seeds: list[int], metric: str) -> tuple[np.ndarray, np.ndarray]:
    """(epochs, (n_seeds, n_epochs) values) of logged runs, cut to the shortest run."""
    length = min(len(per_seed[s]) for s in seeds)
    epochs = np.array([row["epoch"] for row in per_seed[seeds[0]][:length]])
    return epochs, np.array([[row[metric] for row in per_seed[s][:length]] for s in seeds], dtype=float)


def _band(ax, epochs, values, colour: str, label: str) -> None:
    """The median over seeds as a line, their range as a shaded band."""
    from matplotlib.ticker import MaxNLocator
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.plot(epochs, np.median(values, axis=0), color=colour, lw=2, label=label)
    if len(values) > 1:
        ax.fill_between(epochs, values.min(axis=0), values.max(axis=0), color=colour, alpha=0.2)


def _dots_and_boxes(ax, samples: list[np.ndarray], positions, colours, width: float = 0.6) -> None:
    """A box plot per sample with every seed drawn on top (with two or three seeds the dots are the data)."""
    boxes = ax.boxplot(samples, positions=positions, widths=width, showfliers=False, patch_artist=True,
                       medianprops={"color": "k"})
    jitter = np.random.default_rng(0)
    for box, x, sample, colour in zip(boxes["boxes"], positions, samples, colours):
        box.set(facecolor=colour, alpha=0.25)
        ax.scatter(x + jitter.uniform(-0.12, 0.12, len(sample)), sample, color=colour, edgecolor="k", lw=0.5,
                   s=28, zorder=3)


def _sizes_text(hidden_per_seed: dict) -> str:
    """'[4, 4] (seeds 0, 1), [5, 4] (seed 2)': the sizes that occur, with the seeds that have them."""
    groups: dict = {}
    for seed in sorted(hidden_per_seed):
        groups.setdefault(tuple(int(n) for n in hidden_per_seed[seed]), []).append(seed)
    return ", ".join(f"{list(size)} (seed{'s' if len(s) > 1 else ''} {', '.join(map(str, s))})"
                     for size, s in groups.items())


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
    and the median final value at every shipped zeta (for the overview panel).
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
    overview = {b: np.array([np.median([sweep[z][b][s][-1][metric] for s in sweep[z][b]]) for z in zetas])
                for b in ("ticket", "random_short")}
    described = {b: [stats.describe([sweep[z][b][s][-1][metric] for s in sweep[z][b]], N_BOOT, seed=0) for z in zetas]
                 for b in ("ticket", "random_short")}
    return {"task": task, "zeta": found[0], "zetas": zetas, "metric": metric, "seeds": seeds, "epochs": epochs,
            "curves": curves, "final": final, "full_hidden": full_hidden, "ticket_hidden": ticket_hidden,
            "short_hidden": short, "sizes_text": _sizes_text(ticket_hidden),
            "parameters": {"full": actor_parameters(obs_dim, action_dim, full_hidden),
                           "ticket": {s: actor_parameters(obs_dim, action_dim, h) for s, h in ticket_hidden.items()},
                           "random_short": actor_parameters(obs_dim, action_dim, short)},
            "overview": overview, "overview_mean": {b: np.array([d["mean"] for d in v]) for b, v in described.items()},
            "overview_ci": {b: np.array([d["ci95_mean"] for d in v]) for b, v in described.items()},
            "references": _shipped_references(task, metric)}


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
    """Curves at zeta (left), final values at zeta (middle), mean final value and its 95 % CI against zeta (right).

    Every panel draws the random and zero policies on the same start states (dashed) and a y-range
    that holds zero and them, so a gap of a few J between the branches looks as small as it is next
    to what doing nothing scores. The figure's label (printed above it by ``widgets.show``) names the
    layer sizes at this zeta.
    """
    from .studies import draw_references
    d = sparsity_sweep_data(task, zeta, metric)
    baselines = {name: m for name, m in d["references"].items() if name in ("random", "zero")}
    fig, ((left, middle, right),) = _figure(1, 3, width=4.3, height=3.8)
    n = len(d["seeds"])
    fig.set_label(f"zeta = {d['zeta']:g}: ticket {d['sizes_text']}, random short {list(d['short_hidden'])}, "
                  f"of the full {list(d['full_hidden'])}; {n} seed{'s' if n > 1 else ''}")
    shown = [b for b in ("ticket", "random_short") if b in d["curves"]]
    if "full" in d["curves"]:
        left.plot(d["epochs"], np.median(d["curves"]["full"], axis=0), color=BRANCH_COLOURS["full"], lw=1, ls="--",
                  label=f"{BRANCH_LABELS['full']} {list(d['full_hidden'])}")
    for b in shown:
        _band(left, d["epochs"], d["curves"][b], BRANCH_COLOURS[b], BRANCH_LABELS[b])
    left.set_xlabel("epoch")
    left.set_ylabel(metric)
    left.set_title(f"{metric} per epoch: median, band = range over {n} seeds", fontsize=9)
    left.legend(fontsize=7, loc="lower right")
    _dots_and_boxes(middle, [d["final"][b] for b in shown], range(len(shown)), [BRANCH_COLOURS[b] for b in shown])
    middle.set_xticks(range(len(shown)), [f"{BRANCH_LABELS[b]}\n{_short_sizes(d, b)}" for b in shown], fontsize=8)
    middle.set_title(f"final {metric} at zeta = {d['zeta']:g}", fontsize=9)
    for k, b in enumerate(("ticket", "random_short")):
        ci = d["overview_ci"][b]
        mean = d["overview_mean"][b]
        shift = (k - 0.5) * 0.004   # the two branches side by side at each zeta
        right.errorbar(np.array(d["zetas"]) + shift, mean, yerr=[mean - ci[:, 0], ci[:, 1] - mean], fmt="-o",
                       color=BRANCH_COLOURS[b], lw=1.5, ms=4, capsize=3, label=f"{BRANCH_LABELS[b]}: mean, 95 % CI")
    right.axvline(d["zeta"], color="0.4", ls=":", lw=1)
    right.set_xlabel(r"sparsity $\zeta$")
    right.set_title(f"mean final {metric} over {n} seeds, bootstrap 95 % CI", fontsize=9)
    right.legend(fontsize=7, loc="lower right")
    drawn = {left: np.concatenate([c.ravel() for c in d["curves"].values()]),
             middle: np.concatenate([d["final"][b] for b in shown]),
             right: np.concatenate([d["overview_ci"][b].ravel() for b in ("ticket", "random_short")])}
    for ax, values in drawn.items():
        _honest_range(ax, values, baselines, metric)
        draw_references(ax, baselines, metric)
    return fig


def _short_sizes(d: dict, branch: str) -> str:
    if branch == "random_short":
        return str(list(d["short_hidden"]))
    sizes = sorted({tuple(h) for h in d["ticket_hidden"].values()})
    return ", ".join(str(list(s)) for s in sizes)


SWEEP_VERDICTS = {"reproduced": "ticket ahead", "contradicted": "random short ahead"}


def sweep_comparison(task: str = "circular_track", metric: str = "J") -> dict:
    """Ticket vs Random Short at every shipped zeta: the paired difference of their final values and a verdict.

    Per zeta, d_s = final ticket - final random short of seed s (both start from seed s: the ticket
    from the full run of seed s, Algorithm 4.4; the random short from a seed-s initialisation,
    Algorithm 4.5), judged by the results page's rule (``experiment.analysis.judge``, claim "ticket
    beats random short"): "ticket ahead" if the 95 % bootstrap CI of the mean of d lies above 0,
    "random short ahead" if below, "no difference shown at n seeds" otherwise or below three seeds.
    """
    out = {}
    for zeta in sweep_zetas(task):
        d = sparsity_sweep_data(task, zeta, metric)
        verdict, detail = judge(d["final"]["ticket"], d["final"]["random_short"], "greater")
        lo, hi = detail["ci95"]
        out[zeta] = {"n": detail["n"], "mean": detail["mean_diff"], "ci": (lo, hi),
                     "verdict": SWEEP_VERDICTS.get(verdict, f"no difference shown at {detail['n']} seeds"),
                     "ticket_hidden": d["sizes_text"], "short_hidden": d["short_hidden"]}
    return out


def zeta_slider(task: str = "circular_track", value: float | None = None):
    """An ``ipywidgets.SelectionSlider`` over the shipped zetas of ``task`` (value: :func:`default_zeta`)."""
    import ipywidgets as W
    zetas = sweep_zetas(task)
    value = default_zeta(task) if value is None else value
    if value not in zetas:
        raise ValueError(f"zeta {value!r} is not in the shipped sweep of {task!r}; shipped: {zetas}")
    return W.SelectionSlider(options=[(f"{z:g}", z) for z in zetas], value=value, description="zeta",
                             continuous_update=False)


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
            "csm": side == "on", "hidden": full, "zeta": zeta, "seeds": seeds, "epochs": epochs, "curves": curves,
            "final": final, "gap": final["full"] - final["ticket"], "ticket_hidden": ticket_hidden,
            "short_hidden": short, "sizes_text": _sizes_text(ticket_hidden), "obs_dim": obs_dim,
            "action_dim": action_dim,
            "parameters": {"full": actor_parameters(obs_dim, action_dim, full),
                           "ticket": {s: actor_parameters(obs_dim, action_dim, h) for s, h in ticket_hidden.items()},
                           "random_short": actor_parameters(obs_dim, action_dim, short)},
            "table_5_4": None if table is None else {
                "full": table[0], "ticket": table[1],
                "parameters": {"full": actor_parameters(obs_dim, action_dim, table[0]),
                               "ticket": actor_parameters(obs_dim, action_dim, table[1])}}}
    return {"task": task, "metric": metric, "sides": sides}


SIDE_LABELS = {"on": "CSM on (ATACOM)", "off": "CSM off"}


def plot_csm_curves(task: str = "circular_track", metric: str = "J"):
    """Learning curves of Full, Ticket and Random Short with CSM on and off, as Figs. 5.14-5.15."""
    d = csm_toggle_data(task, metric)
    fig, axes = _figure(1, 2, width=5.2, height=3.6)
    for ax, (side, s) in zip(axes[0], d["sides"].items()):
        sizes = {"full": str(list(s["hidden"])), "random_short": str(list(s["short_hidden"])),
                 "ticket": ", ".join(str(list(h)) for h in sorted(set(s["ticket_hidden"].values())))}
        for b in BRANCHES:
            _band(ax, s["epochs"], s["curves"][b], BRANCH_COLOURS[b], f"{BRANCH_LABELS[b]} {sizes[b]}")
        ax.set_xlabel("epoch")
        ax.set_ylabel(metric)
        n = len(s["seeds"])
        ax.set_title(f"{SIDE_LABELS[side]}: full {list(s['hidden'])}, zeta = {s['zeta']:g}\nmedian, band = range "
                     f"over {n} seed{'s' if n > 1 else ''}", fontsize=9)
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


def hypothesis_1_verdict(gap_on, gap_off, n_boot: int = N_BOOT, seed: int = 0, min_seeds: int = MIN_SEEDS) -> dict:
    """The verdict on Hypothesis 1 (Sections 4.1, 5.7) from the ticket gaps with CSM on and off, in a sentence.

    Per seed s the gap g_s = J_full,s - J_ticket,s (final epoch; same seed, hence paired), and
    D = mean(g | CSM off) - mean(g | CSM on), which Hypothesis 1 predicts to be > 0. D, its 95 %
    bootstrap CI and the verdict are those of ``experiment.analysis.hypothesis_1``, the function the
    results page calls, so the notebook and ``docs/RESULTS.md`` print the same numbers:

    * fewer than ``min_seeds`` seeds on either side: "too few seeds" (a bootstrap over one or two
      values cannot show its own uncertainty);
    * the whole CI above 0: "supported";
    * the whole CI below 0: "not supported (the opposite)" (the tickets fall further behind *with*
      the manifold);
    * otherwise (the CI contains 0): "inconclusive".

    Returns the verdict, a one-line sentence, D, the CI, the seeds per side and the mean gaps.
    """
    result = hypothesis_1(gap_on, gap_off, n_boot, seed, min_seeds)
    lo, hi = result["ci"]
    why = {"too few seeds": f"fewer than {min_seeds} seeds on a side",
           "supported": "the tickets fall further behind their full networks without the manifold",
           "not supported (the opposite)": "the tickets fall further behind their full networks with the manifold",
           "inconclusive": "the 95% CI of D contains 0"}[result["verdict"]]
    n_on, n_off = result["n_on"], result["n_off"]
    seeds = f"{n_on} seed{'s' if n_on > 1 else ''} with CSM, {n_off} without"
    sentence = (f"Hypothesis 1 is {result['verdict']}: D = mean gap off - mean gap on = {result['D']:.3g}, 95% "
                f"bootstrap CI [{lo:.3g}, {hi:.3g}] ({seeds}); {why}.")
    return {**result, "sentence": sentence, "confidence": 0.95}


def csm_verdict(task: str = "circular_track", metric: str = "J", **options) -> dict:
    """:func:`hypothesis_1_verdict` on the shipped CSM toggle of ``task`` (``options`` go to it)."""
    d = csm_toggle_data(task, metric)
    result = hypothesis_1_verdict(d["sides"]["on"]["gap"], d["sides"]["off"]["gap"], **options)
    return {**result, "task": task, "metric": metric,
            "gaps": {side: dict(zip(s["seeds"], s["gap"].tolist())) for side, s in d["sides"].items()}}


def differing_factors(task: str = "circular_track") -> dict:
    """What differs between the shipped CSM-on and CSM-off runs, besides the CSM itself: {factor: (on, off)}."""
    d = csm_toggle_data(task)
    on, off = d["sides"]["on"], d["sides"]["off"]
    candidates = {"csm": (True, False), "full hidden": (on["hidden"], off["hidden"]), "zeta": (on["zeta"], off["zeta"]),
                  "action dimension": (on["action_dim"], off["action_dim"]),
                  "ticket hidden": (on["sizes_text"], off["sizes_text"]), "seeds": (on["seeds"], off["seeds"]),
                  "epochs": (int(on["epochs"][-1]), int(off["epochs"][-1]))}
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
        ax.annotate(f"{100 * c:.0f} %", (n, 100 * c), textcoords="offset points", xytext=(0, -12), ha="center",
                    fontsize=7)
    ax.set_ylim(100 * min(coverage) - 5, 100)   # room for the labels under the points
    ax.set_xlabel("seeds n")
    ax.set_ylabel("intervals that hold the true mean (%)")
    ax.set_xticks(ns)
    ax.legend(fontsize=7, loc="lower right")
    ax.set_title(f"{trials} normal samples per n; the page's verdicts use n = 3 (MuJoCo) and 5", fontsize=9)
    fig.set_label("coverage: " + ", ".join(f"n={n} {c:.3f}" for n, c in zip(ns, coverage)))
    return fig


# ---------------------------------------------------------------------------------- deployment (notebook 10)
def plot_deployment_costs(costs: dict):
    """Parameters, FLOPs and weight bytes of full vs ticket per task, log scale, with the ratio full / ticket.

    ``costs`` is {task: {"full": deployment_costs(...), "ticket": deployment_costs(...)}}.
    """
    fig, axes = _figure(1, 3, width=4.2, height=3.6)
    tasks = list(costs)
    x = np.arange(len(tasks))
    for ax, (key, title) in zip(axes[0], (("parameters", "actor parameters"), ("flops", "FLOPs per forward pass"),
                                          ("weight_bytes", "bytes of float32 weights"))):
        for offset, b in ((-0.2, "full"), (0.2, "ticket")):
            values = [costs[t][b][key] for t in tasks]
            ax.bar(x + offset, values, 0.4, color=BRANCH_COLOURS[b], label=BRANCH_LABELS[b])
        for xi, t in zip(x, tasks):
            ratio = costs[t]["full"][key] / costs[t]["ticket"][key]
            ax.text(xi + 0.2, costs[t]["ticket"][key], f"÷{ratio:,.0f}", ha="center", va="bottom", fontsize=7)
        ax.set_yscale("log")
        ax.set_ylim(top=20 * max(costs[t]["full"][key] for t in tasks))   # room for the legend
        ax.set_xticks(x, [t.replace("_", "\n") for t in tasks], fontsize=8)
        ax.set_title(title, fontsize=9)
    axes[0][0].legend(fontsize=7, loc="upper right")
    fig.set_label("actor sizes: " + "; ".join(f"{t} full {list(c['full']['hidden'])}, ticket "
                                              f"{list(c['ticket']['hidden'])}" for t, c in costs.items()))
    return fig


def plot_latency(latency: dict, atacom: dict | None = None):
    """Measured microseconds per step, torch actor vs numpy export, full vs ticket, per task.

    ``latency`` is {task: {"full": {"torch": us, "numpy": us}, "ticket": {...}}} (the minimum over
    ``timeit`` repeats, divided by the calls per repeat); ``atacom`` ({task: us}, optional) adds one
    step of the ATACOM controller (Algorithm 2.1), which a CSM deployment runs after the actor.
    """
    fig, ((ax,),) = _figure(1, 1, width=8.5, height=3.8)
    tasks = list(latency)
    x = np.arange(len(tasks))
    bars = [("full", "torch", "///"), ("full", "numpy", ""), ("ticket", "torch", "///"), ("ticket", "numpy", "")]
    width = 0.8 / (len(bars) + (atacom is not None))
    series = [(f"{BRANCH_LABELS[b]}, {'torch actor (DDPG.act)' if path == 'torch' else 'numpy export'}",
               [latency[t][b][path] for t in tasks], BRANCH_COLOURS[b], hatch) for b, path, hatch in bars]
    if atacom is not None:
        series.append(("ATACOM controller step (Algorithm 2.1)", [atacom[t] for t in tasks], "0.6", ".."))
    for i, (label, values, colour, hatch) in enumerate(series):
        offset = (i - (len(series) - 1) / 2) * width
        ax.bar(x + offset, values, width, color=colour, hatch=hatch, edgecolor="k", lw=0.5, label=label)
        for xi, value in zip(x, values):
            ax.text(xi + offset, value, f"{value:.0f}" if value >= 10 else f"{value:.1f}", ha="center",
                    va="bottom", fontsize=6)
    ax.set_ylim(0, 1.5 * max(max(values) for _, values, _, _ in series))
    ax.set_xticks(x, tasks, fontsize=8)
    ax.set_ylabel("µs per step (one observation)")
    ax.set_title("time per control step: min over timeit repeats", fontsize=9)
    ax.legend(fontsize=7, ncols=2, loc="upper left")
    return fig


# ---------------------------------------------------------------------------------- what a ticket does not save
STEP_PARTS = ("policy", "atacom", "env_rest")
STEP_PART_LABELS = {"policy": "policy call (frozen_policy)", "atacom": "ATACOM step (env.controller.step)",
                    "env_rest": "rest of env.step (engine, constraints, reward)"}
STEP_PART_HATCHES = {"policy": "", "atacom": "..", "env_rest": "//"}


def _positive_int(name: str, value) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ValueError(f"{name} must be a positive integer, got {value!r}")
    return int(value)


def _eval_env(agent, task: str, backend: str, csm: bool, **task_kwargs):
    """A plain env of ``task`` whose observations and actions fit ``agent``."""
    from .. import make
    env = make(task, backend=backend, csm=csm, **task_kwargs)
    dims = (int(env.observation_space.shape[0]), int(env.action_space.shape[0]))
    if dims != (agent.obs_dim, agent.action_dim):
        env.close()
        raise ValueError(f"the agent acts on (obs_dim, action_dim) = {(agent.obs_dim, agent.action_dim)}, "
                         f"but {task!r} with csm={csm} has {dims}")
    return env


def evaluation_step_costs(agent, task: str = "circular_track", steps: int = 1000, repeats: int = 3,
                          backend: str = "pymunk", csm: bool = True, seed: int = 12345) -> dict:
    """Where one evaluation step's time goes: the policy, the ATACOM step and the rest of ``env.step``.

    The evaluation of Algorithm 4.1 (line 11; Algorithm 4.2) alternates ``a = pi(s)`` (the frozen
    numpy policy the trainer evaluates with, Eq. 4.10) and ``env.step(a)``; with CSM, ``env.step``
    first turns alpha into a joint acceleration with the ATACOM controller (Algorithm 2.1,
    ``env.controller.step``), then moves the engine and computes the constraint values, reward and
    observation. ``steps`` such steps are run, episodes restarting from ``reset(seed=seed + i)`` as
    in ``rollout``; ``perf_counter`` brackets each policy call and each ``env.step``, and a wrapper
    brackets the controller call inside it. The whole run is repeated ``repeats`` times on the same
    trajectory, and each part of step t counts with its fastest repeat (timeit's minimum, per step:
    other processes only add time, and a pause hits one step of one repeat). Since the ATACOM timer
    sits inside the ``env.step`` timer, env_rest = env_step - atacom is never below the fastest
    repeat's own rest of that step, so it stays positive.

    Returns microseconds per step: ``us`` {policy, atacom, env_rest}, ``env_step`` (atacom +
    env_rest), ``total`` (policy + env_step), ``loop`` (the fastest repeat's wall time per step,
    resets and timer calls included, so at least ``total``), the shares of ``total`` and, as
    Amdahl's law, ``max_speed_up``: how much faster a step could get if the policy cost nothing.
    """
    import time
    steps, repeats = _positive_int("steps", steps), _positive_int("repeats", repeats)
    env = _eval_env(agent, task, backend, csm)
    policy, controller, clock = agent.frozen_policy(), env.controller, time.perf_counter
    last_atacom = [0.0]
    untimed_step = controller.step

    def timed_step(*args, **kwargs):
        t0 = clock()
        ddq = untimed_step(*args, **kwargs)
        last_atacom[0] = clock() - t0
        return ddq

    controller.step = timed_step     # an instance attribute: env.step now calls the timed wrapper
    times = {name: np.zeros((repeats, steps)) for name in ("policy", "env_step", "atacom")}
    loop = np.zeros(repeats)
    try:
        for r in range(repeats):
            episode = 0
            start = clock()
            obs, _ = env.reset(seed=seed)
            for t in range(steps):
                t0 = clock()
                action = policy(obs)
                t1 = clock()
                obs, _, terminated, truncated, _ = env.step(action)
                t2 = clock()
                times["policy"][r, t], times["env_step"][r, t], times["atacom"][r, t] = t1 - t0, t2 - t1, last_atacom[0]
                if terminated or truncated:
                    episode += 1
                    obs, _ = env.reset(seed=seed + episode)
            loop[r] = clock() - start
    finally:
        del controller.step
        env.close()
    # step t does the same work in every repeat: its fastest repeat is the least disturbed
    per_step = {name: float(1e6 * values.min(axis=0).sum() / steps) for name, values in times.items()}
    us = {"policy": per_step["policy"], "atacom": per_step["atacom"],
          "env_rest": per_step["env_step"] - per_step["atacom"]}
    total = per_step["policy"] + per_step["env_step"]
    return {"task": task, "hidden": tuple(int(n) for n in agent.actor.hidden), "steps": steps, "repeats": repeats,
            "us": us, "env_step": per_step["env_step"], "total": total, "loop": float(1e6 * loop.min() / steps),
            "share": {name: value / total for name, value in us.items()},
            "max_speed_up": total / per_step["env_step"]}


def plot_evaluation_step_costs(costs: dict):
    """Stacked bars, one per branch: microseconds per evaluation step in policy / ATACOM / rest of ``env.step``.

    ``costs`` is {branch: evaluation_step_costs(...)}; each segment is labelled with its share of the step.
    """
    from matplotlib.patches import Patch
    if not costs:
        raise ValueError("costs must hold at least one branch, got an empty dict")
    fig, ((ax,),) = _figure(1, 1, width=6.5, height=3.8)
    names = list(costs)
    x = np.arange(len(names))
    bottom = np.zeros(len(names))
    for part in STEP_PARTS:
        values = np.array([costs[b]["us"][part] for b in names])
        colours = [BRANCH_COLOURS.get(b, "0.5") if part == "policy" else "0.85" if part == "atacom" else "0.6"
                   for b in names]
        ax.bar(x, values, 0.55, bottom=bottom, color=colours, hatch=STEP_PART_HATCHES[part], edgecolor="k", lw=0.5)
        for xi, b, value, base in zip(x, names, values, bottom):
            ax.text(xi + 0.3, base + value / 2, f"{value:.1f} µs ({100 * costs[b]['share'][part]:.0f} %)",
                    va="center", fontsize=7)
        bottom += values
    ax.set_xticks(x, [f"{BRANCH_LABELS.get(b, b)}\nactor {list(costs[b]['hidden'])}" for b in names], fontsize=8)
    ax.set_xlim(-0.5, len(names) - 0.5 + 0.6)        # room for the labels right of the bars
    ax.set_ylim(0, 1.35 * bottom.max())
    ax.set_ylabel("µs per evaluation step")
    ax.set_title(f"one evaluation step of {costs[names[0]]['task']}: fastest of "
                 f"{costs[names[0]]['repeats']} repeats of {costs[names[0]]['steps']:,} steps", fontsize=9)
    handles = [Patch(facecolor="white" if part == "policy" else "0.85" if part == "atacom" else "0.6",
                     hatch=STEP_PART_HATCHES[part], edgecolor="k", lw=0.5,
                     label=STEP_PART_LABELS[part] + (", in the branch's colour" if part == "policy" else ""))
               for part in reversed(STEP_PARTS)]
    ax.legend(handles=handles, fontsize=7, loc="upper left")
    fig.set_label("evaluation step costs: " + "; ".join(
        f"{b} {list(c['hidden'])} policy {100 * c['share']['policy']:.0f} %" for b, c in costs.items()))
    return fig


def _identical(a, b) -> bool:
    """True when two lists of episode records agree bit for bit: every reward, violation and outcome."""
    return len(a) == len(b) and all(
        np.array_equal(x.rewards, y.rewards) and np.array_equal(x.c, y.c) and np.array_equal(x.c_dq, y.c_dq)
        and x.outcome == y.outcome for x, y in zip(a, b))


def vector_evaluation_speed(agent, task: str = "circular_track", episodes: int = 10, duration: float | None = None,
                            repeats: int = 3, backend: str = "pymunk", csm: bool = True, seed: int = 12345) -> dict:
    """E evaluation episodes one by one (``rollout``) and side by side (``rollout_vector``): results and wall time.

    The evaluation of Algorithm 4.2 with the frozen policy (Eq. 4.10): episode i starts from
    ``reset(seed=seed + i)`` in both. One by one, a plain env runs the E episodes in turn; side by
    side, a ``VectorManifoldEnv`` of E copies steps all of them at once (one CasADi call, one stack
    of SVDs for the ATACOM steps of Algorithm 2.1 and one engine call per step) and the policy
    acts on the [E, d] observations in one call. ``duration`` (seconds, None: the task's own) sets
    the episode length. The envs are built once, outside the timing; each way is timed
    ``repeats`` times, interleaved, and the fastest repeat counts.

    Returns the seconds of each way, the speed-up, the per-episode J and R of each, ``identical``
    (every reward, constraint violation and outcome of every episode equal bit for bit) and the
    steps per episode.
    """
    import time

    from ..experiment.evaluate import rollout, rollout_vector
    from ..metrics import compute_metrics
    from ..tasks import TASKS
    from ..tasks.vector import make_vector, supports_vector
    episodes, repeats = _positive_int("episodes", episodes), _positive_int("repeats", repeats)
    if duration is not None and (isinstance(duration, bool) or not isinstance(duration, (int, float))
                                 or not math.isfinite(duration) or duration <= 0):
        raise ValueError(f"duration must be a positive number of seconds or None, got {duration!r}")
    if task in TASKS and not supports_vector(TASKS[task](), backend):
        raise ValueError(f"{task!r} with backend {backend!r} has no vectorised version (see tasks.vector)")
    task_kwargs = {} if duration is None else {"duration": float(duration)}
    env = _eval_env(agent, task, backend, csm, **task_kwargs)
    venv = make_vector(task, episodes, backend=backend, csm=csm, **task_kwargs)
    policy = agent.frozen_policy()
    ways = {"one_by_one": lambda: rollout(env, policy, episodes, seed),
            "side_by_side": lambda: rollout_vector(venv, policy, seed)}
    seconds, records = {way: [] for way in ways}, {}
    try:
        for _ in range(repeats):
            for way, run in ways.items():
                start = time.perf_counter()
                records[way] = run()
                seconds[way].append(time.perf_counter() - start)
    finally:
        env.close()
        venv.close()
    metrics = {way: compute_metrics(r, env.task.gamma).per_episode for way, r in records.items()}
    fastest = {way: min(values) for way, values in seconds.items()}
    return {"task": task, "hidden": tuple(int(n) for n in agent.actor.hidden), "episodes": episodes,
            "steps_per_episode": int(env.task.horizon), "duration": env.task.horizon * env.task.dt,
            "repeats": repeats, "seconds": fastest, "speed_up": fastest["one_by_one"] / fastest["side_by_side"],
            "J": {way: m["J"] for way, m in metrics.items()}, "R": {way: m["R"] for way, m in metrics.items()},
            "identical": _identical(records["one_by_one"], records["side_by_side"])}


WAY_LABELS = {"one_by_one": "one by one\n(rollout, plain env)", "side_by_side": "side by side\n(rollout_vector)"}


def plot_vector_evaluation_speed(speed: dict):
    """Wall time of E episodes one by one vs side by side (left) and every episode's R from both (right).

    ``speed`` is :func:`vector_evaluation_speed`'s result. On the right, identical returns put each
    cross exactly on its circle.
    """
    fig, ((left, right),) = _figure(1, 2, width=4.6, height=3.8)
    ways = ("one_by_one", "side_by_side")
    values = [speed["seconds"][w] for w in ways]
    left.bar([0, 1], values, 0.55, color=["0.6", BRANCH_COLOURS["ticket"]], edgecolor="k", lw=0.5)
    for xi, value in enumerate(values):
        left.text(xi, value, f"{value:.3g} s", ha="center", va="bottom", fontsize=8)
    left.set_xticks([0, 1], [WAY_LABELS[w] for w in ways], fontsize=8)
    left.set_ylim(0, 1.2 * max(values))
    left.set_ylabel("wall time, s (fastest repeat)")
    left.set_title(f"{speed['episodes']} episodes of {speed['steps_per_episode']:,} steps: "
                   f"{speed['speed_up']:.1f}x faster side by side", fontsize=9)
    i = np.arange(speed["episodes"])
    right.plot(i, speed["R"]["one_by_one"], "o", ms=9, mfc="none", color="0.3", label="one by one")
    right.plot(i, speed["R"]["side_by_side"], "x", ms=7, color=BRANCH_COLOURS["ticket"], label="side by side")
    right.set_xlabel("episode i (starts from reset(seed = seed + i))")
    right.set_ylabel("R (undiscounted return)")
    right.set_title(f"every episode's R; bit for bit identical: {speed['identical']}", fontsize=9)
    right.legend(fontsize=7)
    fig.set_label(f"{speed['task']}, actor {list(speed['hidden'])}: {speed['episodes']} episodes one by one "
                  f"{values[0]:.3g} s, side by side {values[1]:.3g} s")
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
                result = train(spec.config, task=spec.task, backend=spec.backend, csm=spec.csm, seed=spec.seed,
                               eval_seed=spec.eval_seed, quiet=True, algo=spec.algo)
                _RUNS[key] = float(result.final[metric])
            finals[name][spec.seed] = _RUNS[key]
    return finals
