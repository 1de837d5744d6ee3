"""The replay buffer D of DDPG (Section 3.1.4): a numpy ring buffer of transitions (s, alpha, r, s_k, done).

It stores raw observations as float32 and the ``terminated`` flag (not ``truncated``: a
truncated episode still bootstraps, see :meth:`DDPG.bellman_target`). Sampling is uniform with
replacement from the filled part, with the buffer's own ``numpy.random.Generator`` so that a
checkpoint can save and restore it exactly.
"""

from __future__ import annotations

import numpy as np
import torch

__all__ = ["ReplayBuffer"]

FIELDS = ("obs", "action", "reward", "next_obs", "terminated")


class ReplayBuffer:
    """Fixed-capacity FIFO of transitions; the oldest is overwritten once ``capacity`` is reached."""

    def __init__(self, capacity: int, obs_dim: int, action_dim: int, seed=None):
        if not isinstance(capacity, (int, np.integer)) or capacity < 1:
            raise ValueError(f"replay capacity must be a positive integer, got {capacity!r}")
        self.capacity = int(capacity)
        self.obs_dim, self.action_dim = int(obs_dim), int(action_dim)
        self.obs = np.zeros((self.capacity, self.obs_dim), np.float32)
        self.action = np.zeros((self.capacity, self.action_dim), np.float32)
        self.reward = np.zeros(self.capacity, np.float32)
        self.next_obs = np.zeros((self.capacity, self.obs_dim), np.float32)
        self.terminated = np.zeros(self.capacity, np.float32)
        self.position = 0  # where the next transition goes
        self.size = 0  # how many slots are filled
        self.rng = np.random.default_rng(seed)

    def __len__(self) -> int:
        return self.size

    def add(self, obs, action, reward: float, next_obs, terminated: bool) -> None:
        """Store one transition, overwriting the oldest when full."""
        i = self.position
        self.obs[i] = obs
        self.action[i] = action
        self.reward[i] = reward
        self.next_obs[i] = next_obs
        self.terminated[i] = float(terminated)
        self.position = (i + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)

    def sample_indices(self, batch_size: int) -> np.ndarray:
        if self.size == 0:
            raise ValueError("cannot sample from an empty replay buffer")
        return self.rng.integers(0, self.size, size=batch_size)

    def sample(self, batch_size: int) -> dict[str, torch.Tensor]:
        """A uniform minibatch as float32 tensors: obs, action, reward, next_obs, terminated."""
        idx = self.sample_indices(batch_size)
        return {name: torch.from_numpy(getattr(self, name)[idx]) for name in FIELDS}

    # ------------------------------------------------------------------ checkpointing
    def state_dict(self) -> dict:
        """Filled part as tensors plus position and size; the RNG state goes separately (JSON)."""
        n = self.size
        return {
            **{name: torch.from_numpy(getattr(self, name)[:n].copy()) for name in FIELDS},
            "position": self.position,
            "size": n,
            "capacity": self.capacity,
        }

    def load_state_dict(self, state: dict) -> None:
        if int(state["capacity"]) != self.capacity:
            raise ValueError(f"replay capacity mismatch: checkpoint {int(state['capacity'])}, buffer {self.capacity}")
        n = int(state["size"])
        for name in FIELDS:
            array = state[name].numpy()
            target = getattr(self, name)
            if array.shape[1:] != target.shape[1:] or array.shape[0] != n:
                raise ValueError(
                    f"replay field {name!r} has shape {tuple(array.shape)} in the checkpoint, "
                    f"expected ({n}, {', '.join(map(str, target.shape[1:]))})"
                )
            target[:n] = array
        self.size, self.position = n, int(state["position"])

    def rng_state(self) -> dict:
        return self.rng.bit_generator.state

    def set_rng_state(self, state: dict) -> None:
        self.rng.bit_generator.state = state
