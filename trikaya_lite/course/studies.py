"""The task studies of notebooks 06-08: Chapter 5's figures and tables, from shipped or live pipeline runs.

* Fig. 5.2, left: box plots of J per branch (:func:`plot_returns`, :func:`plot_final_returns`), with the
  task's reference policies on the same start states as dashed lines;
* Fig. 5.2, right: 10-epoch moving means with a +-1 sd band over seeds (Section 5.2.1.1);
* Fig. 5.4: box plots of C_max per branch (:func:`plot_constraint`);
* Tables 5.6, 5.8, 5.10, 5.12: the resource columns as measured here (:func:`resource_table`);
* Fig. 5.3 and Table 5.13's videos: one evaluation episode per branch from the same start state, side by
  side (:func:`branch_animation`);
* notebook 07: one agent in pymunk and in MuJoCo (:func:`backend_comparison`); notebook 08: the constraint
  values along an episode (:func:`constraint_trace`);
* a live pipeline run with the shipped run's settings (:func:`live_pipeline`);
* how firm a verdict is: the same seeds run twice on two arithmetic paths (:func:`rerun_final_values`,
  :func:`plot_paired_gaps`).

Logs are ``{branch: {seed: [epoch rows]}}``, as ``pretrained.load_logs`` returns them (row 0 is the
untrained agent's evaluation); a summary is a pipeline's ``summary.json`` (``pretrained.load_summary``).
Nothing here knows a result: every number shown is computed from the data passed in.
"""
from __future__ import annotations

import copy
import html
import math
import tempfile
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..experiment.analysis import BRANCH_COLOURS, BRANCH_LABELS, BRANCHES, WHISKER, branch_logs, box_stats, epoch_seconds
from ..experiment.analysis import cell_data, compare_boxes, judge, reduction_percent, relative_speed_up
from ..experiment.report import moving_average
from ..experiment.results import RESULTS_DIR
from ..experiment.sweep import complete_cells
from ..pretrained import make_for
from .testing import budget, running_as_test

__all__ = [
    "BRANCHES",
    "COLOURS",
    "LABELS",
    "RESOURCE_COLUMNS",
    "Episode",
    "LiveRun",
    "Table",
    "backend_comparison",
    "box_stats",
    "branch_animation",
    "compare",
    "constraint_trace",
    "describe_comparison",
    "draw_references",
    "final_values",
    "learning_curves",
    "live_pipeline",
    "live_spec",
    "mujoco_frames",
    "outcome_table",
    "outcomes",
    "plot_backend_comparison",
    "plot_constraint",
    "plot_constraint_traces",
    "plot_final_returns",
    "plot_returns",
    "plot_run_comparison",
    "read_pipeline_logs",
    "record_branches",
    "resource_rows",
    "resource_table",
    "time_per_epoch",
    "trained_values",
]

LABELS = BRANCH_LABELS       # the analysis layer's branches, labels and colours, under the names notebooks use
COLOURS = BRANCH_COLOURS
compare = compare_boxes      # the analysis layer's comparison of two boxes, under the notebooks' name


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
    return {b: np.array([_value(seeds[s][-1], metric) for s in sorted(seeds)])
            for b, seeds in _checked_logs(logs).items()}


def trained_values(logs, metric: str = "J") -> dict[str, np.ndarray]:
    """``metric`` of every trained epoch (epoch >= 1) of every seed, per branch: what Fig. 5.2's boxes summarise."""
    return {b: np.array([_value(r, metric) for s in sorted(seeds) for r in seeds[s] if r["epoch"] >= 1])
            for b, seeds in _checked_logs(logs).items()}


def learning_curves(logs, metric: str = "J", window: int = 10) -> dict[str, dict]:
    """Per branch: every seed's ``window``-epoch trailing moving mean, their mean and sd over seeds (Fig. 5.2, right)."""
    if window < 1:
        raise ValueError(f"window must be a positive number of epochs, got {window!r}")
    curves = {}
    for branch, seeds in _checked_logs(logs).items():
        lengths = {s: len(rows) for s, rows in seeds.items()}
        if len(set(lengths.values())) != 1:
            raise ValueError(f"branch {branch!r}: the seeds have different numbers of epochs {lengths}; "
                             f"finish the interrupted runs first")
        raw = np.array([[_value(r, metric) for r in seeds[s]] for s in sorted(seeds)])
        smooth = np.array([moving_average(run, window) for run in raw])
        epochs = np.array([r["epoch"] for r in seeds[min(seeds)]])
        curves[branch] = {"epochs": epochs, "raw": raw, "curves": smooth, "mean": smooth.mean(0),
                          "std": smooth.std(0)}
    return curves


def time_per_epoch(rows_by_seed) -> float:
    """Mean seconds per trained epoch (training plus its evaluation, epochs >= 1, all seeds pooled).

    The "Avg. Time per Epoch" column of Tables 5.6-5.12: :func:`.analysis.epoch_seconds`, as the
    pipeline summary computes it.
    """
    return epoch_seconds(rows_by_seed)


def describe_comparison(values: dict, a: str = "ticket", b: str = "random_short", what: str = "final J",
                        pairs: str = "paired seeds") -> str:
    """One sentence comparing two boxes, worded from the numbers (true whichever way they come out).

    ``pairs`` names what position i of the two arrays shares (the seed; for pooled epochs, seed and epoch).
    """
    c = compare_boxes(values, a, b)
    name_a, name_b = LABELS.get(a, a), LABELS.get(b, b)
    if c["gap"] > 0:
        head = f"{name_a}'s median {what} ({c['median_a']:.2f}) is above {name_b}'s ({c['median_b']:.2f}) by {c['gap']:.2f}"
    elif c["gap"] < 0:
        head = (f"{name_a}'s median {what} ({c['median_a']:.2f}) is below {name_b}'s ({c['median_b']:.2f}) by "
                f"{-c['gap']:.2f}")
    else:
        head = f"{name_a} and {name_b} have the same median {what} ({c['median_a']:.2f})"
    n = f"{c['n_a']} values" if c["n_a"] != c["n_b"] else f"{c['n_a']} value{'s' if c['n_a'] != 1 else ''} each"
    if c["exceeds_iqr"]:
        spread = (f"that gap is larger than the wider of the two boxes (IQR {c['larger_iqr']:.2f}), so the "
                  f"difference stands out from the spread ({n})")
    else:
        spread = (f"that gap is not larger than the wider of the two boxes (IQR {c['larger_iqr']:.2f}), so it "
                  f"lies within the spread ({n}) and does not separate the two")
    wins = "" if c["wins"] is None else f"; {name_a} is ahead in {c['wins']} of {c['n_a']} {pairs}"
    return f"{head}; {spread}{wins}."


# ---------------------------------------------------------------------------------- figures 5.2 and 5.4
def _figure(width: float, height: float, ncols: int = 1):
    from matplotlib.figure import Figure
    fig = Figure(figsize=(width, height), layout="constrained")
    return fig, fig.subplots(1, ncols)


def _boxes(ax, values: dict, points: bool = False) -> None:
    branches = list(values)
    parts = ax.boxplot([values[b] for b in branches], tick_labels=[LABELS[b] for b in branches],
                       patch_artist=True, widths=0.55, whis=WHISKER)
    for patch, b in zip(parts["boxes"], branches):
        patch.set_facecolor(COLOURS[b])
        patch.set_alpha(0.45)
    for median in parts["medians"]:
        median.set_color("black")
    if points:   # few values: show every one of them beside its box
        for i, b in enumerate(branches, start=1):
            v = np.asarray(values[b])
            offsets = np.linspace(-0.12, 0.12, v.size) if v.size > 1 else np.zeros(1)
            ax.scatter(i + 0.36 + offsets, v, s=14, color=COLOURS[b], edgecolor="black", lw=0.4, zorder=3)


def draw_references(ax, references: dict | None, metric: str = "J", label: bool = True, ls: str = "--",
                suffix: str = "") -> None:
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
        ax.annotate(text, (1.0, value), xycoords=("axes fraction", "data"), xytext=(-3, 2 if above else -2),
                    textcoords="offset points", ha="right", va="bottom" if above else "top", fontsize=7, color="0.35")

    for cluster in clusters:
        if len(cluster) == 2:
            (lower, lower_name), (upper, upper_name) = cluster
            name_at(f"{lower_name} policy{suffix}", lower, above=False)
            name_at(f"{upper_name} policy{suffix}", upper)
        elif len(cluster) > 2:
            name_at(" / ".join(name for _, name in reversed(cluster)) + f" policies{suffix}", cluster[-1][0])
        else:
            name_at(f"{cluster[0][1]} policy{suffix}", cluster[0][0])


def plot_returns(logs, references: dict | None = None, metric: str = "J", window: int = 10,
                 title: str | None = None):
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


def plot_final_returns(logs, references: dict | None = None, metric: str = "J", title: str | None = None):
    """Box plots of the final epoch's ``metric``, one value per seed, every value drawn beside its box."""
    fig, ax = _figure(6.2, 4.0)
    _boxes(ax, final_values(logs, metric), points=True)
    draw_references(ax, references, metric)
    ax.set_ylabel(f"final {metric} (last epoch), one dot per seed")
    ax.set_title(title or f"final {metric} per seed", fontsize=9)
    return fig


def rerun_final_values(task: str, sweeps: tuple[str, ...] = ("main", "main_auto"), results_dir=None) -> dict:
    """Per committed sweep (default: the main sweep on the numpy update and its re-run on
    ``update_backend='auto'``), the task's final J per branch over the seeds every sweep completed:
    ``{sweep: {branch: array over seeds}}``, plus ``"seeds"``. Read from ``pretrained/results``."""
    root = Path(results_dir) if results_dir is not None else RESULTS_DIR
    cells = {}
    for name in sweeps:
        found = [(cell_dir, seeds) for _, spec, cell_dir, seeds in complete_cells(root / name)
                 if spec.task == task and spec.csm and seeds]
        if not found:
            raise ValueError(f"sweep {name!r} under {root} has no complete run of task {task!r}")
        cells[name] = found[0]
    seeds = sorted(set.intersection(*(set(s) for _, s in cells.values())))
    if not seeds:
        raise ValueError(f"the sweeps {list(sweeps)} share no complete seed of task {task!r}")
    out = {name: {b: np.array(v["final_J"]) for b, v in cell_data(cell_dir, seeds).items() if b in BRANCHES}
           for name, (cell_dir, _) in cells.items()}
    return {**out, "seeds": seeds}


def plot_paired_gaps(runs: dict, a: str = "ticket", b: str = "random_short", title: str | None = None):
    """Each seed's final-J gap a − b in several runs of the same seeds (``runs``: as :func:`rerun_final_values`
    returns), one line per seed across the runs, with each run's verdict on 'a beats b' (:func:`judge`)."""
    names = [k for k in runs if k != "seeds"]
    gaps = np.array([runs[n][a] - runs[n][b] for n in names])     # [run, seed]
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
    positive = {b: np.maximum(np.abs(v), 1e-12) for b, v in values.items()}   # log axis; C_max >= 0 here
    _boxes(ax, positive)
    ax.set_yscale("log")
    ax.set_ylabel(f"{metric} per evaluation (all trained epochs)")
    ax.set_title(title or f"constraint violation {metric}, every trained epoch of every seed (lower is safer)",
                 fontsize=9)
    return fig


# ---------------------------------------------------------------------------------- resource table
def _duration(seconds: float) -> str:
    if seconds >= 3600:
        return f"{int(seconds // 3600)} h {int(seconds % 3600 // 60):02d} m"
    if seconds >= 120:
        return f"{seconds / 60:.1f} min"
    return f"{seconds:.1f} s"


def resource_rows(summary: dict) -> list[dict]:
    """One row per branch with the columns of Tables 5.6-5.12, measured in this run.

    Relative speed-up = 100 (t_full / t_branch - 1) per epoch (Table 5.6: 7.4 min vs 2.5 min is +197 %);
    parameter reduction = 100 (1 - N_branch / N_full) over actor and critic; layer-size reduction =
    100 (1 - sum of the actor's hidden sizes / the full actor's), the reduction Table 5.1 and the thesis's
    resource tables print (99 % for [1, 1] out of [100, 100]).
    """
    branches = summary.get("branches") if isinstance(summary, dict) else None
    if not branches or "full" not in branches:
        raise ValueError("summary must be a pipeline summary with summary['branches']['full']")
    full = branches["full"]
    rows = []
    for b in BRANCHES:
        if b not in branches:
            continue
        r = branches[b]
        layer = reduction_percent(sum(r["actor_hidden"]), sum(full["actor_hidden"]))
        rows.append({"branch": b, "label": LABELS[b], "actor_hidden": list(r["actor_hidden"]),
                     "critic_hidden": list(r["critic_hidden"]), "parameters": int(r["parameters"]),
                     "total_time_s": float(r["total_time_s"]), "time_per_epoch_s": float(r["time_per_epoch_s"]),
                     "cpu_percent": r.get("cpu_percent"), "peak_rss_mb": r.get("peak_rss_mb"),
                     "speed_up_percent": relative_speed_up(full["time_per_epoch_s"], r["time_per_epoch_s"]),
                     "parameter_reduction_percent": reduction_percent(r["parameters"], full["parameters"]),
                     "layer_size_reduction_percent": layer})
    return rows


@dataclass
class Table:
    """A small table that shows itself as HTML in a notebook and as text (markdown) elsewhere; no pandas."""

    columns: list[str]
    rows: list[list[str]]
    caption: str = ""

    def _repr_html_(self) -> str:
        head = "".join(f"<th>{html.escape(c)}</th>" for c in self.columns)
        body = "".join("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in row) + "</tr>" for row in self.rows)
        caption = f"<caption>{html.escape(self.caption)}</caption>" if self.caption else ""
        return f"<table>{caption}<thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"

    def __str__(self) -> str:
        lines = [" | ".join(self.columns), " | ".join("---" for _ in self.columns)]
        lines += [" | ".join(row) for row in self.rows]
        return "\n".join(([self.caption] if self.caption else []) + lines)


RESOURCE_COLUMNS = ["branch", "hidden (actor / critic)", "parameters", "total training time", "time per epoch",
                    "CPU load", "peak memory", "relative speed-up", "parameter reduction", "layer-size reduction"]


def _resource_cells(r: dict) -> list[str]:
    reference = r["branch"] == "full"
    cpu = "–" if r["cpu_percent"] is None else f"{r['cpu_percent']:.0f} %"
    memory = "–" if r["peak_rss_mb"] is None else f"{r['peak_rss_mb']:.0f} MB"
    return [r["label"], f"{r['actor_hidden']} / {r['critic_hidden']}", f"{r['parameters']:,}",
            _duration(r["total_time_s"]), _duration(r["time_per_epoch_s"]), cpu, memory,
            "(reference)" if reference else f"{r['speed_up_percent']:+.0f} %",
            "(reference)" if reference else f"{r['parameter_reduction_percent']:.1f} %",
            "(reference)" if reference else f"{r['layer_size_reduction_percent']:.0f} %"]


def resource_table(summary: dict, caption: str | None = None) -> Table:
    """The resource comparison of Tables 5.6-5.12 for a pipeline summary (the columns of :func:`resource_rows`)."""
    spec = summary.get("spec", {})
    seeds = len(spec.get("seeds", [])) or summary["branches"]["full"].get("seeds", "?")
    default = (f"{spec.get('task', '?')}: preset {spec.get('preset', '?')}, {seeds} seed(s), backend "
               f"{spec.get('backend', '?')}; total time per seed, on the machine that ran it")
    return Table(RESOURCE_COLUMNS, [_resource_cells(r) for r in resource_rows(summary)],
                 default if caption is None else caption)


def outcome_table(table: dict[str, dict], keys: list[str] | None = None, caption: str = "") -> Table:
    """:func:`outcomes` as a :class:`Table`, one row per policy (``keys``: the columns; default all)."""
    if not table:
        raise ValueError("outcome_table needs at least one row")
    keys = list(next(iter(table.values()))) if keys is None else keys
    rows = [[LABELS.get(name, name)] + [f"{values.get(k, float('nan')):.3g}" for k in keys]
            for name, values in table.items()]
    return Table(["policy"] + keys, rows, caption)


# ---------------------------------------------------------------------------------- episodes and animations
@dataclass
class Episode:
    """One recorded evaluation episode: its states (reset to end), its return R and whether it ended."""

    branch: str
    states: list
    ret: float
    steps: int
    finished: bool          # False when max_steps cut it short


def _policy(agent) -> Callable:
    if hasattr(agent, "frozen_policy"):
        return agent.frozen_policy()
    if callable(agent):
        return agent
    raise ValueError(f"expected an agent with frozen_policy() or a policy obs -> action, got {type(agent).__name__}")


def mujoco_frames(env, size: tuple[int, int]) -> tuple[bool, str]:
    """(True, "") when the env's MuJoCo engine renders offscreen in this process, else (False, the reason)."""
    base = env.unwrapped
    if base.backend != "mujoco":
        return False, f"the {base.backend} engine has no renderer of its own"
    if base.state is None:
        base.reset(seed=0)
    try:
        frame = base.physics.render(*size)
    except Exception as error:  # noqa: BLE001 - any renderer failure means: draw with matplotlib
        return False, f"MuJoCo's offscreen renderer failed: {type(error).__name__}: {error}"
    if frame is None:
        import os
        return False, (f"MuJoCo's offscreen renderer gave no frame with MUJOCO_GL={os.environ.get('MUJOCO_GL', 'unset')}"
                       f" (no working OpenGL backend in this process; notebook 00 tries each one)")
    return True, ""


def record_branches(task: str, agents: dict, seed: int = 0, backend: str = "pymunk", max_steps: int | None = None,
                    csm: bool = True) -> dict[str, Episode]:
    """One evaluation episode per branch, every one from the same start state (``env.reset(seed=seed)``)."""
    from ..render_animation import record_episode
    if not agents:
        raise ValueError("agents must map at least one branch name to an agent or a policy")
    episodes = {}
    for branch, agent in agents.items():
        env = make_for(task, agent, backend=backend, csm=csm)
        states, ret = record_episode(env, _policy(agent), seed=seed, max_steps=max_steps)
        base = env.unwrapped
        finished = base.steps >= base.task.horizon or base.task.terminated(base.state)
        episodes[branch] = Episode(branch, states, ret, len(states) - 1, bool(finished))
        env.close()
    return episodes


def _frame_indices(length: int, max_frames: int) -> list[int]:
    """At most ``max_frames`` evenly spaced indices of 0..length-1, the first and the last among them."""
    if max_frames < 2:
        raise ValueError(f"max_frames must be at least 2, got {max_frames!r}")
    every = max(1, math.ceil((length - 1) / (max_frames - 1)))
    indices = list(range(0, length, every))
    if indices[-1] != length - 1:
        indices.append(length - 1)
    return indices


def _mujoco_renders(task: str, episodes: dict, indices: list[int], size: tuple[int, int]) -> dict | None:
    """MuJoCo frames of the recorded states at ``indices`` (each state put into a MuJoCo model and drawn),
    or None, with the reason printed, when MuJoCo cannot render here."""
    from .. import make
    env = make(task, backend="mujoco")
    works, reason = mujoco_frames(env, size)
    if not works:
        env.close()
        print(f"MuJoCo frames unavailable: {reason}. Drawing the episodes with matplotlib instead.")
        return None
    physics, frames = env.unwrapped.physics, {}
    for branch, episode in episodes.items():
        frames[branch] = []
        for i in indices:
            physics.reset(episode.states[min(i, len(episode.states) - 1)])
            frames[branch].append(physics.render(*size))
    env.close()
    return frames


def branch_animation(task: str, agents: dict, seed: int = 0, backend: str = "pymunk", max_frames: int | None = None,
                     max_steps: int | None = None, size: tuple[int, int] = (320, 260)):
    """Fig. 5.3 / Table 5.13: one evaluation episode per branch from the same start state, side by side.

    The bodies move in ``backend``. With ``backend="mujoco"`` the frames are MuJoCo's offscreen renders when
    rendering works in this process; otherwise the reason is printed and the same MuJoCo episodes are drawn
    with the task's matplotlib drawing. ``max_frames`` (default: 6 in test mode, 60 otherwise) bounds the
    frames of the HTML player, which plays at real time. Returns a
    :class:`~trikaya_lite.render_animation.Animation` with ``.renderer`` and ``.episodes`` set.
    """
    from matplotlib.animation import FuncAnimation
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from ..render_animation import Animation
    from ..tasks import TASKS
    max_frames = budget(test=6, classroom=60) if max_frames is None else max_frames
    episodes = record_branches(task, agents, seed, backend, max_steps)
    length = max(len(e.states) for e in episodes.values())
    indices = _frame_indices(length, max_frames)
    frames = _mujoco_renders(task, episodes, indices, size) if backend == "mujoco" else None
    renderer = "MuJoCo offscreen" if frames is not None else "matplotlib drawing"
    task_object = TASKS[task]()
    width, height = size
    n = len(episodes)
    fig = Figure(figsize=(n * width / 100, (height + 48) / 100), dpi=100)
    FigureCanvasAgg(fig)
    axes = [fig.add_axes((i / n + 0.005, 0.01, 1 / n - 0.01, height / (height + 48))) for i in range(n)]
    clock = fig.text(0.5, 0.995, "", ha="center", va="top", fontsize=9)
    images = {}

    def title(episode: Episode) -> str:
        label = LABELS.get(episode.branch, episode.branch)
        return f"{label}\nR = {episode.ret:.1f} over {episode.steps} steps" + ("" if episode.finished else " (cut)")

    def draw(k: int):
        step = indices[k]
        for ax, episode in zip(axes, episodes.values()):
            if frames is not None:
                if episode.branch not in images:
                    ax.set_axis_off()
                    images[episode.branch] = ax.imshow(frames[episode.branch][k])
                images[episode.branch].set_data(frames[episode.branch][k])
            else:
                ax.clear()
                task_object.draw(ax, episode.states[min(step, len(episode.states) - 1)])
                ax.set_aspect("equal")
                ax.set_axis_off()
            ax.set_title(title(episode), fontsize=8)
        clock.set_text(f"t = {step * task_object.dt:.2f} s  ({backend} physics, {renderer}, start state seed {seed})")
        return []

    every = indices[1] - indices[0] if len(indices) > 1 else 1
    fps = 1.0 / (task_object.dt * every)
    animation = Animation(FuncAnimation(fig, draw, frames=len(indices), interval=1000.0 / fps, blit=False), fig, fps)
    animation.renderer, animation.episodes = renderer, episodes
    return animation


# ---------------------------------------------------------------------------------- notebook 07: two engines
def _points(task, state) -> tuple[np.ndarray, np.ndarray | None]:
    """(the end effector's (x, y) in the world frame, the puck's (x, y) or None) of a state."""
    arm = getattr(task, "arm", None)
    effector = np.asarray(arm.ee_position(state.q))[:2] if arm is not None else np.asarray(state.q)[:2]
    puck = state.extra.get("puck")
    return effector.copy(), (None if puck is None else np.asarray(puck)[:2].copy())


def _run(env, policy, seed: int, max_steps: int | None) -> dict:
    base = env.unwrapped
    obs, _ = env.reset(seed=seed)
    start = copy.deepcopy(base.state)
    q, effector, puck, rewards, info = [base.state.q.copy()], [], [], [], {}
    point, p = _points(base.task, base.state)
    effector.append(point)
    puck.append(p)
    while True:
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        rewards.append(float(reward))
        q.append(base.state.q.copy())
        point, p = _points(base.task, base.state)
        effector.append(point)
        puck.append(p)
        if terminated or truncated or (max_steps is not None and len(rewards) >= max_steps):
            break
    rewards = np.array(rewards)
    gamma = base.task.gamma
    outcome = {k: v for k, v in info.items() if k not in ("f", "g", "c", "c_dq", "has_hit")}
    return {"start": start, "q": np.array(q), "effector": np.array(effector),
            "puck": None if puck[0] is None else np.array(puck), "rewards": rewards, "R": float(rewards.sum()),
            "J": float(np.sum(gamma ** np.arange(rewards.size) * rewards)), "steps": int(rewards.size),
            "terminated": bool(terminated), "outcome": outcome}


def backend_comparison(task: str, agent, seed: int = 0, backends: tuple[str, str] = ("pymunk", "mujoco"),
                       max_steps: int | None = None, csm: bool = True) -> dict:
    """The same policy from the same start state in two engines: trajectories, outcomes, per-step gaps.

    Both envs are the same :class:`~trikaya_lite.tasks.Task` (constraints, reward, reset) moved by a different
    engine, so every difference is the engines'. ``difference`` holds, over the steps both episodes lasted,
    the distance between the joint configurations, the end effectors and the pucks.
    """
    if len(backends) != 2 or backends[0] == backends[1]:
        raise ValueError(f"backends must name two different engines, got {backends!r}")
    policy = _policy(agent)
    runs, task_object = {}, None
    for backend in backends:
        env = make_for(task, agent, backend=backend, csm=csm)
        task_object = task_object or env.unwrapped.task
        runs[backend] = _run(env, policy, seed, max_steps)
        env.close()
    a, b = (runs[k] for k in backends)
    common = min(len(a["q"]), len(b["q"]))
    difference = {"t": np.arange(common) * task_object.dt,
                  "q": np.linalg.norm(a["q"][:common] - b["q"][:common], axis=1),
                  "effector": np.linalg.norm(a["effector"][:common] - b["effector"][:common], axis=1)}
    if a["puck"] is not None and b["puck"] is not None:
        difference["puck"] = np.linalg.norm(a["puck"][:common] - b["puck"][:common], axis=1)
    start_gap = float(np.abs(a["start"].q - b["start"].q).max())
    return {"task": task, "task_object": task_object, "backends": tuple(backends), "seed": seed, "runs": runs,
            "difference": difference, "start_gap": start_gap}


def plot_backend_comparison(result: dict):
    """Left: both engines' end-effector (and puck) paths over the task's drawing; right: the per-step gaps."""
    fig, (scene, gaps) = _figure(11.5, 4.2, ncols=2)
    first, second = result["backends"]
    runs, task = result["runs"], result["task_object"]
    task.draw(scene, runs[first]["start"])
    styles = {first: {"color": "tab:purple", "ls": "-"}, second: {"color": "tab:cyan", "ls": "--"}}
    handles = []
    for backend, run in runs.items():
        handles += scene.plot(*run["effector"].T, lw=2, label=f"end effector, {backend}", **styles[backend], zorder=8)
        if run["puck"] is not None:
            handles += scene.plot(*run["puck"].T, lw=1.5, alpha=0.9, label=f"puck, {backend}", zorder=8,
                                  color="black" if backend == first else "dimgray", ls=styles[backend]["ls"])
        scene.plot(*run["effector"][-1], "x", ms=8, mew=2, color=styles[backend]["color"], zorder=9)
    scene.set_aspect("equal")
    scene.set_axis_off()
    scene.legend(handles=handles, fontsize=7, loc="upper center", bbox_to_anchor=(0.5, 0.0), ncol=2)
    scene.set_title(f"{result['task']}, start state seed {result['seed']} (x: where each engine ended)", fontsize=9)
    for key, colour in (("q", "tab:red"), ("effector", "tab:purple"), ("puck", "black")):
        if key in result["difference"]:
            gaps.plot(result["difference"]["t"], np.maximum(result["difference"][key], 1e-12), color=colour,
                      label={"q": "|q_pymunk - q_mujoco| (joint space)", "effector": "end effector (m)",
                             "puck": "puck (m)"}[key].replace("pymunk", first).replace("mujoco", second))
    gaps.set_yscale("log")
    gaps.set_xlabel("time (s)")
    gaps.set_ylabel("distance between the engines' states (0 drawn at 1e-12)")
    gaps.legend(fontsize=8)
    gaps.set_title("per-step difference, over the steps both episodes lasted", fontsize=9)
    return fig


def _nan_mean(values) -> float:
    """The mean of the finite values (e.g. the time to the hit over the episodes that had one), NaN if none."""
    finite = [float(v) for v in values if np.isfinite(v)]
    return float(np.mean(finite)) if finite else float("nan")


def outcomes(task: str, agents: dict, episodes: int, seed: int = 12345, backend: str = "pymunk", csm: bool = True,
             references: bool = True) -> dict[str, dict]:
    """J, R and the task's outcome measures (hits, goals, ...: ``Task.episode_info``) of every agent and, with
    ``references``, of the task's reference policies, averaged over ``episodes`` evaluation episodes from the
    start states ``seed, seed + 1, ...`` (as the pipeline evaluates). Each policy gets an env of its own (a
    reference policy is built for the env it drives: scripted ones read its controller)."""
    from .. import make
    from ..experiment.evaluate import rollout
    from ..metrics import compute_metrics

    def score(env, policy) -> dict:
        records = rollout(env, policy, episodes, seed=seed)
        metrics = compute_metrics(records, env.unwrapped.task.gamma)
        keys = [k for k, v in records[0].outcome.items()
                if k != "has_hit" and isinstance(v, (int, float, np.floating))]   # has_hit: a per-step flag
        env.close()
        return {"J": metrics.J, "R": metrics.R, **{k: _nan_mean([r.outcome[k] for r in records]) for k in keys}}

    table = {name: score(make_for(task, agent, backend=backend, csm=csm), _policy(agent)) for name, agent in agents.items()}
    if references:
        probe = make(task, backend=backend, csm=csm)
        for name in probe.task.reference_policies(probe):
            env = make(task, backend=backend, csm=csm)
            table[name] = score(env, env.task.reference_policies(env)[name])
    return table


# ---------------------------------------------------------------------------------- notebook 08: constraint values
def constraint_trace(env, policy, seed: int = 0, max_steps: int | None = None) -> dict:
    """f(q), g(q), the per-step violation c and the velocity violation c_q_dot along one episode (Section 5.1.3).

    ``f`` has shape (steps, F) and ``g`` (steps, G); row 0 is the start state.
    """
    base = env.unwrapped
    policy = _policy(policy)
    obs, info = env.reset(seed=seed)
    f, g, c, c_dq, rewards = [info["f"]], [info["g"]], [info["c"]], [info["c_dq"]], []
    while True:
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        f.append(info["f"])
        g.append(info["g"])
        c.append(info["c"])
        c_dq.append(info["c_dq"])
        rewards.append(float(reward))
        if terminated or truncated or (max_steps is not None and len(rewards) >= max_steps):
            break
    constraints = base.task.constraints
    return {"t": np.arange(len(c)) * base.task.dt, "f": np.array(f, dtype=float).reshape(len(c), -1),
            "g": np.array(g, dtype=float).reshape(len(c), -1), "c": np.array(c), "c_dq": np.array(c_dq),
            "rewards": np.array(rewards), "f_names": list(constraints.f_names), "g_names": list(constraints.g_names),
            "csm": base.csm}


def plot_constraint_traces(traces: dict, title: str | None = None):
    """|f| (log scale) and max g along episodes, one line per trace (e.g. CSM on and CSM off)."""
    fig, (left, right) = _figure(11.0, 3.8, ncols=2)
    for (label, trace), colour in zip(traces.items(), ("tab:blue", "tab:red", "tab:green", "tab:purple")):
        if trace["f"].shape[1]:
            left.plot(trace["t"], np.maximum(np.abs(trace["f"]).max(1), 1e-12), color=colour, label=label)
        if trace["g"].shape[1]:
            right.plot(trace["t"], trace["g"].max(1), color=colour, label=label)
    left.set_yscale("log")
    left.set_xlabel("time (s)")
    left.set_ylabel("|f(q)|, the equality constraint")
    left.set_title("equality: 0 on the manifold", fontsize=9)
    right.axhline(0.0, color="black", lw=0.8)
    right.set_xlabel("time (s)")
    right.set_ylabel("max_i g_i(q)")
    right.set_title("inequalities: violated above 0", fontsize=9)
    for ax in (left, right):
        ax.legend(fontsize=8)
    if title:
        fig.suptitle(title, fontsize=10)
    return fig


# ---------------------------------------------------------------------------------- live pipeline runs
@dataclass
class LiveRun:
    """A finished pipeline folder: where it is, its summary and its logs (same layout as the shipped ones)."""

    out: Path
    summary: dict
    logs: dict = field(repr=False)


def live_spec(task: str, seed: int = 0, preset: str | None = None):
    """The shipped run's :class:`~trikaya_lite.experiment.pipeline.PipelineSpec` with one seed and ``preset``.

    ``preset`` defaults to ``budget(test="test", classroom="classroom")``; everything else (backend, CSM,
    sizes, sparsity, pruning method, overrides) is the shipped run's, so the two summaries compare.
    """
    from .. import pretrained
    from ..experiment.pipeline import PipelineSpec
    spec = dict(pretrained.load_summary(task)["spec"])
    spec.update(preset=budget(test="test", classroom="classroom") if preset is None else preset, seeds=(int(seed),))
    return PipelineSpec(**spec)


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
        returns.scatter(x + offset, [b[r]["final_J_median"] for r in BRANCHES], s=60, marker=marker,
                        c=[COLOURS[r] for r in BRANCHES], edgecolor="black", zorder=3)
        returns.scatter([], [], s=60, marker=marker, c="0.7", edgecolor="black", label=label)   # legend entry
        times.bar(x + offset, [b[r]["time_per_epoch_s"] for r in BRANCHES], 0.3, hatch="" if k == 0 else "//",
                  color=[COLOURS[r] for r in BRANCHES], alpha=0.6, edgecolor="black")
        times.bar([0], [0], 0, hatch="" if k == 0 else "//", color="0.85", edgecolor="black", label=label)
    first, second = shipped.get("reference_policies", {}), live.get("reference_policies", {})
    draw_references(returns, first)
    differ = any(abs(first[k]["J"] - second[k]["J"]) > 1e-9 for k in first.keys() & second.keys())
    if differ:   # another preset evaluates on another number of start states: its own reference values
        draw_references(returns, second, ls=":", suffix=f" ({names[1]})")
    for ax in (returns, times):
        ax.set_xticks(x, [LABELS[b] for b in BRANCHES], fontsize=8)
        ax.legend(fontsize=7, loc="best")
    returns.set_ylabel("median final J over seeds")
    returns.set_title("final J; dashed: the reference policies" + (
        f" ({names[0]}); dotted: {names[1]}'s (other start states)" if differ else " on the same start states"),
        fontsize=9)
    times.set_ylabel("seconds per epoch (training + evaluation)")
    times.set_title("time per epoch, on the machine that ran each", fontsize=9)
    return fig
