"""Planar Defend: how many transitions come after a bounce (reward 0, episode not ended), per policy.

    python benchmarks/learning_hockey/bounce_tail.py [--episodes 30]

On the development start states reset(seed=777 + i): per policy (zero, random, goalkeeper) the share of
episodes that bounce, the mean number of steps after the bounce, their share of all steps, the goals
conceded after a bounce (the only reward those steps can still carry), and J with and without
``end_at_bounce``.
"""

from __future__ import annotations

import argparse
import json

import numpy as np

import trikaya_lite
from trikaya_lite.experiment.evaluate import evaluate


def tail(policy_name: str, episodes: int) -> dict:
    env = trikaya_lite.make("planar_defend")
    task = env.unwrapped.task
    policy = task.reference_policies(env)[policy_name]
    after, total, bounced, late_goals = [], 0, 0, 0
    for i in range(episodes):
        obs, _ = env.reset(seed=777 + i)
        done, n_after, steps = False, 0, 0
        while not done:
            obs, r, term, trunc, info = env.step(policy(obs))
            done, steps = term or trunc, steps + 1
            if task.has_bounce:
                n_after += 1
                late_goals += int(bool(term and task.conceded))
        total += steps
        bounced += int(task.has_bounce)
        after.append(n_after)
    J = {}
    for end in (False, True):
        e = trikaya_lite.make("planar_defend", end_at_bounce=end)
        J[end] = evaluate(e, e.unwrapped.task.reference_policies(e)[policy_name], episodes, 777).J
    return {
        "policy": policy_name,
        "bounced": bounced / episodes,
        "steps_after_bounce_mean": float(np.mean(after)),
        "share_of_steps": sum(after) / total,
        "goals_after_bounce": late_goals,
        "J_literal": round(J[False], 2),
        "J_end_at_bounce": round(J[True], 2),
    }


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--episodes", type=int, default=30)
    a = p.parse_args(argv)
    for name in ("zero", "random", "goalkeeper"):
        print(json.dumps(tail(name, a.episodes)), flush=True)


if __name__ == "__main__":
    main()
