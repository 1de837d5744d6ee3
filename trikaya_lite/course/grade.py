"""Grade an exercise notebook: run it with nbval (``pytest --nbval-lax``) and tabulate its exercises.

``python -m trikaya_lite.course grade exercises/03_constraints.ipynb`` is the same as
``pytest --nbval-lax exercises/03_constraints.ipynb``, run in test mode in a fresh kernel, but
instead of pytest's report it prints one row per graded cell (a cell that calls a checker):
passed, failed with a one-line reason (the checker's hint, or what differs), or not reached;
below the table, the checkers' full messages from the same run. Cells that are not graded but
failed are listed too, since a broken earlier cell makes later exercises fail.

What grading guards against (docs/course.md states it for instructors):

* **Replaced checkers.** The notebook that runs is a copy whose graded cells first rebind
  ``checks`` to a fresh copy of the package :mod:`trikaya_lite.course.checks`, every module of it
  executed from the package's own files at that moment (:func:`fresh_checks`), so
  ``checks.check_x = lambda *a: 0`` in an earlier cell (or on a module in ``sys.modules``)
  grades nothing.
* **Hangs and dead kernels.** ``timeout`` bounds the whole notebook, kernel start included
  (default: five times the test-mode budget its first cell states, at least 60 s); a kernel that
  exits or crashes is noticed within a second. The report names the cell either way, and the
  cells after it are "not run".

It is not a sandbox: a student's code runs with the student's rights and can read
``solutions/``, import the reference implementations or subvert the kernel on purpose.
"""
from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import nbformat

from .build import graded_cells
from .testing import TEST_MODE_VARIABLE

__all__ = ["ExerciseResult", "GradeReport", "grade", "format_report", "reason", "shorten", "default_timeout",
           "fresh_checks", "TIMEOUT_HELP"]

TIMEOUT_HELP = ("seconds allowed for the whole notebook, kernel start included (default: 5 times the budget "
                "its first cell states for the mode, at least 60 s; 600 s if it states none)")
_BUDGET = {True: re.compile(r"about (\d+(?:\.\d+)?) s in test mode"),
           False: re.compile(r"about (\d+(?:\.\d+)?) s to run in classroom mode")}
# the first line of every graded cell in the graded copy: the checkers as the package defines them now
_FRESH_CHECKS = 'checks = __import__("trikaya_lite.course.grade", fromlist=["fresh_checks"]).fresh_checks()\n'
# seconds past the deadline before the grader kills pytest and the kernel itself (nbval could not stop the cell)
_KILL_GRACE = 20.0


def fresh_checks():
    """A new copy of the package :mod:`trikaya_lite.course.checks`, executed from the installed package's files.

    Every module of the copy (framework and graders) is executed anew, under the name
    ``trikaya_lite.course._checks_for_grading``, after the previous copy's modules have been dropped
    from ``sys.modules``: nothing notebook code did to ``checks``, to its submodules or to an earlier
    copy survives.
    """
    import importlib.util
    name = "trikaya_lite.course._checks_for_grading"
    for stale in [key for key in sys.modules if key == name or key.startswith(name + ".")]:
        del sys.modules[stale]
    package = Path(__file__).with_name("checks")
    spec = importlib.util.spec_from_file_location(name, package / "__init__.py",
                                                  submodule_search_locations=[str(package)])
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # the relative imports of its submodules resolve to this copy
    try:
        spec.loader.exec_module(module)
    except BaseException:
        del sys.modules[name]
        raise
    return module


def default_timeout(nb, test_mode: bool = True) -> float:
    """Five times the notebook's stated budget for the mode (first cell: "about N s in test mode"), >= 60 s.

    A notebook that states none gets 600 s. Five times leaves room for a loaded or slower machine.
    """
    first = nb.cells[0].source if nb.cells else ""
    match = _BUDGET[bool(test_mode)].search(first)
    return max(60.0, 5.0 * float(match.group(1))) if match else 600.0


def read_notebook(notebook: Path):
    """The notebook, or a ValueError naming it when it is missing JSON or not a valid notebook."""
    try:
        return nbformat.read(notebook, as_version=4)
    except Exception as error:  # noqa: BLE001 - NotJSONError, jsonschema's ValidationError, a decoding error...
        first = str(error).strip().splitlines()[0] if str(error).strip() else type(error).__name__
        raise ValueError(f"{notebook} is not a readable notebook ({type(error).__name__}: {first[:160]})") from None


def _graded_copy(nb, graded, original_dir: Path):
    """The notebook to run: graded cells resolve ``checks`` afresh; the first code cell enters the notebook's folder."""
    import copy
    nb = copy.deepcopy(nb)
    code = [cell for cell in nb.cells if cell.cell_type == "code"]
    for _, code_index, _ in graded:
        code[code_index].source = _FRESH_CHECKS + code[code_index].source
    if code:  # the copy lives in a scratch folder; relative paths must mean what they mean beside the original
        code[0].source = f"import os as _os; _os.chdir({str(original_dir)!r}); del _os\n" + code[0].source
    return nb


@dataclass
class ExerciseResult:
    number: int
    title: str
    cell: int          # index among code cells ("Cell N" in nbval's report)
    outcome: str       # "passed", "failed" or "not run"
    error: str = ""


@dataclass
class GradeReport:
    notebook: Path
    exercises: list[ExerciseResult]
    other_failures: list[tuple[int, str]] = field(default_factory=list)  # (code cell, error) of ungraded cells
    cells_run: int = 0
    seconds: float = 0.0
    pytest_output: str = ""
    returncode: int = 0
    stopped: tuple[int, str] | None = None   # (code cell, "timed out" | "kernel died"): grading ended there
    timeout: float = 0.0

    @property
    def passed(self) -> int:
        return sum(e.outcome == "passed" for e in self.exercises)

    @property
    def ok(self) -> bool:
        return bool(self.exercises) and self.passed == len(self.exercises) and not self.other_failures


def _title(checker: str) -> str:
    from .checks import CHECKERS
    title = getattr(CHECKERS.get(checker), "title", checker)
    return title.removeprefix("Exercise: ")


def grade(notebook, timeout: float | None = None, test_mode: bool = True) -> GradeReport:
    """Run ``notebook`` through ``pytest --nbval-lax`` in a subprocess and collect each exercise's outcome.

    ``timeout``: seconds for the whole notebook (None: :func:`default_timeout`). A corrupt or
    non-notebook file is a ValueError naming it.
    """
    notebook = Path(notebook)
    if not notebook.is_file():
        raise FileNotFoundError(f"no notebook at {notebook}")
    nb = read_notebook(notebook)
    graded = graded_cells(nb)
    timeout = default_timeout(nb, test_mode) if timeout is None else float(timeout)
    if not timeout > 0:
        raise ValueError(f"timeout must be a positive number of seconds, got {timeout!r}")
    with tempfile.TemporaryDirectory(prefix="trikaya-grade-") as scratch:
        report_path, copy_path = Path(scratch) / "cells.json", Path(scratch) / notebook.name
        nbformat.write(_graded_copy(nb, graded, notebook.resolve().parent), copy_path)
        start = time.perf_counter()
        # explicit either way: the repository's conftest.py only sets the variable when it is unset
        env = {**os.environ, "TRIKAYA_GRADE_REPORT": str(report_path), "MPLBACKEND": "Agg",
               "TRIKAYA_GRADE_DEADLINE": repr(time.time() + timeout), TEST_MODE_VARIABLE: "1" if test_mode else "0"}
        command = [sys.executable, "-m", "pytest", str(copy_path), "--nbval-lax", "--nbval-current-env",
                   "--nbval-cell-timeout", str(timeout), "-p", "trikaya_lite.course._grade_plugin",
                   "-p", "no:cacheprovider", "-o", "addopts=", "-q", "--no-header", "-rN"]
        done = _run(command, env, notebook.resolve().parent, timeout + _KILL_GRACE, report_path)
        seconds = time.perf_counter() - start
        state = json.loads(report_path.read_text()) if report_path.exists() else {}
    cells, stopped = state.get("cells", []), state.get("stopped")
    if stopped is None and state.get("running") is not None and done.returncode is None:  # killed by _run
        stopped = [state["running"], "timed out"]
        cells.append({"cell_num": state["running"], "outcome": "timed out",
                      "error": f"grading was stopped after {timeout:g} s (--timeout)"})
    by_cell = {c["cell_num"]: c for c in cells}
    exercises = []
    for number, (_, code_index, checker) in enumerate(graded, start=1):
        cell = by_cell.get(code_index)
        outcome = cell["outcome"] if cell else "not run"
        exercises.append(ExerciseResult(number, _title(checker), code_index, outcome,
                                        cell["error"] if cell and outcome != "passed" else ""))
    graded_indices = {code_index for _, code_index, _ in graded}
    others = [(c["cell_num"], c["error"]) for c in cells
              if c["outcome"] != "passed" and c["cell_num"] not in graded_indices]
    return GradeReport(notebook, exercises, others, len(cells), seconds, done.stdout + done.stderr,
                       done.returncode if done.returncode is not None else -signal.SIGKILL,
                       tuple(stopped) if stopped else None, timeout)


def _run(command: list, env: dict, cwd: Path, limit: float, report_path: Path) -> subprocess.CompletedProcess:
    """Run pytest; past ``limit`` seconds kill it and its kernel (returncode None).

    The kernel runs in a session of its own (jupyter_client), so killing pytest's process group
    would leave a looping kernel behind: the plugin records its pid for this.
    """
    proc = subprocess.Popen(command, env=env, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        stdout, stderr = proc.communicate(timeout=limit)
        return subprocess.CompletedProcess(command, proc.returncode, stdout, stderr)
    except subprocess.TimeoutExpired:
        kernel = json.loads(report_path.read_text()).get("kernel_pid") if report_path.exists() else None
        for pid, kill in ((kernel, os.kill), (proc.pid, os.killpg)):
            if pid:
                try:
                    kill(pid, signal.SIGKILL)
                except (ProcessLookupError, PermissionError):
                    pass
        stdout, stderr = proc.communicate()
        return subprocess.CompletedProcess(command, None, stdout, stderr)


def shorten(text: str, width: int = 96) -> str:
    """``text`` on one line, at most ``width`` characters, cut at a word boundary ("…" marks the cut).

    Runs of white space become one space. A cut never splits a word: the text ends at the last
    complete word that fits (and loses a trailing comma or colon); only a first word longer than
    ``width`` is kept whole, so the line may then be longer.
    """
    if width < 2:
        raise ValueError(f"width must be at least 2 characters, got {width!r}")
    text = " ".join(text.split())
    if len(text) <= width:
        return text
    cut = text.rfind(" ", 0, width)   # the space before the word that does not fit, leaving room for "…"
    if cut <= 0:
        return text.split(" ", 1)[0] + "\u2026"
    return text[:cut].rstrip(",;:-\u2013 ") + "\u2026"


def _message(error: str) -> list[str]:
    """The non-empty lines of an error, without the ``AssertionError:`` prefix."""
    lines = [line.strip() for line in error.splitlines() if line.strip()]
    if lines:
        lines[0] = lines[0].removeprefix("AssertionError: ")
    return lines


def reason(error: str, width: int = 96) -> str:
    """One line that says why an exercise failed, from its checker's message.

    In order: the checker's hint (a known mistake); which entries differ and by how much (every
    value mismatch says so, ``checks.framework._expect``) with the expected value and what came
    back when they are short; a wrong shape; otherwise the message's first line (e.g. "... is not
    implemented yet"). Shortened with :func:`shorten`.
    """
    lines = _message(error)
    if not lines:
        return ""
    found = {key: next((line for line in lines if line.startswith(key)), None)
             for key in ("hint:", "differ", "expected", "got")}
    if found["hint:"]:
        return shorten(found["hint:"], width)
    if found["differ"]:
        short = ""
        if found["expected"] and found["got"]:
            expected = found["expected"].removeprefix("expected").strip()
            got = found["got"].removeprefix("got").strip()
            short = f"expected {expected}, got {got}; "
        return shorten(short + found["differ"], width) if len(short) < 2 * width // 3 else shorten(found["differ"], width)
    shape = next((line for line in lines if line.startswith("expected an array of shape")), None)
    return shorten(shape or lines[0], width)


def format_report(report: GradeReport, details: bool = True) -> str:
    """The table the grade command prints, then the full message of every failure of the same run.

    Each failed exercise has a one-line reason under its row (:func:`reason`); the full messages
    follow the table. ``details`` is kept for compatibility: ``details=False`` leaves them out.
    """
    rows = [f"Grading {report.notebook} ({report.cells_run} cells run in {report.seconds:.1f} s)", ""]
    if not report.exercises:
        rows.append("  This notebook has no graded cells (cells that call checks.check_...).")
    width = max([len(e.title) for e in report.exercises] + [8])
    rows.append(f"  {'#':>2}  {'exercise':<{width}}  result")
    for e in report.exercises:
        mark = {"passed": "passed", "failed": "FAILED", "not run": "not run", "timed out": "TIMED OUT",
                "kernel died": "KERNEL DIED"}.get(e.outcome, e.outcome)
        rows.append(f"  {e.number:>2}  {e.title:<{width}}  {mark}")
        if e.error:
            rows.append(f"      why: {reason(e.error, max(width + 6, 85))}")  # as wide as the table
    rows.append("")
    rows.append(f"  {report.passed} of {len(report.exercises)} exercises passed.")
    if report.stopped:
        cell, what = report.stopped
        rows.append(f"  Grading stopped at cell {cell}: " + (
            f"it timed out ({report.timeout:g} s allowed for the notebook; --timeout changes it)."
            if what == "timed out" else "the kernel died (os._exit, a crash or out of memory) while it ran."))
    for cell, error in report.other_failures:
        rows.append(f"  Cell {cell} (not graded) failed: {shorten((_message(error) or [''])[0], 90)}")
    if report.other_failures:
        rows.append("  Fix the first failing cell first: later cells depend on it.")
    if not report.cells_run:
        rows.append("  No cell ran. pytest said:")
        rows.extend("    " + x for x in report.pytest_output.strip().splitlines()[-15:])
    failures = [e for e in report.exercises if e.error]
    if details and failures:
        rows += ["", "Full messages (from this run):"]
        for e in failures:
            rows += ["", f"  {e.number}. {e.title} (code cell {e.cell}): {e.outcome}"]
            rows.extend("      " + line for line in e.error.rstrip().splitlines())
    return "\n".join(rows)
