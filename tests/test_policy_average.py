"""``policy_average_epochs`` W: the evaluated, best and kept policy is the weight mean of the last W epochs' actors,
and learning is untouched by it (docs/learning_hockey.md section 15)."""

import numpy as np
import pytest
import torch

from trikaya_lite import make
from trikaya_lite.experiment.evaluate import evaluate
from trikaya_lite.experiment.lockstep import lockstep_config, train_lockstep
from trikaya_lite.experiment.presets import preset_config
from trikaya_lite.experiment.train import average_actor_states, kept_actors, load_run_agent, read_run_spec, train

EPOCHS = 4  # epochs 0..4: the window of 3 slides twice


def config(window: int):
    return preset_config("test", epochs=EPOCHS, policy_average_epochs=window)


def trained_tensors(agent) -> torch.Tensor:
    nets = (agent.actor, agent.critic, agent.actor_target, agent.critic_target)
    return torch.cat([p.detach().flatten() for net in nets for p in net.parameters()])


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """The same seed trained with W = 1 (the thesis) and W = 3, both keeping every epoch's evaluated actor."""
    root = tmp_path_factory.mktemp("average")
    return {
        window: (root / f"w{window}", train(config(window), root / f"w{window}", seed=5, keep_last_actors=EPOCHS + 1))
        for window in (1, 3)
    }


def test_learning_is_the_same_with_and_without_the_average(runs):
    """The average is only evaluated: the trained networks, targets and replay of W = 3 are W = 1's bit for bit."""
    (_, plain), (_, averaged) = runs[1], runs[3]
    assert torch.equal(trained_tensors(plain.agent), trained_tensors(averaged.agent))
    size = plain.agent.replay.size
    assert np.array_equal(plain.agent.replay.obs[:size], averaged.agent.replay.obs[:size])
    assert [r["updates"] for r in plain.history] == [r["updates"] for r in averaged.history]


def test_the_kept_actor_of_an_epoch_is_the_mean_of_the_last_w_epochs_actors(runs):
    own = kept_actors(runs[1][0])  # W = 1 keeps each epoch's own actor
    averaged = kept_actors(runs[3][0])
    assert sorted(own) == sorted(averaged) == list(range(EPOCHS + 1))
    for epoch, agent in averaged.items():
        window = [own[e].actor.state_dict() for e in range(max(0, epoch - 2), epoch + 1)]
        expected = average_actor_states(window)
        for key, value in agent.actor.state_dict().items():
            assert torch.equal(value, expected[key]), (epoch, key)
    # once the window holds two or more different actors, the evaluated policy is another one than the epoch's own
    obs = np.random.default_rng(0).uniform(-1, 1, (5, own[EPOCHS].obs_dim)).astype(np.float32)
    assert not np.array_equal(averaged[EPOCHS].frozen_policy()(obs), own[EPOCHS].frozen_policy()(obs))


def test_each_rows_j_and_the_best_agent_are_the_averaged_policys(runs):
    out, result = runs[3]
    env = make("circular_track")
    spec = read_run_spec(out)
    kept = kept_actors(out)
    for row in result.history:
        metrics = evaluate(env, kept[row["epoch"]].frozen_policy(), 1, seed=spec["eval_seed"])
        assert row["J"] == pytest.approx(metrics.J, abs=1e-9)  # the same episode; measured: equal to the last bit
    best = load_run_agent(out, "best")
    for key, value in best.actor.state_dict().items():
        assert torch.equal(value, kept[result.best["epoch"]].actor.state_dict()[key])
    # late rewinding goes back to the trained weights: epoch 1's rewind checkpoint is the epoch's own actor
    rewind, own = load_run_agent(out, 1), kept_actors(runs[1][0])[1]
    assert all(torch.equal(a, b) for a, b in zip(rewind.actor.state_dict().values(), own.actor.state_dict().values()))


def test_a_run_with_the_average_resumes_exactly(tmp_path, runs, monkeypatch):
    """Killed in epoch 3, the same command continues the window: the log and the kept actors are the uninterrupted
    run's."""
    from trikaya_lite.fast.agents import FastDDPG

    _, reference = runs[3]
    calls = {"n": 0}
    original = FastDDPG.update

    def crashing(self, batch=None):
        calls["n"] += 1
        if calls["n"] == 500:  # epoch 3 of 200 updates each (epoch 1 starts the updates)
            raise RuntimeError("simulated crash")
        return original(self, batch)

    monkeypatch.setattr(FastDDPG, "update", crashing)
    with pytest.raises(RuntimeError, match="simulated crash"):
        train(config(3), tmp_path / "run", seed=5, keep_last_actors=EPOCHS + 1)
    monkeypatch.setattr(FastDDPG, "update", original)
    resumed = train(config(3), tmp_path / "run", seed=5, keep_last_actors=EPOCHS + 1)
    assert [r["J"] for r in resumed.history] == [r["J"] for r in reference.history]
    again, first = kept_actors(tmp_path / "run"), kept_actors(runs[3][0])
    for epoch in first:
        assert all(
            torch.equal(a, b)
            for a, b in zip(again[epoch].actor.state_dict().values(), first[epoch].actor.state_dict().values())
        )


@pytest.mark.parametrize("bad", [0, -2, 1.5, True])
def test_a_bad_window_is_refused_naming_it(bad):
    with pytest.raises(ValueError, match="policy_average_epochs"):
        preset_config("test", policy_average_epochs=bad)


def test_lockstep_refuses_the_average_rather_than_evaluate_another_policy(tmp_path):
    with pytest.raises(ValueError, match="policy_average_epochs=3"):
        lockstep_config(config(3))
    with pytest.raises(ValueError, match="plain path only"):
        train_lockstep(config(3), tmp_path / "lock", [1, 2])


def test_a_config_from_before_the_field_reads_back_as_w_1(runs, tmp_path):
    """Configs saved before the field existed read back with W = 1 (the thesis)."""
    from trikaya_lite.agents import DDPGConfig

    saved = read_run_spec(runs[1][0])["config"]
    saved.pop("policy_average_epochs")
    assert DDPGConfig.from_dict(saved).policy_average_epochs == 1


def test_the_train_command_takes_the_window_and_records_it(tmp_path, capsys):
    from trikaya_lite.cli import main

    out = tmp_path / "cli"
    assert main(["train", "--preset", "test", "--average-actors", "3", "--out", str(out), "--quiet"]) == 0
    assert read_run_spec(out)["config"]["policy_average_epochs"] == 3
    with pytest.raises(SystemExit):
        main(["train", "--preset", "test", "--average-actors", "0", "--out", str(tmp_path / "bad")])
    assert "expected a positive integer, got '0'" in capsys.readouterr().err
