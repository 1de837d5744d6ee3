"""Graders of practice 10 (deploying tiny tickets, Section 4.2): the numpy forward pass of an exported actor
(Eq. 4.10), its FLOPs per forward pass (Eq. 4.3's count), and its parameters and bytes of float32 weights
(the actor's part of M_parameters, Eq. 4.4).

The exported arrays are those ``deploy.export_actor`` writes (``W1, b1, W2, b2, W3, b3, centre,
half_range, action_scale``) at full and ticket sizes: random numpy arrays for the forward pass
(compared with ``deploy.forward``), and the package's ``Actor`` of that size for the counts (compared
with ``pruning.flops`` and ``pruning.parameter_count``; those checkers import ``torch`` inside).
"""

from __future__ import annotations

import functools

import numpy as np

from .framework import _as_array, _call, _close, _expect, _fmt, checker

__all__ = ["check_numpy_forward", "check_forward_flops", "check_actor_memory"]

# (obs_dim, action_dim, hidden): a full actor of Table 5.2's size, tickets of Tables 5.3-5.4's sizes, uneven layers
_SIZES = ((4, 1, (100, 100)), (12, 3, (5, 5)), (20, 5, (3, 3)), (4, 1, (1, 1)), (6, 2, (7, 4)))


@functools.lru_cache(maxsize=1)
def _arrays() -> tuple:
    """(arrays, obs_low, obs_high) per size, numpy only: float32 arrays as an export holds them, order-1 weights."""
    rng = np.random.default_rng(0)
    out = []
    for obs_dim, action_dim, (n1, n2) in _SIZES:
        p = {}
        for i, (fan_in, fan_out) in enumerate(((obs_dim, n1), (n1, n2), (n2, action_dim)), start=1):
            p[f"W{i}"] = rng.normal(0.0, 1.5 / np.sqrt(fan_in), (fan_out, fan_in)).astype(np.float32)
            p[f"b{i}"] = rng.normal(0.0, 0.3, fan_out).astype(np.float32)
        low = rng.uniform(-3, 0, obs_dim)
        high = low + rng.uniform(0.5, 4, obs_dim)
        p["centre"] = ((high + low) / 2).astype(np.float32)
        p["half_range"] = ((high - low) / 2).astype(np.float32)
        p["action_scale"] = np.float32(1.0 if action_dim != 2 else 0.5)
        out.append((p, low, high))
    return tuple(out)


@functools.lru_cache(maxsize=1)
def _exports() -> tuple:
    """(actor, arrays) per size: the float32 arrays of an export, with random normalisation bounds."""
    import torch

    from ...agents.networks import Actor

    torch.manual_seed(0)
    rng = np.random.default_rng(0)
    out = []
    for obs_dim, action_dim, hidden in _SIZES:
        actor = Actor(obs_dim, action_dim, hidden, action_scale=1.0 if action_dim != 2 else 0.5)
        with torch.no_grad():
            for parameter in actor.parameters():
                parameter.add_(0.3 * torch.randn(parameter.shape))  # order-1 outputs, not U(+-3e-3)
        p = {}
        for i, layer in enumerate((actor.l1, actor.l2, actor.l3), start=1):
            p[f"W{i}"] = layer.weight.detach().numpy().astype(np.float32).copy()
            p[f"b{i}"] = layer.bias.detach().numpy().astype(np.float32).copy()
        low = rng.uniform(-3, 0, obs_dim)
        high = low + rng.uniform(0.5, 4, obs_dim)
        p["centre"] = ((high + low) / 2).astype(np.float32)
        p["half_range"] = ((high - low) / 2).astype(np.float32)
        p["action_scale"] = np.float32(actor.action_scale)
        out.append((actor, p, low, high))
    return tuple(out)


def _copy(p: dict) -> dict:
    return {k: np.array(v, copy=True) for k, v in p.items()}


def _describe_export(p: dict) -> str:
    return "<exported actor: " + ", ".join(f"{k} {v.shape}" for k, v in p.items() if k[0] in "Wb") + ">"


@checker("Exercise: the numpy forward pass of an exported actor (Eq. 4.10)")
def check_numpy_forward(numpy_forward) -> int:
    """``numpy_forward(p, obs)`` -> alpha for one observation (obs_dim,) or a batch (n, obs_dim), compared with
    ``deploy.forward(p, obs)``: s = (obs - centre) / half_range, alpha = sc_a tanh(W3 relu(W2 relu(W1 s + b1) + b2)
    + b3)."""
    from ...deploy import forward

    rng = np.random.default_rng(1)
    count = 0
    for p, low, high in _arrays():
        for obs in (
            low + (high - low) * rng.uniform(-0.25, 1.25, low.size),
            low + (high - low) * rng.uniform(-0.25, 1.25, (6, low.size)),
        ):
            args = {"p": _copy(p), "obs": obs}
            call = (
                f"numpy_forward(p={_describe_export(p)}, obs={_fmt(obs)})\n  (the full inputs are in "
                f"trikaya_lite.course.checks.last_failure['args'])"
            )
            expected = forward(p, obs)
            s = (obs - p["centre"]) / p["half_range"]

            def layers(s, act=lambda x: np.maximum(x, 0.0)):
                return np.tanh(act(act(s @ p["W1"].T + p["b1"]) @ p["W2"].T + p["b2"]) @ p["W3"].T + p["b3"])

            hints = [
                (
                    lambda got: _close(got, p["action_scale"] * layers(obs), atol=1e-5),
                    "normalise the observation first: s = (obs - centre) / half_range (Algorithm 4.1, line 4).",
                ),
                (
                    lambda got: _close(got, layers(s), atol=1e-5) and p["action_scale"] != 1,
                    "multiply by action_scale (sc_a of Eq. 4.10c).",
                ),
                (
                    lambda got: _close(got, p["action_scale"] * layers(s, np.tanh), atol=1e-5),
                    "the hidden layers use ReLU, max(x, 0); only the output layer is squashed by tanh.",
                ),
            ]
            _expect(call, _call(numpy_forward, "numpy_forward", args), expected, atol=1e-5, rtol=1e-4, hints=hints)
            count += 1
    return count


@checker("Exercise: FLOPs of one forward pass of an exported actor (Eq. 4.3)")
def check_forward_flops(forward_flops) -> int:
    """``forward_flops(p)`` -> FLOPs of one forward pass, 2 per weight (a multiply and an add), compared with
    ``pruning.flops`` of the actor the arrays came from."""
    from ...pruning import flops

    cases = _exports()
    for actor, p, _, _ in cases:
        args = {"p": _copy(p)}
        expected = float(flops(actor))
        weights = sum(p[k].size for k in ("W1", "W2", "W3"))
        biases = sum(p[k].size for k in ("b1", "b2", "b3"))
        hints = [
            (lambda got: np.isclose(got, weights), "count a multiply and an add per weight: 2 FLOPs."),
            (
                lambda got: np.isclose(got, 2 * (weights + biases)),
                "the biases are added in the same add as the last product (2 in out per layer, as pruning.flops); "
                "do not count them again.",
            ),
            (
                lambda got: np.isclose(got, 2 * p["W1"].size + 2 * p["W2"].size),
                "count all three layers, the output layer W3 too.",
            ),
        ]
        _expect(
            f"forward_flops(p={_describe_export(p)})",
            _call(forward_flops, "forward_flops", args),
            np.array([expected]),
            vector=True,
            atol=0.5,
            rtol=0,
            hints=hints,
        )
    return len(cases)


@checker("Exercise: parameters and bytes of an exported actor's weights (Eq. 4.4)")
def check_actor_memory(actor_memory) -> int:
    """``actor_memory(p)`` -> (parameters, bytes): the weights and biases of the three layers and the bytes they
    take as float32, compared with ``pruning.parameter_count`` of the actor (and 4 bytes per float32)."""
    from ...pruning import parameter_count

    cases = _exports()
    for actor, p, _, _ in cases:
        args = {"p": _copy(p)}
        count = parameter_count(actor)
        expected = np.array([count, count * np.dtype(np.float32).itemsize], dtype=float)
        weights = sum(p[k].size for k in ("W1", "W2", "W3"))
        everything = sum(np.asarray(v).size for v in p.values())
        call = f"actor_memory(p={_describe_export(p)})\n  (compared as [parameters, bytes])"
        got = _call(actor_memory, "actor_memory", args)
        if not isinstance(got, (tuple, list)) or len(got) != 2:
            raise AssertionError(f"{call}\n  expected a tuple (parameters, bytes), got {type(got).__name__} {got!r}")
        hints = [
            (
                lambda g: np.isclose(g[0], weights),
                "count the biases too: |theta_A| = (d_s + 1) n_1 + (n_1 + 1) n_2 + (n_2 + 1) d_a.",
            ),
            (
                lambda g: np.isclose(g[0], everything),
                "centre, half_range and action_scale are the normalisation, not the network's parameters.",
            ),
            (
                lambda g: np.isclose(g[0], count) and np.isclose(g[1], count),
                "bytes, not parameters: a float32 takes 4 bytes (numpy: array.nbytes).",
            ),
            (
                lambda g: np.isclose(g[0], count) and np.isclose(g[1], 8 * count),
                "the export stores float32 (4 bytes each), not float64.",
            ),
        ]
        _expect(call, _as_array(list(got), call), expected, atol=0.5, rtol=0, hints=hints)
    return len(cases)
