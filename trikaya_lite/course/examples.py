"""Small worked examples shared by the course's notebooks, checkers and widgets.

* :class:`RingMDP` — the Circular Track shrunk to a finite MDP (Definition 3.1): N states on the
  unit circle, three actions (clockwise, stay, counter-clockwise) and the task's reward
  r = exp(-||p - (1, 0)||). Small enough to solve the Bellman equation for deterministic
  policies (Eq. 3.9) exactly, by a linear solve, and to watch backups converge to it.
* :func:`planar_arm_points` — forward kinematics of the planar 3-link arm of the air-hockey tasks
  (link lengths 0.5, 0.4, 0.4), used to draw it and to check Jacobians by finite differences.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    "RingMDP",
    "ring_mdp",
    "bellman_backup",
    "evaluate_policy",
    "ring_policies",
    "ARM_LENGTHS",
    "planar_arm_points",
    "planar_arm_end_effector",
    "finite_difference_jacobian",
]

ARM_LENGTHS = (0.5, 0.4, 0.4)
ACTIONS = (-1, 0, +1)  # clockwise, stay, counter-clockwise


@dataclass(frozen=True)
class RingMDP:
    """A finite MDP (S, A, P, R, gamma) of Definition 3.1, as arrays.

    P[s, a, s'] is the transition probability, R[s, a] the expected reward of taking a in s
    (the reward of the state it leads to, as the environment scores it after the step).
    """

    P: np.ndarray  # (S, A, S)
    R: np.ndarray  # (S, A)
    gamma: float
    positions: np.ndarray  # (S, 2) points on the unit circle, state 0 at the goal (1, 0)

    @property
    def n_states(self) -> int:
        return self.P.shape[0]

    @property
    def n_actions(self) -> int:
        return self.P.shape[1]


def ring_mdp(n_states: int = 12, slip: float = 0.0, gamma: float = 0.9) -> RingMDP:
    """The ring: state s sits at angle 2 pi s / N; action a moves it by ACTIONS[a] states.

    With probability ``slip`` the move fails and the point stays, which makes the expectation
    over s_k in Eq. 3.9 matter. The reward is the Circular Track's, exp(-||p(s_k) - (1, 0)||).
    """
    if n_states < 3:
        raise ValueError(f"n_states must be at least 3, got {n_states}")
    if not 0.0 <= slip <= 1.0:
        raise ValueError(f"slip must lie in [0, 1], got {slip}")
    angles = 2 * np.pi * np.arange(n_states) / n_states
    positions = np.stack((np.cos(angles), np.sin(angles)), axis=1)
    state_reward = np.exp(-np.linalg.norm(positions - np.array([1.0, 0.0]), axis=1))
    P = np.zeros((n_states, len(ACTIONS), n_states))
    for s in range(n_states):
        for a, move in enumerate(ACTIONS):
            P[s, a, (s + move) % n_states] += 1.0 - slip
            P[s, a, s] += slip
    R = P @ state_reward
    return RingMDP(P=P, R=R, gamma=gamma, positions=positions)


def ring_policies(mdp: RingMDP) -> dict[str, np.ndarray]:
    """Deterministic policies pi(s) as action indices: 'stay', 'clockwise' and 'to goal'."""
    n = mdp.n_states
    s = np.arange(n)
    to_goal = np.where(s == 0, 1, np.where(s <= n // 2, 0, 2))  # the shorter way round
    return {"stay": np.full(n, 1), "clockwise": np.full(n, 0), "to goal": to_goal}


def bellman_backup(Q: np.ndarray, P: np.ndarray, R: np.ndarray, policy: np.ndarray, gamma: float) -> np.ndarray:
    """One application of the right-hand side of Eq. 3.9 to every (s, a):

    Q_new(s, a) = R(s, a) + gamma * sum_{s_k} P(s_k | s, a) Q(s_k, pi(s_k)).
    """
    next_value = Q[np.arange(Q.shape[0]), policy]  # Q(s_k, pi(s_k)) for every s_k
    return R + gamma * P @ next_value


def evaluate_policy(P: np.ndarray, R: np.ndarray, policy: np.ndarray, gamma: float) -> np.ndarray:
    """Q^pi exactly: the fixed point of Eq. 3.9, from the linear system V = r_pi + gamma P_pi V (Eq. 3.5)."""
    S = P.shape[0]
    rows = np.arange(S)
    V = np.linalg.solve(np.eye(S) - gamma * P[rows, policy], R[rows, policy])
    return R + gamma * P @ V


# ---------------------------------------------------------------------------------- planar arm
def planar_arm_points(q, lengths=ARM_LENGTHS) -> np.ndarray:
    """Base, elbow, wrist and end-effector positions (4, 2) of a planar 3-link arm at angles q."""
    q = np.asarray(q, dtype=float)
    absolute = np.cumsum(q)
    steps = np.asarray(lengths, float)[:, None] * np.stack((np.cos(absolute), np.sin(absolute)), axis=1)
    return np.vstack((np.zeros(2), np.cumsum(steps, axis=0)))


def planar_arm_end_effector(q, lengths=ARM_LENGTHS) -> np.ndarray:
    """End-effector position (2,) of the planar arm."""
    return planar_arm_points(q, lengths)[-1]


def finite_difference_jacobian(function, q, h: float = 1e-6) -> np.ndarray:
    """d function / d q by central differences (error O(h^2)), shape (m, n)."""
    q = np.asarray(q, dtype=float)
    columns = []
    for i in range(q.size):
        step = np.zeros_like(q)
        step[i] = h
        columns.append((np.asarray(function(q + step)) - np.asarray(function(q - step))) / (2 * h))
    return np.stack(columns, axis=-1).reshape(-1, q.size)
