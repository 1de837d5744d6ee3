"""The Circular Track (thesis Section 5.3, Table 5.5): drive a point along the unit circle to (1, 0).

    q = (x, y),  observation [x, y, x_dot, y_dot]
    f(q)  = x^2 + y^2 - 1 = 0          (stay on the track)
    g1(q) = -y - 0.5 <= 0              (stay above the height line)
    |x_dot|, |y_dot| <= 1              (by acceleration truncation, Algorithm 2.1 line 9)
    r     = exp(-||p - (1, 0)||)
Episodes last 4 s at 1/250 s per step (Table 5.3) and end by truncation only.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from ..constraints import ConstraintSet
from .base import AtacomGains, ManifoldEnv, Physics, State, Task

GOAL = np.array([1.0, 0.0])
NEAR_GOAL = 0.05  # radius for the "time near the goal" outcome measure
HEIGHT_LINE = -0.5


def circular_track_constraints() -> ConstraintSet:
    """f = x^2 + y^2 - 1 and g1 = -y - 0.5 as CasADi expressions (Table 5.5)."""
    q = ca.SX.sym("q", 2)
    x, y = q[0], q[1]
    return ConstraintSet(q, f=[x**2 + y**2 - 1], g=[-y + HEIGHT_LINE], f_names=["circle"], g_names=["height"])


def distance_to_goal(q: np.ndarray) -> np.ndarray:
    """||p - (1, 0)|| for positions q of shape [..., 2] (the reward's distance, Table 5.5).

    One position [2] takes numpy scalars instead of 0-d arrays: the same C hypot on the same
    differences (the same numbers), at half the cost; the reward, the ``info`` and the counters
    each ask for it once per step.
    """
    if q.ndim == 1:
        return np.hypot(q[0] - GOAL[0], q[1] - GOAL[1])
    return np.hypot(q[..., 0] - GOAL[0], q[..., 1] - GOAL[1])


class CircularTrack(Task):
    """Table 5.5 with the reference gains K_f 0.1, K_g 2, K_c 100, K_q 20, a_max 10, v_max 1."""

    name = "circular_track"

    def __init__(
        self,
        dt: float = 1 / 250,
        duration: float = 4.0,
        gamma: float = 0.99,
        K_f: float = 0.1,
        K_g: float = 2.0,
        K_c: float = 100.0,
        K_q: float = 20.0,
        acc_max: float = 10.0,
        vel_max: float = 1.0,
    ):
        self.dt = dt
        self.horizon = round(duration / dt)
        self.gamma = gamma
        self.constraints = circular_track_constraints()
        self.gains = AtacomGains(K_f=K_f, K_g=K_g, K_c=K_c, K_q=K_q, acc_max=acc_max, vel_max=vel_max)
        self.observation_low = np.array([-1.0, HEIGHT_LINE, -vel_max, -vel_max])
        self.observation_high = np.array([1.0, 1.0, vel_max, vel_max])
        self._counters = self.new_counters()

    def observation_limits(self, csm: bool) -> tuple[np.ndarray, np.ndarray]:
        """What the point can reach in one episode, from |p| = 1 and |v| <= v_max at the start.

        With ATACOM the state stays near the track; without it the acceleration a_max alone bounds
        it: |v| <= v_max + a_max T and |p| <= 1 + v_max T + a_max T^2 / 2 over an episode of T s.
        """
        v0, a, T = float(self.gains.vel_max), float(self.gains.acc_max), self.horizon * self.dt
        p_max, v_max = (1.5, 1.5 * v0) if csm else (1.0 + v0 * T + 0.5 * a * T * T, v0 + a * T)
        high = np.array([p_max, p_max, v_max, v_max])
        return -high, high

    def normalisation_bounds(self, csm: bool) -> tuple[np.ndarray, np.ndarray]:
        """With ATACOM: the track's box (Table 5.5). Without it: what the point reaches unpushed.

        Without CSM nothing holds the point on the track, and with the track's box a constant push
        fed the agent inputs of about 110 (docs/learning.md). The bounds here are what an episode of T s
        reaches without a sustained push: coasting at the largest start speed v_0 = v_max gives
        |p| <= 1 + v_0 T (exact for the zero policy), and a uniform random acceleration in
        [-a_max, a_max] (the warm-up's actions) moves the velocity as a random walk whose
        three-sigma spread after T s is a_max sqrt(3 T dt), so |v| <= v_0 + a_max sqrt(3 T dt).
        For T = 4 s, dt = 1/250: |p| <= 5, |v| <= 3.19. Measured (tests/test_circular_track.py):
        the zero, random and tracker policies stay within [-1, 1] after normalisation, a constant
        push of a_max / 2 within [-10, 10] (it drives the point 40 away from the track).
        """
        if csm:
            return super().normalisation_bounds(csm)
        v0, a, T = float(self.gains.vel_max), float(self.gains.acc_max), self.horizon * self.dt
        p, v = 1.0 + v0 * T, v0 + a * np.sqrt(3.0 * T * self.dt)
        return np.array([-p, -p, -v, -v]), np.array([p, p, v, v])

    # ------------------------------------------------------------------ the MDP
    def initial_state(self, rng: np.random.Generator) -> State:
        """A random point on the arc y > -0.5 with a tangent velocity of speed U(0, 1).

        As the reference: y ~ U(-0.5, 1), x = +-sqrt(1 - y^2). States whose viability constraint
        g + K_g g_dot <= 0 would be violated from the start (moving fast towards the height line
        right above it) are redrawn, so every episode starts feasible.
        """
        K_g = float(self.gains.K_g)
        while True:
            y = rng.uniform(HEIGHT_LINE, 1.0)
            x = rng.choice((-1.0, 1.0)) * np.sqrt(max(1.0 - y * y, 0.0))
            speed = rng.uniform(0.0, 1.0) * rng.choice((-1.0, 1.0))
            dq = speed * np.array([-y, x])
            if -y + HEIGHT_LINE + K_g * (-dq[1]) <= 0.0:
                return State(q=np.array([x, y]), dq=dq)

    # One definition per rule, on arrays of any leading shape: [2] for the env, [K, 2] for the vector env.
    def observe_batch(self, state: State, counters=None) -> np.ndarray:
        return np.concatenate((state.q, state.dq), axis=-1)

    def reward_batch(self, state: State, action: np.ndarray, counters=None) -> np.ndarray:
        return np.exp(-distance_to_goal(state.q))

    def step_info_batch(self, state: State, counters=None) -> dict[str, np.ndarray]:
        return {"distance": distance_to_goal(state.q)}

    def new_counters(self, shape=()) -> dict[str, np.ndarray]:
        return {"near_goal_steps": np.zeros(shape, dtype=np.int64)}

    def count_batch(self, counters: dict[str, np.ndarray], state: State) -> None:
        counters["near_goal_steps"] += distance_to_goal(state.q) < NEAR_GOAL

    def episode_info_of(self, counters: dict[str, np.ndarray], k=()) -> dict:
        return {"time_near_goal": float(counters["near_goal_steps"][k] * self.dt)}

    def observe(self, state: State) -> np.ndarray:
        return self.observe_batch(state)

    def reward(self, state: State, action: np.ndarray) -> float:
        return float(self.reward_batch(state, action))

    def on_reset(self, state: State) -> None:
        self._counters = self.new_counters()

    def after_step(self, state: State) -> None:
        self.count_batch(self._counters, state)

    def step_info(self, state: State) -> dict:
        return {"distance": float(distance_to_goal(state.q))}

    def episode_info(self) -> dict:
        return self.episode_info_of(self._counters)

    # ------------------------------------------------------------------ engines and drawing
    def make_vector_physics(self, backend: str, num_envs: int):
        """pymunk: K point masses as arrays, bit for bit the pymunk engine; MuJoCo: None (K engines side by side)."""
        if backend == "pymunk":
            from .physics.pymunk_point import PymunkPointMasses

            return PymunkPointMasses(self.dt, num_envs)
        return None

    def pymunk_physics(self) -> Physics:
        from .physics.pymunk_point import PymunkPointMass

        return PymunkPointMass(self.dt)

    def mujoco_physics(self) -> Physics:
        from .physics.mujoco_joints import MujocoJoints, load_asset

        model = load_asset("circular_track.xml")
        model.opt.timestep = self.dt
        return MujocoJoints(model, self.dt, n=2, camera="top")

    def draw(self, ax, state: State) -> None:
        """Track, height line, goal, point and its velocity arrows, as Fig. 5.1(a)."""
        from matplotlib.patches import Circle, Rectangle

        theta = np.linspace(0.0, 2 * np.pi, 200)
        ax.plot(np.cos(theta), np.sin(theta), color="tab:blue", lw=2, label="track")
        ax.axhline(HEIGHT_LINE, color="hotpink", lw=2, label="height line")
        ax.add_patch(Rectangle(GOAL - 0.06, 0.12, 0.12, color="tab:green", alpha=0.8, label="goal"))
        (x, y), (vx, vy) = state.q, state.dq
        ax.add_patch(Circle((x, y), 0.045, color="red", zorder=3))
        ax.arrow(x, y, 0.35 * vx, 0.0, width=0.012, color="black", zorder=4)
        ax.arrow(x, y, 0.0, 0.35 * vy, width=0.012, color="dimgray", zorder=4)
        ax.set_xlim(-1.35, 1.35)
        ax.set_ylim(-1.2, 1.35)

    # ------------------------------------------------------------------ baselines
    def reference_policies(self, env: ManifoldEnv) -> dict:
        """'zero', 'random', 'constant' and 'tracker' baselines for this env.

        'constant' is alpha = +0.5: with the SVD basis oriented by det([J_c; N_c^T]) > 0, positive
        alpha drives the point clockwise, towards the goal from the upper arc where most episodes
        start (without CSM: a constant push of +0.5 a_max along x and y).

        The tracker is a hand-written controller that drives the point along the track to the
        goal: a speed profile along the tangent, turned into alpha with ``Atacom.alpha_for``.
        """
        policies = super().reference_policies(env)
        shape = env.action_space.shape
        policies["constant"] = lambda obs: np.full(shape, 0.5)
        policies["tracker"] = lambda obs: self._tracker(env, obs)
        return policies

    @staticmethod
    def adversarial_policies(env: ManifoldEnv, seed: int = 7) -> dict:
        """'random', 'outward' and 'down': actions that push against the constraints.

        With CSM, alpha has the sign that moves the point outward (or down) as hard as the tangent
        space allows; without CSM, the ambient acceleration points straight outward (or down).
        Used to test that ATACOM keeps f and g satisfied whatever the policy does.
        """

        def push(direction_of):
            def policy(obs):
                q, dq = obs[:2], obs[2:]
                if not env.csm:
                    return direction_of(q)
                _, _, N = env.controller.project(q, dq, np.zeros(1))
                return np.sign(N[:2, 0] @ direction_of(q)) * np.ones(1)

            return policy

        rng = np.random.default_rng(seed)
        return {
            "random": lambda obs: rng.uniform(-1, 1, env.action_space.shape),
            "outward": push(lambda q: q / np.linalg.norm(q)),
            "down": push(lambda q: np.array([0.0, -1.0])),
        }

    @staticmethod
    def _tracker(env: ManifoldEnv, obs: np.ndarray, k_p: float = 3.0, k_v: float = 10.0) -> np.ndarray:
        q, dq = obs[:2], obs[2:]
        theta = np.arctan2(q[1], q[0])
        if theta < -np.pi / 2:  # the arc below the height line is cut: go round the long way
            theta += 2 * np.pi
        radial = q / max(np.linalg.norm(q), 1e-9)
        tangent = np.array([-radial[1], radial[0]])  # direction of increasing theta
        speed = float(dq @ tangent)
        target_speed = -np.clip(k_p * theta, -0.9, 0.9)
        ddq = k_v * (target_speed - speed) * tangent - speed**2 * radial
        if not env.csm:  # no manifold to lean on: hold the radius with a PD term as well
            ddq -= (40.0 * (np.linalg.norm(q) - 1.0) + 10.0 * float(dq @ radial)) * radial
        return env.controller.alpha_for(q, dq, ddq)
