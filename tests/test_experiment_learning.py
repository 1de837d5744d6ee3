"""Learning really happens (issue 3, section 4): DDPG + ATACOM on the Circular Track, [100, 100], seed 0,
``classroom`` preset (5,000 warm-up + 15 epochs x 2,000 steps, tau 1e-2, pre-tanh penalty 1e-3).

What was measured (2-core Intel Xeon, torch 2.13 CPU, one thread, seed 0), on 25 held-out start
states (``evaluate(..., episodes=25, seed=54321)``, not the states used to pick the best epoch):

    agent                                   J       R       C_max
    best-J agent of the run (epoch 14)    37.87   291.8   0.0153
    last agent (epoch 15)                 37.93   283.0   0.0152
    untrained agent (epoch 0)             35.69   329.5
    random policy (uniform alpha)         35.96   346.7
    zero / constant +0.5 / tracker        35.71 / 38.88 / 42.52 (R 330.9 / 310.3 / 698.3)

Seed 1 of the same preset: best 38.08 (R 343.7), last 34.82 (R 318.5). So within this budget J
rises about 2 above the random policy and the untrained agent, about as far as a constant push
towards the goal, and far short of the hand-written tracker; R does not improve (the agent has
not learned to brake at the goal). The thresholds below are half the measured gain; R is not
asserted because it did not separate. The run takes about 70-95 s on one core.
"""
import torch

import trikaya_lite as tl
from trikaya_lite.experiment import evaluate, load_run_agent, train

torch.set_num_threads(1)

HELD_OUT = {"episodes": 25, "seed": 54321}
J_MARGIN = 1.0            # measured gain over random: +1.91 (seed 0), +2.12 (seed 1)
ATACOM_TOLERANCE = 0.025  # measured C_max in every ATACOM evaluation: <= 0.0154


def test_ddpg_with_atacom_beats_random_and_untrained_on_held_out_starts(tmp_path):
    result = train("classroom", tmp_path / "run", seed=0, quiet=True)
    assert result.agent.config.hidden == (100, 100) and len(result.history) == 16
    env = tl.make("circular_track", backend="pymunk", csm=True)
    best = evaluate(env, load_run_agent(tmp_path / "run", "best").frozen_policy(), **HELD_OUT)
    untrained = evaluate(env, load_run_agent(tmp_path / "run", 0).frozen_policy(), **HELD_OUT)
    random = evaluate(env, env.task.reference_policies(env)["random"], **HELD_OUT)
    report = f"best J {best.J:.2f} (R {best.R:.1f}), untrained J {untrained.J:.2f}, random J {random.J:.2f}"
    assert best.J > random.J + J_MARGIN, report
    assert best.J > untrained.J + J_MARGIN, report
    assert best.C_max < ATACOM_TOLERANCE
    assert max(row["C_max"] for row in result.history) < ATACOM_TOLERANCE
