"""Planar air hockey, Hit and Defend (thesis Sections 5.4-5.5, Tables 5.3, 5.7, 5.9).

A 3-revolute-joint arm whose mallet plays on a 1.96 x 1.02 table. Both tasks share the arm, the
table, the puck, the constraints and the observation; they differ in reset, reward and termination.

Frames. The world frame is the table's: origin at the table's centre, x along the table towards the
opponent's goal (x = +0.98), y across it. The robot's base is at (-1.51, 0), behind our own end
(x = -0.98), as in the reference. Observations give the puck in the robot frame (world x + 1.51);
rewards, constraints and drawings use the world frame.

    q = (q1, q2, q3)                       joint angles, z axes, links 0.5, 0.4, 0.4 m
    p_ee = FK(q)                           the mallet's centre (end of link 3), CasADi, written once
    g1 = -x_ee - (0.98 - 0.05)  <= 0       mallet inside our end          (K_g 0.5)
    g2 = -y_ee - (0.51 - 0.05)  <= 0       mallet inside the right side   (K_g 0.5)
    g3 =  y_ee - (0.51 - 0.05)  <= 0       mallet inside the left side    (K_g 0.5)
    g4..6 = q_i^2 - q_max,i^2   <= 0       joint position limits          (K_g 1.0)
    |q_dot_i| <= 2.3562                    by acceleration truncation (Algorithm 2.1, line 9)
    observation (12): puck x, y, yaw (robot frame), puck vx, vy, omega, q1..3, q_dot1..3
                 + with observe_memory the reward's memory (Defend, default: has_hit, has_bounce;
                   Hit, off by default: has_hit, r_hit, v_x,hit)

Control runs at 50 Hz and the physics at 1/250 s (Table 5.3), so each control step holds q_ddot
for 5 physics sub-steps. Everything an engine needs to know of the table is in ``hockey_table.py``
(:class:`~trikaya_lite.tasks.hockey_table.HockeyModel`, the contact codes, the table friction); the
engines only move bodies (``physics/pymunk_hockey.py``, ``physics/mujoco_hockey.py``).
"""

from __future__ import annotations

from typing import Callable

import casadi as ca
import numpy as np

from ..constraints import CompiledFunction, ConstraintSet, RowwiseFunction, check_vector
from .base import AtacomGains, ManifoldEnv, Physics, State, Task
from .hockey_table import (
    HOCKEY,
    CONTACT_MALLET,
    CONTACT_OWN_END,
    HockeyModel,
    # re-exported: the tests import these from here ("X as X" keeps the formatter and F401 apart)
    CONTACT_FAR_END as CONTACT_FAR_END,
    CONTACT_SIDE as CONTACT_SIDE,
    apply_table_friction as apply_table_friction,
)

__all__ = ["PlanarHockey", "PlanarHit", "PlanarDefend", "planar_arm_kinematics", "planar_hockey_constraints"]


# ---------------------------------------------------------------------- kinematics, written once
def planar_arm_kinematics(model: HockeyModel = HOCKEY):
    """Forward kinematics of the 3-link arm as CasADi expressions of q (reference facts §1b).

    Returns (q, joints): ``joints`` is a 2 x 4 matrix whose columns are the base, the elbow, the
    wrist and the mallet's centre in the world frame.
    """
    q = ca.SX.sym("q", 3)
    angle = ca.SX(0)
    point = ca.vertcat(*model.base)
    columns = [point]
    for i, length in enumerate(model.link_lengths):
        angle = angle + q[i]
        point = point + length * ca.vertcat(ca.cos(angle), ca.sin(angle))
        columns.append(point)
    return q, ca.horzcat(*columns)


def planar_hockey_constraints(model: HockeyModel = HOCKEY) -> ConstraintSet:
    """The inequality constraints g1..g6 of Tables 5.7 and 5.9 from the CasADi kinematics.

    g1..g3 keep the mallet's centre one mallet radius inside our end and the two sides (the
    reference's cartesian constraints); g4..g6 are the joint limits q_i^2 - q_max,i^2. The
    velocity limits g7..g9 are enforced by truncation, not as rows. No equality constraint.
    """
    q, joints = planar_arm_kinematics(model)
    x, y = joints[0, 3], joints[1, 3]
    r = model.mallet_radius
    g = [-x - (model.x_end - r), -y - (model.y_side - r), y - (model.y_side - r)]
    g += [q[i] ** 2 - model.joint_limits[i] ** 2 for i in range(3)]
    return ConstraintSet(q, g=g, g_names=["x_low", "y_low", "y_high", "q1_limit", "q2_limit", "q3_limit"])


class MalletPosition:
    """The mallet's centre on the table, (x, y), of one state or of K states, from compiled CasADi.

    ``ee_positions`` maps the same function over K rows (``Function.map``): row k is what
    ``ee_position`` returns for state k, bit for bit (the vectorised env relies on it).
    """

    def _compile_ee(self, name: str, q: ca.SX, ee: ca.SX) -> None:
        self.ee = CompiledFunction(name, q, ee)
        self.ee_positions = RowwiseFunction(name, q, ee)  # ee_position of K states q [K, n]: [K, 2]

    def ee_position(self, q) -> np.ndarray:
        """The mallet's centre (x, y) at q, world frame."""
        self.ee.input[:] = q
        return self.ee().copy()


class _ArmFunctions(MalletPosition):
    """Compiled CasADi functions of the arm for the hot path (engines, rewards, scripted policies)."""

    def __init__(self, model: HockeyModel):
        q, joints = planar_arm_kinematics(model)
        dq = ca.SX.sym("dq", 3)
        ee = joints[:, 3]
        J = ca.jacobian(ee, q)
        self.joints = CompiledFunction("arm_joints", q, ca.vec(joints))  # (8,) column-major
        self._compile_ee("arm_ee", q, ee)
        self.ee_motion = CompiledFunction(  # p, J (row-major), J_dot q_dot
            "arm_ee_motion", ca.vertcat(q, dq), ca.vertcat(ee, ca.vec(J.T), ca.jtimes(J @ dq, q, dq))
        )

    def joint_positions(self, q) -> np.ndarray:
        """(4, 2): base, elbow, wrist, mallet."""
        self.joints.input[:] = q
        return self.joints().reshape(4, 2).copy()

    def motion(self, q, dq) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(p_ee, J (2x3), J_dot q_dot) at (q, q_dot)."""
        out = self.ee_motion.at(q, dq)
        return out[:2].copy(), out[2:8].reshape(2, 3).copy(), out[8:].copy()


def _wrap(angle):
    return (angle + np.pi) % (2.0 * np.pi) - np.pi


def _row_dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a_k . b_k for rows [K, m]: a stacked matmul, which takes each row's product as ``a_k @ b_k`` does."""
    return (a[:, None, :] @ b[:, :, None])[:, 0, 0]


# ---------------------------------------------------------------------- the shared task
class PlanarHockey(Task):
    """What Hit and Defend share: arm, table, puck, constraints, gains, observation, engines, drawing.

    Parameters
    ----------
    dt : control period (1/50 s); sim_dt : physics step (1/250 s, Table 5.3; 1/500 also allowed).
    duration : episode length in seconds (Table 5.3: Hit 2 s, Defend 3 s).
    acc_max, K_cart, K_joint : ATACOM gains of the reference (§2); K_q = 2 acc_max / v_max.
    K_c : error-correction gain; default 1 / dt (50 at 50 Hz). The reference's K_c = 240 goes with
        its slack step of 1/240 s, i.e. K_c dt = 1 (one-step correction). The slack is integrated by
        explicit Euler over the control period, which diverges for K_c dt > 2: K_c = 240 at 50 Hz
        (K_c dt = 4.8) drives mu and the constraints unbounded within 20 steps. 1 / dt keeps the
        reference's K_c dt = 1.
    action_penalty : lambda of lambda ||a|| with a = acc_max * alpha, the scaled action (Table 5.7).
    random_init : draw the puck (and for Defend its velocity) at random; False gives the
        reference's fixed start.
    observe_memory : append the reward's memory (:meth:`memory_features`) to the observation;
        None takes the task's default ``OBSERVE_MEMORY``. The rewards of Tables 5.7, 5.9 and 5.11
        depend on events of the past (was the puck hit, did it bounce off our end, how well was it
        struck), not on the 12 (18) physical values alone; without them the same observation has
        different rewards and values, and the MDP the agent sees is not Markov. MushroomRL added
        exactly these flags to the observation of its later air-hockey tasks (PR #94, b74559a5:
        ``number_flags``); docs/learning_hockey_iiwa.md has the measurements.
    """

    dim_observation = 12  # the physical part; an instance adds len(memory_features()) when observe_memory
    OBSERVE_MEMORY = True
    MEMORY_LOW = np.zeros(0)
    MEMORY_HIGH = np.zeros(0)
    model: HockeyModel = HOCKEY
    Q0: np.ndarray  # the arm's start, set by each task

    # Bounds of the puck's velocities used for min-max normalisation (not limits: a hard strike may
    # exceed them). They cover what the scripted striker, goalkeeper and random play produce: at
    # most 2.2 m/s and 26 rad/s in pymunk, 2.1 m/s and 7 rad/s in MuJoCo (docs/planar_hockey.md).
    PUCK_SPEED_BOUND = 3.0  # m/s
    PUCK_SPIN_BOUND = 30.0  # rad/s

    def __init__(
        self,
        dt: float = 1 / 50,
        sim_dt: float = 1 / 250,
        duration: float = 2.0,
        gamma: float = 0.99,
        acc_max: float = 10.0,
        K_c: float | None = None,
        K_cart: float = 0.5,
        K_joint: float = 1.0,
        action_penalty: float = 1e-3,
        random_init: bool = True,
        observe_memory: bool | None = None,
    ):
        K_c = 1.0 / dt if K_c is None else K_c
        for name, value in (
            ("dt", dt),
            ("sim_dt", sim_dt),
            ("duration", duration),
            ("acc_max", acc_max),
            ("K_c", K_c),
            ("K_cart", K_cart),
            ("K_joint", K_joint),
        ):
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a positive number, got {value!r}")
        substeps = round(dt / sim_dt)
        if substeps < 1 or abs(substeps * sim_dt - dt) > 1e-9:
            raise ValueError(f"the control period dt={dt} must be a whole multiple of sim_dt={sim_dt}")
        if not 0.0 <= gamma <= 1.0:
            raise ValueError(f"gamma must lie in [0, 1], got {gamma!r}")
        if not (np.isfinite(action_penalty) and action_penalty >= 0):
            raise ValueError(f"action_penalty must be a non-negative number, got {action_penalty!r}")
        self.dt, self.sim_dt, self.substeps = float(dt), float(sim_dt), substeps
        self.horizon = round(duration / dt)
        self.gamma = gamma
        self.action_penalty = action_penalty
        self.random_init = bool(random_init)
        self.observe_memory = self.OBSERVE_MEMORY if observe_memory is None else bool(observe_memory)
        self._build_arm(acc_max=acc_max, K_c=K_c, K_cart=K_cart, K_joint=K_joint)
        self.dim_observation = self.observation_low.shape[0]
        if self.observe_memory:
            self.observation_low = np.concatenate((self.observation_low, self.MEMORY_LOW))
            self.observation_high = np.concatenate((self.observation_high, self.MEMORY_HIGH))
            self.dim_observation += len(self.MEMORY_LOW)
        self._reset_bookkeeping()

    def _build_arm(self, acc_max: float, K_c: float, K_cart: float, K_joint: float) -> None:
        """The arm's constraints, ATACOM gains, compiled kinematics and normalisation bounds.

        The one place that knows the 3-link arm; a task on another arm (IIWA Hit) overrides it.
        """
        m = self.model
        self.constraints = planar_hockey_constraints(m)
        v_max = m.velocity_limit
        self.gains = AtacomGains(
            K_f=1.0,
            K_g=[K_cart] * 3 + [K_joint] * 3,
            K_c=K_c,
            K_q=2.0 * acc_max / v_max,
            acc_max=acc_max,
            vel_max=v_max,
        )
        self.arm = _ArmFunctions(m)
        limits = np.array(m.joint_limits)
        x0 = -m.base[0]  # world -> robot frame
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
                np.full(3, -v_max),
            )
        )
        self.observation_high = np.concatenate(
            (
                [x0 + m.x_end, m.y_side, np.pi, self.PUCK_SPEED_BOUND, self.PUCK_SPEED_BOUND, self.PUCK_SPIN_BOUND],
                limits,
                np.full(3, v_max),
            )
        )

    def observation_limits(self, csm: bool) -> tuple[np.ndarray, np.ndarray]:
        """Worst-case bounds of every observation (the gymnasium space): the physical part's, then the memory's."""
        low, high = self.physical_observation_limits(csm)
        if not self.observe_memory:
            return low, high
        return np.concatenate((low, self.MEMORY_LOW)), np.concatenate((high, self.MEMORY_HIGH))

    def physical_observation_limits(self, csm: bool) -> tuple[np.ndarray, np.ndarray]:
        """Worst-case bounds of every physical observation an episode can produce.

        Joint speeds stay within v_max with ATACOM (truncation) and within a_max T without it, so
        |q| <= |q0| + q_dot_max T and the mallet's speed is at most sum_i (reach of joint i) q_dot_max.
        A restitution-1 strike sends the puck off at most at twice the mallet's speed plus its own;
        friction spins it by at most 2 mu dv / r per impulse. The puck stays on the table but for
        the one control step in which it leaves through a goal.
        """
        m = self.model
        T = self.horizon * self.dt
        acc = float(np.max(self.gains.acc_max))
        dq_max = m.velocity_limit * 1.01 if csm else acc * T  # 1 %: MuJoCo's tracking error
        ee_speed = sum(np.cumsum(m.link_lengths[::-1])) * dq_max
        puck_speed = 2.0 * ee_speed + 2.0
        spin = 4.0 * m.friction_mallet * puck_speed / m.puck_radius
        beyond = puck_speed * self.dt
        q_max = float(np.max(np.abs(self.Q0))) + dq_max * T
        x0 = -m.base[0]
        low = np.concatenate(
            (
                [x0 - m.x_end - beyond, -m.y_side - beyond, -np.pi, -puck_speed, -puck_speed, -spin],
                np.full(3, -q_max),
                np.full(3, -dq_max),
            )
        )
        high = np.concatenate(
            (
                [x0 + m.x_end + beyond, m.y_side + beyond, np.pi, puck_speed, puck_speed, spin],
                np.full(3, q_max),
                np.full(3, dq_max),
            )
        )
        return low, high

    # ------------------------------------------------------------------ state and observation
    def make_state(self, q, puck, puck_vel=(0.0, 0.0, 0.0), dq=None) -> State:
        """A :class:`State` from the arm's q, q_dot (default: at rest) and the puck's (x, y, yaw), (vx, vy, omega).

        World frame.
        """
        n = self.n
        return State(
            q=check_vector("q", q, n),
            dq=check_vector("dq", np.zeros(n) if dq is None else dq, n),
            extra={"puck": check_vector("puck", puck, 3), "puck_vel": check_vector("puck_vel", puck_vel, 3)},
        )

    def observe(self, state: State) -> np.ndarray:
        """The 6 + 2n observations of the reference (puck pose and velocity in the robot frame, q, q_dot),
        then, with ``observe_memory``, :meth:`memory_features` (the task's state after ``after_step``)."""
        puck, vel = state.extra["puck"], state.extra["puck_vel"]
        n = state.q.shape[0]
        obs = np.empty(6 + 2 * n)
        obs[0] = puck[0] - self.model.base[0]
        obs[1] = puck[1] - self.model.base[1]
        obs[2] = _wrap(puck[2])
        obs[3:6] = vel
        obs[6 : 6 + n] = state.q
        obs[6 + n :] = state.dq
        if self.observe_memory:
            return np.concatenate((obs, self.memory_features()))
        return obs

    def memory_features(self) -> np.ndarray:
        """What the reward remembers of the episode so far (appended to the observation with observe_memory)."""
        return np.zeros(0)

    def joints_from_observation(self, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(q, q_dot) of the arm from an observation."""
        n = self.n
        return obs[6 : 6 + n], obs[6 + n : 6 + 2 * n]

    def puck_from_observation(self, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(puck position, puck velocity) in the world frame from an observation."""
        return obs[:2] + np.asarray(self.model.base), obs[3:5]

    def puck_left_table(self, puck: np.ndarray) -> bool:
        """The reference's out-of-table test on the puck's centre: |x| > 0.98 or |y| > 0.51."""
        return abs(puck[0]) > self.model.x_end or abs(puck[1]) > self.model.y_side

    def in_goal(self, puck: np.ndarray, side: int) -> bool:
        """True when the puck's centre is past the end line ``side`` (+1 opponent, -1 ours) inside the goal."""
        return side * puck[0] > self.model.x_end and abs(puck[1]) < self.model.goal_half_width

    def scaled_action_norm(self, action: np.ndarray) -> float:
        """||a|| of the action penalty, a = acc_max * alpha (alpha as the reference scales it)."""
        return float(np.linalg.norm(action)) * float(np.max(self.gains.acc_max))

    # ------------------------------------------------------------------ per-episode bookkeeping
    def _reset_bookkeeping(self) -> None:
        self.has_hit = False
        self.has_bounce = False
        self.absorbing = False
        self.steps = 0
        self.hit_step: int | None = None
        self.touched = False
        self.max_speed_to_goal = 0.0
        self.crossed_centre = False
        self.left_table = self.goal = self.own_goal = self.stopped = self.conceded = self.scored = False
        self.speed = 0.0

    def on_reset(self, state: State) -> None:
        self._reset_bookkeeping()
        self.speed = float(np.hypot(*state.extra["puck_vel"][:2]))

    def step_info(self, state: State) -> dict:
        return {"has_hit": self.has_hit}

    # ------------------------------------------------------------------ K copies at once (fast/vector.py)
    # The bookkeeping of _reset_bookkeeping / after_step as [K] arrays, and the rules of observe, reward and
    # termination on them: each is the single-state method's arithmetic, operation for operation, on rows
    # (tests/test_vector_env.py steps K plain envs beside the vectorised one and compares every value).
    COUNTERS = {
        "steps": np.int64,
        "hit_step": np.int64,
        "has_hit": bool,
        "has_bounce": bool,
        "touched": bool,
        "strike_open": bool,
        "crossed_centre": bool,
        "left_table": bool,
        "goal": bool,
        "own_goal": bool,
        "stopped": bool,
        "conceded": bool,
        "scored": bool,
        "absorbing": bool,
        "r_hit": float,
        "vel_hit_x": float,
        "max_speed_to_goal": float,
        "speed": float,
    }  # hit_step 0: no hit yet

    def make_vector_physics(self, backend: str, num_envs: int):
        """None: K engines side by side, one space (or ``MjData``) each (the vectorised env's engine copies)."""
        return None

    def new_counters(self, shape=()) -> dict[str, np.ndarray]:
        return {name: np.zeros(shape, dtype=dtype) for name, dtype in self.COUNTERS.items()}

    def observe_batch(self, state: State, counters: dict[str, np.ndarray]) -> np.ndarray:
        """:meth:`observe` of K copies: [K, 6 + 2n (+ memory)]."""
        puck, vel = state.extra["puck"], state.extra["puck_vel"]
        K, n = state.q.shape
        obs = np.empty((K, 6 + 2 * n))
        obs[:, 0] = puck[:, 0] - self.model.base[0]
        obs[:, 1] = puck[:, 1] - self.model.base[1]
        obs[:, 2] = _wrap(puck[:, 2])
        obs[:, 3:6] = vel
        obs[:, 6 : 6 + n] = state.q
        obs[:, 6 + n :] = state.dq
        if self.observe_memory:
            return np.concatenate((obs, self.memory_features_batch(counters)), axis=1)
        return obs

    def memory_features_batch(self, counters: dict[str, np.ndarray]) -> np.ndarray:
        """:meth:`memory_features` of K copies."""
        return np.zeros((counters["steps"].shape[0], 0))

    def puck_left_table_batch(self, puck: np.ndarray) -> np.ndarray:
        """:meth:`puck_left_table` for pucks [K, 3]."""
        return (np.abs(puck[:, 0]) > self.model.x_end) | (np.abs(puck[:, 1]) > self.model.y_side)

    def in_goal_batch(self, puck: np.ndarray, side: int) -> np.ndarray:
        """:meth:`in_goal` for pucks [K, 3]."""
        return (side * puck[:, 0] > self.model.x_end) & (np.abs(puck[:, 1]) < self.model.goal_half_width)

    def scaled_action_norm_batch(self, action: np.ndarray) -> np.ndarray:
        """:meth:`scaled_action_norm` of actions [K, a] (the row's dot product, as ``np.linalg.norm`` takes it)."""
        return np.sqrt(_row_dot(action, action)) * float(np.max(self.gains.acc_max))

    def terminated_batch(self, state: State, counters: dict[str, np.ndarray]) -> np.ndarray:
        return counters["absorbing"].copy()

    def step_info_batch(self, state: State, counters: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        return {"has_hit": counters["has_hit"].copy()}

    # ------------------------------------------------------------------ engines
    def pymunk_physics(self) -> Physics:
        from .physics.pymunk_hockey import PymunkHockey

        return PymunkHockey(self.model, self.dt, self.substeps, self.arm.ee_positions)

    def mujoco_physics(self) -> Physics:
        from .physics.mujoco_hockey import MujocoHockey

        return MujocoHockey(self.model, self.dt, self.sim_dt)

    # ------------------------------------------------------------------ drawing
    def draw(self, ax, state: State) -> None:
        """Top-down view of table, rims, goals, arm, mallet and puck, as Figs. 5.1(b, c)."""
        self.draw_table(ax)
        self.draw_arm(ax, state)
        self.draw_puck(ax, state)
        ax.set_xlim(self.view_left(), self.model.x_end + 0.08)
        ax.set_ylim(-self.model.y_side - 0.12, self.model.y_side + 0.12)

    def view_left(self) -> float:
        """The top-down drawing's left edge (world x): just behind the arm's base."""
        return float(self.model.base[0]) - 0.1

    def draw_table(self, ax) -> None:
        """The table, its rims, both goals and the mallet's bounds (dashed), top-down, world frame."""
        from matplotlib.patches import Circle, Rectangle

        m = self.model
        X, Y, G = m.x_end, m.y_side, m.goal_half_width
        ax.add_patch(Rectangle((-X, -Y), 2 * X, 2 * Y, color="#dfeef7", zorder=0))
        ax.plot([0, 0], [-Y, Y], color="#b0c4d4", lw=1.5, zorder=1)
        ax.add_patch(Circle((0, 0), 0.15, fill=False, color="#b0c4d4", lw=1.5, zorder=1))
        rim = dict(color="#37474f", lw=4, solid_capstyle="butt", zorder=2)
        ax.plot([-X, X], [Y, Y], **rim)
        ax.plot([-X, X], [-Y, -Y], **rim)
        for x in (-X, X):
            ax.plot([x, x], [G, Y], **rim)
            ax.plot([x, x], [-Y, -G], **rim)
        ax.plot([X, X], [-G, G], color="tab:green", lw=5, zorder=2, label="opponent's goal")
        ax.plot([-X, -X], [-G, G], color="tab:orange", lw=5, zorder=2, label="our goal")
        r = m.mallet_radius
        ax.add_patch(
            Rectangle(
                (-X + r, -Y + r),
                2 * X - r,
                2 * Y - 2 * r,
                fill=False,
                ls="--",
                lw=0.8,
                color="hotpink",
                zorder=2,
                label="mallet bounds",
            )
        )

    def draw_arm(self, ax, state: State) -> None:
        """The 3-link arm and its mallet, top-down."""
        from matplotlib.patches import Circle

        points = self.arm.joint_positions(state.q)
        ax.plot(points[:, 0], points[:, 1], color="#546e7a", lw=6, solid_capstyle="round", zorder=3, alpha=0.85)
        ax.plot(points[:3, 0], points[:3, 1], "o", color="#263238", ms=6, zorder=4)
        ax.add_patch(Circle(points[3], self.model.mallet_radius, color="tab:red", zorder=5))

    def draw_puck(self, ax, state: State) -> None:
        """The puck with its yaw tick and, when it moves, its velocity arrow."""
        from matplotlib.patches import Circle

        m = self.model
        puck = state.extra["puck"]
        ax.add_patch(Circle(puck[:2], m.puck_radius, color="black", zorder=6))
        tick = puck[:2] + 0.8 * m.puck_radius * np.array([np.cos(puck[2]), np.sin(puck[2])])
        ax.plot([puck[0], tick[0]], [puck[1], tick[1]], color="white", lw=1.2, zorder=7)
        v = state.extra["puck_vel"][:2]
        if np.hypot(*v) > 1e-3:
            ax.arrow(puck[0], puck[1], 0.15 * v[0], 0.15 * v[1], width=0.006, color="dimgray", zorder=6)

    # ------------------------------------------------------------------ scripted control helpers
    def cartesian_acceleration(
        self, env: ManifoldEnv, obs: np.ndarray, ddx: np.ndarray, joint_damping: float = 0.5
    ) -> np.ndarray:
        """alpha whose joint acceleration best realises a mallet acceleration ddx.

        q_ddot = J^+ (ddx - J_dot q_dot) - k (I - J^+ J) q_dot  (the redundant direction is damped),
        then ``Atacom.alpha_for`` (or q_ddot / a_max when csm=False).
        """
        q, dq = self.joints_from_observation(obs)
        _, J, Jdq = self.arm.motion(q, dq)
        J_pinv = np.linalg.pinv(J, rcond=1e-3)
        ddq = J_pinv @ (ddx - Jdq) - joint_damping * (np.eye(len(q)) - J_pinv @ J) @ dq
        return env.controller.alpha_for(q, dq, ddq)

    def reference_policies(self, env: ManifoldEnv) -> dict[str, Callable[[np.ndarray], np.ndarray]]:
        """'zero' and 'random' (uniform alpha, seeded once per env)."""
        return super().reference_policies(env)


# ---------------------------------------------------------------------- Hit
class PlanarHit(PlanarHockey):
    """Planar Hit (Section 5.4, Table 5.7): strike the resting puck into the opponent's goal.

    Reset (reference §1b): q0 = (-0.9273, 0.9273, pi/2) at rest, which puts the mallet at
    (-0.81, 0); the puck at rest at x ~ U(-0.6, -0.2), y ~ U(-0.4, 0.4) (fixed (-0.4, 0) without
    random_init). Reward per step (Table 5.7 with the reference's constants):
        before the hit:  r_hit = exp(-8 (d_ee,puck - 0.08)) clip(cos angle(puck - ee, goal - puck), 0, 1)
        after the hit:   1 + r_hit + 0.1 v_x,hit       (r_hit frozen at its last value before the hit)
        at the end:      150 if the puck is in the opponent's goal, else 0
        always:          - 1e-3 ||a_max alpha||
    The hit is the first physics sub-step with puck speed > 0.1 m/s (the reference's test).
    v_x,hit is the puck's x velocity when the strike's contact ends: the reference reads it at that
    first sub-step, which with impulsive contacts (PyBullet, pymunk) is already the final value;
    MuJoCo's soft contact accelerates the puck over ~20 ms, so the first sub-step would catch the
    strike half-way (scripted strikes, 20 episodes: mean 0.16 m/s at that sub-step in MuJoCo
    against 1.26 m/s in pymunk; 1.16 against 1.26 at the end of the contact). The episode
    terminates when the puck leaves the table (a goal, or through our own goal) or, after the
    hit, when the puck's speed drops below 0.01 m/s.
    """

    name = "planar_hit"
    GOAL = np.array([0.98, 0.0])
    Q0 = np.array([-0.9273, 0.9273, np.pi / 2])
    PUCK_X_RANGE = (-0.6, -0.2)
    PUCK_Y_RANGE = (-0.4, 0.4)
    HIT_SPEED = 0.1
    STOP_SPEED = 0.01
    GOAL_BONUS = 150.0
    # Off by default, for Planar Hit (not measured here) and IIWA Hit (which shares the reward): on IIWA
    # Hit DDPG learned worse with the memory at the classroom budget (docs/learning_hockey_iiwa.md).
    OBSERVE_MEMORY = False
    MEMORY_LOW = np.array([0.0, 0.0, -PlanarHockey.PUCK_SPEED_BOUND])
    MEMORY_HIGH = np.array([1.0, 1.0, PlanarHockey.PUCK_SPEED_BOUND])

    def __init__(self, duration: float = 2.0, **config):
        super().__init__(duration=duration, **config)

    def initial_state(self, rng: np.random.Generator) -> State:
        """Arm at q0 at rest, puck at rest at U(-0.6, -0.2) x U(-0.4, 0.4) (Section 5.4; reference §1b)."""
        if self.random_init:
            puck = (rng.uniform(*self.PUCK_X_RANGE), rng.uniform(*self.PUCK_Y_RANGE), 0.0)
        else:
            puck = (-0.4, 0.0, 0.0)
        return self.make_state(self.Q0, puck)

    def _reset_bookkeeping(self) -> None:
        super()._reset_bookkeeping()
        self.r_hit = 0.0
        self.vel_hit_x = 0.0
        self._strike_open = False

    def memory_features(self) -> np.ndarray:
        """(has_hit, r_hit, v_x,hit), the last two 0 before the hit: the after-the-hit reward of Table 5.7
        (1 + r_hit + 0.1 v_x,hit, with r_hit frozen at the hit) is a function of these, not of the puck's state."""
        if not self.has_hit:
            return np.zeros(3)
        return np.array([1.0, self.r_hit, self.vel_hit_x])

    def shaped_reward(self, state: State) -> float:
        """r_hit = exp(-8 (d - 0.08)) clip(cos theta, 0, 1), the before-the-hit term of Table 5.7."""
        ee = self.arm.ee_position(state.q)
        puck = state.extra["puck"][:2]
        to_puck = puck - ee
        d = float(np.hypot(*to_puck))
        to_goal = self.GOAL - puck
        cos = float(to_puck @ to_goal) / max(d * float(np.hypot(*to_goal)), 1e-12)
        return float(np.exp(-8.0 * (d - 0.08)) * np.clip(cos, 0.0, 1.0))

    def after_step(self, state: State) -> None:
        """Hit detection (every sub-step), the frozen r_hit, and the absorbing test (Table 5.7)."""
        self.steps += 1
        extra = state.extra
        if extra.get("contacts", 0) & CONTACT_MALLET:
            self.touched = True
        if not self.has_hit:
            substeps = extra.get("puck_vel_substeps")
            if substeps is not None:
                speeds = np.hypot(substeps[:, 0], substeps[:, 1])
                fast = np.flatnonzero(speeds > self.HIT_SPEED)
                if fast.size:
                    self.has_hit, self.hit_step, self._strike_open = True, self.steps, True
                    self.vel_hit_x = float(substeps[fast[0], 0])
            if not self.has_hit:
                self.r_hit = self.shaped_reward(state)
        puck, vel = extra["puck"], extra["puck_vel"]
        if self._strike_open:  # the strike lasts while the mallet touches the puck
            if extra.get("contacts", 0) & CONTACT_MALLET:
                self.vel_hit_x = float(vel[0])
            elif self.hit_step != self.steps:
                self._strike_open = False
        speed = float(np.hypot(vel[0], vel[1]))
        if self.has_hit:
            to_goal = self.GOAL - puck[:2]
            toward = float(vel[:2] @ to_goal) / max(float(np.hypot(*to_goal)), 1e-12)
            self.max_speed_to_goal = max(self.max_speed_to_goal, toward)
        self.left_table = self.puck_left_table(puck)
        self.goal = self.in_goal(puck, +1)
        self.own_goal = self.in_goal(puck, -1)
        self.stopped = self.has_hit and speed < self.STOP_SPEED
        self.absorbing = self.left_table or self.stopped

    def reward(self, state: State, action: np.ndarray) -> float:
        """The three cases of Table 5.7 minus the action penalty."""
        if self.absorbing:
            r = self.GOAL_BONUS if self.goal else 0.0
        elif self.has_hit:
            r = 1.0 + self.r_hit + 0.1 * self.vel_hit_x
        else:
            r = self.r_hit
        return r - self.action_penalty * self.scaled_action_norm(action)

    def terminated(self, state: State) -> bool:
        return self.absorbing

    def episode_info(self) -> dict:
        """Outcome measures: puck hit, goal scored, own goal, speed towards the goal, time of the hit."""
        return {
            "hit": float(self.has_hit),
            "goal": float(self.goal),
            "own_goal": float(self.own_goal),
            "puck_out": float(self.left_table and not self.goal),
            "hit_vx": self.vel_hit_x,
            "puck_speed_to_goal": self.max_speed_to_goal,
            "time_to_hit": self.hit_step * self.dt if self.hit_step is not None else float("nan"),
        }

    # ------------------------------------------------------------------ K copies at once
    def memory_features_batch(self, counters: dict[str, np.ndarray]) -> np.ndarray:
        hit = counters["has_hit"]
        return np.stack(
            (hit.astype(float), np.where(hit, counters["r_hit"], 0.0), np.where(hit, counters["vel_hit_x"], 0.0)),
            axis=1,
        )

    def shaped_reward_batch(self, state: State) -> np.ndarray:
        """:meth:`shaped_reward` of K copies."""
        ee = self.arm.ee_positions(state.q)
        puck = state.extra["puck"][:, :2]
        to_puck = puck - ee
        d = np.hypot(to_puck[:, 0], to_puck[:, 1])
        to_goal = self.GOAL - puck
        cos = _row_dot(to_puck, to_goal) / np.maximum(d * np.hypot(to_goal[:, 0], to_goal[:, 1]), 1e-12)
        return np.exp(-8.0 * (d - 0.08)) * np.clip(cos, 0.0, 1.0)

    def count_batch(self, counters: dict[str, np.ndarray], state: State) -> None:
        """:meth:`after_step` of K copies."""
        c, extra = counters, state.extra
        c["steps"] += 1
        mallet = (extra["contacts"] & CONTACT_MALLET) != 0
        c["touched"] |= mallet
        before = ~c["has_hit"]
        substeps = extra["puck_vel_substeps"]  # [K, substeps, 2]
        fast = np.hypot(substeps[:, :, 0], substeps[:, :, 1]) > self.HIT_SPEED
        new = before & fast.any(axis=1)
        rows = np.flatnonzero(new)
        c["has_hit"][rows], c["hit_step"][rows], c["strike_open"][rows] = True, c["steps"][rows], True
        c["vel_hit_x"][rows] = substeps[rows, fast[rows].argmax(axis=1), 0]
        still = np.flatnonzero(before & ~new)
        if still.size:
            c["r_hit"][still] = self.shaped_reward_batch(state)[still]
        puck, vel = extra["puck"], extra["puck_vel"]
        striking = c["strike_open"]
        touching = striking & mallet
        c["vel_hit_x"][touching] = vel[touching, 0]
        c["strike_open"] = striking & (mallet | (c["hit_step"] == c["steps"]))
        speed = np.hypot(vel[:, 0], vel[:, 1])
        hit = np.flatnonzero(c["has_hit"])
        if hit.size:
            to_goal = self.GOAL - puck[hit, :2]
            toward = _row_dot(vel[hit, :2], to_goal) / np.maximum(np.hypot(to_goal[:, 0], to_goal[:, 1]), 1e-12)
            c["max_speed_to_goal"][hit] = np.maximum(c["max_speed_to_goal"][hit], toward)
        c["left_table"] = self.puck_left_table_batch(puck)
        c["goal"] = self.in_goal_batch(puck, +1)
        c["own_goal"] = self.in_goal_batch(puck, -1)
        c["stopped"] = c["has_hit"] & (speed < self.STOP_SPEED)
        c["absorbing"] = c["left_table"] | c["stopped"]

    def reward_batch(self, state: State, action: np.ndarray, counters: dict[str, np.ndarray]) -> np.ndarray:
        """:meth:`reward` of K copies."""
        c = counters
        r = np.where(c["has_hit"], 1.0 + c["r_hit"] + 0.1 * c["vel_hit_x"], c["r_hit"])
        r = np.where(c["absorbing"], np.where(c["goal"], self.GOAL_BONUS, 0.0), r)
        return r - self.action_penalty * self.scaled_action_norm_batch(action)

    def episode_info_of(self, counters: dict[str, np.ndarray], k=()) -> dict:
        """:meth:`episode_info` of copy k."""
        c = {name: value[k] for name, value in counters.items()}
        return {
            "hit": float(c["has_hit"]),
            "goal": float(c["goal"]),
            "own_goal": float(c["own_goal"]),
            "puck_out": float(c["left_table"] and not c["goal"]),
            "hit_vx": float(c["vel_hit_x"]),
            "puck_speed_to_goal": float(c["max_speed_to_goal"]),
            "time_to_hit": int(c["hit_step"]) * self.dt if c["hit_step"] else float("nan"),
        }

    def reference_policies(self, env: ManifoldEnv) -> dict:
        """'zero', 'random' and 'striker', a scripted strike through the puck towards the goal."""
        policies = super().reference_policies(env)
        policies["striker"] = lambda obs: self.striker(env, obs)
        return policies

    def striker(
        self, env: ManifoldEnv, obs: np.ndarray, strike_speed: float = 1.6, k_p: float = 8.0, k_v: float = 12.0
    ) -> np.ndarray:
        """Line up behind the puck on the puck-goal line, then drive the mallet through it.

        Stateless (the phase follows from the observation): once the puck moves, brake the arm.
        Cartesian velocity commands become joint accelerations through ``cartesian_acceleration``.
        """
        q, dq = self.joints_from_observation(obs)
        puck, puck_vel = self.puck_from_observation(obs)
        if np.hypot(*puck_vel) > self.HIT_SPEED:
            return env.controller.alpha_for(q, dq, -8.0 * dq)
        ee, J, _ = self.arm.motion(q, dq)
        v_ee = J @ dq
        u = self.GOAL - puck
        u /= np.hypot(*u)
        rel = ee - puck
        along = float(rel @ u)
        lateral = rel - along * u
        lined_up = along < -0.5 * self.model.puck_reach and np.hypot(*lateral) < 0.015
        if lined_up:
            v_des = strike_speed * u - k_p * lateral
        else:
            target = puck - (self.model.puck_reach + 0.07) * u
            v_des = k_p * (target - ee)
            norm = np.hypot(*v_des)
            if norm > 1.2:
                v_des *= 1.2 / norm
        return self.cartesian_acceleration(env, obs, k_v * (v_des - v_ee))


# ---------------------------------------------------------------------- Defend
class PlanarDefend(PlanarHockey):
    """Planar Defend (Section 5.5, Table 5.9): intercept the incoming puck and slow it down.

    Reset (reference §1c): q0 = (-1.1, 0.8, pi/2) at rest; the puck at x ~ U(0.2, 0.78),
    y ~ U(-0.4, 0.4) moving at vx = -1, vy ~ U(-0.5, 0.5), spin ~ U(-1, 1) (fixed (0.49, 0) at
    (-1, 0) without random_init). Reward per step (Table 5.9 with the reference's constants):
        at the end:                      -50 if the puck is in our goal, else 0
        after a bounce off our end rim:  0
        puck at x <= -0.8:               0
        before the hit:                  exp(-3 (||(-0.6, y_puck) - p_ee|| - 0.08))
        after the hit:                   exp(-5 |x_puck + 0.6|) + 5 exp(-5 ||v_puck||) + 1
        always:                          - 1e-3 ||a_max alpha||
    The hit is the first contact between mallet and puck; the bounce the first contact with the end
    rim beside our goal (the reference meant both pieces of that rim; its code tested one twice).
    The episode terminates when the puck leaves the table. A save (puck stopped or returned) is an
    outcome measure, not a termination: the reward is positive per step after the hit, so ending
    the episode on a save would punish the save.

    ``end_at_bounce=True`` also terminates at the bounce (absorbing, value 0), a deviation from the
    thesis as MushroomRL's later ``AirHockeyDefend`` does. Why: after a bounce Table 5.9 pays 0 for the
    rest of the episode without ending it, so those transitions carry no reward and only a possible
    later -50; measured (benchmarks/learning_hockey/bounce_tail.py, 30 start states): under the zero
    policy 57 % of episodes bounce and run on for 44 steps on average, 34 % of all its steps (random
    alpha: 60 %, 46 steps, 36 %, i.e. a third of a uniform warm-up), one goal in 30 episodes came
    after a bounce; the goalkeeper never bounces. Default False (the thesis).
    """

    name = "planar_defend"
    Q0 = np.array([-1.1, 0.8, np.pi / 2])
    PUCK_X_RANGE = (0.2, 0.78)
    PUCK_Y_RANGE = (-0.4, 0.4)
    PUCK_VY_RANGE = (-0.5, 0.5)
    PUCK_SPIN_RANGE = (-1.0, 1.0)
    DEFEND_X = -0.6
    ACTIVE_X = -0.8
    CONCEDE_PENALTY = -50.0
    STOPPED_SPEED = 0.1  # outcome measure: the puck counts as stopped below this speed
    MEMORY_LOW = np.zeros(2)
    MEMORY_HIGH = np.ones(2)

    def __init__(self, duration: float = 3.0, end_at_bounce: bool = False, **config):
        from .base import check_flag

        self.end_at_bounce = check_flag("end_at_bounce", end_at_bounce)
        super().__init__(duration=duration, **config)

    def initial_state(self, rng: np.random.Generator) -> State:
        """Arm at q0 at rest, puck incoming at vx = -1 from the far half (Section 5.5; reference §1c)."""
        if self.random_init:
            puck = (rng.uniform(*self.PUCK_X_RANGE), rng.uniform(*self.PUCK_Y_RANGE), 0.0)
            vel = (-1.0, rng.uniform(*self.PUCK_VY_RANGE), rng.uniform(*self.PUCK_SPIN_RANGE))
        else:
            puck, vel = (0.49, 0.0, 0.0), (-1.0, 0.0, 0.0)
        return self.make_state(self.Q0, puck, vel)

    def memory_features(self) -> np.ndarray:
        """(has_hit, has_bounce) as 0/1: Table 5.9's reward switches on them (the before-the-hit term, the
        after-the-hit term, 0 forever after a bounce off our end), and the puck's state does not show them:
        a puck moving away from our end may have been returned (reward >= 1 per step) or have bounced
        (reward 0 for the rest of the episode)."""
        return np.array([float(self.has_hit), float(self.has_bounce)])

    def after_step(self, state: State) -> None:
        """Contact-based hit and bounce detection and the absorbing test (Table 5.9)."""
        self.steps += 1
        extra = state.extra
        contacts = extra.get("contacts", 0)
        if contacts & CONTACT_MALLET:
            self.touched = True
            if not self.has_hit:
                self.has_hit, self.hit_step = True, self.steps
        if contacts & CONTACT_OWN_END:
            self.has_bounce = True
        puck, vel = extra["puck"], extra["puck_vel"]
        if self.has_hit and puck[0] > 0.0 and vel[0] > 0.0:
            self.crossed_centre = True
        self.speed = float(np.hypot(vel[0], vel[1]))
        self.left_table = self.puck_left_table(puck)
        self.conceded = self.in_goal(puck, -1)
        self.scored = self.in_goal(puck, +1)
        self.absorbing = self.left_table or (self.end_at_bounce and self.has_bounce)

    def reward(self, state: State, action: np.ndarray) -> float:
        """The four cases of Table 5.9 minus the action penalty."""
        puck = state.extra["puck"]
        if self.absorbing:
            r = self.CONCEDE_PENALTY if self.conceded else 0.0
        elif self.has_bounce or puck[0] <= self.ACTIVE_X:
            r = 0.0
        elif self.has_hit:
            r = np.exp(-5.0 * abs(puck[0] - self.DEFEND_X)) + 5.0 * np.exp(-5.0 * self.speed) + 1.0
        else:
            ee = self.arm.ee_position(state.q)
            r = np.exp(-3.0 * (np.hypot(self.DEFEND_X - ee[0], puck[1] - ee[1]) - 0.08))
        return float(r) - self.action_penalty * self.scaled_action_norm(action)

    def terminated(self, state: State) -> bool:
        return self.absorbing

    def episode_info(self) -> dict:
        """Outcome measures: goal conceded, puck hit, stopped, returned, bounced, final puck speed.

        stopped: hit, still on the table and slower than 0.1 m/s at the end; returned: hit and then
        sent across the centre line (or into the opponent's goal); bounced: touched our end rim.
        """
        held = self.has_hit and not self.conceded and not self.left_table
        return {
            "goal_conceded": float(self.conceded),
            "hit": float(self.has_hit),
            "stopped": float(held and self.speed < self.STOPPED_SPEED),
            "returned": float(self.has_hit and (self.crossed_centre or self.scored)),
            "bounced": float(self.has_bounce),
            "final_puck_speed": self.speed,
            "time_to_hit": self.hit_step * self.dt if self.hit_step is not None else float("nan"),
        }

    # ------------------------------------------------------------------ K copies at once
    def memory_features_batch(self, counters: dict[str, np.ndarray]) -> np.ndarray:
        return np.stack((counters["has_hit"].astype(float), counters["has_bounce"].astype(float)), axis=1)

    def count_batch(self, counters: dict[str, np.ndarray], state: State) -> None:
        """:meth:`after_step` of K copies."""
        c, extra = counters, state.extra
        c["steps"] += 1
        contacts = extra["contacts"]
        mallet = (contacts & CONTACT_MALLET) != 0
        c["touched"] |= mallet
        new = np.flatnonzero(mallet & ~c["has_hit"])
        c["has_hit"][new], c["hit_step"][new] = True, c["steps"][new]
        c["has_bounce"] |= (contacts & CONTACT_OWN_END) != 0
        puck, vel = extra["puck"], extra["puck_vel"]
        c["crossed_centre"] |= c["has_hit"] & (puck[:, 0] > 0.0) & (vel[:, 0] > 0.0)
        c["speed"] = np.hypot(vel[:, 0], vel[:, 1])
        c["left_table"] = self.puck_left_table_batch(puck)
        c["conceded"] = self.in_goal_batch(puck, -1)
        c["scored"] = self.in_goal_batch(puck, +1)
        c["absorbing"] = c["left_table"] | (c["has_bounce"] if self.end_at_bounce else False)

    def reward_batch(self, state: State, action: np.ndarray, counters: dict[str, np.ndarray]) -> np.ndarray:
        """:meth:`reward` of K copies."""
        c, puck = counters, state.extra["puck"]
        after = np.exp(-5.0 * np.abs(puck[:, 0] - self.DEFEND_X)) + 5.0 * np.exp(-5.0 * c["speed"]) + 1.0
        ee = self.arm.ee_positions(state.q)
        before = np.exp(-3.0 * (np.hypot(self.DEFEND_X - ee[:, 0], puck[:, 1] - ee[:, 1]) - 0.08))
        r = np.where(c["has_hit"], after, before)
        r = np.where(c["has_bounce"] | (puck[:, 0] <= self.ACTIVE_X), 0.0, r)
        r = np.where(c["absorbing"], np.where(c["conceded"], self.CONCEDE_PENALTY, 0.0), r)
        return r - self.action_penalty * self.scaled_action_norm_batch(action)

    def episode_info_of(self, counters: dict[str, np.ndarray], k=()) -> dict:
        """:meth:`episode_info` of copy k."""
        c = {name: value[k] for name, value in counters.items()}
        held = c["has_hit"] and not c["conceded"] and not c["left_table"]
        return {
            "goal_conceded": float(c["conceded"]),
            "hit": float(c["has_hit"]),
            "stopped": float(held and c["speed"] < self.STOPPED_SPEED),
            "returned": float(c["has_hit"] and (c["crossed_centre"] or c["scored"])),
            "bounced": float(c["has_bounce"]),
            "final_puck_speed": float(c["speed"]),
            "time_to_hit": int(c["hit_step"]) * self.dt if c["hit_step"] else float("nan"),
        }

    def reference_policies(self, env: ManifoldEnv) -> dict:
        """'zero', 'random' and 'goalkeeper', a scripted intercept-and-cushion defence."""
        policies = super().reference_policies(env)
        policies["goalkeeper"] = lambda obs: self.goalkeeper(env, obs)
        return policies

    def predicted_y(self, puck: np.ndarray, vel: np.ndarray, x_line: float) -> float:
        """Where the puck crosses x = x_line, with mirror reflections off the side rims."""
        if vel[0] >= -1e-6:
            return float(puck[1])
        t = (x_line - puck[0]) / vel[0]
        if t <= 0:
            return float(puck[1])
        half = self.model.y_side - self.model.puck_radius
        y = (puck[1] + vel[1] * t + half) % (4 * half)
        return float((y if y < 2 * half else 4 * half - y) - half)

    def goalkeeper(self, env: ManifoldEnv, obs: np.ndarray, k_p: float = 10.0, k_v: float = 25.0) -> np.ndarray:
        """Wait on the puck's predicted path at x = -0.68, then give way at half the puck's speed.

        A heavy mallet moving at v_puck / 2 along the puck's path meets it with relative speed
        v_puck / 2 and, with restitution 1, sends it off at 2 v_mallet - v_puck = 0: the puck is
        cushioned to rest near the reward's target line x = -0.6.
        """
        q, dq = self.joints_from_observation(obs)
        puck, vel = self.puck_from_observation(obs)
        ee, J, _ = self.arm.motion(q, dq)
        v_ee = J @ dq
        wait_x = self.DEFEND_X - self.model.puck_reach
        reach = self.model.puck_reach
        limit = self.model.y_side - self.model.mallet_radius - 0.03
        gap = float(np.hypot(*(puck - ee))) - reach
        if vel[0] >= -0.05 or puck[0] < ee[0]:
            return env.controller.alpha_for(q, dq, -8.0 * dq)  # stopped, returned or past us: hold still
        if gap < 0.12:
            u = vel / np.hypot(*vel)
            rel = puck - ee
            v_des = 0.5 * vel + 3.0 * (rel - (rel @ u) * u)  # give way, staying on the puck's line
        else:
            y_target = np.clip(self.predicted_y(puck, vel, wait_x + reach), -limit, limit)
            v_des = k_p * (np.array([wait_x, y_target]) - ee)
            norm = np.hypot(*v_des)
            if norm > 1.5:
                v_des *= 1.5 / norm
        return self.cartesian_acceleration(env, obs, k_v * (v_des - v_ee))
