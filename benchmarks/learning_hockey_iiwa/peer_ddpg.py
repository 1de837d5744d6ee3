"""Peer check: a minimal, independent DDPG (torch) on the same env, same budget as the classroom preset.

Written from the textbook algorithm (Lillicrap et al. 2016), sharing no code with trikaya_lite.agents.
Observations are min-max normalised with env.observation_low/high. Scored on seed 777 x 25.
"""

import argparse
import copy
import json
import time
import numpy as np
import torch
import torch.nn as nn
import trikaya_lite as tl
from trikaya_lite.experiment.evaluate import rollout
from trikaya_lite.metrics import compute_metrics

p = argparse.ArgumentParser()
p.add_argument("--task", default="planar_defend")
p.add_argument("--seed", type=int, default=0)
p.add_argument("--epochs", type=int, default=15)
p.add_argument("--steps", type=int, default=2000)
p.add_argument("--warmup", type=int, default=5000)
p.add_argument("--tau", type=float, default=1e-2)
p.add_argument("--sigma", type=float, default=0.2)
p.add_argument("--noise", default="gaussian")
p.add_argument("--lr", type=float, default=1e-3)
p.add_argument("--out", default=None)
a = p.parse_args()
torch.set_num_threads(1)
torch.manual_seed(a.seed)
rng = np.random.default_rng(a.seed)
env = tl.make(a.task, backend="pymunk")
u = env.unwrapped
lo, hi = u.observation_low, u.observation_high
c, h = torch.tensor((hi + lo) / 2, dtype=torch.float32), torch.tensor((hi - lo) / 2, dtype=torch.float32)


def nz(o):
    return (torch.as_tensor(o, dtype=torch.float32) - c) / h


d, k = env.observation_space.shape[0], env.action_space.shape[0]


def mlp(i, o):
    return nn.Sequential(nn.Linear(i, 100), nn.ReLU(), nn.Linear(100, 100), nn.ReLU(), nn.Linear(100, o))


actor, critic = nn.Sequential(mlp(d, k), nn.Tanh()), mlp(d + k, 1)
actor_t, critic_t = copy.deepcopy(actor), copy.deepcopy(critic)
oa, oc = torch.optim.Adam(actor.parameters(), a.lr), torch.optim.Adam(critic.parameters(), a.lr)
N = 200_000
S = np.zeros((N, d), np.float32)
A = np.zeros((N, k), np.float32)
R = np.zeros(N, np.float32)
S2 = np.zeros((N, d), np.float32)
T = np.zeros(N, np.float32)
n = 0


def pi(o):
    with torch.no_grad():
        return actor(nz(o)).numpy().astype(np.float64)


def update():
    i = rng.integers(0, n, 64)
    s, s2 = nz(S[i]), nz(S2[i])
    act = torch.from_numpy(A[i])
    r = torch.from_numpy(R[i])[:, None]
    t = torch.from_numpy(T[i])[:, None]
    with torch.no_grad():
        y = r + 0.99 * (1 - t) * critic_t(torch.cat([s2, actor_t(s2)], 1))
    lc = ((critic(torch.cat([s, act], 1)) - y) ** 2).mean()
    oc.zero_grad()
    lc.backward()
    oc.step()
    la = -critic(torch.cat([s, actor(s)], 1)).mean()
    oa.zero_grad()
    la.backward()
    oa.step()
    with torch.no_grad():
        for net, tgt in ((actor, actor_t), (critic, critic_t)):
            for p_, q_ in zip(net.parameters(), tgt.parameters()):
                q_.mul_(1 - a.tau).add_(a.tau * p_)


def score(policy, eps=25, seed=777):
    m = compute_metrics(rollout(env, policy, eps, seed), u.task.gamma)
    return m.J


obs, _ = env.reset(seed=a.seed)
x = np.zeros(k)
t0 = time.time()
hist = []
for step in range(a.warmup + a.epochs * a.steps):
    if step < a.warmup:
        act = rng.uniform(-1, 1, k)
    else:
        x = (
            x + 0.15 * (0 - x) * 0.01 + a.sigma * 0.1 * rng.standard_normal(k)
            if a.noise == "ou"
            else a.sigma * rng.standard_normal(k)
        )
        act = np.clip(pi(obs) + x, -1, 1)
    o2, r, te, tr, _ = env.step(act)
    j = n % N
    S[j], A[j], R[j], S2[j], T[j] = obs, act, r, o2, float(te)
    n = min(n + 1, N)
    obs = o2
    if te or tr:
        obs, _ = env.reset()
        x = np.zeros(k)
    if step >= a.warmup:
        update()
        if (step - a.warmup + 1) % a.steps == 0:
            J = score(pi, 10, 12345)
            hist.append(J)
            print("epoch", len(hist), "J(eval 12345x10)", round(J, 2), flush=True)
seen = []


def recording(o):
    act = pi(o)
    seen.append(np.abs(act))
    return act


final = score(recording)
print(
    json.dumps(
        {
            "task": a.task,
            "seed": a.seed,
            "final_J_777": final,
            "saturated_frac": float((np.array(seen) > 0.99).mean()),
            "hist": hist,
            "seconds": time.time() - t0,
        }
    )
)
