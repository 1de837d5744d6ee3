"""One episode helper for the task tests: a chosen start state, then one whole episode step by step.

``experiment.evaluate.rollout`` keeps what Algorithm 4.2 scores (rewards, constraint values, the
outcome); these tests also look at the observations and actions, so :func:`run` returns them too.
"""
import numpy as np


def start_from(env, puck, puck_vel=(0.0, 0.0, 0.0), q=None):
    """Make the next resets of a hockey ``env`` start from this puck state (and the task's q0, or ``q``)."""
    task = env.unwrapped.task
    q0 = task.Q0 if q is None else q
    task.initial_state = lambda rng: task.make_state(q0, puck, puck_vel)
    return env


def run(env, policy, seed=0):
    """One episode: observations (incl. the first), actions, rewards, whether it terminated, the last info."""
    obs, info = env.reset(seed=seed)
    observations, actions, rewards = [obs], [], []
    while True:
        action = policy(obs)
        obs, reward, terminated, truncated, info = env.step(action)
        observations.append(obs)
        actions.append(np.asarray(action, float))
        rewards.append(reward)
        if terminated or truncated:
            return np.array(observations), np.array(actions), np.array(rewards), terminated, info
