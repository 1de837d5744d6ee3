"""IIWA Hit in MuJoCo: the iiwa14 (``assets/iiwa14.xml``) on the 3-D table (``assets/iiwa_hit.xml``).

The scene is composed with MjSpec (:func:`iiwa_hit_model`): the robot is attached at the frame
``robot_base`` = (-1.51, 0, -0.1) with the prefix ``iiwa/``; its rigid mallet geom is replaced by a
``striker`` body on a universal joint (hinges ``striker_1`` about link 7's x and ``striker_2`` about
the new y) at the rod tip, carrying the mallet: a visual disc standing on the table and a contact
sphere of radius 0.05 whose centre is 0.04805 below the joint, at the puck's centre height while the
rod tip is at 0.1505 (robot frame). All robot geoms are made non-colliding: the only contacts are the
scene's explicit pairs, as the reference disables robot-table and robot-rim collisions. The arm's
joint ranges are not enforced: the joint limits are the task's constraints, measured, as in the
planar scene (with csm=False a raw action may drive a joint past its limit in both engines).

All nine arm DoFs (joints 1-7 and the universal joint) are driven by computed torque, as the planar
arm in :class:`~trikaya_lite.tasks.physics.mujoco_hockey.MujocoHockey`:

    tau = M(q) (a* + K_p (x* - x) + K_d (x_dot* - x_dot)) + c(q, q_dot),   K_p = 4e4, K_d = 400 (omega = 200)

with the commanded motion per DoF: joints 1-6 the ATACOM q_ddot integrated exactly (as the pymunk
arm moves), joint 7 at rest at q7_0, and the universal joint at the angles u(q*) that keep the
mallet flat, with u_dot = J_u q_dot* and u_ddot = J_u q_ddot + J_u_dot q_dot* (compiled CasADi, the
task's ``arm.reference``). u1 = atan2(-d_y, d_z) jumps by 2 pi when the rod passes the horizontal
(only raw actions, csm=False, get there); the targets are taken modulo 2 pi nearest to the striker's
current angles, which keeps a 3.6e-3 rad disturbance off the arm.

The puck moves under contact forces and gravity on its slide-z joint, whose lower limit at 0 is the
table (a frictionless unilateral constraint, solreflimit 5 ms: it sinks by 3e-5 m); the table
friction is applied after each step by the same function as in pymunk.

Integration: RK4 at 1/500 s (Table 5.3), as the planar scene. The tracking error against the exactly
integrated command is 2.6e-5 rad (random alpha, 3 s; 1.1e-4 at omega = 100). implicitfast costs a
third as much per step (8.6 against 20.6 µs) but leaves 1e-4 rad, which ATACOM's feedback (the
slack integrates it) grows to 1e-2 rad between the two engines over an episode; with RK4 the
engines stay within 1e-4 rad. The joint damping of iiwa14.xml (0.5 N m s) is removed in this
scene: computed torque has no use for it, and on joint 7 (about 4e-4 kg m^2 with the striker) it
is a time constant of 0.8 ms, under RK4's stable step at 2 ms (the striker's hinges diverged
within two seconds with it). The puck-mallet contact damping is 1 (planar scene: 1e-4), which
brings this stiffer-tracked mallet's restitution back to 1.00 +- 0.004.
"""

from __future__ import annotations

import math
from importlib import resources

import numpy as np

from ..base import State, check_substeps
from ..iiwa_kinematics import IIWA14
from ..hockey_table import (
    CONTACT_FAR_END,
    CONTACT_MALLET,
    CONTACT_OWN_END,
    CONTACT_SIDE,
    HockeyModel,
    apply_table_friction,
)
from .mujoco_joints import MujocoJoints, mujoco  # mujoco_joints picks the headless GL first

_GEOM_BITS = {
    "iiwa/mallet": CONTACT_MALLET,
    "rim_own_left": CONTACT_OWN_END,
    "rim_own_right": CONTACT_OWN_END,
    "rim_far_left": CONTACT_FAR_END,
    "rim_far_right": CONTACT_FAR_END,
    "rim_side_left": CONTACT_SIDE,
    "rim_side_right": CONTACT_SIDE,
}
ARM_JOINTS = [f"iiwa/joint{i}" for i in range(1, 8)] + ["iiwa/striker_1", "iiwa/striker_2"]
PUCK_JOINTS = ["puck_x", "puck_y", "puck_z", "puck_yaw"]


def iiwa_hit_model(hockey: HockeyModel, iiwa, sim_dt: float, robot: IIWA14 = IIWA14()) -> mujoco.MjModel:
    """Compose the IIWA Hit scene: table and puck (iiwa_hit.xml) + iiwa14 (iiwa14.xml) + striker (MjSpec).

    ``iiwa`` is the task's :class:`~trikaya_lite.tasks.iiwa_hit.IiwaHitModel` (mallet drop and mass).
    """
    assets = resources.files("trikaya_lite.tasks") / "assets"
    scene = mujoco.MjSpec.from_file(str(assets / "iiwa_hit.xml"))
    arm = mujoco.MjSpec.from_file(str(assets / "iiwa14.xml"))
    scene.option.timestep = sim_dt
    arm.option.timestep = scene.option.timestep
    arm.option.integrator = scene.option.integrator
    for light in list(arm.lights):
        arm.delete(light)
    arm.delete(arm.geom("mallet"))
    for geom in arm.geoms:
        geom.contype = geom.conaffinity = 0
    for joint in arm.joints:
        joint.damping = [0.0, 0.0, 0.0]  # see the module doc: computed torque needs none, and RK4 cannot take it
        joint.limited = mujoco.mjtLimited.mjLIMITED_FALSE  # the limits are the task's constraints, never enforced
    striker = arm.body("link7").add_body(name="striker", pos=[0.0, 0.0, robot.rod])
    striker.add_joint(name="striker_1", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[1.0, 0.0, 0.0])
    striker.add_joint(name="striker_2", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0.0, 1.0, 0.0])
    r, drop, mass = hockey.mallet_radius, iiwa.mallet_drop, iiwa.mallet_mass
    table = drop + iiwa.puck_centre_height  # the table surface, along the mallet's axis (down when flat)
    disc = 0.01  # half-height of the visual disc, which stands on the table
    striker.explicitinertial = True
    striker.mass = mass
    striker.ipos = [0.0, 0.0, table - disc]
    striker.inertia = [mass * (3 * r * r + 4 * disc * disc) / 12] * 2 + [mass * r * r / 2]
    cylinder = mujoco.mjtGeom.mjGEOM_CYLINDER
    handle = 0.5 * (table - 2 * disc)
    striker.add_geom(
        name="handle",
        type=cylinder,
        size=[0.012, handle, 0.0],
        pos=[0.0, 0.0, handle],
        rgba=[0.3, 0.3, 0.3, 1.0],
        contype=0,
        conaffinity=0,
    )
    striker.add_geom(
        name="mallet_visual",
        type=cylinder,
        size=[r, disc, 0.0],
        pos=[0.0, 0.0, table - disc],
        rgba=[0.84, 0.15, 0.16, 1.0],
        contype=0,
        conaffinity=0,
    )
    striker.add_geom(
        name="mallet",
        type=mujoco.mjtGeom.mjGEOM_SPHERE,
        size=[r, 0.0, 0.0],
        pos=[0.0, 0.0, drop],
        group=3,
        rgba=[1.0, 1.0, 1.0, 0.2],
        contype=0,
        conaffinity=0,
    )
    striker.add_site(name="mallet", pos=[0.0, 0.0, drop], size=[0.005, 0.0, 0.0])
    scene.attach(arm, prefix="iiwa/", frame=scene.frame("robot_base"))
    return scene.compile()


class MujocoIiwa(MujocoJoints):
    """MuJoCo adapter of IIWA Hit: state in (q = q1..q6), q_ddot in, state out.

    ``arm`` is the task's compiled kinematics (``arm.reference`` / ``arm.dof_reference``: the commanded
    motion of the nine arm DoFs). Renders the "view" camera (Fig. 5.1(d)); "top" is the planar one.
    """

    K_P = 40000.0  # tracking gains of the computed torque: omega^2 and 2 omega with omega = 200 rad/s
    K_D = 400.0

    def __init__(self, hockey: HockeyModel, iiwa, robot: IIWA14, dt: float, sim_dt: float, arm):
        mj_model = iiwa_hit_model(hockey, iiwa, sim_dt, robot)
        super().__init__(mj_model, dt, n=6, camera="view", inverse_dynamics=True)
        self.hockey, self.arm = hockey, arm
        m = mj_model
        joint = lambda name: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)  # noqa: E731
        arm_dofs = [int(m.jnt_dofadr[joint(name)]) for name in ARM_JOINTS]
        arm_qpos = [int(m.jnt_qposadr[joint(name)]) for name in ARM_JOINTS]
        puck_dofs = [int(m.jnt_dofadr[joint(name)]) for name in PUCK_JOINTS]
        puck_qpos = [int(m.jnt_qposadr[joint(name)]) for name in PUCK_JOINTS]
        for addresses in (arm_dofs, arm_qpos, puck_dofs, puck_qpos):
            if addresses != list(range(addresses[0], addresses[0] + len(addresses))):
                raise ValueError("the arm's and the puck's joints must be consecutive in the model")
        a, p = arm_dofs[0], puck_dofs[0]
        self._arm_v = slice(a, a + 9)  # dofs (= qpos, all hinges) of joints 1-7 + striker
        self._arm_q = slice(arm_qpos[0], arm_qpos[0] + 9)
        self._puck_v, self._puck_q = p, puck_qpos[0]  # x, y, z, yaw
        self._bits = np.zeros(m.ngeom, dtype=np.int64)
        for name, bit in _GEOM_BITS.items():
            self._bits[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, name)] = bit
        self._acc = np.zeros(m.nv)
        self._puck_vel = np.zeros((self.substeps, 2))
        self._q = np.zeros(6)  # the commanded motion of joints 1-6, integrated exactly
        self._dq = np.zeros(6)

    def reset(self, state: State) -> None:
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        self._q = np.array(state.q, dtype=float)
        self._dq = np.array(state.dq, dtype=float)
        reference = self.arm.reference(self._q, self._dq, np.zeros(6))
        d.qpos[self._arm_q] = reference[:9]
        d.qvel[self._arm_v] = reference[9:18]
        p, v = self._puck_q, self._puck_v
        puck, vel = state.extra["puck"], state.extra["puck_vel"]
        d.qpos[p : p + 4] = (puck[0], puck[1], float(state.extra.get("puck_z", 0.0)), puck[2])
        d.qvel[v : v + 4] = (vel[0], vel[1], 0.0, vel[2])
        mujoco.mj_forward(m, d)

    def step(self, ddq: np.ndarray) -> State:
        m, d = self.model, self.data
        acc, force, bits = self._acc, self._force, self._bits
        ddq = np.asarray(ddq, dtype=float)
        per_substep = check_substeps(ddq, self.substeps) if ddq.ndim == 2 else None  # ATACOM at the physics rate
        arm_q, arm_v, v0 = self._arm_q, self._arm_v, self._puck_v
        qpos, qvel = d.qpos, d.qvel
        h = m.opt.timestep
        q_ref, dq_ref = self._q, self._dq
        reference = self.arm.dof_reference  # compiled CasADi: (q, q_dot, q_ddot) -> x*, x_dot*, a* (9 each)
        if per_substep is None:
            reference.input[12:] = ddq
        x_ref, v_ref, a_ref = reference.output[:9], reference.output[9:18], reference.output[18:]
        K_P, K_D = self.K_P, self.K_D
        striker = (arm_q.start + 7, arm_q.start + 8)
        contacts = 0
        for i in range(self.substeps):
            if per_substep is not None:
                ddq = per_substep[i]
                reference.input[12:] = ddq
            reference.input[:6] = q_ref
            reference.input[6:12] = dq_ref
            reference()
            for j, address in zip((7, 8), striker):  # u1 = atan2(.) jumps by 2 pi when the rod passes horizontal
                lag = qpos[address] - x_ref[j]
                if lag > math.pi or lag < -math.pi:
                    x_ref[j] += 2.0 * math.pi * round(lag / (2.0 * math.pi))
            acc[arm_v] = a_ref + K_P * (x_ref - qpos[arm_q]) + K_D * (v_ref - qvel[arm_v])
            q_ref = q_ref + dq_ref * h + (0.5 * h * h) * ddq
            dq_ref = dq_ref + ddq * h
            mujoco.mj_mulM(m, d, force, acc)
            d.qfrc_applied[arm_v] = force[arm_v] + d.qfrc_bias[arm_v]
            mujoco.mj_step(m, d)
            if d.ncon:
                geoms = d.contact.geom
                contacts |= int(np.bitwise_or.reduce(bits[geoms[:, 0]] | bits[geoms[:, 1]]))
            vel = qvel[v0 : v0 + 4]
            if vel[0] or vel[1] or vel[3]:
                lin, spin = apply_table_friction(vel[:2].copy(), float(vel[3]), h, self.hockey)
                vel[:2] = lin
                vel[3] = spin
            self._puck_vel[i] = vel[:2]
        self._q, self._dq = q_ref, dq_ref
        p, v = self._puck_q, v0
        return State(
            q=qpos[arm_q][:6].copy(),
            dq=qvel[arm_v][:6].copy(),
            extra={
                "puck": np.array((qpos[p], qpos[p + 1], qpos[p + 3])),
                "puck_vel": np.array((qvel[v], qvel[v + 1], qvel[v + 3])),
                "puck_z": float(qpos[p + 2]),
                "puck_vel_substeps": self._puck_vel.copy(),
                "contacts": contacts,
            },
        )
