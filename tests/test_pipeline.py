"""The three-branch pipeline end to end with the tiny 'test' budget (shapes and files, not outcomes)."""

import json

import numpy as np
import pytest
import torch

from trikaya_lite import pruning
from trikaya_lite.experiment.logs import read_log
from trikaya_lite.experiment.pipeline import PipelineSpec, default_sparsity, run_pipeline
from trikaya_lite.experiment.train import load_run_agent

pytestmark = pytest.mark.slow  # every test here runs pipelines: three training runs each


@pytest.fixture(scope="module")
def osmp_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("pipeline_osmp")
    spec = PipelineSpec(task="circular_track", preset="test", seeds=(0,))
    return out, spec, run_pipeline(spec, out, quiet=True)


def test_pipeline_writes_every_branch_summary_and_figure(osmp_run):
    out, spec, summary = osmp_run
    for branch in ("full", "ticket", "random_short"):
        rows = read_log(out / "seed_0" / branch)
        assert [r["epoch"] for r in rows] == list(range(spec.full_config().epochs + 1))
    assert (out / "figures" / "returns.png").stat().st_size > 10_000
    assert (out / "figures" / "constraint_violation.png").exists()
    assert json.loads((out / "summary.json").read_text())["branches"].keys() == summary["branches"].keys()
    text = (out / "summary.md").read_text()
    assert "Ticket (LTH)" in text and "Reference policies" in text and "tracker" in text
    assert "Random Short" in summary["verdict"]


def test_ticket_is_the_rewind_agent_sliced_to_the_osmp_survivors(osmp_run):
    out, spec, summary = osmp_run
    found = json.loads((out / "seed_0" / "pruning.json").read_text())
    assert found["method"] == "osmp" and found["actor_hidden"] == [1, 1]
    assert summary["branches"]["ticket"]["actor_hidden"] == [1, 1]
    assert summary["branches"]["random_short"]["actor_hidden"] == [1, 1]
    assert summary["branches"]["ticket"]["critic_hidden"] == [100, 100]  # the critic is not pruned by default
    rewind = load_run_agent(out / "seed_0" / "full", 1)
    ticket_start = load_run_agent(out / "seed_0" / "ticket", 0)
    expected = pruning.slice_ticket(rewind.actor, found["actor_survivors"])
    for name in ("l1", "l2", "l3"):
        np.testing.assert_allclose(
            getattr(ticket_start.actor, name).weight.detach(), getattr(expected, name).weight.detach(), atol=1e-6
        )
    assert summary["branches"]["full"]["parameters"] > 50 * summary["branches"]["ticket"]["actor_flops"] / 2 / 10


def _same_networks(a, b) -> bool:
    return all(torch.equal(x, y) for x, y in zip(a.state_dict().values(), b.state_dict().values()))


def test_random_short_starts_from_the_tickets_critic_and_its_own_actor(osmp_run):
    """Algorithm 4.5: the actor's initialisation is the one difference between Ticket and Random Short."""
    out, spec, summary = osmp_run
    assert spec.random_short_critic == "ticket"
    ticket, short = (load_run_agent(out / "seed_0" / b, 0) for b in ("ticket", "random_short"))
    assert _same_networks(ticket.critic, short.critic) and _same_networks(ticket.critic_target, short.critic_target)
    assert not _same_networks(ticket.actor, short.actor)
    assert _same_networks(short.actor, short.actor_target)
    assert "the ticket's critic" in (out / "summary.md").read_text()


def test_random_short_with_a_fresh_critic_is_the_named_ablation(tmp_path):
    spec = PipelineSpec(task="circular_track", preset="test", seeds=(0,), random_short_critic="fresh")
    run_pipeline(spec, tmp_path, quiet=True)
    ticket, short = (load_run_agent(tmp_path / "seed_0" / b, 0) for b in ("ticket", "random_short"))
    assert not _same_networks(ticket.critic, short.critic)
    assert "fresh critic of its own" in (tmp_path / "summary.md").read_text()
    with pytest.raises(ValueError, match="random_short_critic must be one of .*'rewound'"):
        PipelineSpec(random_short_critic="rewound")


def test_rerunning_a_finished_pipeline_skips_every_stage(osmp_run):
    out, spec, summary = osmp_run
    before = {p: p.stat().st_mtime_ns for p in out.rglob("log.jsonl")}
    again = run_pipeline(spec, out, quiet=True)
    assert {p: p.stat().st_mtime_ns for p in out.rglob("log.jsonl")} == before
    assert again["branches"]["ticket"]["J"] == summary["branches"]["ticket"]["J"]


def test_a_different_pipeline_in_the_same_folder_is_refused(osmp_run):
    out, spec, _ = osmp_run
    with pytest.raises(ValueError, match="different pipeline"):
        run_pipeline(PipelineSpec(task="circular_track", preset="test", seeds=(0,), sparsity=0.9), out, quiet=True)


def test_imp_pipeline_prunes_in_rounds_and_can_prune_the_critic(tmp_path, monkeypatch):
    from trikaya_lite.experiment.train import Trainer

    spec = PipelineSpec(
        task="circular_track",
        preset="test",
        method="imp",
        sparsity=0.9,
        rounds=2,
        epochs_between=1,
        prune_critic=True,
        hidden=(20, 20),
        seeds=(1,),
    )
    bars, collect = [], Trainer.collect
    monkeypatch.setattr(
        Trainer, "collect", lambda self, steps, learn, desc: (bars.append(desc), collect(self, steps, learn, desc))
    )
    summary = run_pipeline(spec, tmp_path, quiet=True)
    # the IMP epochs' bars name their pruning round (Algorithm 4.4, lines 9-24)
    assert [d for d in bars if "pruning round" in d] == ["seed 1: pruning round 1", "seed 1: pruning round 2"]
    found = json.loads((tmp_path / "seed_1" / "pruning.json").read_text())
    assert found["rounds_run"] == 2 and len(found["rho_history"]) == 2
    assert found["actor_hidden"] == [2, 2] == found["critic_hidden"]
    assert summary["branches"]["ticket"]["critic_hidden"] == [2, 2]


def test_defaults_follow_tables_5_1_and_5_4():
    assert default_sparsity("circular_track") == ((100, 100), 0.99)
    assert default_sparsity("circular_track", csm=False) == ((200, 200), 0.90)
    assert PipelineSpec(task="circular_track").method == "osmp"
    with pytest.raises(ValueError, match=r"zeta must lie in \(0, 1\)"):
        PipelineSpec(sparsity=1.5)
    with pytest.raises(ValueError, match="method must be"):
        PipelineSpec(method="random")


def test_cli_pipeline_without_csm_uses_table_5_4_and_compares_with_csm_on(osmp_run, tmp_path, capsys):
    from trikaya_lite.cli import main
    from trikaya_lite.experiment.analysis import branch_logs, hypothesis_1

    off = tmp_path / "off"
    assert main(["pipeline", "--preset", "test", "--no-csm", "--out", str(off), "--quiet"]) == 0
    assert "Random Short" in capsys.readouterr().out
    summary = json.loads((off / "summary.json").read_text())
    assert summary["branches"]["full"]["actor_hidden"] == [200, 200]
    assert summary["branches"]["ticket"]["actor_hidden"] == [20, 20]
    gaps = {}
    for side, folder in (("on", osmp_run[0]), ("off", off)):
        logs = branch_logs(folder, json.loads((folder / "pipeline.json").read_text())["seeds"])
        gaps[side] = [logs["full"][s][-1]["J"] - logs["ticket"][s][-1]["J"] for s in logs["full"]]
    h = hypothesis_1(gaps["on"], gaps["off"])  # Section 5.7's comparison of the two folders
    assert h["D"] == pytest.approx(gaps["off"][0] - gaps["on"][0]) and h["verdict"] == "too few seeds"


def test_cli_pipeline_can_use_the_numpy_update(tmp_path):
    from trikaya_lite.cli import main

    out = tmp_path / "numpy"
    assert main(["pipeline", "--preset", "test", "--update-backend", "numpy", "--out", str(out), "--quiet"]) == 0
    spec = json.loads((out / "pipeline.json").read_text())
    assert spec["overrides"] == {"update_backend": "numpy"}
    run = json.loads((out / "seed_0" / "ticket" / "run.json").read_text())
    assert run["config"]["update_backend"] == "numpy"


def test_the_progress_bars_name_the_branch_or_pruning_round_they_train():
    from trikaya_lite.experiment.pipeline import progress_label

    assert progress_label(0, branch="full") == "seed 0: Full"
    assert progress_label(3, branch="ticket") == "seed 3: Ticket (LTH)"
    assert progress_label(1, branch="random_short") == "seed 1: Random Short"
    assert progress_label(2, pruning_round=4) == "seed 2: pruning round 4"
    with pytest.raises(ValueError, match="unknown branch 'short'"):
        progress_label(0, branch="short")
    with pytest.raises(ValueError, match="either a branch or a pruning round"):
        progress_label(0)


def test_run_seed_gives_each_branch_bar_its_name(tmp_path, monkeypatch):
    """The bar of each training run of one seed, in order: Full, Ticket, Random Short (Section 5.1.1)."""
    from trikaya_lite.experiment import pipeline

    labels = []
    monkeypatch.setattr(pipeline, "train", lambda *args, desc, **kwargs: labels.append(desc))
    monkeypatch.setattr(pipeline, "load_run_agent", lambda *args: None)
    seed_dir = tmp_path / "seed_5"
    seed_dir.mkdir()
    (seed_dir / "pruning.json").write_text(json.dumps({"actor_hidden": [1, 1], "critic_hidden": [100, 100]}))
    pipeline.run_seed(PipelineSpec(preset="test"), tmp_path, 5, quiet=True)
    assert labels == ["seed 5: Full", "seed 5: Ticket (LTH)", "seed 5: Random Short"]


# ---------------------------------------------------------------------- lockstep (issue 17 §6)
# The lockstep pipeline against the plain one: every seed's stage is the plain run's arithmetic on
# stacked arrays, so logs and agents are compared with test_lockstep.py's helpers and tolerances
# (bit for bit where BLAS takes one kernel for stacked and single products; on this AMD EPYC the
# two pipelines below agreed bit for bit, 2026-12-18). pruning.json is compared exactly: OSMP keeps
# the top rows by score, which a ~1e-6 difference would change only for a near tie at the cut.
from test_lockstep import assert_logs_close, assert_params_close, files  # noqa: E402

LOCKSTEP_SPEC = PipelineSpec(
    task="circular_track", preset="test", seeds=(0, 1), overrides={"update_backend": "numpy", "steps_per_epoch": 100}
)
BRANCHES = ("full", "ticket", "random_short")


@pytest.fixture(scope="module")
def lockstep_runs(tmp_path_factory):
    """Two seeds through run_pipeline(lockstep=True), and the same seeds through the plain run_seed."""
    from trikaya_lite.experiment.pipeline import run_seed

    root = tmp_path_factory.mktemp("pipeline_lockstep")
    run_pipeline(LOCKSTEP_SPEC, root / "lockstep", quiet=True, lockstep=True)
    for seed in LOCKSTEP_SPEC.seeds:
        run_seed(LOCKSTEP_SPEC, root / "plain", seed, quiet=True)
    return root / "lockstep", root / "plain"


def _assert_seed_like(ours, theirs, seed, branches=BRANCHES):
    assert (ours / "pruning.json").read_text() == (theirs / "pruning.json").read_text()
    for branch in branches:
        assert_logs_close(read_log(ours / branch), read_log(theirs / branch), f"seed {seed} {branch}")
        for which in ("best", "last", 0):
            assert_params_close(
                load_run_agent(ours / branch, which),
                load_run_agent(theirs / branch, which),
                f"seed {seed} {branch} {which}",
            )


def test_the_lockstep_pipeline_is_the_plain_pipeline(lockstep_runs):
    lock, plain = lockstep_runs
    for seed in LOCKSTEP_SPEC.seeds:
        ours, theirs = lock / f"seed_{seed}", plain / f"seed_{seed}"
        assert files(ours) == files(theirs)  # the layout: branches, checkpoints, logs, pruning.json
        for branch in BRANCHES:
            assert json.loads((ours / branch / "run.json").read_text()) == json.loads(
                (theirs / branch / "run.json").read_text()
            )
        _assert_seed_like(ours, theirs, seed)
    found = [json.loads((lock / f"seed_{s}" / "pruning.json").read_text()) for s in LOCKSTEP_SPEC.seeds]
    assert found[0]["actor_hidden"] == [1, 1] and found[0]["actor_survivors"] != found[1]["actor_survivors"]
    assert json.loads((lock / "pipeline.json").read_text()) == LOCKSTEP_SPEC.to_dict()
    assert "Random Short" in json.loads((lock / "summary.json").read_text())["verdict"]


def test_an_interrupted_lockstep_pipeline_resumes(lockstep_runs, tmp_path, monkeypatch):
    """Seed 1's ticket deleted, seed 0's Random Short killed at epoch 2: rerunning finishes both, only them."""
    import shutil

    from trikaya_lite.experiment.pipeline import run_lockstep
    from trikaya_lite.experiment.sweep import run_is_complete
    from trikaya_lite.experiment.train import Trainer

    lock, _ = lockstep_runs
    out = tmp_path / "out"
    shutil.copytree(lock, out)
    shutil.rmtree(out / "seed_1" / "ticket")
    shutil.rmtree(out / "seed_0" / "random_short")
    kept = {p: p.stat().st_mtime_ns for p in out.rglob("log.jsonl")}
    original = Trainer.end_epoch

    def killed(self, row):
        if self.out == out / "seed_0" / "random_short" and row["epoch"] == 2:
            raise KeyboardInterrupt
        return original(self, row)

    monkeypatch.setattr(Trainer, "end_epoch", killed)
    with pytest.raises(KeyboardInterrupt):
        run_lockstep(LOCKSTEP_SPEC, out, LOCKSTEP_SPEC.seeds, quiet=True)
    assert [r["epoch"] for r in read_log(out / "seed_0" / "random_short")] == [0, 1]
    assert not run_is_complete(LOCKSTEP_SPEC, out, 0)
    monkeypatch.setattr(Trainer, "end_epoch", original)
    run_lockstep(LOCKSTEP_SPEC, out, LOCKSTEP_SPEC.seeds, quiet=True)
    assert {p: p.stat().st_mtime_ns for p in kept} == kept  # the finished runs were not touched
    for seed in LOCKSTEP_SPEC.seeds:
        assert run_is_complete(LOCKSTEP_SPEC, out, seed)
        assert files(out / f"seed_{seed}") == files(lock / f"seed_{seed}")
        _assert_seed_like(out / f"seed_{seed}", lock / f"seed_{seed}", seed)


def test_a_lockstep_sweep_runs_a_cell_as_one_job_and_commits_each_seed(lockstep_runs, tmp_path, monkeypatch):
    import shutil

    from trikaya_lite.experiment import sweep as sweep_module

    lock, _ = lockstep_runs
    out = tmp_path / "sweep"
    cell = out / "circular_track_csm-on_z0.99"
    for seed in LOCKSTEP_SPEC.seeds:
        shutil.copytree(lock / f"seed_{seed}", cell / f"seed_{seed}")
    shutil.rmtree(cell / "seed_0" / "random_short")  # both seeds incomplete: one job for the two
    shutil.rmtree(cell / "seed_1" / "ticket")
    jobs, commits = [], []
    run_lockstep = sweep_module.run_lockstep
    monkeypatch.setattr(
        sweep_module,
        "run_lockstep",
        lambda spec, cell_dir, seeds, quiet: (jobs.append(list(seeds)), run_lockstep(spec, cell_dir, seeds, quiet)),
    )
    monkeypatch.setattr(sweep_module, "run_seed", lambda *args, **kwargs: pytest.fail("a per-seed job ran"))
    from trikaya_lite.experiment import sweep_records

    monkeypatch.setattr(sweep_records, "git_commit", lambda paths, message, log: commits.append(message))
    monkeypatch.setattr(sweep_module, "git_repository", lambda out: out)  # tmp_path is no git repository
    sweep = sweep_module.load_sweep(
        {
            "preset": "test",
            "tasks": ["circular_track"],
            "seeds": [0, 1],
            "overrides": dict(LOCKSTEP_SPEC.overrides),
            "out": str(out),
            "cell_reports": False,
            "lockstep": True,
        }
    )
    summary = sweep_module.run_sweep(sweep, workers=1, quiet=True, commit=True)
    assert jobs == [[0, 1]]
    assert summary["runs"] == {"skipped": 0, "ran": 2, "failed": 0}
    assert summary["cells"][cell.name]["complete_seeds"] == [0, 1]
    assert [m for m in commits if "seed" in m] == [f"sweep sweep: {cell.name} seed {s}" for s in (0, 1)]
    assert json.loads((out / "sweep.json").read_text())["lockstep"] is True
    for seed in LOCKSTEP_SPEC.seeds:
        _assert_seed_like(cell / f"seed_{seed}", lock / f"seed_{seed}", seed)


def test_imp_in_lockstep_prunes_each_seed_as_its_plain_run(tmp_path, monkeypatch):
    """IMP's training rounds in lockstep find the survivors the plain find_survivors finds on the same full runs.

    Seeds 1 and 2 peak at the same epoch (2; seed 0 at epoch 0), so they form one group of K = 2.
    Exactly: the unit scores would have to nearly tie at the cut for a ~1e-6 difference to matter.
    """
    from trikaya_lite.experiment import pipeline

    spec = PipelineSpec(
        task="circular_track",
        preset="test",
        method="imp",
        sparsity=0.9,
        rounds=2,
        epochs_between=1,
        prune_critic=True,
        hidden=(20, 20),
        seeds=(1, 2),
        overrides={"update_backend": "numpy", "steps_per_epoch": 100},
    )
    groups, imp_together = [], pipeline._imp_together
    monkeypatch.setattr(
        pipeline, "_imp_together", lambda spec, agents: (groups.append(list(agents)), imp_together(spec, agents))[1]
    )
    pipeline.run_lockstep(spec, tmp_path, spec.seeds, quiet=True)
    assert groups == [[1, 2]]
    for seed in spec.seeds:
        plain = pipeline.find_survivors(spec, tmp_path / f"seed_{seed}" / "full", seed, quiet=True)
        found = json.loads((tmp_path / f"seed_{seed}" / "pruning.json").read_text())
        assert found == json.loads(json.dumps(plain, default=pipeline._jsonable)), f"seed {seed}"
        assert found["rounds_run"] == 2 and found["actor_hidden"] == [2, 2] == found["critic_hidden"]
        assert [r["epoch"] for r in read_log(tmp_path / f"seed_{seed}" / "ticket")] == [0, 1, 2]


def test_a_failing_imp_epoch_in_lockstep_raises_its_own_error(monkeypatch):
    """The seeds' IMP threads wait at a barrier: a crash in the shared epoch surfaces as itself, nothing hangs."""
    from trikaya_lite.experiment import pipeline
    from trikaya_lite.experiment.lockstep import Lockstep
    from trikaya_lite.experiment.train import RunSpec, Trainer

    spec = PipelineSpec(
        preset="test",
        method="imp",
        sparsity=0.9,
        rounds=2,
        hidden=(20, 20),
        seeds=(0, 1),
        overrides={"update_backend": "numpy"},
    )
    agents = {seed: Trainer(RunSpec(spec.full_config(), seed=seed)).agent for seed in spec.seeds}
    collect = Lockstep.collect

    def crashing(self, steps, learn, desc):
        if learn:
            raise RuntimeError("simulated crash in round 1")
        return collect(self, steps, learn, desc)

    monkeypatch.setattr(Lockstep, "collect", crashing)
    with pytest.raises(RuntimeError, match="simulated crash in round 1"):
        pipeline._imp_together(spec, agents)


def test_lockstep_groups_the_seeds_by_ticket_shape(tmp_path, monkeypatch):
    """Seeds whose tickets differ in size cannot be stacked: each shape trains as its own lockstep group."""
    from trikaya_lite.experiment import pipeline

    calls = []
    monkeypatch.setattr(
        pipeline,
        "_train_together",
        lambda spec, config, out, seeds, branch, quiet, initialize=None: calls.append(
            (branch, list(seeds), config.hidden)
        ),
    )
    monkeypatch.setattr(pipeline, "load_run_agent", lambda *args: None)
    for seed, hidden in ((0, [1, 1]), (1, [2, 1]), (2, [1, 1])):
        (tmp_path / f"seed_{seed}").mkdir()
        (tmp_path / f"seed_{seed}" / "pruning.json").write_text(
            json.dumps({"actor_hidden": hidden, "critic_hidden": [100, 100]})
        )
    spec = PipelineSpec(preset="test", seeds=(0, 1, 2), overrides={"update_backend": "numpy"})
    pipeline.run_lockstep(spec, tmp_path, spec.seeds, quiet=True)
    assert calls == [
        ("full", [0, 1, 2], (100, 100)),
        ("ticket", [0, 2], (1, 1)),
        ("random_short", [0, 2], (1, 1)),
        ("ticket", [1], (2, 1)),
        ("random_short", [1], (2, 1)),
    ]


def test_lockstep_needs_ddpg_with_the_numpy_update_and_says_which_setting(tmp_path, capsys):
    from trikaya_lite.cli import main
    from trikaya_lite.experiment.sweep import load_sweep

    torch_update = {"update_backend": "torch"}
    with pytest.raises(ValueError, match="update_backend='numpy'.*got update_backend='torch'"):
        run_pipeline(PipelineSpec(preset="test", overrides=torch_update), tmp_path / "torch", quiet=True, lockstep=True)
    with pytest.raises(ValueError, match="DDPG only.*algo='sac'"):
        run_pipeline(PipelineSpec(preset="test", algo="sac"), tmp_path / "sac", quiet=True, lockstep=True)
    assert not (tmp_path / "torch").exists() and not (tmp_path / "sac").exists()  # refused before writing
    argv = ["pipeline", "--preset", "test", "--lockstep", "--quiet"]
    for extra, fragment in (
        (["--update-backend", "torch"], "got update_backend='torch'"),
        (["--algo", "sac"], "algo='sac'"),
    ):
        assert main(argv + extra + ["--out", str(tmp_path / "cli")]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and fragment in err, err
    sweep = {"preset": "test", "tasks": ["circular_track"], "seeds": [0], "out": str(tmp_path / "s"), "lockstep": True}
    with pytest.raises(ValueError, match="got update_backend='torch'"):
        load_sweep({**sweep, "overrides": torch_update})
    assert load_sweep(sweep).lockstep  # the default update ('auto') runs in lockstep
    with pytest.raises(ValueError, match="algo='sac'"):
        load_sweep({**sweep, "algorithm": ["sac"]})
    with pytest.raises(ValueError, match="sweep key 'lockstep' must be a bool, got 'yes'"):
        load_sweep({**sweep, "lockstep": "yes"})
    assert "lockstep" not in load_sweep({**sweep, "lockstep": False}).to_dict()  # old sweep.json files unchanged


def test_cli_pipeline_lockstep_keeps_the_default_update(tmp_path, monkeypatch, capsys):
    from trikaya_lite.cli import main
    from trikaya_lite.experiment import pipeline

    calls = []
    monkeypatch.setattr(
        pipeline, "run_pipeline", lambda spec, out, quiet, lockstep: calls.append((spec, lockstep)) or {"verdict": "ok"}
    )
    assert main(["pipeline", "--preset", "test", "--seeds", "0", "1", "--lockstep", "--out", str(tmp_path)]) == 0
    assert main(["pipeline", "--preset", "test", "--out", str(tmp_path)]) == 0
    capsys.readouterr()
    (spec, lockstep), (plain_spec, plain_lockstep) = calls
    assert lockstep and spec.overrides == {} and spec.seeds == (0, 1)  # the default ('auto') can run in lockstep
    assert not plain_lockstep and plain_spec.overrides == {}
    assert spec.full_config().update_backend == plain_spec.full_config().update_backend == "auto"
