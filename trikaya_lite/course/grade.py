"""Grade an exercise notebook: run it with nbval (``pytest --nbval-lax``) and tabulate its exercises.

``python -m trikaya_lite.course grade exercises/03_constraints.ipynb`` is the same as
``pytest --nbval-lax exercises/03_constraints.ipynb``, run in test mode in a fresh kernel, but
instead of pytest's report it prints one row per graded cell (a cell that calls a checker):
passed, failed with the checker's first line, or not reached. Cells that are not graded but
failed are listed too, since a broken earlier cell makes later exercises fail.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import nbformat

from .build import graded_cells
from .testing import TEST_MODE_VARIABLE

__all__ = ["ExerciseResult", "GradeReport", "grade", "format_report"]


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


def grade(notebook, timeout: float = 600.0, test_mode: bool = True) -> GradeReport:
    """Run ``notebook`` through ``pytest --nbval-lax`` in a subprocess and collect each exercise's outcome."""
    notebook = Path(notebook)
    if not notebook.is_file():
        raise FileNotFoundError(f"no notebook at {notebook}")
    nb = nbformat.read(notebook, as_version=4)
    graded = graded_cells(nb)
    with tempfile.TemporaryDirectory(prefix="trikaya-grade-") as scratch:
        report_path = Path(scratch) / "cells.json"
        # explicit either way: the repository's conftest.py only sets the variable when it is unset
        env = {**os.environ, "TRIKAYA_GRADE_REPORT": str(report_path), "MPLBACKEND": "Agg",
               TEST_MODE_VARIABLE: "1" if test_mode else "0"}
        command = [sys.executable, "-m", "pytest", str(notebook.resolve()), "--nbval-lax", "--nbval-current-env",
                   "--nbval-cell-timeout", str(timeout), "-p", "trikaya_lite.course._grade_plugin",
                   "-p", "no:cacheprovider", "-o", "addopts=", "-q", "--no-header", "-rN"]
        start = time.perf_counter()
        done = subprocess.run(command, env=env, capture_output=True, text=True, cwd=notebook.resolve().parent)
        seconds = time.perf_counter() - start
        cells = json.loads(report_path.read_text()) if report_path.exists() else []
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
    return GradeReport(notebook, exercises, others, len(cells), seconds, done.stdout + done.stderr, done.returncode)


def _first_line(error: str, width: int = 90) -> str:
    lines = [line.strip() for line in error.splitlines() if line.strip()]
    if not lines:
        return ""
    text = lines[0].removeprefix("AssertionError: ")
    return text if len(text) <= width else text[:width - 1] + "\u2026"


def format_report(report: GradeReport, details: bool = False) -> str:
    """The table the grade command prints."""
    rows = [f"Grading {report.notebook} ({report.cells_run} cells run in {report.seconds:.1f} s)", ""]
    if not report.exercises:
        rows.append("  This notebook has no graded cells (cells that call checks.check_...).")
    width = max([len(e.title) for e in report.exercises] + [8])
    rows.append(f"  {'#':>2}  {'exercise':<{width}}  result")
    for e in report.exercises:
        mark = {"passed": "passed", "failed": "FAILED", "not run": "not run"}.get(e.outcome, e.outcome)
        rows.append(f"  {e.number:>2}  {e.title:<{width}}  {mark}")
        if details and e.error:
            rows.extend("        " + x for x in e.error.splitlines())
        elif e.error:
            rows.append(f"      {_first_line(e.error, max(width + 10, 96))}")
    rows.append("")
    rows.append(f"  {report.passed} of {len(report.exercises)} exercises passed.")
    for cell, error in report.other_failures:
        rows.append(f"  Cell {cell} (not graded) failed: {_first_line(error)}")
    if report.other_failures:
        rows.append("  Fix the first failing cell first: later cells depend on it.")
    if not report.ok and not details:
        rows.append("  Run with --details for the checkers' full messages.")
    if not report.cells_run:
        rows.append("  No cell ran. pytest said:")
        rows.extend("    " + x for x in report.pytest_output.strip().splitlines()[-15:])
    return "\n".join(rows)
