"""Student versions of a practice notebook for the grading tests: answers put in, graded cells rewritten."""

from __future__ import annotations

import nbformat


def practice_variant(source, functions: dict | None = None, extra: str | None = None, graded=None):
    """The notebook at ``source`` with each ``def name(`` cell replaced by ``functions[name]``, every graded cell
    rewritten by ``graded(cell_source)``, and a code cell ``extra`` inserted after the set-up cell."""
    nb = nbformat.read(source, as_version=4)
    code = [cell for cell in nb.cells if cell.cell_type == "code"]
    for cell in code:
        for function, text in (functions or {}).items():
            if cell.source.startswith(f"def {function}("):
                cell.source = text
        if graded is not None and "checks.check_" in cell.source:
            cell.source = graded(cell.source)
    if extra is not None:
        nb.cells.insert(nb.cells.index(code[0]) + 1, nbformat.v4.new_code_cell(extra))
    return nb
