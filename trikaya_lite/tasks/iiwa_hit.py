"""IIWA Hit: the 7-DoF KUKA iiwa14 strikes the puck on the air-hockey table (thesis Section 5.6, Table 5.11).

The table, the puck, the rewards, the hit detection and the outcome measures are Planar Hit's
(:class:`~trikaya_lite.tasks.planar_hockey.PlanarHit`, subclassed here); what changes is the arm,
its constraints, the goal bonus (80, the reference's IIWA value) and two extra terminations.

Frames. The world frame is the table's (as for the planar tasks): origin at the table's centre on
its surface (z = 0), x towards the opponent's goal. The robot's base frame is the world frame
shifted to (-1.51, 0, -0.1) (reference §1d), axes aligned; the kinematics (``iiwa_kinematics``)
live in the robot frame, as the reference's pinocchio model does. So the table surface is at
z = 0.1 in the robot frame, and the reference's heights are robot-frame heights: the rod tip (the
universal joint) at 0.1505, the elbow at or above 0.36, the wrist at or above 0.25. The table
bounds are on the mallet's centre in the world frame, as in the planar tasks.

Joints. ATACOM controls joints 1-6, q = (q1..q6), as the reference (``isolated_joint_7``):

    f   = z_tip - 0.1505                  = 0    mallet on the table               (K_f 0.1)
    g1  = -x_tip,w - (0.98 - 0.05)       <= 0    mallet inside our end             (K_g 0.5)
    g2  = -y_tip,w - (0.51 - 0.05)       <= 0    mallet inside the right side      (K_g 0.5)
    g3  =  y_tip,w - (0.51 - 0.05)       <= 0    mallet inside the left side       (K_g 0.5)
    g4  = -z_elbow + 0.36                <= 0    elbow (joint 4) above 0.36        (K_g 0.5)
    g5  = -z_wrist + 0.25                <= 0    wrist (joint 7) above 0.25        (K_g 0.5)
    g6..11 = q_i^2 - q_max,i^2           <= 0    joint position limits             (K_g 1)
    |q_dot_i| <= v_max,i                         by truncation (g12..17), K_q = 4 a_max / v_max

α has dimension 6 - 1 = 5. Joint 7 is held at its start value q7_0 (from the inverse kinematics):
the rod tip does not depend on q7 (joint 7 turns the rod about its own axis), so f and g do not
either. The reference instead sets q7 each step so that link 7's y axis stays horizontal; that rule
is singular when the rod points straight down (the reference falls back to an arbitrary value),
which is exactly the start pose, so here q7 stays put and the universal joint does the work. The
mallet hangs from the rod tip on a universal joint (two hinges) whose angles are set from the arm's
pose (:func:`~trikaya_lite.tasks.iiwa_kinematics.striker_angles`) so that the mallet stays flat on
the table for every rod direction that points downwards.

Gains: K_c = 1/dt = 50, not the reference's 240 (which went with a 1/240 s slack step; at 50 Hz
K_c dt = 4.8 and the explicit-Euler slack diverges, measured in docs/iiwa_hit.md). ATACOM's tangent
basis is oriented by the task's own T_0 (:meth:`IiwaHit.tangent_reference`): the default, the first
five joint axes, is singular at the start pose.

Start (reference §1d): the rod tip at (0.65, 0, 0.1505) in the robot frame with link 7 at
diag(-1, 1, -1) (rod straight down), by damped least squares; the puck as in Planar Hit.
Observation (18): puck x, y, yaw (robot frame), puck vx, vy, omega, q1..6, q_dot1..6; with
``observe_memory=True`` then the reward's memory (has_hit, r_hit, v_x,hit), which the after-the-hit reward
depends on (off by default: measured, it made DDPG learn worse here; docs/learning_hockey_iiwa.md).
Episode 3 s, control at 50 Hz, physics at 1/500 s (Table 5.3; 1/1000 s also allowed).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import casadi as ca
import numpy as np

from ..constraints import CompiledFunction, ConstraintSet, RowwiseFunction
from .base import AtacomGains, ManifoldEnv, Physics, State
from .iiwa_kinematics import IIWA14, iiwa_forward_kinematics, inverse_kinematics, striker_angles, striker_rotation
from .hockey_table import HOCKEY, HockeyModel
from .planar_hockey import MalletPosition, PlanarHit

__all__ = ["IiwaHitModel", "IIWA_HIT", "IiwaHit", "iiwa_hit_kinematics", "iiwa_hit_constraints", "start_configuration"]


@dataclass(frozen=True)
class IiwaHitModel:
    """The iiwa14 on the air-hockey table (reference facts §1d); heights in the robot frame."""

    base: tuple[float, float, float] = (-1.51, 0.0, -0.1)  # robot base in the world (table) frame
    universal_height: float = 0.1505  # rod tip = universal joint, robot frame (table surface at 0.1)
    start_tip: tuple[float, float, float] = (0.65, 0.0, 0.1505)  # robot frame
    start_rotation: tuple = ((-1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, -1.0))  # rod straight down
    elbow_min: float = 0.36  # z of joint 4 (link_4), robot frame
    wrist_min: float = 0.25  # z of joint 7 (link_7), robot frame
    puck_thickness: float = 0.0049  # puck.urdf
    mallet_mass: float = 0.1  # the striker body below the universal joint (kg)
    lift_limit: float = 0.1  # extra termination: the puck more than 0.1 off the table
    outside_margin: float = 0.02  # extra termination: the mallet more than 0.02 outside the table

    @property
    def table_height(self) -> float:
        """The table surface in the robot frame (world z = 0)."""
        return -self.base[2]

    @property
    def puck_centre_height(self) -> float:
        """Height of the puck's centre above the table (half its thickness)."""
        return 0.5 * self.puck_thickness

    @property
    def mallet_drop(self) -> float:
        """From the universal joint down the mallet's axis to its contact sphere's centre (at the puck's height)."""
        return self.universal_height - self.table_height - self.puck_centre_height


IIWA_HIT = IiwaHitModel()


# ---------------------------------------------------------------------- kinematics and constraints, written once
def iiwa_hit_kinematics(q7: float, model: IiwaHitModel = IIWA_HIT, robot: IIWA14 = IIWA14()):
    """CasADi expressions of the frames of Table 5.11 in q = (q1..q6), with joint 7 held at ``q7``.

    Returns (q, frames): ``frames`` holds the robot-frame positions of ``tip``, ``elbow``, ``wrist``,
    ``shoulder`` (joint 2), ``joint6``; the world-frame ``tip_world``; the universal-joint angles
    ``u`` that keep the mallet flat and the mallet's ``heading`` (the angle of its x axis about the
    world's z, whose rate is the mallet's spin).
    """
    q = ca.SX.sym("q", 6)
    frames = iiwa_forward_kinematics(ca.vertcat(q, float(q7)), robot)
    u = striker_angles(frames["R7"])
    R_mallet = striker_rotation(frames["R7"], u)
    out = {
        name: frames[key]
        for name, key in (
            ("tip", "tip"),
            ("elbow", "elbow"),
            ("wrist", "wrist"),
            ("shoulder", "joint2"),
            ("joint6", "joint6"),
        )
    }
    out["tip_world"] = frames["tip"] + ca.DM(model.base)
    out["u"] = u
    out["heading"] = ca.atan2(R_mallet[1, 0], R_mallet[0, 0])
    return q, out


def iiwa_hit_constraints(
    q7: float, hockey: HockeyModel = HOCKEY, model: IiwaHitModel = IIWA_HIT, robot: IIWA14 = IIWA14()
) -> ConstraintSet:
    """The equality f and the inequalities g1..g11 of Table 5.11 from the CasADi kinematics.

    f keeps the rod tip (the universal joint) at the reference's height 0.1505 (robot frame), which
    puts the flat mallet on the table; g1..g3 keep the mallet's centre one mallet radius inside our
    end and the sides (world frame); g4, g5 keep the elbow above 0.36 and the wrist above 0.25
    (robot frame, the reference's pinocchio frames link_4 and link_7); g6..g11 are the joint limits
    of joints 1-6. The velocity limits g12..g17 are enforced by truncation, not as rows.
    """
    q, frames = iiwa_hit_kinematics(q7, model, robot)
    tip, world = frames["tip"], frames["tip_world"]
    r = hockey.mallet_radius
    f = [tip[2] - model.universal_height]
    g = [
        -world[0] - (hockey.x_end - r),
        -world[1] - (hockey.y_side - r),
        world[1] - (hockey.y_side - r),
        -frames["elbow"][2] + model.elbow_min,
        -frames["wrist"][2] + model.wrist_min,
    ]
    g += [q[i] ** 2 - robot.q_max[i] ** 2 for i in range(6)]
    return ConstraintSet(
        q,
        f=f,
        g=g,
        f_names=["tip_height"],
        g_names=["x_low", "y_low", "y_high", "elbow_z", "wrist_z"] + [f"q{i + 1}_limit" for i in range(6)],
    )


@lru_cache(maxsize=4)
def _start(model: IiwaHitModel, robot: IIWA14) -> tuple:
    return tuple(inverse_kinematics(model.start_tip, np.array(model.start_rotation), robot=robot))


def start_configuration(model: IiwaHitModel = IIWA_HIT, robot: IIWA14 = IIWA14()) -> np.ndarray:
    """The 7 joint angles of the start pose (reference §1d): rod tip at (0.65, 0, 0.1505), rod down.

    Damped least squares on the 6-D pose error (``iiwa_kinematics.inverse_kinematics``), solved to
    1e-9 and cached.
    """
    return np.array(_start(model, robot))


class _IiwaArm(MalletPosition):
    """Compiled CasADi functions of the arm for the hot path (engines, rewards, scripted policies)."""

    def __init__(self, q7: float, model: IiwaHitModel, robot: IIWA14):
        q, fr = iiwa_hit_kinematics(q7, model, robot)
        dq, ddq = ca.SX.sym("dq", 6), ca.SX.sym("ddq", 6)
        tip = fr["tip_world"]
        J = ca.jacobian(tip, q)
        base = ca.DM(model.base)
        points = ca.horzcat(
            base, fr["shoulder"] + base, fr["elbow"] + base, fr["joint6"] + base, fr["wrist"] + base, tip
        )
        self._compile_ee("iiwa_ee", q, tip[:2])
        self.ee_motion = CompiledFunction(
            "iiwa_ee_motion", ca.vertcat(q, dq), ca.vertcat(tip, ca.vec(J.T), ca.jtimes(J @ dq, q, dq))
        )
        self.points = CompiledFunction("iiwa_points", q, ca.vec(points))
        # (x, y, heading, height error f) of the mallet at K states [K, 6]: [K, 4], for the planar engine
        self.mallet_poses = RowwiseFunction(
            "iiwa_mallet_pose", q, ca.vertcat(tip[:2], fr["heading"], fr["tip"][2] - model.universal_height)
        )
        u = fr["u"]
        J_u = ca.jacobian(u, q)
        zero = ca.SX.zeros(1)
        self.dof_reference = CompiledFunction(
            "iiwa_dof_reference",
            ca.vertcat(q, dq, ddq),
            ca.vertcat(q, float(q7), u, dq, zero, J_u @ dq, ddq, zero, J_u @ ddq + ca.jtimes(J_u @ dq, q, dq)),
        )

    def motion(self, q, dq) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(p, J (2x6), J_dot q_dot) of the mallet's (x, y) at (q, q_dot), world frame."""
        p, J, Jdq = self.motion3(q, dq)
        return p[:2], J[:2], Jdq[:2]

    def motion3(self, q, dq) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(p, J (3x6), J_dot q_dot) of the rod tip at (q, q_dot), world frame."""
        out = self.ee_motion.at(q, dq)
        return out[:3].copy(), out[3:21].reshape(3, 6).copy(), out[21:].copy()

    def joint_positions(self, q) -> np.ndarray:
        """(6, 3) world positions: base, shoulder (joint 2), elbow (joint 4), joint 6, wrist (joint 7), rod tip."""
        self.points.input[:] = q
        return self.points().reshape(6, 3).copy()

    def reference(self, q, dq, ddq) -> np.ndarray:
        """Positions, velocities and accelerations (27 values) of the 9 DoFs of the arm in MuJoCo.

        Joints 1-6 as given, joint 7 at rest at q7_0, and the universal joint at the angles u(q) that
        keep the mallet flat, with u_dot = J_u q_dot and u_ddot = J_u q_ddot + J_u_dot q_dot.
        Returns a view on the output buffer, overwritten by the next call.
        """
        return self.dof_reference.at(q, dq, ddq)


# ---------------------------------------------------------------------- the task
class IiwaHit(PlanarHit):
    """IIWA Hit (Section 5.6, Table 5.11): the iiwa14 strikes the resting puck into the opponent's goal.

    Parameters (beyond :class:`~trikaya_lite.tasks.planar_hockey.PlanarHockey`'s)
    ----------
    sim_dt : physics step, 1/500 s (Table 5.3; 1/1000 s also allowed).
    duration : 3 s (Table 5.3). K_f : gain of the on-table equality (0.1, reference).
    K_height : gain of the elbow and wrist heights (0.5, the reference's Cartesian gain).
    K_c : error correction, default 1/dt = 50: the reference's 240 went with its 1/240 s slack step
        (K_c dt = 1); at dt = 0.02 it gives K_c dt = 4.8 and the explicit-Euler slack diverges
        (measured, docs/iiwa_hit.md).

    Rewards, hit detection and outcome measures are Planar Hit's (Table 5.7 = Table 5.11's reward),
    with the reference's IIWA goal bonus of 80. Terminations: Planar Hit's (the puck leaves the
    table; after the hit, the puck slower than 0.01 m/s) plus the reference's two IIWA ones: the puck
    more than 0.1 m off the table, or the mallet more than 0.02 m outside the table's bounds.
    """

    name = "iiwa_hit"
    dim_observation = 18  # the physical part; + 3 (has_hit, r_hit, v_x,hit) with observe_memory
    GOAL_BONUS = 80.0
    # Off by default although the after-the-hit reward depends on r_hit and v_x,hit: measured at the
    # classroom budget (3 seeds each, docs/learning_hockey_iiwa.md) DDPG learned worse with them
    # (final J 24.0 / 16.9 / 8.5) than without (58.2 / 52.3 / 26.4).
    OBSERVE_MEMORY = False
    iiwa: IiwaHitModel = IIWA_HIT
    robot: IIWA14 = IIWA14()

    def __init__(
        self,
        dt: float = 1 / 50,
        sim_dt: float = 1 / 500,
        duration: float = 3.0,
        K_f: float = 0.1,
        K_height: float = 0.5,
        **config,
    ):
        for name, value in (("K_f", K_f), ("K_height", K_height)):
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a positive number, got {value!r}")
        self.K_f, self.K_height = float(K_f), float(K_height)
        super().__init__(dt=dt, sim_dt=sim_dt, duration=duration, **config)

    def _build_arm(self, acc_max: float, K_c: float, K_cart: float, K_joint: float) -> None:
        """Constraints (Table 5.11), gains (reference §1d), compiled kinematics and normalisation bounds."""
        robot, m = self.robot, self.model
        q_start = start_configuration(self.iiwa, robot)
        self.q7 = float(q_start[6])
        self.Q0 = q_start[:6].copy()
        self.constraints = iiwa_hit_constraints(self.q7, m, self.iiwa, robot)
        v_max = np.array(robot.v_max[:6])
        self.gains = AtacomGains(
            K_f=self.K_f,
            K_g=[K_cart] * 3 + [self.K_height] * 2 + [K_joint] * 6,
            K_c=K_c,
            K_q=4.0 * acc_max / v_max,
            acc_max=acc_max,
            vel_max=v_max,
        )
        self.arm = _IiwaArm(self.q7, self.iiwa, robot)
        limits = np.array(robot.q_max[:6])
        x0 = -m.base[0]
        self.observation_low = np.concatenate(
            (
                [
                    x0 - m.x_end,
                    -m.y_side,
                    -np.pi,
                    -self.PUCK_SPEED_BOUND,
                    -self.PUCK_SPEED_BOUND,
                    -self.PUCK_SPIN_BOUND,
                ],
                -limits,
                -v_max,
            )
        )
        self.observation_high = np.concatenate(
            (
                [x0 + m.x_end, m.y_side, np.pi, self.PUCK_SPEED_BOUND, self.PUCK_SPEED_BOUND, self.PUCK_SPIN_BOUND],
                limits,
                v_max,
            )
        )

    def tangent_reference(self) -> np.ndarray:
        """T_0 orienting ATACOM's tangent basis: the joint axes, made tangent to f at the start pose.

        The controller's default T_0, joints 1-5, fails here: at the start (rod straight down) the
        tip's height depends on joints 2 and 4 only, so J_f lies in the span of those axes and the
        Procrustes alignment of Eq. 3.23's basis with them is singular (smallest singular value 0):
        alpha's directions are then arbitrary at every reset, and a 1e-6 rad change of q0 changed
        q after one step by 2e-3 rad. Here T_0 is the joint axes without the one J_f leans on most
        (joint 2), projected on the tangent space of f at q0 and orthonormalised in joint order
        (Gram-Schmidt): alpha = (joint 1, joint 3, joints 2+4 along the table, joint 5, joint 6) at
        the start, with zero slack components. Measured: the same 1e-6 change moves q by at
        most 5e-6 rad over an episode.
        """
        cs = self.constraints
        n, G = cs.n, cs.G
        J_f = cs.evaluate(self.Q0, np.zeros(n)).J_f[0]
        j = J_f / np.linalg.norm(J_f)
        drop = int(np.argmax(np.abs(j)))
        axes = np.eye(n)[:, [i for i in range(n) if i != drop]]
        Q, R = np.linalg.qr((np.eye(n) - np.outer(j, j)) @ axes)
        T_0 = np.zeros((n + G, n - 1))
        T_0[:n] = Q * np.sign(np.diag(R))
        return T_0

    def physical_observation_limits(self, csm: bool) -> tuple[np.ndarray, np.ndarray]:
        """Worst-case bounds of every physical observation an episode can produce.

        As for the planar arm: joint speeds within v_max (1 % for MuJoCo's tracking) with ATACOM and
        within a_max T without; the mallet is at most the whole chain (offsets + rod) from any joint
        axis, so its speed is at most that reach times the sum of the joint speeds; a restitution-1
        strike sends the puck off at most at twice the mallet's speed plus its own.
        """
        m, robot = self.model, self.robot
        T = self.horizon * self.dt
        acc = float(np.max(self.gains.acc_max))
        v_max = np.array(robot.v_max[:6])
        dq_max = v_max * 1.01 if csm else np.full(6, acc * T)
        reach = sum(robot.offsets) + robot.rod
        puck_speed = 2.0 * reach * float(dq_max.sum()) + 2.0
        spin = 4.0 * m.friction_mallet * puck_speed / m.puck_radius
        beyond = puck_speed * self.dt
        q_max = np.abs(self.Q0) + dq_max * T
        x0 = -m.base[0]
        low = np.concatenate(
            ([x0 - m.x_end - beyond, -m.y_side - beyond, -np.pi, -puck_speed, -puck_speed, -spin], -q_max, -dq_max)
        )
        high = np.concatenate(
            ([x0 + m.x_end + beyond, m.y_side + beyond, np.pi, puck_speed, puck_speed, spin], q_max, dq_max)
        )
        return low, high

    # ------------------------------------------------------------------ terminations and outcomes
    def _reset_bookkeeping(self) -> None:
        super()._reset_bookkeeping()
        self.puck_lifted = False
        self.mallet_out = False

    def after_step(self, state: State) -> None:
        """Planar Hit's bookkeeping, plus the reference's IIWA terminations (puck lifted, mallet off the table)."""
        super().after_step(state)
        m = self.model
        self.puck_lifted = abs(float(state.extra.get("puck_z", 0.0))) > self.iiwa.lift_limit
        mallet = self.arm.ee_position(state.q)
        margin = self.iiwa.outside_margin
        self.mallet_out = abs(mallet[0]) - m.x_end > margin or abs(mallet[1]) - m.y_side > margin
        self.absorbing = self.absorbing or self.puck_lifted or self.mallet_out

    def episode_info(self) -> dict:
        """Planar Hit's outcome measures plus ``puck_lifted`` and ``mallet_out`` (the IIWA terminations)."""
        return {**super().episode_info(), "puck_lifted": float(self.puck_lifted), "mallet_out": float(self.mallet_out)}

    # ------------------------------------------------------------------ K copies at once
    COUNTERS = {**PlanarHit.COUNTERS, "puck_lifted": bool, "mallet_out": bool}

    def count_batch(self, counters: dict[str, np.ndarray], state: State) -> None:
        """:meth:`after_step` of K copies."""
        super().count_batch(counters, state)
        m, c = self.model, counters
        puck_z = state.extra.get("puck_z")
        c["puck_lifted"] = np.zeros(state.q.shape[0], bool) if puck_z is None else np.abs(puck_z) > self.iiwa.lift_limit
        mallet = self.arm.ee_positions(state.q)
        margin = self.iiwa.outside_margin
        c["mallet_out"] = (np.abs(mallet[:, 0]) - m.x_end > margin) | (np.abs(mallet[:, 1]) - m.y_side > margin)
        c["absorbing"] = c["absorbing"] | c["puck_lifted"] | c["mallet_out"]

    def episode_info_of(self, counters: dict[str, np.ndarray], k=()) -> dict:
        return {
            **super().episode_info_of(counters, k),
            "puck_lifted": float(counters["puck_lifted"][k]),
            "mallet_out": float(counters["mallet_out"][k]),
        }

    # ------------------------------------------------------------------ engines
    def pymunk_physics(self) -> Physics:
        from .physics.pymunk_iiwa import PymunkIiwa

        return PymunkIiwa(self.model, self.dt, self.substeps, self.arm)

    def mujoco_physics(self) -> Physics:
        from .physics.mujoco_iiwa import MujocoIiwa

        return MujocoIiwa(self.model, self.iiwa, self.robot, self.dt, self.sim_dt, self.arm)

    # ------------------------------------------------------------------ drawing
    def view_left(self) -> float:
        """The top-down drawing (the fallback for Fig. 5.1(d), arm projected) starts behind the iiwa's base."""
        return float(self.iiwa.base[0]) - 0.15

    def draw_arm(self, ax, state: State) -> None:
        """The arm projected on the table (base, shoulder, elbow, joint 6, wrist, rod tip) and the mallet."""
        from matplotlib.patches import Circle

        points = self.arm.joint_positions(state.q)
        ax.add_patch(Circle(points[0, :2], 0.1, color="#455a64", zorder=3))
        ax.plot(points[:5, 0], points[:5, 1], color="#ef6c00", lw=9, solid_capstyle="round", zorder=3, alpha=0.8)
        ax.plot(points[4:, 0], points[4:, 1], color="#424242", lw=3, zorder=4)
        ax.plot(points[1:5, 0], points[1:5, 1], "o", color="#263238", ms=5, zorder=4)
        ax.add_patch(Circle(points[5, :2], self.model.mallet_radius, color="tab:red", zorder=5))

    # ------------------------------------------------------------------ scripted control helpers
    def cartesian_acceleration(
        self, env: ManifoldEnv, obs: np.ndarray, ddx: np.ndarray, joint_damping: float = 2.0, omega_z: float = 20.0
    ) -> np.ndarray:
        """alpha whose joint acceleration best realises a mallet acceleration ddx on the table.

        The mallet's height is held by a critically damped correction of f (omega_z), so the 3-D task
        is [ddx; -omega_z^2 f - 2 omega_z z_dot]; q_ddot = J^+ (task - J_dot q_dot) - k (I - J^+ J) q_dot
        damps the three redundant directions; then ``Atacom.alpha_for`` (or q_ddot / a_max when csm=False).
        """
        q, dq = self.joints_from_observation(obs)
        p, J, Jdq = self.arm.motion3(q, dq)
        height = p[2] - (self.iiwa.universal_height - self.iiwa.table_height)
        task = np.array([ddx[0], ddx[1], -(omega_z**2) * height - 2.0 * omega_z * float(J[2] @ dq)])
        J_pinv = np.linalg.pinv(J, rcond=1e-3)
        ddq = J_pinv @ (task - Jdq) - joint_damping * (np.eye(6) - J_pinv @ J) @ dq
        return env.controller.alpha_for(q, dq, ddq)

    def striker(
        self, env: ManifoldEnv, obs: np.ndarray, strike_speed: float = 1.2, k_p: float = 6.0, k_v: float = 10.0
    ) -> np.ndarray:
        """Planar Hit's scripted strike (line up behind the puck, drive through it), at the iiwa's pace."""
        return super().striker(env, obs, strike_speed=strike_speed, k_p=k_p, k_v=k_v)
