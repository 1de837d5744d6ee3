"""The training loop (Algorithms 4.1/4.3) on the `test` preset: logs, checkpoints, resume, refusals."""

import csv
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import torch

from trikaya_lite.agents import DDPG
from trikaya_lite.agents.sac import SAC
from trikaya_lite.experiment import (
    COLUMNS,
    VOLATILE_COLUMNS,
    PRESETS,
    RunSpec,
    Trainer,
    latest_state,
    load_run_agent,
    preset_config,
    read_log,
    train,
)
from trikaya_lite.experiment.checkpoints import checkpoint_exists
from trikaya_lite.fast import FastDDPG

torch.set_num_threads(1)

ATACOM_TOLERANCE = 0.05  # C_max of every ATACOM evaluation so far stays below 0.016 (docs)


def stable(rows):
    """The reproducible columns of log rows (all but wall time, CPU load and memory)."""
    return [{k: v for k, v in row.items() if k not in VOLATILE_COLUMNS} for row in rows]


def params(agent):
    return torch.cat(
        [
            p.detach().flatten()
            for net in (agent.actor, agent.critic, agent.actor_target, agent.critic_target)
            for p in net.parameters()
        ]
    )


@pytest.fixture(scope="module")
def finished_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("runs") / "full"
    return out, train("test", out, seed=0, quiet=True)


def test_presets_are_data_and_thesis_is_table_5_2():
    assert set(PRESETS) == {"thesis", "classroom", "test"}
    thesis = preset_config("thesis")
    assert (thesis.epochs, thesis.steps_per_epoch, thesis.episodes_per_test, thesis.warmup) == (50, 5000, 25, 5000)
    assert preset_config("test", epochs=3).epochs == 3
    with pytest.raises(ValueError, match="unknown preset"):
        preset_config("huge")
    with pytest.raises(ValueError, match="unknown DDPGConfig fields"):
        preset_config("test", learning_rate=1.0)


@pytest.mark.slow
def test_run_writes_one_log_row_per_epoch(finished_run):
    out, result = finished_run
    rows = read_log(out)
    assert [r["epoch"] for r in rows] == [0, 1, 2]
    assert [r["env_steps"] for r in rows] == [100, 300, 500] and [r["updates"] for r in rows] == [0, 200, 400]
    with open(out / "log.csv") as f:
        table = list(csv.DictReader(f))
    assert tuple(table[0]) == COLUMNS
    assert [float(r["J"]) for r in table] == [r["J"] for r in rows] == [r["J"] for r in result.history]
    for row in rows:
        assert row["C_max"] < ATACOM_TOLERANCE
        assert row["wall_time_s"] > 0 and row["peak_rss_mb"] > 0 and row["cpu_percent"] >= 0


def test_checkpoints_for_rewinding_best_and_last(finished_run):
    out, result = finished_run
    ckpt = out / "checkpoints"
    for stem in ("epoch_000", "epoch_001", "epoch_002", "best", "last_epoch_0002"):
        assert checkpoint_exists(ckpt / stem), stem
    assert sorted(p.name for p in ckpt.glob("last_epoch_*.json")) == ["last_epoch_0002.json"]
    spec = RunSpec(preset_config("test"))
    fresh = DDPG.for_env(Trainer(spec).env, spec.config, seed=0)
    assert torch.equal(params(load_run_agent(out, 0)), params(fresh))  # epoch 0 = initial weights
    assert torch.equal(params(load_run_agent(out, "last")), params(result.agent))
    best_epoch = max(result.history, key=lambda r: r["J"])["epoch"]
    assert result.best["epoch"] == best_epoch
    assert torch.equal(params(load_run_agent(out, "best")), params(load_run_agent(out, best_epoch)))
    with pytest.raises(ValueError, match="which"):
        load_run_agent(out, "first")


def test_same_command_on_a_finished_run_returns_its_history(finished_run):
    out, result = finished_run
    mtimes = {p: p.stat().st_mtime_ns for p in out.rglob("*") if p.is_file()}
    again = train("test", out, seed=0, quiet=True)
    assert {p: p.stat().st_mtime_ns for p in out.rglob("*") if p.is_file()} == mtimes  # nothing rewritten
    assert again.history == result.history
    assert torch.equal(params(again.agent), params(result.agent))


def test_a_different_run_in_the_same_out_is_refused(finished_run):
    out, _ = finished_run
    with pytest.raises(ValueError, match="seed: 0 there, 1 now"):
        train("test", out, seed=1, quiet=True)


@pytest.fixture(scope="module")
def uninterrupted(finished_run, tmp_path_factory):
    """An uninterrupted `test`-preset run of seed 0 per algorithm (DDPG: the module's finished run)."""
    sac = tmp_path_factory.mktemp("runs") / "sac"
    return {"ddpg": finished_run[1], "sac": train("test", sac, seed=0, quiet=True, algo="sac")}


def learned_tensors(agent):
    """Every learned tensor of a DDPG or SAC agent: its networks and targets, and SAC's temperature."""
    tensors = [
        p.detach().flatten()
        for _, net in sorted(vars(agent).items())
        if isinstance(net, torch.nn.Module)
        for p in net.parameters()
    ]
    alpha = getattr(agent, "log_alpha", None)
    return torch.cat(tensors + ([alpha.detach().reshape(1)] if alpha is not None else []))


@pytest.mark.slow
@pytest.mark.parametrize("algo, agent_class", [("ddpg", FastDDPG), ("sac", SAC)])  # DDPG on its default update
def test_crash_mid_epoch_then_resume_gives_the_same_log_and_agent(
    algo, agent_class, tmp_path, uninterrupted, monkeypatch
):
    reference = uninterrupted[algo]
    calls = {"n": 0}
    original_update = agent_class.update

    def crashing_update(self, batch=None):
        calls["n"] += 1
        if calls["n"] == 300:  # in the middle of epoch 2
            raise RuntimeError("simulated crash")
        return original_update(self, batch)

    monkeypatch.setattr(agent_class, "update", crashing_update)
    with pytest.raises(RuntimeError, match="simulated crash"):
        train("test", tmp_path / "run", seed=0, quiet=True, algo=algo)
    assert [r["epoch"] for r in read_log(tmp_path / "run")] == [0, 1]
    monkeypatch.setattr(agent_class, "update", original_update)
    resumed = train("test", tmp_path / "run", seed=0, quiet=True, algo=algo)
    assert isinstance(resumed.agent, agent_class)
    assert stable(read_log(tmp_path / "run")) == stable(reference.history)
    assert torch.equal(learned_tensors(resumed.agent), learned_tensors(reference.agent))


def test_initialize_hook_changes_the_fresh_agent_before_epoch_0(tmp_path):
    calls = []

    def mask_half(agent):
        calls.append(agent)
        mask = torch.ones(100)
        mask[50:] = 0
        agent.actor.set_row_masks(mask, torch.ones(100))

    train(preset_config("test", epochs=1), tmp_path / "run", seed=0, quiet=True, initialize=mask_half)
    assert len(calls) == 1 and isinstance(calls[0], DDPG)
    assert load_run_agent(tmp_path / "run", 0).actor.mask1.sum() == 50


def test_terminated_transitions_are_stored_as_terminal_truncated_ones_are_not():
    trainer = Trainer(RunSpec(preset_config("test", warmup=0)))
    env, step = trainer.env, trainer.env.step
    horizon = env.task.horizon

    def step_with_terminations(action):
        obs, reward, terminated, truncated, info = step(action)
        return obs, reward, terminated or env.steps == 50, truncated and env.steps != 50, info

    env.step = step_with_terminations
    trainer.collect(260, learn=False, desc="")
    flags = trainer.agent.replay.terminated[: trainer.agent.replay.size]
    assert np.flatnonzero(flags).tolist() == [49, 99, 149, 199, 249]  # every episode terminates at step 50...
    trainer2 = Trainer(RunSpec(preset_config("test", warmup=0)))
    trainer2.collect(horizon + 5, learn=False, desc="")
    assert trainer2.agent.replay.terminated[: horizon + 5].sum() == 0  # ...a time limit is not terminal


def test_latest_state_skips_a_corrupt_last_checkpoint(finished_run, tmp_path):
    out, _ = finished_run
    copy = tmp_path / "copy"
    (copy / "checkpoints").mkdir(parents=True)
    for p in (out / "checkpoints").glob("last_epoch_0002.*"):
        (copy / "checkpoints" / p.name).write_bytes(p.read_bytes())
    assert latest_state(copy) == copy / "checkpoints" / "last_epoch_0002"
    (copy / "checkpoints" / "last_epoch_0002.pt").write_bytes(b"garbage")
    assert latest_state(copy) is None


@pytest.mark.slow
def test_sigkill_mid_run_and_the_same_command_resumes_with_an_identical_log(tmp_path):
    """A real process killed with SIGKILL in the middle of epoch 2, then restarted with the same command."""
    out, ref = tmp_path / "killed", tmp_path / "reference"
    budget = ["--preset", "test", "--epochs", "4", "--steps-per-epoch", "300", "--seed", "5", "--quiet"]
    command = [sys.executable, "-m", "trikaya_lite", "train", *budget, "--out", str(out)]
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    proc = subprocess.Popen(command, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    log, deadline = out / "log.jsonl", time.time() + 120

    def epoch_1_logged():  # its resume state and its log row are written (the row last)
        return log.exists() and len(log.read_text().splitlines()) >= 2

    while not epoch_1_logged() and proc.poll() is None and time.time() < deadline:
        time.sleep(0.01)
    time.sleep(0.3)  # into epoch 2's training steps
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert proc.returncode == -signal.SIGKILL, proc.stderr.read().decode()
    assert not (out / "checkpoints" / "last_epoch_0004.json").exists(), "the run finished before the kill"
    completed_before = [r["epoch"] for r in read_log(out)]
    assert 1 in completed_before and 4 not in completed_before
    subprocess.run(command, env=env, check=True, stdout=subprocess.DEVNULL)
    reference = train(preset_config("test", epochs=4, steps_per_epoch=300), ref, seed=5, quiet=True)
    assert [r["epoch"] for r in read_log(out)] == [0, 1, 2, 3, 4]
    assert stable(read_log(out)) == stable(reference.history) == stable(read_log(ref))
    drop = [COLUMNS.index(c) for c in VOLATILE_COLUMNS]
    with open(out / "log.csv") as a, open(ref / "log.csv") as b:
        rows_a, rows_b = list(csv.reader(a)), list(csv.reader(b))
    assert [[c for i, c in enumerate(r) if i not in drop] for r in rows_a] == [
        [c for i, c in enumerate(r) if i not in drop] for r in rows_b
    ]


# ---------------------------------------------------------------------- issue 19: resume that never throws work away
def _copy_run(out, to):
    import shutil

    shutil.copytree(out, to, ignore=shutil.ignore_patterns(".lock"))
    return to


def _truncate(path):
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])


@pytest.mark.slow
def test_an_unreadable_newest_state_falls_back_to_the_newest_readable_one(tmp_path, finished_run, monkeypatch, capsys):
    """§1: a truncated last_epoch_0002.pt used to restart the run at epoch 0 (log 0 1 2 0 1 2)."""
    _, reference = finished_run
    out = tmp_path / "run"
    monkeypatch.setattr(Trainer, "remove_older_states", lambda self, epoch: None)  # as if killed before removal
    train("test", out, seed=0, quiet=True)
    monkeypatch.undo()
    assert len(list((out / "checkpoints").glob("last_epoch_*.json"))) == 3
    _truncate(out / "checkpoints" / "last_epoch_0002.pt")
    capsys.readouterr()
    resumed = train("test", out, seed=0, quiet=True)
    err = capsys.readouterr().err
    assert "from last_epoch_0001" in err and "last_epoch_0002.pt" in err
    assert [r["epoch"] for r in read_log(out)] == [0, 1, 2]
    assert stable(read_log(out)) == stable(reference.history)
    assert torch.equal(params(resumed.agent), params(reference.agent))
    assert sorted(p.name for p in (out / "checkpoints").glob("last_epoch_*.json")) == ["last_epoch_0002.json"]


def test_with_no_readable_state_the_run_is_refused_naming_the_file(tmp_path, finished_run):
    out = _copy_run(finished_run[0], tmp_path / "run")
    _truncate(out / "checkpoints" / "last_epoch_0002.pt")
    log_before = (out / "log.csv").read_text()
    with pytest.raises(ValueError, match=r"cannot resume .*last_epoch_0002\.pt"):
        train("test", out, seed=0, quiet=True)
    assert (out / "log.csv").read_text() == log_before  # nothing appended


def test_a_log_with_epochs_and_no_resume_state_is_never_appended_to(tmp_path, finished_run):
    import shutil

    out = _copy_run(finished_run[0], tmp_path / "run")
    shutil.rmtree(out / "checkpoints")
    with pytest.raises(ValueError, match=r"log\.jsonl already holds epochs"):
        train("test", out, seed=0, quiet=True)
    assert [r["epoch"] for r in read_log(out)] == [0, 1, 2]


def test_a_new_state_that_does_not_read_back_keeps_the_older_one(tmp_path, monkeypatch):
    import importlib

    train_module = importlib.import_module("trikaya_lite.experiment.train")
    original = train_module.load_checkpoint

    def unreadable_epoch_1(stem, *args):
        if str(stem).endswith("last_epoch_0001"):
            raise ValueError(f"checkpoint {stem}.pt cannot be read safely: simulated")
        return original(stem, *args)

    monkeypatch.setattr(train_module, "load_checkpoint", unreadable_epoch_1)
    with pytest.raises(ValueError, match="simulated"):
        train(preset_config("test", epochs=1), tmp_path / "run", seed=0, quiet=True)
    assert (tmp_path / "run" / "checkpoints" / "last_epoch_0000.json").exists()


# ---------------------------------------------------------------------- issue 19: one writer, sane folders
def test_a_locked_run_folder_is_refused_and_pipeline_and_sweep_folders_too(tmp_path):
    from trikaya_lite.experiment.folders import FolderInUse, locked
    from trikaya_lite.experiment.pipeline import PipelineSpec, run_pipeline
    from trikaya_lite.experiment.sweep import load_sweep, run_sweep

    out = tmp_path / "run"
    out.mkdir()
    with locked(out):
        with pytest.raises(FolderInUse, match="is in use by another process"):
            train("test", out, seed=0, quiet=True)
        with pytest.raises(FolderInUse, match="pipeline folder .* is in use"):
            run_pipeline(PipelineSpec(preset="test"), out, quiet=True)
        sweep = load_sweep({"preset": "test", "tasks": ["circular_track"], "seeds": [0], "out": str(out)})
        with pytest.raises(FolderInUse, match="sweep folder .* is in use"):
            run_sweep(sweep, workers=1, quiet=True)
    assert not (out / "run.json").exists() and not (out / "pipeline.json").exists()
    sweep = load_sweep({"preset": "test", "tasks": ["circular_track"], "seeds": [0], "out": str(tmp_path / "s")})
    cell = tmp_path / "s" / next(iter(sweep.cells()))
    cell.mkdir(parents=True)
    with locked(cell):  # e.g. `trikaya pipeline --out` on one of the sweep's cells
        with pytest.raises(FolderInUse, match="sweep cell .* is in use"):
            run_sweep(sweep, workers=1, quiet=True)


@pytest.mark.parametrize("out", ["", "   "])
def test_an_empty_out_is_refused(out, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ValueError, match="must name a folder"):
        train("test", out, seed=0, quiet=True)
    assert list(tmp_path.iterdir()) == []


def test_a_corrupt_run_json_is_named(tmp_path, finished_run):
    out = _copy_run(finished_run[0], tmp_path / "run")
    (out / "run.json").write_text('{"task": "circular')
    with pytest.raises(ValueError, match=r"run\.json is corrupt"):
        train("test", out, seed=0, quiet=True)
    with pytest.raises(ValueError, match=r"run\.json is corrupt"):
        load_run_agent(out, "best")


def test_a_checkpoint_from_another_run_is_refused_naming_both(tmp_path, finished_run):
    """§6: export wrote a [5, 5] actor out of a [100, 100] run when its best pair had been swapped."""
    out = _copy_run(finished_run[0], tmp_path / "run")
    small = tmp_path / "small"
    train(preset_config("test", epochs=0, hidden=(5, 5)), small, seed=0, quiet=True)
    for suffix in (".pt", ".json"):
        (out / "checkpoints" / f"best{suffix}").write_bytes((small / "checkpoints" / f"best{suffix}").read_bytes())
    with pytest.raises(
        ValueError,
        match=r"best\.json does not belong to the run in .*run\.json: hidden \[5, 5\] "
        r"there, \[100, 100\] in run\.json",
    ):
        load_run_agent(out, "best")
    from trikaya_lite.experiment.train import _check_belongs_to_run

    agent = load_run_agent(out, 1)
    with pytest.raises(ValueError, match=r"task 'planar_hit' there, 'circular_track' in run\.json"):
        _check_belongs_to_run(out, out / "checkpoints" / "epoch_001", agent, {"run": {"task": "planar_hit"}})


def test_a_diverging_run_says_so(tmp_path):
    """§12: --lr 1e9 reported 'action must be finite' from inside the environment."""
    with pytest.raises(
        ValueError,
        match=r"training diverged at epoch 1 \(non-finite parameters\); lower the "
        r"learning rate",
    ):
        train(preset_config("test", epochs=2, actor_lr=1e9, critic_lr=1e9), tmp_path / "run", seed=0, quiet=True)
