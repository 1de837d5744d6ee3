"""DDPG: Bellman target by hand, Polyak exactly, the actor step, determinism, config and input checks."""

import numpy as np
import pytest
import torch
from torch import nn

from trikaya_lite.agents import DDPG, DDPGConfig, LEARNING_RATES

torch.set_num_threads(1)

LOW, HIGH = np.array([-1.0, -0.5, -1.0, -1.0]), np.array([1.0, 1.0, 1.0, 1.0])


def make_agent(seed=0, **config) -> DDPG:
    config = {"hidden": (8, 8), "warmup": 10, "replay_capacity": 1000, **config}
    return DDPG(4, 1, LOW, HIGH, DDPGConfig(**config), seed=seed)


def fill(agent, n=200, seed=0):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        obs, next_obs = rng.uniform(LOW, HIGH), rng.uniform(LOW, HIGH)
        agent.store(obs, rng.uniform(-1, 1, 1), float(rng.normal()), next_obs, bool(rng.random() < 0.1))


def test_defaults_are_table_5_2():
    c = DDPGConfig()
    assert (c.hidden, c.batch_size, c.gamma, c.tau) == ((100, 100), 64, 0.99, 1e-3)
    assert (c.replay_capacity, c.warmup, c.noise, c.noise_sigma) == (200_000, 5000, "gaussian", 0.2)
    assert (c.epochs, c.steps_per_epoch, c.steps_per_fit, c.episodes_per_test) == (50, 5000, 1, 25)
    assert c.actor_lr in LEARNING_RATES and c.critic_lr in LEARNING_RATES


@pytest.mark.parametrize(
    "field, value",
    [
        ("actor_lr", float("nan")),
        ("critic_lr", -1e-3),
        ("tau", 0.0),
        ("gamma", 1.5),
        ("batch_size", 0),
        ("hidden", (0, 3)),
        ("critic_hidden", (4,)),
        ("noise", "pink"),
        ("warmup", -1),
        ("steps_per_fit", 2.0),
        ("critic_action_layer", 3),
    ],
)
def test_bad_config_values_raise_value_error_naming_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        DDPGConfig(**{field: value})


def test_config_round_trips_through_a_dict():
    c = DDPGConfig(hidden=(9, 9), critic_hidden=(100, 100), noise="ou")
    assert DDPGConfig.from_dict(c.to_dict()) == c
    with pytest.raises(ValueError, match="unknown"):
        DDPGConfig.from_dict({**c.to_dict(), "learning_rate": 1})


class ConstantActor(nn.Module):
    def forward(self, s):
        return s[:, :1] * 0.5  # pi'(s) = s_0 / 2


class LinearCritic(nn.Module):
    def forward(self, s, a):
        return s.sum(-1) + 2.0 * a[:, 0]  # Q'(s, a) = sum(s) + 2 a


def test_bellman_target_on_a_hand_computed_batch():
    """y = r + gamma (1 - terminated) Q'(s_k, pi'(s_k)) (Eq. 3.45); truncation still bootstraps."""
    agent = make_agent(gamma=0.9)
    agent.actor_target, agent.critic_target = ConstantActor(), LinearCritic()
    next_obs = torch.tensor([[0.2, 0.0, 0.0, 0.0], [1.0, 1.0, 1.0, 1.0], [-0.4, 0.1, 0.1, 0.0]])
    reward = torch.tensor([1.0, 0.5, -2.0])
    terminated = torch.tensor([0.0, 1.0, 0.0])  # the third one is a truncated (time-limit) step
    # Q'(s_k, pi'(s_k)) = sum(s_k) + s_k0: 0.4, 5.0, -0.6
    expected = torch.tensor([1.0 + 0.9 * 0.4, 0.5, -2.0 + 0.9 * -0.6])
    torch.testing.assert_close(agent.bellman_target(reward, next_obs, terminated), expected)


def test_polyak_update_is_exactly_eq_3_10():
    agent = make_agent()
    with torch.no_grad():
        for p in list(agent.actor.parameters()) + list(agent.critic.parameters()):
            p.add_(torch.randn_like(p))
    pairs = list(zip(agent._polyak_pairs[0], agent._polyak_pairs[1]))
    before = [(t.detach().clone().double(), s.detach().clone().double()) for t, s in pairs]
    agent.polyak_update(tau=0.25)
    for (target, _), (t0, s0) in zip(pairs, before):
        torch.testing.assert_close(target.double(), 0.25 * s0 + 0.75 * t0, atol=1e-7, rtol=0)
    assert len(pairs) == 12  # 3 weights + 3 biases, actor and critic
    agent.polyak_update(tau=1.0)
    for target, source in pairs:
        assert torch.equal(target, source)


def test_actor_step_increases_q_on_a_fixed_critic():
    agent = make_agent(actor_lr=1e-2)
    obs_n = agent.normalize(torch.as_tensor(np.random.default_rng(0).uniform(LOW, HIGH, (64, 4)), dtype=torch.float32))
    critic_before = [p.clone() for p in agent.critic.parameters()]
    with torch.no_grad():
        agent.critic.l3.weight.normal_()  # a critic with a clear slope in alpha
    q0 = -agent.actor_loss(obs_n).item()
    for _ in range(20):
        agent.update_actor(obs_n)
    assert -agent.actor_loss(obs_n).item() > q0 + 1e-4
    assert all(torch.equal(a, b) for a, b in zip(list(agent.critic.parameters())[:-2], critic_before[:-2]))


def test_critic_step_reduces_the_td_error_on_a_fixed_batch():
    agent = make_agent(critic_lr=5e-3)
    fill(agent)
    batch = agent.replay.sample(64)
    obs_n, next_obs_n = agent.normalize(batch["obs"]), agent.normalize(batch["next_obs"])
    target = agent.bellman_target(batch["reward"], next_obs_n, batch["terminated"])
    loss0 = agent.critic_loss(obs_n, batch["action"], target).item()
    for _ in range(30):
        agent.update_critic(obs_n, batch["action"], batch["reward"], next_obs_n, batch["terminated"])
    assert agent.critic_loss(obs_n, batch["action"], target).item() < 0.9 * loss0


def test_same_seed_gives_identical_parameters_after_updates():
    agents = [make_agent(seed=3), make_agent(seed=3), make_agent(seed=4)]
    for agent in agents:
        fill(agent)
        for _ in range(25):
            agent.update()
    a, b, c = (
        torch.cat([p.flatten() for p in x.actor.parameters()] + [p.flatten() for p in x.critic.parameters()])
        for x in agents
    )
    assert torch.equal(a, b)
    assert not torch.equal(a, c)
    assert agents[0].updates == 25 and set(agents[0].last_losses) == {"critic", "actor"}


def test_normalisation_maps_bounds_to_minus_one_one():
    agent = make_agent()
    out = agent.normalize(torch.tensor(np.array([LOW, HIGH]), dtype=torch.float32))
    torch.testing.assert_close(out, torch.tensor([[-1.0] * 4, [1.0] * 4]))


def test_act_explore_and_frozen_policy():
    agent = make_agent(seed=1)
    obs = np.array([0.3, 0.9, -0.2, 0.1])
    a = agent.act(obs)
    assert a.shape == (1,) and a.dtype == np.float64
    np.testing.assert_allclose(agent.frozen_policy()(obs), a, atol=1e-6)
    explored = np.array([agent.explore(obs) for _ in range(2000)])
    assert np.all(np.abs(explored) <= 1.0)
    assert abs(np.std(explored - a) - 0.2) < 0.02  # sigma of Table 5.2


@pytest.mark.parametrize("obs", [[np.nan, 0, 0, 0], [0, 0, 0], [[0, 0, 0, 0]]])
def test_bad_observations_raise(obs):
    with pytest.raises(ValueError, match="observation"):
        make_agent().act(obs)


def test_non_finite_transitions_are_refused():
    with pytest.raises(ValueError, match="reward"):
        make_agent().store(np.zeros(4), np.zeros(1), float("inf"), np.zeros(4), False)


def test_bad_observation_bounds_raise():
    with pytest.raises(ValueError, match="bounds"):
        DDPG(4, 1, LOW, LOW, DDPGConfig(hidden=(2, 2)))
    with pytest.raises(ValueError, match="bounds"):
        DDPG(4, 1, [np.inf] * 4, HIGH, DDPGConfig(hidden=(2, 2)))


def test_state_dict_round_trip_and_architecture_mismatch():
    agent, other = make_agent(seed=0), make_agent(seed=1)
    fill(agent)
    agent.update()
    other.load_state_dict(agent.state_dict())
    obs = np.array([0.1, 0.2, 0.3, 0.4])
    assert np.array_equal(other.act(obs), agent.act(obs)) and other.updates == 1
    with pytest.raises(ValueError, match=r"actor\.l1\.weight has shape \(8, 4\) in the checkpoint but \(9, 4\)"):
        make_agent(hidden=(9, 9)).load_state_dict(agent.state_dict())


def test_ready_waits_for_the_warm_up():
    agent = make_agent(warmup=100, batch_size=64)
    fill(agent, 99)
    assert not agent.ready()
    fill(agent, 1)
    assert agent.ready()


def test_actor_delay_keeps_the_actor_fixed_while_the_critic_learns():
    agent = make_agent(actor_delay=5)
    fill(agent)
    actor0 = [p.clone() for p in agent.actor.parameters()]
    critic0 = [p.clone() for p in agent.critic.parameters()]
    for _ in range(5):
        agent.update()
    assert all(torch.equal(a, b) for a, b in zip(agent.actor.parameters(), actor0))
    assert not all(torch.equal(a, b) for a, b in zip(agent.critic.parameters(), critic0))
    assert set(agent.last_losses) == {"critic"}
    agent.update()
    assert not all(torch.equal(a, b) for a, b in zip(agent.actor.parameters(), actor0))


def test_preactivation_penalty_adds_lambda_mean_z_squared():
    plain, penalised = make_agent(seed=2), make_agent(seed=2, preactivation_penalty=0.5)
    obs_n = torch.rand(16, 4) * 2 - 1
    z = plain.actor.pre_activation(obs_n)
    expected = plain.actor_loss(obs_n) + 0.5 * torch.mean(z**2)
    torch.testing.assert_close(penalised.actor_loss(obs_n), expected)
    with pytest.raises(ValueError, match="preactivation_penalty"):
        DDPGConfig(preactivation_penalty=-1.0)


def test_reward_scale_multiplies_what_the_replay_stores_and_nothing_else():
    plain, scaled = make_agent(), make_agent(reward_scale=0.1)
    fill(plain), fill(scaled)
    n = plain.replay.size
    np.testing.assert_allclose(scaled.replay.reward[:n], 0.1 * plain.replay.reward[:n], rtol=1e-6)
    for name in ("obs", "action", "next_obs", "terminated"):
        assert np.array_equal(getattr(scaled.replay, name)[:n], getattr(plain.replay, name)[:n])
    unscaled = make_agent(reward_scale=1.0)
    fill(unscaled)
    assert np.array_equal(unscaled.replay.reward[:n], plain.replay.reward[:n])  # the default stores the reward as is


@pytest.mark.parametrize("value", [0.0, -1.0, float("nan"), True])
def test_a_reward_scale_that_is_not_positive_is_refused_by_name(value):
    with pytest.raises(ValueError, match="reward_scale must be a positive finite number"):
        DDPGConfig(reward_scale=value)


def test_lockstep_stores_the_scaled_reward_as_the_plain_agent_does():
    from trikaya_lite.experiment.lockstep import BatchedDDPG

    from trikaya_lite.fast import accelerate

    config = {"hidden": (8, 8), "warmup": 10, "replay_capacity": 1000, "reward_scale": 0.25, "update_backend": "numpy"}
    batched = BatchedDDPG([accelerate(DDPG(4, 1, LOW, HIGH, DDPGConfig(**config), seed=s)) for s in (0, 1)])
    batched.store(np.zeros((2, 4)), np.zeros((2, 1)), np.array([2.0, -4.0]), np.zeros((2, 4)), np.zeros(2, bool))
    assert np.asarray(batched.reward)[:, 0].tolist() == [0.5, -1.0]
