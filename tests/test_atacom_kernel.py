"""ATACOM's compiled step (trikaya_lite.fast.atacom_kernel.CompiledAtacom) against Atacom's numpy path.

Same algorithm, other LAPACK calls and summation orders, so the two agree to rounding, not bit for
bit. Measured on AMD EPYC: 4.4e-16 relative on q_ddot, 8.9e-16 on N_c and mu over 300
random steps per task; the tolerance 1e-12 leaves room for another LAPACK build. Where the kernel
declines (rank-deficient J_c, the RCEF basis) both paths are the same numpy code, bit for bit.
"""

import numpy as np
import pytest

from trikaya_lite import make
from trikaya_lite.atacom import Atacom
from trikaya_lite.fast import CompiledAtacom
from trikaya_lite.tasks.circular_track import circular_track_constraints

STEP_RTOL = 1e-12


def visited_states(task, steps=150, seed=3):
    """(q, q_dot, mu, alpha) along a random-action rollout of the numpy-kernel env."""
    env = make(task, atacom_kernel="numpy")
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    states = []
    for _ in range(steps):
        alpha = rng.uniform(-1.2, 1.2, env.action_space.shape)
        states.append((env.state.q.copy(), env.state.dq.copy(), env.controller.mu.copy(), alpha))
        *_, terminated, truncated, _ = env.step(alpha)
        if terminated or truncated:
            env.reset()
    return states


@pytest.mark.parametrize("task", ["circular_track", "planar_hit", "planar_defend", "iiwa_hit"])
def test_compiled_step_agrees_with_numpy_step_to_rounding(task):
    compiled, numpy_path = (make(task, atacom_kernel=k).controller for k in ("compiled", "numpy"))
    for q, dq, mu, alpha in visited_states(task):
        out = []
        for controller in (compiled, numpy_path):
            controller.mu = mu.copy()
            ddq = controller.step(q, dq, alpha)
            out.append(
                (ddq, controller.mu, controller.last_basis, controller.last_ddq_untruncated, controller.last_dmu)
            )
        for got, expected in zip(*out):
            scale = 1.0 + np.abs(expected).max()
            assert np.abs(got - expected).max() <= STEP_RTOL * scale, (task, got, expected)


def test_compiled_episode_returns_what_the_numpy_episode_returns():
    """A whole Circular Track episode (1,000 steps, smooth dynamics): returns agree to 1e-9 relative."""
    returns = []
    for kernel in ("compiled", "numpy"):
        env = make("circular_track", atacom_kernel=kernel)
        obs, _ = env.reset(seed=11)
        tracker = env.task.reference_policies(env)["tracker"]
        total, done = 0.0, False
        while not done:
            obs, reward, terminated, truncated, _ = env.step(tracker(obs))
            total, done = total + reward, terminated or truncated
        returns.append(total)
    assert returns[0] == pytest.approx(returns[1], rel=1e-9)


def test_a_rank_deficient_state_takes_the_numpy_path_bit_for_bit():
    """At the circle's centre J_f = 0 and J_c loses a rank: the kernel declines, numpy's path answers."""
    q, dq, alpha = np.zeros(2), np.zeros(2), np.array([0.5])
    results = []
    for kernel in ("compiled", "numpy"):
        controller = make("circular_track", atacom_kernel=kernel).controller
        controller.mu = np.zeros(1)
        results.append((controller.step(q, dq, alpha), controller.mu.copy(), controller.last_basis.copy()))
    for got, expected in zip(*results):
        assert np.isfinite(got).all() and np.array_equal(got, expected)


def test_the_rcef_basis_is_always_the_numpy_path():
    kwargs = dict(dt=1 / 250, acc_max=10.0, vel_max=1.0, K_c=100.0, K_q=20.0, basis="rcef")
    compiled = CompiledAtacom(circular_track_constraints(), **kwargs)
    numpy_path = Atacom(circular_track_constraints(), **kwargs)
    q, dq = np.array([0.6, 0.8]), np.array([0.4, -0.3])
    for controller in (compiled, numpy_path):
        controller.reset(q, dq)
    assert np.array_equal(compiled.step(q, dq, np.array([0.7])), numpy_path.step(q, dq, np.array([0.7])))
    assert np.array_equal(compiled.mu, numpy_path.mu)


def test_make_picks_the_controller_by_kernel_and_names_an_unknown_one():
    assert type(make("circular_track").controller) is CompiledAtacom  # trikaya_lite.make's default
    assert type(make("circular_track", atacom_kernel="numpy").controller) is Atacom
    from trikaya_lite.tasks import make as make_reference

    assert type(make_reference("circular_track").controller) is Atacom  # the reference env: Algorithm 2.1 in numpy
    with pytest.raises(ValueError, match=r"atacom_kernel must be one of \('compiled', 'numpy'\), got 'fortran'"):
        make("circular_track", atacom_kernel="fortran")
