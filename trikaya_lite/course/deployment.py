"""Notebook 10: what a ticket saves when deployed, and what it does not (Section 4.2).

A view by theme (see :mod:`.sparsity_sweep`): figures of ``deploy.deployment_costs``
(:func:`plot_deployment_costs`, Eqs. 4.4-4.5) and of measured latencies (:func:`plot_latency`); one
evaluation step split into the policy call, the ATACOM step and the rest of ``env.step``
(:func:`evaluation_step_costs`, :func:`plot_evaluation_step_costs`); E episodes one by one (``rollout``)
against side by side (``rollout_vector``), checked to agree bit for bit (:func:`vector_evaluation_speed`,
:func:`plot_vector_evaluation_speed`).
"""

from __future__ import annotations

import math

import numpy as np

from ..experiment.analysis import BRANCH_COLOURS, BRANCH_LABELS
from .sweeps import _figure

__all__ = [
    "STEP_PARTS",
    "STEP_PART_LABELS",
    "WAY_LABELS",
    "evaluation_step_costs",
    "plot_deployment_costs",
    "plot_evaluation_step_costs",
    "plot_latency",
    "plot_vector_evaluation_speed",
    "vector_evaluation_speed",
]


# ---------------------------------------------------------------------------------- deployment (notebook 10)
def plot_deployment_costs(costs: dict):
    """Parameters, FLOPs and weight bytes of full vs ticket per task, log scale, with the ratio full / ticket.

    ``costs`` is {task: {"full": deployment_costs(...), "ticket": deployment_costs(...)}}.
    """
    fig, axes = _figure(1, 3, width=4.2, height=3.6)
    tasks = list(costs)
    x = np.arange(len(tasks))
    for ax, (key, title) in zip(
        axes[0],
        (
            ("parameters", "actor parameters"),
            ("flops", "FLOPs per forward pass"),
            ("weight_bytes", "bytes of float32 weights"),
        ),
    ):
        for offset, b in ((-0.2, "full"), (0.2, "ticket")):
            values = [costs[t][b][key] for t in tasks]
            ax.bar(x + offset, values, 0.4, color=BRANCH_COLOURS[b], label=BRANCH_LABELS[b])
        for xi, t in zip(x, tasks):
            ratio = costs[t]["full"][key] / costs[t]["ticket"][key]
            ax.text(xi + 0.2, costs[t]["ticket"][key], f"÷{ratio:,.0f}", ha="center", va="bottom", fontsize=7)
        ax.set_yscale("log")
        ax.set_ylim(top=20 * max(costs[t]["full"][key] for t in tasks))  # room for the legend
        ax.set_xticks(x, [t.replace("_", "\n") for t in tasks], fontsize=8)
        ax.set_title(title, fontsize=9)
    axes[0][0].legend(fontsize=7, loc="upper right")
    fig.set_label(
        "actor sizes: "
        + "; ".join(
            f"{t} full {list(c['full']['hidden'])}, ticket {list(c['ticket']['hidden'])}" for t, c in costs.items()
        )
    )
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
    series = [
        (
            f"{BRANCH_LABELS[b]}, {'torch actor (DDPG.act)' if path == 'torch' else 'numpy export'}",
            [latency[t][b][path] for t in tasks],
            BRANCH_COLOURS[b],
            hatch,
        )
        for b, path, hatch in bars
    ]
    if atacom is not None:
        series.append(("ATACOM controller step (Algorithm 2.1)", [atacom[t] for t in tasks], "0.6", ".."))
    for i, (label, values, colour, hatch) in enumerate(series):
        offset = (i - (len(series) - 1) / 2) * width
        ax.bar(x + offset, values, width, color=colour, hatch=hatch, edgecolor="k", lw=0.5, label=label)
        for xi, value in zip(x, values):
            ax.text(
                xi + offset,
                value,
                f"{value:.0f}" if value >= 10 else f"{value:.1f}",
                ha="center",
                va="bottom",
                fontsize=6,
            )
    ax.set_ylim(0, 1.5 * max(max(values) for _, values, _, _ in series))
    ax.set_xticks(x, tasks, fontsize=8)
    ax.set_ylabel("µs per step (one observation)")
    ax.set_title("time per control step: min over timeit repeats", fontsize=9)
    ax.legend(fontsize=7, ncols=2, loc="upper left")
    return fig


# ---------------------------------------------------------------------------------- what a ticket does not save
STEP_PARTS = ("policy", "atacom", "env_rest")
STEP_PART_LABELS = {
    "policy": "policy call (frozen_policy)",
    "atacom": "ATACOM step (env.controller.step)",
    "env_rest": "rest of env.step (engine, constraints, reward)",
}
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
        raise ValueError(
            f"the agent acts on (obs_dim, action_dim) = {(agent.obs_dim, agent.action_dim)}, "
            f"but {task!r} with csm={csm} has {dims}"
        )
    return env


def evaluation_step_costs(
    agent,
    task: str = "circular_track",
    steps: int = 1000,
    repeats: int = 3,
    backend: str = "pymunk",
    csm: bool = True,
    seed: int = 12345,
) -> dict:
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

    controller.step = timed_step  # an instance attribute: env.step now calls the timed wrapper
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
    us = {
        "policy": per_step["policy"],
        "atacom": per_step["atacom"],
        "env_rest": per_step["env_step"] - per_step["atacom"],
    }
    total = per_step["policy"] + per_step["env_step"]
    return {
        "task": task,
        "hidden": tuple(int(n) for n in agent.actor.hidden),
        "steps": steps,
        "repeats": repeats,
        "us": us,
        "env_step": per_step["env_step"],
        "total": total,
        "loop": float(1e6 * loop.min() / steps),
        "share": {name: value / total for name, value in us.items()},
        "max_speed_up": total / per_step["env_step"],
    }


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
        colours = [
            BRANCH_COLOURS.get(b, "0.5") if part == "policy" else "0.85" if part == "atacom" else "0.6" for b in names
        ]
        ax.bar(x, values, 0.55, bottom=bottom, color=colours, hatch=STEP_PART_HATCHES[part], edgecolor="k", lw=0.5)
        for xi, b, value, base in zip(x, names, values, bottom):
            ax.text(
                xi + 0.3,
                base + value / 2,
                f"{value:.1f} µs ({100 * costs[b]['share'][part]:.0f} %)",
                va="center",
                fontsize=7,
            )
        bottom += values
    ax.set_xticks(x, [f"{BRANCH_LABELS.get(b, b)}\nactor {list(costs[b]['hidden'])}" for b in names], fontsize=8)
    ax.set_xlim(-0.5, len(names) - 0.5 + 0.6)  # room for the labels right of the bars
    ax.set_ylim(0, 1.35 * bottom.max())
    ax.set_ylabel("µs per evaluation step")
    ax.set_title(
        f"one evaluation step of {costs[names[0]]['task']}: fastest of "
        f"{costs[names[0]]['repeats']} repeats of {costs[names[0]]['steps']:,} steps",
        fontsize=9,
    )
    handles = [
        Patch(
            facecolor="white" if part == "policy" else "0.85" if part == "atacom" else "0.6",
            hatch=STEP_PART_HATCHES[part],
            edgecolor="k",
            lw=0.5,
            label=STEP_PART_LABELS[part] + (", in the branch's colour" if part == "policy" else ""),
        )
        for part in reversed(STEP_PARTS)
    ]
    ax.legend(handles=handles, fontsize=7, loc="upper left")
    fig.set_label(
        "evaluation step costs: "
        + "; ".join(f"{b} {list(c['hidden'])} policy {100 * c['share']['policy']:.0f} %" for b, c in costs.items())
    )
    return fig


def _identical(a, b) -> bool:
    """True when two lists of episode records agree bit for bit: every reward, violation and outcome."""
    return len(a) == len(b) and all(
        np.array_equal(x.rewards, y.rewards)
        and np.array_equal(x.c, y.c)
        and np.array_equal(x.c_dq, y.c_dq)
        and x.outcome == y.outcome
        for x, y in zip(a, b)
    )


def vector_evaluation_speed(
    agent,
    task: str = "circular_track",
    episodes: int = 10,
    duration: float | None = None,
    repeats: int = 3,
    backend: str = "pymunk",
    csm: bool = True,
    seed: int = 12345,
) -> dict:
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
    from ..fast import make_vector, supports_vector

    episodes, repeats = _positive_int("episodes", episodes), _positive_int("repeats", repeats)
    if duration is not None and (
        isinstance(duration, bool)
        or not isinstance(duration, (int, float))
        or not math.isfinite(duration)
        or duration <= 0
    ):
        raise ValueError(f"duration must be a positive number of seconds or None, got {duration!r}")
    if task in TASKS and not supports_vector(TASKS[task](), backend):
        raise ValueError(f"{task!r} with backend {backend!r} has no vectorised version (see fast.vector)")
    task_kwargs = {} if duration is None else {"duration": float(duration)}
    env = _eval_env(agent, task, backend, csm, **task_kwargs)
    venv = make_vector(task, episodes, backend=backend, csm=csm, **task_kwargs)
    policy = agent.frozen_policy()
    ways = {
        "one_by_one": lambda: rollout(env, policy, episodes, seed),
        "side_by_side": lambda: rollout_vector(venv, policy, seed),
    }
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
    return {
        "task": task,
        "hidden": tuple(int(n) for n in agent.actor.hidden),
        "episodes": episodes,
        "steps_per_episode": int(env.task.horizon),
        "duration": env.task.horizon * env.task.dt,
        "repeats": repeats,
        "seconds": fastest,
        "speed_up": fastest["one_by_one"] / fastest["side_by_side"],
        "J": {way: m["J"] for way, m in metrics.items()},
        "R": {way: m["R"] for way, m in metrics.items()},
        "identical": _identical(records["one_by_one"], records["side_by_side"]),
    }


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
    left.set_title(
        f"{speed['episodes']} episodes of {speed['steps_per_episode']:,} steps: "
        f"{speed['speed_up']:.1f}x faster side by side",
        fontsize=9,
    )
    i = np.arange(speed["episodes"])
    right.plot(i, speed["R"]["one_by_one"], "o", ms=9, mfc="none", color="0.3", label="one by one")
    right.plot(i, speed["R"]["side_by_side"], "x", ms=7, color=BRANCH_COLOURS["ticket"], label="side by side")
    right.set_xlabel("episode i (starts from reset(seed = seed + i))")
    right.set_ylabel("R (undiscounted return)")
    right.set_title(f"every episode's R; bit for bit identical: {speed['identical']}", fontsize=9)
    right.legend(fontsize=7)
    fig.set_label(
        f"{speed['task']}, actor {list(speed['hidden'])}: {speed['episodes']} episodes one by one "
        f"{values[0]:.3g} s, side by side {values[1]:.3g} s"
    )
    return fig
