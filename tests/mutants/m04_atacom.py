"""Mutants of notebook 04: J_c, the null-space basis, the tangent-space acceleration, the canonical slack."""

import numpy as np


def jacobian_without_gains(J_f, J_g, mu, K_f, K_g):
    """Eq. 3.21 (position level) instead of Eq. 3.30: forgets K_f and K_g."""
    F, G = len(K_f), len(K_g)
    return np.block([[J_f, np.zeros((F, G))], [J_g, np.diag(mu)]])


def jacobian_slack_squared(J_f, J_g, mu, K_f, K_g):
    """Differentiates mu^2 / 2 to mu^2 / 2."""
    F, G = len(K_f), len(K_g)
    return np.block([[np.diag(K_f) @ J_f, np.zeros((F, G))], [np.diag(K_g) @ J_g, np.diag(mu**2 / 2)]])


def jacobian_slack_on_equalities(J_f, J_g, mu, K_f, K_g):
    """Puts diag(mu) on every row, equality rows included (and drops it from the inequality rows)."""
    F, G = len(K_f), len(K_g)
    top = np.hstack((np.diag(K_f) @ J_f, np.eye(F, G) * mu[:F] if G else np.zeros((F, 0))))
    return np.vstack((top, np.hstack((np.diag(K_g) @ J_g, np.zeros((G, G))))))


def jacobian_gains_on_columns(J_f, J_g, mu, K_f, K_g):
    """Scales columns instead of rows: J_f K instead of K J_f (only defined when shapes allow)."""
    F, G = len(K_f), len(K_g)
    n = J_f.shape[1]
    scale = np.resize(np.concatenate((K_f, K_g)), n)
    return np.block([[J_f * scale, np.zeros((F, G))], [J_g * scale, np.diag(mu)]])


def null_space_row_space(J_c):
    """Takes the first right-singular vectors (the row space) instead of the last."""
    U, s, Vh = np.linalg.svd(J_c)
    k = J_c.shape[1] - np.linalg.matrix_rank(J_c)
    return Vh[:k].T


def null_space_not_transposed(J_c):
    """Returns the rows of V^T as they are: basis vectors as rows."""
    U, s, Vh = np.linalg.svd(J_c)
    return Vh[np.linalg.matrix_rank(J_c) :]


def null_space_unnormalised(J_c):
    """A null-space basis that is not orthonormal (columns scaled by 2)."""
    U, s, Vh = np.linalg.svd(J_c)
    return 2.0 * Vh[np.linalg.matrix_rank(J_c) :].T


def acceleration_drift_sign(J_c, c, psi, N_c, alpha, K_c, a_max):
    """+J_c^+ instead of -J_c^+."""
    return np.linalg.pinv(J_c) @ (K_c * c + psi) + N_c @ (a_max * alpha)


def acceleration_no_error_correction(J_c, c, psi, N_c, alpha, K_c, a_max):
    """Eq. 3.32 without the K_c c term."""
    return -np.linalg.pinv(J_c) @ psi + N_c @ (a_max * alpha)


def acceleration_transpose_not_pinv(J_c, c, psi, N_c, alpha, K_c, a_max):
    """J_c^T in place of the pseudo-inverse."""
    return -J_c.T @ (K_c * c + psi) + N_c @ (a_max * alpha)


def acceleration_unscaled_alpha(J_c, c, psi, N_c, alpha, K_c, a_max):
    """Forgets to scale alpha by a_max."""
    return -np.linalg.pinv(J_c) @ (K_c * c + psi) + N_c @ alpha


def slack_signed(mu, mu_dot, dt):
    """Algorithm 2.1, line 10 as printed: mu may cross zero."""
    return mu + mu_dot * dt


def slack_clamped(mu, mu_dot, dt):
    """Clamps at zero instead of reflecting (mu^2 / 2, so c, jumps)."""
    return np.maximum(mu + mu_dot * dt, 0.0)


def slack_reflected_before_the_step(mu, mu_dot, dt):
    """Takes |mu| of the old slack, then steps: the new one can still be negative."""
    return np.abs(mu) + mu_dot * dt


def slack_without_dt(mu, mu_dot, dt):
    """Adds the rate itself, not rate times the control period."""
    return np.abs(mu + mu_dot)


MUTANTS = {
    "check_constraint_jacobian": [
        jacobian_without_gains,
        jacobian_slack_squared,
        jacobian_slack_on_equalities,
        jacobian_gains_on_columns,
    ],
    "check_null_space": [null_space_row_space, null_space_not_transposed, null_space_unnormalised],
    "check_tangent_acceleration": [
        acceleration_drift_sign,
        acceleration_no_error_correction,
        acceleration_transpose_not_pinv,
        acceleration_unscaled_alpha,
    ],
    "check_canonical_slack_step": [slack_signed, slack_clamped, slack_reflected_before_the_step, slack_without_dt],
}
