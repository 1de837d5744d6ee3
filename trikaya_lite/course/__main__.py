"""``python -m trikaya_lite.course build | grade | clean``: the instructors' and students' commands.

    build [--check]            exercises/NN_name.ipynb from solutions/NN_name.ipynb
    grade NOTEBOOK...          run notebooks with nbval in test mode, print a table of exercises
                               (a one-line reason per failure, the full messages below it)
    clean NOTEBOOK...          remove outputs and execution counts in place (before committing)
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..argtypes import number_between


def _build(args) -> int:
    from .build import SolutionMarkerError, build
    try:
        report = build(args.solutions, args.exercises, check=args.check)
    except (FileNotFoundError, SolutionMarkerError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    for path in report.dirty_solutions:
        print(f"{path}: has outputs; run `python -m trikaya_lite.course clean {path}`")
    print(f"{sum(report.graded.values())} graded exercises in {len(report.graded)} practice notebooks")
    if args.check:
        for path in report.written:
            print(f"{path}: out of date with {args.solutions}/")
        for path in report.stale:
            print(f"{path}: has no solution notebook in {args.solutions}/")
        if report.ok:
            print(f"{args.exercises}/ is up to date ({len(report.up_to_date)} notebooks)")
        else:
            print("run `python -m trikaya_lite.course build` and commit the result")
        return 0 if report.ok else 1
    for path in report.written:
        print(f"wrote {path}")
    for path in report.stale:
        print(f"removed {path} (no solution notebook)")
    print(f"{len(report.written)} written, {len(report.up_to_date)} already up to date")
    return 1 if report.dirty_solutions else 0


def _grade(args) -> int:
    from .grade import format_report, grade
    ok, texts = True, []
    for notebook in args.notebooks:
        try:
            report = grade(notebook, timeout=args.timeout, test_mode=not args.classroom)
        except (FileNotFoundError, ValueError) as error:  # missing, corrupt or not a notebook
            print(f"error: {error}", file=sys.stderr)
            return 2
        text = format_report(report)
        print(text)
        print()
        texts.append(text)
        ok = ok and report.ok
    if args.output:
        Path(args.output).write_text("\n\n".join(texts) + "\n", encoding="utf-8")
        print(f"the report is also in {args.output}")
    return 0 if ok else 1


def _clean(args) -> int:
    import nbformat

    from .build import clean_notebook, render
    for path in map(Path, args.notebooks):
        before = path.read_text(encoding="utf-8")
        after = render(clean_notebook(nbformat.reads(before, as_version=4)))
        if after != before:
            path.write_text(after, encoding="utf-8")
            print(f"cleaned {path}")
    return 0


def main(argv=None) -> int:
    from .grade import TIMEOUT_HELP
    parser = argparse.ArgumentParser(prog="python -m trikaya_lite.course", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    commands = parser.add_subparsers(dest="command", required=True)
    b = commands.add_parser("build", help="generate exercises/ from solutions/")
    b.add_argument("--solutions", default="solutions", help="directory of solution notebooks (default: solutions)")
    b.add_argument("--exercises", default="exercises", help="directory to write (default: exercises)")
    b.add_argument("--check", action="store_true", help="write nothing; exit 1 if exercises/ is out of date")
    b.set_defaults(run=_build)
    g = commands.add_parser("grade", help="run exercise notebooks and print which exercises pass")
    g.add_argument("notebooks", nargs="+")
    g.add_argument("--details", action="store_true",
                   help="kept for compatibility: the table and the checkers' full messages are always printed")
    g.add_argument("--output", metavar="FILE", help="also write the report (table and full messages) to FILE")
    g.add_argument("--classroom", action="store_true", help="run with the classroom budgets, not test mode")
    g.add_argument("--timeout", type=number_between("timeout in seconds", 0.0, float("inf")), metavar="SECONDS", help=TIMEOUT_HELP)
    g.set_defaults(run=_grade)
    c = commands.add_parser("clean", help="strip outputs and execution counts from notebooks in place")
    c.add_argument("notebooks", nargs="+")
    c.set_defaults(run=_clean)
    args = parser.parse_args(argv)
    return args.run(args)


if __name__ == "__main__":
    sys.exit(main())
