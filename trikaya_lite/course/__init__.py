"""The course layer: test mode, graders, widgets and the exercise builder."""
from .testing import TEST_MODE_VARIABLE, running_as_test

__all__ = ["TEST_MODE_VARIABLE", "running_as_test"]
