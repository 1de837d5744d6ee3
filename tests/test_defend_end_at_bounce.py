"""Planar Defend's end_at_bounce option: the episode ends at the bounce; before it nothing changes."""

import numpy as np
import pytest

import trikaya_lite as tl
from trikaya_lite.fast.vector import VectorManifoldEnv
from trikaya_lite.tasks import PlanarDefend


def _episode(env, seed):
    obs, _ = env.reset(seed=seed)
    rewards, bounce_step, done = [], None, False
    zero = np.zeros(env.action_space.shape)
    while not done:
        obs, r, term, trunc, _ = env.step(zero)
        rewards.append(r)
        done = term or trunc
        if bounce_step is None and env.unwrapped.task.has_bounce:
            bounce_step = len(rewards)
    return rewards, bounce_step, term


def test_the_episode_ends_at_the_bounce_with_the_same_rewards_before_it():
    checked = 0
    for seed in range(777, 787):
        literal, bounce, _ = _episode(tl.make("planar_defend"), seed)
        ended, _, terminated = _episode(tl.make("planar_defend", end_at_bounce=True), seed)
        if bounce is None:
            assert ended == literal
            continue
        checked += 1
        assert len(literal) > bounce and all(r <= 0 for r in literal[bounce:])  # Table 5.9: 0 after the bounce
        assert terminated and len(ended) == bounce and ended == literal[:bounce]
    assert checked >= 3  # the zero policy lets the puck bounce in about half of these states


def test_the_vector_env_ends_at_the_bounce_as_the_single_env_does():
    venv = VectorManifoldEnv(PlanarDefend(end_at_bounce=True), 4)
    seeds = [777, 778, 779, 780]
    venv.reset(seed=seeds)
    lengths, alive = np.zeros(4, int), np.ones(4, bool)
    while alive.any():
        _, _, term, trunc, _ = venv.step(np.zeros((4, 3)))
        lengths += alive
        alive &= ~(term | trunc)
    expected = [len(_episode(tl.make("planar_defend", end_at_bounce=True), s)[0]) for s in seeds]
    assert list(lengths) == expected


def test_end_at_bounce_must_be_a_bool():
    with pytest.raises(ValueError, match="end_at_bounce"):
        PlanarDefend(end_at_bounce="yes")
