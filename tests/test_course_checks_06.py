"""The graders of practice 06: they accept the solution, reject the stub and the mutants, and agree with the pipeline."""

from __future__ import annotations

import numpy as np
import pytest

from course_notebooks import ROOT, exercises_of, namespace_of, solution_lines
from mutants import m06_circular_track
from trikaya_lite import pretrained
from trikaya_lite.course import checks, studies

SOLUTION = ROOT / "solutions" / "06_trikaya_circular_track.ipynb"
EXERCISE = ROOT / "exercises" / "06_trikaya_circular_track.ipynb"
CHECKERS = ("check_relative_speed_up", "check_parameter_reduction", "check_read_box_plot")
TASKS = ("circular_track", "planar_hit", "planar_defend", "iiwa_hit")
MUTANTS = [(name, mutant) for name, found in m06_circular_track.MUTANTS.items() for mutant in found]


@pytest.fixture(scope="module")
def solved() -> dict:
    return namespace_of(SOLUTION)


def _graded(checker: str) -> str:
    return next(graded for name, _, graded in exercises_of(SOLUTION) if name == checker)


def test_the_practice_notebook_grades_each_exercise_once():
    assert sorted(name for name, _, _ in exercises_of(SOLUTION)) == sorted(CHECKERS)


@pytest.mark.parametrize("checker", CHECKERS)
def test_the_checker_accepts_the_solution(checker, solved, capsys):
    exec(_graded(checker), dict(solved))
    assert "passed" in capsys.readouterr().out


@pytest.mark.parametrize("checker", CHECKERS)
def test_the_checker_rejects_the_blank_stub(checker):
    with pytest.raises(AssertionError, match="not implemented yet"):
        exec(_graded(checker), namespace_of(EXERCISE))


@pytest.mark.parametrize("checker, mutant", MUTANTS, ids=[f"{c}-{m.__name__}" for c, m in MUTANTS])
def test_the_checker_rejects_the_mutant_with_a_hint(checker, mutant):
    with pytest.raises(AssertionError) as failure:
        checks.CHECKERS[checker](mutant)
    message = str(failure.value)
    assert f"{checker.removeprefix('check_')}(" in message and "expected" in message and "got" in message
    assert "hint:" in message, "every mutant is a known mistake: its message says what went wrong"
    assert not [line for line in solution_lines(SOLUTION) if line in message]


@pytest.mark.parametrize("checker", CHECKERS)
def test_each_checker_has_at_least_two_mutants(checker):
    assert len(m06_circular_track.MUTANTS[checker]) >= 2


@pytest.mark.parametrize("task", TASKS)
def test_the_speed_up_and_reduction_are_the_pipelines(task, solved):
    """The definitions the checkers grade are those of the pipeline's summary (report.write_report)."""
    logs, summary = pretrained.load_logs(task), pretrained.load_summary(task)
    full = pretrained.load_agent(task, "full")
    for branch in studies.BRANCHES:
        row = summary["branches"][branch]
        assert solved["relative_speed_up"](logs, branch) == pytest.approx(row["relative_speed_up_percent"], abs=1e-9)
        assert solved["parameter_reduction"](full, pretrained.load_agent(task, branch)) == pytest.approx(
            row["parameter_reduction_percent"], abs=1e-9
        )


@pytest.mark.parametrize("task", TASKS)
def test_the_box_reading_is_the_studies_reading(task, solved):
    final = studies.final_values(pretrained.load_logs(task))
    best, gap, apart = solved["read_box_plot"](final)
    c = studies.compare(final)
    assert np.median(final[best]) == max(np.median(v) for v in final.values())
    assert gap == pytest.approx(c["gap"]) and apart == c["exceeds_iqr"]


def test_a_speed_up_that_ignores_the_branch_fails_on_the_hand_made_logs():
    with pytest.raises(AssertionError, match=r"relative_speed_up\(logs=<hand-made logs>, branch='ticket'\)"):
        checks.check_relative_speed_up(lambda logs, branch: 0.0)


def test_a_box_reading_must_be_a_triple():
    with pytest.raises(AssertionError, match="expected a tuple"):
        checks.check_read_box_plot(lambda values: "ticket")


def test_a_box_reading_must_answer_true_or_false():
    def as_text(values):
        best, gap, apart = m06_circular_track._answer(values)
        return best, gap, "yes" if apart else "no"

    with pytest.raises(AssertionError, match="True or False"):
        checks.check_read_box_plot(as_text)
