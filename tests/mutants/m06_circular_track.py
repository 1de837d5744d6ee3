"""Mutants of notebook 06: the relative speed-up, the parameter reduction, reading a box plot."""

import numpy as np


# ---------------------------------------------------------------------- relative speed-up (Tables 5.6-5.12)
def _seconds(seeds, key=lambda r: r["train_time_s"] + r["eval_time_s"], first=1):
    return np.mean([key(r) for rows in seeds.values() for r in rows if r["epoch"] >= first])


def speed_up_inverted(logs, branch):
    """t_branch / t_full - 1: the ratio upside down (a faster branch comes out negative)."""
    return 100 * (_seconds(logs[branch]) / _seconds(logs["full"]) - 1)


def speed_up_ratio(logs, branch):
    """t_full / t_branch in percent, without the - 1 (Full itself scores 100 %)."""
    return 100 * _seconds(logs["full"]) / _seconds(logs[branch])


def speed_up_time_saved(logs, branch):
    """The share of time saved, 1 - t_branch / t_full, instead of the speed-up."""
    return 100 * (1 - _seconds(logs[branch]) / _seconds(logs["full"]))


def speed_up_training_only(logs, branch):
    """Counts only train_time_s, forgetting the evaluation that ends each epoch."""

    def seconds(seeds):
        return _seconds(seeds, key=lambda r: r["train_time_s"])

    return 100 * (seconds(logs["full"]) / seconds(logs[branch]) - 1)


def speed_up_with_epoch_zero(logs, branch):
    """Averages over every row, the untrained evaluation of epoch 0 included."""
    return 100 * (_seconds(logs["full"], first=0) / _seconds(logs[branch], first=0) - 1)


def speed_up_fraction(logs, branch):
    """The right ratio as a fraction instead of a percentage."""
    return _seconds(logs["full"]) / _seconds(logs[branch]) - 1


# ---------------------------------------------------------------------- parameter reduction
def _parameters(net, weights_only=False):
    return sum(p.numel() for name, p in net.named_parameters() if not (weights_only and name.endswith("bias")))


def _agent(agent, weights_only=False):
    return _parameters(agent.actor, weights_only) + _parameters(agent.critic, weights_only)


def reduction_actor_only(full_agent, branch_agent):
    """Counts the actor's parameters and forgets the critic."""
    return 100 * (1 - _parameters(branch_agent.actor) / _parameters(full_agent.actor))


def reduction_hidden_units(full_agent, branch_agent):
    """The layer-size reduction of Table 5.1 (hidden units) instead of parameters."""
    return 100 * (1 - sum(branch_agent.actor.hidden) / sum(full_agent.actor.hidden))


def reduction_weights_only(full_agent, branch_agent):
    """Counts the weights but not the biases."""
    return 100 * (1 - _agent(branch_agent, True) / _agent(full_agent, True))


def reduction_kept_share(full_agent, branch_agent):
    """The share kept, N_branch / N_full, instead of the share removed."""
    return 100 * _agent(branch_agent) / _agent(full_agent)


def reduction_inverted(full_agent, branch_agent):
    """N_full / N_branch - 1: how many times larger Full is."""
    return 100 * (_agent(full_agent) / _agent(branch_agent) - 1)


# ---------------------------------------------------------------------- reading a box plot
def _iqr(v):
    q1, q3 = np.percentile(v, [25, 75])
    return q3 - q1


def _answer(values, centre=np.median, spread=_iqr, pick=max, absolute=True, sign=1.0):
    best = max(values, key=lambda b: centre(values[b]))
    gap = sign * (centre(values["ticket"]) - centre(values["random_short"]))
    size = abs(gap) if absolute else sign * gap
    return best, gap, bool(size > pick(spread(values["ticket"]), spread(values["random_short"])))


def box_means(values):
    """Reads the means instead of the boxes' middle lines."""
    return _answer(values, centre=np.mean)


def box_gap_reversed(values):
    """The gap as random short minus ticket."""
    return _answer(values, sign=-1.0)


def box_smaller_iqr(values):
    """Compares the gap with the narrower of the two boxes."""
    return _answer(values, pick=min)


def box_whisker_span(values):
    """Takes the span of all values (whisker to whisker) for the IQR."""
    return _answer(values, spread=np.ptp)


def box_signed_gap(values):
    """Compares the signed gap, so a ticket far below random short never counts."""
    return _answer(values, absolute=False)


MUTANTS = {
    "check_relative_speed_up": [
        speed_up_inverted,
        speed_up_ratio,
        speed_up_time_saved,
        speed_up_training_only,
        speed_up_with_epoch_zero,
        speed_up_fraction,
    ],
    "check_parameter_reduction": [
        reduction_actor_only,
        reduction_hidden_units,
        reduction_weights_only,
        reduction_kept_share,
        reduction_inverted,
    ],
    "check_read_box_plot": [box_means, box_gap_reversed, box_smaller_iqr, box_whisker_span, box_signed_gap],
}
