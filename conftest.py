"""Root conftest: everything pytest runs (tests and notebooks through nbval) is in test mode.

The variables are set at import, before any test imports MuJoCo and before nbval starts a
kernel (kernels inherit them). On a headless Linux machine MuJoCo must render through EGL: with
its default (GLFW) and no display, the first offscreen render aborts the whole process.
"""
import os
import sys

os.environ.setdefault("TRIKAYA_TEST_MODE", "1")
os.environ.setdefault("MPLBACKEND", "Agg")
if sys.platform.startswith("linux") and not os.environ.get("DISPLAY"):
    os.environ.setdefault("MUJOCO_GL", "egl")
