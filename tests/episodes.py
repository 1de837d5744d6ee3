"""One episode helper for the task tests: a chosen start state, then one whole episode step by step.

``experiment.evaluate.rollout`` keeps what Algorithm 4.2 scores (rewards, constraint values, the
outcome); these tests also look at the observations and actions, so :func:`run` returns them too.
"""

import numpy as np

import trikaya_lite as tl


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


def free_flight(task_name, backend, puck, vel, steps_after_contact=1, max_steps=200):
    """Move the puck of a hockey task with the arm at rest (engine steps, no controller).

    Returns (contact bits seen, the engine's state ``steps_after_contact`` steps after the contact ended).
    """
    env = tl.make(task_name, backend=backend)
    task = env.unwrapped.task
    env.physics.reset(task.make_state(task.Q0, (*puck, 0.0), (*vel, 0.0)))
    rest = np.zeros(len(task.Q0))
    seen = 0
    for _ in range(max_steps):
        state = env.physics.step(rest)
        seen |= state.extra["contacts"]
        if seen and not state.extra["contacts"]:
            steps_after_contact -= 1
            if steps_after_contact == 0:
                return seen, state
    raise AssertionError("the puck never left the contact")
