"""The state slack and the oriented basis (issue 32): alpha's meaning as a function of the observed state."""

import numpy as np
import pytest

import trikaya_lite as tl
from trikaya_lite.atacom import oriented_procrustes, svd


def _state_after(env, policy, steps):
    obs, _ = env.reset(seed=777)
    for _ in range(steps):
        obs, *_ = env.step(policy(obs))
    s = env.unwrapped.state
    return s.q.copy(), s.dq.copy()


@pytest.mark.parametrize("task", ["planar_hit", "iiwa_hit"])
def test_with_the_state_slack_the_same_state_gives_the_same_tangent_basis(task):
    """Markov property of alpha's meaning: two controllers with different histories, at the same (q, q_dot)."""
    env = tl.make(task)
    q, dq = _state_after(env, env.unwrapped.task.reference_policies(env)["striker"], 30)
    alpha = np.full(env.action_space.shape, 0.3)
    bases = {}
    for slack in ("canonical", "state"):
        fresh = tl.make(task, slack=slack, basis="oriented").unwrapped.controller
        fresh.reset(q, dq)  # history 1: an episode starting here
        walked = tl.make(task, slack=slack, basis="oriented").unwrapped.controller
        walked.reset(q, dq)
        for _ in range(5):  # history 2: five steps elsewhere first
            walked.step(q + 0.01, dq, -alpha)
        bases[slack] = [(c.step(q, dq, alpha), c.last_basis.copy()) for c in (fresh, walked)]
    (a1, N1), (a2, N2) = bases["state"]
    assert np.array_equal(N1, N2) and np.array_equal(a1, a2)
    (b1, M1), (b2, M2) = bases["canonical"]
    assert not np.allclose(M1, M2, atol=1e-6)  # the integrated slack carries the history


def test_oriented_procrustes_is_an_oriented_orthonormal_basis_and_continuous_through_a_zero_slack():
    rng = np.random.default_rng(0)
    n, G = 3, 2
    J_q = rng.normal(size=(G, n))
    T0 = np.eye(n + G, n)

    def basis(mu):
        J_c = np.hstack((J_q, np.diag(mu)))
        null = svd(J_c)[2][G:].T
        return J_c, oriented_procrustes(null, T0, J_c)

    previous = None
    for m in np.linspace(0.3, 0.0, 61):  # slack 1 goes to exactly zero: null^T T_0 singular at the end
        J_c, N = basis(np.array([m, 0.7]))
        assert np.allclose(N.T @ N, np.eye(n), atol=1e-12) and np.allclose(J_c @ N, 0, atol=1e-12)
        assert np.linalg.det(np.vstack((J_c, N.T))) > 0
        if previous is not None:
            assert np.abs(N - previous).max() < 0.05  # 61 steps of 0.005 in mu: no jump
        previous = N


def test_unknown_basis_and_slack_are_refused():
    with pytest.raises(ValueError, match="basis must be one of"):
        tl.make("planar_hit", basis="qr")
    with pytest.raises(ValueError, match="slack must be one of"):
        tl.make("planar_hit", slack="squared")
