"""Learning really happens on Planar Hit (docs/learning.md): DDPG + ATACOM at the ``classroom`` preset,
[100, 100], numpy update, scored on 25 held-out start states (``reset(seed=54321 + i)``).

Measured (seeds 0 / 1 / 2): best-J agent J 68.4 / 67.0 / 29.3 (last agent 52.2 / 44.5 / 8.3); scripted
striker J 82.9, random 3.9, zero 2.4. The assertions take about half of the measured margins: J at least
12 above the random policy (the weakest seed measured +25.4) and at least 15 % of the striker's (weakest
seed 35 %). One run (seed 0), about 4 minutes on a quiet core.
"""

import pytest
import torch

from trikaya_lite.experiment import train
from trikaya_lite.experiment.learning import held_out_scores, reference_scores
from trikaya_lite.experiment.presets import preset_config

torch.set_num_threads(1)
pytestmark = pytest.mark.slow  # a classroom-budget training run


def test_full_learns_planar_hit_well_above_random_and_towards_the_striker(tmp_path):
    out = tmp_path / "planar_hit"
    train(preset_config("classroom", update_backend="numpy"), out, task="planar_hit", seed=0, quiet=True)
    best = held_out_scores(out, "planar_hit")["best"]
    refs = reference_scores("planar_hit")
    report = f"best J {best['J']:.1f}; striker {refs['striker']['J']:.1f}, random {refs['random']['J']:.1f}"
    assert best["J"] > refs["random"]["J"] + 12.0, report
    assert best["J"] >= 0.15 * refs["striker"]["J"], report
