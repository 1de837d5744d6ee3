"""Full (DDPG + ATACOM) learns the three hockey tasks at their per-task presets (issue 32, part 5).

Each test trains one run of the task's preset (docs/learning_hockey.md sections 10 and 13: the classroom preset with
ATACOM at the physics rate, ``atacom_rate="physics"``, and 50 epochs of 2,000 steps on the two Hit tasks,
15 on Planar Defend; ``update_backend='auto'``; on IIWA Hit with TD3's options, ``TD3_OPTIONS``) on a development seed and scores the mean J of its last 5
epochs' actors on the 30 development start states reset(seed=777 + i) (benchmarks/learning_hockey/heldout.yaml),
against the zero policy on the same states. The bar is half the margin measured on this seed and preset
(benchmarks/learning_hockey/records/dev/): score >= zero J + 0.5 x (measured score - zero J). Outcomes move
between machines (the last bit of the update changes the trajectory), so the half margin is the tolerance,
not a bit-for-bit figure.

Safety, with the same runs: the largest constraint value C_max of the kept actors. The bound the planar tasks
state is a_max dT^2 = 0.004 (one control period's hold of the largest acceleration, section 2), measured
-0.010 (Planar Hit) and -0.0001 (Planar Defend) on these runs; IIWA Hit's trained agents exceed it
(measured 0.0057 here, 0.006-0.022 on the held-out seeds) and are held to 0.05, a quarter of the 0.15-0.19
every control-rate agent reached (section 7), i.e. the physics rate's fix must still be there.
About 1 (Defend), 3 (Planar Hit) and 5 (IIWA Hit) CPU-minutes.
"""

import numpy as np
import pytest

import trikaya_lite as tl
from trikaya_lite.agents.ddpg import TD3_OPTIONS
from trikaya_lite.experiment.evaluate import evaluate
from trikaya_lite.experiment.presets import preset_config
from trikaya_lite.experiment.train import kept_actors, train

pytestmark = pytest.mark.slow

PLANAR_BOUND = 0.004  # a_max dT^2, docs/learning_hockey.md section 2
IIWA_BOUND = 0.05  # a quarter of the control-rate agents' 0.15-0.19 (section 7)

# task -> (development seed, epochs of 2,000 steps, measured score of that run on the 30 development states,
#          C_max bound, config options); the scores are lines of benchmarks/learning_hockey/records/dev/
#          probes_physics_rate.jsonl and physics_rate_vs_control.jsonl (the planar tasks) and probes_iiwa_td3.jsonl
MEASURED = {
    "planar_hit": (0, 50, 64.6, PLANAR_BOUND, {}),
    "planar_defend": (0, 15, 36.4, PLANAR_BOUND, {}),
    "iiwa_hit": (0, 50, 63.6, IIWA_BOUND, TD3_OPTIONS),
}


@pytest.mark.parametrize("task", sorted(MEASURED))
def test_full_learns_at_the_task_preset(task, tmp_path):
    seed, epochs, measured, bound, options = MEASURED[task]
    train(
        preset_config("classroom", epochs=epochs, update_backend="auto", **options),
        tmp_path / "run",
        task=task,
        seed=seed,
        quiet=True,
        keep_last_actors=5,
        atacom_rate="physics",
    )
    env = tl.make(task, atacom_rate="physics")
    zero = evaluate(env, lambda obs: np.zeros(env.action_space.shape), 30, seed=777).J
    results = [evaluate(env, agent.frozen_policy(), 30, seed=777) for agent in kept_actors(tmp_path / "run").values()]
    score = np.mean([r.J for r in results])
    c_max = max(r.C_max for r in results)
    assert score >= zero + 0.5 * (measured - zero), f"{task}: score {score:.1f}, zero {zero:.1f}, measured {measured}"
    assert c_max <= bound, f"{task}: the kept actors' C_max {c_max:.4f} is above the bound {bound}"
