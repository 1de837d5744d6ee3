"""Actor/critic MLPs: any [n1, n2], output init, row masks, slicing into a ticket."""

import pytest
import torch

from trikaya_lite.agents import Actor, Critic, check_hidden
from trikaya_lite.agents.networks import OUTPUT_INIT

torch.set_num_threads(1)


@pytest.mark.parametrize("hidden", [(100, 100), (9, 9), (1, 1), (3, 7)])
def test_shapes_for_any_hidden_sizes(hidden):
    actor, critic = Actor(4, 1, hidden), Critic(4, 1, hidden)
    s, a = torch.randn(5, 4), torch.rand(5, 1) * 2 - 1
    assert actor(s).shape == (5, 1)
    assert critic(s, a).shape == (5,)
    assert actor.l1.weight.shape == (hidden[0], 4) and actor.l2.weight.shape == hidden[::-1]
    assert critic.l2.weight.shape == (hidden[1], hidden[0] + 1)  # the action joins at layer 2
    assert Critic(4, 2, hidden, action_layer=1).l1.weight.shape == (hidden[0], 6)


@pytest.mark.parametrize("bad", [(0, 5), (5,), (5, 5, 5), (2.5, 3), "ab", None, (True, 2), (-1, 3)])
def test_bad_hidden_sizes_raise_value_error_naming_them(bad):
    with pytest.raises(ValueError, match="hidden"):
        check_hidden(bad)
    with pytest.raises(ValueError):
        Actor(4, 1, bad)


def test_actor_output_is_bounded_by_scale_and_output_layer_is_small():
    actor = Actor(4, 2, (100, 100), action_scale=0.5)
    out = actor(torch.randn(1000, 4) * 10)
    assert out.abs().max() <= 0.5
    for layer in (actor.l3, Critic(4, 1).l3):
        assert layer.weight.abs().max() <= OUTPUT_INIT and layer.bias.abs().max() <= OUTPUT_INIT


def test_masked_unit_emits_zero_and_gets_no_gradient():
    torch.manual_seed(0)
    actor = Actor(4, 1, (6, 5))
    with torch.no_grad():
        actor.l1.bias.fill_(1.0)  # a positive bias would leak relu(b) if only weights were masked
    m1 = torch.tensor([1, 0, 1, 1, 0, 1.0])
    actor.set_row_masks(m1, torch.ones(5))
    s = torch.randn(8, 4)
    reference = actor(s)
    with torch.no_grad():
        actor.l1.weight[1] += 100.0
        actor.l1.bias[4] -= 7.0
    assert torch.equal(actor(s), reference)
    actor(s).sum().backward()
    assert actor.l1.weight.grad[[1, 4]].abs().max() == 0
    assert actor.alive() == ([0, 2, 3, 5], [0, 1, 2, 3, 4])


def test_bad_masks_raise():
    actor = Actor(4, 1, (3, 3))
    with pytest.raises(ValueError, match="mask1"):
        actor.set_row_masks(torch.ones(4), torch.ones(3))
    with pytest.raises(ValueError, match="0 and 1"):
        actor.set_row_masks(torch.tensor([1, 0.5, 1]), torch.ones(3))


@pytest.mark.parametrize("action_layer", [1, 2])
def test_sliced_networks_equal_masked_networks(action_layer):
    torch.manual_seed(1)
    keep1, keep2 = [0, 3, 4], [1, 2]
    m1, m2 = torch.zeros(6), torch.zeros(5)
    m1[keep1], m2[keep2] = 1, 1
    actor, critic = Actor(4, 1, (6, 5)), Critic(4, 1, (6, 5), action_layer=action_layer)
    for net in (actor, critic):
        net.set_row_masks(m1, m2)
    small_actor, small_critic = actor.sliced(keep1, keep2), critic.sliced(keep1, keep2)
    s, a = torch.randn(20, 4), torch.rand(20, 1)
    assert small_actor.hidden == (3, 2) and small_critic.hidden == (3, 2)
    torch.testing.assert_close(small_actor(s), actor(s), atol=1e-6, rtol=0)
    torch.testing.assert_close(small_critic(s, a), critic(s, a), atol=1e-6, rtol=0)
    assert small_critic.l1.in_features == critic.l1.in_features  # state (and action) inputs stay
    assert small_critic.l2.in_features == 3 + (1 if action_layer == 2 else 0)
