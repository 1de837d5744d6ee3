"""Reference policies, constraint violations and restitution of Planar Hit / Defend, per backend.

    python benchmarks/planar_hockey_baselines.py [--episodes 20] [--backends pymunk mujoco]

Every policy sees the same start states (episode i starts from ``reset(seed=12345 + i)``).
Prints J, R, C_max and the outcome measures per task, backend and policy; C_max of uniform random
alpha with ATACOM on and off; the measured restitution of rims and mallet; and what the reference's
K_c = 240 does at 50 Hz. Runs on one core.
"""

from __future__ import annotations

import argparse

from _common import pin_to_one_core, reference_gain_at_50_hz, restitution

import numpy as np

OUTCOMES = {
    "planar_hit": ["hit", "goal", "own_goal", "hit_vx", "puck_speed_to_goal", "time_to_hit"],
    "planar_defend": ["goal_conceded", "hit", "stopped", "returned", "bounced", "final_puck_speed"],
}
SCRIPTED = {"planar_hit": "striker", "planar_defend": "goalkeeper"}


def policy_table(backends, episodes: int) -> None:
    import trikaya_lite as tl
    from trikaya_lite.experiment import rollout
    from trikaya_lite.metrics import compute_metrics

    for task in OUTCOMES:
        print(f"\n{task}: {episodes} episodes, start states reset(seed=12345 + i)")
        names = " ".join(f"{k:>12}" for k in OUTCOMES[task])
        print(f"{'backend':<8} {'policy':<11} {'J':>7} {'R':>8} {'C_max':>8} {names}")
        for backend in backends:
            env = tl.make(task, backend=backend)
            policies = env.unwrapped.task.reference_policies(env)
            for name in ("zero", "random", SCRIPTED[task]):
                records = rollout(env, policies[name], episodes)
                m = compute_metrics(records, env.unwrapped.task.gamma)
                values = [np.array([r.outcome[k] for r in records]) for k in OUTCOMES[task]]
                outcome = [v[np.isfinite(v)].mean() if np.isfinite(v).any() else float("nan") for v in values]
                print(
                    f"{backend:<8} {name:<11} {m.J:>7.2f} {m.R:>8.2f} {m.C_max:>8.4f} "
                    + " ".join(f"{v:>12.3f}" for v in outcome)
                )


def random_alpha_violations(backends, episodes: int) -> None:
    import trikaya_lite as tl
    from trikaya_lite.experiment import rollout

    print(f"\nuniform random actions, {episodes} episodes: C_max / C_dq_max (same action stream on and off)")
    for task in OUTCOMES:
        for backend in backends:
            row = []
            for csm in (True, False):
                env = tl.make(task, backend=backend, csm=csm)
                rng = np.random.default_rng(5)
                records = rollout(env, lambda obs: rng.uniform(-1, 1, 3), episodes, seed=100)
                c_max, c_dq_max = max(r.c.max() for r in records), max(r.c_dq.max() for r in records)
                row.append(f"csm={csm}: {c_max:+.4f} / {c_dq_max:+.3f}")
            print(f"  {task:<14} {backend:<7} " + "   ".join(row))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--backends", nargs="*", default=["pymunk", "mujoco"])
    args = parser.parse_args()
    print(f"machine: {pin_to_one_core()} (pinned to one core)")
    policy_table(args.backends, args.episodes)
    random_alpha_violations(args.backends, args.episodes)
    restitution("planar_hit", args.backends)
    reference_gain_at_50_hz("planar_hit")


if __name__ == "__main__":
    main()
