"""Lockstep multi-seed training (docs/speed.md): K seeds at once equal K plain runs, folders, resume, errors.

Bit for bit or to a tolerance (docs/reliability.md): seed k of a K-seed batch runs the same operations as its plain
run, but on stacked arrays, and OpenBLAS (DYNAMIC_ARCH) may pick another kernel for a stacked matmul than
for a single one, with another summation order. On Intel Xeon the two agree bit for bit; on an AMD EPYC
(measured 2026-12-18, this file's CONFIG, seeds 0, 3, 5) seed 3 of K = 3 ends 300 updates with parameters
5.6e-6 from its plain run (max |difference|; 8.6e-7 for seed 5, 0 for seed 0) and log values within 7e-8
(R), 2e-8 (J), 3e-8 (losses); Planar Hit through its own envs 7.5e-9 and logs equal. So comparisons across
different shapes use PARAM_ATOL and LOG_RTOL/LOG_ATOL (about 20x the measured spread); counters, epochs
and files stay exact. Where both sides take the same shapes in one process (a resumed run against an
uninterrupted one, see test_experiment_train.py) the suite still asserts equality bit for bit.
"""

import json
import math

import pytest
import torch

from trikaya_lite.agents import DDPG, Actor, Critic
from trikaya_lite.cli import main
from trikaya_lite.experiment import VOLATILE_COLUMNS, Trainer, load_run_agent, preset_config, read_log, train
from trikaya_lite.experiment import lockstep
from trikaya_lite.experiment.lockstep import BatchedDDPG, Lockstep, train_lockstep

torch.set_num_threads(1)

CONFIG = preset_config("test", steps_per_epoch=150, update_backend="numpy")  # 2 epochs: 300 updates, [100, 100]
SEEDS = (0, 3, 5)


PARAM_ATOL = 1e-4  # measured 5.6e-6 after 300 updates on AMD EPYC, 0 on Intel Xeon
LOG_RTOL, LOG_ATOL = 1e-6, 1e-6  # measured 7e-8 absolute on R (|R| ~ 10-100), 3e-8 on the losses


def stable(rows):
    return [{k: v for k, v in row.items() if k not in VOLATILE_COLUMNS} for row in rows]


def assert_logs_close(ours, theirs, what=""):
    """The reproducible columns: integers (epoch, steps, updates) exact, floats to LOG_RTOL / LOG_ATOL."""
    ours, theirs = stable(ours), stable(theirs)
    assert [sorted(r) for r in ours] == [sorted(r) for r in theirs], what
    for a, b in zip(ours, theirs):
        for key, value in a.items():
            other = b[key]
            if isinstance(value, float) and isinstance(other, float):
                assert math.isclose(value, other, rel_tol=LOG_RTOL, abs_tol=LOG_ATOL), (
                    what,
                    a["epoch"],
                    key,
                    value,
                    other,
                )
            else:
                assert value == other, (what, a["epoch"], key, value, other)


def assert_params_close(ours, theirs, what=""):
    torch.testing.assert_close(params(ours), params(theirs), atol=PARAM_ATOL, rtol=0, msg=lambda m: f"{what}: {m}")


def params(agent):
    return torch.cat([p.detach().flatten() for net in DDPG.NETWORKS for p in getattr(agent, net).parameters()])


def adam_state(agent):
    state = agent.state_dict()
    return [
        t
        for name in ("actor_optim", "critic_optim")
        for entry in state[name]["state"].values()
        for t in (entry["exp_avg"], entry["exp_avg_sq"], entry["step"])
    ]


def files(out):
    return sorted(str(p.relative_to(out)) for p in out.rglob("*") if p.is_file())


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Three seeds in lockstep, and each seed's plain run (numpy update) in its own folder."""
    root = tmp_path_factory.mktemp("lockstep")
    lockstep = train_lockstep(CONFIG, root / "lockstep", SEEDS, quiet=True)
    plain = {seed: train(CONFIG, root / "plain" / f"seed_{seed}", seed=seed, quiet=True) for seed in SEEDS}
    return root, lockstep, plain


def test_one_seed_in_lockstep_is_the_plain_run(runs):
    ours, plain = train_lockstep(CONFIG, None, [SEEDS[2]], quiet=True)[SEEDS[2]], runs[2][SEEDS[2]]
    assert ours.agent.updates == plain.agent.updates == 300
    assert_params_close(ours.agent, plain.agent)  # bit for bit on the machines measured, but shapes differ
    assert_logs_close(ours.history, plain.history)


def test_each_seed_in_lockstep_follows_its_own_plain_run(runs):
    """The proof that batching does not mix seeds: seed k of K = 3 is seed k's plain run, every epoch."""
    _, lockstep, plain = runs
    assert set(lockstep) == set(SEEDS)
    for seed in SEEDS:
        assert_params_close(lockstep[seed].agent, plain[seed].agent, f"seed {seed}")
        for a, b in zip(adam_state(lockstep[seed].agent), adam_state(plain[seed].agent)):
            torch.testing.assert_close(a, b, atol=PARAM_ATOL**2, rtol=1e-3)  # moments of gradients that differ so
        assert_logs_close(lockstep[seed].history, plain[seed].history, f"seed {seed}")
        assert lockstep[seed].best["epoch"] == plain[seed].best["epoch"]
    finals = [params(lockstep[seed].agent) for seed in SEEDS]
    assert not torch.equal(finals[0], finals[1]) and not torch.equal(finals[1], finals[2])  # seeds do differ


def test_per_seed_folders_hold_what_plain_runs_write(runs):
    root, lockstep, _ = runs
    assert sorted(p.name for p in (root / "lockstep").iterdir()) == [f"seed_{seed}" for seed in SEEDS]
    for seed in SEEDS:
        ours, theirs = root / "lockstep" / f"seed_{seed}", root / "plain" / f"seed_{seed}"
        assert files(ours) == files(theirs)
        assert json.loads((ours / "run.json").read_text()) == json.loads((theirs / "run.json").read_text())
        assert (ours / "log.csv").read_text().splitlines()[0] == (theirs / "log.csv").read_text().splitlines()[0]
        assert stable(read_log(ours)) == stable(lockstep[seed].history)  # the same process wrote both: exact
        assert_logs_close(read_log(ours), read_log(theirs), f"seed {seed}")
        for which in ("best", "last", 0, 1, 2):
            agent = load_run_agent(ours, which)
            assert agent.seed == seed and agent.config.update_backend == "numpy"
            assert_params_close(agent, load_run_agent(theirs, which), f"seed {seed}, {which}")


def test_a_finished_lockstep_run_is_complete_for_plain_train_and_for_lockstep(runs):
    root, lockstep, _ = runs
    out = root / "lockstep"
    mtimes = {p: p.stat().st_mtime_ns for p in out.rglob("*") if p.is_file()}
    again = train(CONFIG, out / f"seed_{SEEDS[1]}", seed=SEEDS[1], quiet=True)
    assert again.history == lockstep[SEEDS[1]].history
    assert torch.equal(params(again.agent), params(lockstep[SEEDS[1]].agent))
    all_again = train_lockstep(CONFIG, out, SEEDS, quiet=True)
    assert {p: p.stat().st_mtime_ns for p in out.rglob("*") if p.is_file()} == mtimes  # nothing rewritten
    assert all(all_again[seed].history == lockstep[seed].history for seed in SEEDS)


def test_a_crash_mid_epoch_resumes_exactly(tmp_path, runs, monkeypatch):
    _, reference, _ = runs
    calls, original = {"n": 0}, BatchedDDPG.update

    def crashing_update(self):
        calls["n"] += 1
        if calls["n"] == 200:  # in the middle of epoch 2 (updates 151-300)
            raise RuntimeError("simulated crash")
        return original(self)

    monkeypatch.setattr(BatchedDDPG, "update", crashing_update)
    with pytest.raises(RuntimeError, match="simulated crash"):
        train_lockstep(CONFIG, tmp_path, SEEDS[:2], quiet=True)
    assert all([r["epoch"] for r in read_log(tmp_path / f"seed_{seed}")] == [0, 1] for seed in SEEDS[:2])
    monkeypatch.setattr(BatchedDDPG, "update", original)
    resumed = train_lockstep(CONFIG, tmp_path, SEEDS[:2], quiet=True)
    for seed in SEEDS[:2]:  # K = 2 here, 3 in the reference: other shapes, so to the tolerance
        assert_logs_close(read_log(tmp_path / f"seed_{seed}"), reference[seed].history, f"seed {seed}")
        assert_params_close(resumed[seed].agent, reference[seed].agent, f"seed {seed}")


def test_seeds_left_behind_by_a_crash_between_checkpoints_catch_up_exactly(tmp_path, runs, monkeypatch):
    """Killed while writing epoch 1's checkpoints: seed 0 has them, seed 3 resumes from epoch 0 and catches up."""
    _, reference, _ = runs
    original = Trainer.end_epoch

    def crashing_end_epoch(self, row):
        if row["epoch"] == 1 and self.spec.seed == SEEDS[1]:
            raise KeyboardInterrupt
        return original(self, row)

    monkeypatch.setattr(Trainer, "end_epoch", crashing_end_epoch)
    with pytest.raises(KeyboardInterrupt):
        train_lockstep(CONFIG, tmp_path, SEEDS[:2], quiet=True)
    assert [len(read_log(tmp_path / f"seed_{seed}")) for seed in SEEDS[:2]] == [2, 1]
    monkeypatch.setattr(Trainer, "end_epoch", original)
    groups, original_init = [], Lockstep.__init__

    def recording_init(self, trainers):
        groups.append([t.spec.seed for t in trainers])
        original_init(self, trainers)

    monkeypatch.setattr(Lockstep, "__init__", recording_init)
    resumed = train_lockstep(CONFIG, tmp_path, SEEDS[:2], quiet=True)
    assert groups == [[3], [0, 3]]  # epoch 1 for the seed behind alone, then both
    for seed in SEEDS[:2]:  # groups of 1 and 2 against a reference of 3: to the tolerance
        assert_logs_close(read_log(tmp_path / f"seed_{seed}"), reference[seed].history, f"seed {seed}")
        assert_params_close(resumed[seed].agent, reference[seed].agent, f"seed {seed}")


@pytest.mark.parametrize(
    "seeds, fragment",
    [
        ([], "seeds is empty"),
        ([0, 1, 1], "distinct, got [1]"),
        ([0, -2], "integers >= 0, got [-2]"),
        (3, "list of integers"),
    ],
)
def test_bad_seeds_are_refused_by_name(seeds, fragment):
    with pytest.raises(ValueError) as error:
        train_lockstep(CONFIG, None, seeds, quiet=True)
    assert fragment in str(error.value)


def test_a_torch_update_config_or_another_algorithm_is_refused():
    with pytest.raises(ValueError, match=r"update_backend must be one of \('numpy', 'compiled', 'auto'\), got 'torch'"):
        train_lockstep(preset_config("test", update_backend="torch"), None, [0], quiet=True)
    sac = pytest.importorskip("trikaya_lite.agents.sac")
    with pytest.raises(ValueError, match="lockstep supports DDPG only"):
        train_lockstep(sac.SACConfig(), None, [0], quiet=True)


def test_agents_of_different_shapes_are_refused_before_anything_is_written(tmp_path):
    def shrink_seed_1(seed, agent):
        if seed == 1:
            agent.set_networks(Actor(4, 1, (9, 9)), Critic(4, 1, (9, 9)))

    with pytest.raises(ValueError, match=r"one shape.*seed 1.*\(9, 4\)"):
        train_lockstep(CONFIG, tmp_path / "run", [0, 1], quiet=True, initialize=shrink_seed_1)
    assert not (tmp_path / "run").exists()
    with pytest.raises(ValueError, match="needs at least one agent"):
        BatchedDDPG([])


@pytest.mark.slow
def test_cli_lockstep_trains_the_seeds_and_needs_them(tmp_path, capsys):
    out = tmp_path / "runs"
    argv = ["train", "--preset", "test", "--hidden", "9", "9", "--epochs", "1", "--quiet", "--out", str(out)]
    assert main(argv + ["--seeds", "2", "4", "--lockstep"]) == 0
    text = capsys.readouterr().out
    assert "done: seed 2" in text and "done: seed 4" in text
    assert [r["epoch"] for r in read_log(out / "seed_4")] == [0, 1]
    assert load_run_agent(out / "seed_2", "last").config.update_backend == "auto"  # the default: compiled for [9, 9]
    # the same seeds one after another, plain path and the same (default) update: the same numbers
    assert main(argv[:-1] + [str(tmp_path / "plain"), "--seeds", "2", "4"]) == 0
    capsys.readouterr()
    assert_logs_close(read_log(tmp_path / "plain" / "seed_4"), read_log(out / "seed_4"))
    for extra, fragment in (
        (["--lockstep"], "--lockstep needs --seeds"),
        (["--lockstep", "--seeds", "1", "--update-backend", "torch"], "got 'torch'"),
        (["--lockstep", "--seeds", "1", "1"], "distinct"),
    ):
        assert main(argv + extra) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and fragment in err, err


@pytest.mark.parametrize("vectorised", [True, False], ids=["vector env", "plain envs"])
def test_planar_hit_in_lockstep_is_its_plain_runs(tmp_path, monkeypatch, vectorised):
    """Planar Hit in lockstep through its vectorised env, and through the seeds' own envs (the path of a task
    without a vectorised version, forced here), gives each seed its plain run."""
    if not vectorised:
        monkeypatch.setattr(lockstep, "supports_vector", lambda task, backend: False)
    config = preset_config(
        "test", epochs=1, steps_per_epoch=80, warmup=64, batch_size=32, update_backend="numpy", hidden=[9, 9]
    )
    ours = train_lockstep(config, None, [1, 2], task="planar_hit", quiet=True)
    for seed in (1, 2):
        plain = train(config, None, seed=seed, task="planar_hit", quiet=True)
        assert_params_close(ours[seed].agent, plain.agent, f"seed {seed}")  # measured 7.5e-9 on AMD EPYC
        assert_logs_close(ours[seed].history, plain.history, f"seed {seed}")


@pytest.mark.filterwarnings(
    "ignore:overflow encountered:RuntimeWarning", "ignore:invalid value encountered:RuntimeWarning"
)
def test_a_diverging_seed_in_lockstep_is_named():
    """A learning rate of 1e9 makes the actors non-finite: the error says training diverged, not 'actions must be finite'."""
    config = preset_config("test", actor_lr=1e9, critic_lr=1e9, update_backend="numpy")
    with pytest.raises(ValueError, match=r"training diverged at epoch 1 \(seed [01]\)"):
        train_lockstep(config, None, [0, 1], quiet=True)


@pytest.mark.parametrize("backend", ["compiled", "auto"])
def test_compiled_kernel_in_lockstep_is_its_plain_runs(backend):
    """With update_backend='compiled' (or 'auto', which takes it for [9, 9] networks) each seed's update is its own
    loop iteration (no stacked BLAS product), so seeds trained together equal their plain runs: parameters, Adam
    moments and logs exactly."""
    config = preset_config(
        "test", epochs=1, steps_per_epoch=80, warmup=64, batch_size=32, update_backend=backend, hidden=[9, 9]
    )
    ours = train_lockstep(config, None, [1, 2], task="planar_hit", quiet=True)
    for seed in (1, 2):
        plain = train(config, None, seed=seed, task="planar_hit", quiet=True)
        assert ours[seed].agent.updates == plain.agent.updates > 0
        assert torch.equal(params(ours[seed].agent), params(plain.agent)), f"seed {seed}"
        assert all(torch.equal(a, b) for a, b in zip(adam_state(ours[seed].agent), adam_state(plain.agent)))
        assert stable(ours[seed].history) == stable(plain.history)


# ---------------------------------------------------------------- jobs that share their epochs
def test_jobs_in_lockstep_share_every_epoch_and_finish_cleanly():
    """300 times over: a job that finishes right after its last epoch must not break the others' release
    (breaking the barrier on finishing failed 300 of 300 such runs, and 1 in ~7 real IMP runs under load)."""
    from trikaya_lite.experiment.lockstep import run_jobs_in_lockstep

    for _ in range(300):
        epochs = []

        def job(wait, name):
            for _ in range(3):
                wait()
            return name

        results = run_jobs_in_lockstep(
            {k: (lambda wait, k=k: job(wait, k)) for k in range(3)}, lambda: epochs.append(1)
        )
        assert results == {0: 0, 1: 1, 2: 2} and len(epochs) == 3


def test_a_job_that_wants_more_epochs_than_the_others_is_named_not_left_waiting():
    from trikaya_lite.experiment.lockstep import run_jobs_in_lockstep

    def job(wait, epochs):
        for _ in range(epochs):
            wait()

    with pytest.raises(RuntimeError, match=r"jobs \['long'\] waited for another epoch after jobs \['short'\]"):
        run_jobs_in_lockstep({"short": lambda wait: job(wait, 1), "long": lambda wait: job(wait, 2)}, lambda: None)


def test_a_failing_job_raises_its_own_error_and_releases_the_others():
    from trikaya_lite.experiment.lockstep import run_jobs_in_lockstep

    def failing(wait):
        wait()
        raise ValueError("job 'bad' failed after one epoch")

    def waiting(wait):
        for _ in range(3):
            wait()

    with pytest.raises(ValueError, match="job 'bad' failed"):
        run_jobs_in_lockstep({"bad": failing, "good": waiting}, lambda: None)
