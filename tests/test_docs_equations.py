"""docs/equations.md names functions that exist: a renamed or removed function fails here, not in a reader's hands."""

import importlib
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
TABLE = ROOT / "docs" / "equations.md"
_NAME = re.compile(r"`([A-Za-z_]\w*(?:\.[A-Za-z_]\w*)+)`")
_TEST = re.compile(r"`(tests/[\w/]+\.py)(?:::(\w+))?`")


def _resolve(dotted: str, row_modules: list[str]):
    """``dotted`` under trikaya_lite, or under a module named earlier in the same row (``Atacom.step_batch``)."""
    for base in ["trikaya_lite", *row_modules]:
        parts = f"{base}.{dotted}".split(".")
        for cut in range(len(parts), 0, -1):  # the longest importable module prefix, then attributes
            try:
                obj = importlib.import_module(".".join(parts[:cut]))
            except ImportError:
                continue
            try:
                for attribute in parts[cut:]:
                    obj = getattr(obj, attribute)
                return obj
            except AttributeError:
                break
    return None


def _rows():
    for line in TABLE.read_text().splitlines():
        cells = line.split("|")
        if len(cells) > 4 and not set(line) <= set("|-: ") and "the function" not in line:
            yield cells[1].strip(), [m for cell in cells[3:5] for m in _NAME.findall(cell)]


@pytest.mark.parametrize("equation,names", list(_rows()), ids=lambda x: x if isinstance(x, str) else "")
def test_every_function_the_equation_table_names_exists(equation, names):
    assert names, f"the row of {equation} names no function"
    modules, missing = [], []
    for name in names:
        found = _resolve(name, modules)
        if found is None:
            missing.append(name)
        elif hasattr(found, "__module__") or hasattr(found, "__file__"):
            module = getattr(found, "__module__", None) or found.__name__
            modules.append(module if not hasattr(found, "__file__") else found.__name__)
    assert not missing, f"docs/equations.md, {equation}: no such function {missing}"


def test_every_test_the_equation_table_cites_exists():
    """The last column names the tests that hold two paths equal: each file (and test function) is there."""
    cited = [
        match
        for line in TABLE.read_text().splitlines()
        if line.count("|") >= 6
        for match in _TEST.findall(line.split("|")[5])
    ]
    assert len(cited) > 10
    for path, name in cited:
        assert (ROOT / path).is_file(), f"docs/equations.md cites {path}, which does not exist"
        assert not name or f"def {name}(" in (ROOT / path).read_text(), f"{path} has no test {name}"
