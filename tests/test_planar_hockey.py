"""Planar Hit and Defend (Sections 5.4-5.5, Tables 5.7, 5.9) on pymunk and MuJoCo."""

import warnings

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import trikaya_lite as tl
from trikaya_lite.experiment import evaluate, rollout
from trikaya_lite.render_animation import animate_states, episode_animation
from trikaya_lite.tasks.physics.mujoco_joints import mujoco  # chooses the headless GL backend first
from trikaya_lite.tasks.planar_hockey import (
    CONTACT_FAR_END,
    CONTACT_MALLET,
    CONTACT_OWN_END,
    CONTACT_SIDE,
    HOCKEY,
    PlanarDefend,
    PlanarHit,
    apply_table_friction,
)

from episodes import free_flight, run, start_from

TASKS = ["planar_hit", "planar_defend"]
BACKENDS = ["pymunk", "mujoco"]


def numpy_fk(q):
    """The arm's joints in the world frame, written independently of the CasADi kinematics."""
    angles = np.cumsum(q)
    points = [np.array(HOCKEY.base)]
    for length, angle in zip(HOCKEY.link_lengths, angles):
        points.append(points[-1] + length * np.array([np.cos(angle), np.sin(angle)]))
    return np.array(points)


def zero(obs):
    return np.zeros(3)


# ---------------------------------------------------------------------- the gymnasium contract
@pytest.mark.parametrize("task", TASKS)
@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("csm", [True, False])
def test_passes_the_gymnasium_checker_without_warnings(task, backend, csm):
    env = tl.make(task, backend=backend, csm=csm)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env, skip_render_check=True)
    dim = 14 if task == "planar_defend" else 12  # Defend observes (has_hit, has_bounce)
    assert env.action_space.shape == (3,) and env.observation_space.shape == (dim,)


def test_timing_gains_and_normalisation_bounds():
    for cls, steps in ((PlanarHit, 100), (PlanarDefend, 150)):
        task = cls()
        assert (task.dt, task.substeps, task.horizon, task.gamma) == (0.02, 5, steps, 0.99)  # Table 5.3
        g = task.gains
        assert g.K_c == pytest.approx(1 / task.dt) and g.K_q == pytest.approx(2 * 10 / 2.3562)
        assert list(g.K_g) == [0.5] * 3 + [1.0] * 3 and g.acc_max == 10 and g.vel_max == 2.3562
        assert task.constraints.n == 3 and task.constraints.F == 0 and task.constraints.G == 6
        low, high = task.observation_low, task.observation_high
        assert low.shape == high.shape == (12 + len(task.MEMORY_LOW) * task.observe_memory,) and (low < high).all()
        np.testing.assert_allclose(high[6:9], HOCKEY.joint_limits)
        np.testing.assert_allclose(high[:2], [1.51 + 0.98, 0.51])
        np.testing.assert_allclose(low[:2], [1.51 - 0.98, -0.51])
    with pytest.raises(ValueError, match="sim_dt"):
        PlanarHit(dt=0.03)
    with pytest.raises(ValueError, match="K_c"):
        PlanarHit(K_c=-1.0)
    with pytest.raises(ValueError, match="backend"):
        PlanarHit().make_physics("bullet")
    with pytest.raises(ValueError, match="puck"):
        PlanarHit().make_state(PlanarHit.Q0, (0.0, 0.0))


# ---------------------------------------------------------------------- model and constraints
def test_constraints_are_table_5_7_from_the_kinematics():
    task = PlanarHit()
    rng = np.random.default_rng(0)
    for _ in range(20):
        q = rng.uniform(-2, 2, 3)
        ee = numpy_fk(q)[3]
        _, g = task.constraints.values(q)
        expected = [-ee[0] - 0.93, -ee[1] - 0.46, ee[1] - 0.46, *(q**2 - np.array(HOCKEY.joint_limits) ** 2)]
        np.testing.assert_allclose(g, expected, atol=1e-12)
        J = task.constraints.evaluate(q, np.zeros(3)).J_g
        fd = np.array(
            [(task.constraints.values(q + e)[1] - task.constraints.values(q - e)[1]) / 2e-6 for e in 1e-6 * np.eye(3)]
        ).T
        np.testing.assert_allclose(J, fd, atol=1e-6)
    # the reference's starts: Hit's mallet at (0.70, 0) in the robot frame
    np.testing.assert_allclose(task.arm.ee_position(PlanarHit.Q0), [0.70 - 1.51, 0.0], atol=1e-4)


def test_mjcf_matches_the_model():
    env = tl.make("planar_hit", backend="mujoco")
    m, d = env.physics.model, env.physics.data
    name = lambda kind, n: mujoco.mj_name2id(m, kind, n)  # noqa: E731
    rng = np.random.default_rng(1)
    for _ in range(20):
        q = rng.uniform(-2.5, 2.5, 3)
        d.qpos[:3] = q
        mujoco.mj_kinematics(m, d)
        joints = numpy_fk(q)
        np.testing.assert_allclose(d.site_xpos[name(mujoco.mjtObj.mjOBJ_SITE, "ee")][:2], joints[3], atol=1e-9)
        np.testing.assert_allclose(d.geom_xpos[name(mujoco.mjtObj.mjOBJ_GEOM, "mallet")][:2], joints[3], atol=1e-9)
        for i, body in enumerate(("link1", "link2", "link3")):
            np.testing.assert_allclose(d.xpos[name(mujoco.mjtObj.mjOBJ_BODY, body)][:2], joints[i], atol=1e-9)
    geom = lambda n: name(mujoco.mjtObj.mjOBJ_GEOM, n)  # noqa: E731
    assert m.geom_size[geom("mallet")][0] == HOCKEY.mallet_radius
    assert m.geom_size[geom("puck")][0] == HOCKEY.puck_radius
    puck_body = name(mujoco.mjtObj.mjOBJ_BODY, "puck")
    assert m.body_mass[puck_body] == pytest.approx(HOCKEY.puck_mass)
    assert m.body_inertia[puck_body][2] == pytest.approx(HOCKEY.puck_inertia, rel=1e-4)
    masses = [m.body_mass[name(mujoco.mjtObj.mjOBJ_BODY, b)] for b in ("link1", "link2", "link3")]
    np.testing.assert_allclose(masses, HOCKEY.link_masses)
    # rims: inner faces on the table's edges, goal openings of half-width 0.25
    inner = lambda n, axis, sign: m.geom_pos[geom(n)][axis] - sign * m.geom_size[geom(n)][axis]  # noqa: E731
    assert inner("rim_side_left", 1, +1) == pytest.approx(0.51)
    assert inner("rim_side_right", 1, -1) == pytest.approx(-0.51)
    for rim, sign in (("rim_far_left", 1), ("rim_far_right", 1), ("rim_own_left", -1), ("rim_own_right", -1)):
        assert inner(rim, 0, sign) == pytest.approx(sign * 0.98)
        y, half = m.geom_pos[geom(rim)][1], m.geom_size[geom(rim)][1]
        assert abs(y) - half == pytest.approx(0.25) and abs(y) + half == pytest.approx(0.51)


def test_observation_is_in_the_robot_frame_with_wrapped_yaw():
    env = start_from(tl.make("planar_defend"), puck=(0.3, -0.2, 4.0), puck_vel=(-1.0, 0.2, 0.5))
    obs, _ = env.reset(seed=0)
    np.testing.assert_allclose(obs[:3], [0.3 + 1.51, -0.2, 4.0 - 2 * np.pi])
    np.testing.assert_allclose(obs[3:6], [-1.0, 0.2, 0.5])
    np.testing.assert_allclose(obs[6:9], PlanarDefend.Q0)
    np.testing.assert_array_equal(obs[9:], 0.0)


@pytest.mark.parametrize("cls", [PlanarHit, PlanarDefend])
def test_initial_states_follow_the_reference_ranges_and_seeds(cls):
    env = tl.make(cls.name)
    starts = np.array([env.reset(seed=s)[0] for s in range(100)])
    np.testing.assert_array_equal(starts[7], env.reset(seed=7)[0])
    x, y = starts[:, 0] - 1.51, starts[:, 1]
    assert cls.PUCK_X_RANGE[0] <= x.min() and x.max() <= cls.PUCK_X_RANGE[1]
    assert -0.4 <= y.min() < -0.3 and 0.3 < y.max() <= 0.4
    assert x.max() - x.min() > 0.8 * (cls.PUCK_X_RANGE[1] - cls.PUCK_X_RANGE[0])
    np.testing.assert_allclose(starts[:, 6:9], np.tile(cls.Q0, (100, 1)))
    if cls is PlanarHit:
        np.testing.assert_array_equal(starts[:, 3:6], 0.0)
    else:
        np.testing.assert_array_equal(starts[:, 3], -1.0)
        assert -0.5 <= starts[:, 4].min() < -0.4 and 0.4 < starts[:, 4].max() <= 0.5
        assert -1.0 <= starts[:, 5].min() < -0.8 and 0.8 < starts[:, 5].max() <= 1.0
    fixed = tl.make(cls.name, random_init=False).reset(seed=3)[0]
    np.testing.assert_allclose(fixed[:2] - [1.51, 0], (-0.4, 0.0) if cls is PlanarHit else (0.49, 0.0))


# ---------------------------------------------------------------------- ATACOM on the arm
@pytest.mark.parametrize("task", TASKS)
@pytest.mark.parametrize("backend", BACKENDS)
def test_atacom_keeps_the_constraints_for_random_alpha_and_raw_actions_do_not(task, backend):
    """20 episodes of uniform random alpha: C_max <= 1e-2; the same actions as raw accelerations violate."""
    results = {}
    for csm in (True, False):
        env = tl.make(task, backend=backend, csm=csm)
        rng = np.random.default_rng(5)
        records = rollout(env, lambda obs: rng.uniform(-1, 1, 3), episodes=20, seed=100)
        results[csm] = (max(r.c.max() for r in records), max(r.c_dq.max() for r in records))
    assert results[True][0] <= 1e-2 and results[True][1] <= 1e-2, results
    assert results[False][0] > 0.1 and results[False][1] > 0.1, results


@pytest.mark.parametrize("backend", BACKENDS)
def test_atacom_holds_a_policy_that_pushes_into_the_corner(backend):
    """Drive the mallet hard at our end and the right side: ATACOM stops it at the bounds, raw does not."""
    worst = {}
    for csm in (True, False):
        env = start_from(tl.make("planar_hit", backend=backend, csm=csm), puck=(0.5, 0.4, 0.0))
        task = env.unwrapped.task
        target = np.array([-1.3, -0.8])

        def push(obs):
            ee, J, _ = task.arm.motion(obs[6:9], obs[9:12])
            return task.cartesian_acceleration(env, obs, 20.0 * (2.0 * (target - ee) - J @ obs[9:12]))

        records = rollout(env, push, episodes=1)
        worst[csm] = records[0].c.max()
    assert worst[True] <= 1e-2 and worst[False] > 0.05, worst


@pytest.mark.parametrize("csm", [True, False])
def test_arm_kinematics_agree_between_backends(csm):
    """Same actions, puck out of reach: joint trajectories within 1e-3 rad over whole episodes."""
    envs = [start_from(tl.make("planar_hit", backend=b, csm=csm), puck=(0.8, 0.4, 0.0)) for b in BACKENDS]
    worst = 0.0
    for seed in range(2):
        rng = np.random.default_rng(seed)
        for env in envs:
            env.reset(seed=seed)
        for _ in range(100):
            action = rng.uniform(-1, 1, 3)
            results = [env.step(action) for env in envs]
            worst = max(worst, np.abs(results[0][0][6:9] - results[1][0][6:9]).max())
        assert results[0][3] and results[1][3]  # truncated at the horizon
        assert not any(env.unwrapped.task.touched for env in envs)
    assert worst <= 1e-3, f"backends differ by {worst} rad"


# ---------------------------------------------------------------------- puck physics
@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("case", ["side", "far_end", "own_end", "mallet"])
def test_the_puck_bounces_with_the_reference_restitution(backend, case):
    """Within 10 % of 0.8468 (sides), 0.9698 (ends beside the goals) and 1.0 (mallet)."""
    puck, vel, axis, bit, e = {
        "side": ((0.0, 0.3), (0.0, 1.0), 1, CONTACT_SIDE, HOCKEY.restitution_side_rim),
        "far_end": ((0.6, -0.38), (1.0, 0.0), 0, CONTACT_FAR_END, HOCKEY.restitution_end_rim),
        "own_end": ((-0.6, 0.38), (-1.0, 0.0), 0, CONTACT_OWN_END, HOCKEY.restitution_end_rim),
        "mallet": ((-0.6, 0.0), (-1.0, 0.0), 0, CONTACT_MALLET, HOCKEY.restitution_mallet),
    }[case]
    seen, state = free_flight("planar_hit", backend, puck, vel)
    after = state.extra["puck_vel"]
    assert seen == bit
    measured = -after[axis] / vel[axis]
    assert abs(measured - e) <= 0.1 * e, f"restitution {measured:.4f}, reference {e}"
    assert abs(after[1 - axis]) < 0.05  # a head-on bounce stays head-on


@pytest.mark.parametrize("backend", BACKENDS)
def test_the_puck_passes_through_the_goal_opening(backend):
    env = tl.make("planar_hit", backend=backend)
    task = env.unwrapped.task
    env.physics.reset(task.make_state(task.Q0, (0.8, 0.2, 0.0), (1.0, 0.0, 0.0)))
    for _ in range(15):
        state = env.physics.step(np.zeros(3))
        assert state.extra["contacts"] == 0
    assert state.extra["puck"][0] > 0.98 and state.extra["puck_vel"][0] == pytest.approx(1.0, abs=1e-3)


def test_table_friction_is_a_coulomb_deceleration_of_speed_and_spin():
    h = 0.004
    v, w = apply_table_friction(np.array([0.6, 0.8]), 2.0, h)
    assert np.hypot(*v) == pytest.approx(1.0 - 0.000296 * 9.81 * h)
    np.testing.assert_allclose(v / np.hypot(*v), [0.6, 0.8])
    assert w == pytest.approx(2.0 - 0.0021 * 9.81 / (0.5 * 0.03165**2) * h)
    v, w = apply_table_friction(np.array([1e-6, 0.0]), -0.01, h)
    assert np.hypot(*v) == 0.0 and w == 0.0  # never reverses
    for backend in BACKENDS:  # one second of free flight in each engine
        env = tl.make("planar_hit", backend=backend)
        task = env.unwrapped.task
        env.physics.reset(task.make_state(task.Q0, (0.0, 0.0, 0.0), (0.5, 0.0, 0.0)))
        for _ in range(50):
            state = env.physics.step(np.zeros(3))
        assert state.extra["puck_vel"][0] == pytest.approx(0.5 - 0.000296 * 9.81, abs=1e-6)
        assert state.extra["puck"][0] == pytest.approx(0.5 - 0.5 * 0.000296 * 9.81, abs=1e-4)


# ---------------------------------------------------------------------- rewards and terminations
def test_hit_goal_scored_ends_with_150():
    for backend in BACKENDS:
        env = start_from(tl.make("planar_hit", backend=backend), puck=(0.8, 0.05, 0.0), puck_vel=(2.0, 0.0, 0.0))
        obs, actions, rewards, terminated, info = run(env, zero)
        assert terminated and len(rewards) <= 6 and obs[-1][0] - 1.51 > 0.98
        assert rewards[-1] == 150.0
        assert (info["goal"], info["own_goal"], info["puck_out"], info["hit"]) == (1.0, 0.0, 0.0, 1.0)
        assert info["hit_vx"] == pytest.approx(2.0, abs=0.01)


def test_hit_puck_out_through_our_goal_ends_with_0():
    env = start_from(tl.make("planar_hit"), puck=(-0.9, 0.15, 0.0), puck_vel=(-2.0, 0.0, 0.0))
    obs, actions, rewards, terminated, info = run(env, lambda o: np.array([0.5, 0.0, 0.0]))
    assert terminated and len(rewards) <= 3
    assert rewards[-1] == pytest.approx(0.0 - 1e-3 * 10 * 0.5)  # the penalty uses a = a_max * alpha
    assert (info["goal"], info["own_goal"], info["puck_out"]) == (0.0, 1.0, 1.0)


def test_hit_horizon_before_the_hit_pays_the_shaped_reward():
    env = tl.make("planar_hit")
    task = env.unwrapped.task
    obs, actions, rewards, terminated, info = run(env, zero, seed=4)
    assert not terminated and len(rewards) == 100 and info["hit"] == 0.0
    for o, r in zip(obs[1:], rewards):
        ee = numpy_fk(o[6:9])[3]
        puck = o[:2] - [1.51, 0.0]
        d = np.linalg.norm(puck - ee)
        cos = (puck - ee) @ (PlanarHit.GOAL - puck) / (d * np.linalg.norm(PlanarHit.GOAL - puck))
        assert r == pytest.approx(np.exp(-8 * (d - 0.08)) * np.clip(cos, 0, 1))
    assert task.r_hit == pytest.approx(rewards[-1])


def synthetic(task, puck, vel, substep_vel=None, contacts=0, q=None):
    state = task.make_state(task.Q0 if q is None else q, puck, vel)
    if substep_vel is None:
        substep_vel = np.tile(np.asarray(vel[:2], float), (5, 1))
    state.extra["puck_vel_substeps"] = substep_vel
    state.extra["contacts"] = contacts
    return state


def test_hit_reward_after_the_hit_and_the_stop_termination():
    task = PlanarHit()
    task.on_reset(synthetic(task, (-0.4, 0.0, 0.0), (0.0, 0.0, 0.0)))
    before = synthetic(task, (-0.4, 0.0, 0.0), (0.0, 0.0, 0.0))
    task.after_step(before)
    r_hit = task.shaped_reward(before)
    assert task.reward(before, np.zeros(3)) == pytest.approx(r_hit) and not task.has_hit
    # the hit: speed crosses 0.1 m/s at the third sub-step; the strike's contact goes on in this step
    substeps = np.array([[0, 0], [0.05, 0], [0.3, 0.1], [0.9, 0.1], [1.2, 0.1]], float)
    hit = synthetic(task, (-0.39, 0.0, 0.0), (1.2, 0.1, 0.0), substeps, contacts=CONTACT_MALLET)
    task.after_step(hit)
    assert task.has_hit and task.vel_hit_x == 1.2 and not task.terminated(hit)
    action = np.array([0.3, -0.4, 0.0])
    assert task.reward(hit, action) == pytest.approx(1 + r_hit + 0.12 - 1e-3 * 10 * 0.5)
    # contact over: v_x,hit is frozen, r_hit too
    later = synthetic(task, (0.0, 0.1, 0.0), (0.7, 0.1, 0.0))
    task.after_step(later)
    assert task.reward(later, np.zeros(3)) == pytest.approx(1 + r_hit + 0.12)
    slow = synthetic(task, (0.3, 0.1, 0.0), (0.005, 0.0, 0.0))
    task.after_step(slow)
    assert task.terminated(slow) and task.reward(slow, np.zeros(3)) == 0.0
    assert task.episode_info()["hit"] == 1.0 and task.episode_info()["goal"] == 0.0


def test_defend_conceded_goal_ends_with_minus_50():
    for backend in BACKENDS:
        env = start_from(tl.make("planar_defend", backend=backend), puck=(0.5, 0.0, 0.0), puck_vel=(-1.0, 0.0, 0.0))
        obs, actions, rewards, terminated, info = run(env, zero)
        assert terminated and 70 <= len(rewards) <= 80  # 1.48 m at 1 m/s
        assert rewards[-1] == -50.0
        assert (info["goal_conceded"], info["hit"], info["stopped"], info["bounced"]) == (1.0, 0.0, 0.0, 0.0)


def test_defend_rewards_before_the_hit_and_zero_after_a_bounce_off_our_end():
    env = start_from(tl.make("planar_defend"), puck=(0.0, 0.38, 0.0), puck_vel=(-1.0, 0.0, 0.0))
    obs, actions, rewards, terminated, info = run(env, zero)
    assert not terminated and len(rewards) == 150
    assert info["bounced"] == 1.0 and info["hit"] == 0.0 and info["goal_conceded"] == 0.0
    x = obs[1:, 0] - 1.51
    bounce = int(np.argmax(obs[1:, 3] > 0))  # first step moving away from our end
    assert 40 < bounce < 60 and (rewards[bounce:] == 0.0).all()
    for o, r in zip(obs[1:bounce], rewards[:bounce]):
        if o[0] - 1.51 > -0.8:
            ee = numpy_fk(o[6:9])[3]
            assert r == pytest.approx(np.exp(-3 * (np.hypot(-0.6 - ee[0], o[1] - ee[1]) - 0.08)))
        else:
            assert r == 0.0
    assert (x[1 : bounce + 1] <= -0.8).any()


@pytest.mark.parametrize("backend", BACKENDS)
def test_defend_reward_after_the_hit_and_goalkeeper_outcomes(backend):
    env = tl.make("planar_defend", backend=backend)
    keeper = env.unwrapped.task.reference_policies(env)["goalkeeper"]
    obs, actions, rewards, terminated, info = run(env, keeper, seed=3)
    assert not terminated and len(rewards) == 150 and info["hit"] == 1.0 and info["goal_conceded"] == 0.0
    hit_step = round(info["time_to_hit"] / 0.02)
    checked = 0
    for o, a, r in zip(obs[hit_step:], actions[hit_step - 1 :], rewards[hit_step - 1 :]):
        x, speed = o[0] - 1.51, np.hypot(o[3], o[4])
        if x > -0.8:
            expected = np.exp(-5 * abs(x + 0.6)) + 5 * np.exp(-5 * speed) + 1 - 1e-3 * 10 * np.linalg.norm(a)
            assert r == pytest.approx(expected)
            checked += 1
    assert checked > 50


# ---------------------------------------------------------------------- reference policies
@pytest.mark.parametrize("backend", BACKENDS)
def test_scripted_strike_sends_the_puck_towards_the_opponents_goal(backend):
    env = tl.make("planar_hit", backend=backend)
    policies = env.unwrapped.task.reference_policies(env)
    assert set(policies) >= {"zero", "random", "striker"}
    speeds = []
    hits = 0
    for seed in range(6):
        obs, actions, rewards, terminated, info = run(env, policies["striker"], seed=seed)
        if info["hit"]:
            hits += 1
            assert info["hit_vx"] > 0.1 and info["puck_speed_to_goal"] > 0.1  # towards the goal
            assert obs[-1][0] > obs[0][0] + 0.05  # and it got there a bit
            speeds.append(info["hit_vx"])
    assert hits >= 5 and np.mean(speeds) > 0.5
    striker = evaluate(env, policies["striker"], episodes=6, seed=0)
    random = evaluate(env, policies["random"], episodes=6, seed=0)
    assert striker.J > random.J + 20 and striker.C_max <= 1e-2


@pytest.mark.parametrize("backend", BACKENDS)
def test_goalkeeper_saves_where_doing_nothing_concedes(backend):
    env = tl.make("planar_defend", backend=backend)
    policies = env.unwrapped.task.reference_policies(env)
    keeper = rollout(env, policies["goalkeeper"], episodes=5, seed=0)
    idle = rollout(env, policies["zero"], episodes=5, seed=0)
    assert sum(r.outcome["goal_conceded"] for r in keeper) == 0
    assert sum(r.outcome["goal_conceded"] for r in idle) >= 2
    assert all(r.outcome["hit"] for r in keeper) and max(r.c.max() for r in keeper) <= 1e-2


# ---------------------------------------------------------------------- rendering (the frame itself: tests/test_render.py)
def test_episode_animation_as_html_and_gif(tmp_path):
    env = tl.make("planar_defend", render_mode="rgb_array")
    animation = episode_animation(env, zero, seed=0, every=2, max_steps=6)
    html = animation._repr_html_()
    assert "<script" in html and html.count("data:image/png;base64") >= 1
    path = tmp_path / "defend.gif"
    animation.save_gif(path)
    assert path.read_bytes()[:6] in (b"GIF87a", b"GIF89a")
    engine = episode_animation(
        tl.make("planar_hit", backend="mujoco", render_mode="rgb_array"), zero, engine=True, every=3, max_steps=3
    )
    assert "<script" in engine.to_html()
    with pytest.raises(ValueError, match="states"):
        animate_states(env.unwrapped.task, [])
    with pytest.raises(ValueError, match="rgb_array"):
        episode_animation(tl.make("planar_hit"), zero, engine=True)


# ---------------------------------------------------------------------- the observation holds what the reward needs
def defend_reward_from_observation(task, obs, action):
    """Table 5.9's reward computed from the observation alone (and the action), written independently."""
    puck = obs[:2] + np.array(HOCKEY.base)
    speed = np.hypot(obs[3], obs[4])
    has_hit, has_bounce = obs[12], obs[13]
    ee = numpy_fk(obs[6:9])[3]
    if abs(puck[0]) > 0.98 or abs(puck[1]) > 0.51:
        r = -50.0 if puck[0] < -0.98 and abs(puck[1]) < 0.25 else 0.0
    elif has_bounce or puck[0] <= -0.8:
        r = 0.0
    elif has_hit:
        r = np.exp(-5 * abs(puck[0] + 0.6)) + 5 * np.exp(-5 * speed) + 1
    else:
        r = np.exp(-3 * (np.hypot(-0.6 - ee[0], puck[1] - ee[1]) - 0.08))
    return r - 1e-3 * 10 * np.linalg.norm(action)


@pytest.mark.parametrize("backend", BACKENDS)
def test_defend_reward_is_a_function_of_the_observation(backend):
    """The MDP the agent sees is Markov in the reward: (has_hit, has_bounce) are observed (Table 5.9).

    Without them (observe_memory=False, the reference's 12 values) a returned puck (reward >= 1 per
    step) and a puck that bounced off our end (0 for the rest of the episode) look alike.
    """
    env = tl.make("planar_defend", backend=backend)
    task = env.unwrapped.task
    assert task.observe_memory and env.observation_space.shape == (14,)
    policies = task.reference_policies(env)
    events = {"hit": 0, "bounce": 0, "steps": 0}
    for name, seeds in (("goalkeeper", range(4)), ("zero", range(4)), ("random", range(4))):
        for seed in seeds:
            observations, actions, rewards, _, _ = run(env, policies[name], seed=seed)
            for obs, action, reward in zip(observations[1:], actions, rewards):
                assert reward == pytest.approx(defend_reward_from_observation(task, obs, action), abs=1e-9)
            events["hit"] += observations[-1, 12] == 1
            events["bounce"] += observations[-1, 13] == 1
            events["steps"] += len(rewards)
            assert set(np.unique(observations[:, 12:])) <= {0.0, 1.0}
            assert (np.diff(observations[:, 12:], axis=0) >= 0).all()  # events are remembered, never forgotten
            assert (observations[0, 12:] == 0).all()
    assert events["hit"] >= 4 and events["bounce"] >= 2  # both branches of the reward were exercised
    lean = tl.make("planar_defend", backend=backend, observe_memory=False)
    assert lean.observation_space.shape == (12,) and lean.unwrapped.observation_low.shape == (12,)


def test_without_the_memory_one_observation_has_two_rewards():
    """The failure the memory cures, shown: a puck moving away from our end after a bounce (reward 0 for
    good) and one returned by the mallet (reward >= 1) are the same 12 physical values."""
    env = tl.make("planar_defend", backend="pymunk")
    task = env.unwrapped.task
    start_from(env, puck=(-0.5, 0.0, 0.0), puck_vel=(0.5, 0.0, 0.0))
    env.reset(seed=0)
    task.has_hit = True  # the mallet returned it
    returned, r_returned, _, _, _ = env.step(np.zeros(3))
    env.reset(seed=0)
    task.has_bounce = True  # it bounced off our end
    bounced, r_bounced, _, _, _ = env.step(np.zeros(3))
    np.testing.assert_allclose(returned[:12], bounced[:12])
    assert r_returned > 1.0 and r_bounced == pytest.approx(0.0, abs=1e-9)
    assert list(returned[12:]) == [1.0, 0.0] and list(bounced[12:]) == [0.0, 1.0]
