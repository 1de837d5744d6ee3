"""Shared helpers of the views of shipped sweeps (:mod:`.sparsity_sweep`, :mod:`.csm_toggle`).

The metric check, per-seed curves and their median-and-range band, box plots with every seed drawn, the
layer sizes in words, and the actor's parameter count (Section 4.3) for a task's dimensions.
"""

from __future__ import annotations

from functools import cache

import numpy as np

__all__ = ["METRICS", "actor_parameters"]


METRICS = ("J", "R")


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
    boxes = ax.boxplot(
        samples, positions=positions, widths=width, showfliers=False, patch_artist=True, medianprops={"color": "k"}
    )
    jitter = np.random.default_rng(0)
    for box, x, sample, colour in zip(boxes["boxes"], positions, samples, colours):
        box.set(facecolor=colour, alpha=0.25)
        ax.scatter(
            x + jitter.uniform(-0.12, 0.12, len(sample)), sample, color=colour, edgecolor="k", lw=0.5, s=28, zorder=3
        )


def _sizes_text(hidden_per_seed: dict) -> str:
    """'[4, 4] (seeds 0, 1), [5, 4] (seed 2)': the sizes that occur, with the seeds that have them."""
    groups: dict = {}
    for seed in sorted(hidden_per_seed):
        groups.setdefault(tuple(int(n) for n in hidden_per_seed[seed]), []).append(seed)
    return ", ".join(
        f"{list(size)} (seed{'s' if len(s) > 1 else ''} {', '.join(map(str, s))})" for size, s in groups.items()
    )
