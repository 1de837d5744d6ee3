"""Worst constraint values on the Circular Track under random and adversarial actions.

    python benchmarks/constraint_violation.py [--episodes 20]

For each backend, CSM on and off, and policy (random, pushing outward, pushing down, the
hand-written tracker): max |f|, max g and max (|q_dot| - v_max) over every step of every episode,
and how often consecutive tangent bases flipped (SVD and RCEF).
"""

from __future__ import annotations

import argparse

import numpy as np


def policies(env):
    return {**env.task.adversarial_policies(env), "tracker": env.task.reference_policies(env)["tracker"]}


def worst_case(env, policy, episodes: int):
    worst_f, worst_g, worst_dq, flips, steps = 0.0, -np.inf, -np.inf, 0, 0
    for i in range(episodes):
        obs, _ = env.reset(seed=1000 + i)
        previous = None
        while True:
            obs, _, terminated, truncated, info = env.step(policy(obs))
            worst_f = max(worst_f, float(np.abs(info["f"]).max()))
            worst_g, worst_dq = max(worst_g, float(info["g"].max())), max(worst_dq, info["c_dq"])
            if env.csm:
                basis = env.controller.last_basis[:, 0]
                flips += previous is not None and float(basis @ previous) <= 0
                previous, steps = basis, steps + 1
            if terminated or truncated:
                break
    return worst_f, worst_g, worst_dq, flips, steps


def main() -> None:
    import trikaya_lite as tl

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=20)
    args = parser.parse_args()
    print(f"{args.episodes} episodes per row, 1000 steps each")
    print(
        f"{'backend':<8} {'csm':<5} {'basis':<5} {'policy':<8} {'max|f|':>9} {'max g':>9} {'max dq-v':>9} {'flips':>6}"
    )
    for backend in ("pymunk", "mujoco"):
        for csm, basis in ((True, "svd"), (True, "rcef"), (False, "-")):
            env = tl.make("circular_track", backend=backend, csm=csm, basis=basis if csm else "svd")
            for name, policy in policies(env).items():
                f, g, dq, flips, steps = worst_case(env, policy, args.episodes)
                flip_text = f"{flips}" if csm else "-"
                print(f"{backend:<8} {str(csm):<5} {basis:<5} {name:<8} {f:>9.2e} {g:>9.2e} {dq:>9.2e} {flip_text:>6}")


if __name__ == "__main__":
    main()
