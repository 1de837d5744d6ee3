"""Root conftest: everything pytest runs (tests and notebooks through nbval) is in test mode.

The variable is set at import, before nbval starts any kernel, so kernels inherit it.
"""
import os

os.environ.setdefault("TRIKAYA_TEST_MODE", "1")
os.environ.setdefault("MPLBACKEND", "Agg")
