"""The committed notebooks: no outputs, stated time budgets, 2-4 graded exercises, exercises failing exactly when graded."""

from __future__ import annotations

import os
import re

import pytest
from nbclient import NotebookClient

from course_notebooks import EXERCISES, LECTURES, ROOT, SOLUTIONS, code_cells, read
from trikaya_lite.course.build import graded_cells, has_outputs, has_solution

ALL_NOTEBOOKS = LECTURES + SOLUTIONS + EXERCISES
BUDGET = re.compile(r"\*\*Time budget\*\*.*?(\d+(\.\d+)?)\s*s\b.*test mode", re.IGNORECASE | re.DOTALL)


@pytest.mark.parametrize("path", ALL_NOTEBOOKS, ids=[str(p.relative_to(ROOT)) for p in ALL_NOTEBOOKS])
def test_notebooks_are_committed_without_outputs(path):
    assert has_outputs(read(path)) == [], f"run `python -m trikaya_lite.course clean {path.relative_to(ROOT)}`"


@pytest.mark.parametrize("path", LECTURES + SOLUTIONS, ids=[str(p.relative_to(ROOT)) for p in LECTURES + SOLUTIONS])
def test_the_first_cell_states_the_measured_time_budget(path):
    first = read(path).cells[0]
    assert first.cell_type == "markdown" and BUDGET.search(first.source), (
        "the first cell must state the measured time budget, classroom and test mode, in seconds"
    )


def test_the_lecture_notebooks_are_there():
    names = {p.name[:2] for p in LECTURES}
    assert {"00", "01", "02", "03", "04", "05"} <= names


@pytest.mark.parametrize("path", SOLUTIONS, ids=[p.name for p in SOLUTIONS])
def test_each_practice_notebook_has_two_to_four_graded_exercises(path):
    nb = read(path)
    graded = graded_cells(nb)
    assert 2 <= len(graded) <= 4
    cells = code_cells(nb)
    for _, code_index, checker in graded:
        assert has_solution(cells[code_index - 1]), f"{checker}: the cell before a graded cell must hold the solution"


@pytest.mark.slow
@pytest.mark.parametrize("path", EXERCISES, ids=[p.name for p in EXERCISES])
def test_an_exercise_notebook_fails_exactly_at_its_graded_cells(path):
    nb = read(path)
    env = {**os.environ, "TRIKAYA_TEST_MODE": "1", "MPLBACKEND": "Agg"}
    previous = os.environ.copy()
    os.environ.update(env)  # the kernel inherits this process's environment
    try:
        NotebookClient(
            nb,
            timeout=120,
            allow_errors=True,
            kernel_name="python3",
            resources={"metadata": {"path": str(path.parent)}},
        ).execute()
    finally:
        os.environ.clear()
        os.environ.update(previous)
    failed = {i for i, cell in enumerate(code_cells(nb)) if any(o.output_type == "error" for o in cell.outputs)}
    graded = {code_index for _, code_index, _ in graded_cells(nb)}
    assert failed == graded, f"failed cells {sorted(failed)}, graded cells {sorted(graded)}"
    for i in graded:
        error = next(o for o in code_cells(nb)[i].outputs if o.output_type == "error")
        assert error.ename == "AssertionError" and "not implemented yet" in error.evalue


WIDGET_NOTEBOOK = (
    ROOT / "notebooks" / "09_does_the_manifold_make_tickets.ipynb"
)  # trains nothing: cheap in classroom mode
CELL_TIMEOUT_S = 120  # a stalled widget cell fails here (nbclient's CellTimeoutError) instead of waiting forever


@pytest.mark.slow
def test_a_widget_notebook_executes_headless_within_a_hard_timeout():
    """Issue 20, section 1: 09 stalled at its slider cell under `jupyter nbconvert --execute` in classroom mode, and
    with store_widget_state=False crashed with a KeyError in nbclient/output_widget.py (nbclient's mimic of an
    Output widget). Executed through nbclient, in classroom mode, with that setting and a per-cell timeout, every
    cell finishes and the slider cell shows its figure as a plain output."""
    nb = read(WIDGET_NOTEBOOK)
    previous = os.environ.copy()
    os.environ.pop("TRIKAYA_TEST_MODE", None)  # classroom mode: the kernel inherits this environment
    os.environ["MPLBACKEND"] = "Agg"
    try:
        NotebookClient(
            nb,
            timeout=CELL_TIMEOUT_S,
            startup_timeout=CELL_TIMEOUT_S,
            kernel_name="python3",
            store_widget_state=False,
            resources={"metadata": {"path": str(WIDGET_NOTEBOOK.parent)}},
        ).execute()
    finally:
        os.environ.clear()
        os.environ.update(previous)
    sliders = [cell for cell in code_cells(nb) if "interact(" in cell.source and "import" not in cell.source]
    assert sliders, "the widget notebook has no interact cell"
    for cell in sliders:
        kinds = [output.output_type for output in cell.outputs]
        assert "error" not in kinds
        assert any("image/png" in output.get("data", {}) for output in cell.outputs), kinds
        assert any("application/vnd.jupyter.widget-view+json" in output.get("data", {}) for output in cell.outputs)
