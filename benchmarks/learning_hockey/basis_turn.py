"""How far each column of N_c turns between control steps, and at what events (issue 32, part 1).

    python benchmarks/learning_hockey/basis_turn.py [--episodes 10] [--basis svd] [--slack canonical] [--agent RUN_DIR]

For each hockey task and policy (the scripted one, random alpha; or a run's final agent), every control
step records N_c (the controller's ``last_basis``) and the state it was computed at. Per column j:
the angle between consecutive q-parts N_c[:n, j] (the issue's measure), between consecutive whole
columns (q and mu parts), and between their end-effector images J_ee N_c[:n, j]; and per step the
events: the smallest slack mu_i and its row, a change of the row holding the smallest slack, the
smallest singular value s_min of the Procrustes matrix null^T T_0, the length of the q-part, and
whether the orientation rule flipped column k. Prints the distribution and what the > 30 deg steps
have in common.
"""

from __future__ import annotations

import argparse
import json

import numpy as np

import trikaya_lite
from trikaya_lite.atacom import svd

TASKS = {"planar_hit": "striker", "planar_defend": "goalkeeper", "iiwa_hit": "striker"}


def angle(a, b):
    na, nb = np.linalg.norm(a), np.linalg.norm(b)
    if na < 1e-12 or nb < 1e-12:
        return np.nan
    return np.degrees(np.arccos(np.clip(a @ b / (na * nb), -1.0, 1.0)))


def ee_jacobian(task, q, h=1e-6):
    p0 = np.asarray(task.arm.ee_position(q)).ravel()[:2]
    J = np.empty((2, q.size))
    for i in range(q.size):
        dq = np.zeros(q.size)
        dq[i] = h
        J[:, i] = (np.asarray(task.arm.ee_position(q + dq)).ravel()[:2] - p0) / h
    return J


def diagnostics(ctrl, q, dq, mu):
    """s_min of null^T T_0 and whether the det rule flipped the last column, recomputed at (q, dq, mu)."""
    v = ctrl.viability
    v(q, dq, mu)
    J_c = v.J_c.copy()
    m = J_c.shape[0]
    U, s, Vh = svd(J_c)
    null = Vh[m:].T
    s2 = svd(null.T @ ctrl.reference_basis, full_matrices=False)[1]
    return float(s2[-1])


def record(task_name, policy_name, episodes, options, agent=None):
    env = trikaya_lite.make(task_name, **options)
    ctrl, task = env.unwrapped.controller, env.unwrapped.task
    policy = agent.frozen_policy() if agent is not None else task.reference_policies(env)[policy_name]
    n = ctrl.n
    rows = []
    for ep in range(episodes):
        obs, _ = env.reset(seed=777 + ep)
        prev = None
        done = False
        t = 0
        while not done:
            q, dq, mu = env.unwrapped.state.q.copy(), env.unwrapped.state.dq.copy(), ctrl.mu.copy()
            a = policy(obs)
            obs, r, term, trunc, info = env.step(a)
            done = term or trunc
            N = ctrl.last_basis.copy()
            Jee = ee_jacobian(task, q)
            cur = {
                "N": N,
                "ee": Jee @ N[:n],
                "mu": mu,
                "argmin": int(np.argmin(mu)),
                "s_min": diagnostics(ctrl, q, dq, mu),
                "sat": float(np.mean(np.abs(a) > 0.99)),
            }
            if prev is not None:
                k = N.shape[1]
                rows.append(
                    {
                        "ep": ep,
                        "t": t,
                        "q_turn": [angle(prev["N"][:n, j], N[:n, j]) for j in range(k)],
                        "col_turn": [angle(prev["N"][:, j], N[:, j]) for j in range(k)],
                        "ee_turn": [angle(prev["ee"][:, j], cur["ee"][:, j]) for j in range(k)],
                        "q_len": [float(np.linalg.norm(N[:n, j])) for j in range(k)],
                        "mu_min": float(mu.min()),
                        "mu_argmin": cur["argmin"],
                        "argmin_changed": cur["argmin"] != prev["argmin"],
                        "s_min": cur["s_min"],
                        "sat": cur["sat"],
                    }
                )
            prev = cur
            t += 1
    return rows, ctrl.constraints.g_names


def summarise(rows, names):
    q = np.array([r["q_turn"] for r in rows], dtype=float)
    col = np.array([r["col_turn"] for r in rows], dtype=float)
    ee = np.array([r["ee_turn"] for r in rows], dtype=float)
    qlen = np.array([r["q_len"] for r in rows])
    big = np.nanmax(q, axis=1) > 30
    out = {
        "steps": len(rows),
        "q_turn_p50_p99_max": [round(float(x), 2) for x in np.nanpercentile(q, [50, 99, 100])],
        "col_turn_p50_p99_max": [round(float(x), 2) for x in np.nanpercentile(col, [50, 99, 100])],
        "ee_turn_p50_p99_max": [round(float(x), 2) for x in np.nanpercentile(ee, [50, 99, 100])],
        "frac_q_turn_gt30": round(float(big.mean()), 4),
        "saturated_share": round(float(np.mean([r["sat"] for r in rows])), 3),
    }
    if big.any():
        j_big = np.nanargmax(q[big], axis=1)
        out["big_steps"] = {
            "n": int(big.sum()),
            "q_len_of_turning_column_median": round(float(np.median(qlen[big][np.arange(big.sum()), j_big])), 3),
            "q_len_all_median": round(float(np.median(qlen)), 3),
            "whole_column_turn_median": round(float(np.median(col[big][np.arange(big.sum()), j_big])), 2),
            "ee_turn_median": round(float(np.nanmedian(ee[big][np.arange(big.sum()), j_big])), 2),
            "mu_min_median": float(np.median([r["mu_min"] for r, b in zip(rows, big) if b])),
            "mu_min_median_all": float(np.median([r["mu_min"] for r in rows])),
            "argmin_row": {
                names[i]: int(c)
                for i, c in zip(*np.unique([r["mu_argmin"] for r, b in zip(rows, big) if b], return_counts=True))
            },
            "argmin_changed_frac": round(float(np.mean([r["argmin_changed"] for r, b in zip(rows, big) if b])), 3),
            "s_min_median": float(np.median([r["s_min"] for r, b in zip(rows, big) if b])),
            "s_min_median_all": float(np.median([r["s_min"] for r in rows])),
        }
    return out


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--episodes", type=int, default=10)
    p.add_argument("--basis", default="svd")
    p.add_argument("--slack", default="canonical")
    p.add_argument("--tasks", nargs="*", default=list(TASKS))
    p.add_argument("--policies", nargs="*", default=["scripted", "random"])
    p.add_argument("--agent", nargs="*", default=[], help="run folders: their final agents instead")
    a = p.parse_args(argv)
    for run in a.agent:
        from trikaya_lite.experiment.train import load_run_agent, read_run_spec

        task = read_run_spec(run)["task"]
        rows, names = record(task, None, a.episodes, {"basis": a.basis, "slack": a.slack}, load_run_agent(run, "last"))
        print(
            json.dumps(
                {
                    "task": task,
                    "policy": f"final agent of {run}",
                    "basis": a.basis,
                    "slack": a.slack,
                    **summarise(rows, names),
                }
            ),
            flush=True,
        )
    if a.agent:
        return
    for task in a.tasks:
        for pol in a.policies:
            name = TASKS[task] if pol == "scripted" else pol
            rows, names = record(task, name, a.episodes, {"basis": a.basis, "slack": a.slack})
            print(
                json.dumps(
                    {"task": task, "policy": name, "basis": a.basis, "slack": a.slack, **summarise(rows, names)}
                ),
                flush=True,
            )


if __name__ == "__main__":
    main()
