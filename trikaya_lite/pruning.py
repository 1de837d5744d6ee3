"""Lottery tickets: structured row pruning, OSMP, IMP with late rewinding, ticket slicing.

Notation as the thesis (Sections 3.3-3.4 and 4.3): hidden layers l = 1, 2 with row masks m_l,
M_l = diag(m_l), row scores s_l(i) = ||W_l[i, :]||_p (Eq. 3.59), target sparsity zeta, R rounds
with per-round fraction q = 1 - (1 - zeta)^(1/R) (Eq. 3.60), alive fractions rho_l (Eq. 4.9) and
survivor sets S_l. A ticket is the late-rewind network (epoch 1 of the full run, Eq. 4.8) sliced
to its survivors (Eq. 4.11).

The networks are :class:`~trikaya_lite.agents.networks.Actor` / ``Critic``: layers ``l1``, ``l2``,
``l3`` and buffers ``mask1``, ``mask2`` that multiply the hidden outputs, so a masked unit emits
exactly 0 whatever its bias (the bias trap of ``torch.nn.utils.prune``, which masks weights only).
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from typing import Callable, Sequence

import torch
from torch import nn

__all__ = [
    "row_scores",
    "per_round_fraction",
    "prune_count",
    "target_size",
    "prune_rows",
    "alive_fraction",
    "survivors",
    "apply_masks",
    "register_gradient_masks",
    "prune_round",
    "osmp",
    "imp",
    "IMPResult",
    "enforce_masks",
    "slice_ticket",
    "short_hidden",
    "unstructured_prune",
    "parameter_count",
    "flops",
    "sparsity_report",
]

HIDDEN = (("l1", "mask1"), ("l2", "mask2"))


# ---------------------------------------------------------------------- scores and schedules
def row_scores(layer: nn.Linear, p: float = 2.0, include_bias: bool = False) -> torch.Tensor:
    """s_l(i) = ||W_l[i, :]||_p (Eq. 3.59), or sqrt(s_l(i)^2 + b_l(i)^2) with the bias folded in (Section 4.3)."""
    if not p >= 1:
        raise ValueError(f"the norm order p must be >= 1, got {p!r}")
    with torch.no_grad():
        scores = torch.linalg.vector_norm(layer.weight, ord=p, dim=1)
        if include_bias and layer.bias is not None:
            scores = torch.sqrt(scores**2 + layer.bias**2)
    return scores


def _check_sparsity(zeta: float) -> float:
    if not (isinstance(zeta, (int, float)) and 0.0 < zeta < 1.0):
        raise ValueError(f"target sparsity zeta must lie in (0, 1), got {zeta!r}")
    return float(zeta)


def per_round_fraction(zeta: float, rounds: int) -> float:
    """q = 1 - (1 - zeta)^(1/R): after R rounds a fraction (1 - q)^R = 1 - zeta is alive (Eq. 3.60)."""
    _check_sparsity(zeta)
    if not (isinstance(rounds, int) and rounds >= 1):
        raise ValueError(f"the number of pruning rounds R must be an integer >= 1, got {rounds!r}")
    return 1.0 - (1.0 - zeta) ** (1.0 / rounds)


def prune_count(alive: int, q: float) -> int:
    """k_l = ceil(q * max(|A_l|, 1)) while more than one unit is alive, else 0 (Section 4.3)."""
    if not 0.0 <= q <= 1.0:
        raise ValueError(f"the per-round fraction q must lie in [0, 1], got {q!r}")
    return math.ceil(q * max(alive, 1) - 1e-12) if alive > 1 else 0


def target_size(n: int, zeta: float) -> int:
    """Units left of n at sparsity zeta: max(1, round((1 - zeta) n)), the shape of Algorithm 4.5 line 2."""
    return max(1, round((1.0 - _check_sparsity(zeta)) * n))


def short_hidden(hidden: Sequence[int], zeta: float) -> tuple[int, int]:
    """[n'_1, n'_2] = (1 - zeta) [n_1, n_2]: the random-short (and ticket) shape (Algorithm 4.5 line 2)."""
    return tuple(target_size(int(n), zeta) for n in hidden)


def prune_rows(scores: torch.Tensor, mask: torch.Tensor, k: int) -> torch.Tensor:
    """A new mask with the k lowest-scoring *alive* rows removed (already pruned rows score +inf)."""
    if scores.shape != mask.shape:
        raise ValueError(f"scores {tuple(scores.shape)} and mask {tuple(mask.shape)} must have the same shape")
    alive = int(mask.sum())
    if k < 0 or k >= alive:
        raise ValueError(f"cannot prune {k} of {alive} alive units: at least one unit must survive")
    masked_scores = torch.where(mask > 0, scores, torch.full_like(scores, math.inf))
    new_mask = mask.clone()
    if k:
        new_mask[torch.argsort(masked_scores, stable=True)[:k]] = 0.0
    return new_mask


# ---------------------------------------------------------------------- masks on a network
def alive_fraction(net: nn.Module) -> tuple[float, float]:
    """(rho_1, rho_2): the fraction of units alive in each hidden layer (Eq. 4.9)."""
    return tuple(float(getattr(net, mask).mean()) for _, mask in HIDDEN)


def survivors(net: nn.Module) -> tuple[list[int], list[int]]:
    """The survivor index sets S_1, S_2 = {i | m_l(i) = 1} (Section 4.3)."""
    return net.alive()


def apply_masks(net: nn.Module) -> None:
    """Re-projection W_l <- M_l W_l, b_l <- M_l b_l (Section 3.4, Eq. 3.58): pruned rows become 0."""
    with torch.no_grad():
        for layer, mask in HIDDEN:
            m = getattr(net, mask)
            getattr(net, layer).weight.mul_(m[:, None])
            getattr(net, layer).bias.mul_(m)


def register_gradient_masks(net: nn.Module) -> list:
    """Gradient masking grad W_l <- M_l grad W_l, grad b_l <- m_l grad b_l (Section 4.3), as tensor hooks.

    The hooks read the current mask at every backward pass, so later prunes need no new hooks.
    Returns the hook handles (``handle.remove()`` undoes them).
    """
    handles = []
    for layer, mask in HIDDEN:
        linear = getattr(net, layer)
        handles.append(linear.weight.register_hook(lambda g, n=net, m=mask: g * getattr(n, m)[:, None]))
        handles.append(linear.bias.register_hook(lambda g, n=net, m=mask: g * getattr(n, m)))
    return handles


def enforce_masks(agent) -> None:
    """Make an agent's networks (four; six with TD3's twin critic) consistent with its online networks' masks and reset Adam.

    Targets take the masks of their online networks; all are re-projected; the optimisers
    are rebuilt (optimizer hygiene: no stale momentum on zeroed rows, Algorithm 4.4 line 21) and
    re-project the online networks after every step (``register_step_post_hook``). An agent with
    other networks (SAC: twin critics, no target actor) does the same in its own ``enforce_masks``.
    """
    if hasattr(agent, "enforce_masks"):
        agent.enforce_masks()
        return
    critic2 = getattr(agent, "critic2", None)  # DDPG's twin critic (TD3), when it has one
    pairs = [(agent.actor, agent.actor_target), (agent.critic, agent.critic_target)]
    pairs += [(critic2, agent.critic2_target)] if critic2 is not None else []
    for online, target in pairs:
        target.set_row_masks(online.mask1, online.mask2)
        for net in (online, target):
            apply_masks(net)
    twin = {"critic2": critic2, "critic2_target": agent.critic2_target} if critic2 is not None else {}
    agent.set_networks(agent.actor, agent.critic, agent.actor_target, agent.critic_target, **twin)
    agent.actor_optim.register_step_post_hook(lambda *_: apply_masks(agent.actor))
    agent.critic_optim.register_step_post_hook(lambda *_: [apply_masks(critic) for critic in agent.critics])


def prune_round(net: nn.Module, q: float, zeta: float, p: float = 2.0, include_bias: bool = True) -> None:
    """One structured prune of both hidden layers (Algorithm 4.4, lines 15-20).

    Each layer loses k_l = ceil(q |A_l|) of its lowest-scoring alive units, but never drops below
    the target size (1 - zeta) n_l, so with equal layers ticket and random short share the shape
    of Algorithm 4.5. (With unequal layers IMP's stop rule, rho_min <= 1 - zeta, can end with the
    larger layer above its target; the pipeline then sizes the random short from the ticket.)
    """
    for layer, mask in HIDDEN:
        m = getattr(net, mask)
        alive, floor = int(m.sum()), target_size(m.numel(), zeta)
        k = min(prune_count(alive, q), max(alive - floor, 0))
        m.copy_(prune_rows(row_scores(getattr(net, layer), p, include_bias), m, k))
    apply_masks(net)


def osmp(net: nn.Module, zeta: float, p: float = 2.0, include_bias: bool = True) -> None:
    """One-shot magnitude pruning to sparsity zeta, structured: Algorithm 3.2 on rows (Section 3.4).

    Each hidden layer keeps its (1 - zeta) n_l highest-scoring units.
    """
    prune_round(net, q=1.0, zeta=zeta, p=p, include_bias=include_bias)


@dataclass
class IMPResult:
    """What IMP found: survivor sets per network and the alive fractions after every round."""

    actor_survivors: tuple[list[int], list[int]]
    critic_survivors: tuple[list[int], list[int]] | None
    rho_history: list[tuple[float, float]]
    rounds_run: int


def imp(
    agent,
    zeta: float,
    rounds: int,
    epochs_between: int,
    train_epoch: Callable[[], None],
    prune_critic: bool = False,
    p: float = 2.0,
    include_bias: bool = True,
) -> IMPResult:
    """Iterative magnitude pruning of a trained agent (Algorithm 4.4, lines 9-24).

    For r = 1..R: train K = ``epochs_between`` epochs (``train_epoch()``), prune a fraction q
    (Eq. 3.60) of each hidden layer of the actor (and of the critic, or both of SAC's ``critics``,
    with ``prune_critic``), keep targets consistent and reset the optimisers, then stop once
    rho_min <= 1 - zeta (Eq. 4.9; Algorithm 4.4 line 23 prints "<= zeta", a slip). Masks stay on
    the agent's networks.
    """
    q = per_round_fraction(zeta, rounds)
    if not (isinstance(epochs_between, int) and epochs_between >= 0):
        raise ValueError(f"epochs between prunes K must be an integer >= 0, got {epochs_between!r}")
    nets = [agent.actor] + (list(getattr(agent, "critics", [agent.critic])) if prune_critic else [])
    history, r = [], 0
    enforce_masks(agent)
    for r in range(1, rounds + 1):  # noqa: B007 - the rounds run are returned
        for _ in range(epochs_between):
            train_epoch()
        for net in nets:
            prune_round(net, q, zeta, p, include_bias)
        enforce_masks(agent)
        history.append(alive_fraction(agent.actor))
        if min(alive_fraction(net)[i] for net in nets for i in (0, 1)) <= 1.0 - zeta + 1e-12:
            break
    return IMPResult(survivors(agent.actor), survivors(agent.critic) if prune_critic else None, history, r)


# ---------------------------------------------------------------------- tickets
def slice_ticket(
    rewind_net: nn.Module, survivor_sets: Sequence[Sequence[int]], fold_pruned_bias: bool = False
) -> nn.Module:
    """The ticket: late-rewind parameters sliced to the survivors (Eq. 4.11a-c).

    W'_1 = W_1[S_1, :], b'_1 = b_1[S_1]; W'_2 = W_2[S_2, :][:, S_1], b'_2 = b_2[S_2];
    W'_3 = W_3[:, S_2], b'_3 = b_3. The critic's state and action columns are kept.

    ``fold_pruned_bias`` is for networks pruned by zeroing weight rows only (as
    ``torch.nn.utils.prune`` does): their pruned units still emit relu(b_i), which is folded into
    the next layer's bias, W_next[:, i] relu(b_i), so the ticket computes the same function.
    """
    keep1, keep2 = (sorted(int(i) for i in s) for s in survivor_sets)
    for layer, keep, n in (("layer 1", keep1, rewind_net.hidden[0]), ("layer 2", keep2, rewind_net.hidden[1])):
        if not keep or len(set(keep)) != len(keep) or min(keep) < 0 or max(keep) >= n:
            raise ValueError(f"survivors of {layer} must be distinct indices in [0, {n}), got {keep}")
    source = rewind_net
    if fold_pruned_bias:
        source = copy.deepcopy(rewind_net)
        _fold_dead_biases(source, keep1, keep2)
    return source.sliced(keep1, keep2)


def _fold_dead_biases(net: nn.Module, keep1: list[int], keep2: list[int]) -> None:
    """Move the constant outputs relu(b_i) of pruned units into the next layer's bias."""
    with torch.no_grad():
        for (layer, _), nxt, keep in ((HIDDEN[0], net.l2, keep1), (HIDDEN[1], net.l3, keep2)):
            linear = getattr(net, layer)
            dead = torch.ones(linear.out_features, dtype=torch.bool)
            dead[keep] = False
            constant = torch.relu(linear.bias[dead])
            nxt.bias += nxt.weight[:, : linear.out_features][:, dead] @ constant
            linear.bias[dead] = 0.0


# ---------------------------------------------------------------------- unstructured comparison
def unstructured_prune(net: nn.Module, amount: float) -> tuple[nn.Module, float]:
    """Global L1 magnitude pruning of all weight matrices (Eqs. 3.49-3.50), via ``torch.nn.utils.prune``.

    Returns a pruned copy (masks baked in) and its parameter sparsity (Eq. 3.48). The layers keep
    their shapes, so nothing gets faster: the contrast with structured tickets.
    """
    from torch.nn.utils import prune

    _check_sparsity(amount)
    pruned = copy.deepcopy(net)
    weights = [(getattr(pruned, name), "weight") for name in ("l1", "l2", "l3")]
    prune.global_unstructured(weights, pruning_method=prune.L1Unstructured, amount=amount)
    for module, name in weights:
        prune.remove(module, name)
    total = sum(p.numel() for p in pruned.parameters())
    zeros = sum(int((p == 0).sum()) for p in pruned.parameters())
    return pruned, zeros / total


# ---------------------------------------------------------------------- accounting
def _layers(net: nn.Module) -> list[nn.Linear]:
    return [net.l1, net.l2, net.l3]


def parameter_count(net: nn.Module) -> int:
    """Parameters of the dense layers (weights and biases)."""
    return sum(layer.weight.numel() + layer.bias.numel() for layer in _layers(net))


def flops(net: nn.Module) -> int:
    """FLOPs of one forward pass: 2 in out per linear layer (a multiply and an add per weight)."""
    return sum(2 * layer.in_features * layer.out_features for layer in _layers(net))


def sparsity_report(full: nn.Module, ticket: nn.Module) -> dict:
    """Sparsity three ways: neurons removed per layer, parameters removed, FLOPs per forward."""
    report = {
        "neurons": {
            f"layer{i + 1}": {"full": int(a), "ticket": int(b), "removed": 1 - b / a}
            for i, (a, b) in enumerate(zip(full.hidden, ticket.hidden))
        }
    }
    for key, count in (("parameters", parameter_count), ("flops", flops)):
        a, b = count(full), count(ticket)
        report[key] = {"full": a, "ticket": b, "removed": 1 - b / a}
    return report
