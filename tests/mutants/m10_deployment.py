"""Mutants of practice 10: the numpy forward pass of an export, its FLOPs, its parameters and bytes."""

import numpy as np


def forward_unnormalised(p, obs):
    """Feeds the raw observation to the network (no min-max normalisation)."""
    h1 = np.maximum(obs @ p["W1"].T + p["b1"], 0.0)
    h2 = np.maximum(h1 @ p["W2"].T + p["b2"], 0.0)
    return p["action_scale"] * np.tanh(h2 @ p["W3"].T + p["b3"])


def forward_without_action_scale(p, obs):
    """Forgets sc_a."""
    s = (obs - p["centre"]) / p["half_range"]
    h1 = np.maximum(s @ p["W1"].T + p["b1"], 0.0)
    h2 = np.maximum(h1 @ p["W2"].T + p["b2"], 0.0)
    return np.tanh(h2 @ p["W3"].T + p["b3"])


def forward_tanh_everywhere(p, obs):
    """tanh as the hidden activation too."""
    s = (obs - p["centre"]) / p["half_range"]
    h1 = np.tanh(s @ p["W1"].T + p["b1"])
    h2 = np.tanh(h1 @ p["W2"].T + p["b2"])
    return p["action_scale"] * np.tanh(h2 @ p["W3"].T + p["b3"])


def flops_one_per_weight(p):
    """Counts one FLOP per weight (the multiplies only)."""
    return sum(p[k].size for k in ("W1", "W2", "W3"))


def flops_biases_counted_again(p):
    """2 per weight and 2 per bias."""
    return sum(2 * p[k].size for k in ("W1", "b1", "W2", "b2", "W3", "b3"))


def flops_hidden_layers_only(p):
    """Forgets the output layer."""
    return 2 * (p["W1"].size + p["W2"].size)


def memory_weights_only(p):
    """Counts the weight matrices, not the biases."""
    arrays = [p[k] for k in ("W1", "W2", "W3")]
    return sum(a.size for a in arrays), sum(a.nbytes for a in arrays)


def memory_with_normalisation(p):
    """Counts centre, half_range and action_scale as parameters."""
    arrays = [np.asarray(v) for v in p.values()]
    return sum(a.size for a in arrays), sum(a.nbytes for a in arrays)


def memory_bytes_as_entries(p):
    """Returns the number of entries twice: bytes = parameters."""
    count = sum(p[k].size for k in ("W1", "b1", "W2", "b2", "W3", "b3"))
    return count, count


def memory_as_float64(p):
    """8 bytes per parameter, as if the export were float64."""
    count = sum(p[k].size for k in ("W1", "b1", "W2", "b2", "W3", "b3"))
    return count, 8 * count


MUTANTS = {
    "check_numpy_forward": [forward_unnormalised, forward_without_action_scale, forward_tanh_everywhere],
    "check_forward_flops": [flops_one_per_weight, flops_biases_counted_again, flops_hidden_layers_only],
    "check_actor_memory": [memory_weights_only, memory_with_normalisation, memory_bytes_as_entries, memory_as_float64],
}
