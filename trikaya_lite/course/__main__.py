"""``python -m trikaya_lite.course build | grade | clean``: the instructors' and students' commands.

build [--check]            exercises/NN_name.ipynb from solutions/NN_name.ipynb
build --nbgrader OUT/      the practice notebooks as nbgrader source assignments in OUT/source/
grade NOTEBOOK...          run notebooks with nbval in test mode, print a table of exercises
                           (a one-line reason per failure, the full messages below it)
grade SUBMISSIONS/ --gradebook grades.csv [--jobs N]
                           grade one folder per student into one CSV, and a summary per student
clean NOTEBOOK...          remove outputs and execution counts in place (before committing)
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..argtypes import number_between


def _build(args) -> int:
    from .build import SolutionMarkerError, build

    if args.nbgrader:
        return _build_nbgrader(args)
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


def _build_nbgrader(args) -> int:
    from .build import SolutionMarkerError
    from .nbgrader_bridge import write_nbgrader_course

    if args.check:
        print("error: --check compares exercises/ with solutions/; it does not go with --nbgrader", file=sys.stderr)
        return 2
    try:
        report = write_nbgrader_course(args.solutions, args.nbgrader)
    except (FileNotFoundError, FileExistsError, SolutionMarkerError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    except OSError as error:
        print(f"error: cannot write {error.filename}: {error.strerror or error}", file=sys.stderr)
        return 2
    for path in report.written:
        print(f"wrote {path}")
    print(
        f"{len(report.points)} nbgrader source assignments in {args.nbgrader}/source/ "
        f"({sum(report.points.values())} autograded points); next, in {args.nbgrader}: "
        f"nbgrader generate_assignment NN_name"
    )
    return 0


def _jobs(text: str) -> int:
    """--jobs: a whole number of notebooks graded at once, at least 1."""
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"--jobs must be a whole number >= 1, got {text!r}")
    return value


def _unwritable(path) -> str | None:
    """Why ``path`` cannot be written, or None (checked before grading, so a bad path costs no run)."""
    path = Path(path)
    if path.is_dir():
        return f"cannot write {path}: it is a folder"
    existed = path.exists()
    try:
        open(path, "a", encoding="utf-8").close()
    except OSError as error:
        return f"cannot write {path}: {error.strerror or error}"
    if not existed:
        path.unlink()
    return None


def _write(path, text: str) -> str | None:
    try:
        Path(path).write_text(text, encoding="utf-8")
    except OSError as error:
        return f"cannot write {path}: {error.strerror or error}"
    return None


def _grade(args) -> int:
    from .grade import format_report, grade

    if args.assignments and not Path(args.assignments).is_dir():
        print(f"error: no folder of assignments at {args.assignments} (--assignments)", file=sys.stderr)
        return 2
    if args.gradebook:
        return _gradebook(args)
    if args.jobs != 1:
        print("error: --jobs grades a class's notebooks in parallel; it needs --gradebook FILE.csv", file=sys.stderr)
        return 2
    folders = [n for n in args.notebooks if Path(n).is_dir()]
    if folders:
        print(
            f"error: {folders[0]} is a folder: to grade a class (one folder per student), add --gradebook FILE.csv",
            file=sys.stderr,
        )
        return 2
    problem = _unwritable(args.output) if args.output else None
    if problem:
        print(f"error: {problem}", file=sys.stderr)
        return 2
    ok, texts = True, []
    for notebook in args.notebooks:
        try:
            chosen = {"assignment": args.assignment, "assignments": args.assignments}
            report = grade(
                notebook,
                timeout=args.timeout,
                test_mode=not args.classroom,
                **{key: value for key, value in chosen.items() if value is not None},
            )
        except (FileNotFoundError, ValueError) as error:  # missing, corrupt or not a notebook
            print(f"error: {error}", file=sys.stderr)
            return 2
        text = format_report(report)
        print(text)
        print()
        texts.append(text)
        ok = ok and report.ok
    if args.output:
        problem = _write(args.output, "\n\n".join(texts) + "\n")
        if problem:
            print(f"error: {problem}", file=sys.stderr)
            return 2
        print(f"the report is also in {args.output}")
    return 0 if ok else 1


def _gradebook(args) -> int:
    from .gradebook import format_summary, grade_class, summarise, summary_path, write_gradebook, write_summary

    if len(args.notebooks) != 1 or not Path(args.notebooks[0]).is_dir():
        print(
            f"error: --gradebook grades one folder of submissions (one folder per student), got "
            f"{' '.join(args.notebooks)}",
            file=sys.stderr,
        )
        return 2
    if args.assignment:
        print(
            "error: --assignment names the assignment of one notebook; a gradebook finds each notebook's by its "
            "name in --assignments",
            file=sys.stderr,
        )
        return 2
    summary_file = summary_path(args.gradebook)
    for target in (args.gradebook, summary_file):
        problem = _unwritable(target)
        if problem:
            print(f"error: {problem}", file=sys.stderr)
            return 2
    try:
        rows = grade_class(
            args.notebooks[0],
            jobs=args.jobs,
            timeout=args.timeout,
            assignments=args.assignments,
            test_mode=not args.classroom,
        )
    except (FileNotFoundError, ValueError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    summary = summarise(rows)
    try:
        write_gradebook(rows, args.gradebook)
        write_summary(summary, summary_file)
    except OSError as error:
        print(f"error: cannot write {error.filename}: {error.strerror or error}", file=sys.stderr)
        return 2
    print()
    print(format_summary(summary))
    print(f"\n{len(rows)} rows in {args.gradebook}; the summary per student is in {summary_file}")
    return 0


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

    parser = argparse.ArgumentParser(
        prog="python -m trikaya_lite.course", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    commands = parser.add_subparsers(dest="command", required=True)
    b = commands.add_parser("build", help="generate exercises/ from solutions/")
    b.add_argument("--solutions", default="solutions", help="directory of solution notebooks (default: solutions)")
    b.add_argument("--exercises", default="exercises", help="directory to write (default: exercises)")
    b.add_argument("--check", action="store_true", help="write nothing; exit 1 if exercises/ is out of date")
    b.add_argument(
        "--nbgrader",
        metavar="OUT",
        help="instead, write the practice notebooks as nbgrader source assignments into OUT/source/ "
        "(solution cells, autograder test cells calling the checkers) and OUT/nbgrader_config.py",
    )
    b.set_defaults(run=_build)
    g = commands.add_parser("grade", help="run exercise notebooks and print which exercises pass")
    g.add_argument("notebooks", nargs="+")
    g.add_argument(
        "--details",
        action="store_true",
        help="kept for compatibility: the table and the checkers' full messages are always printed",
    )
    g.add_argument("--output", metavar="FILE", help="also write the report (table and full messages) to FILE")
    g.add_argument("--classroom", action="store_true", help="run with the classroom budgets, not test mode")
    g.add_argument(
        "--timeout",
        type=number_between("timeout in seconds", 0.0, float("inf")),
        metavar="SECONDS",
        help=TIMEOUT_HELP + "; with --gradebook, per notebook",
    )
    g.add_argument(
        "--assignment",
        metavar="NOTEBOOK",
        help="the pristine exercise notebook whose graded cells are run (default: the notebook of the "
        "same name in --assignments)",
    )
    g.add_argument(
        "--assignments",
        metavar="FOLDER",
        help="folder of the pristine exercise notebooks (default: the course's exercises/)",
    )
    g.add_argument(
        "--gradebook",
        metavar="FILE.csv",
        help="grade a folder of submissions (one folder per student) into FILE.csv, one row per "
        "(student, notebook, exercise), and a summary per student into FILE_summary.csv",
    )
    g.add_argument(
        "--jobs",
        type=_jobs,
        default=1,
        metavar="N",
        help="with --gradebook: notebooks graded at once, each in a kernel of its own (default 1)",
    )
    g.set_defaults(run=_grade)
    c = commands.add_parser("clean", help="strip outputs and execution counts from notebooks in place")
    c.add_argument("notebooks", nargs="+")
    c.set_defaults(run=_clean)
    args = parser.parse_args(argv)
    return args.run(args)


if __name__ == "__main__":
    sys.exit(main())
