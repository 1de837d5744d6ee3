"""Issue 37 item 6: `pytest --nbval-lax exercises/NN.ipynb` shows grade's one-line "why:" per exercise.

nbval alone printed each failure as a coloured traceback through the checker's own source (its hint list, its
formula) under "Notebook cell execution failed". `exercises/conftest.py` loads the grading plugin, which reports
the exercise instead.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys

import nbformat
from course_notebooks import ROOT

from trikaya_lite.course.grade import format_report, grade

NAME = "01_returns_bellman.ipynb"


def test_pytest_on_a_practice_notebook_reports_exercises_like_grade(tmp_path):
    folder = tmp_path / "exercises"
    folder.mkdir()
    shutil.copy(ROOT / "exercises" / "conftest.py", folder / "conftest.py")
    nb = nbformat.read(ROOT / "solutions" / NAME, as_version=4)
    cell = next(c for c in nb.cells if c.cell_type == "code" and c.source.startswith("def horizon_seconds"))
    cell.source = "def horizon_seconds(gamma, dt):\n    return dt / (1 - gamma) + 0.1"
    nbformat.write(nb, folder / NAME)
    env = {**os.environ, "PYTHONPATH": str(ROOT), "TRIKAYA_TEST_MODE": "1"}
    done = subprocess.run(
        [sys.executable, "-m", "pytest", "--nbval-lax", "-p", "no:cacheprovider", "--color=yes", f"exercises/{NAME}"],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )
    out = done.stdout
    assert done.returncode == 1, out + done.stderr
    assert "Exercise 3 \u00b7 the effective horizon in seconds: FAILED" in out
    assert "Notebook cell execution failed" not in out and "Traceback" not in out
    assert "_expect(" not in out and "hints = [" not in out  # no line of the checker's source
    assert "2 of 3 exercises passed." in out
    why = [line.strip() for line in format_report(grade(folder / NAME)).splitlines() if "why:" in line]
    assert why == ["why: expected 0.4, got 0.5; differs by 0.1"]
    assert out.count(why[0]) == 2  # under the failure and in the table
