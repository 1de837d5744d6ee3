"""Graders of practice 02: the Bellman target (Eq. 3.45), the soft update (Eq. 3.10), the actor loss (Eqs.
3.42-3.43).

They pass torch tensors and the package's networks and import ``torch`` inside each checker.
"""

from __future__ import annotations

import numpy as np

from .framework import _call, checker, _close, _ddpg_case, _describe, _expect, _is_tensor, _numpy

__all__ = ["check_bellman_target", "check_soft_update", "check_actor_loss"]


@checker("Exercise: the Bellman target with terminal masking (Eq. 3.45)")
def check_bellman_target(bellman_target) -> int:
    """``bellman_target(reward, next_obs_n, terminated, truncated, actor_target, critic_target, gamma)`` -> y (batch,).

    Compared with ``DDPG.bellman_target``: y = r + gamma (1 - terminated) Q'(s_k, pi'(s_k)); a
    truncated transition (time limit) keeps its bootstrap.
    """
    import torch

    rng = torch.Generator().manual_seed(21)
    flags16 = (torch.rand(16, generator=rng) < 0.3).float(), (torch.rand(16, generator=rng) < 0.3).float()
    cases = [  # (seed, terminated, truncated, gamma, action_dim, critic_action_layer)
        (0, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], 0.99, 1, 2),  # no episode ends here
        (1, [0.0, 1.0, 0.0, 1.0], [0.0, 0.0, 0.0, 0.0], 0.9, 1, 2),  # two terminal transitions
        (2, [0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], 0.99, 1, 2),  # one time limit
        (3, flags16[0], torch.maximum(flags16[1] - flags16[0], torch.zeros(16)), 0.95, 2, 1),
        (4, [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], 0.0, 1, 2),  # gamma = 0: y = r
    ]
    for seed, terminated, truncated, gamma, action_dim, layer in cases:
        agent = _ddpg_case(seed, action_dim=action_dim, gamma=gamma, critic_action_layer=layer)
        terminated = torch.as_tensor(terminated, dtype=torch.float32)
        truncated = torch.as_tensor(truncated, dtype=torch.float32)
        batch = terminated.numel()
        generator = torch.Generator().manual_seed(100 + seed)
        reward = torch.rand(batch, generator=generator)
        next_obs_n = 2 * torch.rand(batch, 4, generator=generator) - 1
        expected = _numpy(agent.bellman_target(reward, next_obs_n, terminated))
        with torch.no_grad():
            next_q = _numpy(agent.critic_target(next_obs_n, agent.actor_target(next_obs_n)))
        r, d, t = _numpy(reward), _numpy(terminated), _numpy(truncated)
        args = {
            "reward": reward,
            "next_obs_n": next_obs_n,
            "terminated": terminated,
            "truncated": truncated,
            "actor_target": agent.actor_target,
            "critic_target": agent.critic_target,
            "gamma": gamma,
        }
        call = _describe("bellman_target", args)
        hints = [
            (
                lambda got: d.any() and _close(got, r + gamma * next_q, atol=1e-5),
                "a terminated transition has no successor state, so it gets no bootstrap: multiply "
                "gamma Q'(s_k, pi'(s_k)) by (1 - terminated).",
            ),
            (
                lambda got: t.any() and _close(got, r + gamma * (1 - np.maximum(d, t)) * next_q, atol=1e-5),
                "truncated is not terminal: the time limit cut the episode off, but s_k still has a future, so its "
                "bootstrap stays. Only terminated masks it (the replay buffer does not even store truncated).",
            ),
            (
                lambda got: _close(got, (1 - d) * (r + gamma * next_q), atol=1e-5),
                "the reward of the last step still counts: the mask multiplies only the bootstrap term, not r.",
            ),
            (
                lambda got: _close(got, r + gamma * d * next_q, atol=1e-5),
                "the mask is inverted: (1 - terminated) is 1 for an ordinary transition and 0 for a terminal one.",
            ),
            (lambda got: _close(got, r + (1 - d) * next_q, atol=1e-5), "the discount factor gamma is missing."),
            (lambda got: _close(got, gamma * (1 - d) * next_q, atol=1e-5), "the reward r is missing."),
        ]
        _expect(call, _call(bellman_target, "bellman_target", args), expected, atol=1e-5, rtol=1e-5, hints=hints)
    return len(cases)


@checker("Exercise: the soft (Polyak) update of a target network (Eq. 3.10)")
def check_soft_update(soft_update) -> int:
    """``soft_update(target, source, tau)`` moves every parameter of ``target`` a fraction tau towards ``source``.

    In place; compared with ``DDPG.polyak_update``. The source must not change.
    """
    import copy

    cases = [(0, "actor", 0.1, 2), (1, "critic", 0.005, 2), (2, "actor", 1.0, 2), (3, "critic", 0.25, 1)]
    for seed, which, tau, layer in cases:
        agent = _ddpg_case(seed, critic_action_layer=layer)
        reference = copy.deepcopy(agent)
        reference.polyak_update(tau)
        expected = {n: _numpy(p) for n, p in getattr(reference, f"{which}_target").named_parameters()}
        target, source = getattr(agent, f"{which}_target"), getattr(agent, which)
        target_before = {n: _numpy(p) for n, p in target.named_parameters()}
        source_before = {n: _numpy(p) for n, p in source.named_parameters()}
        args = {"target": target, "source": source, "tau": tau}
        call = _describe("soft_update", args)
        _call(soft_update, "soft_update", args)
        for name, parameter in source.named_parameters():
            if not _close(_numpy(parameter), source_before[name], atol=0.0, rtol=0.0):
                raise AssertionError(
                    f"{call}\n  expected the source (online) network to stay as it was, got a "
                    f"changed source.{name}\n  hint: only the target moves; the online network "
                    f"is trained by its optimiser."
                )
        for name, parameter in target.named_parameters():
            theta, theta_target = source_before[name].ravel(), target_before[name].ravel()
            hints = [
                (
                    lambda got: _close(got, (1 - tau) * theta + tau * theta_target, atol=1e-6),
                    "tau is on the wrong side: tau is the (small) weight of the online parameters, so the target "
                    "keeps 1 - tau of itself and moves only a little each update.",
                ),
                (
                    lambda got: _close(got, theta, atol=1e-6),
                    "that is a hard copy of the online parameters (tau = 1): the target should only move a "
                    "fraction tau of the way.",
                ),
                (
                    lambda got: _close(got, theta_target, atol=1e-7),
                    "this parameter of the target did not change. Change the target's own tensors in place (under "
                    "torch.no_grad()); binding a new tensor to a loop variable leaves the network as it was. "
                    "Biases are parameters too.",
                ),
            ]
            _expect(
                f"{call}\n  then target.{name} (flattened)",
                _numpy(parameter).ravel(),
                expected[name].ravel(),
                atol=1e-6,
                rtol=1e-5,
                hints=hints,
            )
    return len(cases)


@checker("Exercise: the actor loss (Eq. 3.42)")
def check_actor_loss(actor_loss) -> int:
    """``actor_loss(actor, critic, obs_n)`` -> L = -mean_s Q(s, pi(s)), a scalar tensor the actor can be trained on.

    Compared with ``DDPG.actor_loss``: the value, then the gradient for every actor parameter (Eq. 3.43).
    """
    import torch

    cases = [(0, 1, 1, 2, 1.0), (1, 8, 1, 2, 1.0), (2, 32, 2, 1, 1.0), (3, 16, 1, 2, 2.0)]
    for seed, batch, action_dim, layer, scale in cases:  # seed, batch, action_dim, critic_action_layer, sc_a
        agent = _ddpg_case(seed, action_dim=action_dim, critic_action_layer=layer, action_scale=scale)
        obs_n = 2 * torch.rand(batch, 4, generator=torch.Generator().manual_seed(200 + seed)) - 1
        reference = agent.actor_loss(obs_n)
        names, params = zip(*agent.actor.named_parameters())
        expected_grads = [_numpy(g) for g in torch.autograd.grad(reference, params)]
        expected = float(reference.detach())
        args = {"actor": agent.actor, "critic": agent.critic, "obs_n": obs_n}
        call = _describe("actor_loss", args)
        got = _call(actor_loss, "actor_loss", args)
        hints = [
            (
                lambda value: _close(value, -expected) and abs(expected) > 1e-9,
                "the sign is flipped: the actor maximises Q, so its loss (which the optimiser minimises) is -Q.",
            ),
            (
                lambda value: batch > 1 and _close(value, expected * batch),
                "that is the sum over the batch: L_actor is an expectation over s ~ D, the mean.",
            ),
            (
                lambda value: value.size == batch > 1,
                "return one number: the mean over the batch (one value per state is the critic's Q, not the loss).",
            ),
        ]
        _expect(call, got, np.array(expected), atol=1e-6, rtol=1e-5, vector=True, hints=hints)
        if not (_is_tensor(got) and got.requires_grad):
            raise AssertionError(
                f"{call}\n  expected a torch tensor that the actor's parameters can be "
                f"differentiated through, got {type(got).__name__} without a gradient\n  hint: "
                f"compute it with torch operations on the networks' outputs (no .item(), "
                f"numpy or torch.no_grad())."
            )
        try:
            grads = torch.autograd.grad(got.sum(), params, allow_unused=True)
        except RuntimeError as error:
            raise AssertionError(
                f"{call}\n  expected a loss that can still be differentiated, got an error when "
                f"differentiating it: {error}\n  hint: return the loss; the update calls "
                f"backward on it."
            ) from None
        for name, grad, expected_grad in zip(names, grads, expected_grads):
            value = np.zeros_like(expected_grad) if grad is None else _numpy(grad)
            _expect(
                f"{call}\n  the gradient of the loss with respect to actor.{name} (Eq. 3.43, flattened)",
                value.ravel(),
                expected_grad.ravel(),
                atol=1e-6,
                rtol=1e-4,
                hints=[
                    (
                        lambda g: not np.any(g),
                        "no gradient reaches the actor: the action the critic scores must be the actor's own "
                        "output, still attached to the actor (not detached, not converted to numpy).",
                    ),
                    (lambda g, e=expected_grad.ravel(): _close(g, -e, atol=1e-6), "the gradient points the wrong way."),
                ],
            )
    return len(cases)
