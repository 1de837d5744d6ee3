"""Issue 37 item 8: nbgrader's own generate_assignment and autograde score the exported practice notebook 01.

Skipped when nbgrader is not installed (it is listed in environment.txt; its install adds alembic, Mako,
RapidFuzz, SQLAlchemy and notebook and changes no other package).
"""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys

import nbformat
import pytest
from course_notebooks import ROOT

from trikaya_lite.course.__main__ import main

pytestmark = pytest.mark.skipif(
    importlib.util.find_spec("nbgrader") is None,
    reason="nbgrader is not installed (pip install nbgrader; see environment.txt)",
)
ASSIGNMENT = "01_returns_bellman"


def _nbgrader(course, *args):
    env = {
        **os.environ,
        "PYTHONPATH": str(ROOT),
        "TRIKAYA_TEST_MODE": "1",
        "MPLBACKEND": "Agg",
        "PATH": os.pathsep.join([os.path.dirname(sys.executable), os.environ.get("PATH", "")]),
    }  # its `alembic`
    done = subprocess.run(
        [sys.executable, "-m", "nbgrader", *args, "--force"],
        cwd=course,
        env=env,
        capture_output=True,
        text=True,
        timeout=900,
        check=False,
    )
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    return done


def test_the_export_is_an_nbgrader_source_assignment(tmp_path):
    assert main(["build", "--solutions", str(ROOT / "solutions"), "--nbgrader", str(tmp_path)]) == 0
    source = nbformat.read(tmp_path / "source" / ASSIGNMENT / f"{ASSIGNMENT}.ipynb", as_version=4)
    kinds = [
        (c.metadata["nbgrader"]["solution"], c.metadata["nbgrader"]["grade"], c.metadata["nbgrader"].get("points"))
        for c in source.cells
        if "nbgrader" in c.metadata
    ]
    assert kinds == [(True, False, None), (False, True, 1)] * 3
    tests = [c for c in source.cells if c.metadata.get("nbgrader", {}).get("grade")]
    assert all(c.source.startswith("checks.check_") and "### BEGIN HIDDEN TESTS" in c.source for c in tests)
    assert (tmp_path / "nbgrader_config.py").is_file()
    assert len(list((tmp_path / "source").iterdir())) == len(list((ROOT / "solutions").glob("[0-9][0-9]_*.ipynb")))


def test_nbgrader_autogrades_a_solved_a_blank_and_a_faked_submission(tmp_path):
    course = tmp_path / "course"
    assert main(["build", "--solutions", str(ROOT / "solutions"), "--nbgrader", str(course)]) == 0
    _nbgrader(course, "generate_assignment", ASSIGNMENT)
    release = nbformat.read(course / "release" / ASSIGNMENT / f"{ASSIGNMENT}.ipynb", as_version=4)
    text = nbformat.writes(release)
    assert "BEGIN SOLUTION" not in text and "HIDDEN TESTS" not in text and "raise NotImplementedError()" in text
    source = nbformat.read(course / "source" / ASSIGNMENT / f"{ASSIGNMENT}.ipynb", as_version=4)
    solutions = {
        c.metadata["nbgrader"]["grade_id"]: c.source
        for c in source.cells
        if c.metadata.get("nbgrader", {}).get("solution")
    }
    submissions = {
        "solved": nbformat.from_dict(release),
        "blank": nbformat.from_dict(release),
        "faker": nbformat.from_dict(release),
    }
    for cell in submissions["solved"].cells:
        if cell.metadata.get("nbgrader", {}).get("solution"):
            cell.source = solutions[cell.metadata["nbgrader"]["grade_id"]]
    for cell in submissions["faker"].cells:  # a blank notebook whose test cells never call the checker
        if cell.metadata.get("nbgrader", {}).get("grade"):
            cell.source = f"if False:\n    {cell.source.strip()}"
    for student, nb in submissions.items():
        folder = course / "submitted" / student / ASSIGNMENT
        folder.mkdir(parents=True)
        nbformat.write(nb, folder / f"{ASSIGNMENT}.ipynb")
    _nbgrader(course, "autograde", ASSIGNMENT)
    from nbgrader.api import Gradebook

    with Gradebook(f"sqlite:///{course / 'gradebook.db'}") as gradebook:
        scores = {
            student: (
                gradebook.find_submission(ASSIGNMENT, student).score,
                gradebook.find_submission(ASSIGNMENT, student).max_score,
            )
            for student in submissions
        }
    assert scores == {"solved": (3.0, 3.0), "blank": (0.0, 3.0), "faker": (0.0, 3.0)}, scores
