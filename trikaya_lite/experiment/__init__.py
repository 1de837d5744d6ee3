"""Experiments: evaluation, the training loop (Algorithms 4.1/4.3), checkpoints, logs and presets."""

from .checkpoints import load_agent, load_checkpoint, save_agent, save_checkpoint
from .evaluate import evaluate, rollout
from .logs import COLUMNS, VOLATILE_COLUMNS, read_log
from .presets import PRESETS, preset_config
from .train import RunSpec, TrainResult, Trainer, latest_state, load_run_agent, train

__all__ = [
    "evaluate",
    "rollout",
    "train",
    "RunSpec",
    "TrainResult",
    "Trainer",
    "latest_state",
    "load_run_agent",
    "save_checkpoint",
    "load_checkpoint",
    "save_agent",
    "load_agent",
    "PRESETS",
    "preset_config",
    "COLUMNS",
    "VOLATILE_COLUMNS",
    "read_log",
]
