"""Every task passes Stable-Baselines3's env checker and gymnasium's, on both engines, with CSM on and off.

SB3's ``check_env`` is stricter than gymnasium's: ``terminated`` and ``truncated`` must be Python bools (a
numpy bool is refused) and the reward a Python float. Its checks cover the first steps; the rollout test
also looks at every step of whole episodes, the last one included, where ``terminated`` comes from the task.
"""

import warnings

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gymnasium_check_env

import trikaya_lite as tl
from trikaya_lite.tasks import TASKS

env_checker = pytest.importorskip(
    "stable_baselines3.common.env_checker", reason="stable-baselines3 is not installed (pip install -r environment.txt)"
)

CASES = [(task, backend, csm) for task in sorted(TASKS) for backend in ("pymunk", "mujoco") for csm in (True, False)]


@pytest.mark.parametrize("task, backend, csm", CASES)
def test_sb3_and_gymnasium_checkers_pass(task, backend, csm):
    env = tl.make(task, backend=backend, csm=csm)
    with warnings.catch_warnings():
        warnings.filterwarnings("error", module="stable_baselines3")  # SB3's advice is a failure too
        env_checker.check_env(env, warn=True)
    gymnasium_check_env(tl.make(task, backend=backend, csm=csm), skip_render_check=True)


@pytest.mark.parametrize("task, backend, csm", CASES)
def test_every_step_returns_python_types(task, backend, csm):
    env = tl.make(task, backend=backend, csm=csm)
    rng = np.random.default_rng(0)
    space = env.observation_space
    ends = []
    for episode in range(3):
        obs, _ = env.reset(seed=episode)
        assert obs.dtype == space.dtype and obs.shape == space.shape
        while True:
            obs, reward, terminated, truncated, _ = env.step(rng.uniform(-1, 1, env.action_space.shape))
            assert type(reward) is float and type(terminated) is bool and type(truncated) is bool, (
                type(reward),
                type(terminated),
                type(truncated),
            )
            assert obs.dtype == space.dtype and obs.shape == space.shape
            if terminated or truncated:
                ends.append(terminated)
                break
    assert len(ends) == 3


@pytest.mark.parametrize("task", ["planar_hit", "planar_defend", "iiwa_hit"])
def test_the_physics_rate_envs_pass_sb3s_checker(task):
    """The hockey presets train with ATACOM at the physics rate (docs/learning_hockey.md, section 10): SB3 gets
    those envs in benchmarks/peer_sb3.py, so they must pass its checker too."""
    with warnings.catch_warnings():
        warnings.filterwarnings("error", module="stable_baselines3")
        env_checker.check_env(tl.make(task, atacom_rate="physics"), warn=True)
