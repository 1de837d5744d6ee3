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


def pytest_collection_modifyitems(config, items):
    """Every notebook cell that nbval collects, and the browser test, is ``slow``, so ``-m "not slow"`` is a quick loop.

    A notebook runs top to bottom in one kernel, so its cells are marked together; unit tests carry the marker
    themselves (``@pytest.mark.slow`` or a module's ``pytestmark``).
    """
    import pytest

    for item in items:
        if item.path.suffix == ".ipynb" or item.get_closest_marker("browser"):
            item.add_marker(pytest.mark.slow)
