"""Sweeps (issue 10 §1): a tiny grid on the process pool, resuming, the statistics, bad sweep files; on Ray (issue 34
§4), two nodes that share no folder."""

import importlib.util
import json
import os
import re
import sys
from pathlib import Path

import numpy as np
import pytest

from trikaya_lite.cli import main
from trikaya_lite.experiment import stats
from trikaya_lite.experiment.logs import read_log
from trikaya_lite.experiment.sweep import load_sweep, run_is_complete, run_sweep

CELL = "circular_track_csm-on_z0.99"


@pytest.fixture(scope="module")
def tiny_sweep(tmp_path_factory):
    root = tmp_path_factory.mktemp("sweep")
    path = root / "sweep.json"
    path.write_text(
        json.dumps(
            {
                "preset": "test",
                "tasks": ["circular_track"],
                "seeds": [0, 1],
                "sparsities": [0.99],
                "csm": [True],
                "backend": "pymunk",
                "out": str(root / "out"),
                "n_boot": 2000,
            }
        )
    )
    sweep = load_sweep(path)
    return path, sweep, run_sweep(sweep, workers=2, quiet=True)


@pytest.mark.slow
def test_tiny_sweep_writes_every_run_and_the_summaries(tiny_sweep):
    _, sweep, summary = tiny_sweep
    out = sweep.out
    spec = sweep.cells()[CELL]
    assert summary["runs"] == {"skipped": 0, "ran": 2, "failed": 0}
    for seed in (0, 1):
        assert run_is_complete(spec, f"{out}/{CELL}", seed)
        for branch in ("full", "ticket", "random_short"):
            assert [r["epoch"] for r in read_log(f"{out}/{CELL}/seed_{seed}/{branch}")] == [0, 1, 2]
    written = json.loads(Path(f"{out}/sweep_summary.json").read_text())
    cell = written["cells"][CELL]
    assert cell["complete_seeds"] == [0, 1] and set(cell["branches"]) == {"full", "ticket", "random_short"}
    ticket = cell["branches"]["ticket"]
    assert ticket["n"] == 2 and ticket["ci95_mean"][0] <= ticket["mean"] <= ticket["ci95_mean"][1]
    finals = [read_log(f"{out}/{CELL}/seed_{s}/ticket")[-1]["J"] for s in (0, 1)]
    assert ticket["values"] == finals and ticket["median"] == pytest.approx(np.median(finals))
    assert 0.0 <= cell["p_ticket_beats_short"]["pairs"] <= 1.0
    text = Path(f"{out}/sweep_summary.md").read_text()
    assert CELL in text and "Ticket (LTH)" in text and "Ticket beats Random Short" in text
    # the cell is an ordinary pipeline folder with its own report
    assert json.loads(Path(f"{out}/{CELL}/pipeline.json").read_text())["seeds"] == [0, 1]
    assert "Random Short" in json.loads(Path(f"{out}/{CELL}/summary.json").read_text())["verdict"]


@pytest.mark.slow
def test_rerunning_the_sweep_skips_everything(tiny_sweep, capsys):
    path, sweep, summary = tiny_sweep
    out = Path(sweep.out)
    before = {p: p.stat().st_mtime_ns for p in [*out.rglob("log.jsonl"), out / CELL / "summary.json"]}
    assert main(["sweep", str(path), "--quiet"]) == 0
    assert "0 run(s) done, 2 already complete, 0 failed" in capsys.readouterr().out
    assert {p: p.stat().st_mtime_ns for p in before} == before
    again = json.loads((out / "sweep_summary.json").read_text())
    assert again["cells"] == summary["cells"]


@pytest.mark.slow
def test_an_interrupted_run_is_resumed_in_process(tiny_sweep, tmp_path):
    """A run cut after its full branch: only the missing stages run (workers=1, in this process)."""
    import shutil

    _, sweep, _ = tiny_sweep
    out = tmp_path / "out"
    shutil.copytree(f"{sweep.out}/{CELL}/seed_0/full", out / CELL / "seed_0" / "full")
    full_log = out / CELL / "seed_0" / "full" / "log.jsonl"
    mtime = full_log.stat().st_mtime_ns
    data = {**sweep.to_dict(), "seeds": [0], "out": str(out), "cell_reports": False}
    summary = run_sweep(load_sweep(data), workers=1, quiet=True)
    assert summary["runs"]["ran"] == 1 and full_log.stat().st_mtime_ns == mtime
    assert (out / CELL / "seed_0" / "ticket" / "log.jsonl").exists()


@pytest.mark.slow
def test_report_only_runs_nothing_and_reports_the_complete_seeds(tiny_sweep, tmp_path):
    """A stopped sweep: --report-only writes the cell report over the seeds that are complete, and runs none."""
    import shutil

    _, sweep, _ = tiny_sweep
    out = tmp_path / "out"
    shutil.copytree(f"{sweep.out}/{CELL}/seed_0", out / CELL / "seed_0")
    summary = run_sweep(load_sweep({**sweep.to_dict(), "out": str(out)}), workers=1, quiet=True, report_only=True)
    assert summary["runs"] == {"skipped": 1, "ran": 0, "failed": 0}
    assert not (out / CELL / "seed_1").exists()
    report = json.loads((out / CELL / "summary.json").read_text())
    assert report["spec"]["seeds"] == [0] and "reference_policies" in report


@pytest.mark.slow
def test_a_fresh_machine_reports_from_the_seed_whose_checkpoints_are_here(tiny_sweep, tmp_path, capsys):
    """Committed runs carry logs only: the report describes the first seed with checkpoints; with none, the
    sweep says which cell it could not report and why, and still writes its summary."""
    import shutil

    _, sweep, _ = tiny_sweep
    out = tmp_path / "out"
    shutil.copytree(f"{sweep.out}/{CELL}", out / CELL)
    for ckpt in (out / CELL / "seed_0").glob("*/checkpoints"):
        shutil.rmtree(ckpt)  # seed 0 as a fresh clone has it
    (out / CELL / "summary.json").unlink()
    again = load_sweep({**sweep.to_dict(), "out": str(out)})
    run_sweep(again, workers=1, quiet=True, report_only=True)
    report = json.loads((out / CELL / "summary.json").read_text())
    assert report["agent_seed"] == 1 and report["spec"]["seeds"] == [0, 1]
    for ckpt in (out / CELL / "seed_1").glob("*/checkpoints"):
        shutil.rmtree(ckpt)
    (out / CELL / "summary.json").unlink()
    capsys.readouterr()
    summary = run_sweep(again, workers=1, quiet=False, report_only=True)
    printed = capsys.readouterr()
    assert f"report of {CELL} not written: no seed [0, 1]" in printed.out + printed.err
    assert not (out / CELL / "summary.json").exists() and summary["cells"][CELL]["complete_seeds"] == [0, 1]
    assert (out / "sweep_summary.json").exists()


def _git(repo, *args) -> str:
    import subprocess

    return subprocess.run(["git", *args], cwd=repo, check=True, capture_output=True, text=True).stdout


@pytest.mark.slow
def test_commit_records_each_finished_run_compactly_and_a_fresh_clone_resumes_from_it(tiny_sweep, tmp_path):
    """--commit: a finished run's logs and pruning.json are committed as it completes; checkpoints stay out."""
    import shutil

    _, sweep, _ = tiny_sweep
    repo = tmp_path / "repo"
    repo.mkdir()
    _git(repo, "init", "-q")
    _git(repo, "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-q", "--allow-empty", "-m", "start")
    _git(repo, "config", "user.name", "t")
    _git(repo, "config", "user.email", "t@t")
    out = repo / "results"
    # seed 0 complete; seed 1 cut after its full branch, so this invocation finishes (and commits) it
    shutil.copytree(f"{sweep.out}/{CELL}/seed_0", out / CELL / "seed_0")
    shutil.copytree(f"{sweep.out}/{CELL}/seed_1/full", out / CELL / "seed_1" / "full")
    (repo / "untouched.txt").write_text("staged work of someone else")
    _git(repo, "add", "untouched.txt")
    data = {**sweep.to_dict(), "out": str(out)}
    summary = run_sweep(load_sweep(data), workers=1, quiet=True, commit=True)
    assert summary["runs"] == {"skipped": 1, "ran": 1, "failed": 0}
    subjects = _git(repo, "log", "--format=%s").splitlines()
    assert subjects[:3] == ["sweep results: summary", f"sweep results: {CELL} report", f"sweep results: {CELL} seed 1"]
    tracked = _git(repo, "ls-tree", "-r", "--name-only", "HEAD").split()  # committed, not just staged
    seed_1 = [f for f in tracked if f.startswith(f"results/{CELL}/seed_1/")]
    assert f"results/{CELL}/seed_1/pruning.json" in seed_1
    # the first run's commit alone holds what complete_cells needs (the sweep's and the cell's specs)
    in_run = _git(repo, "show", "--name-only", "--format=", "HEAD~3").split()
    assert {"results/sweep.json", f"results/{CELL}/pipeline.json", f"results/{CELL}/seed_0/pruning.json"} <= set(in_run)
    assert f"results/{CELL}/seed_1/pruning.json" in _git(repo, "show", "--name-only", "--format=", "HEAD~2").split()
    assert {f"results/{CELL}/seed_1/{b}/log.jsonl" for b in ("full", "ticket", "random_short")} <= set(seed_1)
    assert not [f for f in tracked if "checkpoints" in f or f.endswith(".pt")]
    assert "untouched.txt" not in tracked and "untouched.txt" in _git(repo, "diff", "--cached", "--name-only")
    # seed 0 was complete but not committed (issue 36 §2): it is committed too, before anything runs
    assert f"results/{CELL}/seed_0/pruning.json" in tracked and subjects[3] == f"sweep results: {CELL} seed 0"
    # a fresh clone holds only the committed record, and finds seed 1 complete
    clone = tmp_path / "clone"
    _git(tmp_path, "clone", "-q", str(repo), str(clone))
    spec = load_sweep({**data, "out": str(clone / "results")}).cells()[CELL]
    assert run_is_complete(spec, clone / "results" / CELL, 1)
    assert not (clone / "results" / CELL / "seed_1" / "full" / "checkpoints").exists()


def _repo(path: Path) -> Path:
    path.mkdir()
    _git(path, "init", "-q")
    _git(path, "config", "user.name", "t")
    _git(path, "config", "user.email", "t@t")
    _git(path, "commit", "-q", "--allow-empty", "-m", "start")
    return path


def _killing_git(folder: Path, trigger: str) -> dict:
    """An environment whose `git` SIGKILLs its caller (the sweep) when asked to commit a message ending in
    ``trigger``: a real kill at the moment before that commit. Any other git command runs the real git."""
    import os
    import shutil
    import sys

    real = shutil.which("git")
    folder.mkdir()
    fake = folder / "git"
    fake.write_text(f"""#!{sys.executable}
import os, signal, sys
if "commit" in sys.argv[1:2] and any(a.endswith({trigger!r}) for a in sys.argv):
    os.kill(os.getppid(), signal.SIGKILL)
    sys.exit(1)
os.execv({real!r}, [{real!r}, *sys.argv[1:]])
""")
    fake.chmod(0o755)
    return {**os.environ, "PATH": f"{folder}{os.pathsep}{os.environ['PATH']}", "OMP_NUM_THREADS": "1"}


@pytest.mark.parametrize("trigger", [f"{CELL} seed 1", f"{CELL} report"])
def test_a_sweep_killed_before_a_commit_has_that_record_committed_by_the_next_commit_run(tiny_sweep, tmp_path, trigger):
    """Issue 36 §2: a run complete on disk but killed (SIGKILL, a real second process) just before its commit,
    or before its cell report's commit, was never committed by a later --commit run."""
    import shutil
    import signal
    import subprocess
    import sys

    path, sweep, _ = tiny_sweep
    repo = _repo(tmp_path / "repo")
    out = repo / "results"
    # seed 1 cut before its Random Short branch: the killed invocation runs it, then dies at the commit
    shutil.copytree(f"{sweep.out}/{CELL}/seed_1", out / CELL / "seed_1", ignore=shutil.ignore_patterns(".lock"))
    shutil.rmtree(out / CELL / "seed_1" / "random_short")
    sweep_file = tmp_path / "s.json"
    sweep_file.write_text(json.dumps({**sweep.to_dict(), "seeds": [1], "out": str(out)}))
    command = [sys.executable, "-m", "trikaya_lite", "sweep", str(sweep_file), "--commit", "--workers", "1", "--quiet"]
    killed = subprocess.run(
        command, env=_killing_git(tmp_path / "bin", trigger), capture_output=True, text=True, timeout=600
    )
    assert killed.returncode == -signal.SIGKILL, killed.stderr
    spec = load_sweep(sweep_file).cells()[CELL]
    assert run_is_complete(spec, out / CELL, 1)
    record = f"results/{CELL}/seed_1/random_short/log.jsonl"
    before = _git(repo, "ls-tree", "-r", "--name-only", "HEAD").split()
    assert f"results/{CELL}/summary.json" not in before
    again = subprocess.run(command, capture_output=True, text=True, timeout=600)
    assert again.returncode == 0, again.stderr
    tracked = _git(repo, "ls-tree", "-r", "--name-only", "HEAD").split()
    assert {
        record,
        f"results/{CELL}/seed_1/pruning.json",
        f"results/{CELL}/summary.json",
        "results/sweep_summary.json",
    } <= set(tracked)
    assert (
        _git(
            repo,
            "status",
            "--porcelain",
            "--",
            "results/sweep.json",
            f"results/{CELL}/seed_1/pruning.json",
            record,
            f"results/{CELL}/summary.json",
        )
        == ""
    )
    subjects = _git(repo, "log", "--format=%s").splitlines()
    assert len(subjects) == len(set(subjects))  # no record committed twice


def test_a_stale_index_lock_fails_the_sweep_loudly_quiet_or_not_and_the_next_run_commits(tiny_sweep, tmp_path, capsys):
    """Issue 36 §2: with a stale .git/index.lock every commit failed; --quiet said nothing and exited 0."""
    import shutil

    path, sweep, _ = tiny_sweep
    repo = _repo(tmp_path / "repo")
    out = repo / "results"
    shutil.copytree(f"{sweep.out}/{CELL}", out / CELL, ignore=shutil.ignore_patterns(".lock"))
    sweep_file = tmp_path / "s.json"
    sweep_file.write_text(json.dumps({**sweep.to_dict(), "out": str(out)}))
    (repo / ".git" / "index.lock").write_text("")
    for quiet in (["--quiet"], []):
        assert main(["sweep", str(sweep_file), "--commit", "--workers", "1", *quiet]) == 1
        err = capsys.readouterr().err
        assert "index.lock" in err and "commit(s) failed" in err and f"{CELL} seed 0" in err
    assert _git(repo, "ls-tree", "-r", "--name-only", "HEAD").split() == []
    (repo / ".git" / "index.lock").unlink()
    assert main(["sweep", str(sweep_file), "--commit", "--workers", "1", "--quiet"]) == 0
    tracked = _git(repo, "ls-tree", "-r", "--name-only", "HEAD").split()
    for seed in (0, 1):
        assert f"results/{CELL}/seed_{seed}/pruning.json" in tracked
    assert f"results/{CELL}/summary.json" in tracked and "results/sweep_summary.md" in tracked


def test_commit_outside_a_git_repository_is_refused_before_anything_runs(tmp_path, capsys):
    """Issue 36 §2: outside a repository --commit said nothing (with --quiet) and exited 0."""
    path = tmp_path / "s.json"
    path.write_text(json.dumps({**GOOD, "out": str(tmp_path / "out")}))
    for quiet in (["--quiet"], []):
        assert main(["sweep", str(path), "--commit", *quiet]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "is not inside a git repository" in err
    assert not list((tmp_path / "out").glob("*/seed_*"))


@pytest.mark.slow
def test_a_failing_run_is_reported_and_the_others_still_count(tiny_sweep, tmp_path, monkeypatch, capsys):
    import shutil

    from trikaya_lite.experiment import sweep as sweep_module

    _, sweep, _ = tiny_sweep
    out = tmp_path / "out"
    shutil.copytree(f"{sweep.out}/{CELL}/seed_0", out / CELL / "seed_0")  # seed 0 complete, seed 2 not

    def crash(spec, out, seed, quiet=False):
        raise RuntimeError(f"worker died on seed {seed}")

    monkeypatch.setattr(sweep_module, "run_seed", crash)
    path = tmp_path / "s.json"
    path.write_text(json.dumps({**sweep.to_dict(), "seeds": [0, 2], "out": str(out)}))
    assert main(["sweep", str(path), "--workers", "1"]) == 1
    text = capsys.readouterr().out
    assert "FAILED circular_track_csm-on_z0.99/seed_2: RuntimeError: worker died on seed 2" in text
    assert "0 run(s) done, 1 already complete, 1 failed" in text
    summary = json.loads((out / "sweep_summary.json").read_text())
    assert summary["cells"][CELL]["complete_seeds"] == [0] and "seed_2" in "".join(summary["failed"])
    assert "Failed runs" in (out / "sweep_summary.md").read_text()
    # the cell report covers the complete seeds only (rewritten when seed 2 completes)
    assert json.loads((out / CELL / "summary.json").read_text())["spec"]["seeds"] == [0]


# ---------------------------------------------------------------------- statistics
def test_median_iqr_and_iqm_by_hand():
    x = [8, 1, 7, 2, 6, 3, 5, 4]
    assert stats.median(x) == 4.5
    assert stats.iqr(x) == pytest.approx(6.25 - 2.75)  # numpy linear percentiles of 1..8
    assert stats.iqm(x) == 4.5  # mean of 3, 4, 5, 6
    assert stats.iqm([0, 0, 1, 2, 100]) == 1.0  # cut one from each end: mean(0, 1, 2)
    assert stats.iqm([3, 5]) == 4.0  # nothing cut below four values
    assert stats.iqm([1, 2, 3, 4, 5, 6, 7, 8, 9, 1000]) == pytest.approx(np.mean([3, 4, 5, 6, 7, 8]))


def test_bootstrap_ci_contains_the_mean_of_a_normal_sample_and_is_reproducible():
    sample = np.random.default_rng(42).normal(loc=3.0, scale=1.0, size=50)
    lo, hi = stats.bootstrap_ci(sample, seed=7)
    assert lo < sample.mean() < hi and lo < 3.0 < hi
    assert 0.3 < hi - lo < 0.8  # about 2 * 1.96 / sqrt(50) = 0.55
    assert stats.bootstrap_ci(sample, seed=7) == (lo, hi)
    assert stats.bootstrap_ci([2.5], seed=0) == (2.5, 2.5)
    lo_m, hi_m = stats.bootstrap_ci(sample, statistic=np.median, seed=7)
    assert lo_m < np.median(sample) < hi_m
    lo_i, hi_i = stats.bootstrap_ci(sample, statistic=stats.iqm, n_boot=500, seed=7)  # no axis argument
    assert lo_i < stats.iqm(sample) < hi_i


def test_bootstrap_coverage_falls_short_of_its_nominal_level_with_few_values():
    """Measured (2,000 trials, seed 0): 0.76 at n = 3, 0.83 at n = 5, 0.90 at n = 10. With 1,000 trials the
    binomial sd of a coverage near 0.85 is 0.011, so each bound below sits > 4 sd from the measured value (and the
    nominal-50 % case, measured 0.447, 3 sd below 0.5). The draws are seeded, so the figures repeat on any machine."""
    three, five, ten = (stats.bootstrap_coverage(n, trials=1000, n_boot=1000) for n in (3, 5, 10))
    assert three < five < ten < 0.95
    assert 0.70 < three < 0.82 and 0.78 < five < 0.89 and 0.85 < ten < 0.94
    # at a nominal 50 % the same shortfall: the interval is narrower, so it holds the mean less often still
    assert stats.bootstrap_coverage(5, trials=1000, confidence=0.5, n_boot=1000) < 0.5
    with pytest.raises(ValueError, match="n must be an integer of at least 2, got 1"):
        stats.bootstrap_coverage(1)
    with pytest.raises(ValueError, match="trials must be a positive integer, got 0"):
        stats.bootstrap_coverage(5, trials=0)


def test_probability_that_ticket_beats_short_on_constructed_data():
    assert stats.prob_greater([3, 4], [1, 2]) == 1.0
    assert stats.prob_greater([1, 2], [3, 4]) == 0.0
    assert stats.prob_greater([1, 3], [2, 2]) == 0.5  # pairs: 1<2, 1<2, 3>2, 3>2
    assert stats.prob_greater([2, 5], [2, 3, 4]) == pytest.approx((0.5 + 3) / 6)
    assert stats.paired_prob_greater([5, 1, 3], [4, 2, 3]) == pytest.approx((1 + 0 + 0.5) / 3)
    assert stats.bootstrap_prob_greater([10, 11, 12], [0, 1, 2], seed=1) == 1.0
    assert stats.bootstrap_prob_greater([1, 1], [1, 1]) == 0.5
    p = stats.bootstrap_prob_greater([1.0, 2.0, 3.0], [1.5, 2.5, 3.5], n_boot=4000, seed=3)
    assert 0.1 < p < 0.5


@pytest.mark.parametrize(
    "call, fragment",
    [
        (lambda: stats.iqm([]), "values is empty"),
        (lambda: stats.median([1, float("nan")]), "non-finite"),
        (lambda: stats.prob_greater([1], []), "b is empty"),
        (lambda: stats.paired_prob_greater([1, 2], [1]), "equal lengths"),
        (lambda: stats.bootstrap_ci([1, 2], n_boot=0), "n_boot"),
        (lambda: stats.bootstrap_ci([1, 2], confidence=1.5), "confidence"),
        (lambda: stats.iqr([[1, 2], [3, 4]]), "one-dimensional"),
    ],
)
def test_statistics_reject_bad_input(call, fragment):
    with pytest.raises(ValueError, match=fragment):
        call()


# ---------------------------------------------------------------------- sweep files
GOOD = {
    "preset": "test",
    "tasks": ["circular_track"],
    "seeds": [0, 1],
    "sparsities": [0.99],
    "csm": [True],
    "backend": "pymunk",
    "out": "runs/sweep",
}


@pytest.mark.parametrize(
    "change, fragment",
    [
        ({"colour": "red"}, "unknown sweep key 'colour'"),
        ({"out": None}, "sweep key 'out' must be a str"),
        ({"seeds": [0, -1]}, "'seeds'.*-1"),
        ({"seeds": []}, "'seeds' must be a non-empty list"),
        ({"seeds": [1, 1]}, "'seeds' has repeated entries"),
        ({"tasks": ["flying"]}, "unknown task 'flying'"),
        ({"sparsities": [1.5]}, "'sparsities'.*1.5"),
        ({"csm": ["maybe"]}, "'csm'.*'maybe'"),
        ({"backend": "bullet"}, "'backend'.*'bullet'"),
        ({"preset": "huge"}, "unknown preset 'huge'"),
        ({"csm": [False], "tasks": ["planar_defend"]}, "csm=False.*Table 5.4"),
        ({"prune_critic": "yes"}, "'prune_critic'"),
        ({"overrides": {"hidden": [0, 5]}}, r"'overrides' may not set 'hidden' \(got \[0, 5\]\): the pipeline sets it"),
        ({"out": ""}, "sweep key 'out' must name a folder"),
    ],
)
def test_bad_sweep_values_name_the_key(change, fragment):
    with pytest.raises(ValueError, match=fragment):
        load_sweep({**GOOD, **change})


def test_missing_keys_and_bad_files(tmp_path):
    with pytest.raises(ValueError, match="missing sweep key 'seeds'"):
        load_sweep({k: v for k, v in GOOD.items() if k != "seeds"})
    with pytest.raises(ValueError, match="does not exist"):
        load_sweep(tmp_path / "nope.yaml")
    (tmp_path / "bad.json").write_text("{not json")
    with pytest.raises(ValueError, match="not valid JSON"):
        load_sweep(tmp_path / "bad.json")
    (tmp_path / "list.json").write_text("[1, 2]")
    with pytest.raises(ValueError, match="must be a mapping"):
        load_sweep(tmp_path / "list.json")
    assert load_sweep({**GOOD, "tasks": "circular_track", "seeds": 3}).seeds == [3]  # scalars are lists of one


def test_yaml_sweep_file(tmp_path):
    yaml = pytest.importorskip("yaml", reason="PyYAML is not installed; sweep files must be JSON")
    path = tmp_path / "sweep.yaml"
    path.write_text(yaml.safe_dump(GOOD))
    assert load_sweep(path).to_dict() == load_sweep(GOOD).to_dict()
    path.write_text("tasks: [circular_track\nseeds: 0")
    with pytest.raises(ValueError, match="not valid YAML"):
        load_sweep(path)


@pytest.mark.parametrize(
    "sparsities, first, second",
    [
        ([0.9, 0.9000001], "0.9", "0.9000001"),
        ([0.3, 0.30000000000000004], "0.3", "0.30000000000000004"),
        ([None, 0.99], "None", "0.99"),
    ],
)
def test_cells_that_would_share_a_folder_are_refused_naming_both(sparsities, first, second):
    """Issue 36 §4: both made the folder ..._z0.9, so one requested cell silently disappeared."""
    with pytest.raises(
        ValueError,
        match=rf"sparsity={first}, .* and .*sparsity={second}, .* would share the "
        rf"folder 'circular_track_csm-on_z",
    ):
        load_sweep({**GOOD, "sparsities": sparsities})


@pytest.mark.parametrize(
    "name, text",
    [
        ("s.yaml", "tasks: [circular_track]\nseeds: [0]\nout: o\nseeds: [1]\n"),
        ("f.yaml", "{tasks: [circular_track], seeds: [0], out: o, seeds: [1]}"),
        ("s.json", '{"tasks": ["circular_track"], "seeds": [0], "out": "o", "seeds": [1]}'),
    ],
)
def test_a_key_given_twice_is_refused(tmp_path, name, text):
    """Issue 36 §4: YAML (and JSON) kept the last `seeds:` without a word."""
    pytest.importorskip("yaml")
    (tmp_path / name).write_text(text)
    with pytest.raises(ValueError, match="sweep key 'seeds' is given twice"):
        load_sweep(tmp_path / name)


def _bomb(levels: int = 9) -> str:
    """A billion-laughs list: level k holds 9 aliases of level k - 1 (9 ** levels strings once expanded)."""
    names = "abcdefghijklmnop"
    parts = ["&a [" + ", ".join(["x"] * 9) + "]"]
    parts += [f"&{names[k]} [" + ", ".join([f"*{names[k - 1]}"] * 9) + "]" for k in range(1, levels)]
    return "[" + ", ".join(parts) + "]"


@pytest.mark.parametrize("text", [f"bomb: {_bomb()}\n", f"tasks: {_bomb()}\nseeds: [0]\nout: o\n"])
def test_a_yaml_alias_bomb_is_refused_by_size_at_once(tmp_path, text):
    """Issue 36 §4 and §8: a billion-laughs file under `tasks` was a MemoryError after 27 s."""
    import time

    pytest.importorskip("yaml")
    (tmp_path / "bomb.yaml").write_text(text)
    t0 = time.perf_counter()
    with pytest.raises(ValueError, match=r"bomb\.yaml: the sweep expands to more than 100,000 values"):
        load_sweep(tmp_path / "bomb.yaml")
    assert time.perf_counter() - t0 < 5.0


def test_a_sweep_file_that_is_a_folder_or_a_pipe_is_named(tmp_path):
    """Issue 36 §9: a folder "does not exist"; a named pipe would hang the read."""
    import os

    (tmp_path / "d.yaml").mkdir()
    with pytest.raises(ValueError, match=r"d\.yaml' is a folder; name the \.yaml or \.json file of the sweep"):
        load_sweep(tmp_path / "d.yaml")
    os.mkfifo(tmp_path / "p.json")
    with pytest.raises(ValueError, match=r"p\.json is a named pipe, not a regular file"):
        load_sweep(tmp_path / "p.json")


def test_cli_sweep_errors_are_one_line(tmp_path, capsys):
    path = tmp_path / "s.json"
    path.write_text(json.dumps({**GOOD, "seeds": ["zero"]}))
    assert main(["sweep", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "'seeds'" in err and "'zero'" in err


def test_ray_without_ray_installed_is_a_clear_error(tmp_path, capsys):
    try:
        import ray  # noqa: F401
    except ImportError:
        path = tmp_path / "s.json"
        path.write_text(json.dumps({**GOOD, "out": str(tmp_path / "out")}))
        assert main(["sweep", str(path), "--ray", "auto"]) == 2
        assert "Ray, which is not installed" in capsys.readouterr().err
        assert not (tmp_path / "out").exists()  # nothing started
    else:
        pytest.skip("Ray is installed; test_ray_sweep covers it")


def test_ray_sweep(tmp_path, monkeypatch):
    """A local Ray instance (its workers inherit this environment): the run trains in the work root, comes back."""
    pytest.importorskip("ray", reason="Ray is not installed (optional extra); the local process pool is the default")
    from trikaya_lite.experiment.sweep import RAY_WORKDIR_VAR

    monkeypatch.setenv(RAY_WORKDIR_VAR, str(tmp_path / "work"))
    data = {**GOOD, "seeds": [0], "out": str(tmp_path / "out"), "cell_reports": False}
    summary = run_sweep(load_sweep(data), ray="local", quiet=True)
    assert summary["runs"] == {"skipped": 0, "ran": 1, "failed": 0}
    assert run_is_complete(load_sweep(data).cells()[CELL], tmp_path / "out" / CELL, 0)
    assert not list((tmp_path / "work").iterdir())  # trained there, removed once the driver wrote the record


def test_records_handed_back_are_written_into_the_cell_and_paths_out_of_it_are_refused(tmp_path):
    """The driver's side of a Ray sweep (no Ray needed): a worker's files land in the cell folder, whole, and
    nothing else of the job's seed folder stays; a path that is absolute or leaves the cell is refused by name."""
    from trikaya_lite.experiment.sweep import _write_job, write_record

    cell = tmp_path / "out" / CELL
    stale = cell / "seed_0" / "ticket" / "checkpoints" / "epoch_1.pt"  # an earlier local attempt's
    stale.parent.mkdir(parents=True)
    stale.write_bytes(b"old agent")
    files = {"seed_0/pruning.json": b'{"rounds_run": 1}', "seed_0/ticket/log.jsonl": b'{"epoch": 0}\n'}
    _write_job(cell, 0, files)
    assert {p.relative_to(cell).as_posix() for p in cell.rglob("*") if p.is_file()} == set(files)
    assert all((cell / name).read_bytes() == data for name, data in files.items())
    outside = tmp_path / "outside"
    outside.mkdir()
    (cell / "seed_2").symlink_to(outside)
    for bad in ("../escaped.json", "seed_1/../../escaped.json", str(outside / "abs.json"), "", "."):
        with pytest.raises(ValueError, match=re.escape(repr(bad))):
            write_record(cell, {"seed_1/pruning.json": b"{}", bad: b"{}"})
    with pytest.raises(ValueError, match="'seed_2/pruning.json': it leads out of the cell folder"):
        write_record(cell, {"seed_2/pruning.json": b"{}"})
    assert not (cell / "seed_1").exists()  # refused before anything was written
    assert not list(outside.iterdir()) and not (tmp_path / "out" / "escaped.json").exists()


def test_a_ray_work_folder_is_named_by_cell_folder_settings_and_seeds(monkeypatch):
    """Stable, so that a job resumes in it; another cell folder, setting or seed set gets another folder."""
    from trikaya_lite.experiment.sweep import RAY_WORKDIR_VAR, _work_name, ray_work_root

    spec, cell = load_sweep(GOOD).cells()[CELL].to_dict(), f"/runs/sweep/{CELL}"
    name = _work_name(cell, spec, [0])
    assert name.startswith(f"{CELL}_seed_0_") and name == _work_name(cell, spec, [0])
    assert name == _work_name(cell, {**spec, "seeds": [0, 1, 2]}, [0])  # seeds added to the cell
    for other in [(f"/runs/other/{CELL}", spec, [0]), (cell, {**spec, "eval_seed": 7}, [0]), (cell, spec, [0, 1])]:
        assert _work_name(*other) != name
    monkeypatch.setenv(RAY_WORKDIR_VAR, "relative/work")
    with pytest.raises(ValueError, match="TRIKAYA_RAY_WORKDIR must be an absolute path, got 'relative/work'"):
        ray_work_root()


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def two_ray_nodes(tmp_path):
    """A Ray cluster of two nodes on this machine, one CPU each, each with its own TRIKAYA_RAY_WORKDIR.

    Each node is a ``ray start --block`` process of this test's, ended by its pid at the end (``ray stop --force``
    would stop every Ray on the machine). The nodes import this checkout (PYTHONPATH), as the driver does.
    """
    ray = pytest.importorskip(
        "ray", reason="Ray is not installed (optional extra); the local process pool is the default"
    )
    import socket
    import subprocess
    import time

    import trikaya_lite
    from trikaya_lite.experiment.sweep import RAY_WORKDIR_VAR

    ray.shutdown()  # a connection left by another test would take the jobs
    ray_cli = str(Path(sys.executable).with_name("ray"))
    # Ray 2.61 starts no node without a token (docs/sweeps.md); nodes and driver read ~/.ray/auth_token, which
    # this process may have cached already (a local ray.init makes one), so a token of the test's own would not do;
    # an existing token (perhaps a user's cluster's) is read, never replaced
    if not (Path.home() / ".ray" / "auth_token").is_file():
        subprocess.run([ray_cli, "get-auth-token", "--generate"], check=True, capture_output=True)
    checkout = str(Path(trikaya_lite.__file__).parents[1])
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [checkout, os.environ.get("PYTHONPATH")]))}
    port = _free_port()
    address = f"127.0.0.1:{port}"
    roots = [tmp_path / "node_a", tmp_path / "node_b"]
    common = ["--block", "--num-cpus", "1", "--node-ip-address", "127.0.0.1", "--disable-usage-stats"]
    commands = [
        ["start", "--head", "--port", str(port), "--include-dashboard", "false", *common],
        ["start", "--address", address, *common],
    ]
    nodes = []

    def start_node(command, root):
        env_node = {**env, RAY_WORKDIR_VAR: str(root)}
        nodes.append(
            subprocess.Popen([ray_cli, *command], env=env_node, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        )

    try:
        start_node(commands[0], roots[0])
        deadline = time.time() + 120
        while True:  # the head's GCS port answers before a second node can join
            try:
                socket.create_connection(("127.0.0.1", port), timeout=1).close()
                break
            except OSError:
                assert time.time() < deadline and nodes[0].poll() is None, "the Ray head node did not start"
                time.sleep(0.5)
        start_node(commands[1], roots[1])
        ray.init(address=address)
        deadline = time.time() + 120
        while sum(node["Alive"] for node in ray.nodes()) < 2:
            assert time.time() < deadline, "the second Ray node did not join"
            time.sleep(0.5)
        ray.shutdown()  # run_sweep connects by itself
        yield address, roots
    finally:
        ray.shutdown()
        for node in nodes:
            node.terminate()  # `ray start --block` stops its node's processes on SIGTERM
        for node in nodes:
            try:
                node.wait(60)
            except subprocess.TimeoutExpired:
                node.kill()


@pytest.mark.slow  # skipped at collection: the fixture's importorskip would come after the module's pool sweep
@pytest.mark.skipif(importlib.util.find_spec("ray") is None, reason="Ray is not installed (optional extra)")
def test_a_ray_sweep_on_two_nodes_hands_its_records_to_the_driver(tiny_sweep, two_ray_nodes, tmp_path, capsys):
    """Issue 34 §4: no shared filesystem. Each node trains in its own work root; the driver alone writes the sweep
    folder, which ends with the same runs as the local pool's and nothing but their records. A job begun on a
    node (here: seed 0's full branch, copied into node B's work root) goes back there and resumes."""
    import shutil
    import time

    from trikaya_lite.experiment import VOLATILE_COLUMNS
    from trikaya_lite.experiment.sweep import SWEEP_RECORD, _work_name, run_record

    address, roots = two_ray_nodes
    _, pooled, _ = tiny_sweep
    out = tmp_path / "out"
    sweep = load_sweep({**pooled.to_dict(), "out": str(out), "cell_reports": False})
    spec = sweep.cells()[CELL]
    begun = roots[1] / _work_name(str((out / CELL).resolve()), spec.to_dict(), [0])
    shutil.copytree(Path(pooled.out) / CELL / "seed_0" / "full", begun / "seed_0" / "full")
    t0 = time.perf_counter()
    summary = run_sweep(sweep, ray=address)
    seconds = time.perf_counter() - t0
    logged = capsys.readouterr().out
    with capsys.disabled():
        print(f"\ntwo-node Ray sweep: {seconds:.1f} s\n{logged}")
    assert summary["runs"] == {"skipped": 0, "ran": 2, "failed": 0}
    worked_in = dict(re.findall(rf"done {CELL} seed (\d) in [0-9.]+ s \(ray, in (.+)\)", logged))
    assert worked_in["0"] == str(begun) and Path(worked_in["1"]).parent == roots[0]  # each node its own root
    assert all(root.is_dir() and not list(root.iterdir()) for root in roots)  # removed once written here

    def learning(rows):
        return [{k: v for k, v in row.items() if k not in VOLATILE_COLUMNS} for row in rows]

    records = set()
    for seed in (0, 1):
        assert run_is_complete(spec, out / CELL, seed)
        ours, theirs = out / CELL / f"seed_{seed}", Path(pooled.out) / CELL / f"seed_{seed}"
        assert (ours / "pruning.json").read_text() == (theirs / "pruning.json").read_text()
        for branch in ("full", "ticket", "random_short"):
            assert learning(read_log(ours / branch)) == learning(read_log(theirs / branch))
        records |= set(run_record(out / CELL, seed))
    resumed = out / CELL / "seed_0" / "full"  # not trained again: its wall times are the pool's
    assert read_log(resumed) == read_log(Path(pooled.out) / CELL / "seed_0" / "full")
    written = {p for p in out.rglob("*") if p.is_file() and p.name != ".lock"}
    assert written == records | {out / name for name in SWEEP_RECORD} | {out / CELL / "pipeline.json"}
    assert (
        summary["cells"][CELL]["branches"]
        == json.loads((Path(pooled.out) / "sweep_summary.json").read_text())["cells"][CELL]["branches"]
    )


def test_prune_critic_reaches_every_cell_and_names_it():
    cells = load_sweep({**GOOD, "prune_critic": True}).cells()
    assert list(cells) == ["circular_track_csm-on_z0.99_critic-pruned"]
    assert all(spec.prune_critic for spec in cells.values())
    assert list(load_sweep(GOOD).cells()) == ["circular_track_csm-on_z0.99"]


def test_a_sweep_out_that_is_a_file_is_a_one_line_error(tmp_path, capsys):
    """Issue 19 §9: FileExistsError traceback before."""
    afile = tmp_path / "afile"
    afile.write_text("x")
    path = tmp_path / "s.json"
    for out in (afile, afile / "sweep"):
        path.write_text(json.dumps({**GOOD, "out": str(out)}))
        assert main(["sweep", str(path), "--workers", "1", "--quiet"]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "sweep key 'out'" in err and "a file" in err


def test_overrides_with_hidden_are_one_line_from_the_cli(tmp_path, capsys):
    """Issue 19 §10: TypeError: config_for() got multiple values for keyword argument 'hidden'."""
    path = tmp_path / "s.json"
    path.write_text(json.dumps({**GOOD, "overrides": {"hidden": [0, 5]}}))
    assert main(["sweep", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "may not set 'hidden'" in err


@pytest.mark.slow
def test_pool_workers_end_when_the_sweep_process_is_killed(tmp_path):
    """A SIGKILLed sweep must not leave workers training on into the folders the next run resumes from."""
    import os
    import signal
    import subprocess
    import sys
    import time

    script = tmp_path / "parent.py"
    pid_file = tmp_path / "worker.pid"
    script.write_text(f"""
import multiprocessing, os, time
from concurrent.futures import ProcessPoolExecutor
from trikaya_lite.experiment.sweep import _exit_with_parent

def work(path):
    open(path, "w").write(str(os.getpid()))
    time.sleep(120)  # a long training run

if __name__ == "__main__":
    pool = ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn"), initializer=_exit_with_parent,
                               initargs=(os.getpid(),))
    pool.submit(work, {str(pid_file)!r})
    time.sleep(120)
""")
    parent = subprocess.Popen([sys.executable, str(script)])
    try:
        deadline = time.time() + 60
        while not (pid_file.exists() and pid_file.read_text()) and time.time() < deadline:
            time.sleep(0.2)
        worker = int(pid_file.read_text())
        os.kill(parent.pid, signal.SIGKILL)
        parent.wait()
        deadline = time.time() + 15  # the watcher checks every second
        while time.time() < deadline:
            try:
                os.kill(worker, 0)
            except ProcessLookupError:
                break
            time.sleep(0.2)
        else:
            os.kill(worker, signal.SIGKILL)
            pytest.fail("the worker outlived its killed sweep process by 15 s")
    finally:
        if parent.poll() is None:
            parent.kill()
