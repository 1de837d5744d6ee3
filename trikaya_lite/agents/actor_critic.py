"""What DDPG and SAC share, as MushroomRL's ``DeepAC`` base holds ``_update_target`` for its actor-critics.

:class:`ActorCriticAgent` holds only the plumbing both algorithms use unchanged: building an agent for
an environment, the observation preprocessing of Algorithm 4.1 (line 4), storing transitions in the
replay buffer D, the warm-up test, one optimiser step on a loss, the Polyak step of Eq. 3.10 on the
agent's (target, source) pairs, and the random-stream state for exact resume. :class:`ActorCriticConfig` holds the hyper-parameters
both share (Table 5.2's networks, optimisation, replay and budget) and their validation. Each algorithm, its losses and its update order, still
reads top to bottom in its own file (:mod:`.ddpg`, :mod:`.sac`).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

import numpy as np
import torch

from .networks import check_hidden

__all__ = ["ActorCriticAgent", "ActorCriticConfig", "UPDATE_BACKENDS", "check_bounds", "check_positive", "check_shapes"]

UPDATE_BACKENDS = ("torch", "numpy", "compiled", "auto")  # the values of ``update_backend`` (trikaya_lite.fast)


@dataclass
class ActorCriticConfig:
    """The hyper-parameters DDPG and SAC share; defaults are Table 5.2 (Full Dense column).

    ``critic_hidden=None`` gives the critic the actor's sizes. ``warmup_actions`` says how the
    first ``warmup`` transitions (before epoch 0, no updates) are collected: 'uniform' random
    actions or the untrained 'policy'. ``steps_per_fit`` env steps are followed by
    ``steps_per_fit`` gradient steps, so there is always one update per environment step.
    ``actor_delay`` (not in Table 5.2; 0 there) lets the critic make that many updates before the
    actor's first step. ``reward_scale`` (not in Table 5.2; 1 there) multiplies every reward as it is stored in D
    (Algorithm 4.3, line 19), so the critic learns Q in those units: on the hockey tasks a goal's +150 makes Q reach
    ~100-250, far from a fresh critic's outputs; J, R and every metric still use the env's own reward.
    ``policy_average_epochs`` W (not in the thesis; 1 there) makes the policy that Algorithm 4.1 evaluates, saves as
    the best agent and keeps (``keep_last_actors``) the weight mean of the actors at the ends of the last W epochs
    (a running stochastic weight average, Izmailov et al. 2018) instead of the epoch's own actor; learning is
    untouched (:meth:`~trikaya_lite.experiment.train.Trainer.evaluated_policy`, docs/learning_hockey.md section 15).
    ``update_backend`` names the update's implementation, which the training
    harness attaches (:func:`trikaya_lite.fast.accelerate`); each algorithm says which it has. :class:`~trikaya_lite.agents.DDPGConfig` and
    :class:`~trikaya_lite.agents.sac.SACConfig` add their own fields after these.
    """

    # networks (Table 5.1 / 5.2)
    hidden: tuple[int, int] = (100, 100)
    critic_hidden: tuple[int, int] | None = None
    critic_action_layer: int = 2
    # optimisation
    actor_lr: float = 1e-3
    critic_lr: float = 1e-3
    batch_size: int = 64
    gamma: float = 0.99
    tau: float = 1e-3
    actor_delay: int = 0
    reward_scale: float = 1.0
    # replay
    replay_capacity: int = 200_000
    warmup: int = 5000
    warmup_actions: str = "uniform"
    # budget (Algorithm 4.1)
    epochs: int = 50
    steps_per_epoch: int = 5000
    steps_per_fit: int = 1
    episodes_per_test: int = 25
    # evaluation (not in the thesis; 1 there): the evaluated policy is the weight mean of the last W epochs' actors
    policy_average_epochs: int = 1
    # implementation (not in the thesis)
    update_backend: str = "torch"

    def __post_init__(self):
        self.hidden = check_hidden(self.hidden, "hidden")
        if self.critic_hidden is not None:
            self.critic_hidden = check_hidden(self.critic_hidden, "critic_hidden")
        for name in ("actor_lr", "critic_lr"):
            check_positive(name, getattr(self, name))
        for name in (
            "batch_size",
            "replay_capacity",
            "epochs",
            "steps_per_epoch",
            "steps_per_fit",
            "episodes_per_test",
            "policy_average_epochs",
        ):
            _check_int(name, getattr(self, name), minimum=0 if name == "epochs" else 1)
        _check_int("warmup", self.warmup, minimum=0)
        _check_int("actor_delay", self.actor_delay, minimum=0)
        check_positive("reward_scale", self.reward_scale)
        if not (isinstance(self.gamma, (int, float)) and 0.0 <= self.gamma <= 1.0):
            raise ValueError(f"gamma must lie in [0, 1], got {self.gamma!r}")
        if not (isinstance(self.tau, (int, float)) and 0.0 < self.tau <= 1.0):
            raise ValueError(f"tau must lie in (0, 1], got {self.tau!r}")
        if self.critic_action_layer not in (1, 2):
            raise ValueError(f"critic_action_layer must be 1 or 2, got {self.critic_action_layer!r}")
        if self.warmup_actions not in ("uniform", "policy"):
            raise ValueError(f"warmup_actions must be 'uniform' or 'policy', got {self.warmup_actions!r}")
        if self.update_backend not in UPDATE_BACKENDS:
            raise ValueError(f"update_backend must be one of {UPDATE_BACKENDS}, got {self.update_backend!r}")
        if self.warmup > self.replay_capacity:
            raise ValueError(f"warmup ({self.warmup}) exceeds replay_capacity ({self.replay_capacity})")

    @property
    def critic_sizes(self) -> tuple[int, int]:
        return self.hidden if self.critic_hidden is None else self.critic_hidden

    def to_dict(self) -> dict:
        d = asdict(self)
        d["hidden"] = list(self.hidden)
        d["critic_hidden"] = None if self.critic_hidden is None else list(self.critic_hidden)
        return d

    @classmethod
    def from_dict(cls, data: dict):
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ValueError(f"unknown {cls.__name__} fields {unknown}; known: {sorted(known)}")
        data = dict(data)
        data.setdefault("update_backend", "torch")  # a config saved without the field ran the torch update
        for key in ("hidden", "critic_hidden"):
            if data.get(key) is not None:
                data[key] = tuple(data[key])
        return cls(**data)


def check_positive(name: str, value) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
        raise ValueError(f"{name} must be a positive finite number, got {value!r}")


def _check_int(name: str, value, minimum: int) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")


def check_shapes(name: str, loaded: dict, expected: dict) -> None:
    """A ValueError naming every tensor whose checkpoint shape differs from the agent's (a mismatched checkpoint)."""
    missing, extra = sorted(set(expected) - set(loaded)), sorted(set(loaded) - set(expected))
    if missing or extra:
        raise ValueError(f"architecture mismatch in {name}: missing {missing}, unexpected {extra}")
    wrong = [
        f"{name}.{key} has shape {tuple(loaded[key].shape)} in the checkpoint but {tuple(t.shape)} in the agent"
        for key, t in expected.items()
        if tuple(loaded[key].shape) != tuple(t.shape)
    ]
    if wrong:
        raise ValueError("architecture mismatch: " + "; ".join(sorted(wrong, key=lambda w: "mask" in w)))


def check_bounds(low, high, obs_dim: int) -> tuple[np.ndarray, np.ndarray]:
    """The observation bounds as float64 arrays of shape (obs_dim,), finite with high > low, else a ValueError."""
    low, high = np.asarray(low, dtype=np.float64), np.asarray(high, dtype=np.float64)
    if low.shape != (obs_dim,) or high.shape != (obs_dim,):
        raise ValueError(f"observation bounds must have shape ({obs_dim},), got {low.shape} and {high.shape}")
    if not (np.isfinite(low).all() and np.isfinite(high).all() and (high > low).all()):
        raise ValueError(f"observation bounds must be finite with high > low, got low={low}, high={high}")
    return low, high


class ActorCriticAgent:
    """Base of :class:`~trikaya_lite.agents.DDPG` and :class:`~trikaya_lite.agents.sac.SAC`.

    A subclass sets ``obs_dim``, ``config``, ``replay``, ``noise``, ``_centre``, ``_half_range``,
    ``_polyak_pairs`` (lists of target and source parameters), ``_actor_params`` and ``actor_optim`` and takes the constructor arguments
    ``(obs_dim, action_dim, obs_low, obs_high, config, seed, action_scale)``.
    """

    @classmethod
    def for_env(cls, env, config=None, seed: int = 0):
        """An agent sized for a :class:`~trikaya_lite.tasks.ManifoldEnv` (its finite observation bounds)."""
        env = env.unwrapped
        return cls(
            env.observation_space.shape[0],
            env.action_space.shape[0],
            env.observation_low,
            env.observation_high,
            config,
            seed,
            action_scale=float(env.action_space.high.max()),
        )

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
        self.replay.add(obs, action, reward * self.config.reward_scale, next_obs, terminated)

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

    @staticmethod
    def optimize(optimizer: torch.optim.Optimizer, loss: torch.Tensor) -> torch.Tensor:
        """One step of ``optimizer`` on ``loss`` over all its parameters; returns the loss before the step."""
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        optimizer.step()
        return loss.detach()

    def optimize_actor_parameters(self, loss: torch.Tensor) -> None:
        """One actor optimiser step on ``loss`` (MushroomRL's ``_optimize_actor_parameters``).

        The gradient is taken with respect to the actor's parameters only (``torch.autograd.grad``),
        so the critic, through which L_actor is computed, keeps its own gradients untouched.
        """
        for p, g in zip(self._actor_params, torch.autograd.grad(loss, self._actor_params)):
            p.grad = g
        self.actor_optim.step()

    def rng_state(self) -> dict:
        """Replay-sampling and noise (DDPG: exploration noise; SAC: eps generator) state, JSON-able."""
        return {"replay": self.replay.rng_state(), "noise": self.noise.get_state()}

    def set_rng_state(self, state: dict) -> None:
        self.replay.set_rng_state(state["replay"])
        self.noise.set_state(state["noise"])
