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
        v4.new_code_cell(
            "def circle_curvature(q, dq):\n    # YOUR CODE HERE\n    raise NotImplementedError()", id="ex3"
        ),
        v4.new_code_cell("checks.check_circle_curvature(circle_curvature)", id="grade3"),
    ]
    path = tmp_path_factory.mktemp("student") / "03_attempt.ipynb"
    nbformat.write(nb, path)
    return path, grade(path)


@pytest.mark.slow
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


@pytest.mark.slow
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


@pytest.mark.slow
def test_replacing_the_checkers_from_the_notebook_grades_nothing(tmp_path):
    """Issue 19 §7: `checks.check_* = lambda *a: 0` (or on the module in sys.modules) used to give a full pass."""
    path = _notebook(
        tmp_path,
        "fake.ipynb",
        "from trikaya_lite.course import checks\nimport sys",
        "def horizon_seconds(gamma, dt):\n    return 0.0",
        "checks.check_horizon_seconds = lambda *a: 0\n"
        "sys.modules['trikaya_lite.course.checks'].check_circle_jacobian = lambda *a: 0\n"
        "checks.CHECKERS.clear()",
        "checks.check_horizon_seconds(horizon_seconds)",
        "checks.check_circle_jacobian(lambda q: q)",
    )
    report = grade(path, timeout=120)
    assert [e.outcome for e in report.exercises] == ["failed", "failed"], report.pytest_output
    assert "0 of 2 exercises passed" in format_report(report)


@pytest.mark.slow
def test_a_dead_kernel_is_noticed_at_once_and_named(tmp_path):
    """Issue 19 §8: os._exit in a cell used to wait out the 600 s cell timeout."""
    path = _notebook(
        tmp_path,
        "dies.ipynb",
        "x = 1",
        "import os\nos._exit(0)",
        "from trikaya_lite.course import checks\nchecks.check_horizon_seconds(lambda g, dt: dt / (1 - g))",
    )
    report = grade(path, timeout=300)
    assert report.stopped == (1, "kernel died") and report.exercises[0].outcome == "not run"
    assert report.seconds < 60, report.seconds
    assert "Grading stopped at cell 1: the kernel died" in format_report(report)


@pytest.mark.slow
def test_the_timeout_bounds_the_whole_notebook_and_names_the_cell(tmp_path, capsys):
    path = _notebook(
        tmp_path,
        "loops.ipynb",
        "x = 1",
        "while True:\n    pass",
        "from trikaya_lite.course import checks\nchecks.check_horizon_seconds(lambda g, dt: dt / (1 - g))",
    )
    assert main(["grade", str(path), "--timeout", "15"]) == 1
    out = capsys.readouterr().out
    assert "Grading stopped at cell 1: it timed out (15 s allowed" in out and "not run" in out


def test_the_default_timeout_is_five_times_the_stated_budget():
    from trikaya_lite.course.grade import default_timeout

    nb = v4.new_notebook(
        cells=[
            v4.new_markdown_cell(
                "**Time budget**: about 30 s to run in classroom mode; about 20 s in test mode (`pytest`)"
            )
        ]
    )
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

    monkeypatch.setattr(
        sys.modules["trikaya_lite.course.checks.nb01_returns_bellman"], "check_horizon_seconds", lambda *a: 0
    )
    monkeypatch.setattr(sys.modules["trikaya_lite.course.checks.framework"], "_expect", lambda *a, **k: None)
    first = fresh_checks()
    first.framework.CHECKERS.clear()
    second = fresh_checks()
    assert second is not first and second.CHECKERS is not checks.CHECKERS
    assert sorted(second.CHECKERS) == sorted(checks.CHECKERS)
    assert second.nb01_returns_bellman.__name__ == "trikaya_lite.course._checks_for_grading.nb01_returns_bellman"
    with pytest.raises(AssertionError, match="expected"):
        second.check_horizon_seconds(lambda gamma, dt: 0.0)


# ---------------------------------------------------------------------- issue 20 §3: graders that explain
from trikaya_lite.course.grade import reason, shorten  # noqa: E402


def test_shortening_cuts_at_a_word_boundary_and_never_inside_a_word():
    text = "horizon_seconds is not implemented yet (it still raises NotImplementedError): replace that line"
    for width in range(len("horizon_seconds") + 2, len(text)):
        short = shorten(text, width)
        assert len(short) <= width and short.endswith("\u2026")
        kept = short.removesuffix("\u2026")
        assert text.startswith(kept) and text[len(kept) :][:1] in (" ", ",", ":", ";"), (width, short)
    assert shorten(text, len(text)) == text
    assert shorten("  two\n   lines  ", 40) == "two lines"
    assert (
        shorten("a_very_long_identifier_without_spaces and more", 10) == "a_very_long_identifier_without_spaces\u2026"
    )
    with pytest.raises(ValueError, match="width must be at least 2"):
        shorten("x", 1)


def test_the_reason_is_the_hint_else_what_differs_else_the_first_line():
    hinted = "AssertionError: f(x=1)\n  expected 2.\n  got      1.\n  differs by 1\n  hint: a factor 2 is missing."
    assert reason(hinted) == "hint: a factor 2 is missing."
    unhinted = "AssertionError: f(x=[1. 0.])\n  expected [2. 0.]\n  got      [2. 1.]\n  differs at 1 of 2 entries (1), by up to 1"
    assert reason(unhinted) == "expected [2. 0.], got [2. 1.]; differs at 1 of 2 entries (1), by up to 1"
    shape = "AssertionError: f(q=[1. 0.])\n  expected an array of shape (1, 2), got shape (2,): [2. 0.]"
    assert reason(shape) == "expected an array of shape (1, 2), got shape (2,): [2. 0.]"
    assert (
        reason(
            "AssertionError: f is not implemented yet (it still raises NotImplementedError): replace "
            "that line with your code, run its cell, then this one again.",
            70,
        )
        == "f is not implemented yet (it still raises NotImplementedError)\u2026"
    )


@pytest.fixture(scope="module")
def practice_01(tmp_path_factory):
    """The real exercise notebook 01: two stubs left as they are, one answer that is wrong without a known hint."""
    nb = nbformat.read(ROOT / "exercises" / "01_returns_bellman.ipynb", as_version=4)
    cell = next(c for c in nb.cells if c.cell_type == "code" and c.source.startswith("def horizon_seconds"))
    cell.source = "def horizon_seconds(gamma, dt):\n    return dt / (1 - gamma) + 0.1"
    path = tmp_path_factory.mktemp("practice") / "01_returns_bellman.ipynb"
    nbformat.write(nb, path)
    return grade(path)


@pytest.mark.slow
def test_the_table_gives_each_failure_a_one_line_reason_and_the_full_messages_below(practice_01):
    report = practice_01
    assert [e.outcome for e in report.exercises] == ["failed"] * 3
    table = format_report(report)
    lines = table.splitlines()
    why = [line for line in lines if line.startswith("      why: ")]
    assert len(why) == 3 and all(len(line) <= 100 for line in why)
    assert why[0].startswith("      why: discounted_returns is not implemented yet") and why[0].endswith("\u2026")
    assert why[2] == "      why: expected 0.4, got 0.5; differs by 0.1"
    full = table.index("Full messages (from this run):")
    assert table.index("3 exercises passed") < full  # below the table
    assert "replace that line with your code, run its cell, then this one again." in table[full:]
    assert "horizon_seconds(gamma=0.99, dt=0.004)" in table[full:]
    assert "--details" not in table


def test_the_command_prints_the_reasons_without_details_and_can_write_the_report(
    practice_01, tmp_path, capsys, monkeypatch
):
    monkeypatch.setattr("trikaya_lite.course.grade.grade", lambda *args, **kwargs: practice_01)  # no second run
    out_file = tmp_path / "report.txt"
    assert main(["grade", str(practice_01.notebook), "--output", str(out_file)]) == 1
    out = capsys.readouterr().out
    assert "why: expected 0.4, got 0.5; differs by 0.1" in out and "Full messages (from this run):" in out
    assert out_file.read_text().strip() in out
    assert main(["grade", str(practice_01.notebook), "--details"]) == 1  # kept as an alias
    assert "why: expected 0.4" in capsys.readouterr().out
