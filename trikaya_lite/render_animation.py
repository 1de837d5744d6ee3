"""Episodes as animations for notebooks: an HTML player (no ffmpeg needed) or a GIF file.

    from trikaya_lite.render_animation import episode_animation
    anim = episode_animation(env, policy, seed=0)     # shows itself in a notebook cell
    anim.save_gif("hit.gif")

Frames come either from the task's matplotlib drawing (``Task.draw``, always available) or from
the engine's own renderer (``env.render()`` with ``render_mode="rgb_array"``, e.g. MuJoCo
offscreen). The HTML is matplotlib's JavaScript player (``FuncAnimation.to_jshtml``): PNG frames
embedded in the page, so it needs neither ffmpeg nor a display.
"""

from __future__ import annotations

import copy
from typing import Callable, Sequence

import numpy as np

__all__ = [
    "record_episode",
    "Animation",
    "animate_states",
    "animate_frames",
    "animate_side_by_side",
    "episode_animation",
]


def record_episode(
    env,
    policy: Callable[[np.ndarray], np.ndarray],
    seed: int | None = None,
    max_steps: int | None = None,
    rgb: bool = False,
) -> tuple[list, float]:
    """Run one episode; return (the states or RGB frames from reset to the end, undiscounted return).

    With ``rgb=True`` the frames are ``env.render()`` (the env must have ``render_mode="rgb_array"``).
    """
    if rgb and getattr(env, "render_mode", None) != "rgb_array":
        raise ValueError("rgb=True needs an env made with render_mode='rgb_array'")
    base = env.unwrapped
    obs, _ = env.reset(seed=seed)
    items = [env.render() if rgb else copy.deepcopy(base.state)]
    total, steps = 0.0, 0
    while True:
        obs, reward, terminated, truncated, _ = env.step(policy(obs))
        total += float(reward)
        steps += 1
        items.append(env.render() if rgb else copy.deepcopy(base.state))
        if terminated or truncated or (max_steps is not None and steps >= max_steps):
            return items, total


class Animation:
    """A finished matplotlib animation that renders itself as HTML in a notebook."""

    def __init__(self, animation, figure, fps: float):
        self.animation = animation
        self.figure = figure
        self.fps = float(fps)
        self._html: str | None = None

    def to_html(self) -> str:
        """The JavaScript player as an HTML string (frames embedded as PNG)."""
        if self._html is None:
            self._html = self.animation.to_jshtml()
        return self._html

    def _repr_html_(self) -> str:
        return self.to_html()

    def save_gif(self, path, fps: float | None = None) -> None:
        """Write the animation as a GIF (Pillow, shipped with matplotlib)."""
        from matplotlib.animation import PillowWriter

        self.animation.save(str(path), writer=PillowWriter(fps=fps or self.fps))


def _figure(size: tuple[int, int]):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    width, height = size
    fig = Figure(figsize=(width / 100, height / 100), dpi=100)
    FigureCanvasAgg(fig)
    return fig, fig.add_axes((0.01, 0.01, 0.98, 0.98))


def _check_items(name: str, items: Sequence) -> None:
    if len(items) == 0:
        raise ValueError(f"{name} is empty: nothing to animate")


def animate_states(
    task, states: Sequence, fps: float = 25.0, size: tuple[int, int] = (520, 300), every: int = 1
) -> Animation:
    """Animate a sequence of :class:`~trikaya_lite.tasks.base.State` with ``task.draw``."""
    from matplotlib.animation import FuncAnimation

    _check_items("states", states)
    if every < 1:
        raise ValueError(f"every must be a positive integer, got {every!r}")
    states = list(states)[::every]
    fig, ax = _figure(size)

    def draw(i):
        ax.clear()
        task.draw(ax, states[i])
        ax.set_aspect("equal")
        ax.set_axis_off()
        return []

    return Animation(FuncAnimation(fig, draw, frames=len(states), interval=1000.0 / fps, blit=False), fig, fps)


def animate_frames(frames: Sequence[np.ndarray], fps: float = 25.0, every: int = 1) -> Animation:
    """Animate RGB frames (e.g. MuJoCo offscreen renders) as they are."""
    from matplotlib.animation import FuncAnimation

    _check_items("frames", frames)
    frames = list(frames)[::every]
    height, width = frames[0].shape[:2]
    fig, ax = _figure((width, height))
    ax.set_axis_off()
    image = ax.imshow(frames[0])

    def draw(i):
        image.set_data(frames[i])
        return [image]

    return Animation(FuncAnimation(fig, draw, frames=len(frames), interval=1000.0 / fps, blit=False), fig, fps)


def animate_side_by_side(
    task,
    episodes: dict,
    dt: float,
    traces: dict | None = None,
    trace_label: str = "",
    max_frames: int = 60,
    size: tuple[int, int] = (260, 240),
    colours: dict | None = None,
    marks: dict | None = None,
) -> Animation:
    """Several episodes of ``task`` side by side (``task.draw``), with a time series of each beside them.

    ``episodes`` maps a title to its states (one per control step, ``dt`` apart); ``traces`` maps the
    same titles to one value per state (e.g. ATACOM's slack mu), drawn in a last panel whose cursor
    follows the clock; ``marks`` maps titles to steps to mark on the trace (e.g. where the point
    turned round). At most ``max_frames`` evenly spaced steps are drawn; the player plays at real time.
    """
    from matplotlib.animation import FuncAnimation
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    if not episodes:
        raise ValueError("episodes is empty: nothing to animate")
    for title, states in episodes.items():
        _check_items(f"the states of {title!r}", states)
    titles = list(episodes)
    length = max(len(states) for states in episodes.values())
    frames = np.unique(np.linspace(0, length - 1, max(1, min(max_frames, length))).round().astype(int))
    panels = len(titles) + (1 if traces else 0)
    width, height = size
    fig = Figure(figsize=(panels * width / 100, (height + 40) / 100), dpi=100)
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, panels, squeeze=False)[0]
    fig.subplots_adjust(left=0.02, right=0.98, bottom=0.14, top=0.86, wspace=0.12)  # fixed: no layout per frame
    colours = colours or {}
    cursor = None
    if traces:
        trace_ax = axes[-1]
        t = np.arange(length) * dt
        for title in titles:
            values = np.asarray(traces[title], float)
            trace_ax.plot(t[: len(values)], values, color=colours.get(title), lw=1.5, label=title)
            for k in (marks or {}).get(title, []):
                trace_ax.axvline(k * dt, color=colours.get(title), ls="--", lw=0.8)
        trace_ax.axhline(0, color="k", lw=0.5)
        trace_ax.set_xlabel("time (s)", fontsize=8)
        trace_ax.set_title(trace_label, fontsize=8)
        trace_ax.tick_params(labelsize=7)
        trace_ax.legend(fontsize=7, loc="best")
        cursor = trace_ax.axvline(0.0, color="0.3", lw=1)

    drawn: dict = {}  # the artists task.draw added to each panel last frame (cheaper than ax.clear())
    for ax in axes[: len(titles)]:
        ax.set_aspect("equal")
        ax.set_xticks([])
        ax.set_yticks([])

    def draw(i):
        k = frames[i]
        for ax, title in zip(axes, titles):
            states = episodes[title]
            for artist in drawn.get(title, []):
                artist.remove()
            before = set(ax.get_children())
            task.draw(ax, states[min(k, len(states) - 1)])
            drawn[title] = [artist for artist in ax.get_children() if artist not in before]
            ax.set_title(f"{title}\nt = {k * dt:.2f} s (step {k})", fontsize=8, color=colours.get(title, "k"))
        if cursor is not None:
            cursor.set_xdata([k * dt, k * dt])
        return []

    stride = frames[1] - frames[0] if len(frames) > 1 else 1
    return Animation(
        FuncAnimation(fig, draw, frames=len(frames), interval=1000.0 * dt * stride, blit=False),
        fig,
        1.0 / (dt * stride),
    )


def episode_animation(
    env,
    policy: Callable[[np.ndarray], np.ndarray],
    seed: int | None = 0,
    engine: bool = False,
    every: int = 2,
    size: tuple[int, int] = (520, 300),
    max_steps: int | None = None,
) -> Animation:
    """One episode of ``policy`` as an animation, played at real time.

    ``engine=True`` uses the engine's frames (``env.render()``; the env needs
    ``render_mode="rgb_array"``), otherwise the task's matplotlib drawing. ``every`` keeps every
    n-th control step (2 at 50 Hz gives 25 frames per second of episode).
    """
    items, _ = record_episode(env, policy, seed=seed, max_steps=max_steps, rgb=engine)
    fps = 1.0 / (env.unwrapped.task.dt * every)
    if engine:
        return animate_frames(items, fps=fps, every=every)
    return animate_states(env.unwrapped.task, items, fps=fps, size=size, every=every)
