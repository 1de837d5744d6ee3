"""What the graded copy of a notebook runs inside the kernel: the numpy snapshot and the fresh graders.

Kept free of heavy imports (no nbformat): the first cell of every graded copy imports it.
:mod:`trikaya_lite.course.grade` explains what it guards against.
"""

from __future__ import annotations

import sys
from pathlib import Path

__all__ = ["fresh_checks", "snapshot_numpy"]

_NUMPY_SNAPSHOT: dict[str, tuple[object, dict]] = {}


def snapshot_numpy() -> None:
    """Remember every name of ``numpy``, ``numpy.linalg`` and ``math`` (the graded copy calls this before any student code)."""
    import math

    import numpy
    import numpy.linalg

    for module in (numpy, numpy.linalg, math):
        _NUMPY_SNAPSHOT[module.__name__] = (module, {k: v for k, v in vars(module).items() if not k.startswith("__")})


def _restore_numpy() -> list[str]:
    """Put back every remembered name that notebook code rebound or deleted; the names put back."""
    restored, missing = [], object()
    for name, (module, saved) in _NUMPY_SNAPSHOT.items():
        current = vars(module)
        for key, value in saved.items():
            if current.get(key, missing) is not value:
                setattr(module, key, value)
                restored.append(f"{name}.{key}")
    return restored


def fresh_checks():
    """A new copy of the package :mod:`trikaya_lite.course.checks`, executed from the installed package's files.

    First every name of numpy that notebook code rebound since :func:`snapshot_numpy` is put
    back. Then every module of the copy (framework and graders) is executed anew, under the name
    ``trikaya_lite.course._checks_for_grading``, after the previous copy's modules have been dropped
    from ``sys.modules``: nothing notebook code did to ``checks``, to its submodules or to an earlier
    copy survives, and the copy's comparisons bind numpy's own functions.
    """
    import importlib.util

    _restore_numpy()
    name = "trikaya_lite.course._checks_for_grading"
    for stale in [key for key in sys.modules if key == name or key.startswith(name + ".")]:
        del sys.modules[stale]
    package = Path(__file__).with_name("checks")
    spec = importlib.util.spec_from_file_location(
        name, package / "__init__.py", submodule_search_locations=[str(package)]
    )
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # the relative imports of its submodules resolve to this copy
    try:
        spec.loader.exec_module(module)
    except BaseException:
        del sys.modules[name]
        raise
    return module
