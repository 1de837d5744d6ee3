"""A pytest plugin for practice notebooks: ``grade``'s recorder, and readable failures under plain pytest.

**Under ``grade``** (loaded with ``-p trikaya_lite.course._grade_plugin``): at import it reads the
grading plan from the pipe named by ``TRIKAYA_GRADE_PLAN_FD`` (a key and the source of every
graded cell) and closes it, so the kernel, started later, never holds it. Before a graded cell
runs, the plugin puts the planned source into the cell with a fresh nonce (in memory only) and
drops the cell's nbval options; after it, the cell counts as passed only when nbval passed it and
its output holds the confirmation line with that nonce, which the cell prints after the checker
returned. The record, ``{"cells": [...], "running": cell, "stopped": [cell, why], "kernel_pid":
pid}``, is rewritten before and after every cell into the file named by ``TRIKAYA_GRADE_REPORT``
(read and removed from the environment at import), signed with the key (HMAC-SHA256), so a grader
that has to kill pytest still knows which cell was running and a record the notebook forged is
refused. Each cell gets the time left until ``TRIKAYA_GRADE_DEADLINE`` as nbval's cell timeout,
and a kernel that dies is noticed within a second (nbval alone would wait out the cell timeout):
that cell is "kernel died", a cell past the deadline "timed out", and no further cell runs.

**Under plain pytest** (``pytest --nbval-lax exercises/NN_name.ipynb``; ``exercises/conftest.py``
loads the plugin): a failed graded cell is reported as its exercise, with the one-line ``why:`` of
``grade`` and the checker's message instead of nbval's traceback of the checker's source, and the
session ends with the table ``grade`` prints. That run executes the cells as they are: it is
feedback, not a grade.
"""

from __future__ import annotations

import hashlib
import hmac
import json
import os
import re
import secrets
import time
from collections import defaultdict

import pytest
from nbval.kernel import RunningKernel

_ANSI = re.compile(r"\x1b\[[0-9;]*[A-Za-z]")
_POLL = 0.5  # seconds between two looks at whether the kernel still lives
_state: dict = {"cells": [], "running": None, "stopped": None, "kernel_pid": None}
_nonces: dict[int, str] = {}


def _read_plan() -> dict | None:
    descriptor = os.environ.pop("TRIKAYA_GRADE_PLAN_FD", None)
    if not descriptor:
        return None
    with os.fdopen(int(descriptor), "r", encoding="utf-8") as pipe:
        return json.loads(pipe.read())


_PLAN = _read_plan()
_REPORT = os.environ.pop("TRIKAYA_GRADE_REPORT", None)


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
                raise KernelDied(
                    "the kernel died while running this cell (os._exit, a crash or out of memory)"
                ) from None
            if end is not None and time.monotonic() >= end:
                raise


RunningKernel.get_message = _get_message


def _write() -> None:
    if not (_REPORT and _PLAN):
        return
    payload = json.dumps(_state, sort_keys=True)
    mac = hmac.new(_PLAN["key"].encode(), payload.encode(), hashlib.sha256).hexdigest()
    with open(_REPORT + ".tmp", "w", encoding="utf-8") as handle:
        json.dump({"payload": payload, "mac": mac}, handle)
    os.replace(_REPORT + ".tmp", _REPORT)


def _deadline() -> float | None:
    value = os.environ.get("TRIKAYA_GRADE_DEADLINE") if _PLAN else None
    return float(value) if value else None


def _error_text(excinfo) -> str:
    """The exception line(s) the notebook cell raised, without the ANSI colours of the traceback."""
    error = excinfo.value
    inner = getattr(error, "inner_traceback", None)
    if not inner:
        return str(error)
    text = _ANSI.sub("", inner).rstrip()
    match = list(re.finditer(r"^(\w+(?:\.\w+)*(?:Error|Exception|Interrupt)\b.*)$", text, re.MULTILINE))
    return text[match[-1].start() :] if match else text.splitlines()[-1]


def _planned(item) -> dict | None:
    return _PLAN["cells"].get(str(item.cell_num)) if _PLAN and hasattr(item, "cell_num") else None


def _confirmed(item, checker: str) -> bool:
    """Whether the cell printed the confirmation line with its nonce (the checker returned)."""
    from .grade import CONFIRMATION

    line = CONFIRMATION.format(nonce=_nonces.get(item.cell_num, ""), checker=checker)
    return any(
        out.get("output_type") == "stream" and line in out.get("text", "")
        for out in (getattr(item, "test_outputs", None) or [])
    )


@pytest.hookimpl(trylast=True)  # after pytest's own setup, which starts the kernel for the first cell
def pytest_runtest_setup(item):
    if not hasattr(item, "cell_num") or not _PLAN:
        return
    if _state["stopped"]:
        pytest.skip("grading stopped at an earlier cell")
    planned = _planned(item)
    if planned is not None:
        from .grade import NONCE_PLACEHOLDER

        _nonces[item.cell_num] = secrets.token_hex(16)
        item.cell.source = planned["source"].replace(NONCE_PLACEHOLDER, _nonces[item.cell_num])
        item.options = defaultdict(bool, check=False)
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
    error = _error_text(call.excinfo) if call.excinfo is not None else ""
    if not _PLAN:
        _shape_report(item, report, error)
        return
    result = report.outcome
    if call.excinfo is not None and call.excinfo.errisinstance(KernelDied):
        result = "kernel died"
    elif report.failed and _deadline() is not None and time.time() >= _deadline() - 0.5:
        result = "timed out"
    planned = _planned(item)
    if planned is not None and result == "passed" and not _confirmed(item, planned["checker"]):
        result, error = (
            "failed",
            (
                f"{planned['checker']} did not confirm that it returned (the cell's "
                f"confirmation line is missing), so the exercise does not count"
            ),
        )
    if result in ("kernel died", "timed out"):
        _state["stopped"] = [item.cell_num, result]
    _state["cells"].append({"notebook": str(item.path), "cell_num": item.cell_num, "outcome": result, "error": error})
    _state["running"] = None
    _write()


def pytest_sessionfinish(session, exitstatus):
    _write()


# ---------------------------------------------------------------------- plain pytest: readable exercises
_EXERCISE = "trikaya_exercise"


class ExerciseFailure:
    """The report of a failed graded cell: the exercise, the ``why:`` line and the checker's message."""

    def __init__(self, title: str, why: str, message: str):
        self.title, self.why, self.message = title, why, message
        self.reprcrash = type("Crash", (), {"message": f"{title}: {why}", "path": "", "lineno": 0})()

    def toterminal(self, tw) -> None:
        tw.line(str(self))

    def __str__(self) -> str:
        lines = [f"{self.title}: FAILED", f"  why: {self.why}", ""]
        return "\n".join(lines + ["  " + line for line in self.message.rstrip().splitlines()])


def pytest_collection_modifyitems(session, config, items):
    """Number the graded cells of each notebook as ``grade`` does (the exercises of the table)."""
    from .build import checker_name

    graded: dict = defaultdict(list)
    for item in items:
        if hasattr(item, "cell_num") and getattr(item, "cell", None) is not None:
            checker = checker_name(item.cell)
            if checker:
                graded[item.parent].append((item, checker))
    for cells in graded.values():
        width = max(max(len(_title(checker)) for _, checker in cells) + 6, 85)  # as wide as grade's table
        for number, (item, checker) in enumerate(cells, start=1):
            item.stash_exercise = (number, checker, width)


def _title(checker: str) -> str:
    try:
        from .checks import CHECKERS

        return getattr(CHECKERS.get(checker), "title", checker).removeprefix("Exercise: ")
    except Exception:  # noqa: BLE001 - a broken checks package: the checker's name
        return checker


def _shape_report(item, report, error: str) -> None:
    exercise = getattr(item, "stash_exercise", None)
    if exercise is None:
        return
    from .grade import reason

    number, checker, width = exercise
    title = f"Exercise {number} \u00b7 {_title(checker)}"
    report.user_properties.append(
        (
            _EXERCISE,
            {
                "notebook": str(item.path),
                "number": number,
                "checker": checker,
                "cell": item.cell_num,
                "outcome": report.outcome,
                "error": error if report.failed else "",
            },
        )
    )
    if report.failed:
        report.longrepr = ExerciseFailure(title, reason(error, width), error.removeprefix("AssertionError: "))


_seen: dict = defaultdict(dict)


def pytest_runtest_logreport(report):
    for key, value in getattr(report, "user_properties", ()):
        if key == _EXERCISE:
            _seen[value["notebook"]][value["number"]] = value


def pytest_terminal_summary(terminalreporter, exitstatus, config):
    if _PLAN or not _seen:
        return
    from pathlib import Path

    from .grade import ExerciseResult, format_table

    for notebook, found in _seen.items():
        exercises = [
            ExerciseResult(v["number"], _title(v["checker"]), v["cell"], v["outcome"], v["error"], v["checker"])
            for _, v in sorted(found.items())
        ]
        terminalreporter.write_sep("=", f"exercises of {Path(notebook).name}")
        for row in format_table(exercises):
            terminalreporter.write_line(row)
    terminalreporter.write_line(
        "  (this run executes the cells as they are; the grade comes from "
        "`python -m trikaya_lite.course grade NOTEBOOK`)"
    )
