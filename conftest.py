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


import pytest  # noqa: E402


def _is_lecture_cell(item) -> bool:
    path = getattr(item, "path", None)
    return (
        type(item).__name__ == "IPyNbCell"
        and path is not None
        and path.parent.name == "notebooks"
        and path.name[:2].isdigit()
    )


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_call(item):
    """A lecture cell run by nbval fails when its outputs show a warning, a stderr stream, ``nan`` or a machine
    path (``trikaya_lite.course.outputs``): what a student would see in a headless or a classroom run."""
    outcome = yield
    if outcome.excinfo is not None or not _is_lecture_cell(item):
        return
    from trikaya_lite.course.outputs import output_problems

    problems = output_problems(getattr(item, "test_outputs", None) or [])
    if problems:
        outcome.force_exception(
            AssertionError(
                f"{item.path.name}, cell {item.name}: outputs a student should not see:\n  " + "\n  ".join(problems)
            )
        )


def pytest_collection_modifyitems(config, items):
    """Every notebook cell that nbval collects, and the browser test, is ``slow``, so ``-m "not slow"`` is a quick loop.

    A notebook runs top to bottom in one kernel, so its cells are marked together; unit tests carry the marker
    themselves (``@pytest.mark.slow`` or a module's ``pytestmark``).
    """
    for item in items:
        if item.path.suffix == ".ipynb" or item.get_closest_marker("browser"):
            item.add_marker(pytest.mark.slow)
