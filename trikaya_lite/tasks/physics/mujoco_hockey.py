"""The planar air-hockey table in MuJoCo (``assets/planar_hockey.xml``), the arm by inverse dynamics.

Each physics step applies the computed torque

    tau = M(q) (q_ddot + K_p (q* - q) + K_d (q_dot* - q_dot)) + c(q, q_dot)     (``mj_mulM`` + ``qfrc_bias``)

to the arm's three hinges, where (q*, q_dot*) is the commanded motion integrated exactly
(q* += q_dot* h + q_ddot h^2 / 2, as the pymunk arm moves). The feed-forward term alone leaves a
drift of about 1.5e-3 rad per episode (the torque is held over a step in which M(q) changes;
RK4 sees the change, a constant torque cannot); the stiff tracking term (omega = 50 rad/s,
critically damped) removes it (4e-5 rad measured) and also rejects the puck's push on the mallet.
The puck moves under contact forces only, with the table friction applied after each step by the
same function as in pymunk. Contact events (puck-mallet, puck-rims) are read from
``data.contact`` after every step.
"""

from __future__ import annotations


import numpy as np

from ..base import State, check_substeps
from ..hockey_table import (
    CONTACT_FAR_END,
    CONTACT_MALLET,
    CONTACT_OWN_END,
    CONTACT_SIDE,
    HockeyModel,
    apply_table_friction,
)
from .mujoco_joints import MujocoJoints, load_asset, mujoco  # mujoco_joints picks the headless GL first

_GEOM_BITS = {
    "mallet": CONTACT_MALLET,
    "rim_own_left": CONTACT_OWN_END,
    "rim_own_right": CONTACT_OWN_END,
    "rim_far_left": CONTACT_FAR_END,
    "rim_far_right": CONTACT_FAR_END,
    "rim_side_left": CONTACT_SIDE,
    "rim_side_right": CONTACT_SIDE,
}


class MujocoHockey(MujocoJoints):
    """MuJoCo adapter of the planar hockey tasks: state in, q_ddot in, state out."""

    K_P = 2500.0  # tracking gains of the computed torque: omega^2 and 2 omega with omega = 50 rad/s
    K_D = 100.0

    def __init__(self, model: HockeyModel, dt: float, sim_dt: float, asset: str = "planar_hockey.xml"):
        mj_model = load_asset(asset)
        mj_model.opt.timestep = sim_dt
        super().__init__(mj_model, dt, n=3, camera="top", inverse_dynamics=True)
        self.hockey = model
        m = mj_model
        joint = lambda name: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)  # noqa: E731
        self._puck_qpos = int(m.jnt_qposadr[joint("puck_x")])
        self._puck_dof = int(m.jnt_dofadr[joint("puck_x")])
        for name, offset in (("puck_y", 1), ("puck_yaw", 2)):
            j = joint(name)
            if m.jnt_qposadr[j] != self._puck_qpos + offset or m.jnt_dofadr[j] != self._puck_dof + offset:
                raise ValueError("the puck's joints must be consecutive: puck_x, puck_y, puck_yaw")
        self._bits = np.zeros(m.ngeom, dtype=np.int64)
        for name, bit in _GEOM_BITS.items():
            self._bits[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, name)] = bit
        self._acc = np.zeros(m.nv)
        self._puck_vel = np.zeros((self.substeps, 2))
        self._q_ref = np.zeros(3)
        self._dq_ref = np.zeros(3)

    def reset(self, state: State) -> None:
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        d.qpos[:3] = state.q
        d.qvel[:3] = state.dq
        p, v = self._puck_qpos, self._puck_dof
        d.qpos[p : p + 3] = state.extra["puck"]
        d.qvel[v : v + 3] = state.extra["puck_vel"]
        self._q_ref[:] = state.q
        self._dq_ref[:] = state.dq
        mujoco.mj_forward(m, d)

    def step(self, ddq: np.ndarray) -> State:
        m, d = self.model, self.data
        acc, force, bits = self._acc, self._force, self._bits
        ddq = np.asarray(ddq, dtype=float)
        per_substep = check_substeps(ddq, self.substeps) if ddq.ndim == 2 else None  # ATACOM at the physics rate
        v0 = self._puck_dof
        h = m.opt.timestep
        q_ref, dq_ref = self._q_ref, self._dq_ref
        contacts = 0
        for i in range(self.substeps):
            if per_substep is not None:
                ddq = per_substep[i]
            acc[:3] = ddq + self.K_P * (q_ref - d.qpos[:3]) + self.K_D * (dq_ref - d.qvel[:3])
            q_ref += dq_ref * h + (0.5 * h * h) * ddq
            dq_ref += ddq * h
            mujoco.mj_mulM(m, d, force, acc)
            d.qfrc_applied[:3] = force[:3] + d.qfrc_bias[:3]
            mujoco.mj_step(m, d)
            if d.ncon:
                geoms = d.contact.geom
                contacts |= int(np.bitwise_or.reduce(bits[geoms[:, 0]] | bits[geoms[:, 1]]))
            vel = d.qvel[v0 : v0 + 3]
            lin, spin = apply_table_friction(vel[:2].copy(), float(vel[2]), h, self.hockey)
            vel[:2] = lin
            vel[2] = spin
            self._puck_vel[i] = lin
        p = self._puck_qpos
        return State(
            q=d.qpos[:3].copy(),
            dq=d.qvel[:3].copy(),
            extra={
                "puck": d.qpos[p : p + 3].copy(),
                "puck_vel": d.qvel[v0 : v0 + 3].copy(),
                "puck_vel_substeps": self._puck_vel.copy(),
                "contacts": contacts,
            },
        )
