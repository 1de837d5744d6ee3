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
cell's time budgets and the "takes about N s" notes lie within [1.0, 1.3] x the recorded measurements in
``docs/notebook_times.json`` (``benchmarks/notebook_times.py``, which also writes them: ``--write-budgets``).
What produced the shipped data is never typed either (the provenance scan below).
"""

from __future__ import annotations

import ast
import importlib
import inspect
import json
import re

import nbformat
import pytest
import yaml
from hypothesis import given, settings, strategies as st

from course_notebooks import LECTURES, ROOT, read
from trikaya_lite.course import budgets

DECLARED = yaml.safe_load((ROOT / "notebooks" / "quoted_numbers.yaml").read_text()) or {}
TIMES = json.loads((ROOT / "docs" / "notebook_times.json").read_text())

_REFERENCE = re.compile(
    r"(?:§|\b(?:Eqs?\.|Equations?|Tables?|Tabs?\.|Algorithms?|Alg\.|Sections?|sections?|Figs?\.|Figures?|Chapters?|"
    r"Ch\.|[Ll]ines?|[Nn]otebooks?|Definitions?|Hyp\.|Hypothes[ie]s|[Pp]ractice|[Rr]ounds?|[Ee]xercises?|"
    r"[Ss]tep|[Ee]poch|[Ee]pochs))\s*"
    r"(?:\d+(?:\.\d+)*[a-z]?(?:\s*(?:[–/-]|,|and|to|or)\s*)?)+"
)
_NUMBER = re.compile(r"(?<![\w.\-])[−+-]?(\d{1,3}(?:,\d{3})+|\d+(?:\.\d+)?)(?![\w.]\d)")
_BUDGET = re.compile(r"about\s+([\d,]+)\s*s\s+in\s+(classroom|test)\s+mode")
_CELL_BUDGET = re.compile(r"takes about\s+([\d,]+)\s*s\b")  # "The next cell takes about 90 s …"


def _literals(source: str) -> set[float]:
    source = "\n".join(line for line in source.splitlines() if not line.lstrip().startswith(("%", "!")))
    try:
        tree = ast.parse(source)
    except SyntaxError:
        return set()
    return {
        float(node.value)
        for node in ast.walk(tree)
        if isinstance(node, ast.Constant) and type(node.value) in (int, float)
    }


def _prose(markdown: str) -> str:
    """The markdown without math, code, references, headings' and lists' numbers, links and notebook names."""
    text = re.sub(r"\n>\s?", "\n", markdown)  # blockquotes read as their text
    text = re.sub(r"\$\$.*?\$\$", " ", text, flags=re.S)
    text = re.sub(r"\$[^$]*\$", " ", text)
    text = re.sub(r"`[^`]*`", " ", text)
    text = re.sub(r"\]\([^)]*\)", "]", text)
    text = re.sub(r"\b\d\d_[A-Za-z_]+", " ", text)
    text = re.sub(r"(?m)^\|\s*\d\d\s*\|", "|", text)  # the course map's notebook column
    text = re.sub(r"(?m)^\s*#+\s*\d+(?:\.|\s·)", " ", text)
    text = re.sub(r"(?m)^\s*>?\s*\d+\.\s", " ", text)
    text = re.sub(r"(?<=[;:.]\s)\d+\.\s(?=\*\*|[A-Za-z])", " ", text)  # inline enumerations "…; 2. the actor"
    text = re.sub(r"\*\*Time budget\*\*\s*\([^)]*\)", " ", text)  # the machine the budget was measured on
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
            percent = prose[match.end() : match.end() + 2].strip().startswith("%")
            if value in (0, 1) or value in inputs or value in declared or (percent and value / 100 in inputs):
                continue
            context = " ".join(prose[max(0, match.start() - 60) : match.end() + 25].split())
            found.append(f"cell {index}: {match.group(1)!r} in '…{context}…'")
    return found


@pytest.mark.parametrize("path", LECTURES, ids=lambda p: p.stem)
def test_no_lecture_types_a_measured_number_into_its_prose(path):
    found = undeclared_numbers(path)
    assert not found, (
        f"{path.name} states numbers that neither its code sets nor notebooks/quoted_numbers.yaml "
        "declares; render measured ones from the run (display(Markdown(...))):\n  " + "\n  ".join(found)
    )


def _evaluate(expression: str):
    """``"package.module: expression"``, evaluated with the module's names (and ``inspect``) in scope."""
    module_name, _, rest = expression.partition(":")
    scope = dict(vars(importlib.import_module(module_name.strip())), inspect=inspect)
    return eval(rest.strip(), scope)  # noqa: S307 — the project's own YAML, expressions over its own modules


@pytest.mark.parametrize(
    "notebook,number,entry",
    [(stem, number, entry) for stem, entries in DECLARED.items() for number, entry in (entries or {}).items()],
    ids=lambda x: str(x)[:40] if not isinstance(x, dict) else "",
)
def test_each_declared_number_has_a_source_and_values_still_hold(notebook, number, entry):
    assert (ROOT / "notebooks" / f"{notebook}.ipynb").exists(), f"quoted_numbers.yaml names no notebook {notebook}"
    kinds = {"thesis", "value", "convention"} & set(entry)
    assert len(kinds) == 1, f"{notebook} {number}: give exactly one of thesis/value/convention, got {sorted(entry)}"
    if "value" in entry:
        got = float(_evaluate(entry["value"]))
        assert got == pytest.approx(_value(str(number)), rel=float(entry.get("rel", 0))), (
            f"{notebook} says {number}, but {entry['value']} is now {got}: update the text"
        )
    else:
        assert str(entry[kinds.pop()]).strip(), f"{notebook} {number}: say where the number comes from"


def test_a_declared_number_is_still_used_by_its_lecture():
    unused = []
    for stem, entries in DECLARED.items():
        prose = " ".join(
            _prose(cell.source)
            for cell in read(ROOT / "notebooks" / f"{stem}.ipynb").cells
            if cell.cell_type == "markdown"
        )
        values = {_value(m.group(1)) for m in _NUMBER.finditer(prose)}
        unused += [f"{stem}: {number}" for number in (entries or {}) if _value(str(number)) not in values]
    assert not unused, "declared in quoted_numbers.yaml but no longer in the lecture: " + ", ".join(unused)


@pytest.mark.parametrize("path", LECTURES, ids=lambda p: p.stem)
def test_every_stated_budget_lies_within_the_band_of_its_record(path):
    """The first cell's budgets and every "takes about N s" note lie in [1.0, 1.3] x the recorded time, both ways."""
    recorded = TIMES.get(path.stem, {})
    assert "classroom" in recorded and "test" in recorded, (
        f"{path.name}: not recorded in both modes in docs/notebook_times.json; run python benchmarks/notebook_times.py "
        f"{path.name[:2]} --out docs/notebook_times.json (and --mode test)"
    )
    problems = budgets.budget_problems(read(path), recorded)
    assert not problems, (
        f"{path.name}: " + "\n  ".join(problems) + "\nre-measure (docs/course.md, 'Measuring a "
        "budget'), then python benchmarks/notebook_times.py --write-budgets docs/notebook_times.json"
    )


@pytest.mark.parametrize("path", LECTURES, ids=lambda p: p.stem)
def test_the_record_names_the_commit_and_machine_it_was_measured_at(path):
    for mode, figures in TIMES.get(path.stem, {}).items():
        assert re.fullmatch(r"[0-9a-f]{7,40}(\+dirty)?", str(figures.get("commit", ""))), (path.stem, mode, figures)
        assert figures.get("machine") and figures.get("load_before") is not None, (path.stem, mode)


@pytest.mark.parametrize("path", LECTURES, ids=lambda p: p.stem)
def test_the_recorded_classroom_run_showed_a_student_no_noise(path):
    """benchmarks/notebook_times.py records what the headless classroom run's outputs hold that a student should
    not see (warnings, stderr, nan, machine paths; ``trikaya_lite.course.outputs``); test mode is checked live by
    the root conftest on every nbval run."""
    record = TIMES.get(path.stem, {}).get("classroom", {})
    if "output_problems" not in record:
        pytest.skip(f"{path.stem}: recorded before the benchmark checked outputs; re-measure")
    assert record["output_problems"] == [], f"{path.name} (classroom run, commit {record['commit']}): " + "\n  ".join(
        record["output_problems"]
    )


@pytest.mark.parametrize("path", LECTURES, ids=lambda p: p.stem)
def test_a_cell_longer_than_a_minute_says_so_above_itself(path):
    """A recorded cell of more than 60 s (classroom mode) has, in the markdown right above it, "takes about N s"
    (its band is checked above) and a quick path (the shipped run, or a smaller run)."""
    cells = read(path).cells
    by_id = {cell.get("id"): index for index, cell in enumerate(cells)}
    for cell_id, seconds in TIMES.get(path.stem, {}).get("classroom", {}).get("long_cells", {}).items():
        assert cell_id in by_id, f"{path.name}: recorded long cell {cell_id!r} is gone; re-measure the notebook"
        above = cells[by_id[cell_id] - 1]
        stated = _CELL_BUDGET.search(above.source) if above.cell_type == "markdown" else None
        assert stated, f"{path.name}: the markdown above cell {cell_id} ({seconds:.0f} s) must say 'takes about N s'"
        assert "quick" in above.source.lower(), f"{path.name}: above cell {cell_id}: offer a quick path"


@settings(max_examples=200, deadline=None)
@given(st.floats(4.0, 5000.0))  # a lecture takes seconds: its kernel alone starts in about 2 s
def test_a_written_budget_lies_in_the_band(seconds):
    assert budgets.BAND[0] * seconds <= budgets.stated_seconds(seconds) <= budgets.BAND[1] * seconds


def _lecture(first: str, note: str):
    nb = nbformat.v4.new_notebook()
    nb.cells = [
        nbformat.v4.new_markdown_cell(first),
        nbformat.v4.new_markdown_cell(note),
        nbformat.v4.new_code_cell("train()"),
    ]
    nb.cells[2].id = "slow"
    return nb


RECORD = {
    "classroom": {"seconds": 200.0, "cells": {"slow": 150.0}, "machine": "m", "load_before": 1.0, "commit": "abc1234"},
    "test": {"seconds": 20.0, "machine": "m", "load_before": 1.0, "commit": "abc1234"},
}


@pytest.mark.parametrize(
    "classroom, test_mode, cell, bad",
    [
        (250, 25, 180, []),
        (200, 20, 150, []),
        (190, 25, 180, ["classroom"]),
        (300, 25, 180, ["classroom"]),  # below the record; above 1.3 x
        (250, 19, 180, ["test"]),
        (250, 27, 180, ["test"]),
        (250, 25, 149, ["cell"]),
        (250, 25, 200, ["cell"]),
    ],
)
def test_the_band_is_checked_both_ways(classroom, test_mode, cell, bad):
    nb = _lecture(
        f"> **Time budget** (x): about {classroom} s in classroom mode;\n> about {test_mode} s in test mode.",
        f"The next cell takes about {cell} s. The quick path: fewer epochs.",
    )
    problems = budgets.budget_problems(nb, RECORD)
    assert [("classroom" if "classroom mode" in p else "test" if "test mode" in p else "cell") for p in problems] == bad


def test_writing_the_budgets_from_the_record_puts_them_in_the_band():
    nb = _lecture(
        "> **Time budget** (on a typed machine at load 1–2): about 900 s in classroom mode;\n> about 3 s in test mode.",
        "The next cell takes about 10 s. The quick path: fewer epochs.",
    )
    changed = budgets.write_budgets(nb, RECORD)
    assert len(changed) == 4 and budgets.budget_problems(nb, RECORD) == []
    assert "on m, at load average 1" in nb.cells[0].source and "typed machine" not in nb.cells[0].source
    assert budgets.write_budgets(nb, RECORD) == []  # a second pass changes nothing


def test_the_scan_finds_a_typed_measurement():
    """The scan is not vacuous: a sentence quoting a measured J is caught, its reference numbers are not."""
    prose = _prose(
        "After Algorithm 4.4, lines 9–24 (Eq. 3.60, Table 5.1), the ticket reached J = 55.8 and 72 % "
        "of its units were active in section 6.\n## 4. Heading\n1. first item"
    )
    assert [m.group(1) for m in _NUMBER.finditer(prose)] == ["55.8", "72"]


# ---------------------------------------------------------------------------------- provenance, never typed
# What produced the shipped agents, logs and sweeps (controller, slack rule, commit, date, seeds, budget) is read
# from the pretrained manifest by `trikaya_lite.course.provenance` in a code cell; typed into markdown it goes
# stale with the next rebuild (notebook 04 once said the shipped agents "were trained with the signed slack … are
# being re-measured" after they had been rebuilt). A sentence is flagged when it
# - holds a commit hash or a calendar date, or says the data are pending ("being re-measured", "not shipped yet",
#   "old controller", "will be re-run"), anywhere in a lecture's prose; or
# - names the shipped data (shipped, pretrained, the manifest) together with how they were produced (trained,
#   built, rebuilt, produced, came from, generated, recorded) and a provenance fact (slack, controller, commit,
#   seed N, preset, epochs, budget, date).
_HASH = re.compile(r"(?<![\w/.-])(?=[0-9a-f]*\d)(?=[0-9a-f]*[a-f])[0-9a-f]{7,40}(?![\w/.-])")
_DATE = re.compile(
    r"\b20\d\d-[01]\d-[0-3]\d\b|\b(?:January|February|March|April|May|June|July|August|September|"
    r"October|November|December)\s+(?:\d{1,2},?\s+)?20\d\d\b"
)
_PENDING = re.compile(
    r"\b(?:being|still to be|yet to be|will be)\s+re-?(?:measured|run|trained|built)\b|"
    r"\bnot shipped yet\b|\bold controller\b",
    re.I,
)
_SHIPPED = re.compile(r"\b(?:shipped|pretrained|manifest)\b", re.I)
_PRODUCED = re.compile(r"\b(?:trained|built|rebuilt|produced|came from|come from|generated|recorded)\b", re.I)
_FACT = re.compile(
    r"\b(?:slack|controller|CSM|ATACOM|engine|commit|seeds?\s+\d|preset|epochs?|budget|dated?|version)\b", re.I
)


_DEFERS = re.compile(r"\b(?:prints?|printed|renders?|rendered)\b", re.I)  # "the top cell prints which engine …"


def _sentences(markdown: str) -> list[str]:
    text = re.sub(r"\n>\s?", "\n", markdown)
    text = re.sub(r"\$\$.*?\$\$", " ", text, flags=re.S)
    text = re.sub(r"\$[^$]*\$", " ", text)
    return [" ".join(s.split()) for s in re.split(r"(?<=[.!?])\s+|\n\s*\n", text) if s.strip()]


def typed_provenance(markdown: str) -> list[str]:
    """The sentences of a markdown cell that state by hand what produced the shipped data."""
    found = []
    for sentence in _sentences(markdown):
        prose = re.sub(r"`[^`]*`", " ", sentence)  # code names a function or a file, never a fact
        if (
            _HASH.search(prose)
            or _DATE.search(prose)
            or _PENDING.search(prose)
            or (
                _SHIPPED.search(prose) and _PRODUCED.search(prose) and _FACT.search(prose) and not _DEFERS.search(prose)
            )
        ):
            found.append(sentence)
    return found


@pytest.mark.parametrize("path", LECTURES, ids=lambda p: p.stem)
def test_no_lecture_types_where_its_shipped_data_came_from(path):
    found = [
        f"cell {i} ({cell.get('id')}): {sentence[:160]}"
        for i, cell in enumerate(read(path).cells)
        if cell.cell_type == "markdown"
        for sentence in typed_provenance(cell.source)
    ]
    assert not found, (
        f"{path.name} states by hand what produced the shipped data; render it from the manifest "
        "(trikaya_lite.course.provenance) in a code cell:\n  " + "\n  ".join(found)
    )


@pytest.mark.parametrize(
    "sentence",
    [
        "The DDPG agents shipped with the course (`trikaya_lite.pretrained`) were trained with the signed slack, before "
        "the controller kept it canonical; they are being re-measured.",
        "Those runs are not shipped yet: the pretrained agents came from the old controller.",
        "The shipped agents are the best checkpoints of seed 0, built at commit 3a5ee4c.",
        "The sweep was rebuilt on 2026-12-18.",
        "The pretrained logs were recorded with the classroom preset, 15 epochs per run.",
    ],
)
def test_the_provenance_scan_catches_a_typed_provenance(sentence):
    assert typed_provenance(sentence) == [" ".join(sentence.split())]


@pytest.mark.parametrize(
    "sentence",
    [
        "The shipped agents are loaded, never recomputed: the cell above prints where they come from.",
        "Practice 04, Exercise 4 asks you to write the canonical slack step (`integrate_slack`).",
        "A [100, 100] network trained for 15 epochs learns the task.",
        "Run `python -m trikaya_lite.pretrained` to rebuild; `git rev-parse 3a5ee4c` names a commit in code.",
        "Every statement below is printed from the shipped data, so it stays true when the data are rebuilt.",
    ],
)
def test_the_provenance_scan_leaves_ordinary_prose_alone(sentence):
    assert typed_provenance(sentence) == []
