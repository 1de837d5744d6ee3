"""What DDPG and SAC share, as MushroomRL's ``DeepAC`` base holds ``_update_target`` for its actor-critics.

:class:`ActorCriticAgent` holds only the plumbing both algorithms use unchanged: building an agent for
an environment, the observation preprocessing of Algorithm 4.1 (line 4), storing transitions in the
replay buffer D, the warm-up test, the Polyak step of Eq. 3.10 on the agent's (target, source) pairs,
and the random-stream state for exact resume. Each algorithm, its losses and its update order, still
reads top to bottom in its own file (:mod:`.ddpg`, :mod:`.sac`).
"""
from __future__ import annotations

import numpy as np
import torch

__all__ = ["ActorCriticAgent"]


class ActorCriticAgent:
    """Base of :class:`~trikaya_lite.agents.DDPG` and :class:`~trikaya_lite.agents.sac.SAC`.

    A subclass sets ``obs_dim``, ``config``, ``replay``, ``noise``, ``_centre``, ``_half_range`` and
    ``_polyak_pairs`` (lists of target and source parameters) and takes the constructor arguments
    ``(obs_dim, action_dim, obs_low, obs_high, config, seed, action_scale)``.
    """

    @classmethod
    def for_env(cls, env, config=None, seed: int = 0):
        """An agent sized for a :class:`~trikaya_lite.tasks.ManifoldEnv` (its finite observation bounds)."""
        env = env.unwrapped
        return cls(env.observation_space.shape[0], env.action_space.shape[0], env.observation_low,
                   env.observation_high, config, seed, action_scale=float(env.action_space.high.max()))

    def normalize(self, obs: torch.Tensor) -> torch.Tensor:
        """Min-max preprocessing P_minmax of Algorithm 4.1, line 4: the bounds map to [-1, 1]."""
        return (obs - self._centre) / self._half_range

    def _check_obs(self, obs) -> np.ndarray:
        obs = np.asarray(obs, dtype=np.float32)
        if obs.shape != (self.obs_dim,) or not np.isfinite(obs).all():
            raise ValueError(f"observation must be a finite vector of shape ({self.obs_dim},), got {obs!r}")
        return obs

    def store(self, obs, action, reward: float, next_obs, terminated: bool) -> None:
        """Put one transition into D; a non-finite value raises ValueError."""
        for name, value in (("obs", obs), ("action", action), ("reward", reward), ("next_obs", next_obs)):
            if not np.isfinite(value).all():
                raise ValueError(f"transition {name} must be finite, got {value!r}")
        self.replay.add(obs, action, reward, next_obs, terminated)

    def ready(self) -> bool:
        """True once D holds the warm-up (and at least one batch): updates may start."""
        return len(self.replay) >= max(self.config.warmup, self.config.batch_size, 1)

    def polyak_update(self, tau: float | None = None) -> None:
        """theta' <- tau theta + (1 - tau) theta' for every (target, source) pair (Eq. 3.10; MushroomRL's
        ``_update_target``): DDPG's target actor and critic, SAC's two target critics."""
        tau = self.config.tau if tau is None else tau
        targets, sources = self._polyak_pairs
        with torch.no_grad():
            torch._foreach_lerp_(targets, sources, tau)

    def rng_state(self) -> dict:
        """Replay-sampling and noise (DDPG: exploration noise; SAC: eps generator) state, JSON-able."""
        return {"replay": self.replay.rng_state(), "noise": self.noise.get_state()}

    def set_rng_state(self, state: dict) -> None:
        self.replay.set_rng_state(state["replay"])
        self.noise.set_state(state["noise"])
