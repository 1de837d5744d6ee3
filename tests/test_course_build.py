"""The exercise builder: solution regions become stubs, output is deterministic, exercises/ is up to date."""

from __future__ import annotations

import nbformat
import pytest
from nbformat import v4

from course_notebooks import ROOT
from trikaya_lite.course.__main__ import main
from trikaya_lite.course.build import (
    SolutionMarkerError,
    build,
    build_notebook,
    checker_name,
    graded_cells,
    has_outputs,
    render,
    strip_solutions,
)

SOLVED = '''def f(x):
    """Docstring stays."""
    ### BEGIN SOLUTION
    y = 2 * x
    return y
    ### END SOLUTION'''


def test_a_solution_region_becomes_the_stub_at_its_indentation():
    assert strip_solutions(SOLVED) == (
        'def f(x):\n    """Docstring stays."""\n    # YOUR CODE HERE\n    raise NotImplementedError()'
    )


def test_every_region_of_a_cell_is_replaced_and_the_rest_kept():
    source = (
        "a = 1\n### BEGIN SOLUTION\nb = 2\n### END SOLUTION\nc = 3\n  ### BEGIN SOLUTION\n  d = 4\n  ### END SOLUTION"
    )
    assert strip_solutions(source) == (
        "a = 1\n# YOUR CODE HERE\nraise NotImplementedError()\nc = 3\n  # YOUR CODE HERE\n  raise NotImplementedError()"
    )


def test_markdown_regions_become_an_answer_prompt():
    assert (
        strip_solutions("Why?\n### BEGIN SOLUTION\nBecause.\n### END SOLUTION", "markdown") == "Why?\nYOUR ANSWER HERE"
    )


def test_a_cell_without_markers_is_unchanged():
    assert (
        strip_solutions("x = 1  # ### BEGIN SOLUTION is only a marker on a line of its own")
        == "x = 1  # ### BEGIN SOLUTION is only a marker on a line of its own"
    )


@pytest.mark.parametrize(
    "source, problem",
    [
        ("### BEGIN SOLUTION\nx = 1", "never closed"),
        ("x = 1\n### END SOLUTION", "without"),
        ("### BEGIN SOLUTION\n### BEGIN SOLUTION\n### END SOLUTION", "inside the region"),
    ],
)
def test_unbalanced_markers_are_an_error_naming_the_line(source, problem):
    with pytest.raises(SolutionMarkerError, match=problem):
        strip_solutions(source, where="solutions/99_x.ipynb, cell 3")


def _solution_notebook():
    nb = v4.new_notebook()
    nb.metadata = {
        "kernelspec": {"name": "python3", "display_name": "Python 3", "language": "python"},
        "language_info": {"name": "python", "version": "3.11.7", "mimetype": "text/x-python"},
        "widgets": {"state": {}},
    }
    setup = v4.new_code_cell("from trikaya_lite.course import checks", id="setup", execution_count=1)
    setup.outputs = [v4.new_output("stream", name="stdout", text="hello\n")]
    setup.metadata = {"tags": ["keep"], "collapsed": True, "scrolled": False}
    exercise = v4.new_code_cell(SOLVED, id="exercise", execution_count=2)
    graded = v4.new_code_cell("# grade it\nchecks.check_horizon_seconds(f)", id="graded", execution_count=3)
    nb.cells = [v4.new_markdown_cell("# Title", id="title"), setup, exercise, graded]
    return nb


def test_the_exercise_notebook_has_stubs_no_outputs_and_minimal_metadata():
    solution = _solution_notebook()
    before = render(solution)
    exercise = build_notebook(solution, "solutions/99_x.ipynb")
    assert render(solution) == before, "the solution notebook must not be modified"
    assert has_outputs(exercise) == []
    assert "raise NotImplementedError()" in exercise.cells[2].source and "2 * x" not in exercise.cells[2].source
    assert exercise.cells[1].metadata == {"tags": ["keep"]}
    assert set(exercise.metadata) == {"kernelspec", "language_info", "trikaya"}
    assert exercise.metadata.language_info == {"name": "python"}
    assert [c.id for c in exercise.cells] == [c.id for c in solution.cells]
    nbformat.validate(exercise)


def test_the_output_is_deterministic():
    assert render(build_notebook(_solution_notebook())) == render(build_notebook(_solution_notebook()))


def test_graded_cells_are_the_cells_that_call_a_checker():
    nb = _solution_notebook()
    nb.cells.append(v4.new_code_cell("# checks.check_null_space(n) is only mentioned here", id="comment"))
    assert graded_cells(nb) == [(3, 2, "check_horizon_seconds")]
    assert checker_name(nb.cells[0]) is None


def test_build_writes_checks_and_removes_stale_exercises(tmp_path):
    solutions, exercises = tmp_path / "solutions", tmp_path / "exercises"
    solutions.mkdir()
    nbformat.write(_solution_notebook(), solutions / "07_example.ipynb")
    report = build(solutions, exercises)
    assert [p.name for p in report.written] == ["07_example.ipynb"]
    assert report.dirty_solutions == [solutions / "07_example.ipynb"]  # the fixture has outputs
    assert build(solutions, exercises, check=True).written == []
    (exercises / "07_example.ipynb").write_text("{}")  # edited by hand
    (exercises / "08_orphan.ipynb").write_text("{}")  # its solution was removed
    check = build(solutions, exercises, check=True)
    assert [p.name for p in check.written] == ["07_example.ipynb"] and [p.name for p in check.stale] == [
        "08_orphan.ipynb"
    ]
    assert not check.ok
    build(solutions, exercises)
    assert sorted(p.name for p in exercises.iterdir()) == ["07_example.ipynb"]


def test_the_command_line_build_check_fails_when_out_of_date(tmp_path, capsys):
    solutions, exercises = tmp_path / "solutions", tmp_path / "exercises"
    solutions.mkdir()
    nbformat.write(build_notebook(_solution_notebook()), solutions / "07_example.ipynb")  # clean, no outputs
    arguments = ["build", "--solutions", str(solutions), "--exercises", str(exercises)]
    assert main(arguments + ["--check"]) == 1
    assert main(arguments) == 0
    assert main(arguments + ["--check"]) == 0
    assert "up to date" in capsys.readouterr().out
    assert main(["build", "--solutions", str(tmp_path / "missing")]) == 2


def test_the_command_line_clean_strips_outputs(tmp_path):
    path = tmp_path / "nb.ipynb"
    nbformat.write(_solution_notebook(), path)
    assert main(["clean", str(path)]) == 0
    assert has_outputs(nbformat.read(path, as_version=4)) == []


def test_exercises_are_up_to_date_with_solutions():
    report = build(ROOT / "solutions", ROOT / "exercises", check=True)
    assert report.ok, (
        f"out of date: {report.written}, stale: {report.stale}, solutions with outputs: "
        f"{report.dirty_solutions}; run `python -m trikaya_lite.course build`"
    )


def test_build_counts_the_graded_exercises(capsys):
    """Issue 20 §4: the course has at least 34 graded exercises, and `build` says how many."""
    report = build(ROOT / "solutions", ROOT / "exercises", check=True)
    assert sum(report.graded.values()) >= 34 and len(report.graded) == 10
    assert (
        main(["build", "--check", "--solutions", str(ROOT / "solutions"), "--exercises", str(ROOT / "exercises")]) == 0
    )
    assert f"{sum(report.graded.values())} graded exercises in 10 practice notebooks" in capsys.readouterr().out
