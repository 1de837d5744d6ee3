"""Structured pruning, OSMP, IMP and ticket slicing (Sections 3.3-3.4, 4.3; Eqs. 3.58-3.60, 4.9, 4.11)."""

import math

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from trikaya_lite import pruning
from trikaya_lite.agents.ddpg import DDPG, DDPGConfig
from trikaya_lite.agents.networks import Actor, Critic


def random_net(kind: str, n1: int, n2: int, seed: int, obs_dim: int = 4, action_dim: int = 2):
    torch.manual_seed(seed)
    if kind == "actor":
        return Actor(obs_dim, action_dim, (n1, n2))
    return Critic(obs_dim, action_dim, (n1, n2), action_layer=1 if kind == "critic1" else 2)


def forward(net, x, a):
    return net(x) if isinstance(net, Actor) else net(x, a)


def small_agent(hidden=(20, 20), seed=0) -> DDPG:
    config = DDPGConfig(hidden=hidden, warmup=64, batch_size=16, replay_capacity=1000)
    return DDPG(4, 1, -np.ones(4), np.ones(4), config, seed=seed)


def test_row_scores_are_row_norms_with_optional_bias():
    layer = torch.nn.Linear(2, 2)
    with torch.no_grad():
        layer.weight.copy_(torch.tensor([[3.0, 4.0], [1.0, -1.0]]))
        layer.bias.copy_(torch.tensor([12.0, 0.0]))
    torch.testing.assert_close(pruning.row_scores(layer), torch.tensor([5.0, math.sqrt(2)]))
    torch.testing.assert_close(pruning.row_scores(layer, p=1), torch.tensor([7.0, 2.0]))
    torch.testing.assert_close(pruning.row_scores(layer, include_bias=True), torch.tensor([13.0, math.sqrt(2)]))
    with pytest.raises(ValueError, match="p must be >= 1"):
        pruning.row_scores(layer, p=0.5)


@given(zeta=st.floats(0.01, 0.99), rounds=st.integers(1, 12))
def test_per_round_fraction_reaches_the_target_after_R_rounds(zeta, rounds):
    q = pruning.per_round_fraction(zeta, rounds)
    assert (1 - q) ** rounds == pytest.approx(1 - zeta)


@pytest.mark.parametrize(
    "zeta, rounds, message",
    [
        (0.0, 3, r"zeta must lie in \(0, 1\)"),
        (1.0, 3, r"zeta must lie in \(0, 1\)"),
        (0.5, 0, "R must be an integer >= 1"),
    ],
)
def test_bad_schedules_raise(zeta, rounds, message):
    with pytest.raises(ValueError, match=message):
        pruning.per_round_fraction(zeta, rounds)


def test_prune_count_follows_the_ceiling_rule_and_spares_the_last_unit():
    q = pruning.per_round_fraction(0.99, 5)  # 0.6019
    assert [pruning.prune_count(a, q) for a in (100, 39, 15, 5, 1)] == [61, 24, 10, 4, 0]


def test_prune_rows_removes_the_lowest_alive_rows_only():
    scores = torch.tensor([0.1, 5.0, 0.2, 3.0, 0.05])
    mask = torch.tensor([1.0, 1.0, 1.0, 1.0, 0.0])  # row 4 is already gone
    torch.testing.assert_close(pruning.prune_rows(scores, mask, 2), torch.tensor([0.0, 1.0, 0.0, 1.0, 0.0]))
    with pytest.raises(ValueError, match="at least one unit must survive"):
        pruning.prune_rows(scores, mask, 4)
    with pytest.raises(ValueError, match="same shape"):
        pruning.prune_rows(scores[:3], mask, 1)


def test_osmp_reaches_the_table_5_1_shapes():
    for zeta, shape in ((0.99, (1, 1)), (0.97, (3, 3)), (0.95, (5, 5)), (0.91, (9, 9))):
        net = random_net("actor", 100, 100, seed=0)
        pruning.osmp(net, zeta)
        assert tuple(len(s) for s in pruning.survivors(net)) == shape == pruning.short_hidden((100, 100), zeta)
    net = random_net("actor", 100, 100, seed=0)
    best = int(torch.argmax(pruning.row_scores(net.l1, include_bias=True)))
    pruning.osmp(net, 0.99)
    assert pruning.survivors(net)[0] == [best]


@settings(max_examples=40, deadline=None)
@given(
    kind=st.sampled_from(["actor", "critic1", "critic2"]),
    n1=st.integers(1, 12),
    n2=st.integers(1, 12),
    seed=st.integers(0, 10_000),
    reproject=st.booleans(),
)
def test_a_masked_network_and_its_sliced_ticket_compute_the_same_function(kind, n1, n2, seed, reproject):
    """max |masked(x) - ticket(x)| <= 1e-6 for random masks and shapes (Eq. 4.11)."""
    net = random_net(kind, n1, n2, seed)
    rng = np.random.default_rng(seed)
    keep = [sorted(rng.choice(n, size=rng.integers(1, n + 1), replace=False).tolist()) for n in (n1, n2)]
    masks = [torch.zeros(n) for n in (n1, n2)]
    for mask, k in zip(masks, keep):
        mask[k] = 1.0
    net.set_row_masks(*masks)
    if reproject:
        pruning.apply_masks(net)  # biases of pruned units zeroed as well; the output mask alone suffices
    ticket = pruning.slice_ticket(net, keep)
    assert ticket.hidden == (len(keep[0]), len(keep[1]))
    x, a = torch.randn(64, 4), torch.randn(64, 2)
    assert torch.max(torch.abs(forward(net, x, a) - forward(ticket, x, a))) <= 1e-6


@settings(max_examples=30, deadline=None)
@given(kind=st.sampled_from(["actor", "critic1", "critic2"]), seed=st.integers(0, 10_000))
def test_weight_only_pruning_leaks_biases_unless_they_are_folded(kind, seed):
    """The bias trap: zeroing a row of W leaves the unit emitting relu(b_i)."""
    net = random_net(kind, 8, 8, seed)
    with torch.no_grad():
        net.l1.bias.uniform_(0.5, 1.0)  # make every pruned unit's relu(b) visibly nonzero
        net.l2.bias.uniform_(0.5, 1.0)
        net.l3.weight.uniform_(-1.0, 1.0)  # the default U(+-3e-3) output layer would hide the leak
    keep = [[0, 3, 5], [1, 2]]
    dead = [[i for i in range(8) if i not in k] for k in keep]
    with torch.no_grad():  # what torch.nn.utils.prune.ln_structured does: rows of W only
        net.l1.weight[dead[0]] = 0.0
        net.l2.weight[dead[1]] = 0.0
    x, a = torch.randn(64, 4), torch.randn(64, 2)
    plain = pruning.slice_ticket(net, keep)
    folded = pruning.slice_ticket(net, keep, fold_pruned_bias=True)
    assert torch.max(torch.abs(forward(net, x, a) - forward(plain, x, a))) > 1e-3
    assert torch.max(torch.abs(forward(net, x, a) - forward(folded, x, a))) <= 1e-6


def test_bad_survivor_sets_raise():
    net = random_net("actor", 5, 5, 0)
    for keep, message in (([[], [1]], "layer 1"), ([[0, 0], [1]], "layer 1"), ([[0], [7]], "layer 2")):
        with pytest.raises(ValueError, match=message):
            pruning.slice_ticket(net, keep)


def test_imp_schedule_trains_between_prunes_and_stops_at_the_target():
    """zeta = 0.99, R = 5 on [100, 100]: 100 -> 39 -> 15 -> 5 -> 1, stopping after round 4 (Eq. 4.9)."""
    agent = small_agent(hidden=(100, 100))
    trained = []
    result = pruning.imp(agent, zeta=0.99, rounds=5, epochs_between=2, train_epoch=lambda: trained.append(1))
    assert [round(r[0] * 100) for r in result.rho_history] == [39, 15, 5, 1]
    assert result.rounds_run == 4 and len(trained) == 8
    assert [len(s) for s in result.actor_survivors] == [1, 1] and result.critic_survivors is None
    assert pruning.survivors(agent.actor_target) == result.actor_survivors
    assert pruning.survivors(agent.critic) == (list(range(100)), list(range(100)))


def test_imp_prunes_the_critic_when_asked_and_keeps_its_inputs():
    agent = small_agent(hidden=(20, 20))
    result = pruning.imp(agent, zeta=0.8, rounds=2, epochs_between=0, train_epoch=lambda: None, prune_critic=True)
    assert [len(s) for s in result.critic_survivors] == [4, 4]
    ticket = pruning.slice_ticket(agent.critic, result.critic_survivors)
    assert ticket.l1.in_features == agent.critic.l1.in_features
    assert ticket.l2.in_features == 4 + agent.critic.action_dim  # the action columns stay (action_layer 2)


def test_pruned_rows_stay_zero_while_training_and_optimizers_restart():
    agent = small_agent(hidden=(20, 20))
    rng = np.random.default_rng(0)
    for _ in range(200):
        agent.store(rng.uniform(-1, 1, 4), rng.uniform(-1, 1, 1), float(rng.normal()), rng.uniform(-1, 1, 4), False)
    for _ in range(5):
        agent.update()
    pruning.imp(agent, zeta=0.5, rounds=1, epochs_between=0, train_epoch=lambda: None, prune_critic=True)
    assert all(len(state) == 0 for state in agent.actor_optim.state.values())  # fresh Adam, no stale momentum
    for _ in range(20):
        agent.update()
    for net in (agent.actor, agent.critic):
        for layer, mask in (("l1", "mask1"), ("l2", "mask2")):
            dead = getattr(net, mask) == 0
            assert dead.sum() == 10
            assert torch.all(getattr(net, layer).weight[dead] == 0) and torch.all(getattr(net, layer).bias[dead] == 0)


def test_gradient_masks_zero_the_gradients_of_pruned_rows():
    net = random_net("actor", 6, 6, 0)
    handles = pruning.register_gradient_masks(net)
    with torch.no_grad():
        net.mask1[[0, 2]] = 0.0
    net.mask1.requires_grad_(False)
    (net.l1.weight.sum() + net.l1.bias.sum()).backward()  # a loss that touches every row directly
    assert torch.all(net.l1.weight.grad[[0, 2]] == 0) and torch.all(net.l1.weight.grad[[1, 3, 4, 5]] == 1)
    assert torch.all(net.l1.bias.grad[[0, 2]] == 0)
    for handle in handles:
        handle.remove()


def test_unstructured_pruning_reports_parameter_sparsity_but_keeps_shapes():
    net = random_net("actor", 100, 100, 0)
    pruned, sparsity = pruning.unstructured_prune(net, 0.9)
    weights = sum(getattr(net, n).weight.numel() for n in ("l1", "l2", "l3"))
    assert sparsity == pytest.approx(0.9 * weights / pruning.parameter_count(net), abs=1e-3)
    assert pruned.hidden == (100, 100) and pruning.flops(pruned) == pruning.flops(net)


def test_sparsity_is_reported_three_ways():
    full, ticket = random_net("actor", 100, 100, 0), random_net("actor", 1, 1, 0)
    report = pruning.sparsity_report(full, ticket)
    assert report["neurons"]["layer1"] == {"full": 100, "ticket": 1, "removed": 0.99}
    # actor 4 -> n1 -> n2 -> 2: (4*100 + 100) + (100*100 + 100) + (100*2 + 2) = 10,802 vs 5 + 2 + 4 = 11
    assert report["parameters"]["full"] == 10_802 and report["parameters"]["ticket"] == 11
    assert report["flops"]["full"] == 2 * (400 + 10_000 + 200) and report["flops"]["ticket"] == 2 * (4 + 1 + 2)
