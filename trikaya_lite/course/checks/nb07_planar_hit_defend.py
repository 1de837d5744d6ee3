"""Graders of practice 07 (Planar Hit and Defend, Sections 5.4-5.5, Table 5.7): the before-the-hit reward
r_hit, hit detection from the engine's sub-steps, a scripted policy's alpha (``Atacom.alpha_for``) and the
goalkeeper's prediction of where the puck crosses its line (``PlanarDefend.predicted_y``).

Each checker uses the package's environment of the task and compares with its own method
(``PlanarHit.shaped_reward``, ``PlanarHit.after_step``, ``Atacom.alpha_for``, ``PlanarDefend.predicted_y``) on
the same inputs.
"""

from __future__ import annotations

import functools

import numpy as np

from .framework import _call, _close, _describe, _expect, checker

__all__ = ["check_shaped_reward", "check_detect_hit", "check_alpha_for", "check_predicted_y"]


@functools.lru_cache(maxsize=2)
def _env(task: str):
    """One environment per task, reset to seed 3 (its constraints and arm compile once for all checkers)."""
    from ... import make

    env = make(task)
    env.reset(seed=3)
    return env


def _planar_hit():
    """The Planar Hit task (``PlanarHit``) of :func:`_env`."""
    return _env("planar_hit").task


@checker("Exercise: the before-the-hit reward r_hit (Table 5.7)")
def check_shaped_reward(shaped_reward) -> int:
    """``shaped_reward(ee, puck, goal)`` -> r_hit = exp(-8 (d - 0.08)) clip(cos theta, 0, 1), compared with
    ``PlanarHit.shaped_reward`` of a state whose mallet is at ``ee``."""
    task = _planar_hit()
    rng = np.random.default_rng(7)
    # (q, the puck's offset from the mallet): in front of it, to the side, behind it (between puck and goal)
    poses = [
        (task.Q0, np.array([0.12, 0.0])),
        (task.Q0, np.array([0.1, 0.2])),
        (task.Q0, np.array([-0.1, 0.05])),
        (np.array([-0.6, 1.2, 1.3]), np.array([-0.2, -0.3])),
    ]
    poses += [(task.Q0 + rng.uniform(-0.3, 0.3, 3), rng.uniform(-0.3, 0.3, 2)) for _ in range(3)]
    for q, offset in poses:
        ee = task.arm.ee_position(q)
        puck = np.array([*(ee + offset), 0.0])
        goal = np.array(task.GOAL, dtype=float)
        args = {"ee": ee, "puck": puck[:2].copy(), "goal": goal}
        expected = task.shaped_reward(task.make_state(q, puck))
        to_puck, to_goal = puck[:2] - ee, goal - puck[:2]
        d = float(np.hypot(*to_puck))
        cos = float(to_puck @ to_goal) / (d * float(np.hypot(*to_goal)))
        hints = [
            (
                lambda got: cos < 0 and _close(got, [np.exp(-8 * (d - 0.08)) * cos]),
                "clip cos(theta) to [0, 1]: a mallet on the wrong side of the puck earns nothing, not a negative reward.",
            ),
            (
                lambda got: _close(got, [np.exp(-8 * d) * np.clip(cos, 0, 1)]),
                "the distance term is exp(-8 (d - 0.08)): the 0.08 m is the mallet and puck radii, where they touch.",
            ),
            (
                lambda got: _close(got, [np.exp(-8 * (d - 0.08)) * np.clip(-cos, 0, 1)]),
                "theta is the angle between puck - ee (mallet to puck) and goal - puck (puck to goal).",
            ),
            (
                lambda got: _close(got, [np.exp(-8 * (d**2 - 0.08)) * np.clip(cos, 0, 1)]),
                "d is the distance |puck - ee|, not its square.",
            ),
        ]
        _expect(
            _describe("shaped_reward", args),
            _call(shaped_reward, "shaped_reward", args),
            np.array([expected]),
            vector=True,
            atol=1e-9,
            hints=hints,
        )
    return len(poses)


def _substep_cases() -> list[np.ndarray]:
    """Sub-step puck velocities (S, 2): no hit, a hit that slows down, a clear hit, a hit along y only, exactly
    the threshold, a puck already moving."""
    return [
        np.zeros((5, 2)),
        np.array([[0.0, 0.0], [0.5, 0.1], [0.3, 0.05], [0.05, 0.01], [0.02, 0.0]]),  # hit, then slowed down
        np.array([[0.0, 0.0], [0.0, 0.0], [0.8, 0.1], [1.2, 0.2], [1.1, 0.2]]),
        np.array([[0.0, 0.0], [0.02, 0.35], [0.03, 0.5], [0.03, 0.5], [0.03, 0.5]]),
        np.array([[0.0, 0.0], [0.1, 0.0], [0.1, 0.0], [0.0, 0.1], [0.06, 0.08]]),
        np.array([[0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [-0.3, 0.05], [1.5, -0.4]]),
        np.array([[0.05, 0.05], [0.3, -0.2], [0.9, -0.6], [0.6, -0.4], [0.4, -0.3]]),
    ]


@checker("Exercise: hit detection from the engine's sub-steps (Table 5.7)")
def check_detect_hit(detect_hit) -> int:
    """``detect_hit(substep_velocities, hit_speed)`` -> (hit, v_x at the hit), compared with what
    ``PlanarHit.after_step`` records (``has_hit``, ``vel_hit_x``) for one control step with these sub-steps."""
    task = _planar_hit()
    cases = _substep_cases()
    for velocities in cases:
        state = task.make_state(task.Q0, (-0.4, 0.0, 0.0), (*velocities[-1], 0.0))
        task.on_reset(state)
        state.extra["puck_vel_substeps"] = velocities.copy()
        task.after_step(state)
        expected = np.array([float(task.has_hit), task.vel_hit_x])
        args = {"substep_velocities": velocities, "hit_speed": task.HIT_SPEED}
        call = _describe("detect_hit", args) + "\n  (compared as [hit, v_x at the hit], v_x = 0 without a hit)"
        got = _call(detect_hit, "detect_hit", args)
        if not isinstance(got, (tuple, list)) or len(got) != 2:
            raise AssertionError(f"{call}\n  expected a tuple (hit, vx_at_hit), got {type(got).__name__} {got!r}")
        hit, vx = got
        if not isinstance(hit, (bool, np.bool_)):
            raise AssertionError(f"{call}\n  expected hit to be True or False, got {type(hit).__name__} {hit!r}")
        speeds = np.hypot(velocities[:, 0], velocities[:, 1])
        fast = np.flatnonzero(speeds > task.HIT_SPEED)
        hints = [
            (
                lambda g: bool(g[0]) != bool(fast.size) and np.any(np.isclose(speeds, task.HIT_SPEED)),
                "a hit is a sub-step whose speed is strictly above hit_speed.",
            ),
            (
                lambda g: bool(g[0]) != bool(fast.size),
                "the puck's speed is the norm of (v_x, v_y): a puck hit sideways moves too.",
            ),
            (
                lambda g: fast.size > 1 and np.isclose(g[1], velocities[fast[-1], 0]),
                "the hit is the first sub-step above hit_speed; this is the last one.",
            ),
            (
                lambda g: fast.size > 0 and np.isclose(g[1], velocities[fast[0] - 1, 0]),
                "this is v_x one sub-step before the hit.",
            ),
            (
                lambda g: fast.size > 0 and np.isclose(g[1], velocities[-1, 0]),
                "this is v_x at the end of the control step; the hit's is at its first fast sub-step.",
            ),
        ]
        _expect(call, np.array([float(hit), float(vx)]), expected, atol=1e-12, hints=hints)
    return len(cases)


@functools.lru_cache(maxsize=1)
def _alpha_cases() -> tuple:
    """(controller, q, dq, ddq_desired) on Planar Hit and Defend: reachable targets and ones alpha must clip."""
    rng = np.random.default_rng(11)
    cases = []
    for task in ("planar_hit", "planar_defend"):
        env = _env(task)
        q0 = env.unwrapped.state.q.copy()
        for scale, _clips in ((0.5, False), (2.0, False), (40.0, True)):
            q = q0 + rng.uniform(-0.1, 0.1, q0.size)
            dq = rng.uniform(-scale / 4, scale / 4, q0.size)
            cases.append((env.controller, q, dq, rng.uniform(-scale, scale, q0.size)))
    return tuple(cases)


@checker("Exercise: a scripted policy's alpha for a desired joint acceleration (Atacom.alpha_for)")
def check_alpha_for(alpha_for) -> int:
    """``alpha_for(drift, N_c, alpha_scale, ddq_desired)`` -> alpha in [-1, 1]^(n-F), compared with
    ``Atacom.alpha_for(q, dq, ddq_desired)`` of the task's controller; ``drift`` and ``N_c`` come from
    ``Atacom.project(q, dq, 0)`` (Algorithm 2.1, Eq. 3.32: q_ddot = drift + N_c[:n] alpha_scale alpha)."""
    cases = _alpha_cases()
    for controller, q, dq, ddq in cases:
        drift, _, N_c = controller.project(q, dq, np.zeros(controller.action_dim))
        n, scale = controller.n, controller.alpha_scale
        expected = controller.alpha_for(q, dq, ddq)
        args = {"drift": drift.copy(), "N_c": N_c.copy(), "alpha_scale": scale, "ddq_desired": ddq.copy()}
        joints = N_c[:n] * scale

        def solve(A, b):
            return np.clip(np.linalg.lstsq(A, b, rcond=None)[0], -1.0, 1.0)

        hints = [
            (
                lambda got: np.abs(got).max() > 1 + 1e-9,
                "alpha lives in [-1, 1]: clip the least-squares solution (the action space of the ManifoldEnv).",
            ),
            (
                lambda got: _close(got, solve(joints, ddq)),
                "the drift term is part of q_ddot whatever alpha is: solve N_c alpha_scale alpha = ddq_desired - drift.",
            ),
            (
                lambda got: _close(got, solve(N_c[:n], ddq - drift)),
                "alpha is scaled by alpha_scale (a_max) in q_ddot; divide it out.",
            ),
            (
                lambda got: _close(got, np.clip(N_c[:n].T @ (ddq - drift) / scale, -1, 1)),
                "N_c is orthonormal over all its rows (joints and slacks), not over the joint rows alone: N_c[:n]^T is "
                "not its inverse there; solve the least-squares problem.",
            ),
        ]
        _expect(
            _describe("alpha_for", args),
            _call(alpha_for, "alpha_for", args),
            expected,
            atol=1e-8,
            vector=True,
            hints=hints,
        )
    return len(cases)


def _planar_defend():
    """The Planar Defend task (``PlanarDefend``) of :func:`_env`."""
    return _env("planar_defend").task


@checker("Exercise: where the puck crosses the goalkeeper's line, off the side rims (Planar Defend)")
def check_predicted_y(predicted_y) -> int:
    """``predicted_y(puck, vel, x_line, half_width)`` -> y where the puck's centre crosses x = x_line, mirrored off
    the rims at y = +-half_width, compared with ``PlanarDefend.predicted_y`` (half_width = y_side - puck radius)."""
    task = _planar_defend()
    half = task.model.y_side - task.model.puck_radius
    x_line = task.DEFEND_X
    cases = [
        ((0.5, 0.1), (-1.0, 0.0)),  # straight at us
        ((0.5, 0.1), (-1.0, 0.2)),  # no bounce
        ((0.6, 0.3), (-1.0, 0.5)),  # one bounce off the +y rim
        ((0.7, -0.35), (-0.4, -1.0)),  # several bounces
        ((0.4, -0.2), (-0.5, 3.0)),  # many bounces
        ((0.3, 0.2), (0.8, 0.4)),  # moving away: the current y
        ((-0.7, 0.1), (-1.0, 0.3)),
    ]  # already past the line
    for puck, vel in cases:
        puck, vel = np.array(puck), np.array(vel)
        args = {"puck": puck, "vel": vel, "x_line": x_line, "half_width": half}
        expected = task.predicted_y(puck, vel, x_line)
        t = (x_line - puck[0]) / vel[0] if vel[0] != 0 else np.inf
        straight = puck[1] + vel[1] * t
        hints = [
            (
                lambda got: vel[0] >= 0 and not np.isclose(got, puck[1]),
                "a puck moving away from us (v_x >= 0) never crosses our line: return its current y.",
            ),
            (
                lambda got: t <= 0 and not np.isclose(got, puck[1]),
                "a puck already past the line (its time to reach it is negative) stays where it is: return its y.",
            ),
            (
                lambda got: abs(straight) > half and _close(got, [straight]),
                "the rims reflect the puck: y beyond +-half_width comes back like a mirror image.",
            ),
            (
                lambda got: abs(straight) > 3 * half and _close(got, [np.sign(straight) * 2 * half - straight]),
                "one mirror is not enough: the puck may bounce off both rims several times (the path is periodic, "
                "with period 4 half_width).",
            ),
        ]
        _expect(
            _describe("predicted_y", args),
            _call(predicted_y, "predicted_y", args),
            np.array([expected]),
            vector=True,
            atol=1e-9,
            hints=hints,
        )
    return len(cases)
