"""The practice notebooks as an nbgrader course: ``python -m trikaya_lite.course build --nbgrader OUT/``.

Writes ``OUT/nbgrader_config.py`` and, for every ``solutions/NN_name.ipynb``, the source assignment
``OUT/source/NN_name/NN_name.ipynb`` in nbgrader's format (cell metadata schema 3):

* a code cell with a solution region (``### BEGIN SOLUTION`` / ``### END SOLUTION``, the markers
  nbgrader itself uses) is a *solution* cell; a markdown answer is a solution cell that nbgrader
  grades by hand (0 points: the course grades only code);
* a graded cell (``checks.check_<name>(f)``) is a locked *autograder test* cell worth 1 point:
  the student sees the call; a hidden test (``### BEGIN HIDDEN TESTS``) that nbgrader puts back
  only when it autogrades calls the same checker again from a fresh copy of the package
  (:func:`trikaya_lite.course._grade_kernel.fresh_checks`), so a notebook that replaced
  ``checks.check_<name>`` earlier grades nothing. nbgrader itself restores test cells from the
  source before it autogrades, so an edited test cell counts for nothing either;
* every other cell is left as it is.

Then ``nbgrader generate_assignment NN_name`` (in ``OUT``) writes the student version, and
``nbgrader autograde NN_name`` grades ``OUT/submitted/<student>/NN_name/``; the kernel that runs
them must have this package installed.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import nbformat

from .build import NOTEBOOK_PATTERN, checker_name, clean_notebook, has_solution, render

__all__ = ["CONFIG", "NbgraderReport", "nbgrader_notebook", "write_nbgrader_course"]

SCHEMA_VERSION = 3
CONFIG = '''"""nbgrader configuration of the trikaya practice assignments (python -m trikaya_lite.course build --nbgrader)."""
c = get_config()  # noqa: F821 - nbgrader's config loader defines it
c.CourseDirectory.course_id = "trikaya"
c.ExecutePreprocessor.timeout = 600
'''
_HIDDEN = (
    "### BEGIN HIDDEN TESTS\n"
    'checks = __import__("trikaya_lite.course._grade_kernel", fromlist=["fresh_checks"]).fresh_checks()\n'
    "{call}\n"
    "### END HIDDEN TESTS"
)


def _metadata(grade_id: str, *, grade: bool, solution: bool, locked: bool, points: float | None = None) -> dict:
    meta = {
        "grade": grade,
        "solution": solution,
        "locked": locked,
        "grade_id": grade_id,
        "schema_version": SCHEMA_VERSION,
    }
    if points is not None:
        meta["points"] = points
    return meta


def nbgrader_notebook(solution, name: str):
    """The nbgrader source version of one solution notebook (a new notebook; the input is not changed)."""
    nb = clean_notebook(solution)
    for index, cell in enumerate(nb.cells):
        cell_id = cell.get("id") or f"cell-{index}"
        checker = checker_name(cell)
        if has_solution(cell):
            if cell.cell_type == "code":
                cell.metadata["nbgrader"] = _metadata(f"solution-{cell_id}", grade=False, solution=True, locked=False)
            else:
                cell.metadata["nbgrader"] = _metadata(
                    f"answer-{cell_id}", grade=True, solution=True, locked=False, points=0
                )
        elif checker is not None:
            call = cell.source.strip()
            cell.source = call + "\n" + _HIDDEN.format(call=call)
            cell.metadata["nbgrader"] = _metadata(f"test-{cell_id}", grade=True, solution=False, locked=True, points=1)
    nb.metadata["trikaya"] = {
        "generated_from": name,
        "generator": "python -m trikaya_lite.course build --nbgrader (do not edit by hand)",
    }
    return nb


@dataclass
class NbgraderReport:
    written: list[Path] = field(default_factory=list)
    points: dict[str, int] = field(default_factory=dict)  # autograded points of each assignment


def write_nbgrader_course(solutions_dir, out) -> NbgraderReport:
    """Write ``out/nbgrader_config.py`` and ``out/source/<stem>/<stem>.ipynb`` for every solution notebook."""
    solutions_dir, out = Path(solutions_dir), Path(out)
    if not solutions_dir.is_dir():
        raise FileNotFoundError(
            f"no solutions directory at {solutions_dir.resolve()}: run from the repository root or pass --solutions"
        )
    if out.exists() and not out.is_dir():
        raise FileExistsError(f"{out} exists and is not a folder")
    report = NbgraderReport()
    out.mkdir(parents=True, exist_ok=True)
    config = out / "nbgrader_config.py"
    config.write_text(CONFIG, encoding="utf-8")
    report.written.append(config)
    for source in sorted(solutions_dir.glob(NOTEBOOK_PATTERN)):
        nb = nbgrader_notebook(nbformat.read(source, as_version=4), f"{solutions_dir.name}/{source.name}")
        target = out / "source" / source.stem / source.name
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_text(render(nb), encoding="utf-8")
        report.written.append(target)
        report.points[source.stem] = sum(int(c.metadata.get("nbgrader", {}).get("points", 0)) for c in nb.cells)
    return report
