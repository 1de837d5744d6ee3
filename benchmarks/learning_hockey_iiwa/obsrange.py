import sys
import numpy as np
import trikaya_lite as tl

task = sys.argv[1]
env = tl.make(task, backend="pymunk")
t = env.unwrapped.task
lo, hi = env.unwrapped.observation_low, env.unwrapped.observation_high
print("low ", np.round(lo, 2))
print("high", np.round(hi, 2))
for name, pol in t.reference_policies(env).items():
    obs_all = []
    R = []
    for i in range(10):
        o, _ = env.reset(seed=777 + i)
        obs_all.append(o)
        while True:
            o, r, te, tr, info = env.step(pol(o))
            obs_all.append(o)
            if te or tr:
                break
    X = np.array(obs_all)
    Z = (X - (hi + lo) / 2) / ((hi - lo) / 2)
    print(name, "norm min", np.round(Z.min(0), 2))
    print(name, "norm max", np.round(Z.max(0), 2))
