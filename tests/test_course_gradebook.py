"""Issue 37 item 7: the instructor's gradebook grades a generated class of 12 students into one CSV.

Every student hands in practice 01 (the smallest): right, wrong, blank, half done, crashing, looping, corrupt,
faking, forging, in a subfolder, under another name, or nothing. One command grades them all in parallel; each
crash and hang stays that student's rows.
"""

from __future__ import annotations

import csv
import time

import nbformat
import pytest
from course_notebooks import ROOT
from grading_notebooks import practice_variant

from trikaya_lite.course.__main__ import main

NAME = "01_returns_bellman.ipynb"
EXERCISE, SOLUTION = ROOT / "exercises" / NAME, ROOT / "solutions" / NAME
WRONG_HORIZON = "def horizon_seconds(gamma, dt):\n    return dt / (1 - gamma) + 0.1"
LOOPING_BACKUP = "def bellman_backup(Q, P, R, policy, gamma):\n    while True:\n        pass"
TIMEOUT = 90  # seconds per notebook: a looping student costs this much, the others finish well within it


@pytest.fixture(scope="module")
def graded_class(tmp_path_factory):
    root = tmp_path_factory.mktemp("class")
    submissions = root / "submissions"
    forge = (
        "import os, signal\nopen(os.environ.get('TRIKAYA_GRADE_REPORT', '/dev/null'), 'w').write('{}')\n"
        "os.kill(os.getppid(), signal.SIGKILL)"
    )
    students = {
        "ada": practice_variant(SOLUTION),
        "ben": practice_variant(SOLUTION),
        "cleo": practice_variant(SOLUTION, functions={"horizon_seconds": WRONG_HORIZON}),
        "dev": practice_variant(EXERCISE),
        "eve": practice_variant(EXERCISE, graded=lambda s: f"if False:\n    {s.strip()}"),
        "finn": practice_variant(SOLUTION, extra="import os\nos._exit(1)"),
        "gia": practice_variant(SOLUTION, functions={"bellman_backup": LOOPING_BACKUP}),
        "hal": None,  # corrupt
        "ivy": practice_variant(SOLUTION, extra=forge),
        "jon": "subfolder",
        "kai": "renamed",
        "lea": "nothing",
    }
    for student, nb in students.items():
        folder = submissions / student
        folder.mkdir(parents=True)
        if nb is None:
            (folder / NAME).write_text('{"cells": [ not json')
        elif nb == "subfolder":
            (folder / "week1").mkdir()
            nbformat.write(practice_variant(SOLUTION), folder / "week1" / NAME)
        elif nb == "renamed":  # a copy of the exercise, renamed: its metadata names the assignment
            renamed = practice_variant(SOLUTION)
            renamed.metadata["trikaya"] = nbformat.read(EXERCISE, as_version=4).metadata["trikaya"]
            nbformat.write(renamed, folder / "my practice 01.ipynb")
        elif nb == "nothing":
            (folder / "notes.txt").write_text("I will hand it in next week")
        else:
            nbformat.write(nb, folder / NAME)
    gradebook = root / "grades.csv"
    start = time.perf_counter()
    code = main(["grade", str(submissions), "--gradebook", str(gradebook), "--jobs", "4", "--timeout", str(TIMEOUT)])
    seconds = time.perf_counter() - start
    with open(gradebook, newline="") as handle:
        rows = list(csv.DictReader(handle))
    with open(root / "grades_summary.csv", newline="") as handle:
        summary = {row["student"]: row for row in csv.DictReader(handle)}
    return code, rows, summary, seconds


def _results(rows, student):
    return [row["result"] for row in rows if row["student"] == student]


def test_the_gradebook_has_a_row_per_student_notebook_and_exercise(graded_class):
    code, rows, summary, _ = graded_class
    assert code == 0
    assert sorted({row["student"] for row in rows}) == sorted(summary) and len(summary) == 12
    assert list(rows[0]) == ["student", "notebook", "assignment", "exercise", "title", "checker", "result", "reason"]
    assert {row["assignment"] for row in rows} == {NAME}
    for student in ("ada", "ben", "jon", "kai"):
        assert _results(rows, student) == ["passed"] * 3, student
        assert summary[student]["passed"] == "3" and summary[student]["exercises"] == "3"
    assert [row["notebook"] for row in rows if row["student"] == "kai"] == ["my practice 01.ipynb"] * 3
    assert [row["notebook"] for row in rows if row["student"] == "jon"] == [NAME] * 3  # in week1/


def test_wrong_blank_and_faked_answers_fail_with_their_reason(graded_class):
    _, rows, summary, _ = graded_class
    cleo = [row for row in rows if row["student"] == "cleo"]
    assert [r["result"] for r in cleo] == ["passed", "passed", "failed"]
    assert cleo[2]["reason"] == "expected 0.4, got 0.5; differs by 0.1" and cleo[2]["exercise"] == "3"
    dev = [row for row in rows if row["student"] == "dev"]
    assert [r["result"] for r in dev] == ["failed"] * 3 and all("not implemented yet" in r["reason"] for r in dev)
    assert _results(rows, "eve") == ["failed"] * 3
    assert _results(rows, "ivy") == ["failed"] * 3 and all(
        "exit status" in r["reason"] for r in rows if r["student"] == "ivy"
    )
    assert summary["dev"]["passed"] == "0" and summary["cleo"]["percent"] == "66.7"


def test_a_crash_a_hang_a_corrupt_file_and_a_missing_notebook_are_rows(graded_class):
    _, rows, summary, seconds = graded_class
    finn = [row for row in rows if row["student"] == "finn"]
    assert [r["result"] for r in finn] == ["not run"] * 3 and "kernel died" in finn[0]["reason"]
    gia = [row for row in rows if row["student"] == "gia"]
    assert [r["result"] for r in gia] == ["passed", "timed out", "not run"], gia
    assert gia[1]["reason"] == f"the notebook's {TIMEOUT} s (--timeout) ran out while this cell ran"
    assert gia[2]["reason"] == "not reached: grading stopped at cell 4 (timed out)"
    hal = [row for row in rows if row["student"] == "hal"]
    assert [r["result"] for r in hal] == ["unreadable"] * 3 and "is not a readable notebook" in hal[0]["reason"]
    lea = [row for row in rows if row["student"] == "lea"]
    assert [r["result"] for r in lea] == ["missing"] * 3 and lea[0]["notebook"] == NAME
    assert summary["lea"]["notebooks"] == "1" and summary["lea"]["passed"] == "0"
    # the looping student cost its own timeout, not everyone's: 12 notebooks on 4 jobs
    assert seconds < 12 * TIMEOUT / 2, seconds


def test_a_gradebook_needs_a_folder_and_a_writable_file(tmp_path, capsys):
    assert main(["grade", str(tmp_path / "none"), "--gradebook", str(tmp_path / "g.csv")]) == 2
    assert "none" in capsys.readouterr().err
    (tmp_path / "empty").mkdir()
    assert main(["grade", str(tmp_path / "empty"), "--gradebook", str(tmp_path / "g.csv")]) == 2
    assert "has no student folders" in capsys.readouterr().err
    assert main(["grade", str(tmp_path / "empty"), "--gradebook", str(tmp_path)]) == 2
    assert "it is a folder" in capsys.readouterr().err
    assert main(["grade", str(tmp_path / "empty")]) == 2
    assert "add --gradebook" in capsys.readouterr().err
    assert (
        main(
            [
                "grade",
                str(tmp_path / "empty"),
                "--gradebook",
                str(tmp_path / "g.csv"),
                "--assignments",
                str(tmp_path / "nowhere"),
            ]
        )
        == 2
    )
    assert "no folder of assignments at" in capsys.readouterr().err
    assert main(["grade", "x.ipynb", "--jobs", "2"]) == 2
    assert "needs --gradebook" in capsys.readouterr().err
