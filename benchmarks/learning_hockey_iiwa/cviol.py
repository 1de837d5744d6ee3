import sys
import numpy as np
import trikaya_lite as tl
from trikaya_lite.experiment.evaluate import rollout
from trikaya_lite.metrics import compute_metrics
from trikaya_lite.experiment.train import load_run_agent

pol = load_run_agent(sys.argv[1], "last").frozen_policy()
for slack in ("canonical", "signed"):
    env = tl.make("planar_defend", backend="pymunk", slack=slack)
    t = env.unwrapped.task
    cs = t.constraints
    worst = np.full(6, -np.inf)
    trunc = 0
    steps = 0
    for i in range(25):
        o, _ = env.reset(seed=777 + i)
        while True:
            o, r, te, tr, info = env.step(pol(o))
            worst = np.maximum(worst, info["g"])
            steps += 1
            c = env.unwrapped.controller
            if te or tr:
                break
    print(slack, "max g per constraint", dict(zip(cs.g_names, np.round(worst, 3))))
rand = tl.make("planar_defend", backend="pymunk")
rp = rand.unwrapped.task.reference_policies(rand)
for name in ("random",):
    m = compute_metrics(rollout(rand, lambda o: np.sign(rp[name](o)), 25, 777), 0.99)
    print("sign(random) bang-bang C_max", round(m.C_max, 3))
