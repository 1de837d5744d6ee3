"""Replay ring buffer (capacity, wrap-around, uniform sampling, state) and exploration noise."""

import numpy as np
import pytest

from trikaya_lite.agents import GaussianNoise, OrnsteinUhlenbeckNoise, ReplayBuffer, make_noise


def add(buffer, i):
    buffer.add(np.full(3, i), np.full(1, -i), float(i), np.full(3, i + 0.5), i % 2 == 0)


def test_capacity_and_wrap_around_overwrite_the_oldest():
    buffer = ReplayBuffer(5, 3, 1, seed=0)
    for i in range(7):
        add(buffer, i)
    assert len(buffer) == 5 and buffer.position == 2
    assert sorted(buffer.reward.tolist()) == [2, 3, 4, 5, 6]
    assert buffer.reward.tolist() == [5, 6, 2, 3, 4]
    np.testing.assert_array_equal(buffer.next_obs[0], [5.5] * 3)
    assert buffer.terminated.tolist() == [0, 1, 1, 0, 1]


def test_sampling_is_uniform_over_the_filled_part():
    buffer = ReplayBuffer(100, 3, 1, seed=1)
    for i in range(10):
        add(buffer, i)
    counts = np.bincount(buffer.sample_indices(50_000), minlength=100)
    assert counts[10:].sum() == 0
    assert np.abs(counts[:10] / 50_000 - 0.1).max() < 0.01
    batch = buffer.sample(64)
    assert batch["obs"].shape == (64, 3) and batch["action"].shape == (64, 1) and batch["reward"].shape == (64,)
    assert np.allclose(batch["obs"][:, 0].numpy() + 0.5, batch["next_obs"][:, 0].numpy())


def test_empty_and_bad_buffers_raise():
    with pytest.raises(ValueError, match="empty"):
        ReplayBuffer(4, 3, 1).sample(2)
    with pytest.raises(ValueError, match="capacity"):
        ReplayBuffer(0, 3, 1)


def test_state_round_trip_restores_contents_and_sampling():
    a = ReplayBuffer(8, 3, 1, seed=2)
    for i in range(11):
        add(a, i)
    a.sample_indices(5)
    b = ReplayBuffer(8, 3, 1, seed=99)
    b.load_state_dict(a.state_dict())
    b.set_rng_state(a.rng_state())
    assert (b.size, b.position) == (a.size, a.position)
    np.testing.assert_array_equal(b.obs, a.obs)
    np.testing.assert_array_equal(b.sample_indices(20), a.sample_indices(20))
    with pytest.raises(ValueError, match="capacity"):
        ReplayBuffer(9, 3, 1).load_state_dict(a.state_dict())


def test_gaussian_noise_has_sigma_and_restores_its_state():
    noise = GaussianNoise(2, 0.2, seed=0)
    samples = np.array([noise() for _ in range(20_000)])
    assert abs(samples.std() - 0.2) < 0.005 and abs(samples.mean()) < 0.005
    state = noise.get_state()
    first = noise()
    noise.set_state(state)
    np.testing.assert_array_equal(noise(), first)


def test_ou_noise_is_correlated_resets_and_restores():
    noise = make_noise("ou", 1, 0.2, seed=0, theta=0.15, dt=0.01)
    assert isinstance(noise, OrnsteinUhlenbeckNoise)
    x = np.array([noise()[0] for _ in range(5000)])
    assert np.corrcoef(x[:-1], x[1:])[0, 1] > 0.9
    state = noise.get_state()
    nxt = noise()
    noise.set_state(state)
    np.testing.assert_array_equal(noise(), nxt)
    noise.reset()
    np.testing.assert_array_equal(noise.x, [0.0])
    with pytest.raises(ValueError, match="noise"):
        make_noise("pink", 1, 0.2)
