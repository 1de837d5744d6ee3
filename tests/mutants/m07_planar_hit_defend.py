"""Mutants of practice 07: the before-the-hit reward, hit detection from the sub-steps, a scripted policy's alpha."""

import numpy as np


def _parts(ee, puck, goal):
    to_puck, to_goal = puck - ee, goal - puck
    d = np.hypot(*to_puck)
    return d, to_puck @ to_goal / (d * np.hypot(*to_goal))


def reward_unclipped(ee, puck, goal):
    """Forgets the clip: a mallet on the wrong side of the puck is paid a negative reward."""
    d, cos = _parts(ee, puck, goal)
    return np.exp(-8.0 * (d - 0.08)) * cos


def reward_without_contact_offset(ee, puck, goal):
    """exp(-8 d): forgets that mallet and puck touch at 0.08 m."""
    d, cos = _parts(ee, puck, goal)
    return np.exp(-8.0 * d) * np.clip(cos, 0.0, 1.0)


def reward_angle_from_the_puck(ee, puck, goal):
    """Measures theta from ee - puck (puck to mallet) instead of puck - ee."""
    d, cos = _parts(ee, puck, goal)
    return np.exp(-8.0 * (d - 0.08)) * np.clip(-cos, 0.0, 1.0)


def hit_at_or_above(substep_velocities, hit_speed):
    """>= instead of >: a puck at exactly hit_speed counts as hit."""
    speeds = np.hypot(substep_velocities[:, 0], substep_velocities[:, 1])
    fast = np.flatnonzero(speeds >= hit_speed)
    return (True, float(substep_velocities[fast[0], 0])) if fast.size else (False, 0.0)


def hit_from_vx_only(substep_velocities, hit_speed):
    """Looks at |v_x| only: a puck hit sideways is missed."""
    fast = np.flatnonzero(np.abs(substep_velocities[:, 0]) > hit_speed)
    return (True, float(substep_velocities[fast[0], 0])) if fast.size else (False, 0.0)


def hit_velocity_at_the_end(substep_velocities, hit_speed):
    """Detects the hit but records v_x at the end of the control step, not at the first fast sub-step."""
    speeds = np.hypot(substep_velocities[:, 0], substep_velocities[:, 1])
    fast = np.flatnonzero(speeds > hit_speed)
    return (True, float(substep_velocities[-1, 0])) if fast.size else (False, 0.0)


def hit_last_fast_substep(substep_velocities, hit_speed):
    """Takes the last fast sub-step instead of the first."""
    speeds = np.hypot(substep_velocities[:, 0], substep_velocities[:, 1])
    fast = np.flatnonzero(speeds > hit_speed)
    return (True, float(substep_velocities[fast[-1], 0])) if fast.size else (False, 0.0)


def alpha_unclipped(drift, N_c, alpha_scale, ddq_desired):
    """The least-squares alpha without the clip to [-1, 1]."""
    n = len(drift)
    return np.linalg.lstsq(N_c[:n] * alpha_scale, ddq_desired - drift, rcond=None)[0]


def alpha_without_drift(drift, N_c, alpha_scale, ddq_desired):
    """Solves for ddq_desired itself, as if the drift were not part of q_ddot."""
    n = len(drift)
    return np.clip(np.linalg.lstsq(N_c[:n] * alpha_scale, ddq_desired, rcond=None)[0], -1.0, 1.0)


def alpha_without_scale(drift, N_c, alpha_scale, ddq_desired):
    """Forgets that alpha is scaled by a_max in q_ddot."""
    n = len(drift)
    return np.clip(np.linalg.lstsq(N_c[:n], ddq_desired - drift, rcond=None)[0], -1.0, 1.0)


def alpha_by_projection(drift, N_c, alpha_scale, ddq_desired):
    """Projects with N_c[:n]^T as if the joint rows alone were orthonormal."""
    n = len(drift)
    return np.clip(N_c[:n].T @ (ddq_desired - drift) / alpha_scale, -1.0, 1.0)


MUTANTS = {
    "check_shaped_reward": [reward_unclipped, reward_without_contact_offset, reward_angle_from_the_puck],
    "check_detect_hit": [hit_at_or_above, hit_from_vx_only, hit_velocity_at_the_end, hit_last_fast_substep],
    "check_alpha_for": [alpha_unclipped, alpha_without_drift, alpha_without_scale, alpha_by_projection],
}


def crossing_without_rims(puck, vel, x_line, half_width):
    """A straight line: forgets that the side rims reflect the puck."""
    if vel[0] >= 0:
        return float(puck[1])
    t = (x_line - puck[0]) / vel[0]
    return float(puck[1] + vel[1] * t) if t > 0 else float(puck[1])


def crossing_one_mirror(puck, vel, x_line, half_width):
    """Reflects once off the nearer rim, not as often as the puck bounces."""
    if vel[0] >= 0:
        return float(puck[1])
    t = (x_line - puck[0]) / vel[0]
    if t <= 0:
        return float(puck[1])
    y = puck[1] + vel[1] * t
    return float(np.sign(y) * 2 * half_width - y if abs(y) > half_width else y)


def crossing_ignores_direction(puck, vel, x_line, half_width):
    """Extrapolates whichever way the puck moves, even away from us (backwards in time)."""
    t = (x_line - puck[0]) / vel[0]
    y = (puck[1] + vel[1] * t + half_width) % (4 * half_width)
    return float((y if y < 2 * half_width else 4 * half_width - y) - half_width)


MUTANTS["check_predicted_y"] = [crossing_without_rims, crossing_one_mirror, crossing_ignores_direction]
