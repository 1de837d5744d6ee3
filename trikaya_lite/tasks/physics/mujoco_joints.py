"""A MuJoCo model whose first n degrees of freedom are the task's q, driven through M(q) q_ddot."""

from __future__ import annotations

import os
import sys
from importlib import resources

import numpy as np

from ..base import Physics, State

if sys.platform.startswith("linux") and not os.environ.get("DISPLAY"):
    os.environ.setdefault("MUJOCO_GL", "egl")  # headless offscreen rendering (must precede import)
import mujoco  # noqa: E402

# MuJoCo picks its GL backend once, when it is first imported. If something imported it before
# this module could set MUJOCO_GL=egl, a headless Linux process is left with GLFW, whose context
# creation aborts the whole process (not an exception): then render() returns None instead.
_HEADLESS_GLFW = (
    sys.platform.startswith("linux")
    and not os.environ.get("DISPLAY")
    and getattr(mujoco, "GLContext", object).__module__.endswith("glfw")
)


def load_asset(name: str) -> mujoco.MjModel:
    """Load an MJCF model shipped in ``trikaya_lite/tasks/assets``."""
    path = resources.files("trikaya_lite.tasks") / "assets" / name
    return mujoco.MjModel.from_xml_path(str(path))


class MujocoJoints(Physics):
    """Generalized force tau = M(q) q_ddot (+ bias forces) on the first n DoFs, then ``mj_step``.

    ``inverse_dynamics=True`` adds Coriolis, centrifugal and gravity forces (``qfrc_bias``) so
    the arm tracks the commanded acceleration; the point mass of the Circular Track has none.
    """

    def __init__(
        self, model: mujoco.MjModel, dt: float, n: int, camera: str | None = None, inverse_dynamics: bool = False
    ):
        self.model = model
        self.substeps = max(1, round(dt / model.opt.timestep))
        if abs(self.substeps * model.opt.timestep - dt) > 1e-12:
            raise ValueError(f"control period {dt} is not a multiple of the MuJoCo timestep {model.opt.timestep}")
        self.data = mujoco.MjData(model)
        self.n = n
        self.camera = camera
        self.inverse_dynamics = inverse_dynamics
        self._force = np.zeros(model.nv)
        self._renderer = None
        self._render_failed = False

    def reset(self, state: State) -> None:
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[: self.n] = state.q
        self.data.qvel[: self.n] = state.dq
        mujoco.mj_forward(self.model, self.data)

    def step(self, ddq: np.ndarray) -> State:
        m, d, n = self.model, self.data, self.n
        acc = np.zeros(m.nv)
        acc[:n] = ddq
        for _ in range(self.substeps):
            mujoco.mj_mulM(m, d, self._force, acc)
            if self.inverse_dynamics:
                self._force += d.qfrc_bias
            d.qfrc_applied[:n] = self._force[:n]
            mujoco.mj_step(m, d)
        return State(q=d.qpos[:n].copy(), dq=d.qvel[:n].copy())

    def render(self, width: int, height: int) -> np.ndarray | None:
        """An offscreen MuJoCo frame, or None when no OpenGL backend is available."""
        if self._render_failed or _HEADLESS_GLFW:
            return None
        try:
            if self._renderer is None or (self._renderer.width, self._renderer.height) != (width, height):
                self._renderer = mujoco.Renderer(self.model, height, width)
            self._renderer.update_scene(self.data, camera=self.camera if self.camera else -1)
            return self._renderer.render().copy()
        except Exception:  # no GL context on this machine: callers fall back to matplotlib
            self._render_failed = True
            return None

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
