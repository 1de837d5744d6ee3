"""The grade command: nbval in a subprocess, one row per graded cell."""
from __future__ import annotations

import nbformat
import pytest
from nbformat import v4

from course_notebooks import ROOT
from trikaya_lite.course.__main__ import main
from trikaya_lite.course.grade import format_report, grade


@pytest.fixture(scope="module")
def attempt(tmp_path_factory):
    """A student's notebook: one right answer, one wrong, one not attempted, one broken ungraded cell."""
    nb = v4.new_notebook()
    nb.metadata = {"kernelspec": {"name": "python3", "display_name": "Python 3", "language": "python"}}
    nb.cells = [
        v4.new_markdown_cell("# An attempt", id="title"),
        v4.new_code_cell("import numpy as np\nfrom trikaya_lite.course import checks", id="setup"),
        v4.new_code_cell("def horizon_seconds(gamma, dt):\n    return dt / (1 - gamma)", id="ex1"),
        v4.new_code_cell("checks.check_horizon_seconds(horizon_seconds)", id="grade1"),
        v4.new_code_cell("def circle_jacobian(q):\n    return np.array([[q[0], q[1]]])", id="ex2"),
        v4.new_code_cell("checks.check_circle_jacobian(circle_jacobian)", id="grade2"),
        v4.new_code_cell("print(undefined_name)", id="scratch"),
        v4.new_code_cell("def circle_curvature(q, dq):\n    # YOUR CODE HERE\n    raise NotImplementedError()", id="ex3"),
        v4.new_code_cell("checks.check_circle_curvature(circle_curvature)", id="grade3"),
    ]
    path = tmp_path_factory.mktemp("student") / "03_attempt.ipynb"
    nbformat.write(nb, path)
    return path, grade(path)


def test_each_graded_cell_gets_its_outcome(attempt):
    _, report = attempt
    assert [e.outcome for e in report.exercises] == ["passed", "failed", "failed"]
    assert [e.cell for e in report.exercises] == [2, 4, 7]
    assert "expected [[2. 0.]]" in report.exercises[1].error and "factor 2" in report.exercises[1].error
    assert "not implemented yet" in report.exercises[2].error
    assert report.cells_run == 8 and not report.ok


def test_a_failing_ungraded_cell_is_reported_separately(attempt):
    _, report = attempt
    assert len(report.other_failures) == 1
    cell, error = report.other_failures[0]
    assert cell == 5 and "NameError" in error


def test_the_table_names_every_exercise(attempt):
    _, report = attempt
    table = format_report(report)
    assert "the effective horizon in seconds" in table and "passed" in table
    assert "the circle's Jacobian J_f(q)" in table and table.count("FAILED") == 2
    assert "1 of 3 exercises passed" in table
    assert "Cell 5 (not graded) failed: NameError" in table
    assert "hint: d(x^2)/dx = 2x" in format_report(report, details=True)


def test_the_command_exits_1_unless_everything_passed(attempt, capsys, monkeypatch):
    path, report = attempt
    monkeypatch.setattr("trikaya_lite.course.grade.grade", lambda *args, **kwargs: report)  # no second run
    assert main(["grade", str(path)]) == 1
    assert "1 of 3 exercises passed" in capsys.readouterr().out
    monkeypatch.undo()
    assert main(["grade", str(path.parent / "missing.ipynb")]) == 2


def test_the_reference_solutions_pass():
    report = grade(ROOT / "solutions" / "01_returns_bellman.ipynb")
    assert report.ok and report.passed == len(report.exercises) == 3
