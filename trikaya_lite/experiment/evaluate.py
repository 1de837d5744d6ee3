"""Run a policy for whole episodes and score it (the evaluation of Algorithms 4.1-4.3)."""

from __future__ import annotations

from typing import Callable

import numpy as np

from ..metrics import EpisodeRecord, Metrics, compute_metrics

__all__ = ["rollout", "rollout_vector", "evaluate"]

Policy = Callable[[np.ndarray], np.ndarray]


def rollout(env, policy: Policy, episodes: int, seed: int = 12345) -> list[EpisodeRecord]:
    """Run ``episodes`` episodes; episode i starts from ``env.reset(seed=seed + i)``.

    Seeding each episode by its index gives every policy the same start states, so their
    returns can be compared episode by episode.
    """
    if episodes < 1:
        raise ValueError(f"episodes must be at least 1, got {episodes}")
    records = []
    for i in range(episodes):
        obs, _ = env.reset(seed=seed + i)
        rewards, c, c_dq = [], [], []
        while True:
            obs, reward, terminated, truncated, info = env.step(policy(obs))
            rewards.append(reward)
            c.append(info["c"])
            c_dq.append(info["c_dq"])
            if terminated or truncated:
                break
        outcome = {k: v for k, v in info.items() if k not in ("f", "g", "c", "c_dq")}
        records.append(EpisodeRecord(np.array(rewards), np.array(c), np.array(c_dq), outcome))
    return records


def rollout_vector(
    venv, policy: Policy, seed: int = 12345, visited: list | None = None, episodes: int | None = None
) -> list[EpisodeRecord]:
    """:func:`rollout` (the evaluation of Algorithm 4.2) with the episodes side by side: episode i is copy i of a
    ``VectorManifoldEnv``.

    ``policy`` maps observations [E, d] to actions [E, a]; copy i starts from ``reset(seed=seed + i)``,
    or, with ``episodes``, from ``reset(seed=seed + i % episodes)``: groups of copies that start
    alike, for several policies at once (lockstep evaluates K seeds' policies in K groups).
    When row i of the policy is what the single-observation policy computes for obs[i] (true for
    ``frozen_policy()`` of DDPG and SAC), the records are those of ``rollout(env, policy,
    venv.num_envs, seed)`` bit for bit (measured: 7x faster for 10 episodes, 10x for 25). With a list ``visited``,
    the observations the policy acted on are appended episode by episode, as :func:`rollout` sees them.
    """
    E, horizon = venv.num_envs, venv.task.horizon
    episodes = E if episodes is None else episodes
    obs, _ = venv.reset(seed=[seed + i % episodes for i in range(E)])
    rewards, c, c_dq = np.zeros((E, horizon)), np.zeros((E, horizon)), np.zeros((E, horizon))
    seen = [] if visited is not None else None
    running, outcomes, lengths = np.ones(E, bool), [None] * E, np.zeros(E, dtype=int)
    t = 0
    while running.any():
        action = policy(obs)
        action[~running] = 0.0  # finished copies step on, unused, with a harmless action
        if seen is not None:
            seen.append(obs)
        obs, reward, terminated, truncated, info = venv.step(action)
        rewards[:, t], c[:, t], c_dq[:, t] = reward, info["c"], info["c_dq"]
        t += 1
        for i in np.flatnonzero(running & (terminated | truncated)):
            running[i], lengths[i] = False, t
            outcomes[i] = _outcome(info, i)
    if seen is not None:
        seen = np.stack(seen, axis=1)  # [E, T, d]
        for i in range(E):
            visited.extend(seen[i, : lengths[i]])
    return [
        EpisodeRecord(rewards[i, :n].copy(), c[i, :n].copy(), c_dq[i, :n].copy(), outcomes[i])
        for i, n in enumerate(lengths)
    ]


def _outcome(info: dict, i: int) -> dict:
    """Copy i's outcome measures from a vector env's info, as :func:`rollout` reads a plain env's last info."""
    outcome = {}
    for key, values in info.items():
        masked = f"_{key}" in info
        if key in ("f", "g", "c", "c_dq") or key.startswith("_") or (masked and not info[f"_{key}"][i]):
            continue
        outcome[key] = values[i].item()
    return outcome


def evaluate(env, policy: Policy, episodes: int, seed: int = 12345, gamma: float | None = None) -> Metrics:
    """Metrics of ``policy`` over ``episodes`` seeded episodes; gamma defaults to the task's."""
    gamma = env.unwrapped.task.gamma if gamma is None else gamma
    return compute_metrics(rollout(env, policy, episodes, seed), gamma)
