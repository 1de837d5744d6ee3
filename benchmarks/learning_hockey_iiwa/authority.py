"""How much one action moves the mallet: alpha = +e_i vs -e_i for one step, then zero; mallet gap after 1 and 25 steps."""

import sys
import numpy as np
import trikaya_lite as tl

task = sys.argv[1] if len(sys.argv) > 1 else "planar_defend"
env = tl.make(task, backend="pymunk")
k = env.action_space.shape[0]
t = env.unwrapped.task
gaps1, gaps25, full = [], [], []
for seed in range(5):
    for i in range(k):
        ends = []
        for sign in (+1, -1):
            o, _ = env.reset(seed=777 + seed)
            for _ in range(20):
                o, *_ = env.step(np.zeros(k))  # a state in free motion
            a = np.zeros(k)
            a[i] = sign
            o, *_ = env.step(a)
            p1 = t.arm.ee_position(o[6 : 6 + t.n])
            for _ in range(24):
                o, *_ = env.step(np.zeros(k))
            ends.append((p1, t.arm.ee_position(o[6 : 6 + t.n])))
        gaps1.append(np.linalg.norm(ends[0][0] - ends[1][0]))
        gaps25.append(np.linalg.norm(ends[0][1] - ends[1][1]))
    o, _ = env.reset(seed=777 + seed)
    for _ in range(20):
        o, *_ = env.step(np.zeros(k))
    p0 = t.arm.ee_position(o[6 : 6 + t.n])
    for _ in range(25):
        o, *_ = env.step(np.ones(k))
    full.append(np.linalg.norm(t.arm.ee_position(o[6 : 6 + t.n]) - p0))
print(
    task,
    "one step of alpha=+-e_i: mallet gap after 1 step %.2e m (median), after 25 steps %.3f m; 25 steps of alpha=1: %.3f m"
    % (np.median(gaps1), np.median(gaps25), np.median(full)),
)
