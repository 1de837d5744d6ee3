"""Experiments: evaluation now; training loops, checkpoints and pipelines build on it."""
from .evaluate import evaluate, rollout

__all__ = ["evaluate", "rollout"]
