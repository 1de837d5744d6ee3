"""train(..., keep_last_actors=K): the actors of the last K epochs are kept and read back as policies."""

import numpy as np
import pytest
import torch

from trikaya_lite.experiment.train import kept_actors, load_run_agent, train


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
