"""A pytest plugin for ``grade``: records every nbval cell's outcome into a JSON file.

Loaded with ``-p trikaya_lite.course._grade_plugin``; the file is named by the environment
variable ``TRIKAYA_GRADE_REPORT``. Not meant to be used on its own.
"""
from __future__ import annotations

import json
import os
import re

import pytest

_ANSI = re.compile(r"\x1b\[[0-9;]*[A-Za-z]")
_results: list[dict] = []


def _error_text(excinfo) -> str:
    """The exception line(s) the notebook cell raised, without the ANSI colours of the traceback."""
    error = excinfo.value
    inner = getattr(error, "inner_traceback", None)
    if not inner:
        return str(error)
    text = _ANSI.sub("", inner).rstrip()
    match = list(re.finditer(r"^(\w+(?:\.\w+)*(?:Error|Exception|Interrupt)\b.*)$", text, re.MULTILINE))
    return text[match[-1].start():] if match else text.splitlines()[-1]


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    report = outcome.get_result()
    if not hasattr(item, "cell_num") or report.when != "call":
        return
    _results.append({"notebook": str(item.path), "cell_num": item.cell_num, "outcome": report.outcome,
                     "error": _error_text(call.excinfo) if call.excinfo is not None else ""})


def pytest_sessionfinish(session, exitstatus):
    path = os.environ.get("TRIKAYA_GRADE_REPORT")
    if path:
        with open(path, "w", encoding="utf-8") as handle:
            json.dump(_results, handle)
