"""Run a policy for whole episodes and score it (the evaluation of Algorithms 4.1-4.3)."""
from __future__ import annotations

from typing import Callable

import numpy as np

from ..metrics import EpisodeRecord, Metrics, compute_metrics

__all__ = ["rollout", "evaluate"]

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


def evaluate(env, policy: Policy, episodes: int, seed: int = 12345, gamma: float | None = None) -> Metrics:
    """Metrics of ``policy`` over ``episodes`` seeded episodes; gamma defaults to the task's."""
    gamma = env.unwrapped.task.gamma if gamma is None else gamma
    return compute_metrics(rollout(env, policy, episodes, seed), gamma)
