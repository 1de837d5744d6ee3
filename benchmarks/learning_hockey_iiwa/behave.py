import sys
import numpy as np
import trikaya_lite as tl
from trikaya_lite.experiment.train import load_run_agent

env = tl.make("planar_defend", backend="pymunk")
t = env.unwrapped.task
pol = load_run_agent(sys.argv[1], sys.argv[2] if len(sys.argv) > 2 else "last").frozen_policy()
for i in range(6):
    o, _ = env.reset(seed=777 + i)
    rows = []
    for k in range(150):
        a = pol(o)
        o, r, te, tr, info = env.step(a)
        ee = t.arm.ee_position(o[6:9])
        puck = o[:2] + np.array(t.model.base)
        rows.append((k, *ee, *puck, r, *a, info["c"]))
        if te or tr:
            break
    R = np.array(rows)
    idx = [0, 10, 20, 30, 40, 50, 60, 80, 100, len(R) - 1]
    print(f"ep {i}: len {len(R)} hit {t.has_hit} bounce {t.has_bounce} conceded {t.conceded}")
    for j in idx:
        if j < len(R):
            print("   t=%3d ee=(%.2f,%.2f) puck=(%.2f,%.2f) r=%.2f a=(%.2f,%.2f,%.2f) c=%.3f" % tuple(R[j]))
