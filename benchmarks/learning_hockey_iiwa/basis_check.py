"""Does alpha mean the same joint direction step to step? cos between consecutive q-parts of N_c e_i."""

import sys
import numpy as np
import trikaya_lite as tl

task = sys.argv[1]
env = tl.make(task, backend="pymunk")
c = env.unwrapped.controller
n = c.n
rng = np.random.default_rng(0)
k = env.action_space.shape[0]
worst = []
flips = 0
total = 0
qnorm_min = []
for ep in range(10):
    o, _ = env.reset(seed=100 + ep)
    prev = None
    pol = env.unwrapped.task.reference_policies(env)["random"]
    for _ in range(150):
        o, r, te, tr, _ = env.step(pol(o))
        N = c.last_basis[:n]
        qnorm_min.append(np.linalg.norm(N, axis=0).min())
        if prev is not None:
            cos = np.sum(N * prev, 0) / (np.linalg.norm(N, axis=0) * np.linalg.norm(prev, axis=0) + 1e-12)
            worst.append(cos.min())
            total += k
            flips += (cos < 0).sum()
        prev = N
        if te or tr:
            break
w = np.array(worst)
print(
    task,
    "steps",
    len(w),
    "min cos",
    w.min().round(3),
    "5th pct",
    np.percentile(w, 5).round(4),
    "flips",
    flips,
    "/",
    total,
    "| min column q-norm",
    np.min(qnorm_min).round(3),
    "median",
    np.median(qnorm_min).round(3),
)
