"""The iiwa14 chain: CasADi forward kinematics against MuJoCo, and the damped-least-squares IK."""

import casadi as ca
import mujoco
import numpy as np
import pytest

from trikaya_lite.tasks.iiwa_kinematics import IIWA14, iiwa_forward_kinematics, inverse_kinematics
from trikaya_lite.tasks.physics.mujoco_joints import load_asset

FRAMES = ["elbow", "wrist", "flange", "tip"]


@pytest.fixture(scope="module")
def fk():
    q = ca.SX.sym("q", 7)
    frames = iiwa_forward_kinematics(q)
    return ca.Function("fk", [q], [ca.horzcat(*[frames[name] for name in FRAMES]), frames["R7"]])


def test_casadi_kinematics_match_mujoco_at_random_configurations(fk):
    model = load_asset("iiwa14.xml")
    data = mujoco.MjData(model)
    np.testing.assert_allclose(model.jnt_range[:, 1], IIWA14().q_max)
    rng = np.random.default_rng(0)
    for _ in range(200):
        data.qpos[:] = rng.uniform(-1, 1, 7) * model.jnt_range[:, 1]
        mujoco.mj_kinematics(model, data)
        positions, R7 = (np.asarray(v) for v in fk(data.qpos))
        for column, name in enumerate(FRAMES):
            np.testing.assert_allclose(data.site(name).xpos, positions[:, column], atol=1e-6)
        np.testing.assert_allclose(data.body("link7").xmat.reshape(3, 3), R7, atol=1e-9)


def test_straight_up_pose_has_the_published_heights(fk):
    positions = np.asarray(fk(np.zeros(7))[0])
    np.testing.assert_allclose(
        positions[2],
        [
            0.1575 + 0.2025 + 0.2045 + 0.2155,  # elbow = joint 4
            1.261,
            1.306,
            1.261 + 0.585,
        ],
    )


def test_inverse_kinematics_reaches_the_reference_start_pose(fk):
    """Rod tip at (0.65, 0, 0.1505) in the robot frame, rod pointing down (reference CLIK target)."""
    q = inverse_kinematics([0.65, 0.0, 0.1505])
    positions, R7 = (np.asarray(v) for v in fk(q))
    np.testing.assert_allclose(positions[:, FRAMES.index("tip")], [0.65, 0.0, 0.1505], atol=1e-4)
    np.testing.assert_allclose(R7, np.diag([-1.0, 1.0, -1.0]), atol=1e-4)
    assert (np.abs(q) <= np.asarray(IIWA14().q_max)).all()


def test_inverse_kinematics_reports_an_unreachable_target():
    with pytest.raises(ValueError, match="did not reach"):
        inverse_kinematics([3.0, 0.0, 0.1505], max_iterations=50)
    with pytest.raises(ValueError, match="finite 3-vector"):
        inverse_kinematics([np.nan, 0.0, 0.0])
