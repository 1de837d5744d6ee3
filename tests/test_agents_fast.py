"""The numpy update and its compiled kernel compute the same DDPG update as the torch one (Eqs. 3.10, 3.42-3.45)."""

import copy

import numpy as np
import pytest
import torch

from trikaya_lite.agents.ddpg import DDPG, DDPGConfig
from trikaya_lite.fast.numpy_update import NumpyDDPGUpdate


def filled_agent(hidden, action_layer=2, seed=0, obs_dim=4, action_dim=2, **options):
    config = DDPGConfig(
        hidden=hidden,
        critic_action_layer=action_layer,
        warmup=64,
        batch_size=32,
        replay_capacity=500,
        actor_lr=5e-3,
        critic_lr=5e-3,
        tau=0.05,
        **options,
    )
    agent = DDPG(obs_dim, action_dim, -2 * np.ones(obs_dim), 2 * np.ones(obs_dim), config, seed=seed)
    rng = np.random.default_rng(seed)
    for _ in range(300):
        agent.store(
            rng.uniform(-2, 2, obs_dim),
            rng.uniform(-1, 1, action_dim),
            float(rng.normal()),
            rng.uniform(-2, 2, obs_dim),
            bool(rng.random() < 0.1),
        )
    return agent


def parameters(agent):
    return {
        f"{net}.{name}": p.detach().clone()
        for net in DDPG.NETWORKS
        for name, p in getattr(agent, net).named_parameters()
    }


@pytest.mark.parametrize("hidden", [(1, 1), (9, 9), (100, 100), (7, 3)])
@pytest.mark.parametrize("action_layer", [1, 2])
@pytest.mark.parametrize("options", [{}, {"preactivation_penalty": 1e-2, "actor_delay": 2}])
@pytest.mark.parametrize("kernel", ["numpy", "compiled"])
def test_numpy_updates_match_the_torch_updates(hidden, action_layer, options, kernel):
    """Five updates on the same batches: every parameter of all four networks agrees to 1e-6."""
    torch.set_num_threads(1)
    reference = filled_agent(hidden, action_layer, **options)
    fast_agent = copy.deepcopy(reference)
    fast = NumpyDDPGUpdate(fast_agent, kernel=kernel)
    rng = np.random.default_rng(1)
    for _ in range(5):
        idx = rng.integers(0, len(reference.replay), 32)
        batch = {
            k: torch.from_numpy(getattr(reference.replay, k)[idx].copy())
            for k in ("obs", "action", "reward", "next_obs", "terminated")
        }
        reference.update(batch)
        losses = fast.update({k: v.clone() for k, v in batch.items()})
        assert losses["critic"] == pytest.approx(float(reference.last_losses["critic"]), rel=1e-5)
    expected, got = parameters(reference), parameters(fast_agent)
    for name in expected:
        torch.testing.assert_close(got[name], expected[name], atol=1e-6, rtol=1e-5, msg=name)
    assert fast_agent.updates == reference.updates == 5


@pytest.mark.parametrize("kernel", ["numpy", "compiled"])
def test_masked_units_stay_silent_on_the_fast_path(kernel):
    agent = filled_agent((6, 6))
    agent.actor.set_row_masks([1, 0, 1, 1, 0, 1], [1, 1, 0, 1, 1, 1])
    before = agent.actor.l1.weight.detach().clone()
    fast = NumpyDDPGUpdate(agent, kernel=kernel)
    for _ in range(10):
        fast.update()
    changed = (agent.actor.l1.weight.detach() != before).any(dim=1)
    assert changed.tolist() == [True, False, True, True, False, True]  # pruned rows get no gradient


@pytest.mark.parametrize("rows, width", [(1, 1029), (3, 517)])
def test_compiled_adam_and_polyak_are_the_numpy_calls_bit_for_bit(rows, width):
    """adam_step and polyak_rows (one compiled pass each) equal the numpy calls they replaced, bit for bit.

    Bit for bit is portable here: every operation is one IEEE-rounded float32 (or float64) operation,
    never fused. Gradients span 1e-8 ... 1e2, steps 1 ... 300 (bias corrections far from 1 and near it);
    the arrays are row views of a wider buffer, as in lockstep (and contiguous rows, as for one agent).
    """
    from trikaya_lite.fast.compiled_update import polyak_rows
    from trikaya_lite.fast.numpy_update import adam_step, adam_step_as_numpy_calls

    rng = np.random.default_rng(7)
    wide = rng.standard_normal((rows, width + 3)).astype(np.float32)
    fast, slow = wide.copy()[:, :width], wide.copy()[:, :width]
    m_fast, v_fast = np.zeros((rows, width), np.float32), np.zeros((rows, width), np.float32)
    m_slow, v_slow = m_fast.copy(), v_fast.copy()
    targets_fast, targets_slow = fast * 0.5, slow * 0.5
    tau = np.float32(0.05)
    for step in range(1, 301):
        grad = (rng.standard_normal((rows, width)) * 10.0 ** rng.uniform(-8, 2)).astype(np.float32)
        adam_step(fast, grad, m_fast, v_fast, step, 5e-3)
        adam_step_as_numpy_calls(slow, grad, m_slow, v_slow, step, 5e-3)
        polyak_rows(fast, targets_fast, tau)
        targets_slow += (slow - targets_slow) * tau
    for a, b in ((fast, slow), (m_fast, m_slow), (v_fast, v_slow), (targets_fast, targets_slow)):
        assert np.array_equal(a, b)
    assert not np.array_equal(fast, wide[:, :width])  # the steps did move the parameters
