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


# ---------------------------------------------------------------------- issue 19: fooling, hangs, bad files
def _notebook(tmp_path, name, *sources):
    nb = v4.new_notebook()
    nb.metadata = {"kernelspec": {"name": "python3", "display_name": "Python 3", "language": "python"}}
    nb.cells = [v4.new_code_cell(source, id=f"c{i}") for i, source in enumerate(sources)]
    path = tmp_path / name
    nbformat.write(nb, path)
    return path


def test_replacing_the_checkers_from_the_notebook_grades_nothing(tmp_path):
    """Issue 19 §7: `checks.check_* = lambda *a: 0` (or on the module in sys.modules) used to give a full pass."""
    path = _notebook(
        tmp_path, "fake.ipynb",
        "from trikaya_lite.course import checks\nimport sys",
        "def horizon_seconds(gamma, dt):\n    return 0.0",
        "checks.check_horizon_seconds = lambda *a: 0\n"
        "sys.modules['trikaya_lite.course.checks'].check_circle_jacobian = lambda *a: 0\n"
        "checks.CHECKERS.clear()",
        "checks.check_horizon_seconds(horizon_seconds)",
        "checks.check_circle_jacobian(lambda q: q)")
    report = grade(path, timeout=120)
    assert [e.outcome for e in report.exercises] == ["failed", "failed"], report.pytest_output
    assert "0 of 2 exercises passed" in format_report(report)


def test_a_dead_kernel_is_noticed_at_once_and_named(tmp_path):
    """Issue 19 §8: os._exit in a cell used to wait out the 600 s cell timeout."""
    path = _notebook(tmp_path, "dies.ipynb", "x = 1", "import os\nos._exit(0)",
                     "from trikaya_lite.course import checks\nchecks.check_horizon_seconds(lambda g, dt: dt / (1 - g))")
    report = grade(path, timeout=300)
    assert report.stopped == (1, "kernel died") and report.exercises[0].outcome == "not run"
    assert report.seconds < 60, report.seconds
    assert "Grading stopped at cell 1: the kernel died" in format_report(report)


def test_the_timeout_bounds_the_whole_notebook_and_names_the_cell(tmp_path, capsys):
    path = _notebook(tmp_path, "loops.ipynb", "x = 1", "while True:\n    pass",
                     "from trikaya_lite.course import checks\nchecks.check_horizon_seconds(lambda g, dt: dt / (1 - g))")
    assert main(["grade", str(path), "--timeout", "15"]) == 1
    out = capsys.readouterr().out
    assert "Grading stopped at cell 1: it timed out (15 s allowed" in out and "not run" in out


def test_the_default_timeout_is_five_times_the_stated_budget():
    from trikaya_lite.course.grade import default_timeout
    nb = v4.new_notebook(cells=[v4.new_markdown_cell(
        "**Time budget**: about 30 s to run in classroom mode; about 20 s in test mode (`pytest`)")])
    assert default_timeout(nb, test_mode=True) == 100 and default_timeout(nb, test_mode=False) == 150
    assert default_timeout(v4.new_notebook(), test_mode=True) == 600
    assert default_timeout(v4.new_notebook(cells=[v4.new_markdown_cell("about 2 s in test mode")])) == 60


def test_trikaya_grade_passes_its_timeout_on(monkeypatch, capsys):
    from trikaya_lite.cli import main as trikaya
    seen = {}

    def fake_grade(notebook, timeout=None, test_mode=True):
        seen["timeout"] = timeout
        raise FileNotFoundError("stop here")
    monkeypatch.setattr("trikaya_lite.course.grade.grade", fake_grade)
    assert trikaya(["grade", "x.ipynb", "--timeout", "42"]) == 2 and seen["timeout"] == 42.0


@pytest.mark.parametrize("text", ["{not json", '{"cells": 3}', "", '["a list"]'])
def test_a_corrupt_notebook_is_one_line_and_exit_2_from_both_entry_points(tmp_path, capsys, text):
    """Issue 19 §11: `python -m trikaya_lite.course grade` gave a NotJSONError or jsonschema traceback."""
    from trikaya_lite.cli import main as trikaya
    path = tmp_path / "broken.ipynb"
    path.write_text(text)
    assert main(["grade", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "broken.ipynb is not a readable notebook" in err
    assert trikaya(["grade", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "broken.ipynb is not a readable notebook" in err


def test_the_fresh_checkers_are_a_new_copy_of_every_module_of_the_package(monkeypatch, capsys):
    """The graders are a package (framework + one module per notebook): tampering with a submodule, or with an
    earlier fresh copy, must not reach the next fresh copy."""
    import sys

    from trikaya_lite.course import checks
    from trikaya_lite.course.grade import fresh_checks
    monkeypatch.setattr(sys.modules["trikaya_lite.course.checks.nb01_returns_bellman"], "check_horizon_seconds",
                        lambda *a: 0)
    monkeypatch.setattr(sys.modules["trikaya_lite.course.checks.framework"], "_expect", lambda *a, **k: None)
    first = fresh_checks()
    first.framework.CHECKERS.clear()
    second = fresh_checks()
    assert second is not first and second.CHECKERS is not checks.CHECKERS
    assert sorted(second.CHECKERS) == sorted(checks.CHECKERS)
    assert second.nb01_returns_bellman.__name__ == "trikaya_lite.course._checks_for_grading.nb01_returns_bellman"
    with pytest.raises(AssertionError, match="expected"):
        second.check_horizon_seconds(lambda gamma, dt: 0.0)
