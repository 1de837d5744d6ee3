"""Graders of practice 05: the IMP per-round fraction (Eq. 3.60), row scores, a round's mask, slicing a ticket
(Eq. 4.11).

They import ``torch`` inside each checker.
"""

from __future__ import annotations

import numpy as np

from .framework import _as_array, _call, checker, _close, _describe, _expect, _numpy

__all__ = ["check_per_round_fraction", "check_row_scores", "check_prune_mask", "check_slice_ticket"]


@checker("Exercise: the IMP per-round fraction q (Eq. 3.60)")
def check_per_round_fraction(per_round_fraction) -> int:
    """``per_round_fraction(zeta, rounds)`` -> q = 1 - (1 - zeta)^(1/R), compared with ``pruning.per_round_fraction``."""
    from ...pruning import per_round_fraction as reference

    cases = [(0.75, 2), (0.5, 1), (0.99, 5), (0.9, 3), (0.97, 10), (0.2, 4)]
    for zeta, rounds in cases:
        args = {"zeta": zeta, "rounds": rounds}
        call = _describe("per_round_fraction", args)
        hints = [
            (
                lambda got: np.isclose(got, 1 - (1 - zeta) ** rounds),
                "the exponent is 1/R, not R: R rounds that each keep 1 - q leave (1 - q)^R, and that must equal "
                "1 - zeta; solve for q.",
            ),
            (
                lambda got: np.isclose(got, zeta / rounds),
                "pruning compounds: each round removes a fraction q of what is still alive, so the surviving "
                "fractions multiply, they do not add.",
            ),
            (
                lambda got: np.isclose(got, (1 - zeta) ** (1 / rounds)),
                "that is 1 - q, the fraction that survives a round; q is the fraction removed.",
            ),
            (
                lambda got: np.isclose(got, zeta ** (1 / rounds)),
                "(1 - q)^R must equal the surviving fraction 1 - zeta, not zeta.",
            ),
        ]
        _expect(
            call,
            _call(per_round_fraction, "per_round_fraction", args),
            np.array(reference(zeta, rounds)),
            vector=True,
            hints=hints,
        )
    return len(cases)


@checker("Exercise: row scores with the bias folded in (Eq. 3.59, Algorithm 4.4 line 17)")
def check_row_scores(row_scores) -> int:
    """``row_scores(weight, bias)`` -> s (n,), s_i = sqrt(||W[i, :]||_2^2 + b_i^2), compared with ``pruning.row_scores``."""
    import torch

    from ...pruning import row_scores as reference

    generator = torch.Generator().manual_seed(5)
    cases = [
        (torch.tensor([[3.0, 4.0], [1.0, -1.0]]), torch.tensor([12.0, 0.0])),
        (torch.randn(5, 3, generator=generator), torch.randn(5, generator=generator)),
        (torch.randn(3, 6, generator=generator), torch.randn(3, generator=generator)),
        (torch.randn(8, 8, generator=generator), torch.randn(8, generator=generator)),
    ]
    for weight, bias in cases:
        layer = torch.nn.Linear(weight.shape[1], weight.shape[0])
        with torch.no_grad():
            layer.weight.copy_(weight)
            layer.bias.copy_(bias)
        expected = _numpy(reference(layer, p=2.0, include_bias=True))
        W, b = _numpy(weight), _numpy(bias)
        rows = np.linalg.norm(W, axis=1)
        args = {"weight": weight, "bias": bias}
        call = _describe("row_scores", args)
        hints = [
            (
                lambda got: got.shape != expected.shape and got.size in (W.shape[1], W.shape[1] + 1),
                "one score per row: row i of W holds the weights into unit i, so reduce over the columns (dim=1); "
                "this has one score per column (per input).",
            ),
            (
                lambda got: _close(got, np.linalg.norm(W, axis=0)) or _close(got, np.sqrt((W**2).sum(0) + b**2)),
                "these are column norms: row i of W holds the weights into unit i, so reduce over dim=1.",
            ),
            (lambda got: _close(got, rows), "the bias is part of a unit's score here: s_i = sqrt(||W_i||^2 + b_i^2)."),
            (lambda got: _close(got, expected**2), "take the square root: the score is a norm, not its square."),
            (
                lambda got: _close(got, rows + np.abs(b)),
                "combine in quadrature: the score is the L2 norm of the row [W_i, b_i], sqrt(||W_i||^2 + b_i^2).",
            ),
            (
                lambda got: _close(got, np.abs(W).sum(1) + np.abs(b)) or _close(got, np.abs(W).sum(1)),
                "that is the L1 norm; Eq. 3.59 uses the L2 norm.",
            ),
        ]
        _expect(call, _call(row_scores, "row_scores", args), expected, atol=1e-6, rtol=1e-5, hints=hints)
    return len(cases)


@checker("Exercise: the mask after one pruning round (Section 4.3)")
def check_prune_mask(prune_mask) -> int:
    """``prune_mask(scores, mask, q)`` -> the new 0/1 mask without the k lowest-scoring alive units,

    k = min(ceil(q |A|), |A| - 1) for |A| alive units; compared with ``pruning.prune_rows`` / ``prune_count``.
    """
    import math

    import torch

    from ...pruning import per_round_fraction, prune_count, prune_rows

    generator = torch.Generator().manual_seed(9)
    cases = [
        (torch.tensor([0.1, 5.0, 0.2, 3.0, 0.05, 4.0]), torch.ones(6), 0.5),
        (torch.tensor([0.1, 5.0, 0.2, 3.0, 0.05, 4.0, 2.5, 0.3]), torch.tensor([1.0, 1, 1, 1, 0, 1, 1, 0]), 0.5),
        (torch.tensor([0.1, 5.0, 0.2, 3.0, 0.05, 4.0, 2.5, 0.3]), torch.tensor([1.0, 1, 1, 1, 0, 1, 1, 0]), 0.4),
        (3 * torch.rand(100, generator=generator), torch.ones(100), per_round_fraction(0.99, 5)),
        (torch.tensor([0.7, 0.2, 0.9, 0.4, 0.1]), torch.tensor([1.0, 0, 1, 1, 0]), 0.9),
        (torch.tensor([0.3, 0.8, 0.5]), torch.tensor([0.0, 1, 0]), 0.6),
    ]
    for scores, mask, q in cases:
        alive = int(mask.sum())
        k = min(prune_count(alive, q), alive - 1)
        expected = _numpy(prune_rows(scores, mask, k))
        m = _numpy(mask)

        def removing(count, order=None):
            """The mask with ``count`` alive units removed, lowest scores first (or in ``order``)."""
            ranking = np.argsort(np.where(m > 0, _numpy(scores), np.inf), kind="stable") if order is None else order
            out = m.copy()
            out[[i for i in ranking if m[i] > 0][:count]] = 0.0
            return out

        highest_first = np.argsort(-_numpy(scores), kind="stable")
        args = {"scores": scores, "mask": mask, "q": q}
        call = _describe("prune_mask", args)
        hints = [
            (
                lambda got: np.any(got[m == 0] != 0),
                "a pruned unit stays pruned: where the mask is 0 the new mask must be 0 too.",
            ),
            (lambda got: alive > 1 and not got.any(), "at least one unit must survive: remove at most |A| - 1 units."),
            (
                lambda got: _close(got, removing(min(math.floor(q * alive), alive - 1))),
                f"round the count up: k = ceil(q |A|) (here ceil({q:.4g} x {alive}) = {k}), so a round never "
                f"removes fewer units than the schedule asks for.",
            ),
            (
                lambda got: _close(got, removing(min(math.ceil(q * m.size), alive - 1))),
                f"q is a fraction of the {alive} alive units |A|, not of all {m.size} units.",
            ),
            (
                lambda got: _close(got, removing(k, highest_first)),
                "that removed the highest scores: magnitude pruning removes the units with the lowest scores.",
            ),
            (
                lambda got: (
                    got.sum() > alive - k
                    and np.isin(np.argsort(_numpy(scores), kind="stable")[:k], np.flatnonzero(m == 0)).any()
                ),
                "rank only the alive units: an already pruned unit may still have a low score, and counting it "
                "again leaves fewer units removed than k.",
            ),
            (
                lambda got: got.shape == m.shape and got.sum() != alive - k,
                f"the number of units removed is off: of the {alive} alive units this round removes k = {k}.",
            ),
        ]
        _expect(call, _call(prune_mask, "prune_mask", args), expected, hints=hints)
    return len(cases)


@checker("Exercise: slice a ticket that computes what its masked network computes (Eq. 4.11)")
def check_slice_ticket(slice_ticket) -> int:
    """``slice_ticket(W1, b1, W2, b2, W3, b3, keep1, keep2)`` -> (W1', b1', W2', b2', W3', b3') of Eq. 4.11.

    The inputs are a masked actor's parameters (pruned rows zeroed, Eq. 3.58); compared with
    ``pruning.slice_ticket``, then the actor built from the answer must act like the masked one.
    """
    import torch

    from ...agents.networks import Actor
    from ...pruning import apply_masks, osmp, slice_ticket as reference

    cases = [
        (2, 1, (3, 3), [0, 2], [1]),
        (4, 2, (6, 5), [1, 2, 4], [0, 3]),
        (3, 1, (5, 5), [0, 1, 3], [1, 2, 4]),
        (4, 1, (100, 100), None, None),
    ]  # the last: OSMP to zeta = 0.99, the [1, 1] ticket of Table 5.1
    names = ("W1'", "b1'", "W2'", "b2'", "W3'", "b3'")
    for seed, (obs_dim, action_dim, hidden, keep1, keep2) in enumerate(cases):
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(300 + seed)
            net = Actor(obs_dim, action_dim, hidden)
            with torch.no_grad():  # output weights of order 1, so that every unit shows in the actions
                net.l3.weight.uniform_(-1.0, 1.0)
                net.l3.bias.uniform_(-0.5, 0.5)
        if keep1 is None:
            osmp(net, 0.99)
            keep1, keep2 = net.alive()
        else:
            masks = [torch.zeros(n) for n in hidden]
            masks[0][keep1], masks[1][keep2] = 1.0, 1.0
            net.set_row_masks(*masks)
            apply_masks(net)
        ticket = reference(net, (keep1, keep2))
        layers = (net.l1, net.l2, net.l3)
        inputs = [t.detach().clone() for layer in layers for t in (layer.weight, layer.bias)]
        expected = [_numpy(t) for layer in (ticket.l1, ticket.l2, ticket.l3) for t in (layer.weight, layer.bias)]
        W1, b1, W2, b2, W3, b3 = (_numpy(t) for t in inputs)
        k1, k2 = np.array(keep1), np.array(keep2)
        args = {
            "W1": inputs[0],
            "b1": inputs[1],
            "W2": inputs[2],
            "b2": inputs[3],
            "W3": inputs[4],
            "b3": inputs[5],
            "keep1": list(keep1),
            "keep2": list(keep2),
        }
        call = _describe("slice_ticket", args)
        got = _call(slice_ticket, "slice_ticket", args)
        if not isinstance(got, (tuple, list)) or len(got) != 6:
            size = f" of length {len(got)}" if hasattr(got, "__len__") else ""
            raise AssertionError(
                f"{call}\n  expected 6 arrays (W1', b1', W2', b2', W3', b3'), got {type(got).__name__}{size}"
            )
        hints = {
            "W1'": [(lambda g: g.shape == W1.shape, "W1' keeps only the rows of the surviving units of layer 1.")],
            "b1'": [
                (
                    lambda g: g.shape == b1.shape,
                    "slice the biases like the rows: a removed unit takes its bias with it.",
                ),
                (lambda g: not g.any(), "the surviving units keep their biases."),
            ],
            "W2'": [
                (
                    lambda g: _close(g, W2[k1][:, k2]),
                    "rows and columns are swapped: row i of W2 holds the weights into unit i of layer 2, column j "
                    "the weights out of unit j of layer 1.",
                ),
                (
                    lambda g: g.shape == (len(k1), W2.shape[1]),
                    "that selected rows of W2 by layer 1's survivors: the units of layer 1 are W2's columns "
                    "(their outgoing weights); W2's rows are layer 2's units.",
                ),
                (
                    lambda g: g.shape == (len(k2), W2.shape[1]),
                    "the columns of W2 that come from removed layer-1 units must go too: a unit is removed from "
                    "the rows of its own layer and from the columns of the next.",
                ),
                (lambda g: g.shape == (W2.shape[0], len(k1)), "W2' keeps only the rows of layer 2's surviving units."),
            ],
            "b2'": [
                (
                    lambda g: g.shape == b2.shape,
                    "slice the biases like the rows: a removed unit takes its bias with it.",
                ),
                (lambda g: not g.any(), "the surviving units keep their biases."),
            ],
            "W3'": [
                (
                    lambda g: g.shape == W3.shape,
                    "the columns of W3 belong to the units of layer 2: keep only the survivors' columns "
                    "(the output layer loses no rows).",
                )
            ],
            "b3'": [
                (
                    lambda g: not g.any() and b3.any(),
                    "b3' = b3: the output layer loses no units, so its bias stays as it is.",
                )
            ],
        }
        for name, answer, want in zip(names, got, expected):
            _expect(f"{call}\n  returned {name}", answer, want, atol=1e-7, rtol=1e-6, hints=hints[name])
        small = Actor(obs_dim, action_dim, (len(keep1), len(keep2)))
        with torch.no_grad():
            for parameter, answer in zip(
                [t for layer in (small.l1, small.l2, small.l3) for t in (layer.weight, layer.bias)], got
            ):
                parameter.copy_(torch.as_tensor(_as_array(answer, call), dtype=parameter.dtype))
            states = 2 * torch.rand(64, obs_dim, generator=torch.Generator().manual_seed(seed)) - 1
            _expect(
                f"{call}\n  the actions of the actor built from your slices on 64 random states",
                _numpy(small(states)),
                _numpy(net(states)),
                atol=1e-6,
            )
    return len(cases)
