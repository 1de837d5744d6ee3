"""Actor and critic MLPs of DDPG: two ReLU hidden layers ``l1``, ``l2`` and an output layer ``l3``.

Both networks follow Eq. 4.10 of the thesis,

    z1 = W1 x + b1,  h1 = relu(z1) * m1                         (4.10a)
    z2 = W2 h1 + b2, h2 = relu(z2) * m2                         (4.10b)
    a  = sc_a * tanh(W3 h2 + b3)     (actor; the critic has no squashing)   (4.10c)

with per-hidden-layer **row masks** ``m1``, ``m2`` (buffers ``mask1``, ``mask2``, all ones for a
dense network). Multiplying a hidden unit's output by 0 is the same as zeroing its row of W and
its bias, so a masked unit emits exactly 0 (no ``relu(b)`` leaks through) and gets no gradient.
The pruning layer (``trikaya_lite.pruning``) sets these masks (:meth:`set_row_masks`) and slices the survivors into a
smaller dense network (:meth:`sliced`); its result equals the masked network's output.

Layout of the weights, which pruning relies on:

* ``l1.weight`` is (n1, d_in); its columns are the network inputs and are never removed.
* ``l2.weight`` is (n2, n1 [+ d_a]); columns ``[0, n1)`` belong to the units of layer 1. In the
  critic with ``action_layer=2`` (the ATACOM reference) the last d_a columns take the action
  alpha; they are inputs and are never removed. With ``action_layer=1`` the critic instead takes
  ``cat(s, alpha)`` in ``l1``.
* ``l3.weight`` is (d_out, n2).

Initialisation: hidden layers keep PyTorch's default U(+-1/sqrt(fan_in)) (the fan-in rule of the
original DDPG paper); the output layer is U(+-3e-3), as the reference (atacom facts, Section 3).
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
import torch
from torch import nn
from torch.nn import functional as F

__all__ = ["check_hidden", "Actor", "Critic", "OUTPUT_INIT", "actor_forward", "numpy_policy"]

OUTPUT_INIT = 3e-3


def check_hidden(hidden: Sequence[int], name: str = "hidden") -> tuple[int, int]:
    """Return ``hidden`` as a pair of positive ints ``(n1, n2)`` or raise a ValueError naming it."""
    try:
        sizes = tuple(hidden)
    except TypeError:
        raise ValueError(f"{name} must be two positive integers [n1, n2], got {hidden!r}") from None
    if len(sizes) != 2 or not all(isinstance(n, int) and not isinstance(n, bool) and n >= 1 for n in sizes):
        raise ValueError(f"{name} must be two positive integers [n1, n2], got {list(sizes)!r}")
    return sizes


class _TwoHiddenLayers(nn.Module):
    """Shared parts: the three linear layers, the row masks, slicing and parameter counts."""

    l1: nn.Linear
    l2: nn.Linear
    l3: nn.Linear

    def _build(self, in1: int, extra2: int, out: int, hidden: Sequence[int]) -> None:
        n1, n2 = self.hidden = check_hidden(hidden)
        self.l1 = nn.Linear(in1, n1)
        self.l2 = nn.Linear(n1 + extra2, n2)
        self.l3 = nn.Linear(n2, out)
        nn.init.uniform_(self.l3.weight, -OUTPUT_INIT, OUTPUT_INIT)
        nn.init.uniform_(self.l3.bias, -OUTPUT_INIT, OUTPUT_INIT)
        self.register_buffer("mask1", torch.ones(n1))
        self.register_buffer("mask2", torch.ones(n2))

    def set_row_masks(self, mask1, mask2) -> None:
        """Set the 0/1 row masks of the hidden layers (m1 of length n1, m2 of length n2)."""
        for name, mask in (("mask1", mask1), ("mask2", mask2)):
            mask = torch.as_tensor(mask, dtype=self.l1.weight.dtype)
            current = getattr(self, name)
            if mask.shape != current.shape:
                raise ValueError(f"{name} must have shape {tuple(current.shape)}, got {tuple(mask.shape)}")
            if not torch.all((mask == 0) | (mask == 1)):
                raise ValueError(f"{name} must hold only 0 and 1, got {mask.tolist()}")
            current.copy_(mask)

    def alive(self) -> tuple[list[int], list[int]]:
        """Indices of the unmasked units of layers 1 and 2 (the survivor sets S_1, S_2)."""
        return (
            [int(i) for i in torch.nonzero(self.mask1).flatten()],
            [int(i) for i in torch.nonzero(self.mask2).flatten()],
        )

    def parameter_count(self) -> int:
        return sum(p.numel() for p in self.parameters())

    # The layers are applied with F.linear rather than called: the same arithmetic without the
    # module-call overhead, which is about 15 % of a DDPG update at these sizes.
    def _hidden(self, x1: torch.Tensor, action: torch.Tensor | None = None) -> torch.Tensor:
        h1 = F.relu(F.linear(x1, self.l1.weight, self.l1.bias)) * self.mask1
        if action is not None:
            h1 = torch.cat((h1, action), dim=-1)
        return F.relu(F.linear(h1, self.l2.weight, self.l2.bias)) * self.mask2

    def _output(self, h2: torch.Tensor) -> torch.Tensor:
        return F.linear(h2, self.l3.weight, self.l3.bias)

    def _sliced_into(self, small: "_TwoHiddenLayers", keep1: Sequence[int], keep2: Sequence[int]) -> None:
        k1 = torch.as_tensor(list(keep1), dtype=torch.long)
        k2 = torch.as_tensor(list(keep2), dtype=torch.long)
        n1 = self.hidden[0]
        cols2 = torch.cat((k1, torch.arange(n1, self.l2.in_features)))  # keep the action columns
        with torch.no_grad():
            small.l1.weight.copy_(self.l1.weight[k1])
            small.l1.bias.copy_(self.l1.bias[k1])
            small.l2.weight.copy_(self.l2.weight[k2][:, cols2])
            small.l2.bias.copy_(self.l2.bias[k2])
            small.l3.weight.copy_(self.l3.weight[:, k2])
            small.l3.bias.copy_(self.l3.bias)


class Actor(_TwoHiddenLayers):
    """pi_theta(s) = sc_a * tanh(MLP(s)): the tangent coordinate alpha (Eqs. 3.39 and 4.10).

    ``s`` is the min-max normalised observation (Algorithm 4.1, line 4); ``action_scale`` is
    sc_a (1 for the ManifoldEnv, whose action space is [-1, 1]^k).
    """

    def __init__(self, obs_dim: int, action_dim: int, hidden: Sequence[int] = (100, 100), action_scale: float = 1.0):
        super().__init__()
        self.obs_dim, self.action_dim, self.action_scale = int(obs_dim), int(action_dim), float(action_scale)
        self._build(self.obs_dim, 0, self.action_dim, hidden)

    def forward(self, s: torch.Tensor) -> torch.Tensor:
        return self.squash(self.pre_activation(s))

    def pre_activation(self, s: torch.Tensor) -> torch.Tensor:
        """z = W3 h2 + b3, the value inside the tanh of Eq. 4.10c."""
        return self._output(self._hidden(s))

    def squash(self, z: torch.Tensor) -> torch.Tensor:
        """a = sc_a tanh(z) (Eq. 4.10c)."""
        return self.action_scale * torch.tanh(z)

    def sliced(self, keep1: Sequence[int], keep2: Sequence[int]) -> "Actor":
        """A dense actor with only units ``keep1`` of layer 1 and ``keep2`` of layer 2."""
        small = Actor(self.obs_dim, self.action_dim, (len(keep1), len(keep2)), self.action_scale)
        self._sliced_into(small, keep1, keep2)
        return small


class Critic(_TwoHiddenLayers):
    """Q_phi(s, alpha): the state enters layer 1, the action joins at ``action_layer`` (Eq. 3.44).

    ``action_layer=2`` is the ATACOM reference's critic (state in l1, action concatenated to
    h1 before l2); ``action_layer=1`` is the common ``cat(s, alpha)`` input.
    """

    def __init__(self, obs_dim: int, action_dim: int, hidden: Sequence[int] = (100, 100), action_layer: int = 2):
        super().__init__()
        if action_layer not in (1, 2):
            raise ValueError(f"action_layer must be 1 or 2, got {action_layer!r}")
        self.obs_dim, self.action_dim, self.action_layer = int(obs_dim), int(action_dim), action_layer
        if action_layer == 1:
            self._build(self.obs_dim + self.action_dim, 0, 1, hidden)
        else:
            self._build(self.obs_dim, self.action_dim, 1, hidden)

    def forward(self, s: torch.Tensor, alpha: torch.Tensor) -> torch.Tensor:
        """Q(s, alpha) as a (batch,) tensor."""
        if self.action_layer == 1:
            h2 = self._hidden(torch.cat((s, alpha), dim=-1))
        else:
            h2 = self._hidden(s, alpha)
        return self._output(h2).squeeze(-1)

    def sliced(self, keep1: Sequence[int], keep2: Sequence[int]) -> "Critic":
        """A dense critic with only units ``keep1`` and ``keep2``; state and action inputs stay."""
        small = Critic(self.obs_dim, self.action_dim, (len(keep1), len(keep2)), self.action_layer)
        self._sliced_into(small, keep1, keep2)
        return small


# ---------------------------------------------------------------------------------------------- acting in numpy
def actor_forward(s: np.ndarray, W: list, b: list, m1, m2, scale) -> np.ndarray:
    """The actor's policy sc_a tanh(W3 h2 + b3) on normalised observations (Eqs. 3.39 and 4.10), float64.

    ``s`` is one observation [d] (one matrix-vector product per layer) or R of them [R, d] (one
    matrix-vector product per row, so row r is bit for bit the policy of s[r]; one matrix product
    for the batch would round differently). For a stack the weights are [R, out, in] (one network
    per row, as in lockstep) or [out, in] (one network for all rows), biases and masks [R, out] or [out].
    """
    if s.ndim == 1:
        h1 = np.maximum(W[0] @ s + b[0], 0.0) * m1
        h2 = np.maximum(W[1] @ h1 + b[1], 0.0) * m2
        return (scale * np.tanh(W[2] @ h2 + b[2])).astype(np.float64)
    x = s[:, :, None]
    h1 = np.maximum(W[0] @ x + b[0][..., None], 0.0) * m1[..., None]
    h2 = np.maximum(W[1] @ h1 + b[1][..., None], 0.0) * m2[..., None]
    return (scale * np.tanh(W[2] @ h2 + b[2][..., None]))[:, :, 0].astype(np.float64)


def numpy_policy(W: list, b: list, m1, m2, centre, half_range, scale):
    """A numpy copy of an actor's deterministic policy obs -> alpha (Eqs. 3.39 and 4.10): :func:`actor_forward`.

    ``W``, ``b``: the three layers' float32 weights and biases (copied); m1, m2 the row masks;
    observations are min-max normalised with ``centre`` and ``half_range`` (Algorithm 4.1, line 4).
    Takes one observation [d] or a batch [B, d] (row b bit for bit the policy of obs[b]).
    """
    W, b = [np.array(w, dtype=np.float32) for w in W], [np.array(v, dtype=np.float32) for v in b]
    m1, m2 = np.array(m1, dtype=np.float32), np.array(m2, dtype=np.float32)
    centre, half_range, scale = np.array(centre), np.array(half_range), np.float32(scale)

    def policy(obs) -> np.ndarray:
        return actor_forward((np.asarray(obs, dtype=np.float32) - centre) / half_range, W, b, m1, m2, scale)

    return policy
