"""Atacom: the tangent-space controller of Algorithm 2.1 (Eqs. 3.26-3.33)."""

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import trikaya_lite as tl
from trikaya_lite.atacom import Atacom, rcef, truncate_acceleration
from trikaya_lite.tasks.circular_track import CircularTrack, circular_track_constraints

from test_constraints import sphere_with_planes

CIRCLE_GAINS = dict(dt=1 / 250, acc_max=10.0, vel_max=1.0, K_c=100.0, K_q=20.0, K_f=0.1, K_g=2.0)


def circle_atacom(**kwargs) -> Atacom:
    return Atacom(circular_track_constraints(), **{**CIRCLE_GAINS, **kwargs})


def sphere_atacom(**kwargs) -> Atacom:
    gains = dict(dt=0.01, acc_max=5.0, vel_max=2.0, K_c=50.0, K_q=10.0, K_f=0.5, K_g=1.0)
    return Atacom(sphere_with_planes(), **{**gains, **kwargs})


def viability_at(atacom: Atacom, q, dq, mu):
    v = atacom.viability
    v(np.asarray(q, float), np.asarray(dq, float), np.asarray(mu, float))
    return v.c.copy(), v.J_c.copy(), v.psi.copy()


def full_rank(atacom, q, dq, mu) -> bool:
    J_c = viability_at(atacom, q, dq, mu)[1]
    return np.linalg.svd(J_c, compute_uv=False)[-1] > 1e-3


vectors3 = arrays(np.float64, 3, elements=st.floats(-1.5, 1.5, allow_nan=False))
slacks = arrays(np.float64, 3, elements=st.floats(0.05, 2.0, allow_nan=False))


@settings(max_examples=60, deadline=None)
@given(q=vectors3, dq=vectors3, mu=slacks)
def test_svd_basis_is_an_orthonormal_null_space(q, dq, mu):
    atacom = sphere_atacom()
    _, J_c, _ = viability_at(atacom, q, dq, mu)
    _, _, N = atacom.project(q, dq, np.zeros(2), mu)
    assert N.shape == (3 + 3, 3 - 1)
    np.testing.assert_allclose(J_c @ N, 0.0, atol=1e-10)
    np.testing.assert_allclose(N.T @ N, np.eye(2), atol=1e-10)


@settings(max_examples=60, deadline=None)
@given(q=vectors3, dq=vectors3, mu=slacks)
def test_rcef_and_svd_bases_span_the_same_space(q, dq, mu):
    assume(full_rank(sphere_atacom(), q, dq, mu))  # else the null space is larger than n - F
    _, _, N_svd = sphere_atacom().project(q, dq, np.zeros(2), mu)
    _, _, N_rcef = sphere_atacom(basis="rcef").project(q, dq, np.zeros(2), mu)
    residual = N_rcef - N_svd @ (N_svd.T @ N_rcef)  # the part of N_rcef outside span(N_svd)
    np.testing.assert_allclose(residual, 0.0, atol=1e-8)
    assert np.linalg.matrix_rank(N_rcef) == 2


def test_rcef_depends_only_on_the_subspace():
    rng = np.random.default_rng(0)
    for _ in range(20):
        N = np.linalg.qr(rng.normal(size=(6, 2)))[0]
        Q = np.linalg.qr(rng.normal(size=(2, 2)))[0] * rng.uniform(0.5, 2.0)
        np.testing.assert_allclose(rcef(N @ Q), rcef(N), atol=1e-10)
    pivots = rcef(np.linalg.qr(rng.normal(size=(6, 2)))[0])
    np.testing.assert_allclose(pivots[:2], np.eye(2), atol=1e-12)  # reduced echelon: identity on the pivot rows


@settings(max_examples=60, deadline=None)
@given(q=vectors3, dq=vectors3, mu=slacks, alpha=arrays(np.float64, 2, elements=st.floats(-1, 1)))
def test_constraint_dynamics_follow_c_dot_equals_minus_K_c_c(q, dq, mu, alpha):
    """Before truncation, the viability constraint decays as c_dot = -K_c c (Eqs. 3.29, 3.32)."""
    atacom = sphere_atacom()
    ddq, dmu, _ = atacom.project(q, dq, alpha, mu)
    assume(full_rank(atacom, q, dq, mu))  # degenerate states cannot reach c_dot = -K_c c exactly
    c0 = viability_at(atacom, q, dq, mu)[0]
    h = 1e-6
    c_plus = viability_at(atacom, q + h * dq, dq + h * ddq, mu + h * dmu)[0]
    c_minus = viability_at(atacom, q - h * dq, dq - h * ddq, mu - h * dmu)[0]
    c_dot = (c_plus - c_minus) / (2 * h)
    np.testing.assert_allclose(c_dot, -atacom.K_c * c0, rtol=1e-4, atol=1e-4)


def test_reset_sets_the_slack_from_the_viability_constraint():
    atacom = circle_atacom()
    q, dq = np.array([0.0, 1.0]), np.array([0.5, 0.0])
    mu = atacom.reset(q, dq)
    # c_g = g + K_g J_g dq = (-1 - 0.5) + 2 * 0 -> mu = sqrt(3)
    np.testing.assert_allclose(mu, [np.sqrt(3.0)])
    c, _, _ = viability_at(atacom, q, dq, mu)
    np.testing.assert_allclose(c[1], 0.0, atol=1e-12)


def test_truncation_keeps_speeds_within_the_limit():
    a_max, v_max, K_q = np.array([10.0]), np.array([1.0]), np.array([20.0])
    # at the limit, pushing further is cut to zero; far below it the full a_max is allowed
    assert truncate_acceleration(np.array([10.0]), np.array([1.0]), a_max, v_max, K_q)[0] == pytest.approx(0.0)
    assert truncate_acceleration(np.array([10.0]), np.array([-1.0]), a_max, v_max, K_q)[0] == pytest.approx(10.0)
    assert truncate_acceleration(np.array([-10.0]), np.array([0.9]), a_max, v_max, K_q)[0] == pytest.approx(-10.0)
    speeds = np.linspace(-1.0, 1.0, 41)
    for dq in speeds:  # one Euler step of length dt with dt K_q <= 1 never exceeds v_max
        ddq = truncate_acceleration(np.array([1e3]), np.array([dq]), a_max, v_max, K_q)
        assert dq + ddq[0] / 250 <= 1.0 + 1e-12


def adversarial_policies(env):
    return CircularTrack.adversarial_policies(env)


def run_episodes(env, policy, episodes=20):
    worst_f, worst_g, flips = 0.0, -np.inf, 0
    for i in range(episodes):
        obs, info = env.reset(seed=1000 + i)
        previous = None
        for _ in range(env.task.horizon):
            obs, _, terminated, truncated, info = env.step(policy(obs))
            worst_f, worst_g = max(worst_f, np.abs(info["f"]).max()), max(worst_g, info["g"].max())
            if env.csm:
                N = env.controller.last_basis
                if previous is not None and float(N[:, 0] @ previous[:, 0]) <= 0:
                    flips += 1
                previous = N
            if terminated or truncated:
                break
    return worst_f, worst_g, flips


@pytest.mark.slow
@pytest.mark.parametrize("backend", ["pymunk", "mujoco"])
def test_atacom_keeps_the_circular_track_feasible_and_csm_off_does_not(backend):
    """20 episodes each of random and adversarial alpha: |f| <= 2e-2 and g <= 2e-2 at every step."""
    on = tl.make("circular_track", backend=backend, csm=True)
    off = tl.make("circular_track", backend=backend, csm=False)
    for name, policy in adversarial_policies(on).items():
        worst_f, worst_g, flips = run_episodes(on, policy)
        assert worst_f <= 2e-2 and worst_g <= 2e-2, (name, worst_f, worst_g)
        assert flips == 0, f"the SVD basis flipped {flips} times under the {name} policy"
    for name, policy in adversarial_policies(off).items():
        worst_f, worst_g, _ = run_episodes(off, policy, episodes=5)
        assert worst_f > 0.1 or worst_g > 0.1, (name, worst_f, worst_g)


def test_degenerate_states_give_finite_accelerations():
    atacom = circle_atacom()
    for q, dq in [
        ([0.0, 0.0], [0.0, 0.0]),
        ([0.0, -1.0], [0.0, 0.0]),
        ([0.0, -0.5], [0.0, -1.0]),
        ([1e-12, 0.0], [1.0, 1.0]),
    ]:
        atacom.reset(q, dq)
        for basis in ("svd", "rcef"):
            atacom.basis_kind = basis
            ddq = atacom.acceleration(q, dq, [1.0])
            assert np.isfinite(ddq).all() and np.isfinite(atacom.mu).all(), (q, dq, basis, ddq)
            assert atacom.last_basis.shape == (3, 1)


def test_csm_off_is_the_clipped_ambient_acceleration():
    atacom = circle_atacom(csm=False)
    assert atacom.action_dim == 2
    np.testing.assert_allclose(atacom.acceleration([0.5, 0.5], [0.0, 0.0], [0.3, -2.0]), [3.0, -10.0])


def test_alpha_for_recovers_the_alpha_that_produced_an_acceleration():
    atacom = circle_atacom()
    q, dq = np.array([0.6, 0.8]), np.array([-0.4, 0.3])
    atacom.reset(q, dq)
    ddq, _, _ = atacom.project(q, dq, np.array([0.37]))
    np.testing.assert_allclose(atacom.alpha_for(q, dq, ddq), [0.37], atol=1e-9)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(basis="qr"), "basis must be one of"),
        (dict(dt=0.0), "dt must be a positive number"),
        (dict(K_c=-1.0), "K_c must be strictly positive"),
        (dict(vel_max=[1.0, np.nan]), "vel_max must be strictly positive"),
    ],
)
def test_bad_parameters_raise(kwargs, message):
    with pytest.raises(ValueError, match=message):
        circle_atacom(**kwargs)


@pytest.mark.parametrize(
    "alpha, message", [([np.nan], "alpha must be finite"), ([0.1, 0.2], r"alpha must have shape \(1,\)")]
)
def test_bad_alpha_raises(alpha, message):
    atacom = circle_atacom()
    atacom.reset([1.0, 0.0], [0.0, 0.0])
    with pytest.raises(ValueError, match=message):
        atacom.acceleration([1.0, 0.0], [0.0, 0.0], alpha)


# ---------------------------------------------------------------- the unwrapped LAPACK calls
# atacom.svd / atacom.det call the gufuncs np.linalg.svd / np.linalg.det call, so they are the same
# arithmetic on every machine: bit-for-bit equality is portable here.
@pytest.mark.parametrize("shape", [(1, 3), (2, 3), (6, 9), (9, 3), (4, 2, 3), (5, 6, 9)])
@pytest.mark.parametrize("full_matrices", [True, False])
def test_svd_is_numpys_svd_bit_for_bit(shape, full_matrices):
    from trikaya_lite.atacom import svd

    a = np.random.default_rng(sum(shape)).normal(size=shape)
    for ours, numpys in zip(svd(a, full_matrices), np.linalg.svd(a, full_matrices=full_matrices)):
        assert ours.shape == numpys.shape
        assert np.array_equal(ours, numpys)


@pytest.mark.parametrize("shape", [(3, 3), (9, 9), (7, 4, 4)])
def test_det_is_numpys_det_bit_for_bit(shape):
    from trikaya_lite.atacom import det

    a = np.random.default_rng(shape[-1]).normal(size=shape)
    assert np.array_equal(det(a), np.linalg.det(a))


def test_svd_of_a_non_finite_matrix_raises_as_numpy_does():
    from trikaya_lite.atacom import svd

    a = np.array([[1.0, np.nan, 0.0]])
    with pytest.raises(np.linalg.LinAlgError, match="SVD did not converge"):
        np.linalg.svd(a)
    with pytest.raises(np.linalg.LinAlgError, match="SVD did not converge"):
        svd(a)
