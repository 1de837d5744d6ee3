"""Score runs on 25 held-out start states (seed 777) next to the reference policies."""

import sys
import json
import numpy as np
import trikaya_lite as tl
from trikaya_lite.experiment.evaluate import rollout
from trikaya_lite.metrics import compute_metrics
from trikaya_lite.experiment.train import load_run_agent


def outcome_means(records, keys):
    return {k: float(np.mean([r.outcome.get(k, np.nan) for r in records])) for k in keys}


def score(env, policy, keys, n=25, seed=777):
    recs = rollout(env, policy, n, seed)
    m = compute_metrics(recs, env.unwrapped.task.gamma)
    return {"J": m.J, "R": m.R, "C_max": m.C_max, **outcome_means(recs, keys)}


def main():
    task = sys.argv[1]
    outs = sys.argv[2:]
    keys = {
        "planar_defend": ["goal_conceded", "hit", "stopped", "returned", "bounced"],
        "planar_hit": ["hit", "goal"],
        "iiwa_hit": ["hit", "goal", "mallet_out"],
    }[task]
    env = tl.make(task, backend="pymunk")
    res = {}
    if outs == ["refs"]:
        for name, pol in env.unwrapped.task.reference_policies(env).items():
            res[name] = score(env, pol, keys)
    else:
        for out in outs:
            for which in ("best", "last"):
                pol = load_run_agent(out, which).frozen_policy()
                res[f"{out}:{which}"] = score(env, pol, keys)
    for k, v in res.items():
        print(k, " ".join(f"{a}={b:.3f}" for a, b in v.items()))
    print("JSON", json.dumps(res))


main()
