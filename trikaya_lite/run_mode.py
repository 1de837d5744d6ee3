"""Test mode: the test suite (and nbval through it) sets one environment variable, and budgets shrink.

It lives at the package root because every layer reads it: the experiment layer picks the "test"
preset and hides progress bars under it, the course layer shrinks its notebooks' budgets
(``course.budget``).
"""

from __future__ import annotations

import os

TEST_MODE_VARIABLE = "TRIKAYA_TEST_MODE"

__all__ = ["TEST_MODE_VARIABLE", "running_as_test"]


def running_as_test() -> bool:
    """True when the test suite (or nbval through it) runs this code: use the small budgets."""
    return os.environ.get(TEST_MODE_VARIABLE, "") not in ("", "0", "false", "False")
