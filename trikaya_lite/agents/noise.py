"""Exploration noise for the behaviour policy alpha_k = pi(s_k) + eps_k (Algorithm 4.3, line 9).

* :class:`GaussianNoise`: eps ~ N(0, sigma^2 I), sigma = 0.2 (Table 5.2).
* :class:`OrnsteinUhlenbeckNoise`: the ATACOM reference's DDPG noise,
  x <- x + theta (mu - x) dt + sigma sqrt(dt) N(0, I), with theta 0.15, dt 0.01, sigma 0.2.

Each owns a ``numpy.random.Generator``; :meth:`get_state` / :meth:`set_state` capture everything
(RNG and the OU process value) as JSON-able data for checkpoints.
"""

from __future__ import annotations

import numpy as np

__all__ = ["GaussianNoise", "OrnsteinUhlenbeckNoise", "make_noise"]


class GaussianNoise:
    """Independent N(0, sigma^2) noise at every step."""

    def __init__(self, action_dim: int, sigma: float = 0.2, seed=None):
        if not (np.isfinite(sigma) and sigma >= 0):
            raise ValueError(f"noise sigma must be a non-negative number, got {sigma!r}")
        self.action_dim, self.sigma = int(action_dim), float(sigma)
        self.rng = np.random.default_rng(seed)

    def reset(self) -> None:
        """Start of an episode: nothing to forget."""

    def __call__(self) -> np.ndarray:
        return self.sigma * self.rng.standard_normal(self.action_dim)

    def get_state(self) -> dict:
        return {"rng": self.rng.bit_generator.state}

    def set_state(self, state: dict) -> None:
        self.rng.bit_generator.state = state["rng"]


class OrnsteinUhlenbeckNoise(GaussianNoise):
    """Temporally correlated noise, reset to ``mu`` at the start of every episode."""

    def __init__(
        self, action_dim: int, sigma: float = 0.2, theta: float = 0.15, dt: float = 0.01, mu: float = 0.0, seed=None
    ):
        super().__init__(action_dim, sigma, seed)
        if not (theta >= 0 and dt > 0):
            raise ValueError(f"OU noise needs theta >= 0 and dt > 0, got theta={theta!r}, dt={dt!r}")
        self.theta, self.dt, self.mu = float(theta), float(dt), float(mu)
        self.x = np.full(self.action_dim, self.mu)

    def reset(self) -> None:
        self.x = np.full(self.action_dim, self.mu)

    def __call__(self) -> np.ndarray:
        self.x = (
            self.x
            + self.theta * (self.mu - self.x) * self.dt
            + self.sigma * np.sqrt(self.dt) * self.rng.standard_normal(self.action_dim)
        )
        return self.x.copy()

    def get_state(self) -> dict:
        return {"rng": self.rng.bit_generator.state, "x": self.x.tolist()}

    def set_state(self, state: dict) -> None:
        self.rng.bit_generator.state = state["rng"]
        self.x = np.asarray(state["x"], dtype=np.float64)


def make_noise(kind: str, action_dim: int, sigma: float, seed=None, **ou_params):
    """``kind`` 'gaussian' or 'ou'."""
    if kind == "gaussian":
        return GaussianNoise(action_dim, sigma, seed)
    if kind == "ou":
        return OrnsteinUhlenbeckNoise(action_dim, sigma, seed=seed, **ou_params)
    raise ValueError(f"noise must be 'gaussian' or 'ou', got {kind!r}")
