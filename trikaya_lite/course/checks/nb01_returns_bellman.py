"""Graders of practice 01: discounted returns (Algorithm 4.2), a Bellman backup (Eq. 3.9), the horizon in
seconds.
"""

from __future__ import annotations

import numpy as np

from .framework import _call, checker, _close, _describe, _expect

__all__ = ["check_discounted_returns", "check_bellman_backup", "check_horizon_seconds"]


@checker("Exercise: discounted return per episode (Algorithm 4.2)")
def check_discounted_returns(discounted_returns) -> int:
    """``discounted_returns(rewards, episode_ends, gamma)`` -> one discounted return per episode."""
    from ...metrics import episode_returns

    rng = np.random.default_rng(7)
    long_rewards = rng.uniform(0.0, 1.0, 1000)
    long_ends = np.zeros(1000, dtype=bool)
    long_ends[[249, 499, 749, 999]] = True
    cases = [
        (np.array([1.0, 1.0, 1.0]), np.array([False, False, True]), 0.5),
        (np.array([1.0, 2.0, 3.0, 4.0, 5.0]), np.array([False, True, False, False, True]), 0.9),
        (np.array([1.0, 2.0, 3.0, 4.0, 5.0]), np.array([False, True, False, False, True]), 1.0),
        (np.array([0.5, 0.5, 2.0, 1.0]), np.array([False, True, False, False]), 0.8),
        (np.array([]), np.array([], dtype=bool), 0.99),
        (long_rewards, long_ends, 0.99),
    ]
    for rewards, ends, gamma in cases:
        args = {"rewards": rewards, "episode_ends": ends, "gamma": gamma}
        call = _describe("discounted_returns", args)
        expected = episode_returns(rewards, ends, gamma)
        hints = [
            (
                lambda got: (
                    _close(got, [episode_returns(rewards, np.r_[np.zeros(ends.size - 1, bool), True], gamma)[0]])
                    and expected.size > 1
                ),
                "you returned one sum for the whole dataset: the running return and the discount restart at the "
                "first step of every episode (Algorithm 4.2, line 8, applied at each episode's end).",
            ),
            (
                lambda got: _close(got, expected * gamma),
                "every return is gamma times too small: the first reward of an episode is weighted by gamma^0 = 1.",
            ),
            (
                lambda got: _close(got, episode_returns(rewards, ends, 1.0)),
                "these are the undiscounted returns R: weight the reward of step t by gamma^t.",
            ),
            (
                lambda got: expected.size > 1 and _close(got, expected[:-1]),
                "the last episode is missing: a dataset that ends mid-episode still counts that episode.",
            ),
            (
                lambda got: got.size == 0 or (rewards.size == 0 and not _close(got, [0.0])),
                "an empty dataset has no episodes; Algorithm 4.2 (lines 9-10) returns [0] then.",
            ),
        ]
        _expect(call, _call(discounted_returns, "discounted_returns", args), expected, vector=True, hints=hints)
    return len(cases)


@checker("Exercise: a Bellman backup for a deterministic policy (Eq. 3.9)")
def check_bellman_backup(bellman_backup) -> int:
    """``bellman_backup(Q, P, R, policy, gamma)`` -> the right-hand side of Eq. 3.9 for every (s, a)."""
    from ..examples import bellman_backup as reference, ring_mdp, ring_policies

    rng = np.random.default_rng(3)
    cases = []
    ring = ring_mdp(n_states=6, slip=0.0, gamma=0.9)
    cases.append((np.zeros((6, 3)), ring.P, ring.R, ring_policies(ring)["to goal"], 0.9))
    slippery = ring_mdp(n_states=5, slip=0.25, gamma=0.8)
    cases.append((rng.normal(size=(5, 3)), slippery.P, slippery.R, np.array([0, 2, 1, 0, 2]), 0.8))
    P = rng.uniform(size=(4, 2, 4))
    P /= P.sum(axis=2, keepdims=True)
    cases.append((rng.normal(size=(4, 2)), P, rng.normal(size=(4, 2)), np.array([1, 0, 0, 1]), 0.95))
    for Q, P, R, policy, gamma in cases:
        args = {"Q": Q, "P": P, "R": R, "policy": policy, "gamma": gamma}
        call = _describe("bellman_backup", args)
        expected = reference(Q, P, R, policy, gamma)
        states = np.arange(Q.shape[0])
        hints = [
            (
                lambda got: _close(got, R + gamma * P @ Q.max(axis=1)),
                "you took max_a Q(s_k, a): that is the optimality backup of Q-learning. Eq. 3.9 follows the "
                "policy: use Q(s_k, pi(s_k)).",
            ),
            (
                lambda got: _close(got, R + gamma * Q[states, policy][:, None]),
                "the bootstrap must be the value of the next state s_k, averaged over P(s_k | s, a), "
                "not of the current state s.",
            ),
            (
                lambda got: _close(got, R + gamma * np.einsum("sat,ts->sa", P, Q[:, policy])),
                "the action at the next state is pi(s_k), the policy's action there, not pi(s).",
            ),
            (lambda got: _close(got, R + P @ Q[states, policy]), "the discount factor gamma is missing."),
            (lambda got: _close(got, gamma * P @ Q[states, policy]), "the reward r(s, a) is missing."),
        ]
        _expect(call, _call(bellman_backup, "bellman_backup", args), expected, hints=hints)
    return len(cases)


@checker("Exercise: the effective horizon in seconds")
def check_horizon_seconds(horizon_seconds) -> int:
    """``horizon_seconds(gamma, dt)`` -> the effective horizon 1 / (1 - gamma) steps, in seconds."""
    cases = [(0.99, 1 / 250), (0.9, 0.1), (0.995, 1 / 60), (0.5, 0.02), (0.999, 0.001)]
    for gamma, dt in cases:
        args = {"gamma": gamma, "dt": dt}
        call = _describe("horizon_seconds", args)
        expected = dt / (1.0 - gamma)
        hints = [
            (
                lambda got: np.isclose(got, 1.0 / (1.0 - gamma)),
                "that is the horizon in control steps: convert steps to seconds with the control period dt.",
            ),
            (
                lambda got: np.isclose(got, 1.0 / ((1.0 - gamma) * dt)),
                "dt is the period in seconds per step; dividing by it goes the wrong way.",
            ),
            (
                lambda got: np.isclose(got, dt / gamma) or np.isclose(got, dt * (1.0 - gamma)),
                "the horizon grows as gamma approaches 1: it is 1 / (1 - gamma) steps.",
            ),
        ]
        _expect(call, _call(horizon_seconds, "horizon_seconds", args), np.array(expected), vector=True, hints=hints)
    return len(cases)
