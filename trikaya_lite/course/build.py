"""Exercise notebooks from solution notebooks: one source of truth for every exercise.

``solutions/NN_name.ipynb`` are authored with their solutions between marker lines::

    def circle_jacobian(q):
        ### BEGIN SOLUTION
        return ...
        ### END SOLUTION

``python -m trikaya_lite.course build`` writes ``exercises/NN_name.ipynb`` with every such region
replaced by ``# YOUR CODE HERE`` and ``raise NotImplementedError()`` at the marker's indentation
(in markdown cells by ``YOUR ANSWER HERE``), all outputs and execution counts removed, and the
metadata reduced to what Jupyter needs. The output depends only on the solution notebook, byte
for byte, so ``build --check`` (and a test) can tell whether ``exercises/`` is up to date.

A *graded cell* is a code cell that calls a checker, ``checks.check_<name>(...)``; the grade
command and the tests find them with :func:`graded_cells`.
"""

from __future__ import annotations

import copy
import re
from dataclasses import dataclass, field
from pathlib import Path

import nbformat

__all__ = [
    "BEGIN_SOLUTION",
    "END_SOLUTION",
    "SolutionMarkerError",
    "strip_solutions",
    "has_solution",
    "is_graded",
    "graded_cells",
    "checker_name",
    "clean_notebook",
    "build_notebook",
    "render",
    "has_outputs",
    "BuildReport",
    "build",
]

BEGIN_SOLUTION = "### BEGIN SOLUTION"
END_SOLUTION = "### END SOLUTION"
CODE_STUB = ("# YOUR CODE HERE", "raise NotImplementedError()")
MARKDOWN_STUB = ("YOUR ANSWER HERE",)
NOTEBOOK_PATTERN = "[0-9][0-9]_*.ipynb"
_GRADED = re.compile(r"^(?!\s*#).*?\bcheck_(\w+)\s*\(", re.MULTILINE)
_KEEP_NOTEBOOK_METADATA = ("kernelspec", "language_info")
_KEEP_CELL_METADATA = ("tags",)


class SolutionMarkerError(ValueError):
    """A BEGIN/END SOLUTION marker without its partner, or nested markers."""


def strip_solutions(source: str, cell_type: str = "code", where: str = "cell") -> str:
    """``source`` with every solution region replaced by the stub, indented like its BEGIN marker."""
    stub = CODE_STUB if cell_type == "code" else MARKDOWN_STUB
    out, inside, begin_line = [], False, 0
    for number, line in enumerate(source.split("\n"), start=1):
        marker = line.strip()
        if marker == BEGIN_SOLUTION:
            if inside:
                raise SolutionMarkerError(
                    f"{where}, line {number}: {BEGIN_SOLUTION} inside the region opened at line {begin_line}"
                )
            inside, begin_line = True, number
            indent = line[: len(line) - len(line.lstrip())]
            out.extend(indent + s for s in stub)
        elif marker == END_SOLUTION:
            if not inside:
                raise SolutionMarkerError(f"{where}, line {number}: {END_SOLUTION} without {BEGIN_SOLUTION}")
            inside = False
        elif not inside:
            out.append(line)
    if inside:
        raise SolutionMarkerError(f"{where}, line {begin_line}: {BEGIN_SOLUTION} is never closed by {END_SOLUTION}")
    return "\n".join(out)


def has_solution(cell) -> bool:
    """True when the cell holds a solution region."""
    return any(line.strip() == BEGIN_SOLUTION for line in cell.source.split("\n"))


def checker_name(cell) -> str | None:
    """``check_<name>`` for a graded cell (the first checker it calls, outside comments), else None."""
    if cell.cell_type != "code":
        return None
    match = _GRADED.search(cell.source)
    return f"check_{match.group(1)}" if match else None


def is_graded(cell) -> bool:
    """A graded cell is a code cell that calls a checker from :mod:`trikaya_lite.course.checks`."""
    return checker_name(cell) is not None


def graded_cells(nb) -> list[tuple[int, int, str]]:
    """(index among all cells, index among code cells as nbval counts them, checker) of every graded cell."""
    found, code_index = [], 0
    for index, cell in enumerate(nb.cells):
        if cell.cell_type != "code":
            continue
        name = checker_name(cell)
        if name:
            found.append((index, code_index, name))
        code_index += 1
    return found


def has_outputs(nb) -> list[int]:
    """Indices of the code cells that carry outputs or an execution count (committed notebooks must not)."""
    return [
        i
        for i, cell in enumerate(nb.cells)
        if cell.cell_type == "code" and (cell.get("outputs") or cell.get("execution_count") is not None)
    ]


def clean_notebook(nb):
    """A copy without outputs and execution counts, and with only the metadata Jupyter needs."""
    nb = copy.deepcopy(nb)
    nb.metadata = nbformat.from_dict({k: nb.metadata[k] for k in _KEEP_NOTEBOOK_METADATA if k in nb.metadata})
    if "language_info" in nb.metadata:
        nb.metadata.language_info = nbformat.from_dict({"name": nb.metadata.language_info.get("name", "python")})
    for cell in nb.cells:
        cell.metadata = nbformat.from_dict({k: cell.metadata[k] for k in _KEEP_CELL_METADATA if k in cell.metadata})
        if cell.cell_type == "code":
            cell.outputs = []
            cell.execution_count = None
    return nb


def build_notebook(solution, source_name: str = "solutions"):
    """The exercise version of a solution notebook (a new notebook; the input is not changed)."""
    nb = clean_notebook(solution)
    for index, cell in enumerate(nb.cells):
        if cell.cell_type in ("code", "markdown"):
            cell.source = strip_solutions(cell.source, cell.cell_type, where=f"{source_name}, cell {index}")
    nb.metadata["trikaya"] = {
        "generated_from": source_name,
        "generator": "python -m trikaya_lite.course build (do not edit by hand)",
    }
    return nb


def render(nb) -> str:
    """The notebook as the exact text written to disk (nbformat's JSON, sorted keys, final newline)."""
    return nbformat.writes(nb) + "\n"


@dataclass
class BuildReport:
    """What :func:`build` found or did: paths relative to the directories it was given."""

    written: list[Path] = field(default_factory=list)  # (re)generated, or out of date in check mode
    up_to_date: list[Path] = field(default_factory=list)
    stale: list[Path] = field(default_factory=list)  # exercises without a solution (removed unless check)
    dirty_solutions: list[Path] = field(default_factory=list)  # solutions committed with outputs
    graded: dict[Path, int] = field(default_factory=dict)  # graded exercises of each solution notebook

    @property
    def ok(self) -> bool:
        return not (self.written or self.stale or self.dirty_solutions)


def build(solutions_dir="solutions", exercises_dir="exercises", check: bool = False) -> BuildReport:
    """Generate ``exercises_dir/NN_name.ipynb`` from every ``solutions_dir/NN_name.ipynb``.

    With ``check=True`` nothing is written: the report lists what is out of date (``written``),
    which exercises have no solution any more (``stale``), and which solutions carry outputs.
    """
    solutions_dir, exercises_dir = Path(solutions_dir), Path(exercises_dir)
    if not solutions_dir.is_dir():
        raise FileNotFoundError(
            f"no solutions directory at {solutions_dir.resolve()}: run from the repository root or pass --solutions"
        )
    report = BuildReport()
    sources = sorted(solutions_dir.glob(NOTEBOOK_PATTERN))
    if not check:
        exercises_dir.mkdir(parents=True, exist_ok=True)
    for source in sources:
        solution = nbformat.read(source, as_version=4)
        if has_outputs(solution):
            report.dirty_solutions.append(source)
        name = f"{solutions_dir.name}/{source.name}"
        text = render(build_notebook(solution, name))
        target = exercises_dir / source.name
        if target.exists() and target.read_text(encoding="utf-8") == text:
            report.up_to_date.append(target)
            continue
        report.written.append(target)
        if not check:
            target.write_text(text, encoding="utf-8")
    report.graded = {source: len(graded_cells(nbformat.read(source, as_version=4))) for source in sources}
    wanted = {s.name for s in sources}
    for existing in sorted(exercises_dir.glob(NOTEBOOK_PATTERN)) if exercises_dir.is_dir() else []:
        if existing.name not in wanted:
            report.stale.append(existing)
            if not check:
                existing.unlink()
    return report
