"""Shared set-up for the benchmark scripts: one core, one thread, machine description."""

from __future__ import annotations

import os
import platform
import time

import numpy as np


def pin_to_one_core() -> str:
    """Run on a single core (Linux), as the targets are stated per core; return a description."""
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    for variable in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
        os.environ.setdefault(variable, "1")
    return machine()


def machine() -> str:
    model = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as cpuinfo:
            model = next(line.split(":", 1)[1].strip() for line in cpuinfo if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    return f"{model}, {os.cpu_count()} cores, Python {platform.python_version()}, {platform.system()}"


def timed(fn, repeats: int) -> float:
    """Seconds per call, best of three rounds (damps noise from other processes)."""
    best = float("inf")
    for _ in range(3):
        t = time.perf_counter()
        for _ in range(repeats):
            fn()
        best = min(best, (time.perf_counter() - t) / repeats)
    return best


def restitution(task: str, backends) -> None:
    """Rebound speed / impact speed of a puck sent head-on at the side rim, an end rim and the mallet."""
    import trikaya_lite as tl

    print("\nrestitution, puck sent head-on at the arm at rest (reference: side 0.8468, end 0.9698, mallet 1.0)")
    cases = {
        "side": ((0.0, 0.3), (0.0, 1.0), 1),
        "end": ((0.6, -0.38), (1.0, 0.0), 0),
        "mallet": ((-0.6, 0.0), (-1.0, 0.0), 0),
    }
    for backend in backends:
        for speed in (0.5, 1.0, 2.0, 3.0):
            out = []
            for name, (puck, direction, axis) in cases.items():
                env = tl.make(task, backend=backend)
                hockey = env.unwrapped.task
                vel = np.array(direction) * speed
                env.physics.reset(hockey.make_state(hockey.Q0, (*puck, 0.0), (*vel, 0.0)))
                seen = 0
                for _ in range(200):
                    state = env.physics.step(np.zeros(hockey.n))
                    seen |= state.extra["contacts"]
                    if seen and not state.extra["contacts"]:
                        break
                out.append(f"{name} {-state.extra['puck_vel'][axis] / vel[axis]:.4f}")
            print(f"  {backend:<7} {speed:.1f} m/s: " + "  ".join(out))


def reference_gain_at_50_hz(task: str) -> None:
    """C_max and max |mu| under random alpha for the reference's K_c = 240 and the 1/dt choice."""
    import trikaya_lite as tl

    print("\nK_c at 50 Hz, uniform random alpha, 5 episodes: max(|f|, g) and max |mu|")
    for K_c in (240.0, 100.0, 50.0):
        env = tl.make(task, K_c=K_c)
        rng = np.random.default_rng(0)
        c_max, mu_max = -np.inf, 0.0
        for episode in range(5):
            env.reset(seed=episode)
            while True:
                _, _, terminated, truncated, info = env.step(rng.uniform(-1, 1, env.action_space.shape))
                c_max, mu_max = max(c_max, info["c"]), max(mu_max, float(np.abs(env.controller.mu).max()))
                if terminated or truncated or not np.isfinite(c_max) or mu_max > 1e6:
                    break
            if not np.isfinite(c_max) or mu_max > 1e6:
                break
        product = K_c * env.unwrapped.task.dt
        note = " (diverged: stopped)" if mu_max > 1e6 or not np.isfinite(c_max) else ""
        print(f"  K_c = {K_c:5.0f} (K_c dt = {product:.1f}): C_max {c_max:+.4g}, max |mu| {mu_max:.3g}{note}")


def filled_agent(env, hidden, update_backend: str = "torch", n: int = 2000, critic_hidden=None, **options):
    """A DDPG agent (thesis preset, given sizes; critic_hidden None: the actor's; ``options``: more DDPGConfig
    fields) on ``update_backend`` (``trikaya_lite.fast.accelerate``) whose replay holds n random transitions of env."""
    from trikaya_lite.agents import DDPG
    from trikaya_lite.experiment import preset_config
    from trikaya_lite.fast import accelerate

    config = preset_config(
        "thesis", hidden=hidden, critic_hidden=critic_hidden, warmup=1000, update_backend=update_backend, **options
    )
    agent = accelerate(DDPG.for_env(env, config, seed=0))
    obs, _ = env.reset(seed=0)
    for _ in range(n):
        action = env.action_space.sample()
        next_obs, reward, terminated, truncated, _ = env.step(action)
        agent.store(obs, action, reward, next_obs, terminated)
        obs = env.reset()[0] if terminated or truncated else next_obs
    return agent
