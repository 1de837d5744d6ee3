"""Episodes played by shipped agents (notebooks 06-08): side-by-side animations, two engines, constraint values.

A study module by theme (see :mod:`.returns` for the split):

* Fig. 5.3 and Table 5.13's videos: one evaluation episode per branch from the same start state, side by
  side (:func:`record_branches`, :func:`branch_animation`, MuJoCo frames when a renderer works:
  :func:`mujoco_frames`);
* notebook 07: one agent in pymunk and in MuJoCo (:func:`backend_comparison`, :func:`plot_backend_comparison`);
* notebook 08: the constraint values along an episode (:func:`constraint_trace`, :func:`plot_constraint_traces`;
  why a trained agent leaves the manifold is :mod:`.violations`).
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..pretrained import make_for
from .testing import budget
from .returns import LABELS, _figure

__all__ = [
    "Episode",
    "backend_comparison",
    "branch_animation",
    "constraint_trace",
    "mujoco_frames",
    "plot_backend_comparison",
    "plot_constraint_traces",
    "record_branches",
]


# ---------------------------------------------------------------------------------- episodes and animations
@dataclass
class Episode:
    """One recorded evaluation episode: its states (reset to end), its return R and whether it ended."""

    branch: str
    states: list
    ret: float
    steps: int
    finished: bool  # False when max_steps cut it short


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

        return False, (
            f"MuJoCo's offscreen renderer gave no frame with MUJOCO_GL={os.environ.get('MUJOCO_GL', 'unset')}"
            f" (no working OpenGL backend in this process; notebook 00 tries each one)"
        )
    return True, ""


def record_branches(
    task: str, agents: dict, seed: int = 0, backend: str = "pymunk", max_steps: int | None = None, csm: bool = True
) -> dict[str, Episode]:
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


def branch_animation(
    task: str,
    agents: dict,
    seed: int = 0,
    backend: str = "pymunk",
    max_frames: int | None = None,
    max_steps: int | None = None,
    size: tuple[int, int] = (320, 260),
):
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
    return {
        "start": start,
        "q": np.array(q),
        "effector": np.array(effector),
        "puck": None if puck[0] is None else np.array(puck),
        "rewards": rewards,
        "R": float(rewards.sum()),
        "J": float(np.sum(gamma ** np.arange(rewards.size) * rewards)),
        "steps": int(rewards.size),
        "terminated": bool(terminated),
        "outcome": outcome,
    }


def backend_comparison(
    task: str,
    agent,
    seed: int = 0,
    backends: tuple[str, str] = ("pymunk", "mujoco"),
    max_steps: int | None = None,
    csm: bool = True,
) -> dict:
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
    difference = {
        "t": np.arange(common) * task_object.dt,
        "q": np.linalg.norm(a["q"][:common] - b["q"][:common], axis=1),
        "effector": np.linalg.norm(a["effector"][:common] - b["effector"][:common], axis=1),
    }
    if a["puck"] is not None and b["puck"] is not None:
        difference["puck"] = np.linalg.norm(a["puck"][:common] - b["puck"][:common], axis=1)
    start_gap = float(np.abs(a["start"].q - b["start"].q).max())
    return {
        "task": task,
        "task_object": task_object,
        "backends": tuple(backends),
        "seed": seed,
        "runs": runs,
        "difference": difference,
        "start_gap": start_gap,
    }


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
            handles += scene.plot(
                *run["puck"].T,
                lw=1.5,
                alpha=0.9,
                label=f"puck, {backend}",
                zorder=8,
                color="black" if backend == first else "dimgray",
                ls=styles[backend]["ls"],
            )
        scene.plot(*run["effector"][-1], "x", ms=8, mew=2, color=styles[backend]["color"], zorder=9)
    scene.set_aspect("equal")
    scene.set_axis_off()
    scene.legend(handles=handles, fontsize=7, loc="upper center", bbox_to_anchor=(0.5, 0.0), ncol=2)
    scene.set_title(f"{result['task']}, start state seed {result['seed']} (x: where each engine ended)", fontsize=9)
    for key, colour in (("q", "tab:red"), ("effector", "tab:purple"), ("puck", "black")):
        if key in result["difference"]:
            gaps.plot(
                result["difference"]["t"],
                np.maximum(result["difference"][key], 1e-12),
                color=colour,
                label={"q": "|q_pymunk - q_mujoco| (joint space)", "effector": "end effector (m)", "puck": "puck (m)"}[
                    key
                ]
                .replace("pymunk", first)
                .replace("mujoco", second),
            )
    gaps.set_yscale("log")
    gaps.set_xlabel("time (s)")
    gaps.set_ylabel("distance between the engines' states (0 drawn at 1e-12)")
    gaps.legend(fontsize=8)
    gaps.set_title("per-step difference, over the steps both episodes lasted", fontsize=9)
    return fig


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
    return {
        "t": np.arange(len(c)) * base.task.dt,
        "f": np.array(f, dtype=float).reshape(len(c), -1),
        "g": np.array(g, dtype=float).reshape(len(c), -1),
        "c": np.array(c),
        "c_dq": np.array(c_dq),
        "rewards": np.array(rewards),
        "f_names": list(constraints.f_names),
        "g_names": list(constraints.g_names),
        "csm": base.csm,
    }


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
