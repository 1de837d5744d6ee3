"""Test mode: the test suite sets one environment variable, and budgets shrink accordingly."""
from __future__ import annotations

import os
from typing import TypeVar

TEST_MODE_VARIABLE = "TRIKAYA_TEST_MODE"

__all__ = ["TEST_MODE_VARIABLE", "running_as_test", "budget"]

T = TypeVar("T")


def running_as_test() -> bool:
    """True when the test suite (or nbval through it) runs this code: use the small budgets."""
    return os.environ.get(TEST_MODE_VARIABLE, "") not in ("", "0", "false", "False")


def budget(test: T, classroom: T) -> T:
    """``test`` under test mode, else ``classroom``: ``episodes = budget(test=2, classroom=10)``."""
    return test if running_as_test() else classroom
