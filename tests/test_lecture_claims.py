"""A lecture's text never states a number its own run can contradict.

A number in a lecture's markdown is one of:
- a reference (Eq. 3.45, Table 5.1, Algorithm 4.4 lines 9–24, section 6, notebook 04, a list or heading number);
- inside math (``$...$``) or code (`` `...` ``);
- an input the notebook itself sets: a numeric literal of one of its code cells (``budget(test=2, classroom=10)``);
- declared in ``notebooks/quoted_numbers.yaml`` with its source: ``thesis`` (a figure quoted from the thesis, fixed
  text), ``value`` (a Python expression evaluated here, which must equal the number: a package setting the text
  describes, so the text cannot outlive a change of the setting) or ``convention`` (a fixed definition, e.g. a 95 % CI).

Anything else is a measured number typed into prose, which goes stale the day the code or the data change:
such numbers are rendered from the run (``display(Markdown(...))``) or read from the shipped data. The first
cell's time budgets are checked against the recorded measurements in ``docs/notebook_times.json``
(``benchmarks/notebook_times.py``).
"""
from __future__ import annotations

import ast
import importlib
import inspect
import json
import re

import pytest
import yaml

from course_notebooks import LECTURES, ROOT, read

DECLARED = yaml.safe_load((ROOT / "notebooks" / "quoted_numbers.yaml").read_text()) or {}
TIMES = json.loads((ROOT / "docs" / "notebook_times.json").read_text())

_REFERENCE = re.compile(
    r"(?:§|\b(?:Eqs?\.|Equations?|Tables?|Tabs?\.|Algorithms?|Alg\.|Sections?|sections?|Figs?\.|Figures?|Chapters?|"
    r"Ch\.|[Ll]ines?|[Nn]otebooks?|Definitions?|Hyp\.|Hypothes[ie]s|[Pp]ractice|[Rr]ounds?|[Ee]xercises?|"
    r"[Ss]tep|[Ee]poch|[Ee]pochs))\s*"
    r"(?:\d+(?:\.\d+)*[a-z]?(?:\s*(?:[–/-]|,|and|to|or)\s*)?)+")
_NUMBER = re.compile(r"(?<![\w.\-])[−+-]?(\d{1,3}(?:,\d{3})+|\d+(?:\.\d+)?)(?![\w.]\d)")
_BUDGET = re.compile(r"about\s+([\d,]+)\s*s\s+in\s+(classroom|test)\s+mode")
_CELL_BUDGET = re.compile(r"takes about\s+([\d,]+)\s*s\b")   # "The next cell takes about 90 s …"


def _literals(source: str) -> set[float]:
    source = "\n".join(line for line in source.splitlines() if not line.lstrip().startswith(("%", "!")))
    try:
        tree = ast.parse(source)
    except SyntaxError:
        return set()
    return {float(node.value) for node in ast.walk(tree)
            if isinstance(node, ast.Constant) and type(node.value) in (int, float)}


def _prose(markdown: str) -> str:
    """The markdown without math, code, references, headings' and lists' numbers, links and notebook names."""
    text = re.sub(r"\n>\s?", "\n", markdown)                               # blockquotes read as their text
    text = re.sub(r"\$\$.*?\$\$", " ", text, flags=re.S)
    text = re.sub(r"\$[^$]*\$", " ", text)
    text = re.sub(r"`[^`]*`", " ", text)
    text = re.sub(r"\]\([^)]*\)", "]", text)
    text = re.sub(r"\b\d\d_[A-Za-z_]+", " ", text)
    text = re.sub(r"(?m)^\|\s*\d\d\s*\|", "|", text)                    # the course map's notebook column
    text = re.sub(r"(?m)^\s*#+\s*\d+(?:\.|\s·)", " ", text)
    text = re.sub(r"(?m)^\s*>?\s*\d+\.\s", " ", text)
    text = re.sub(r"(?<=[;:.]\s)\d+\.\s(?=\*\*|[A-Za-z])", " ", text)   # inline enumerations "…; 2. the actor"
    text = re.sub(r"\*\*Time budget\*\*\s*\([^)]*\)", " ", text)   # the machine the budget was measured on
    text = _BUDGET.sub(" ", text)
    text = _CELL_BUDGET.sub(" ", text)
    return _REFERENCE.sub(" ", text)


def _value(number: str) -> float:
    return float(number.replace(",", ""))


def undeclared_numbers(path) -> list[str]:
    nb = read(path)
    inputs = set().union(*(_literals(cell.source) for cell in nb.cells if cell.cell_type == "code"))
    declared = {_value(str(k)) for k in (DECLARED.get(path.stem) or {})}
    found = []
    for index, cell in enumerate(nb.cells):
        if cell.cell_type != "markdown":
            continue
        prose = _prose(cell.source)
        for match in _NUMBER.finditer(prose):
            value = _value(match.group(1))
            percent = prose[match.end():match.end() + 2].strip().startswith("%")
            if value in (0, 1) or value in inputs or value in declared or (percent and value / 100 in inputs):
                continue
            context = " ".join(prose[max(0, match.start() - 60):match.end() + 25].split())
            found.append(f"cell {index}: {match.group(1)!r} in '…{context}…'")
    return found


@pytest.mark.parametrize("path", LECTURES, ids=lambda p: p.stem)
def test_no_lecture_types_a_measured_number_into_its_prose(path):
    found = undeclared_numbers(path)
    assert not found, (f"{path.name} states numbers that neither its code sets nor notebooks/quoted_numbers.yaml "
                       "declares; render measured ones from the run (display(Markdown(...))):\n  " + "\n  ".join(found))


def _evaluate(expression: str):
    """``"package.module: expression"``, evaluated with the module's names (and ``inspect``) in scope."""
    module_name, _, rest = expression.partition(":")
    scope = dict(vars(importlib.import_module(module_name.strip())), inspect=inspect)
    return eval(rest.strip(), scope)  # noqa: S307 — the project's own YAML, expressions over its own modules


@pytest.mark.parametrize("notebook,number,entry", [
    (stem, number, entry) for stem, entries in DECLARED.items() for number, entry in (entries or {}).items()],
    ids=lambda x: str(x)[:40] if not isinstance(x, dict) else "")
def test_each_declared_number_has_a_source_and_values_still_hold(notebook, number, entry):
    assert (ROOT / "notebooks" / f"{notebook}.ipynb").exists(), f"quoted_numbers.yaml names no notebook {notebook}"
    kinds = {"thesis", "value", "convention"} & set(entry)
    assert len(kinds) == 1, f"{notebook} {number}: give exactly one of thesis/value/convention, got {sorted(entry)}"
    if "value" in entry:
        got = float(_evaluate(entry["value"]))
        assert got == pytest.approx(_value(str(number)), rel=float(entry.get("rel", 0))), (
            f"{notebook} says {number}, but {entry['value']} is now {got}: update the text")
    else:
        assert str(entry[kinds.pop()]).strip(), f"{notebook} {number}: say where the number comes from"


def test_a_declared_number_is_still_used_by_its_lecture():
    unused = []
    for stem, entries in DECLARED.items():
        prose = " ".join(_prose(cell.source) for cell in read(ROOT / "notebooks" / f"{stem}.ipynb").cells
                         if cell.cell_type == "markdown")
        values = {_value(m.group(1)) for m in _NUMBER.finditer(prose)}
        unused += [f"{stem}: {number}" for number in (entries or {}) if _value(str(number)) not in values]
    assert not unused, "declared in quoted_numbers.yaml but no longer in the lecture: " + ", ".join(unused)


@pytest.mark.parametrize("path", LECTURES, ids=lambda p: p.stem)
def test_the_stated_budget_covers_the_recorded_measurement(path):
    first = re.sub(r"\n>\s?", "\n", read(path).cells[0].source)         # a budget may wrap inside the blockquote
    stated = {mode: _value(seconds) for seconds, mode in _BUDGET.findall(first)}
    assert set(stated) == {"classroom", "test"}, (
        f"{path.name}: the first cell must say 'about N s in classroom mode' and 'about M s in test mode'")
    recorded = TIMES.get(path.stem, {})
    assert "classroom" in recorded, f"{path.name}: no classroom time in docs/notebook_times.json; run " \
                                    f"python benchmarks/notebook_times.py {path.name[:2]} --out docs/notebook_times.json"
    for mode, figures in recorded.items():
        assert stated[mode] >= figures["seconds"], (
            f"{path.name} states about {stated[mode]:.0f} s in {mode} mode, measured {figures['seconds']} s "
            f"(load {figures['load_before']}, commit {figures['commit']})")


@pytest.mark.parametrize("path", LECTURES, ids=lambda p: p.stem)
def test_a_cell_longer_than_a_minute_says_so_above_itself(path):
    """A recorded cell of more than 60 s (classroom mode) has, in the markdown right above it, "takes about N s"
    with N at least the measured time, and a quick path (the shipped run, or a smaller run)."""
    cells = read(path).cells
    by_id = {cell.get("id"): index for index, cell in enumerate(cells)}
    for cell_id, seconds in TIMES.get(path.stem, {}).get("classroom", {}).get("long_cells", {}).items():
        assert cell_id in by_id, f"{path.name}: recorded long cell {cell_id!r} is gone; re-measure the notebook"
        above = cells[by_id[cell_id] - 1]
        stated = _CELL_BUDGET.search(above.source) if above.cell_type == "markdown" else None
        assert stated, f"{path.name}: the markdown above cell {cell_id} ({seconds:.0f} s) must say 'takes about N s'"
        assert _value(stated.group(1)) >= seconds, (
            f"{path.name}: above cell {cell_id} it says {stated.group(0)!r}, measured {seconds:.0f} s")
        assert "quick" in above.source.lower(), f"{path.name}: above cell {cell_id}: offer a quick path"


def test_the_scan_finds_a_typed_measurement():
    """The scan is not vacuous: a sentence quoting a measured J is caught, its reference numbers are not."""
    prose = _prose("After Algorithm 4.4, lines 9–24 (Eq. 3.60, Table 5.1), the ticket reached J = 55.8 and 72 % "
                   "of its units were active in section 6.\n## 4. Heading\n1. first item")
    assert [m.group(1) for m in _NUMBER.finditer(prose)] == ["55.8", "72"]
