"""The ring MDP, the Bellman backup and the planar arm that the notebooks and checkers share; the set-up check."""

from __future__ import annotations

import numpy as np
import pytest

from trikaya_lite.course import budget, examples, setup_check
from trikaya_lite.course.testing import TEST_MODE_VARIABLE


@pytest.mark.parametrize("slip", [0.0, 0.3, 1.0])
def test_the_ring_is_a_proper_mdp(slip):
    ring = examples.ring_mdp(n_states=7, slip=slip)
    assert ring.P.shape == (7, 3, 7) and np.allclose(ring.P.sum(axis=2), 1.0)
    assert np.allclose(np.linalg.norm(ring.positions, axis=1), 1.0) and np.allclose(ring.positions[0], [1, 0])
    assert ring.R.max() <= 1.0 and ring.R.min() > 0.0


def test_the_exact_q_is_the_fixed_point_of_the_backup_for_every_policy():
    ring = examples.ring_mdp(n_states=9, slip=0.2, gamma=0.95)
    for name, policy in examples.ring_policies(ring).items():
        Q = examples.evaluate_policy(ring.P, ring.R, policy, ring.gamma)
        assert np.allclose(examples.bellman_backup(Q, ring.P, ring.R, policy, ring.gamma), Q), name


def test_going_to_the_goal_beats_staying_everywhere():
    ring = examples.ring_mdp()
    policies = examples.ring_policies(ring)
    value = {
        name: examples.evaluate_policy(ring.P, ring.R, pi, ring.gamma)[np.arange(12), pi]
        for name, pi in policies.items()
    }
    assert (value["to goal"] >= value["stay"] - 1e-12).all()
    assert value["to goal"][0] == pytest.approx(1.0 / (1.0 - ring.gamma))  # staying at the goal forever


def test_the_ring_rejects_bad_arguments():
    with pytest.raises(ValueError):
        examples.ring_mdp(n_states=2)
    with pytest.raises(ValueError):
        examples.ring_mdp(slip=1.5)


def test_the_arm_kinematics():
    assert np.allclose(examples.planar_arm_points([0, 0, 0])[-1], [1.3, 0.0])
    assert np.allclose(examples.planar_arm_end_effector([np.pi / 2, 0, 0]), [0.0, 1.3])
    assert np.allclose(examples.planar_arm_end_effector([0, np.pi / 2, -np.pi / 2]), [0.9, 0.4])


def test_finite_differences_are_exact_for_a_linear_map():
    A = np.arange(6.0).reshape(2, 3)
    assert np.allclose(examples.finite_difference_jacobian(lambda q: A @ q, np.ones(3)), A, atol=1e-9)


def test_budget_follows_the_test_mode(monkeypatch):
    monkeypatch.setenv(TEST_MODE_VARIABLE, "1")
    assert budget(test=2, classroom=10) == 2
    monkeypatch.setenv(TEST_MODE_VARIABLE, "0")
    assert budget(test=2, classroom=10) == 10


def test_versions_lists_every_package_without_importing_mujoco():
    found = setup_check.versions()
    assert set(setup_check.PACKAGES) <= set(found) and found["trikaya_lite"] != "missing"


@pytest.mark.slow
def test_compile_kernels_compiles_atacom_and_the_update_and_times_each():
    from trikaya_lite.fast.compiled_update import ddpg_update_kernel
    from trikaya_lite.fast.atacom_kernel import tangent_step, tangent_step_rows
    from trikaya_lite.fast.violations import step_violations, step_violations_rows

    seconds = setup_check.compile_kernels()
    assert len(seconds) == 3 and all(s >= 0.0 for s in seconds.values())
    assert tangent_step.signatures and tangent_step_rows.signatures and ddpg_update_kernel.signatures
    assert step_violations.signatures and step_violations_rows.signatures


def test_an_unknown_mujoco_backend_is_reported_not_raised():
    result = setup_check.mujoco_backends(backends=("no-such-backend",))
    assert result["no-such-backend"] != "works"


def test_task_frames_render_or_explain_every_task():
    frames = setup_check.task_frames(backends=("pymunk",), size=(64, 64))
    from trikaya_lite.tasks import TASKS

    assert {f.task for f in frames} == set(TASKS)
    circle = next(f for f in frames if f.task == "circular_track")
    assert circle.frame.shape == (64, 64, 3) and circle.renderer == "matplotlib"
    broken = setup_check.task_frames(tasks=["no_such_task"], backends=("pymunk",))
    assert broken[0].frame is None and "unknown task" in broken[0].renderer
    assert setup_check.plot_task_frames(frames + broken).axes
