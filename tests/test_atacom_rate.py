"""ATACOM at the physics rate (``atacom_rate="physics"``): alpha held, re-projected at every physics substep.

The reference code (R) runs its ATACOM step inside every 1/240 s sub-step; the thesis's Algorithm 2.1 runs once
per control period and the engine holds that q_ddot for the whole period (a zero-order hold that lets a hard-driven
arm drift off a curved constraint, docs/learning_hockey.md section 2). These tests pin the option's arithmetic and
what it is for; the default ("control") is untouched (benchmarks/arithmetic_fingerprint.py).
"""

from __future__ import annotations

import numpy as np
import pytest

import trikaya_lite
from trikaya_lite import tasks
from trikaya_lite.experiment.evaluate import rollout, rollout_vector
from trikaya_lite.fast.vector import make_vector
from trikaya_lite.tasks.base import held_motion
from trikaya_lite.tasks.physics.pymunk_hockey import arm_path, arm_path_per_substep

HOCKEY = ("planar_hit", "planar_defend", "iiwa_hit")


def test_a_constant_sequence_moves_the_arm_as_the_held_acceleration_bit_for_bit():
    rng = np.random.default_rng(0)
    q, dq, ddq = rng.normal(size=3), rng.normal(size=3), rng.normal(size=3)
    held = arm_path(q, dq, ddq, 0.004, 5)
    per_substep = arm_path_per_substep(q, dq, np.tile(ddq, (5, 1)), 0.004)
    assert np.array_equal(held[0], per_substep[0]) and np.array_equal(held[1], per_substep[1])


@pytest.mark.parametrize("task", HOCKEY)
@pytest.mark.parametrize("backend", ["pymunk", "mujoco"])
def test_the_engine_gets_one_acceleration_per_substep_and_pymunk_follows_them_exactly(task, backend):
    env = trikaya_lite.make(task, backend=backend, atacom_rate="physics", seed=3)
    received = []
    step = env.physics.step
    env.physics.step = lambda ddq: received.append(np.array(ddq)) or step(ddq)
    q, dq = env.state.q.copy(), env.state.dq.copy()
    env.step(np.full(env.action_space.shape, 0.7))
    S, h = env.task.substeps, env.controller.dt
    assert received[0].shape == (S, env.task.n)
    assert not np.array_equal(received[0][0], received[0][-1]), "re-projected at every substep, not held"
    for row in received[0]:
        q, dq = held_motion(q, dq, row, h)
    if backend == "pymunk":  # the kinematic arm moves along the reference motion exactly
        assert np.array_equal(env.state.q, q) and np.array_equal(env.state.dq, dq)
    else:  # MuJoCo's arm tracks it with a PD loop: measured 1e-5 rad at most
        assert np.allclose(env.state.q, q, atol=1e-3)


def test_the_controller_runs_at_the_physics_step_with_the_same_one_step_correction():
    control = tasks.make("planar_hit").controller
    physics = tasks.make("planar_hit", atacom_rate="physics").controller
    S = tasks.make("planar_hit").task.substeps
    assert physics.dt == pytest.approx(control.dt / S)
    assert np.allclose(physics.K_c * physics.dt, control.K_c * control.dt)


@pytest.mark.parametrize("task", HOCKEY)
def test_re_projecting_at_the_physics_rate_keeps_a_bang_bang_policy_on_the_manifold(task):
    """alpha = +-1, redrawn every 10 control steps, 6 start states, whole episodes: the largest g_i of each.

    Measured (pymunk, this commit): at the control rate the zero-order hold lets Planar Defend's and IIWA Hit's
    arm cross a bound (largest g +0.022 and +0.039); at the physics rate every episode of every task stays at
    g <= -0.008 (the trajectories differ, so the episodes are not compared one to one)."""
    worst = {}
    for rate in ("control", "physics"):
        worst[rate] = []
        for s in range(6):
            env = trikaya_lite.make(task, atacom_rate=rate)
            env.reset(seed=100 + s)
            rng, g = np.random.default_rng(s), -np.inf
            for t in range(env.task.horizon):
                if t % 10 == 0:
                    action = np.sign(rng.uniform(-1, 1, env.action_space.shape))
                _, _, terminated, truncated, info = env.step(action)
                g = max(g, float(np.max(info["g"])))
                if terminated or truncated:
                    break
            worst[rate].append(g)
    assert max(worst["physics"]) < 0, worst
    if task != "planar_hit":
        assert max(worst["control"]) > 0, f"the zero-order hold's violation this option exists to remove: {worst}"


@pytest.mark.parametrize("task", ["planar_hit", "iiwa_hit"])
def test_the_vector_env_at_the_physics_rate_gives_the_plain_envs_episodes(task):
    env = trikaya_lite.make(task, atacom_rate="physics")
    venv = make_vector(task, 3, atacom_rate="physics")
    W = np.random.default_rng(1).normal(size=(env.observation_space.shape[0], env.action_space.shape[0])) * 0.3

    def row(obs):
        return np.tanh(obs @ W)

    def rows(obs):  # row by row, so copy k's action is bit for bit the plain env's
        return np.stack([row(o) for o in obs])

    plain, vector = rollout(env, row, 3, seed=5), rollout_vector(venv, rows, seed=5)
    for a, b in zip(plain, vector):
        assert np.array_equal(a.rewards, b.rewards)


def test_bad_rates_and_shapes_are_refused_by_name():
    with pytest.raises(ValueError, match="atacom_rate must be one of .*'fast'"):
        trikaya_lite.make("planar_hit", atacom_rate="fast")
    with pytest.raises(ValueError, match="needs a task with physics substeps; circular_track"):
        trikaya_lite.make("circular_track", atacom_rate="physics")
    env = trikaya_lite.make("planar_hit", seed=0)
    with pytest.raises(ValueError, match="needs 5 rows, got shape \\(4, 3\\)"):
        env.physics.step(np.zeros((4, 3)))


# ---------------------------------------------------------------------------------- the rate in a run's spec
def test_a_run_at_the_physics_rate_says_so_in_run_json_and_a_control_run_stays_as_before(tmp_path):
    from trikaya_lite.experiment import RunSpec, preset_config, train

    config = preset_config("test")
    assert "atacom_rate" not in RunSpec(config, task="planar_hit").to_dict()
    result = train(config, tmp_path / "run", task="planar_hit", atacom_rate="physics", quiet=True)
    assert result.history and "physics" in (tmp_path / "run" / "run.json").read_text()
    with pytest.raises(ValueError, match="holds a different run .*atacom_rate"):
        train(config, tmp_path / "run", task="planar_hit", quiet=True)
    assert train(config, tmp_path / "run", task="planar_hit", atacom_rate="physics", quiet=True).history


def test_lockstep_at_the_physics_rate_gives_each_seeds_plain_run(tmp_path):
    from trikaya_lite.experiment import preset_config, train
    from trikaya_lite.experiment.lockstep import train_lockstep

    config = preset_config("test", update_backend="numpy")
    together = train_lockstep(config, None, [0, 1], task="planar_hit", atacom_rate="physics", quiet=True)
    for seed in (0, 1):
        alone = train(config, None, task="planar_hit", seed=seed, atacom_rate="physics", quiet=True)
        # the numpy update batched over seeds rounds as the single one: tests/test_lockstep.py's LOG_RTOL, LOG_ATOL
        for a, b in zip(together[seed].history, alone.history):
            assert a["env_steps"] == b["env_steps"]
            assert a["J"] == pytest.approx(b["J"], rel=1e-6, abs=1e-6)


def test_a_pipeline_and_a_sweep_take_the_rate_and_refuse_a_task_without_substeps():
    from trikaya_lite.experiment.pipeline import PipelineSpec
    from trikaya_lite.experiment.sweep_spec import SweepSpec

    spec = PipelineSpec(task="planar_hit", preset="test", atacom_rate="physics")
    assert spec.to_dict()["atacom_rate"] == "physics" and "atacom_rate" not in PipelineSpec(task="planar_hit").to_dict()
    with pytest.raises(ValueError, match="needs a task with physics substeps; circular_track"):
        PipelineSpec(task="circular_track", atacom_rate="physics")
    with pytest.raises(ValueError, match="atacom_rate must be one of .*'every_step'"):
        PipelineSpec(task="planar_hit", atacom_rate="every_step")
    sweep = SweepSpec(tasks=["planar_hit"], seeds=[0], out="x", preset="test", atacom_rate="physics")
    assert all(cell.atacom_rate == "physics" for cell in sweep.cells().values())
    assert "atacom_rate" not in SweepSpec(tasks=["planar_hit"], seeds=[0], out="x").to_dict()
