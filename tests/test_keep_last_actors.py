"""train(..., keep_last_actors=K): the actors of the last K epochs are kept and read back as policies."""

import numpy as np
import pytest
import torch

from trikaya_lite.experiment.train import config_for, kept_actors, load_run_agent, train, weight_averaged_actor


def test_the_last_k_actors_are_kept_and_the_newest_is_the_final_agent(tmp_path):
    result = train("test", tmp_path / "run", task="circular_track", seed=3, quiet=True, keep_last_actors=2)
    agents = kept_actors(tmp_path / "run")
    assert sorted(agents) == [1, 2]  # epochs 0, 1, 2 ran; the oldest was removed
    obs = np.random.default_rng(0).uniform(-1, 1, (5, result.agent.obs_dim)).astype(np.float32)
    final = result.agent.frozen_policy()
    newest, older = agents[2].frozen_policy(), agents[1].frozen_policy()
    assert all(np.array_equal(newest(o), final(o)) for o in obs)
    assert any(not np.array_equal(older(o), final(o)) for o in obs)  # epoch 1's actor is another policy
    best = load_run_agent(tmp_path / "run", "best")
    assert set(best.actor.state_dict()) == set(torch.load(tmp_path / "run" / "actors" / "epoch_0002.pt"))


@pytest.mark.parametrize("bad", [-1, 1.5, True])
def test_a_bad_count_is_refused(tmp_path, bad):
    with pytest.raises(ValueError, match="keep_last_actors"):
        train("test", tmp_path / "run", quiet=True, keep_last_actors=bad)


def test_keeping_actors_needs_a_folder():
    with pytest.raises(ValueError, match="run folder"):
        train("test", None, quiet=True, keep_last_actors=1)


def test_the_weight_averaged_actor_is_the_mean_of_the_kept_actors_weights(tmp_path):
    train("test", tmp_path / "run", task="circular_track", seed=3, quiet=True, keep_last_actors=2)
    agents = kept_actors(tmp_path / "run")
    averaged = weight_averaged_actor(agents.values())
    for key, value in averaged.actor.state_dict().items():
        expected = (agents[1].actor.state_dict()[key] + agents[2].actor.state_dict()[key]) / 2
        torch.testing.assert_close(value, expected if value.is_floating_point() else value, rtol=0, atol=1e-7)
    assert averaged is not agents[1]  # a copy: the kept agents keep their own actors
    # a single agent averages to itself; mismatched sizes are refused naming the agent
    only = weight_averaged_actor([agents[2]])
    assert all(
        torch.equal(a, b) for a, b in zip(only.actor.state_dict().values(), agents[2].actor.state_dict().values())
    )
    other = train(config_for("ddpg", "test", hidden=(3, 3)), tmp_path / "other", seed=4, quiet=True).agent
    with pytest.raises(ValueError, match="agent 1's actor has other sizes"):
        weight_averaged_actor([agents[2], other])
    with pytest.raises(ValueError, match="at least one agent"):
        weight_averaged_actor([])
