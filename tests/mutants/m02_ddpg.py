"""Mutants of notebook 02: the Bellman target, the soft (Polyak) update, the actor loss."""

import torch


# ---------------------------------------------------------------------- the Bellman target (Eq. 3.45)
def _next_q(next_obs_n, actor_target, critic_target):
    with torch.no_grad():
        return critic_target(next_obs_n, actor_target(next_obs_n))


def target_without_terminal_mask(reward, next_obs_n, terminated, truncated, actor_target, critic_target, gamma):
    """Eq. 3.12 as printed: bootstraps through terminal transitions too."""
    return reward + gamma * _next_q(next_obs_n, actor_target, critic_target)


def target_truncated_as_terminal(reward, next_obs_n, terminated, truncated, actor_target, critic_target, gamma):
    """Treats a time limit like a terminal state ("done = terminated or truncated")."""
    done = torch.maximum(terminated, truncated)
    return reward + gamma * (1.0 - done) * _next_q(next_obs_n, actor_target, critic_target)


def target_masks_the_reward(reward, next_obs_n, terminated, truncated, actor_target, critic_target, gamma):
    """Masks the whole target, so the last reward of an episode is lost."""
    return (1.0 - terminated) * (reward + gamma * _next_q(next_obs_n, actor_target, critic_target))


def target_inverted_mask(reward, next_obs_n, terminated, truncated, actor_target, critic_target, gamma):
    """Multiplies the bootstrap by terminated instead of 1 - terminated."""
    return reward + gamma * terminated * _next_q(next_obs_n, actor_target, critic_target)


def target_without_gamma(reward, next_obs_n, terminated, truncated, actor_target, critic_target, gamma):
    """Forgets the discount factor."""
    return reward + (1.0 - terminated) * _next_q(next_obs_n, actor_target, critic_target)


# ---------------------------------------------------------------------- the soft update (Eq. 3.10)
def soft_update_tau_wrong_side(target, source, tau):
    """theta' <- (1 - tau) theta + tau theta': the sign error of putting tau on the target."""
    with torch.no_grad():
        for t, s in zip(target.parameters(), source.parameters()):
            t.copy_((1.0 - tau) * s + tau * t)


def soft_update_hard_copy(target, source, tau):
    """Copies the online network (the hard update of DQN), ignoring tau."""
    target.load_state_dict(source.state_dict())


def soft_update_not_in_place(target, source, tau):
    """Rebinds the loop variable, so the network never changes."""
    for t, s in zip(target.parameters(), source.parameters()):
        t = tau * s.detach() + (1.0 - tau) * t.detach()  # the mistake: a new local, not the parameter


def soft_update_weights_only(target, source, tau):
    """Averages the weight matrices but forgets the biases."""
    with torch.no_grad():
        for (name, t), s in zip(target.named_parameters(), source.parameters()):
            if name.endswith("weight"):
                t.mul_(1.0 - tau).add_(tau * s)


def soft_update_moves_the_source(target, source, tau):
    """Swaps the arguments: pulls the online network towards the target."""
    with torch.no_grad():
        for t, s in zip(target.parameters(), source.parameters()):
            s.mul_(1.0 - tau).add_(tau * t)


# ---------------------------------------------------------------------- the actor loss (Eq. 3.42)
def actor_loss_without_minus(actor, critic, obs_n):
    """mean Q instead of -mean Q: gradient descent then makes the policy worse."""
    return critic(obs_n, actor(obs_n)).mean()


def actor_loss_detached_action(actor, critic, obs_n):
    """Detaches the action, so no gradient reaches the actor (the value is right)."""
    return -critic(obs_n, actor(obs_n).detach()).mean()


def actor_loss_sum(actor, critic, obs_n):
    """Sums over the batch instead of averaging."""
    return -critic(obs_n, actor(obs_n)).sum()


def actor_loss_per_state(actor, critic, obs_n):
    """Returns -Q per state instead of one number."""
    return -critic(obs_n, actor(obs_n))


MUTANTS = {
    "check_bellman_target": [
        target_without_terminal_mask,
        target_truncated_as_terminal,
        target_masks_the_reward,
        target_inverted_mask,
        target_without_gamma,
    ],
    "check_soft_update": [
        soft_update_tau_wrong_side,
        soft_update_hard_copy,
        soft_update_not_in_place,
        soft_update_weights_only,
        soft_update_moves_the_source,
    ],
    "check_actor_loss": [actor_loss_without_minus, actor_loss_detached_action, actor_loss_sum, actor_loss_per_state],
}
