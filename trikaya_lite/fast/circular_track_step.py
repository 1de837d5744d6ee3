"""The Circular Track's whole control step as one compiled call (numba), and the env that takes it.

``trikaya_lite.make("circular_track", step_kernel="compiled")``. The reference step (``ManifoldEnv.step``
with pymunk and :class:`~trikaya_lite.fast.atacom_kernel.CompiledAtacom`) is a few hundred flops spread
over ~40 Python and C calls: the action check, CasADi's viability terms, the compiled ATACOM kernel, pymunk's
step (whose exact-integration callback is Python, through cffi), the reward, the counters, CasADi's constraint
values and the violations. :func:`control_step` does all of it in one call:

    c, J_c, psi at (q, q_dot, mu)            Eqs. 3.28, 3.30, 3.31     (:func:`viability_terms`)
    q_ddot, mu_{k+1}                         Algorithm 2.1, lines 7-10  (``atacom_kernel.tangent_step``, reused)
    (q, q_dot) after Delta T, q_ddot held    the pymunk engine's exact integration (:func:`double_integrator`)
    r, the near-goal count, f, g, c, c_dq    Table 5.5, Section 5.1.3   (``violations.step_violations``, reused)

Bit for bit the reference: the constraint terms are CasADi's own instruction lists (``Function.str(True)``)
written out in the same order, with the constants CasADi folds folded the same way (2 K_f, -K_g), and the
integration is chipmunk's ``cpSpaceStep`` for a lone body with the engine's position callback, in the same
double-precision operations as :class:`~trikaya_lite.tasks.physics.pymunk_point.PymunkPointMasses`; exp and hypot
are the same libm calls numpy's scalars make. ``tests/test_circular_track_compiled.py`` holds every term and whole
episodes equal with ``==``. This path is not a default: no committed run used it.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..tasks.base import ManifoldEnv, State, check_flag
from ..tasks.circular_track import GOAL, HEIGHT_LINE, NEAR_GOAL, CircularTrack
from .atacom_kernel import CompiledAtacom, controller_class, tangent_step
from .vector import VectorManifoldEnv
from .violations import step_violations

__all__ = [
    "CompiledCircularTrackEnv",
    "CompiledCircularTrackVectorEnv",
    "atacom_rows",
    "atacom_stage",
    "constraint_values",
    "control_step",
    "double_integrator",
    "rules_rows",
    "rules_stage",
    "viability_terms",
]

OK, NOT_FINITE, RANK_DEFICIENT = 0, 1, 2  # control_step's status


@njit(cache=True)
def constraint_values(q, height, f, g):
    """f = x^2 + y^2 - 1, g1 = -y + height (Table 5.5), as CasADi's ``constraint_f_g`` computes them."""
    x, y = q[0], q[1]
    f[0] = (x * x + y * y) - 1.0
    g[0] = height - y


@njit(cache=True)
def viability_terms(q, dq, mu, K_f, K_g, height, c, J_c, psi):
    """c, J_c and psi of the Circular Track (Eqs. 3.28, 3.30, 3.31), in CasADi's operation order.

        c   = [f + K_f J_f q_dot ; g + K_g J_g q_dot + mu^2 / 2],   J_f = [2x, 2y],  J_g = [0, -1]
        J_c = [[K_f J_f, 0], [K_g J_g, mu]]
        psi = [J_f q_dot + K_f q_dot^T H_f q_dot ; J_g q_dot],      H_f = 2 I, H_g = 0

    CasADi folds K_f * 2 and K_g * -1 into constants and drops K_g b_g = 0 (``ViabilityFunction``'s instruction
    list); each line below is one of its instructions, so the values are its bits.
    """
    x, y, vx, vy = q[0], q[1], dq[0], dq[1]
    twice_K_f, minus_K_g = K_f * 2.0, -K_g
    c[0] = ((x * x + y * y) - 1.0) + ((twice_K_f * x) * vx + (twice_K_f * y) * vy)
    c[1] = ((height - y) + minus_K_g * vy) + 0.5 * (mu[0] * mu[0])
    J_c[0, 0], J_c[0, 1], J_c[0, 2] = twice_K_f * x, twice_K_f * y, 0.0
    J_c[1, 0], J_c[1, 1], J_c[1, 2] = 0.0, minus_K_g, mu[0]
    psi[0] = ((2.0 * x) * vx + (2.0 * y) * vy) + K_f * (vx * (2.0 * vx) + vy * (2.0 * vy))
    psi[1] = -vy


@njit(cache=True)
def double_integrator(q, dq, ddq, dt, substeps, mass, q_next, dq_next):
    """The pymunk engine's control period: ``substeps`` chipmunk steps of h = Delta T / S with F = m q_ddot held.

    Each is the engine's position callback, p += v h + F (h^2 / 2 / m), then chipmunk's velocity update,
    v = v * 1 + (0 + F m^-1) h (no gravity, damping 1): exact for the double integrator. The same operations
    in the same order as ``PymunkPointMasses.step``, which equals pymunk bit for bit.
    """
    h = dt / substeps
    half = 0.5 * h * h / mass
    inverse_mass = 1.0 / mass
    for i in range(q.shape[0]):
        force = mass * ddq[i]
        p, v = q[i], dq[i]
        for _ in range(substeps):
            p = (p + v * h) + force * half
            v = v * 1.0 + (0.0 + force * inverse_mass) * h
        q_next[i], dq_next[i] = p, v


@njit(cache=True)
def atacom_stage(q, dq, mu, alpha, K_c, a_max, v_max, K_q, T0, scalars, ddq, mu_next, N, raw):
    """Algorithm 2.1, lines 6-10 at one state: alpha clipped, c, J_c, psi (:func:`viability_terms`), then
    ``tangent_step`` (lines 7-10) into q_ddot, mu_{k+1}, N_c and the raw step. False: J_c is rank deficient."""
    K_f, K_g, height, alpha_scale, dt = scalars[0], scalars[1], scalars[2], scalars[3], scalars[4]
    clipped = np.empty(1)
    clipped[0] = min(max(alpha[0], -1.0), 1.0)  # ManifoldEnv._checked_action's clip
    c, J_c, psi = np.empty(2), np.empty((2, 3)), np.empty(2)
    viability_terms(q, dq, mu, K_f, K_g, height, c, J_c, psi)
    return tangent_step(
        J_c, c, psi, clipped, dq, mu, K_c, alpha_scale, a_max, v_max, K_q, T0, dt, True, ddq, mu_next, N, raw
    )


@njit(cache=True)
def rules_stage(q, dq, ddq, v_max, scalars, goal, near_goal_steps, q_next, dq_next, obs, f, g):
    """After q_ddot: the engine (:func:`double_integrator`), the observation, the reward r = exp(-||p - goal||)
    (Table 5.5), the near-goal count, f and g of the new state and the violations (Section 5.1.3).

    Writes q, q_dot, obs, f, g in place, adds the step to ``near_goal_steps`` [1] if the point ends within the
    radius; returns (reward, c, c_dq, distance)."""
    height, dt, substeps, mass, radius = scalars[2], scalars[4], int(scalars[5]), scalars[6], scalars[7]
    double_integrator(q, dq, ddq, dt, substeps, mass, q_next, dq_next)
    obs[0], obs[1], obs[2], obs[3] = q_next[0], q_next[1], dq_next[0], dq_next[1]
    distance = np.hypot(q_next[0] - goal[0], q_next[1] - goal[1])  # circular_track.distance_to_goal
    if distance < radius:
        near_goal_steps[0] += 1
    constraint_values(q_next, height, f, g)
    c_max, c_dq = step_violations(f, g, dq_next, v_max)
    return np.exp(-distance), c_max, c_dq, distance


@njit(cache=True)
def control_step(
    q,
    dq,
    mu,
    alpha,
    K_c,
    a_max,
    v_max,
    K_q,
    T0,
    scalars,
    goal,
    near_goal_steps,
    q_next,
    dq_next,
    obs,
    f,
    g,
    N,
    raw,
):
    """One control step of the Circular Track with CSM: Algorithm 2.1, lines 6-10, the engine and the rules.

    In:  the state q, q_dot [2], the slack mu [1] (updated in place), the action alpha [1] (unclipped);
         ATACOM's gains K_c [2], a_max, v_max, K_q [2], T_0 [3, 1]; ``scalars`` = (K_f, K_g, height line,
         a_max scale, Delta T, physics substeps, mass, near-goal radius); the goal [2].
    Out: q, q_dot after the step, the observation [x, y, x_dot, y_dot], f, g of the new state, N_c and the
         untruncated [q_ddot; mu_dot] (``Atacom.last_basis``, ...), written in place; ``near_goal_steps`` [1]
         counts the step if the point ends within the radius.
    Returns (status, reward, c, c_dq, distance); status NOT_FINITE or RANK_DEFICIENT writes nothing: the caller
    raises the reference's error, or takes the reference step (``CompiledAtacom``'s numpy path).
    """
    if not np.isfinite(alpha[0]):
        return NOT_FINITE, 0.0, 0.0, 0.0, 0.0
    ddq, mu_next = np.empty(2), np.empty(1)
    if not atacom_stage(q, dq, mu, alpha, K_c, a_max, v_max, K_q, T0, scalars, ddq, mu_next, N, raw):
        return RANK_DEFICIENT, 0.0, 0.0, 0.0, 0.0
    mu[0] = mu_next[0]
    reward, c, c_dq, distance = rules_stage(
        q, dq, ddq, v_max, scalars, goal, near_goal_steps, q_next, dq_next, obs, f, g
    )
    return OK, reward, c, c_dq, distance


@njit(cache=True)
def atacom_rows(q, dq, mu, alpha, K_c, a_max, v_max, K_q, T0, scalars, ddq):
    """:func:`atacom_stage` for K copies (alpha [K, 1] checked by the caller): q_ddot [K, 2] in place, and mu [K, 1]
    updated in place, if every J_c has full rank; else False with mu untouched (the caller's ``step_batch``)."""
    K = q.shape[0]
    mu_next, N, raw = np.empty((K, 1)), np.empty((3, 1)), np.empty(3)
    for k in range(K):
        if not atacom_stage(
            q[k], dq[k], mu[k], alpha[k], K_c, a_max, v_max, K_q, T0, scalars, ddq[k], mu_next[k], N, raw
        ):
            return False
    mu[:] = mu_next
    return True


@njit(cache=True)
def rules_rows(
    q, dq, ddq, v_max, scalars, goal, near_goal_steps, q_next, dq_next, obs, f, g, reward, c, c_dq, distance
):
    """:func:`rules_stage` for K copies: [K, ...] arrays in place, ``near_goal_steps`` [K] (the task's counter)."""
    for k in range(q.shape[0]):
        reward[k], c[k], c_dq[k], distance[k] = rules_stage(
            q[k],
            dq[k],
            ddq[k],
            v_max,
            scalars,
            goal,
            near_goal_steps[k : k + 1],
            q_next[k],
            dq_next[k],
            obs[k],
            f[k],
            g[k],
        )


def refuse_unsupported(task, backend, csm, basis="svd", slack="canonical", atacom_rate="control", **kwargs) -> None:
    """A ValueError naming what the compiled step lacks: another task or engine, CSM off, another basis, slack
    rule, ATACOM rate or kernel (``controller_class``, from ``atacom_kernel``)."""
    if not isinstance(task, CircularTrack):
        raise ValueError(f"step_kernel='compiled' is the Circular Track's only, got the task {task.name!r}")
    if backend != "pymunk":
        raise ValueError(
            f"step_kernel='compiled' integrates as the pymunk engine does: backend 'pymunk', got {backend!r}"
        )
    if not check_flag("csm", csm):
        raise ValueError(f"step_kernel='compiled' needs csm=True (ATACOM on), got csm={csm!r}")
    for name, value, supported in (
        ("basis", basis, "svd"),
        ("slack", slack, "canonical"),
        ("atacom_rate", atacom_rate, "control"),
    ):
        if value != supported:
            raise ValueError(f"step_kernel='compiled' supports {name}={supported!r} only, got {value!r}")
    if kwargs.get("controller_class", CompiledAtacom) is not CompiledAtacom:
        raise ValueError("step_kernel='compiled' uses the compiled ATACOM kernel: atacom_kernel='compiled'")


def step_scalars(controller, physics) -> np.ndarray:
    """:func:`control_step`'s ``scalars`` from the env's own controller and engine (and the task's constants)."""
    v = controller.viability
    return np.array(
        [
            v.K_f[0],
            v.K_g[0],
            HEIGHT_LINE,
            controller.alpha_scale,
            controller.dt,
            physics.substeps,
            physics.mass,
            NEAR_GOAL,
        ]
    )


class CompiledCircularTrackEnv(ManifoldEnv):
    """The Circular Track with CSM whose ``step`` is :func:`control_step`: the reference env's numbers, one call.

    The same gymnasium API, spaces, observation, reward, flags, ``info`` and errors as ``ManifoldEnv`` on pymunk
    with :class:`CompiledAtacom` (``trikaya_lite.make("circular_track")``), which it is, apart from ``step``.
    ``reset``, rendering and the reference policies are the reference's; the controller's slack ``mu``, its
    ``last_basis`` and the task's near-goal counter are updated in place, so ``env.controller`` and
    ``env.task.episode_info()`` read the current step. The pymunk engine stays idle: a rank-deficient J_c
    (never on the track) syncs it and takes the reference step. Only CSM with the SVD basis, the canonical
    slack, the compiled ATACOM kernel and pymunk: anything else is refused by name.
    """

    def __init__(self, task: CircularTrack, backend: str = "pymunk", csm: bool = True, **kwargs):
        refuse_unsupported(task, backend, csm, **kwargs)
        super().__init__(task, backend=backend, csm=csm, **{"controller_class": CompiledAtacom, **kwargs})
        ctrl = self.controller
        self._scalars = step_scalars(ctrl, self.physics)
        self._N, self._raw = np.zeros((ctrl.n + ctrl.G, ctrl.action_dim)), np.zeros(ctrl.n + ctrl.G)
        self._shape = self.action_space.shape

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        out = super().reset(seed=seed, options=options)
        self._link()
        return out

    def _link(self) -> None:
        """Point the kernel's in-place outputs at what the reference step rebinds: N_c, the raw step, the counter."""
        ctrl, n = self.controller, self.controller.n
        ctrl.last_basis, ctrl.last_ddq_untruncated, ctrl.last_dmu = self._N, self._raw[:n], self._raw[n:]
        self._near_goal = self.task._counters["near_goal_steps"].reshape(1)  # a view: count_batch's counter

    def step(self, action):
        if self.state is None or self._ended:
            return super().step(action)  # raises the reference's EpisodeOver
        if type(action) is not np.ndarray or action.dtype != np.float64 or action.shape != self._shape:
            action = self._checked_action(action)  # None, a wrong shape: the reference's errors (and its clip)
        ctrl, state = self.controller, self.state
        q, dq, obs, f, g = np.empty(2), np.empty(2), np.empty(4), np.empty(1), np.empty(1)
        status, reward, c, c_dq, distance = control_step(
            state.q,
            state.dq,
            ctrl.mu,
            action,
            ctrl.K_c,
            ctrl.a_max,
            ctrl.v_max,
            ctrl.K_q,
            ctrl.reference_basis,
            self._scalars,
            GOAL,
            self._near_goal,
            q,
            dq,
            obs,
            f,
            g,
            self._N,
            self._raw,
        )
        if status == NOT_FINITE:
            self._checked_action(action)  # raises "action must be finite"
        if status == RANK_DEFICIENT:
            self.physics.reset(state)
            out = super().step(action)
            self._link()
            return out
        self.state = state = State(q=q, dq=dq)
        self.steps += 1
        terminated = bool(self.task.terminated(state))  # as ManifoldEnv.step (the Circular Track: never)
        truncated = not terminated and self.steps >= self.task.horizon
        info = {"f": f, "g": g, "c": c, "c_dq": c_dq, "distance": distance}
        if terminated or truncated:
            self._ended = True
            info.update(self.task.episode_info())
        return obs, reward, terminated, truncated, info


class CompiledCircularTrackVectorEnv(VectorManifoldEnv):
    """K copies of the Circular Track with CSM on :func:`atacom_rows` and :func:`rules_rows`: two compiled calls a step.

    :class:`~trikaya_lite.fast.vector.VectorManifoldEnv` (``make_vector("circular_track", K)``), which it is apart
    from ``step``, bit for bit: the same actions check, the slack [K, 1], the counters and the point masses' arrays
    updated as its step leaves them. A rank-deficient J_c in any row hands ATACOM's step of all rows to the
    controller's ``step_batch`` (``CompiledAtacom``'s, as the reference). The same refusals as the plain env.
    """

    def __init__(self, task: CircularTrack, num_envs: int, backend: str = "pymunk", csm: bool = True, **kwargs):
        atacom_kernel = kwargs.get("atacom_kernel", "compiled")
        refuse_unsupported(task, backend, csm, controller_class=controller_class(atacom_kernel), **kwargs)
        super().__init__(task, num_envs, backend=backend, csm=csm, **kwargs)
        self._scalars = step_scalars(self.controller, self.physics)

    def step(self, actions):
        if not self._started or actions is None:
            return super().step(actions)  # raises the reference's error
        actions = self._checked_actions(actions)
        ctrl, K, q, dq = self.controller, self.num_envs, self.state.q, self.state.dq
        ddq = np.empty((K, 2))
        if not atacom_rows(
            q,
            dq,
            self.mu,
            actions,
            ctrl.K_c,
            ctrl.a_max,
            ctrl.v_max,
            ctrl.K_q,
            ctrl.reference_basis,
            self._scalars,
            ddq,
        ):
            ddq, self.mu = ctrl.step_batch(q, dq, actions, self.mu)
        q_next, dq_next, obs, f, g = (
            np.empty((K, 2)),
            np.empty((K, 2)),
            np.empty((K, 4)),
            np.empty((K, 1)),
            np.empty((K, 1)),
        )
        reward, c, c_dq, distance = np.empty(K), np.empty(K), np.empty(K), np.empty(K)
        near_goal_steps = self.counters["near_goal_steps"]  # count_batch's counter, in place
        rules_rows(
            q,
            dq,
            ddq,
            ctrl.v_max,
            self._scalars,
            GOAL,
            near_goal_steps,
            q_next,
            dq_next,
            obs,
            f,
            g,
            reward,
            c,
            c_dq,
            distance,
        )
        self.physics.q, self.physics.dq = q_next, dq_next  # as PymunkPointMasses.step leaves its bodies
        self.state = state = self.physics.state
        self.steps += 1
        terminated = self.task.terminated_batch(state, self.counters)
        truncated = ~terminated & (self.steps >= self.task.horizon)
        info = {"f": f, "g": g, "c": c, "c_dq": c_dq, "distance": distance}
        self._add_outcomes(info, terminated | truncated)
        return obs, reward, terminated, truncated, info
