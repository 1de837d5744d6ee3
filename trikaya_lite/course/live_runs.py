"""A live pipeline run with the shipped run's settings, next to the shipped one (notebooks 06 and 07).

A study module by theme (see :mod:`.returns` for the split): :func:`live_spec` and :func:`live_pipeline` run
the three-branch pipeline of Chapter 5 from Python, :func:`read_pipeline_logs` reads a pipeline folder and
:func:`plot_run_comparison` draws the live run beside the shipped one.
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..experiment.analysis import BRANCHES, branch_logs
from .testing import budget, running_as_test
from .returns import COLOURS, LABELS, _figure, draw_references

__all__ = [
    "BUDGET_KEYS",
    "LiveRun",
    "budget_sentence",
    "live_pipeline",
    "run_budget",
    "live_spec",
    "plot_run_comparison",
    "read_pipeline_logs",
]


# ---------------------------------------------------------------------------------- live pipeline runs
@dataclass
class LiveRun:
    """A finished pipeline folder: where it is, its summary and its logs (same layout as the shipped ones)."""

    out: Path
    summary: dict
    logs: dict = field(repr=False)


BUDGET_KEYS = ("epochs", "steps_per_epoch", "warmup")  # a preset's budget: a live run takes its own preset's


def live_spec(task: str, seed: int = 0, preset: str | None = None):
    """The shipped run's :class:`~trikaya_lite.experiment.pipeline.PipelineSpec` with one seed and ``preset``.

    ``preset`` defaults to ``budget(test="test", classroom="classroom")`` and sets the budget: the shipped run's
    budget overrides (``BUDGET_KEYS``, e.g. the 50 epochs of a decisive re-run) are dropped, and so is its
    held-out score (the protocol's hundreds of episodes per branch belong to the results page). Everything else
    (backend, CSM, sizes, sparsity, pruning method, ATACOM's rate, the other overrides) is the shipped run's, so
    the two summaries compare at the live run's budget.
    """
    from .. import pretrained
    from ..experiment.pipeline import PipelineSpec

    spec = dict(pretrained.load_summary(task)["spec"])
    spec["overrides"] = {k: v for k, v in spec.get("overrides", {}).items() if k not in BUDGET_KEYS}
    spec.pop("heldout_score", None)
    spec.update(preset=budget(test="test", classroom="classroom") if preset is None else preset, seeds=(int(seed),))
    return PipelineSpec(**spec)


def run_budget(summary: dict) -> str:
    """What each run of a pipeline summary trained (its spec's preset and overrides): "E epochs x S steps"."""
    from ..experiment.pipeline import PipelineSpec

    spec = dict(summary["spec"])
    spec["seeds"] = tuple(spec.get("seeds", (0,)))
    config = PipelineSpec(**spec).full_config()
    return f"{config.epochs} epochs x {config.steps_per_epoch:,} steps"


def budget_sentence(shipped: dict, live: dict) -> str:
    """What the shipped and the live run each trained per run, from their summaries' specs."""
    return f"Per run: the shipped run trained {run_budget(shipped)}, yours {run_budget(live)}."


def read_pipeline_logs(out) -> dict:
    """``{branch: {seed: rows}}`` of a pipeline folder, like ``pretrained.load_logs``."""
    import json

    out = Path(out)
    spec_file = out / "pipeline.json"
    if not spec_file.exists():
        raise ValueError(f"{out} is not a pipeline folder (no pipeline.json)")
    return branch_logs(out, json.loads(spec_file.read_text())["seeds"])


def live_pipeline(task: str, seed: int = 0, preset: str | None = None, out=None, quiet: bool | None = None) -> LiveRun:
    """``python -m trikaya_lite pipeline`` from Python: Full -> pruning -> Ticket -> Random Short, one seed.

    Runs into ``out`` (default: a new temporary folder) with :func:`live_spec`; an interrupted run in the same
    folder resumes.
    """
    import torch

    from ..experiment.pipeline import run_pipeline

    spec = live_spec(task, seed, preset)
    out = Path(tempfile.mkdtemp(prefix=f"trikaya_{task}_") if out is None else out)
    torch.set_num_threads(1)
    summary = run_pipeline(spec, out, quiet=running_as_test() if quiet is None else quiet)
    return LiveRun(out, summary, read_pipeline_logs(out))


def plot_run_comparison(shipped: dict, live: dict, names: tuple[str, str] = ("shipped", "live")):
    """Two pipeline summaries side by side: each branch's median final J, with the reference policies (dotted for
    the second run when its preset evaluated other start states), and each branch's time per epoch."""
    fig, (returns, times) = _figure(11.0, 3.8, ncols=2)
    x = np.arange(len(BRANCHES))
    for k, (summary, name, marker) in enumerate(zip((shipped, live), names, ("o", "D"))):
        b = summary["branches"]
        seeds = b["full"]["seeds"]
        offset = (k - 0.5) * 0.3
        label = f"{name} ({summary['spec']['preset']} preset, {seeds} seed{'s' if seeds != 1 else ''})"
        returns.scatter(
            x + offset,
            [b[r]["final_J_median"] for r in BRANCHES],
            s=60,
            marker=marker,
            c=[COLOURS[r] for r in BRANCHES],
            edgecolor="black",
            zorder=3,
        )
        returns.scatter([], [], s=60, marker=marker, c="0.7", edgecolor="black", label=label)  # legend entry
        times.bar(
            x + offset,
            [b[r]["time_per_epoch_s"] for r in BRANCHES],
            0.3,
            hatch="" if k == 0 else "//",
            color=[COLOURS[r] for r in BRANCHES],
            alpha=0.6,
            edgecolor="black",
        )
        times.bar([0], [0], 0, hatch="" if k == 0 else "//", color="0.85", edgecolor="black", label=label)
    first, second = shipped.get("reference_policies", {}), live.get("reference_policies", {})
    draw_references(returns, first)
    differ = any(abs(first[k]["J"] - second[k]["J"]) > 1e-9 for k in first.keys() & second.keys())
    if differ:  # another preset evaluates on another number of start states: its own reference values
        draw_references(returns, second, ls=":", suffix=f" ({names[1]})")
    for ax in (returns, times):
        ax.set_xticks(x, [LABELS[b] for b in BRANCHES], fontsize=8)
        ax.legend(fontsize=7, loc="best")
    returns.set_ylabel("median final J over seeds")
    returns.set_title(
        "final J; dashed: the reference policies"
        + (f" ({names[0]}); dotted: {names[1]}'s (other start states)" if differ else " on the same start states"),
        fontsize=9,
    )
    times.set_ylabel("seconds per epoch (training + evaluation)")
    times.set_title("time per epoch, on the machine that ran each", fontsize=9)
    return fig
