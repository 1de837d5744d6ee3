"""Helpers shared by the course tests: where the notebooks are, and running practice notebooks without a kernel."""

from __future__ import annotations

from pathlib import Path

import nbformat

from trikaya_lite.course.build import BEGIN_SOLUTION, END_SOLUTION, checker_name, has_solution

ROOT = Path(__file__).resolve().parents[1]
LECTURES = sorted((ROOT / "notebooks").glob("[0-9][0-9]_*.ipynb"))
SOLUTIONS = sorted((ROOT / "solutions").glob("[0-9][0-9]_*.ipynb"))
EXERCISES = sorted((ROOT / "exercises").glob("[0-9][0-9]_*.ipynb"))


def read(path):
    return nbformat.read(path, as_version=4)


def code_cells(nb):
    return [cell for cell in nb.cells if cell.cell_type == "code"]


def exercises_of(path) -> list[tuple[str, str, str]]:
    """(checker, exercise cell source, graded cell source) for every graded cell of a practice notebook.

    The exercise cell is the last code cell before the graded cell.
    """
    found, previous = [], None
    for cell in code_cells(read(path)):
        name = checker_name(cell)
        if name:
            found.append((name, previous.source if previous is not None else "", cell.source))
        else:
            previous = cell
    return found


def namespace_of(path) -> dict:
    """Run every ungraded code cell of a practice notebook (set-up and exercise definitions) in one namespace."""
    namespace: dict = {"__name__": "__practice__"}
    for cell in code_cells(read(path)):
        if not checker_name(cell):
            exec(compile(cell.source, f"{path.name}", "exec"), namespace)
    return namespace


def solution_lines(path) -> list[str]:
    """The non-trivial lines inside the solution regions of a solution notebook."""
    lines = []
    for cell in read(path).cells:
        if not has_solution(cell):
            continue
        inside = False
        for line in cell.source.splitlines():
            marker = line.strip()
            if marker in (BEGIN_SOLUTION, END_SOLUTION):
                inside = marker == BEGIN_SOLUTION
            elif inside and len(marker) > 12 and not marker.startswith("#"):
                lines.append(marker)
    return lines
