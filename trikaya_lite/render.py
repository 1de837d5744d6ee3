"""Matplotlib drawings of the tasks (always available, no display needed) and RGB frames of them."""

from __future__ import annotations

import numpy as np

__all__ = ["draw_frame", "figure_to_rgb"]


def figure_to_rgb(fig) -> np.ndarray:
    """The figure's pixels as an (H, W, 3) uint8 array (Agg canvas, no screen)."""
    fig.canvas.draw()
    return np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()


def draw_frame(task, state, size: tuple[int, int] = (480, 480), fig=None):
    """Draw ``task`` at ``state`` into a reusable off-screen figure; return (figure, RGB frame)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    width, height = size
    if fig is None:
        fig = Figure(figsize=(width / 100, height / 100), dpi=100)
        FigureCanvasAgg(fig)
        fig.add_axes((0.02, 0.02, 0.96, 0.96))
    ax = fig.axes[0]
    ax.clear()
    task.draw(ax, state)
    ax.set_aspect("equal")
    ax.set_axis_off()
    return fig, figure_to_rgb(fig)
