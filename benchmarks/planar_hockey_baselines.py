"""Reference policies, constraint violations and restitution of Planar Hit / Defend, per backend.

    python benchmarks/planar_hockey_baselines.py [--episodes 20] [--backends pymunk mujoco]

Every policy sees the same start states (episode i starts from ``reset(seed=12345 + i)``).
Prints J, R, C_max and the outcome measures per task, backend and policy; C_max of uniform random
alpha with ATACOM on and off; the measured restitution of rims and mallet; and what the reference's
K_c = 240 does at 50 Hz. Runs on one core.
"""
from __future__ import annotations

import argparse

from _common import pin_to_one_core

import numpy as np

OUTCOMES = {"planar_hit": ["hit", "goal", "own_goal", "hit_vx", "puck_speed_to_goal", "time_to_hit"],
            "planar_defend": ["goal_conceded", "hit", "stopped", "returned", "bounced", "final_puck_speed"]}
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
                print(f"{backend:<8} {name:<11} {m.J:>7.2f} {m.R:>8.2f} {m.C_max:>8.4f} "
                      + " ".join(f"{v:>12.3f}" for v in outcome))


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


def restitution(backends) -> None:
    import trikaya_lite as tl
    print("\nrestitution, puck sent head-on at the arm at rest (reference: side 0.8468, end 0.9698, mallet 1.0)")
    cases = {"side": ((0.0, 0.3), (0.0, 1.0), 1), "end": ((0.6, -0.38), (1.0, 0.0), 0),
             "mallet": ((-0.6, 0.0), (-1.0, 0.0), 0)}
    for backend in backends:
        for speed in (0.5, 1.0, 2.0, 3.0):
            out = []
            for name, (puck, direction, axis) in cases.items():
                env = tl.make("planar_hit", backend=backend)
                task = env.unwrapped.task
                vel = np.array(direction) * speed
                env.physics.reset(task.make_state(task.Q0, (*puck, 0.0), (*vel, 0.0)))
                seen = 0
                for _ in range(200):
                    state = env.physics.step(np.zeros(3))
                    seen |= state.extra["contacts"]
                    if seen and not state.extra["contacts"]:
                        break
                out.append(f"{name} {-state.extra['puck_vel'][axis] / vel[axis]:.4f}")
            print(f"  {backend:<7} {speed:.1f} m/s: " + "  ".join(out))


def reference_gain_at_50_hz() -> None:
    import trikaya_lite as tl
    print("\nK_c at 50 Hz, uniform random alpha, 5 Hit episodes: C_max and max |mu|")
    for K_c in (240.0, 100.0, 50.0):
        env = tl.make("planar_hit", K_c=K_c)
        rng = np.random.default_rng(0)
        c_max, mu_max = -np.inf, 0.0
        for episode in range(5):
            env.reset(seed=episode)
            while True:
                _, _, terminated, truncated, info = env.step(rng.uniform(-1, 1, 3))
                c_max, mu_max = max(c_max, info["c"]), max(mu_max, float(np.abs(env.controller.mu).max()))
                if terminated or truncated:
                    break
        product = K_c * env.unwrapped.task.dt
        print(f"  K_c = {K_c:5.0f} (K_c dt = {product:.1f}): C_max {c_max:+.4f}, max |mu| {mu_max:.3g}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--backends", nargs="*", default=["pymunk", "mujoco"])
    args = parser.parse_args()
    print(f"machine: {pin_to_one_core()} (pinned to one core)")
    policy_table(args.backends, args.episodes)
    random_alpha_violations(args.backends, args.episodes)
    restitution(args.backends)
    reference_gain_at_50_hz()


if __name__ == "__main__":
    main()
