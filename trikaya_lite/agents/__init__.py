"""Off-policy RL: DDPG acting in ATACOM's tangent space (thesis Sections 3.1 and 3.2.3).

Spinning-Up split: building blocks (:mod:`.networks`, :mod:`.replay`, :mod:`.noise`) and the
algorithm in one readable file (:mod:`.ddpg`); the training loop is in :mod:`trikaya_lite.experiment`.
"""

from .ddpg import DDPG, DDPGConfig, LEARNING_RATES
from .networks import Actor, Critic, check_hidden
from .noise import GaussianNoise, OrnsteinUhlenbeckNoise, make_noise
from .replay import ReplayBuffer

__all__ = [
    "DDPG",
    "DDPGConfig",
    "LEARNING_RATES",
    "Actor",
    "Critic",
    "check_hidden",
    "GaussianNoise",
    "OrnsteinUhlenbeckNoise",
    "make_noise",
    "ReplayBuffer",
]
