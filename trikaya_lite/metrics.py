"""Evaluation metrics J, R, C_avg, C_max and C_q_dot_max (Algorithm 4.2, Section 5.1.3).

Algorithm 4.2 as printed resets the running return only at the dataset's last index; that is a
slip (it would sum all episodes into one). Here every episode's return restarts at its own end.
Constraint violations follow the ATACOM reference: per step c_i = max(|f(q)|, g(q)) over the
original constraints (no slack, no viability terms) and c_dq_i = max(|q_dot| - v_max).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "EpisodeRecord",
    "Metrics",
    "episode_returns",
    "compute_metrics",
    "outcome_means",
    "step_violations",
    "step_violations_rows",
]


# ---------------------------------------------------------------------- the per-step violations
def step_violations(f, g, dq, v_max) -> tuple[float, float]:
    """``(c, c_dq)`` of one step: c = max(|f(q)|, g(q)) and c_dq = max(|q_dot| - v_max) (Section 5.1.3).

    The definitions of this module's docstring; -inf for an empty max (no constraints of a kind); a NaN
    anywhere makes the result NaN, as numpy's max does (Python's max would drop it and report a diverged state
    as feasible). :func:`step_violations_rows` is the same for K states. Every env step reports these, so the
    envs of ``trikaya_lite.make`` take the compiled twin (:mod:`trikaya_lite.fast.violations`, ~1 µs instead
    of ~15 µs), equal bit for bit: max, abs and one subtraction are exact.
    """
    c = np.maximum(np.max(np.abs(f), initial=-np.inf), np.max(g, initial=-np.inf))
    c_dq = np.max(np.abs(dq) - v_max, initial=-np.inf)
    return float(c), float(c_dq)


def step_violations_rows(f, g, dq, v_max) -> tuple[np.ndarray, np.ndarray]:
    """:func:`step_violations` of K states, row by row: f [K, F], g [K, G], dq [K, n] -> c [K], c_dq [K]."""
    c = np.maximum(np.max(np.abs(f), axis=-1, initial=-np.inf), np.max(g, axis=-1, initial=-np.inf))
    return c, np.max(np.abs(dq) - v_max, axis=-1, initial=-np.inf)


@dataclass
class EpisodeRecord:
    """What one evaluation episode produced, step by step, plus its outcome measures."""

    rewards: np.ndarray
    c: np.ndarray  # per-step constraint violation max(|f|, g)
    c_dq: np.ndarray  # per-step speed violation max(|q_dot| - v_max)
    outcome: dict = field(default_factory=dict)


@dataclass
class Metrics:
    """Means over episodes (J, R) and over all steps (C_avg) or maxima (C_max, C_dq_max)."""

    J: float
    R: float
    C_avg: float
    C_max: float
    C_dq_max: float
    per_episode: dict[str, np.ndarray]
    outcomes: dict[str, float] = field(default_factory=dict)  # :func:`outcome_means`, e.g. the hit rate

    def summary(self) -> dict[str, float]:
        return {"J": self.J, "R": self.R, "C_avg": self.C_avg, "C_max": self.C_max, "C_dq_max": self.C_dq_max}


def episode_returns(rewards, episode_ends, gamma: float) -> np.ndarray:
    """Discounted return of every episode in a flat dataset (Algorithm 4.2, COMPUTEMETRICS).

    ``episode_ends[i]`` is True when step i is the last of its episode (terminated or
    truncated). With ``gamma = 1`` this is the undiscounted return R. A trailing unfinished
    episode counts as one. An empty dataset gives [0], as the algorithm's lines 9-10.
    """
    rewards = np.asarray(rewards, dtype=np.float64)
    ends = np.asarray(episode_ends, dtype=bool)
    if rewards.shape != ends.shape or rewards.ndim != 1:
        raise ValueError(f"rewards {rewards.shape} and episode_ends {ends.shape} must be 1-D of equal length")
    if not 0.0 <= gamma <= 1.0:
        raise ValueError(f"gamma must lie in [0, 1], got {gamma}")
    returns, total, discount = [], 0.0, 1.0
    for r, last in zip(rewards, ends):
        total += discount * r
        discount *= gamma
        if last:
            returns.append(total)
            total, discount = 0.0, 1.0
    if rewards.size and not ends[-1]:
        returns.append(total)
    return np.array(returns if returns else [0.0])


def compute_metrics(episodes: list[EpisodeRecord], gamma: float) -> Metrics:
    """J (discounted, per step gamma), R, C_avg, C_max, C_q_dot_max over evaluation episodes."""
    if not episodes:
        raise ValueError("compute_metrics needs at least one episode")
    J = np.array([episode_returns(e.rewards, _last_only(e.rewards), gamma)[0] for e in episodes])
    R = np.array([float(np.sum(e.rewards)) for e in episodes])
    c_all = np.concatenate([e.c for e in episodes])
    per_episode = {
        "J": J,
        "R": R,
        "C_avg": np.array([np.mean(e.c) for e in episodes]),
        "C_max": np.array([np.max(e.c) for e in episodes]),
        "C_dq_max": np.array([np.max(e.c_dq) for e in episodes]),
        "length": np.array([len(e.rewards) for e in episodes]),
    }
    return Metrics(
        J=float(J.mean()),
        R=float(R.mean()),
        C_avg=float(c_all.mean()),
        C_max=float(c_all.max()),
        C_dq_max=float(np.max(per_episode["C_dq_max"])),
        per_episode=per_episode,
        outcomes=outcome_means(episodes),
    )


def outcome_means(episodes: list[EpisodeRecord]) -> dict[str, float]:
    """The mean over episodes of every numeric outcome measure all episodes report (Section 5.1.3's behaviour).

    A 0/1 measure such as ``hit``, ``goal`` or ``goal_conceded`` becomes its rate; ``distance`` (the Circular
    Track's final distance to the goal) its mean. A measure undefined in some episodes (NaN, e.g. the time to
    the hit of an episode without one) is averaged over the others, and left out when no episode defines it,
    as are keys some episode lacks.
    """
    keys = set.intersection(*(set(e.outcome) for e in episodes)) if episodes else set()
    means = {}
    for key in sorted(keys):
        values = [e.outcome[key] for e in episodes]
        if all(isinstance(v, (bool, int, float, np.number)) for v in values):
            values = np.asarray(values, dtype=np.float64)
            if np.isfinite(values).any():
                means[key] = float(np.mean(values[np.isfinite(values)]))
    return means


def _last_only(rewards: np.ndarray) -> np.ndarray:
    ends = np.zeros(len(rewards), dtype=bool)
    ends[-1:] = True
    return ends
