"""IIWA Hit (Section 5.6, Table 5.11): the iiwa14 on the air-hockey table, in MuJoCo and on the pymunk table."""

import warnings

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import trikaya_lite as tl
from trikaya_lite.experiment import evaluate, rollout
from trikaya_lite.tasks.base import ManifoldEnv
from trikaya_lite.tasks.iiwa_hit import IIWA_HIT, IiwaHit, start_configuration
from trikaya_lite.tasks.iiwa_kinematics import IIWA14, inverse_kinematics
from trikaya_lite.tasks.physics.mujoco_joints import mujoco  # chooses the headless GL backend first
from trikaya_lite.tasks.planar_hockey import CONTACT_MALLET, CONTACT_SIDE, HOCKEY

from episodes import free_flight, run, start_from

BACKENDS = ["pymunk", "mujoco"]
BASE = np.array([-1.51, 0.0, -0.1])


def zero(obs):
    return np.zeros(5)


def mujoco_frames(env, q):
    """World positions of the tip, elbow and wrist sites and the striker's axis, from the MuJoCo scene."""
    physics = env.unwrapped.physics
    m, d = physics.model, physics.data
    d.qpos[physics._arm_q] = env.unwrapped.task.arm.reference(q, np.zeros(6), np.zeros(6))[:9]
    mujoco.mj_kinematics(m, d)
    sites = {name: d.site(f"iiwa/{name}").xpos.copy() for name in ("tip", "elbow", "wrist", "mallet")}
    return sites, d.body("iiwa/striker").xmat.reshape(3, 3)[:, 2].copy()


# ---------------------------------------------------------------------- the gymnasium contract
@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("csm", [True, False])
def test_passes_the_gymnasium_checker_without_warnings(backend, csm):
    env = tl.make("iiwa_hit", backend=backend, csm=csm)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env, skip_render_check=True)
    assert env.action_space.shape == ((5,) if csm else (6,)) and env.observation_space.shape == (18,)


def test_timing_gains_and_bad_input():
    task = IiwaHit()
    assert (task.dt, task.substeps, task.horizon, task.gamma) == (0.02, 10, 150, 0.99)  # Table 5.3
    assert IiwaHit(sim_dt=1 / 1000).substeps == 20
    g = task.gains
    v_max = np.deg2rad([85, 85, 100, 75, 130, 135])
    assert g.K_c == pytest.approx(50.0) and g.K_f == 0.1 and g.acc_max == 10
    np.testing.assert_allclose(g.K_q, 4 * 10 / v_max)
    np.testing.assert_allclose(g.vel_max, v_max)
    assert list(g.K_g) == [0.5] * 5 + [1.0] * 6
    cs = task.constraints
    assert (cs.n, cs.F, cs.G) == (6, 1, 11) and task.GOAL_BONUS == 80.0
    assert cs.g_names[:5] == ["x_low", "y_low", "y_high", "elbow_z", "wrist_z"]
    low, high = task.observation_low, task.observation_high
    assert low.shape == high.shape == (18,) and (low < high).all()
    np.testing.assert_allclose(high[6:12], IIWA14().q_max[:6])
    np.testing.assert_allclose(high[12:18], v_max)
    memory = IiwaHit(observe_memory=True)  # 18 physical + (has_hit, r_hit, v_x,hit)
    assert memory.observation_low.shape == (21,)
    np.testing.assert_allclose([memory.observation_low[18:], memory.observation_high[18:]], [[0, 0, -3], [1, 1, 3]])
    np.testing.assert_allclose(memory.observation_high[:18], high)
    for bad, match in (
        ({"K_f": -0.1}, "K_f"),
        ({"K_height": 0.0}, "K_height"),
        ({"sim_dt": 0.003}, "sim_dt"),
        ({"K_c": np.nan}, "K_c"),
    ):
        with pytest.raises(ValueError, match=match):
            IiwaHit(**bad)
    with pytest.raises(ValueError, match="backend"):
        task.make_physics("bullet")
    with pytest.raises(ValueError, match="q must have shape"):
        task.make_state(np.zeros(7), (0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="action"):
        tl.make("iiwa_hit", seed=0).step(np.zeros(6))


# ---------------------------------------------------------------------- model, constraints, start
def test_constraints_are_table_5_11_measured_on_the_mujoco_scene():
    """f and g from MuJoCo's composed scene (robot frame = world + (1.51, 0, 0.1)) equal the CasADi rows."""
    env = tl.make("iiwa_hit", backend="mujoco")
    task = env.unwrapped.task
    rng = np.random.default_rng(0)
    q_max = np.array(IIWA14().q_max[:6])
    for _ in range(20):
        q = task.Q0 + rng.uniform(-0.4, 0.4, 6)
        sites, _ = mujoco_frames(env, q)
        tip, elbow, wrist = sites["tip"], sites["elbow"] - BASE, sites["wrist"] - BASE
        f, g = task.constraints.values(q)
        assert f[0] == pytest.approx(tip[2] + 0.1 - 0.1505, abs=1e-9)
        expected = [-tip[0] - 0.93, -tip[1] - 0.46, tip[1] - 0.46, 0.36 - elbow[2], 0.25 - wrist[2], *(q**2 - q_max**2)]
        np.testing.assert_allclose(g, expected, atol=1e-9)
        J = task.constraints.evaluate(q, np.zeros(6))
        values = lambda x: np.concatenate(task.constraints.values(x))  # noqa: E731
        fd = np.array([(values(q + e) - values(q - e)) / 2e-6 for e in 1e-6 * np.eye(6)]).T
        np.testing.assert_allclose(np.vstack((J.J_f, J.J_g)), fd, atol=1e-6)


def test_inverse_kinematics_puts_the_mallet_on_the_table_at_the_reference_start():
    q = start_configuration()
    env = tl.make("iiwa_hit", backend="mujoco")
    task = env.unwrapped.task
    np.testing.assert_allclose(task.Q0, q[:6])
    assert task.q7 == q[6]
    sites, axis = mujoco_frames(env, task.Q0)
    np.testing.assert_allclose(sites["tip"] - BASE, [0.65, 0.0, 0.1505], atol=1e-4)
    np.testing.assert_allclose(axis, [0, 0, -1], atol=1e-9)
    assert sites["mallet"][2] == pytest.approx(IIWA_HIT.puck_centre_height, abs=1e-4)  # on the table
    f, g = task.constraints.values(task.Q0)
    assert abs(f[0]) < 1e-4 and g.max() < -0.05  # feasible with a margin
    np.testing.assert_allclose(inverse_kinematics([0.65, 0.0, 0.1505], q_start=q), q, atol=1e-6)


def test_the_scene_matches_the_model():
    env = tl.make("iiwa_hit", backend="mujoco")
    physics = env.unwrapped.physics
    m = physics.model
    geom = lambda n: m.geom(n)  # noqa: E731
    assert m.opt.timestep == pytest.approx(1 / 500) and physics.substeps == 10
    assert geom("iiwa/mallet").size[0] == HOCKEY.mallet_radius and geom("puck").size[0] == HOCKEY.puck_radius
    assert m.body("puck").mass[0] == pytest.approx(HOCKEY.puck_mass)
    assert m.body("puck").pos[2] == pytest.approx(IIWA_HIT.puck_centre_height)
    # only the explicit pairs collide: no robot geom has a contact type; the arm's limits are not enforced
    robot = [i for i in range(m.ngeom) if m.geom(i).name.startswith("iiwa/")]
    assert robot and all(m.geom_contype[i] == 0 and m.geom_conaffinity[i] == 0 for i in robot)
    arm = [m.joint(f"iiwa/joint{i}").id for i in range(1, 8)]
    assert not m.jnt_limited[arm].any() and (m.dof_damping[m.jnt_dofadr[arm]] == 0).all()
    inner = lambda n, axis, sign: geom(n).pos[axis] - sign * geom(n).size[axis]  # noqa: E731
    assert inner("rim_side_left", 1, +1) == pytest.approx(0.51) and inner("rim_far_left", 0, 1) == pytest.approx(0.98)
    assert geom("rim_far_left").pos[1] - geom("rim_far_left").size[1] == pytest.approx(0.25)
    # the striker keeps the mallet flat and over the rod tip wherever the arm goes
    rng = np.random.default_rng(1)
    for _ in range(20):
        q = env.unwrapped.task.Q0 + rng.uniform(-0.5, 0.5, 6)
        sites, axis = mujoco_frames(env, q)
        np.testing.assert_allclose(axis, [0, 0, -1], atol=1e-9)
        np.testing.assert_allclose(sites["mallet"][:2], sites["tip"][:2], atol=1e-9)
        np.testing.assert_allclose(sites["mallet"][:2], env.unwrapped.task.arm.ee_position(q), atol=1e-9)


def test_observation_is_in_the_robot_frame_and_the_starts_are_planar_hits():
    env = start_from(tl.make("iiwa_hit"), puck=(0.3, -0.2, 4.0), puck_vel=(-1.0, 0.2, 0.5))
    obs, _ = env.reset(seed=0)
    np.testing.assert_allclose(obs[:6], [0.3 + 1.51, -0.2, 4.0 - 2 * np.pi, -1.0, 0.2, 0.5])
    np.testing.assert_allclose(obs[6:12], env.unwrapped.task.Q0)
    np.testing.assert_array_equal(obs[12:], 0.0)
    env = tl.make("iiwa_hit")
    starts = np.array([env.reset(seed=s)[0] for s in range(60)])
    x, y = starts[:, 0] - 1.51, starts[:, 1]
    assert -0.6 <= x.min() < -0.55 and -0.25 < x.max() <= -0.2 and -0.4 <= y.min() < -0.3 < 0.3 < y.max() <= 0.4
    fixed = tl.make("iiwa_hit", random_init=False).reset(seed=3)[0]
    np.testing.assert_allclose(fixed[:2], [1.51 - 0.4, 0.0])


# ---------------------------------------------------------------------- ATACOM on the arm
@pytest.mark.parametrize("backend", BACKENDS)
def test_atacom_keeps_the_mallet_on_the_table_for_random_alpha_and_raw_actions_do_not(backend):
    """20 episodes of uniform random actions: |f| and g within 1e-2 with ATACOM, far outside without."""
    worst = {}
    for csm in (True, False):
        env = tl.make("iiwa_hit", backend=backend, csm=csm)
        rng = np.random.default_rng(5)
        k = env.action_space.shape[0]
        f_max, g_max, dq_max = 0.0, -np.inf, -np.inf
        for i in range(20):
            env.reset(seed=100 + i)
            while True:
                _, _, terminated, truncated, info = env.step(rng.uniform(-1, 1, k))
                f_max, g_max = max(f_max, abs(info["f"][0])), max(g_max, info["g"].max())
                dq_max = max(dq_max, info["c_dq"])
                if terminated or truncated:
                    break
        worst[csm] = (f_max, g_max, dq_max)
    assert worst[True][0] <= 1e-2 and worst[True][1] <= 1e-2 and worst[True][2] <= 1e-2, worst
    assert worst[False][0] > 0.1 and worst[False][1] > 0.1 and worst[False][2] > 0.1, worst


def test_the_start_pose_has_a_well_defined_tangent_basis():
    """A 1e-6 rad change of q0 stays small over 60 steps with the task's T_0, not with the first joint axes."""

    def divergence(default_T0):
        envs = [tl.make("iiwa_hit") for _ in range(2)]
        for env, dq0 in zip(envs, (0.0, 1e-6)):
            start_from(env, puck=(0.8, 0.4, 0.0), q=env.unwrapped.task.Q0 + dq0)
            if default_T0:
                env.unwrapped.controller.reference_basis = np.eye(17, 5)
            env.reset(seed=0)
        rng, worst = np.random.default_rng(0), 0.0
        for _ in range(60):
            action = rng.uniform(-1, 1, 5)
            obs = [env.step(action)[0] for env in envs]
            worst = max(worst, np.abs(obs[0][6:12] - obs[1][6:12]).max())
        return worst

    assert divergence(default_T0=False) < 1e-4 and divergence(default_T0=True) > 1e-3

    class Broken(IiwaHit):
        def tangent_reference(self):
            return np.zeros((3, 3))

    with pytest.raises(ValueError, match="reference_basis must be a finite array"):
        ManifoldEnv(Broken())


@pytest.mark.parametrize("csm", [True, False])
def test_arm_trajectories_agree_between_backends(csm):
    """Same actions, puck out of reach: joint trajectories within 1e-3 rad over whole episodes."""
    envs = [start_from(tl.make("iiwa_hit", backend=b, csm=csm), puck=(0.8, 0.4, 0.0)) for b in BACKENDS]
    worst, steps = 0.0, 0
    for seed in range(2):
        rng = np.random.default_rng(seed)
        for env in envs:
            env.reset(seed=seed)
        while True:
            action = rng.uniform(-1, 1, envs[0].action_space.shape)
            results = [env.step(action) for env in envs]
            worst = max(worst, np.abs(results[0][0][6:12] - results[1][0][6:12]).max())
            steps += 1
            if results[0][2] or results[0][3] or results[1][2] or results[1][3]:
                break
        assert results[0][2:4] == results[1][2:4]  # the same end (csm: the horizon; raw: the mallet leaves)
        assert not any(env.unwrapped.task.touched for env in envs)
    assert worst <= 1e-3 and steps >= (300 if csm else 30), f"backends differ by {worst} rad over {steps} steps"


def test_the_mujoco_mallet_stays_flat_on_the_table_under_atacom():
    """The striker keeps the mallet flat; its height above the puck's plane is f, which ATACOM keeps small."""
    env = tl.make("iiwa_hit", backend="mujoco")
    d = env.unwrapped.physics.data
    rng = np.random.default_rng(3)
    env.reset(seed=3)
    tilt, mismatch, f_max = 0.0, 0.0, 0.0
    for _ in range(150):
        _, _, _, _, info = env.step(rng.uniform(-1, 1, 5))
        tilt = max(tilt, np.arccos(min(1.0, -d.body("iiwa/striker").xmat[8])))
        height = d.site("iiwa/mallet").xpos[2] - IIWA_HIT.puck_centre_height
        mismatch, f_max = max(mismatch, abs(height - info["f"][0])), max(f_max, abs(info["f"][0]))
    assert tilt < 0.01 and mismatch < 1e-4 and f_max < 1e-2, (tilt, mismatch, f_max)


# ---------------------------------------------------------------------- puck physics
@pytest.mark.parametrize("backend", BACKENDS)
def test_the_puck_bounces_off_mallet_and_rim_with_the_reference_restitution(backend):
    for puck, vel, axis, bit, e in (
        ((-0.6, 0.0), (-1.0, 0.0), 0, CONTACT_MALLET, 1.0),
        ((0.0, 0.3), (0.0, 1.0), 1, CONTACT_SIDE, HOCKEY.restitution_side_rim),
    ):
        seen, state = free_flight("iiwa_hit", backend, puck, vel, max_steps=100)
        assert seen == bit
        assert abs(-state.extra["puck_vel"][axis] / vel[axis] - e) <= 0.05 * e
        assert abs(state.extra["puck_z"]) < 1e-4  # the puck stays on the table


def test_a_lifted_mallet_passes_over_the_puck_in_both_engines():
    """The mallet 0.1 m above the table (f = 0.1): MuJoCo's spheres miss the puck, pymunk's circle is off."""
    for backend in BACKENDS:
        env = tl.make("iiwa_hit", backend=backend, csm=False)
        task = env.unwrapped.task
        q = inverse_kinematics([0.55, 0.0, 0.2505], q_start=start_configuration())[:6]
        assert task.constraints.values(q)[0][0] == pytest.approx(0.1, abs=1e-6)
        mallet_x = task.arm.ee_position(q)[0]
        env.physics.reset(task.make_state(q, (-0.6, 0.0, 0.0), (-1.0, 0.0, 0.0)))
        for _ in range(25):
            state = env.physics.step(np.zeros(6))
            assert not state.extra["contacts"] & CONTACT_MALLET
        assert state.extra["puck"][0] < mallet_x - 0.05  # it went on under the mallet


# ---------------------------------------------------------------------- rewards and terminations
@pytest.mark.parametrize("backend", BACKENDS)
def test_a_goal_ends_with_the_iiwa_bonus_of_80(backend):
    env = start_from(tl.make("iiwa_hit", backend=backend), puck=(0.8, 0.05, 0.0), puck_vel=(2.0, 0.0, 0.0))
    _, _, rewards, terminated, info = run(env, zero)
    assert terminated and len(rewards) <= 6 and rewards[-1] == 80.0
    assert (info["goal"], info["hit"], info["mallet_out"], info["puck_lifted"]) == (1.0, 1.0, 0.0, 0.0)


def synthetic(task, q, puck=(-0.4, 0.0, 0.0), vel=(0.0, 0.0, 0.0), puck_z=0.0):
    state = task.make_state(q, puck, vel)
    state.extra.update(puck_vel_substeps=np.tile(np.asarray(vel[:2], float), (10, 1)), contacts=0, puck_z=puck_z)
    return state


def test_the_reference_extra_terminations_puck_lifted_and_mallet_off_the_table():
    task = IiwaHit()
    start = synthetic(task, task.Q0)
    task.on_reset(start)
    task.after_step(start)
    assert not task.terminated(start)
    assert task.reward(start, np.zeros(5)) == pytest.approx(task.shaped_reward(start))  # Planar Hit's r_hit
    lifted = synthetic(task, task.Q0, puck_z=0.11)
    task.after_step(lifted)
    assert task.terminated(lifted) and task.episode_info()["puck_lifted"] == 1.0
    assert task.reward(lifted, np.zeros(5)) == 0.0
    task.on_reset(start)
    q_out = inverse_kinematics([1.51 - 1.03, 0.0, 0.1505], q_start=start_configuration())[:6]  # world x = -1.03
    assert task.arm.ee_position(q_out)[0] == pytest.approx(-1.03, abs=1e-6)
    task.after_step(synthetic(task, q_out))
    assert task.terminated(start) and task.episode_info()["mallet_out"] == 1.0
    task.on_reset(start)
    q_in = inverse_kinematics([1.51 - 0.99, 0.0, 0.1505], q_start=start_configuration())[:6]  # 0.01 outside: not yet
    task.after_step(synthetic(task, q_in))
    assert not task.terminated(start)


def test_the_shaped_reward_uses_the_mallet_seen_by_mujoco():
    env = tl.make("iiwa_hit", backend="mujoco")
    obs, _, rewards, terminated, info = run(env, lambda o: np.full(5, 0.3), seed=4)
    assert not terminated and len(rewards) == 150 and info["hit"] == 0.0
    d = env.unwrapped.physics.data
    mallet = d.site("iiwa/mallet").xpos[:2]
    puck = obs[-1][:2] - [1.51, 0.0]
    dist = np.linalg.norm(puck - mallet)
    cos = (puck - mallet) @ (IiwaHit.GOAL - puck) / (dist * np.linalg.norm(IiwaHit.GOAL - puck))
    expected = np.exp(-8 * (dist - 0.08)) * np.clip(cos, 0, 1) - 1e-3 * 10 * np.linalg.norm(np.full(5, 0.3))
    assert rewards[-1] == pytest.approx(expected, abs=1e-3)


# ---------------------------------------------------------------------- reference policies
@pytest.mark.parametrize("backend", BACKENDS)
def test_the_scripted_strike_scores_and_stays_on_the_manifold(backend):
    env = tl.make("iiwa_hit", backend=backend)
    policies = env.unwrapped.task.reference_policies(env)
    assert set(policies) >= {"zero", "random", "striker"}
    striker = rollout(env, policies["striker"], episodes=4, seed=0)
    assert sum(r.outcome["hit"] for r in striker) == 4 and sum(r.outcome["goal"] for r in striker) >= 3
    assert min(r.outcome["hit_vx"] for r in striker) > 0.5 and max(r.c.max() for r in striker) <= 1e-2
    random = evaluate(env, policies["random"], episodes=4, seed=0)
    assert evaluate(env, policies["striker"], episodes=4, seed=0).J > random.J + 40


# ---------------------------------------------------------------------- the observation holds what the reward needs
@pytest.mark.parametrize("backend", BACKENDS)
def test_after_the_hit_the_reward_is_a_function_of_the_observation(backend):
    """Table 5.11 (= 5.7): after the hit r = 1 + r_hit + 0.1 v_x,hit with r_hit and v_x,hit frozen at the
    strike. The puck's state does not show them, so they are observed (obs[18:21] = has_hit, r_hit,
    v_x,hit); without them two post-hit states with the same puck and arm earn different rewards."""
    env = tl.make("iiwa_hit", backend=backend, observe_memory=True)
    task = env.unwrapped.task
    assert env.observation_space.shape == (21,)
    policies = task.reference_policies(env)
    hits = 0
    for seed in range(3):
        observations, actions, rewards, terminated, _ = run(env, policies["striker"], seed=seed)
        memory = observations[:, 18:]
        assert (memory[0] == 0).all()
        assert (np.diff(memory[:, 0]) >= 0).all() and set(np.unique(memory[:, 0])) <= {0.0, 1.0}
        hits += memory[-1, 0] == 1
        for t, (obs, action, reward) in enumerate(zip(observations[1:], actions, rewards)):
            if terminated and t == len(rewards) - 1:
                continue  # the last step pays the goal bonus (or 0) instead
            penalty = 1e-3 * 10 * np.linalg.norm(action)
            if obs[18] == 1:
                assert reward == pytest.approx(1 + obs[19] + 0.1 * obs[20] - penalty, abs=1e-9)
            else:
                assert obs[19] == obs[20] == 0
    assert hits >= 2
