"""An instructor's gradebook: grade a folder of submissions (one folder per student) into one CSV.

``python -m trikaya_lite.course grade SUBMISSIONS/ --gradebook grades.csv --jobs N`` grades every
practice notebook of every student with :func:`trikaya_lite.course.grade.grade`, each in its own
pytest process and kernel with its own timeout, ``N`` at a time, and writes

* ``grades.csv``: one row per (student, notebook, exercise), with the assignment it was graded
  against: the result (passed, failed, not run,
  timed out, kernel died, unreadable, missing, error) and the one-line reason;
* ``grades_summary.csv``: one row per student: notebooks graded, exercises passed of all.

A crash, a hang, a corrupt notebook, or an assignment that others submitted and a student did not,
is rows of that student, never a stop: the grader itself runs outside the students' kernels. The
exercises of a notebook are those of its pristine assignment (``exercises/`` unless
``--assignments`` names another folder), so every student is graded on the same exercises.
"""

from __future__ import annotations

import csv
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import astuple, dataclass, fields
from pathlib import Path

from .build import graded_cells
from .grade import find_assignment, grade, graders_digest, read_notebook, reason

__all__ = [
    "Row",
    "find_submissions",
    "format_summary",
    "grade_class",
    "summarise",
    "summary_path",
    "write_gradebook",
    "write_summary",
]

_WIDTH = 160  # characters of a reason in the CSV


@dataclass
class Row:
    student: str
    notebook: str  # the student's file (its path in the student's folder when two share a name)
    assignment: str  # the pristine assignment it was graded against ("" for none: its own graded cells)
    exercise: int | str  # the exercise's number in the notebook; "" when the notebook has none to show
    title: str
    checker: str
    result: str
    reason: str


def find_submissions(folder) -> dict[str, list[Path]]:
    """Every student's notebooks: ``folder/<student>/**/*.ipynb`` (Jupyter's checkpoints left out), by student."""
    folder = Path(folder)
    if not folder.is_dir():
        raise FileNotFoundError(f"no folder of submissions at {folder}")
    students = {}
    for student in sorted(p for p in folder.iterdir() if p.is_dir() and not p.name.startswith(".")):
        students[student.name] = sorted(
            p for p in student.rglob("*.ipynb") if ".ipynb_checkpoints" not in p.parts and p.is_file()
        )
    if not students:
        raise ValueError(f"{folder} has no student folders (expected one folder per student, each with its notebooks)")
    return students


def _assignment_rows(student: str, name: str, assignment: Path | None, result: str, why: str) -> list[Row]:
    """One row per exercise of the assignment (or one row when it is unknown), all with the same result."""
    if assignment is not None:
        try:
            from .checks import CHECKERS

            graded = graded_cells(read_notebook(assignment))
            return [
                Row(
                    student,
                    name,
                    assignment.name,
                    number,
                    getattr(CHECKERS.get(checker), "title", checker).removeprefix("Exercise: "),
                    checker,
                    result,
                    why,
                )
                for number, (_, _, checker) in enumerate(graded, start=1)
            ]
        except Exception:  # noqa: BLE001, S110 - an unreadable assignment: one row still says what happened
            pass
    return [Row(student, name, "" if assignment is None else assignment.name, "", "", "", result, why)]


def _names(student: Path, notebooks: list[Path]) -> dict[Path, str]:
    """Each notebook's name in the gradebook: its file name, or its path in the student's folder when two share one."""
    counts: dict[str, int] = {}
    for notebook in notebooks:
        counts[notebook.name] = counts.get(notebook.name, 0) + 1
    return {n: n.name if counts[n.name] == 1 else n.relative_to(student).as_posix() for n in notebooks}


def _grade_one(
    student: str, notebook: Path, name: str, root: Path, timeout, assignments, test_mode, digest: str
) -> list[Row]:
    assignment = find_assignment(notebook, assignments)
    if graders_digest() != digest:  # an earlier notebook edited the installation: nothing graded now is fair
        return _assignment_rows(
            student,
            name,
            assignment,
            "error",
            "the graders' files changed since this "
            "gradebook started (a submission edited the installation): restore it, grade again",
        )
    try:
        report = grade(notebook, timeout=timeout, test_mode=test_mode, assignments=assignments)
    except ValueError as error:  # corrupt or not a notebook
        return _assignment_rows(student, name, assignment, "unreadable", str(error).replace(str(root) + "/", ""))
    except Exception as error:  # noqa: BLE001 - whatever went wrong grading one notebook is that notebook's row
        return _assignment_rows(student, name, assignment, "error", f"{type(error).__name__}: {error}")
    graded_as = "" if report.assignment is None else report.assignment.name
    rows = []
    for e in report.exercises:
        why = reason(e.error, _WIDTH) if e.error else ""
        if not why and e.outcome == "not run" and report.stopped:
            cell, what = report.stopped
            why = f"not reached: grading stopped at cell {cell} ({what})"
        elif not why and e.outcome == "not run" and report.other_failures:
            why = "not reached"
        rows.append(Row(student, name, graded_as, e.number, e.title, e.checker, e.outcome, why))
    if not rows:
        rows.append(Row(student, name, graded_as, "", "", "", "error", "this notebook has no graded cells"))
    return rows


def grade_class(
    folder, jobs: int = 1, timeout: float | None = None, assignments=None, test_mode: bool = True, progress=print
) -> list[Row]:
    """Grade every student's notebooks, ``jobs`` at a time; rows sorted by student, notebook and exercise.

    An assignment that some students submitted (a notebook graded against it) and another did not is
    "missing" for that one.
    """
    root = Path(folder)
    students = find_submissions(root)
    if jobs < 1:
        raise ValueError(f"jobs must be at least 1, got {jobs!r}")
    digest = graders_digest()
    names = {student: _names(root / student, notebooks) for student, notebooks in students.items()}
    tasks = [(student, notebook) for student, notebooks in students.items() for notebook in notebooks]

    def run(task):
        student, notebook = task
        start = time.perf_counter()
        rows = _grade_one(student, notebook, names[student][notebook], root, timeout, assignments, test_mode, digest)
        if progress is not None:
            passed = sum(r.result == "passed" for r in rows)
            progress(
                f"{student}/{rows[0].notebook}: {passed} of {len(rows)} passed ({time.perf_counter() - start:.1f} s)"
            )
        return rows

    with ThreadPoolExecutor(max_workers=jobs) as pool:  # each task is a pytest process of its own
        rows = [row for result in pool.map(run, tasks) for row in result]
    covered = {
        student: {row.assignment for row in rows if row.student == student and row.assignment} for student in students
    }
    for student in students:
        for name in sorted(set().union(*covered.values()) - covered[student]):
            rows += _assignment_rows(
                student, name, find_assignment(Path(name), assignments), "missing", "not submitted"
            )
    rows.sort(key=lambda r: (r.student, r.notebook, r.exercise if isinstance(r.exercise, int) else 0))
    return rows


def write_gradebook(rows: list[Row], path) -> None:
    """The gradebook CSV: a header, then one row per (student, notebook, exercise)."""
    with open(path, "w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle)
        writer.writerow([f.name for f in fields(Row)])
        writer.writerows(astuple(row) for row in rows)


def summarise(rows: list[Row]) -> list[dict]:
    """One entry per student: notebooks, exercises passed, exercises in all, and the share passed in percent."""
    out = {}
    for row in rows:
        entry = out.setdefault(row.student, {"student": row.student, "notebooks": set(), "passed": 0, "exercises": 0})
        entry["notebooks"].add(row.notebook)
        entry["passed"] += row.result == "passed"
        entry["exercises"] += 1
    return [
        {
            **e,
            "notebooks": len(e["notebooks"]),
            "percent": round(100.0 * e["passed"] / e["exercises"], 1) if e["exercises"] else 0.0,
        }
        for e in out.values()
    ]


def summary_path(gradebook) -> Path:
    """Where the summary goes: ``grades.csv`` -> ``grades_summary.csv``."""
    gradebook = Path(gradebook)
    return gradebook.with_name(f"{gradebook.stem}_summary{gradebook.suffix or '.csv'}")


def write_summary(summary: list[dict], path) -> None:
    with open(path, "w", newline="", encoding="utf-8") as handle:
        writer = csv.DictWriter(handle, fieldnames=["student", "notebooks", "passed", "exercises", "percent"])
        writer.writeheader()
        writer.writerows(summary)


def format_summary(summary: list[dict]) -> str:
    width = max([len(s["student"]) for s in summary] + [7])
    lines = [f"  {'student':<{width}}  notebooks  passed"]
    lines += [
        f"  {s['student']:<{width}}  {s['notebooks']:>9}  {s['passed']:>3} of {s['exercises']:<3} ({s['percent']:g} %)"
        for s in summary
    ]
    return "\n".join(lines)
