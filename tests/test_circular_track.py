"""The Circular Track task (Table 5.5) on both engines, as a gymnasium environment."""

import warnings

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import trikaya_lite as tl
from trikaya_lite.experiment import evaluate, rollout, train

BACKENDS = ["pymunk", "mujoco"]


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("csm", [True, False])
def test_passes_the_gymnasium_checker_without_warnings(backend, csm):
    env = tl.make("circular_track", backend=backend, csm=csm)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env, skip_render_check=True)
    assert env.action_space.shape == ((1,) if csm else (2,))


def test_backends_agree_over_a_whole_episode():
    """Same seed and actions -> same trajectory in pymunk and MuJoCo within 1e-4."""
    for csm in (True, False):
        envs = [tl.make("circular_track", backend=b, csm=csm) for b in BACKENDS]
        rng = np.random.default_rng(3)
        observations = [env.reset(seed=11)[0] for env in envs]
        worst, steps = np.abs(observations[0] - observations[1]).max(), 0
        while True:
            action = rng.uniform(-1, 1, envs[0].action_space.shape)
            results = [env.step(action) for env in envs]
            worst = max(worst, np.abs(results[0][0] - results[1][0]).max())
            steps += 1
            if results[0][3]:
                break
        assert steps == 1000 and results[1][3]
        assert worst <= 1e-4, f"csm={csm}: backends differ by {worst}"


def test_initial_states_are_feasible_and_seeded():
    env = tl.make("circular_track")
    for seed in range(50):
        obs, info = env.reset(seed=seed)
        x, y, dx, dy = obs
        assert abs(x * x + y * y - 1) < 1e-12 and y >= -0.5
        assert abs(x * dx + y * dy) < 1e-12  # tangent velocity
        assert max(abs(dx), abs(dy)) <= 1.0
        assert -y - 0.5 + 2.0 * (-dy) <= 1e-12  # the viability constraint g + K_g g_dot <= 0 holds
        np.testing.assert_array_equal(obs, env.reset(seed=seed)[0])
    starts = np.array([env.reset(seed=s)[0][:2] for s in range(200)])
    assert starts[:, 1].min() < -0.3 and starts[:, 1].max() > 0.8 and (starts[:, 0] < 0).any()


def test_info_holds_constraints_violations_and_outcomes():
    env = tl.make("circular_track", seed=0)
    _, info = env.reset(seed=0)
    assert set(info) >= {"f", "g", "c", "c_dq", "distance"}
    for step in range(1000):  # noqa: B007 - the last step is checked after the loop
        obs, reward, terminated, truncated, info = env.step([0.0])
        assert not terminated
        assert reward == pytest.approx(np.exp(-info["distance"]))
        assert info["c"] == pytest.approx(max(abs(info["f"][0]), info["g"][0]))
        assert info["distance"] == pytest.approx(np.hypot(obs[0] - 1, obs[1]))
        if truncated:
            break
    assert step == 999 and "time_near_goal" in info
    assert 0.0 <= info["time_near_goal"] <= 4.0


def test_time_near_goal_counts_steps_within_5_cm():
    env = tl.make("circular_track")
    policy = env.task.reference_policies(env)["tracker"]
    records = rollout(env, policy, episodes=3)
    for record in records:
        distances_small = (-np.log(record.rewards) < 0.05).sum() * env.task.dt  # reward = exp(-distance)
        assert record.outcome["time_near_goal"] == pytest.approx(distances_small)
    assert max(r.outcome["time_near_goal"] for r in records) > 1.0  # the tracker gets there and stays


@pytest.mark.parametrize(
    "action, message",
    [
        ([np.nan], "action must be finite"),
        ([np.inf], "action must be finite"),
        ([0.1, 0.2], r"action must have shape \(1,\)"),
        ([[0.1], [0.2]], r"action must have shape \(1,\)"),
    ],
)
def test_bad_actions_raise_value_errors_naming_them(action, message):
    env = tl.make("circular_track", seed=0)
    with pytest.raises(ValueError, match=message):
        env.step(action)


def test_out_of_range_actions_are_clipped():
    a, b = tl.make("circular_track", seed=5), tl.make("circular_track", seed=5)
    for _ in range(20):
        np.testing.assert_array_equal(a.step([7.0])[0], b.step([1.0])[0])
    assert a.step(np.float32(0.3))[0].shape == (4,)  # a scalar is accepted for a 1-D action space


def test_reference_policies_are_ranked_as_they_should_be():
    """The tracker clearly beats random on R and time near the goal; J separates them far less.

    Measured (10 episodes, seed 12345, pymunk): R tracker 792 vs random 443, J 55.3 vs 48.4.
    """
    env = tl.make("circular_track")
    policies = env.task.reference_policies(env)
    assert set(policies) == {"zero", "random", "constant", "tracker"}
    tracker, random = evaluate(env, policies["tracker"], 5), evaluate(env, policies["random"], 5)
    assert tracker.R > 1.4 * random.R
    assert tracker.J > random.J
    assert (tracker.J - random.J) / random.J < (tracker.R - random.R) / random.R


def test_matplotlib_rendering_without_a_display():
    env = tl.make("circular_track", render_mode="rgb_array", seed=0)
    frame = env.render()
    assert frame.shape == (480, 480, 3) and frame.dtype == np.uint8
    assert len(np.unique(frame.reshape(-1, 3), axis=0)) > 5  # track, line, goal and point drawn
    env.step([1.0])
    assert not np.array_equal(frame, env.render())
    env.close()


def test_mujoco_rendering_offscreen_or_falls_back_to_matplotlib():
    env = tl.make("circular_track", backend="mujoco", render_mode="rgb_array", seed=0)
    frame = env.render()
    assert frame.shape == (480, 480, 3) and frame.dtype == np.uint8 and frame.std() > 1.0
    env.close()


def test_render_without_render_mode_returns_none():
    assert tl.make("circular_track", seed=0).render() is None


def test_make_rejects_unknown_names():
    with pytest.raises(ValueError, match="unknown task 'circle'"):
        tl.make("circle")
    with pytest.raises(ValueError, match="backend must be one of"):
        tl.make("circular_track", backend="bullet")


def test_observation_space_contains_every_observation():
    for csm in (True, False):
        env = tl.make("circular_track", csm=csm, seed=0)

        def policy(obs, env=env):
            return np.ones(env.action_space.shape)

        obs, _ = env.reset(seed=1)
        for _ in range(1000):
            obs, *_ = env.step(policy(obs))
            assert env.observation_space.contains(obs)


# The largest |normalised input| over 5 episodes per policy (seed 999), measured with the bounds of
# CircularTrack.normalisation_bounds: CSM on 1.001 for every policy (ATACOM holds the track to ~1e-3);
# CSM off 0.60 (zero), 0.95 (random), 0.28 (tracker), 8.6 (constant push). With the track's own box,
# CSM off gave 3.7, 4.8, 1.0 and 57.
INPUT_RANGE = {"zero": 1.01, "random": 1.01, "tracker": 1.01, "constant": 10.0}


@pytest.mark.parametrize("csm", [True, False])
def test_normalised_inputs_stay_in_a_stated_range_under_the_reference_policies(csm):
    env = tl.make("circular_track", csm=csm)
    low, high = env.observation_low, env.observation_high
    for name, policy in env.task.reference_policies(env).items():
        seen = []
        rollout(env, lambda obs: (seen.append(obs), policy(obs))[1], 5, seed=999)
        z = 2.0 * (np.array(seen) - low) / (high - low) - 1.0
        assert np.abs(z).max() <= INPUT_RANGE[name], (name, np.abs(z).max(axis=0))


# ---------------------------------------------------------------------- issue 19: gymnasium's order, real booleans
def test_stepping_after_the_episode_ended_raises_until_reset():
    """§4: after a termination every step returned the goal reward again; after truncation steps went on.

    gymnasium's OrderEnforcing raises ResetNeeded for a step before reset, and Env.step calls a
    step after terminated/truncated undefined: both are EpisodeOver (a ResetNeeded and a RuntimeError).
    """
    from gymnasium.error import ResetNeeded

    from trikaya_lite.tasks.base import EpisodeOver

    env = tl.make("circular_track", duration=0.02, seed=0)  # a horizon of 5 steps
    for _ in range(4):
        assert env.step([0.0])[3] is False
    assert env.step([0.0])[3] is True  # truncated
    with pytest.raises(EpisodeOver, match="episode ended after 5 steps .*call reset"):
        env.step([0.0])
    env.reset(seed=1)
    env.task.terminated = lambda state: env.steps == 2  # e.g. a goal on Planar Hit
    env.step([0.0])
    assert env.step([0.0])[2] is True
    with pytest.raises(ResetNeeded):
        env.step([0.0])
    with pytest.raises(RuntimeError, match="call reset"):
        env.step([0.0])
    env.reset()
    env.step([0.0])  # allowed again
    with pytest.raises(ResetNeeded, match="before step"):
        tl.make("circular_track").step([0.0])


@pytest.mark.parametrize("csm", ["no", "False", 0, 1, None])
def test_csm_must_be_a_real_boolean(csm):
    """§5: csm="no" was read as True."""
    from trikaya_lite.fast.vector import make_vector

    with pytest.raises(ValueError, match=f"csm must be True or False, got {csm!r}"):
        tl.make("circular_track", csm=csm)
    with pytest.raises(ValueError, match="csm must be True or False"):
        make_vector("circular_track", 2, csm=csm)
    with pytest.raises(ValueError, match="csm must be True or False"):
        train("test", None, csm=csm)
    assert tl.make("circular_track", csm=np.bool_(False)).csm is False


def test_a_none_action_and_a_bad_dt_are_named():
    """§12: step(None) said 'must be finite, got [nan]'; dt=0 raised ZeroDivisionError, dt=nan 'cannot convert'."""
    from trikaya_lite.fast.vector import make_vector

    env = tl.make("circular_track", seed=0)
    with pytest.raises(ValueError, match=r"action must be an array of shape \(1,\), got None"):
        env.step(None)
    for dt in (0, 0.0, -0.01, float("nan"), float("inf"), "0.01"):
        with pytest.raises(ValueError, match=r"dt \(the control period in seconds\) must be a positive finite"):
            tl.make("circular_track", dt=dt)
        with pytest.raises(ValueError, match="dt .* must be a positive finite"):
            make_vector("circular_track", 2, dt=dt)
    venv = make_vector("circular_track", 2)
    venv.reset(seed=0)
    with pytest.raises(ValueError, match=r"actions must be an array of shape \(2, 1\), got None"):
        venv.step(None)
