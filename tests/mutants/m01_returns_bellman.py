"""Mutants of notebook 01: discounted returns, the Bellman backup, the horizon in seconds."""

import numpy as np


def returns_never_reset(rewards, episode_ends, gamma):
    """Algorithm 4.2 as printed: the running return is reset only at the dataset's last index."""
    total = sum(gamma**t * r for t, r in enumerate(rewards))
    return np.array([total])


def returns_discount_not_reset(rewards, episode_ends, gamma):
    """Resets the running sum per episode but keeps counting the discount exponent across episodes."""
    returns, total = [], 0.0
    for t, (r, last) in enumerate(zip(rewards, episode_ends)):
        total += gamma**t * r
        if last:
            returns.append(total)
            total = 0.0
    if len(rewards) and not episode_ends[-1]:
        returns.append(total)
    return np.array(returns if returns else [0.0])


def returns_exponent_off_by_one(rewards, episode_ends, gamma):
    """Weights the first reward by gamma^1 instead of gamma^0."""
    returns, total, discount = [], 0.0, gamma
    for r, last in zip(rewards, episode_ends):
        total += discount * r
        discount *= gamma
        if last:
            returns.append(total)
            total, discount = 0.0, gamma
    if len(rewards) and not episode_ends[-1]:
        returns.append(total)
    return np.array(returns if returns else [0.0])


def returns_undiscounted(rewards, episode_ends, gamma):
    """Computes R instead of J: forgets gamma."""
    returns, total = [], 0.0
    for r, last in zip(rewards, episode_ends):
        total += r
        if last:
            returns.append(total)
            total = 0.0
    if len(rewards) and not episode_ends[-1]:
        returns.append(total)
    return np.array(returns if returns else [0.0])


def returns_drop_unfinished(rewards, episode_ends, gamma):
    """Forgets the trailing episode that the dataset cuts off."""
    returns, total, discount = [], 0.0, 1.0
    for r, last in zip(rewards, episode_ends):
        total += discount * r
        discount *= gamma
        if last:
            returns.append(total)
            total, discount = 0.0, 1.0
    return np.array(returns if returns else [0.0])


def backup_max_over_actions(Q, P, R, policy, gamma):
    """The Q-learning (optimality) backup max_a Q(s_k, a) instead of Q(s_k, pi(s_k))."""
    return R + gamma * P @ Q.max(axis=1)


def backup_current_state(Q, P, R, policy, gamma):
    """Bootstraps from the current state's value Q(s, pi(s)) instead of the next state's."""
    return R + gamma * Q[np.arange(len(policy)), policy][:, None]


def backup_policy_of_current_state(Q, P, R, policy, gamma):
    """Evaluates the next state with the current state's action: Q(s_k, pi(s))."""
    return R + gamma * np.einsum("sat,ts->sa", P, Q[:, policy])


def backup_no_discount(Q, P, R, policy, gamma):
    """Forgets gamma."""
    return R + P @ Q[np.arange(len(policy)), policy]


def horizon_in_steps(gamma, dt):
    """Returns 1 / (1 - gamma), the horizon in steps, not seconds."""
    return 1.0 / (1.0 - gamma)


def horizon_divides_by_dt(gamma, dt):
    """Converts steps to seconds the wrong way round."""
    return 1.0 / ((1.0 - gamma) * dt)


def horizon_gamma_not_one_minus(gamma, dt):
    """dt / gamma: confuses gamma with 1 - gamma."""
    return dt / gamma


MUTANTS = {
    "check_discounted_returns": [
        returns_never_reset,
        returns_discount_not_reset,
        returns_exponent_off_by_one,
        returns_undiscounted,
        returns_drop_unfinished,
    ],
    "check_bellman_backup": [
        backup_max_over_actions,
        backup_current_state,
        backup_policy_of_current_state,
        backup_no_discount,
    ],
    "check_horizon_seconds": [horizon_in_steps, horizon_divides_by_dt, horizon_gamma_not_one_minus],
}
