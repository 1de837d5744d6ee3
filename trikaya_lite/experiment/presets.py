"""Budgets as data: each preset is a set of overrides of :class:`~trikaya_lite.agents.DDPGConfig`.

* ``thesis``: Tables 5.2/5.3 as printed: 50 epochs x 5,000 steps, 25 test episodes, warm-up 5,000.
* ``classroom``: a budget that shows learning on the Circular Track in a few minutes on one core:
  15 epochs x 2,000 steps, 10 test episodes, and two changes to Table 5.2, each measured on its own
  in docs/learning.md (section 3, three seeds): a pre-tanh penalty 1e-3 on the actor keeps tanh out
  of its float32 saturation, where the actor's gradient is exactly zero and it stays a constant
  policy for good (3 of 6 runs without it, 0 of 6 with it); tau 1e-2 lets the critic's values
  propagate ten times faster (the tracker's J by epoch 4-12 instead of 9 to not within 15).
* ``test``: tiny, for the test suite and for notebooks in test mode (about a second).
"""

from __future__ import annotations

from dataclasses import fields, replace

from ..agents import DDPGConfig

__all__ = ["PRESETS", "preset_config", "default_preset"]

PRESETS: dict[str, dict] = {
    "thesis": {},
    "classroom": {
        "epochs": 15,
        "steps_per_epoch": 2000,
        "episodes_per_test": 10,
        "warmup": 5000,
        "tau": 1e-2,
        "preactivation_penalty": 1e-3,
    },
    "test": {"epochs": 2, "steps_per_epoch": 200, "episodes_per_test": 1, "warmup": 100, "replay_capacity": 10_000},
}


def preset_config(name: str, **overrides) -> DDPGConfig:
    """The DDPGConfig of preset ``name`` with ``overrides`` (None values are ignored) applied."""
    if name not in PRESETS:
        raise ValueError(f"unknown preset {name!r}; choose one of {sorted(PRESETS)}")
    config = DDPGConfig(**PRESETS[name])
    changes = {k: v for k, v in overrides.items() if v is not None}
    unknown = sorted(set(changes) - {f.name for f in fields(DDPGConfig)})
    if unknown:
        raise ValueError(f"unknown DDPGConfig fields {unknown}")
    return replace(config, **changes) if changes else config


def default_preset() -> str:
    """'test' when the test suite runs (notebooks in test mode), else 'classroom'."""
    from ..run_mode import running_as_test

    return "test" if running_as_test() else "classroom"
