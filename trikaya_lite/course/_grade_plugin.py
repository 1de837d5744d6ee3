"""A pytest plugin for ``grade``: records every nbval cell's outcome into a JSON file, and enforces the deadline.

Loaded with ``-p trikaya_lite.course._grade_plugin``; the file is named by the environment
variable ``TRIKAYA_GRADE_REPORT`` and the deadline (``time.time()`` seconds) by
``TRIKAYA_GRADE_DEADLINE``. Not meant to be used on its own.

The file is rewritten before and after every cell ({"cells": [...], "running": cell, "stopped":
[cell, why], "kernel_pid": pid}), so a grader that has to kill pytest still knows which cell was
running. Each cell gets the time left until the deadline as nbval's cell timeout, and a kernel
that dies is noticed within a second (nbval alone would wait out the cell timeout): that cell is
"kernel died", a cell past the deadline "timed out", and no further cell runs.
"""
from __future__ import annotations

import json
import os
import re
import time

import pytest
from nbval.kernel import RunningKernel

_ANSI = re.compile(r"\x1b\[[0-9;]*[A-Za-z]")
_POLL = 0.5   # seconds between two looks at whether the kernel still lives
_state: dict = {"cells": [], "running": None, "stopped": None, "kernel_pid": None}


class KernelDied(RuntimeError):
    """The kernel process exited while nbval waited for it."""


def _get_message(self, stream, timeout=None, _original=RunningKernel.get_message):
    """nbval's wait for a kernel message, in short slices that check the kernel is still alive."""
    from queue import Empty
    end = None if timeout is None else time.monotonic() + timeout
    while True:
        left = _POLL if end is None else min(_POLL, end - time.monotonic())
        try:
            return _original(self, stream, timeout=max(left, 0.0))
        except Empty:
            if not self.is_alive():
                raise KernelDied("the kernel died while running this cell (os._exit, a crash or out of "
                                 "memory)") from None
            if end is not None and time.monotonic() >= end:
                raise


RunningKernel.get_message = _get_message


def _write() -> None:
    path = os.environ.get("TRIKAYA_GRADE_REPORT")
    if path:
        with open(path + ".tmp", "w", encoding="utf-8") as handle:
            json.dump(_state, handle)
        os.replace(path + ".tmp", path)


def _deadline() -> float | None:
    value = os.environ.get("TRIKAYA_GRADE_DEADLINE")
    return float(value) if value else None


def _error_text(excinfo) -> str:
    """The exception line(s) the notebook cell raised, without the ANSI colours of the traceback."""
    error = excinfo.value
    inner = getattr(error, "inner_traceback", None)
    if not inner:
        return str(error)
    text = _ANSI.sub("", inner).rstrip()
    match = list(re.finditer(r"^(\w+(?:\.\w+)*(?:Error|Exception|Interrupt)\b.*)$", text, re.MULTILINE))
    return text[match[-1].start():] if match else text.splitlines()[-1]


@pytest.hookimpl(trylast=True)  # after pytest's own setup, which starts the kernel for the first cell
def pytest_runtest_setup(item):
    if not hasattr(item, "cell_num"):
        return
    if _state["stopped"]:
        pytest.skip("grading stopped at an earlier cell")
    deadline = _deadline()
    if deadline is not None:  # the cell may use what is left of the notebook's time
        item.config.option.nbval_cell_timeout = max(deadline - time.time(), 1.0)
    kernel = getattr(getattr(item.parent, "kernel", None), "km", None)
    provisioner = getattr(kernel, "provisioner", None)
    _state["kernel_pid"] = getattr(provisioner, "pid", None)
    _state["running"] = item.cell_num
    _write()


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    report = outcome.get_result()
    if not hasattr(item, "cell_num") or report.when != "call":
        return
    result = report.outcome
    if call.excinfo is not None and call.excinfo.errisinstance(KernelDied):
        result = "kernel died"
    elif report.failed and _deadline() is not None and time.time() >= _deadline() - 0.5:
        result = "timed out"
    if result in ("kernel died", "timed out"):
        _state["stopped"] = [item.cell_num, result]
    _state["cells"].append({"notebook": str(item.path), "cell_num": item.cell_num, "outcome": result,
                            "error": _error_text(call.excinfo) if call.excinfo is not None else ""})
    _state["running"] = None
    _write()


def pytest_sessionfinish(session, exitstatus):
    _write()
