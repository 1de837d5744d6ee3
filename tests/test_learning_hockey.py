"""Full (DDPG + ATACOM) learns the three hockey tasks at the classroom budget (issue 32, part 5).

Each test trains one classroom run (15 x 2,000 steps, ``update_backend='auto'``) on a development seed
and scores the mean J of its last 5 epochs' actors on the 30 development start states reset(seed=777 + i)
(benchmarks/learning_hockey/heldout.yaml), against the zero policy on the same states. The bar is half
the margin measured on this seed (docs/learning_hockey.md, "Development runs"): score >= zero J +
0.5 x (measured score - zero J). Outcomes move between machines (the last bit of the update changes
the trajectory), so the half margin is the tolerance, not a bit-for-bit figure. About 1.5-2 min of CPU each.
"""

import numpy as np
import pytest

import trikaya_lite as tl
from trikaya_lite.experiment.evaluate import evaluate
from trikaya_lite.experiment.presets import preset_config
from trikaya_lite.experiment.train import kept_actors, train

pytestmark = pytest.mark.slow

# task -> (development seed, measured score of that run on the 30 development states)
MEASURED = {"planar_hit": (0, 69.4), "planar_defend": (0, 42.8), "iiwa_hit": (1, 18.9)}


@pytest.mark.parametrize("task", sorted(MEASURED))
def test_full_learns_at_the_classroom_budget(task, tmp_path):
    seed, measured = MEASURED[task]
    train(
        preset_config("classroom", update_backend="auto"),
        tmp_path / "run",
        task=task,
        seed=seed,
        quiet=True,
        keep_last_actors=5,
    )
    env = tl.make(task)
    zero = evaluate(env, lambda obs: np.zeros(env.action_space.shape), 30, seed=777).J
    score = np.mean(
        [evaluate(env, agent.frozen_policy(), 30, seed=777).J for agent in kept_actors(tmp_path / "run").values()]
    )
    assert score >= zero + 0.5 * (measured - zero), f"{task}: score {score:.1f}, zero {zero:.1f}, measured {measured}"
