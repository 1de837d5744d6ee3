"""The set-up check of notebook 00: versions, MuJoCo's rendering backends, every task rendered.

MuJoCo chooses its OpenGL backend once per process, from ``MUJOCO_GL`` at import time, so
:func:`mujoco_backends` tries each backend in a short subprocess of its own.
"""

from __future__ import annotations

import os
import platform
import subprocess
import sys
import tempfile
from dataclasses import dataclass

import numpy as np

__all__ = ["versions", "compile_kernels", "mujoco_backends", "TaskFrame", "task_frames", "plot_task_frames"]

PACKAGES = (
    "trikaya_lite",
    "numpy",
    "torch",
    "casadi",
    "mujoco",
    "pymunk",
    "gymnasium",
    "matplotlib",
    "ipywidgets",
    "tqdm",
    "nbval",
    "pytest",
)
MUJOCO_GL_BACKENDS = ("egl", "osmesa", "glfw")

_PROBE = """
import mujoco
model = mujoco.MjModel.from_xml_string(
    "<mujoco><worldbody><light pos='0 0 1'/><geom type='sphere' size='.1'/></worldbody></mujoco>")
with mujoco.Renderer(model, 32, 32) as renderer:
    renderer.update_scene(mujoco.MjData(model))
    print(renderer.render().mean())
"""


def versions() -> dict[str, str]:
    """Python, the platform and the installed version of every package the course uses.

    Read from the installed distributions' metadata, without importing them: importing MuJoCo here
    would fix its OpenGL backend before the package could choose one.
    """
    from importlib.metadata import PackageNotFoundError, version

    found = {"python": platform.python_version(), "platform": platform.platform(terse=True)}
    for name in PACKAGES:
        try:
            found[name] = version(name.replace("_", "-"))
        except PackageNotFoundError:
            found[name] = "missing"
    return found


def compile_kernels() -> dict[str, float]:
    """Compile, or load from numba's cache, the course's numba kernels now: seconds per kernel.

    ATACOM's step (:mod:`trikaya_lite.fast.atacom_kernel`, compiled on the first ``env.step`` of a task with
    CSM, and for K copies on the first step of a vector env), with the step's constraint violations
    (:mod:`trikaya_lite.fast.violations`, every env of ``trikaya_lite.make``), and the compiled DDPG update with its Adam and
    Polyak passes (:mod:`trikaya_lite.fast.compiled_update`). numba keeps the machine code beside the
    package (or in its user cache), so the first run on a machine compiles for tens of seconds and every
    later process loads it in about a second. Stepping a real env and vector env compiles exactly the
    argument types the tasks pass.
    """
    import time

    from ..fast import make, make_vector
    from ..fast.compiled_update import compile_elementwise, compile_kernel

    seconds = {}
    start = time.perf_counter()
    env = make("circular_track", seed=0)
    env.step(np.zeros(env.action_space.shape))
    seconds["ATACOM step and violations (first env.step)"] = time.perf_counter() - start
    start = time.perf_counter()
    copies = make_vector("circular_track", 2)
    copies.reset(seed=0)
    copies.step(np.zeros(copies.action_space.shape))
    seconds["the same for K copies (first vector env step)"] = time.perf_counter() - start
    start = time.perf_counter()
    compile_kernel()
    compile_elementwise()
    seconds["DDPG update, Adam and Polyak (update_backend='compiled')"] = time.perf_counter() - start
    return seconds


def mujoco_backends(backends=MUJOCO_GL_BACKENDS, timeout: float = 30.0) -> dict[str, str]:
    """Try offscreen rendering with each ``MUJOCO_GL`` backend; 'works' or the reason it does not."""
    results = {}
    for backend in backends:
        env = {**os.environ, "MUJOCO_GL": backend}
        env.pop("PYOPENGL_PLATFORM", None)
        if backend in ("egl", "osmesa"):
            env["PYOPENGL_PLATFORM"] = backend
        try:
            with tempfile.TemporaryDirectory() as scratch:  # MuJoCo may write MUJOCO_LOG.TXT into its cwd
                done = subprocess.run(
                    [sys.executable, "-c", _PROBE],
                    env=env,
                    capture_output=True,
                    text=True,
                    timeout=timeout,
                    cwd=scratch,
                )
        except subprocess.TimeoutExpired:
            results[backend] = f"timed out after {timeout:g} s"
            continue
        if done.returncode == 0:
            results[backend] = "works"
        else:
            lines = [line for line in done.stderr.strip().splitlines() if line.strip()]
            results[backend] = lines[-1][:160] if lines else f"exit code {done.returncode}"
    return results


@dataclass
class TaskFrame:
    """One task in one backend: the frame, which renderer drew it, or why it could not be drawn."""

    task: str
    backend: str
    frame: np.ndarray | None
    renderer: str


def task_frames(tasks=None, backends=None, size: tuple[int, int] = (320, 320), seed: int = 0) -> list[TaskFrame]:
    """Reset every registered task in every backend and render its first frame.

    The MuJoCo backend renders with MuJoCo's offscreen renderer when OpenGL works and falls back
    to the task's matplotlib drawing otherwise (as ``env.render()`` does); the pymunk backend is
    always drawn with matplotlib. A task that cannot be built in a backend is reported, not raised.
    """
    from .. import make
    from ..tasks import BACKENDS, TASKS

    frames = []
    for name in sorted(TASKS) if tasks is None else tasks:
        for backend in BACKENDS if backends is None else backends:
            env = None
            try:
                env = make(name, backend=backend, seed=seed, render_mode="rgb_array")
                env.unwrapped.render_size = size
                base = env.unwrapped
                frame = base.physics.render(*size)
                renderer = "MuJoCo offscreen" if frame is not None else "matplotlib"
                if frame is None:
                    frame = base.render_matplotlib()
                frames.append(TaskFrame(name, backend, frame, renderer))
            except Exception as error:
                frames.append(TaskFrame(name, backend, None, f"{type(error).__name__}: {error}"[:120]))
            finally:
                if env is not None:
                    env.close()
    return frames


def plot_task_frames(frames: list[TaskFrame]):
    """A grid with one row per task and one column per backend."""
    from matplotlib.figure import Figure

    tasks = list(dict.fromkeys(f.task for f in frames))
    backends = list(dict.fromkeys(f.backend for f in frames))
    fig = Figure(figsize=(3.2 * len(backends), 3.4 * len(tasks)), layout="constrained")
    axes = np.atleast_2d(fig.subplots(len(tasks), len(backends), squeeze=False))
    for f in frames:
        ax = axes[tasks.index(f.task), backends.index(f.backend)]
        ax.set_axis_off()
        if f.frame is not None:
            ax.imshow(f.frame)
            ax.set_title(f"{f.task}\n{f.backend} ({f.renderer})", fontsize=9)
        else:
            ax.text(0.5, 0.5, f.renderer, ha="center", va="center", wrap=True, fontsize=8)
            ax.set_title(f"{f.task}\n{f.backend}: not available", fontsize=9)
    return fig
