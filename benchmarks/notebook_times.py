"""Wall time of each lecture notebook, executed headless in a fresh kernel (kernel start included).

    python benchmarks/notebook_times.py [--mode classroom|test] [--out docs/notebook_times.json] [NN ...]

Runs each notebook through nbclient exactly as `jupyter nbconvert --to notebook --execute` does, with
``store_widget_state=False`` (the setting under which widget cells used to stall or crash, docs/course.md), and
prints one line per notebook: the wall seconds from kernel start to the last cell, the load average before and
after, every cell that took more than 60 s (by its cell id) and anything in the outputs a student should not see
(warnings, stderr, ``nan``, machine paths: ``trikaya_lite.course.outputs``). With ``--out`` the figures are merged
into a JSON file keyed by notebook and mode, with the machine, the commit (``+dirty`` when notebooks/ or
trikaya_lite/ had uncommitted changes), the load, every code cell's seconds (``cells``, those of 1 s or more) and
the output problems. ``--executed DIR`` keeps the executed copies.

    python benchmarks/notebook_times.py --write-budgets docs/notebook_times.json [NN ...]

measures nothing: it rewrites the lectures' stated budgets and "takes about N s" notes from the record
(``trikaya_lite.course.budgets``), which `tests/test_lecture_claims.py` checks both ways (within 1.0-1.3 x).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from datetime import datetime
from pathlib import Path

import nbformat
from nbclient import NotebookClient

from _common import machine

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from trikaya_lite.course.budgets import write_budgets  # noqa: E402
from trikaya_lite.course.outputs import notebook_problems  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
LONG_CELL_SECONDS = 60.0
CELL_SECONDS = 1.0  # every code cell at least this long is recorded by id


def cell_seconds(cell) -> float:
    """Seconds between a cell's execute_input and its execute_reply, from nbclient's recorded timing."""
    timing = cell.get("metadata", {}).get("execution", {})
    start, end = timing.get("iopub.execute_input"), timing.get("shell.execute_reply")
    if not (start and end):
        return 0.0
    parse = lambda stamp: datetime.fromisoformat(stamp.replace("Z", "+00:00"))  # noqa: E731
    return (parse(end) - parse(start)).total_seconds()


def run(path: Path, mode: str, executed: Path | None = None) -> dict:
    env_backup = os.environ.get("TRIKAYA_TEST_MODE")
    if mode == "test":
        os.environ["TRIKAYA_TEST_MODE"] = "1"
    else:
        os.environ.pop("TRIKAYA_TEST_MODE", None)
    try:
        nb = nbformat.read(path, as_version=4)
        client = NotebookClient(
            nb,
            timeout=1800,
            kernel_name="python3",
            record_timing=True,
            store_widget_state=False,
            resources={"metadata": {"path": str(path.parent)}},
        )
        load_before = os.getloadavg()[0]
        start = time.perf_counter()
        client.execute()
        seconds = time.perf_counter() - start
    finally:
        if env_backup is None:
            os.environ.pop("TRIKAYA_TEST_MODE", None)
        else:
            os.environ["TRIKAYA_TEST_MODE"] = env_backup
    long_cells = {
        c.get("id", str(i)): round(cell_seconds(c), 1)
        for i, c in enumerate(nb.cells)
        if c.cell_type == "code" and cell_seconds(c) > LONG_CELL_SECONDS
    }
    cells = {
        c.get("id", str(i)): round(cell_seconds(c), 1)
        for i, c in enumerate(nb.cells)
        if c.cell_type == "code" and cell_seconds(c) >= CELL_SECONDS
    }
    if executed is not None:
        executed.mkdir(parents=True, exist_ok=True)
        nbformat.write(nb, executed / f"{path.stem}.{mode}.ipynb")
    return {
        "seconds": round(seconds, 1),
        "load_before": round(load_before, 2),
        "load_after": round(os.getloadavg()[0], 2),
        "long_cells": long_cells,
        "cells": cells,
        "output_problems": notebook_problems(nb),
    }


def current_commit() -> str:
    """The short HEAD commit, with ``+dirty`` when notebooks/ or trikaya_lite/ differ from it."""
    head = subprocess.run(
        ["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], capture_output=True, text=True
    ).stdout.strip()
    dirty = subprocess.run(
        ["git", "-C", str(ROOT), "status", "--porcelain", "--", "notebooks", "trikaya_lite"],
        capture_output=True,
        text=True,
    ).stdout.strip()
    return head + ("+dirty" if dirty else "")


def markdown_table(record: dict) -> str:
    """The recorded times as the table of docs/course.md."""
    rows = [
        "| notebook | classroom | load | cells > 60 s | test mode | load | commit |",
        "|---|---|---|---|---|---|---|",
    ]
    for stem in sorted(record):
        c, t = record[stem].get("classroom", {}), record[stem].get("test", {})
        long_cells = ", ".join(f"`{i}`: {s:.0f} s" for i, s in c.get("long_cells", {}).items()) or "—"
        fmt = lambda r, key: f"{r[key]:.0f} s" if key in r else "—"  # noqa: E731
        rows.append(
            f"| `{stem}` | {fmt(c, 'seconds')} | {c.get('load_before', '—')} | {long_cells} | "
            f"{fmt(t, 'seconds')} | {t.get('load_before', '—')} | {c.get('commit', t.get('commit', '—'))} |"
        )
    return "\n".join(rows)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("notebooks", nargs="*", help="two-digit prefixes, e.g. 02 05 (default: all lectures)")
    parser.add_argument("--mode", choices=("classroom", "test"), default="classroom")
    parser.add_argument("--out", type=Path, help="merge the figures into this JSON file")
    parser.add_argument("--markdown", type=Path, metavar="JSON", help="print the recorded figures as a table and stop")
    parser.add_argument(
        "--write-budgets",
        type=Path,
        metavar="JSON",
        help="measure nothing: rewrite the lectures' stated budgets from this record and stop",
    )
    parser.add_argument("--executed", type=Path, metavar="DIR", help="keep the executed notebooks in DIR")
    args = parser.parse_args()
    if args.markdown:
        print(markdown_table(json.loads(args.markdown.read_text())))
        return
    paths = sorted((ROOT / "notebooks").glob("[0-9][0-9]_*.ipynb"))
    if args.notebooks:
        paths = [p for p in paths if p.name[:2] in args.notebooks]
    if args.write_budgets:
        record = json.loads(args.write_budgets.read_text())
        for path in paths:
            if path.stem not in record:
                print(f"{path.stem}: not recorded, left as it is")
                continue
            nb = nbformat.read(path, as_version=4)
            changed = write_budgets(nb, record[path.stem])
            if changed:
                nbformat.write(nb, path)
            print(f"{path.stem}: " + ("; ".join(changed) if changed else "budgets already match the record"))
        return
    commit = current_commit()
    print(f"# {machine()}, commit {commit}, mode {args.mode}", flush=True)
    record = json.loads(args.out.read_text()) if args.out and args.out.exists() else {}
    for path in paths:
        result = run(path, args.mode, args.executed)
        print(
            f"{path.stem:40s} {result['seconds']:7.1f} s   load {result['load_before']:.1f} -> "
            f"{result['load_after']:.1f}   cells > 60 s: {result['long_cells'] or '-'}",
            flush=True,
        )
        for problem in result["output_problems"]:
            print(f"    output: {problem}", flush=True)
        if args.out:
            record.setdefault(path.stem, {})[args.mode] = dict(result, machine=machine(), commit=commit)
            args.out.write_text(json.dumps(record, indent=1, sort_keys=True) + "\n")


if __name__ == "__main__":
    sys.exit(main())
