import sys
import numpy as np
import trikaya_lite as tl
from trikaya_lite.experiment.train import load_run_agent

task = sys.argv[1]
env = tl.make(task, backend="pymunk")
t = env.unwrapped.task
pols = {k: v for k, v in t.reference_policies(env).items() if k not in ("zero", "random")}
for out in sys.argv[2:]:
    pols[out] = load_run_agent(out, "last").frozen_policy()
for name, pol in pols.items():
    A = []
    for i in range(10):
        o, _ = env.reset(seed=777 + i)
        while True:
            a = np.asarray(pol(o))
            A.append(a)
            o, r, te, tr, _ = env.step(a)
            if te or tr:
                break
    A = np.abs(np.array(A))
    print(
        name,
        "mean |a|",
        A.mean().round(3),
        "frac |a|>0.99",
        (A > 0.99).mean().round(3),
        "frac |a|>1 (clipped)",
        (A > 1.0001).mean().round(3),
    )
