"""Reference policies, constraint violations, backend agreement and restitution of IIWA Hit, per backend.

    python benchmarks/iiwa_hit_baselines.py [--episodes 20] [--backends pymunk mujoco]

Every policy sees the same start states (episode i starts from ``reset(seed=12345 + i)``).
Prints J, R, C_max and the outcome measures per backend and policy; |f|, g and |q_dot| - v_max of
uniform random actions with ATACOM on and off; the joint-trajectory difference between the two
engines; the measured restitution; and what the reference's K_c = 240 does at 50 Hz. Runs on one core.
"""

from __future__ import annotations

import argparse

from _common import pin_to_one_core, reference_gain_at_50_hz, restitution

import numpy as np

OUTCOMES = ["hit", "goal", "own_goal", "hit_vx", "puck_speed_to_goal", "time_to_hit", "mallet_out", "puck_lifted"]


def policy_table(backends, episodes: int) -> None:
    import trikaya_lite as tl
    from trikaya_lite.experiment import rollout
    from trikaya_lite.metrics import compute_metrics

    print(f"\niiwa_hit: {episodes} episodes, start states reset(seed=12345 + i)")
    print(f"{'backend':<8} {'policy':<8} {'J':>7} {'R':>8} {'C_max':>8} " + " ".join(f"{k:>12}" for k in OUTCOMES))
    for backend in backends:
        env = tl.make("iiwa_hit", backend=backend)
        policies = env.unwrapped.task.reference_policies(env)
        for name in ("zero", "random", "striker"):
            records = rollout(env, policies[name], episodes)
            m = compute_metrics(records, env.unwrapped.task.gamma)
            values = [np.array([r.outcome[k] for r in records]) for k in OUTCOMES]
            outcome = [v[np.isfinite(v)].mean() if np.isfinite(v).any() else float("nan") for v in values]
            print(
                f"{backend:<8} {name:<8} {m.J:>7.2f} {m.R:>8.2f} {m.C_max:>8.4f} "
                + " ".join(f"{v:>12.3f}" for v in outcome)
            )


def random_action_violations(backends, episodes: int) -> None:
    import trikaya_lite as tl

    print(
        f"\nuniform random actions, {episodes} episodes (seed 100 + i, actions from default_rng(5)): "
        "max |f|, max g, max(|q_dot| - v_max), mean episode length"
    )
    for backend in backends:
        for csm in (True, False):
            env = tl.make("iiwa_hit", backend=backend, csm=csm)
            rng = np.random.default_rng(5)
            k = env.action_space.shape[0]
            f_max, g_max, dq_max, steps = 0.0, -np.inf, -np.inf, 0
            for i in range(episodes):
                env.reset(seed=100 + i)
                while True:
                    _, _, terminated, truncated, info = env.step(rng.uniform(-1, 1, k))
                    f_max, g_max = max(f_max, abs(info["f"][0])), max(g_max, info["g"].max())
                    dq_max, steps = max(dq_max, info["c_dq"]), steps + 1
                    if terminated or truncated:
                        break
            print(
                f"  {backend:<7} csm={str(csm):<5}  |f| {f_max:.2e}  g {g_max:+.4f}  dq {dq_max:+.4f}  "
                f"steps {steps / episodes:.0f}"
            )


def backend_agreement(episodes: int) -> None:
    import trikaya_lite as tl

    print(f"\nsame random actions in both engines, puck out of reach, {episodes} episodes: max joint difference")
    for csm in (True, False):
        envs = [tl.make("iiwa_hit", backend=b, csm=csm) for b in ("pymunk", "mujoco")]
        for env in envs:
            task = env.unwrapped.task
            task.initial_state = lambda rng, task=task: task.make_state(task.Q0, (0.8, 0.4, 0.0))
        worst_q = worst_dq = 0.0
        steps = 0
        for seed in range(episodes):
            rng = np.random.default_rng(seed)
            for env in envs:
                env.reset(seed=seed)
            while True:
                action = rng.uniform(-1, 1, envs[0].action_space.shape)
                out = [env.step(action) for env in envs]
                worst_q = max(worst_q, np.abs(out[0][0][6:12] - out[1][0][6:12]).max())
                worst_dq = max(worst_dq, np.abs(out[0][0][12:] - out[1][0][12:]).max())
                steps += 1
                if any(o[2] or o[3] for o in out):
                    break
        print(f"  csm={str(csm):<5} q {worst_q:.2e} rad, q_dot {worst_dq:.2e} rad/s over {steps} steps")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--backends", nargs="*", default=["pymunk", "mujoco"])
    args = parser.parse_args()
    print(f"machine: {pin_to_one_core()} (pinned to one core)")
    policy_table(args.backends, args.episodes)
    random_action_violations(args.backends, args.episodes)
    backend_agreement(min(args.episodes, 10))
    restitution("iiwa_hit", args.backends)
    reference_gain_at_50_hz("iiwa_hit")


if __name__ == "__main__":
    main()
