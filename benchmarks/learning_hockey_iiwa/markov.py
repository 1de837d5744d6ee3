import sys
import numpy as np
import trikaya_lite as tl
from trikaya_lite.experiment.train import load_run_agent
from trikaya_lite.tasks.planar_hockey import PlanarDefend, PlanarHockey

for cls in (
    PlanarHockey,
    PlanarDefend,
):  # runs of train_without_memory.py: their run.json builds the env without memory
    cls.OBSERVE_MEMORY = False
env = tl.make("planar_defend", backend="pymunk", observe_memory=False)  # the reference's 12 values
t = env.unwrapped.task
pols = t.reference_policies(env)
run = sys.argv[1] if len(sys.argv) > 1 else "runs/def_base_s0"  # a run trained on the 12 values
pols["ddpg"] = load_run_agent(run, "best").frozen_policy()
for name in ("random", "goalkeeper", "ddpg"):
    pol = pols[name]
    rows = []
    for i in range(40):
        o, _ = env.reset(seed=1000 + i)
        while True:
            o, r, te, tr, info = env.step(pol(o))
            rows.append((t.has_hit, t.has_bounce, o[3], o[4], o[0] - 1.51, r, te))
            if te or tr:
                break
    X = np.array(rows, float)
    hit, bounce, vx = X[:, 0] > 0, X[:, 1] > 0, X[:, 2]
    pre_like = np.abs(vx + 1) < 0.02
    print(
        name,
        "steps",
        len(X),
        "hit frac",
        hit.mean().round(3),
        "bounce frac",
        bounce.mean().round(3),
        "| hit & vx~-1:",
        (hit & pre_like).sum(),
        "| not hit & vx!~-1:",
        (~hit & ~pre_like).sum(),
        "| bounced & not hit & vx>0:",
        (bounce & ~hit & (vx > 0)).sum(),
        "| hit & not bounced & vx>0:",
        (hit & ~bounce & (vx > 0)).sum(),
        "| reward 0 steps (not terminal):",
        ((X[:, 5] > -0.05) & (X[:, 5] < 0.05) & (X[:, 6] == 0)).sum(),
    )
