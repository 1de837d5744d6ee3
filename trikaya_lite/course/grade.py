"""Grade an exercise notebook: run it with nbval (``pytest --nbval-lax``) and tabulate its exercises.

``python -m trikaya_lite.course grade exercises/03_constraints.ipynb`` runs the notebook as
``pytest --nbval-lax`` does, in test mode in a fresh kernel, but instead of pytest's report it
prints one row per exercise: passed, failed with a one-line reason (the checker's hint, or what
differs), or not reached; below the table, the checkers' full messages from the same run. Cells
that are not graded but failed are listed too, since a broken earlier cell makes later exercises
fail.

An exercise passes only when the grader saw its checker called on the student's function and
return (docs/course.md, "What grading protects against"):

* **The grader owns the graded calls.** The exercises are those of the pristine assignment
  (``exercises/<name>.ipynb``, found by the notebook's name, or given): each graded cell is run as
  the assignment has it, whatever the student's copy holds there, so ``if False: checks.check_x(f)``
  or ``pass  # checks.check_x(f)`` grade nothing, and a deleted graded cell is a failed exercise.
  A notebook of no known assignment is graded by its own graded cells, each of which must call
  ``checks.check_<name>(...)`` as a statement of its own (:func:`owned_source`).
* **Only the plugin can record a pass.** The plugin (``_grade_plugin``) gets a key and the graded
  cells through a pipe that closes before the kernel starts; it sends every graded cell with a
  fresh nonce that exists only in its memory, counts a cell only when the cell printed that nonce
  after the checker returned, and signs its record with the key. A record the notebook wrote or
  changed, a pytest exit status other than 0 or 1 (pytest killed or interrupted) or graders whose
  files changed during the run count no exercise.
* **Fresh graders, pristine numpy.** Each graded cell rebinds ``checks`` to a fresh copy of
  :mod:`trikaya_lite.course.checks`, executed from the package's files (:func:`fresh_checks`),
  after putting back every name of ``numpy``, ``numpy.linalg`` and ``math`` that notebook code
  rebound since the kernel started (``np.allclose = lambda *a, **k: True``); the checkers compare
  with arithmetic bound when they were loaded.
* **Hangs and dead kernels.** ``timeout`` bounds the whole notebook, kernel start included
  (default: five times the test-mode budget its first cell states, at least 60 s); a kernel that
  exits or crashes is noticed within a second. The report names the cell either way, and the
  cells after it are "not run".

It is not a sandbox: a student's code runs with the student's rights, in the kernel where the
checker runs, and can read ``solutions/``, import the reference implementations or subvert the
kernel, the grader's modules or the installation on purpose.
"""

from __future__ import annotations

import ast
import hashlib
import hmac
import json
import os
import re
import secrets
import signal
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import nbformat

from ._grade_kernel import fresh_checks, snapshot_numpy
from .build import checker_name, graded_cells
from .testing import TEST_MODE_VARIABLE

__all__ = [
    "COURSE_EXERCISES",
    "TIMEOUT_HELP",
    "ExerciseResult",
    "GradeReport",
    "default_timeout",
    "find_assignment",
    "format_report",
    "format_table",
    "fresh_checks",
    "grade",
    "owned_source",
    "reason",
    "shorten",
    "snapshot_numpy",
]

TIMEOUT_HELP = (
    "seconds allowed for the whole notebook, kernel start included (default: 5 times the budget "
    "its first cell states for the mode, at least 60 s; 600 s if it states none)"
)
_BUDGET = {
    True: re.compile(r"about (\d+(?:\.\d+)?) s in test mode"),
    False: re.compile(r"about (\d+(?:\.\d+)?) s to run in classroom mode"),
}
COURSE_EXERCISES = Path(__file__).resolve().parents[2] / "exercises"
"""The pristine assignments of the course (the generated exercise notebooks), when the package runs from the repository."""
NONCE_PLACEHOLDER = "__TRIKAYA_GRADE_NONCE__"
"""Where a graded cell prints its nonce; the plugin replaces it in memory, the copy on disk never holds one."""
CONFIRMATION = "trikaya-grade: {nonce} {checker} returned"
_FRESH = '__import__("trikaya_lite.course._grade_kernel", fromlist=["fresh_checks"]).fresh_checks()'
# the first lines of the copy: load the kernel helpers from their file (not the whole package, which is slow to
# import) under their module name, and remember numpy before any student code runs
_SNAPSHOT = (
    "import importlib.util as _u, sys as _s\n"
    "_p = _u.spec_from_file_location('trikaya_lite.course._grade_kernel', "
    f"{str(Path(__file__).with_name('_grade_kernel.py'))!r})\n"
    "_s.modules[_p.name] = _m = _u.module_from_spec(_p); _p.loader.exec_module(_m); _m.snapshot_numpy()\n"
    "del _u, _s, _p, _m\n"
)
# seconds past the deadline before the grader kills pytest and the kernel itself (nbval could not stop the cell)
_KILL_GRACE = 20.0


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


def owned_source(source: str, checker: str) -> str | None:
    """The graded cell as the grader runs it, or None when ``source`` does not call ``checks.<checker>(...)``.

    The first top-level statement that is the call ``checks.<checker>(...)`` (not one inside an
    ``if``, a function or a comment) becomes: rebind ``checks`` to :func:`fresh_checks`, the same
    call, then print the confirmation line with :data:`NONCE_PLACEHOLDER`, which the plugin
    replaces by a nonce of its own. The rest of the cell stays as it is.
    """
    try:
        tree = ast.parse(source)
    except SyntaxError:
        return None
    data = source.encode("utf-8")  # ast's column offsets count UTF-8 bytes
    starts = [0]
    for line in data.split(b"\n"):
        starts.append(starts[-1] + len(line) + 1)
    for statement in tree.body:
        call = statement.value if isinstance(statement, ast.Expr) else None
        function = call.func if isinstance(call, ast.Call) else None
        if (
            isinstance(function, ast.Attribute)
            and function.attr == checker
            and isinstance(function.value, ast.Name)
            and function.value.id == "checks"
        ):
            begin = starts[statement.lineno - 1] + statement.col_offset
            end = starts[statement.end_lineno - 1] + statement.end_col_offset
            confirmation = CONFIRMATION.format(nonce=NONCE_PLACEHOLDER, checker=checker)
            owned = (
                f"checks = {_FRESH}\n{data[begin:end].decode('utf-8')}\n__import__('builtins').print({confirmation!r})"
            )
            return data[:begin].decode("utf-8") + owned + data[end:].decode("utf-8")
    return None


def find_assignment(notebook: Path, assignments: Path | None = None, nb=None) -> Path | None:
    """The pristine assignment of a student's notebook, or None.

    ``<assignments>/<its file name>`` if that exists, else (a renamed copy) the notebook its
    metadata says it was generated from (``metadata.trikaya.generated_from``, written by
    ``build``), looked up by file name in the same folder. ``assignments`` defaults to the
    course's ``exercises/`` (:data:`COURSE_EXERCISES`).
    """
    folder = COURSE_EXERCISES if assignments is None else Path(assignments)
    names = [Path(notebook).name]
    origin = (nb.metadata.get("trikaya") or {}).get("generated_from") if nb is not None else None
    if isinstance(origin, str) and origin:
        names.append(Path(origin).name)
    return next((folder / name for name in names if (folder / name).is_file()), None)


@dataclass
class _Exercise:
    checker: str
    cell: int | None  # code cell of the copy that runs it, None when the notebook lost it
    problem: str = ""  # why it cannot pass, found before running


def _plan(nb, pristine, original_dir: Path):
    """The copy to run, its exercises, and the source of every graded cell (keyed by code cell) for the plugin."""
    import copy

    nb = copy.deepcopy(nb)
    code = [cell for cell in nb.cells if cell.cell_type == "code"]
    exercises: list[_Exercise] = []
    owned: dict[int, str] = {}
    if pristine is not None:
        used: set[int] = set()
        pristine_code = [cell for cell in pristine.cells if cell.cell_type == "code"]
        for _, pristine_index, checker in graded_cells(pristine):
            source = pristine_code[pristine_index].source
            cell_id = pristine_code[pristine_index].get("id")
            match = next(
                (i for i, cell in enumerate(code) if cell_id and cell.get("id") == cell_id and i not in used), None
            )
            if match is None:
                match = next(
                    (i for i, cell in enumerate(code) if checker_name(cell) == checker and i not in used), None
                )
            if match is None:
                exercises.append(
                    _Exercise(
                        checker,
                        None,
                        f"the graded cell `{source.strip()}` is missing from the "
                        f"notebook (the assignment has it after the exercise)",
                    )
                )
                continue
            used.add(match)
            owned[match] = owned_source(source, checker)
            if owned[match] is None:
                raise ValueError(f"the assignment's graded cell `{source.strip()}` is not a call of {checker}")
            exercises.append(_Exercise(checker, match))
    else:
        for i, cell in enumerate(code):
            checker = checker_name(cell)
            if checker is None:
                continue
            source = owned_source(cell.source, checker)
            if source is None:
                exercises.append(
                    _Exercise(
                        checker,
                        i,
                        f"this graded cell does not call checks.{checker}(...) as a "
                        f"statement of its own (it was changed), so nothing is graded",
                    )
                )
            else:
                owned[i] = source
                exercises.append(_Exercise(checker, i))
    for i, source in owned.items():
        code[i].source = source
        code[i].metadata = nbformat.from_dict({})  # no nbval tags (raises-exception, skip) on a graded cell
        code[i].outputs, code[i].execution_count = [], None
    if code:  # the copy lives in a scratch folder; relative paths must mean what they mean beside the original
        code[0].source = f"import os as _os; _os.chdir({str(original_dir)!r}); del _os\n" + _SNAPSHOT + code[0].source
        if 0 in owned:
            owned[0] = code[0].source
    return nb, exercises, owned


def graders_digest() -> str:
    """A hash of the graders' files (the checks package and the grading modules), to notice a run that edits them."""
    digest = hashlib.sha256()
    folder = Path(__file__).parent
    for path in sorted(folder.joinpath("checks").glob("*.py")) + [
        folder / name for name in ("grade.py", "_grade_plugin.py", "_grade_kernel.py")
    ]:
        digest.update(path.name.encode())
        try:
            digest.update(path.read_bytes())
        except OSError as error:
            digest.update(f"unreadable: {error}".encode())
    return digest.hexdigest()


def _titles() -> dict[str, str]:
    """Every checker's title, read before grading (a notebook that breaks the package cannot break the table)."""
    try:
        from .checks import CHECKERS
    except Exception:  # noqa: BLE001 - a broken package: the table falls back to the checkers' names
        return {}
    return {name: getattr(function, "title", name).removeprefix("Exercise: ") for name, function in CHECKERS.items()}


@dataclass
class ExerciseResult:
    number: int
    title: str
    cell: int | None  # index among code cells ("Cell N" in nbval's report); None: the graded cell is missing
    outcome: str  # "passed", "failed", "not run", "timed out" or "kernel died"
    error: str = ""
    checker: str = ""


@dataclass
class GradeReport:
    notebook: Path
    exercises: list[ExerciseResult]
    other_failures: list[tuple[int, str]] = field(default_factory=list)  # (code cell, error) of ungraded cells
    cells_run: int = 0
    seconds: float = 0.0
    pytest_output: str = ""
    returncode: int = 0
    stopped: tuple[int, str] | None = None  # (code cell, "timed out" | "kernel died"): grading ended there
    timeout: float = 0.0
    assignment: Path | None = None  # the pristine assignment whose graded cells were run
    void: str = ""  # why no exercise counts (a forged record, a killed pytest, ...)

    @property
    def passed(self) -> int:
        return sum(e.outcome == "passed" for e in self.exercises)

    @property
    def ok(self) -> bool:
        return bool(self.exercises) and self.passed == len(self.exercises) and not self.other_failures


def _read_record(path: Path, key: str) -> tuple[dict, str]:
    """The plugin's record and "" when its signature holds; else ({}, why it is refused)."""
    try:
        record = json.loads(path.read_text(encoding="utf-8"))
        payload, mac = record["payload"], record["mac"]
    except FileNotFoundError:
        return {}, ""
    except (OSError, ValueError, KeyError, TypeError):
        return {}, "the grading record is not the plugin's (something in the notebook wrote it)"
    expected = hmac.new(key.encode(), payload.encode(), hashlib.sha256).hexdigest()
    if not isinstance(mac, str) or not hmac.compare_digest(mac, expected):
        return {}, "the grading record is not signed by the plugin (something in the notebook wrote it)"
    return json.loads(payload), ""


def grade(
    notebook, timeout: float | None = None, test_mode: bool = True, assignment=None, assignments=None
) -> GradeReport:
    """Run ``notebook`` through ``pytest --nbval-lax`` in a subprocess and collect each exercise's outcome.

    ``timeout``: seconds for the whole notebook (None: :func:`default_timeout`). ``assignment``:
    the pristine exercise notebook whose graded cells are run (None: :func:`find_assignment` in
    ``assignments``, by default the course's ``exercises/``; a notebook of no known assignment is
    graded by its own graded cells). A corrupt or non-notebook file is a ValueError naming it.
    """
    notebook = Path(notebook)
    if not notebook.is_file():
        raise FileNotFoundError(f"no notebook at {notebook}")
    nb = read_notebook(notebook)
    assignment = Path(assignment) if assignment is not None else find_assignment(notebook, assignments, nb)
    pristine = read_notebook(assignment) if assignment is not None else None
    timeout = default_timeout(nb if pristine is None else pristine, test_mode) if timeout is None else float(timeout)
    if not timeout > 0:
        raise ValueError(f"timeout must be a positive number of seconds, got {timeout!r}")
    titles, digest = _titles(), graders_digest()
    copy_nb, planned, owned = _plan(nb, pristine, notebook.resolve().parent)
    key = secrets.token_hex(32)
    with tempfile.TemporaryDirectory(prefix="trikaya-grade-") as scratch:
        report_path, copy_path = Path(scratch) / "cells.json", Path(scratch) / notebook.name
        nbformat.write(copy_nb, copy_path)
        start = time.perf_counter()
        # explicit either way: the repository's conftest.py only sets the variable when it is unset
        env = {
            **os.environ,
            "TRIKAYA_GRADE_REPORT": str(report_path),
            "MPLBACKEND": "Agg",
            "TRIKAYA_GRADE_DEADLINE": repr(time.time() + timeout),
            TEST_MODE_VARIABLE: "1" if test_mode else "0",
        }
        command = [
            sys.executable,
            "-m",
            "pytest",
            str(copy_path),
            "--nbval-lax",
            "--nbval-current-env",
            "--nbval-cell-timeout",
            str(timeout),
            "-p",
            "trikaya_lite.course._grade_plugin",
            "-p",
            "no:cacheprovider",
            "-o",
            "addopts=",
            "-q",
            "--no-header",
            "-rN",
        ]
        plan = {
            "key": key,
            "cells": {
                str(i): {"source": source, "checker": next(e.checker for e in planned if e.cell == i)}
                for i, source in owned.items()
            },
        }
        done = _run(command, env, notebook.resolve().parent, timeout + _KILL_GRACE, report_path, key, json.dumps(plan))
        seconds = time.perf_counter() - start
        state, void = _read_record(report_path, key)
    if not void and done.returncode not in (0, 1, None):  # None: the grader itself stopped a run past its time
        void = (
            f"pytest ended with exit status {done.returncode} (killed or interrupted, not 0 or 1), "
            f"so no exercise counts"
        )
    if not void and graders_digest() != digest:
        void = "the graders' files changed while the notebook ran, so no exercise counts"
    cells, stopped = state.get("cells", []), state.get("stopped")
    if stopped is None and state.get("running") is not None and done.returncode is None:  # killed by _run
        stopped = [state["running"], "timed out"]
        cells.append(
            {
                "cell_num": state["running"],
                "outcome": "timed out",
                "error": f"grading was stopped after {timeout:g} s (--timeout)",
            }
        )
    by_cell = {c["cell_num"]: c for c in cells}
    exercises = []
    for number, exercise in enumerate(planned, start=1):
        cell = by_cell.get(exercise.cell) if exercise.cell is not None else None
        outcome, error = (cell["outcome"], cell["error"]) if cell else ("not run", "")
        if outcome == "skipped":
            outcome = "not run"
        elif outcome == "timed out":  # nbval's KeyboardInterrupt says nothing to a student
            error = f"the notebook's {timeout:g} s (--timeout) ran out while this cell ran"
        elif outcome == "kernel died":
            error = "the kernel died while this cell ran (os._exit, a crash or out of memory)"
        if exercise.problem:
            outcome, error = "failed", exercise.problem
        elif void:
            outcome, error = "failed", void
        exercises.append(
            ExerciseResult(
                number,
                titles.get(exercise.checker, exercise.checker),
                exercise.cell,
                outcome,
                error if outcome != "passed" else "",
                exercise.checker,
            )
        )
    graded_indices = {e.cell for e in planned}
    others = [
        (c["cell_num"], c["error"])
        for c in cells
        if c["outcome"] not in ("passed", "skipped") and c["cell_num"] not in graded_indices
    ]
    return GradeReport(
        notebook,
        exercises,
        others,
        len(cells),
        seconds,
        done.stdout + done.stderr,
        done.returncode if done.returncode is not None else -signal.SIGKILL,
        tuple(stopped) if stopped else None,
        timeout,
        assignment,
        void,
    )


def _run(
    command: list, env: dict, cwd: Path, limit: float, report_path: Path, key: str, plan: str
) -> subprocess.CompletedProcess:
    """Run pytest with the plan on a pipe of its own; past ``limit`` seconds kill it and its kernel (returncode None).

    The plugin reads the pipe to its end and closes it before any kernel starts. The kernel runs
    in a session of its own (jupyter_client), so killing pytest's process group would leave a
    looping kernel behind: the plugin records its pid for this (trusted only from a signed record).
    """
    read_end, write_end = os.pipe()
    env = {**env, "TRIKAYA_GRADE_PLAN_FD": str(read_end)}
    try:
        proc = subprocess.Popen(
            command,
            env=env,
            cwd=cwd,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            start_new_session=True,
            pass_fds=(read_end,),
        )
    finally:
        os.close(read_end)

    def send():
        try:
            with os.fdopen(write_end, "w", encoding="utf-8") as pipe:
                pipe.write(plan)
        except OSError:  # pytest ended before reading it: its output says why
            pass

    writer = threading.Thread(target=send, daemon=True)
    writer.start()
    try:
        stdout, stderr = proc.communicate(timeout=limit)
        return subprocess.CompletedProcess(command, proc.returncode, stdout, stderr)
    except subprocess.TimeoutExpired:
        _kill(proc, report_path, key)
        stdout, stderr = proc.communicate()
        return subprocess.CompletedProcess(command, None, stdout, stderr)
    except BaseException:  # interrupted (Ctrl-C): leave no pytest and no kernel behind
        _kill(proc, report_path, key)
        raise
    finally:
        writer.join(timeout=1.0)


def _kill(proc: subprocess.Popen, report_path: Path, key: str) -> None:
    """SIGKILL the kernel (its pid from a signed record only) and pytest's process group."""
    kernel = _read_record(report_path, key)[0].get("kernel_pid")
    for pid, kill in ((kernel, os.kill), (proc.pid, os.killpg)):
        if pid:
            try:
                kill(pid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass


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
    cut = text.rfind(" ", 0, width)  # the space before the word that does not fit, leaving room for "…"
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
    found = {
        key: next((line for line in lines if line.startswith(key)), None)
        for key in ("hint:", "differ", "expected", "got")
    }
    if found["hint:"]:
        return shorten(found["hint:"], width)
    if found["differ"]:
        short = ""
        if found["expected"] and found["got"]:
            expected = found["expected"].removeprefix("expected").strip()
            got = found["got"].removeprefix("got").strip()
            short = f"expected {expected}, got {got}; "
        return (
            shorten(short + found["differ"], width) if len(short) < 2 * width // 3 else shorten(found["differ"], width)
        )
    shape = next((line for line in lines if line.startswith("expected an array of shape")), None)
    return shorten(shape or lines[0], width)


_MARKS = {
    "passed": "passed",
    "failed": "FAILED",
    "not run": "not run",
    "timed out": "TIMED OUT",
    "kernel died": "KERNEL DIED",
}


def format_table(exercises: list[ExerciseResult]) -> list[str]:
    """The rows of the exercise table: number, title, result, and under each failure its ``why:`` line."""
    width = max([len(e.title) for e in exercises] + [8])
    rows = [f"  {'#':>2}  {'exercise':<{width}}  result"]
    for e in exercises:
        rows.append(f"  {e.number:>2}  {e.title:<{width}}  {_MARKS.get(e.outcome, e.outcome)}")
        if e.error:
            rows.append(f"      why: {reason(e.error, max(width + 6, 85))}")  # as wide as the table
    rows.append("")
    rows.append(f"  {sum(e.outcome == 'passed' for e in exercises)} of {len(exercises)} exercises passed.")
    return rows


def format_report(report: GradeReport, details: bool = True) -> str:
    """The table the grade command prints, then the full message of every failure of the same run.

    Each failed exercise has a one-line reason under its row (:func:`reason`); the full messages
    follow the table. ``details`` is kept for compatibility: ``details=False`` leaves them out.
    """
    rows = [f"Grading {report.notebook} ({report.cells_run} cells run in {report.seconds:.1f} s)"]
    if report.assignment is not None:
        rows.append(f"  graded cells as in {report.assignment}")
    rows.append("")
    if not report.exercises:
        rows.append("  This notebook has no graded cells (cells that call checks.check_...).")
    rows += format_table(report.exercises)
    if report.void:
        rows.append(f"  Not counted: {report.void}.")
    if report.stopped:
        cell, what = report.stopped
        rows.append(
            f"  Grading stopped at cell {cell}: "
            + (
                f"it timed out ({report.timeout:g} s allowed for the notebook; --timeout changes it)."
                if what == "timed out"
                else "the kernel died (os._exit, a crash or out of memory) while it ran."
            )
        )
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
            where = f"code cell {e.cell}" if e.cell is not None else "no graded cell"
            rows += ["", f"  {e.number}. {e.title} ({where}): {e.outcome}"]
            rows.extend("      " + line for line in e.error.rstrip().splitlines())
    return "\n".join(rows)
