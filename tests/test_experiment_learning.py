"""Learning really happens (docs/learning.md), on the Circular Track: DDPG + ATACOM at the ``classroom`` preset, [100, 100],
numpy update, scored on 25 held-out start states (``reset(seed=54321 + i)``, never used in training).

What was measured (2-core Intel Xeon, torch 2.13 CPU, one thread; docs/learning.md has the table and
the command ``python -m trikaya_lite.experiment.learning``), seeds 0 / 1 / 2:

    Circular Track   best-J agent  J 43.1 / 42.8 / 43.1   R 727 / 680 / 729
                     tracker J 42.5 (R 698), constant 41.1, random 36.0 (R 346), zero 35.7
    Planar Hit       best-J agent  J 68.4 / 67.0 / 29.3   (last agent 52.2 / 44.5 / 8.3)
                     scripted striker J 82.9, random 3.9, zero 2.4

Before the canonical slack (docs/learning.md) the same preset ended at J 37.9 on these start states, about a
constant push, with R below the random policy's. The assertions take about half of the measured
margins: Full's J within 1 of the tracker's (measured: 0.3 to 0.6 above it), R at least 85 % of the
tracker's (measured 97-104 %), J at least 3.5 above the random policy (measured 6.8-7.1). One run
(seed 0), about 2 minutes on a quiet core; Planar Hit's run is test_experiment_learning_planar_hit.py (a
module of its own, so that pytest-xdist gives the two runs to different workers).
"""

import pytest
import torch

from trikaya_lite.experiment import train
from trikaya_lite.experiment.learning import held_out_scores, reference_scores
from trikaya_lite.experiment.presets import preset_config

torch.set_num_threads(1)
pytestmark = pytest.mark.slow  # a classroom-budget training run

ATACOM_TOLERANCE = 0.025  # measured C_max in every ATACOM evaluation: <= 0.0154


@pytest.fixture(scope="module")
def circular_track_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("learning") / "circular_track"
    result = train(preset_config("classroom", update_backend="numpy"), out, task="circular_track", seed=0, quiet=True)
    return result, held_out_scores(out, "circular_track"), reference_scores("circular_track")


def test_full_reaches_the_trackers_return_on_the_circular_track(circular_track_run):
    result, scores, refs = circular_track_run
    best, tracker, random = scores["best"], refs["tracker"], refs["random"]
    report = f"best J {best['J']:.2f} R {best['R']:.0f}; tracker J {tracker['J']:.2f} R {tracker['R']:.0f}"
    assert best["J"] > tracker["J"] - 1.0, report
    assert best["R"] >= 0.85 * tracker["R"], report
    assert best["J"] > random["J"] + 3.5, report


def test_atacom_holds_the_track_throughout_training(circular_track_run):
    result, scores, _ = circular_track_run
    assert scores["best"]["C_max"] < ATACOM_TOLERANCE
    assert max(row["C_max"] for row in result.history) < ATACOM_TOLERANCE
