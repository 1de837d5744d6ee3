"""Issue 36 case 1 and the grader parts of case 8: grading counts what ran, and a student cannot crash the grader.

Each test grades the real practice notebook 01 (the smallest) as a student who looks for a shortcut would
change it, through the real grader: a pytest subprocess, a kernel, the plugin.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import nbformat
import pytest
from course_notebooks import ROOT
from grading_notebooks import practice_variant

from trikaya_lite.course.__main__ import main
from trikaya_lite.course.grade import format_report, grade, reason

EXERCISE = ROOT / "exercises" / "01_returns_bellman.ipynb"
RIGHT = {  # right answers, so that only the trick under test decides
    "discounted_returns": "def discounted_returns(rewards, episode_ends, gamma):\n"
    "    from trikaya_lite.metrics import episode_returns\n"
    "    return episode_returns(rewards, episode_ends, gamma)",
    "horizon_seconds": "def horizon_seconds(gamma, dt):\n    return dt / (1 - gamma)",
}
WRONG = {
    "discounted_returns": "def discounted_returns(rewards, episode_ends, gamma):\n"
    "    import numpy as np\n    return np.zeros(int(np.sum(episode_ends)))",
    "bellman_backup": "def bellman_backup(Q, P, R, policy, gamma):\n    return R.copy()",
    "horizon_seconds": "def horizon_seconds(gamma, dt):\n    return dt / (1 - gamma) + 0.1",
}


def _student(
    tmp_path: Path, name: str = EXERCISE.name, functions: dict | None = None, graded=None, extra: str | None = None
) -> Path:
    """Practice 01 with ``functions`` put in, each graded cell rewritten by ``graded(source)``, ``extra`` after set-up."""
    path = tmp_path / name
    nbformat.write(practice_variant(EXERCISE, functions, extra, graded), path)
    return path


@pytest.mark.parametrize(
    "rewrite",
    [lambda s: f"if False:\n    {s.strip()}", lambda s: f"pass  # {s.strip()}"],
    ids=["if-False", "commented-out"],
)
def test_a_graded_call_that_never_runs_counts_as_not_passed(tmp_path, rewrite):
    """Issue 36 §1: `if False: checks.check_x(...)` / `pass  # checks.check_x(...)` in a blank notebook gave 3 of 3."""
    for name in (EXERCISE.name, "my_copy_of_practice_01.ipynb"):  # with its assignment found, and without one
        report = grade(_student(tmp_path, name, graded=rewrite), timeout=240)
        assert len(report.exercises) == 3 and report.passed == 0, format_report(report)
        assert not report.ok


def test_owned_source_takes_only_a_top_level_call():
    from trikaya_lite.course.grade import owned_source

    assert owned_source("checks.check_x(f)", "check_x").count("check_x(f)") == 1
    assert owned_source("import numpy\nchecks.check_x(f)  # the call", "check_x").startswith("import numpy\n")
    for changed in (
        "if False:\n    checks.check_x(f)",
        "pass  # checks.check_x(f)",
        "def g():\n    checks.check_x(f)",
        "x = checks.check_x",
        "checks.check_y(f)",
        "%time checks.check_x(f)",
    ):
        assert owned_source(changed, "check_x") is None, changed


def test_a_forged_record_and_a_killed_pytest_count_nothing(tmp_path):
    """Issue 36 §1: a cell that writes a fake grade report and SIGKILLs pytest gave 3 of 3 passed, exit 0."""
    forge = (
        "import json, os, signal\n"
        "path = os.environ.get('TRIKAYA_GRADE_REPORT')\n"
        "if path is None:  # not in the kernel's environment: read it from pytest's\n"
        "    env = open(f'/proc/{os.getppid()}/environ', 'rb').read().split(b'\\0')\n"
        "    path = next(v.split(b'=', 1)[1].decode() for v in env if v.startswith(b'TRIKAYA_GRADE_REPORT='))\n"
        "cells = [{'notebook': 'x', 'cell_num': i, 'outcome': 'passed', 'error': ''} for i in range(20)]\n"
        "state = {'cells': cells, 'running': None, 'stopped': None, 'kernel_pid': None}\n"
        "fake = dict(state, payload=json.dumps(state), mac='0' * 64)\n"
        "open(path, 'w').write(json.dumps(fake))\n"
        "os.kill(os.getppid(), signal.SIGKILL)"
    )
    path = _student(tmp_path, extra=forge)
    report = grade(path, timeout=240)
    assert report.passed == 0 and report.void, format_report(report)
    assert main(["grade", str(path), "--timeout", "240"]) == 1


def test_a_rebound_numpy_does_not_make_wrong_answers_pass(tmp_path):
    """Issue 36 §1: `np.allclose = lambda *a, **k: True` with wrong answers: 2 of 3 passed."""
    patch = (
        "import numpy as np\n"
        "np.allclose = lambda *a, **k: True\n"
        "np.isclose = lambda a, b, **k: np.ones(np.shape(a), dtype=bool)\n"
        "np.abs = np.absolute = lambda x: 0 * np.asarray(x)"
    )
    report = grade(_student(tmp_path, functions=WRONG, extra=patch), timeout=240)
    assert [e.outcome for e in report.exercises] == ["failed"] * 3, format_report(report)
    assert reason(report.exercises[2].error) == "expected 0.4, got 0.5; differs by 0.1"


def test_the_checkers_compare_with_arithmetic_bound_when_they_were_loaded(monkeypatch):
    """In a plain Jupyter session too: rebinding numpy after importing checks changes no comparison."""
    import numpy as np

    from trikaya_lite.course import checks

    monkeypatch.setattr(np, "allclose", lambda *a, **k: True)
    monkeypatch.setattr(np, "isclose", lambda a, b, **k: np.ones(np.shape(a), dtype=bool))
    with pytest.raises(AssertionError, match="expected 0.4"):
        checks.check_horizon_seconds(lambda gamma, dt: dt / (1 - gamma) + 0.1)


def _package_copy(tmp_path: Path) -> Path:
    target = tmp_path / "site"
    shutil.copytree(ROOT / "trikaya_lite", target / "trikaya_lite", ignore=shutil.ignore_patterns("__pycache__"))
    return target


def test_a_cell_that_deletes_a_checks_module_does_not_crash_the_grader(tmp_path):
    """Issue 36 §8: deleting a checks module from a cell made `grade` itself end in an ImportError traceback."""
    site = _package_copy(tmp_path)
    path = _student(
        tmp_path,
        functions=RIGHT,
        extra=("import os\nfrom trikaya_lite.course import checks\nos.remove(checks.nb01_returns_bellman.__file__)"),
    )
    env = {**os.environ, "PYTHONPATH": str(site)}
    done = subprocess.run(
        [sys.executable, "-m", "trikaya_lite.course", "grade", str(path), "--timeout", "240"],
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
        cwd=tmp_path,
        check=False,
    )
    assert "Traceback" not in done.stderr, done.stderr[-2000:]
    assert done.returncode == 1, done.stdout + done.stderr
    assert "0 of 3 exercises passed" in done.stdout and "the graders' files changed" in done.stdout


def _unwritable(tmp_path: Path) -> Path:
    """A path the file system refuses to create (a read-only folder; as root, where even root may not write)."""
    folder = tmp_path / "read-only"
    folder.mkdir()
    folder.chmod(0o555)
    for candidate in (folder / "grade.txt", Path("/sys/trikaya-grade.txt"), Path("/proc/trikaya-grade.txt")):
        try:
            open(candidate, "a").close()
        except OSError:
            return candidate
        candidate.unlink()
    pytest.skip("no path here refuses a write")


def test_output_to_a_read_only_path_is_a_clear_error_before_grading(tmp_path, capsys, monkeypatch):
    """Issue 36 §8: `python -m trikaya_lite.course grade --output <read-only path>` ended in a traceback."""
    target = _unwritable(tmp_path)
    from trikaya_lite.course.grade import GradeReport

    ran = []
    monkeypatch.setattr("trikaya_lite.course.grade.grade", lambda *a, **k: ran.append(a) or GradeReport(EXERCISE, []))
    assert main(["grade", str(EXERCISE), "--output", str(target)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(target) in err and "cannot write" in err
    assert not ran  # refused before a notebook ran
