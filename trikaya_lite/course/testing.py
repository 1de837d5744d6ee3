"""Budgets of the course's notebooks: small under test mode (``trikaya_lite.run_mode``), full in class."""

from __future__ import annotations

from typing import TypeVar

from ..run_mode import TEST_MODE_VARIABLE, running_as_test

__all__ = ["TEST_MODE_VARIABLE", "running_as_test", "budget"]

T = TypeVar("T")


def budget(test: T, classroom: T) -> T:
    """``test`` under test mode, else ``classroom``: ``episodes = budget(test=2, classroom=10)``."""
    return test if running_as_test() else classroom
