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

__all__ = ["record_episode", "Animation", "animate_states", "animate_frames", "episode_animation"]


def record_episode(env, policy: Callable[[np.ndarray], np.ndarray], seed: int | None = None,
                   max_steps: int | None = None, rgb: bool = False) -> tuple[list, float]:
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


def animate_states(task, states: Sequence, fps: float = 25.0, size: tuple[int, int] = (520, 300),
                   every: int = 1) -> Animation:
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


def episode_animation(env, policy: Callable[[np.ndarray], np.ndarray], seed: int | None = 0,
                      engine: bool = False, every: int = 2, size: tuple[int, int] = (520, 300),
                      max_steps: int | None = None) -> Animation:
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
