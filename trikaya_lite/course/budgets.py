"""A lecture's stated time budgets, written from and checked against the recorded measurement.

``benchmarks/notebook_times.py`` records, per lecture and mode, the wall time of a headless run and the
time of every code cell (``docs/notebook_times.json``, with the commit and the load it was measured at).
The lecture states, in its first cell, "about N s in classroom mode" and "about M s in test mode", and
above a slow cell "The next cell takes about K s". Every such figure must lie in :data:`BAND` times its
record, ``recorded <= stated <= 1.3 x recorded``: a teacher can plan by it, and a figure that outlived a
speed-up fails :func:`budget_problems` (``tests/test_lecture_claims.py``). The figures are never typed:
:func:`write_budgets` (``benchmarks/notebook_times.py --write-budgets``) rewrites them from the record,
rounded by :func:`stated_seconds`.
"""

from __future__ import annotations

import math
import re

__all__ = ["BAND", "budget_problems", "cell_seconds_of", "stated_seconds", "write_budgets"]

BAND = (1.0, 1.3)  # stated / recorded
MARGIN = 1.1  # the written figure: the record plus 10 %, then rounded up
_GAP = r"[\s>]+"  # a budget may wrap inside the first cell's blockquote
BUDGET = re.compile(rf"(about{_GAP})([\d,]+)([\s>]*s{_GAP}in{_GAP})(classroom|test)({_GAP}mode)")
CELL_NOTE = re.compile(r"(takes about\s+)([\d,]+)(\s*s\b)")
TIME_BUDGET = re.compile(r"\*\*Time budget\*\*\s*\([^)]*\)")


def stated_seconds(recorded: float) -> int:
    """The figure to state for a recorded time: 1.1 x the record rounded up to a multiple of 10, 5 or 1 s,
    the coarsest that stays within :data:`BAND` (any time above 3.4 s has a whole number of seconds in it)."""
    if not (math.isfinite(recorded) and recorded > 0):
        raise ValueError(f"a recorded time must be a positive number of seconds, got {recorded!r}")
    target = MARGIN * recorded
    for step in (10, 5, 1):
        value = int(math.ceil(target / step) * step)
        if value <= BAND[1] * recorded:
            return value
    return int(math.ceil(recorded))


def _value(text: str) -> float:
    return float(text.replace(",", ""))


def cell_seconds_of(record: dict) -> dict[str, float]:
    """Recorded seconds per cell id of one mode's record (``cells``; older records: ``long_cells`` only)."""
    return {**record.get("long_cells", {}), **record.get("cells", {})}


def _in_band(stated: float, recorded: float) -> bool:
    return BAND[0] * recorded <= stated <= BAND[1] * recorded


def budget_problems(nb, record: dict) -> list[str]:
    """Every stated figure of a lecture outside :data:`BAND` x its record (``record``: the lecture's entry of
    ``docs/notebook_times.json``, ``{mode: {...}}``), and every figure that has no record to check it by."""
    problems = []
    first = nb.cells[0].source if nb.cells else ""
    stated = {mode: _value(seconds) for _, seconds, _, mode, _ in BUDGET.findall(first)}
    for mode in ("classroom", "test"):
        if mode not in stated:
            problems.append(f"the first cell must say 'about N s in {mode} mode'")
        elif mode not in record:
            problems.append(f"no {mode}-mode record to check 'about {stated[mode]:.0f} s in {mode} mode' by")
        elif not _in_band(stated[mode], record[mode]["seconds"]):
            r = record[mode]
            problems.append(
                f"states about {stated[mode]:.0f} s in {mode} mode, recorded {r['seconds']} s (load "
                f"{r.get('load_before')}, commit {r.get('commit')}): outside {BAND[0]}-{BAND[1]} x"
            )
    cells = cell_seconds_of(record.get("classroom", {}))
    for index, cell in enumerate(nb.cells):
        if cell.cell_type != "markdown":
            continue
        for match in CELL_NOTE.finditer(cell.source):
            below = nb.cells[index + 1] if index + 1 < len(nb.cells) else None
            if below is None or below.cell_type != "code":
                problems.append(f"cell {index}: {match.group(0)!r} is not right above a code cell")
                continue
            seconds = cells.get(below.get("id"))
            if seconds is None:
                problems.append(
                    f"cell {index}: {match.group(0)!r}, but no classroom time is recorded for the cell "
                    f"below ({below.get('id')}): re-measure, or drop the note"
                )
            elif not _in_band(_value(match.group(2)), seconds):
                problems.append(
                    f"cell {index}: {match.group(0)!r}, recorded {seconds:.0f} s for {below.get('id')}: "
                    f"outside {BAND[0]}-{BAND[1]} x"
                )
    return problems


def _load_range(record: dict) -> str:
    loads = [r[key] for r in record.values() for key in ("load_before", "load_after") if key in r]
    if not loads:
        return "an unrecorded load"
    low, high = math.floor(min(loads) * 10) / 10, math.ceil(max(loads) * 10) / 10
    return f"load average {low:g}" if low == high else f"load average {low:g}–{high:g}"


def write_budgets(nb, record: dict) -> list[str]:
    """Rewrite a lecture's stated figures from its record, in place; returns what changed (one line each).

    The first cell's "about N s in <mode> mode" for every recorded mode and its "**Time budget** (...)"
    parenthesis (machine and load of the record), and every "takes about N s" right above a code cell with
    a recorded classroom time."""
    changed = []
    first = nb.cells[0]
    machine = next((r.get("machine") for r in record.values() if r.get("machine")), "an unrecorded machine")

    def budget(match):
        mode = match.group(4)
        if mode not in record:
            return match.group(0)
        new = str(stated_seconds(record[mode]["seconds"]))
        if new != match.group(2):
            changed.append(f"{mode} mode: {match.group(2)} s -> {new} s")
        return match.group(1) + new + match.group(3) + mode + match.group(5)

    source = BUDGET.sub(budget, first.source)
    where = (
        f"**Time budget** (measured headless through nbclient, kernel start included, on {machine}, at "
        f"{_load_range(record)}, `docs/notebook_times.json`)"
    )
    source = TIME_BUDGET.sub(lambda match: where, source, count=1)
    if TIME_BUDGET.search(first.source) and TIME_BUDGET.search(first.source).group(0) != where:
        changed.append("the machine and load of the measurement")
    first.source = source
    cells = cell_seconds_of(record.get("classroom", {}))
    for index, cell in enumerate(nb.cells[:-1]):
        below = nb.cells[index + 1]
        seconds = cells.get(below.get("id"))
        if cell.cell_type != "markdown" or below.cell_type != "code" or seconds is None:
            continue

        cell_id = below.get("id")

        def note(match, seconds=seconds, cell_id=cell_id):
            new = str(stated_seconds(seconds))
            if new != match.group(2):
                changed.append(f"above {cell_id}: {match.group(2)} s -> {new} s")
            return match.group(1) + new + match.group(3)

        cell.source = CELL_NOTE.sub(note, cell.source)
    return changed
