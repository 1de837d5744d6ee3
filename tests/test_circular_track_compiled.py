"""The Circular Track's compiled control step (``make(..., step_kernel='compiled')``) equals the reference env bit for bit.

The reference is the default env, ``trikaya_lite.make("circular_track")``: pymunk and the compiled ATACOM kernel.
Every term of the compiled step is compared with ``==`` on the bytes (so the sign of a zero counts too), and whole
episodes step both envs side by side: observations, rewards, flags, every ``info`` value, the slack and N_c.
"""

import warnings

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import trikaya_lite as tl
from trikaya_lite.fast.circular_track_step import (
    CompiledCircularTrackEnv,
    constraint_values,
    double_integrator,
    viability_terms,
)
from trikaya_lite.tasks import ManifoldEnv, State
from trikaya_lite.tasks.base import EpisodeOver
from trikaya_lite.tasks.circular_track import HEIGHT_LINE, CircularTrack
from trikaya_lite.tasks.physics.pymunk_point import PymunkPointMass


def _bits(*arrays) -> bytes:
    return b"".join(np.asarray(a, dtype=np.float64).tobytes() for a in arrays)


def _pair(**config):
    return tl.make("circular_track", **config), tl.make("circular_track", step_kernel="compiled", **config)


def _states(rng, count):
    """States near and far from the track, with exact zeros among them (the sign of a zero is part of the bits)."""
    q, dq, mu = rng.uniform(-1.5, 1.5, (count, 2)), rng.uniform(-2, 2, (count, 2)), rng.uniform(0, 2, (count, 1))
    q[:50] /= np.linalg.norm(q[:50], axis=1, keepdims=True)
    dq[50:60], mu[60:70], q[70:75, 1] = 0.0, 0.0, HEIGHT_LINE
    dq[75:80] = -0.0
    return q, dq, mu


@pytest.mark.parametrize("gains", [{}, {"K_f": 0.37, "K_g": 1.3}])
def test_constraint_terms_are_casadis_bit_for_bit(gains):
    """viability_terms and constraint_values against the CasADi functions the reference env calls."""
    ctrl = tl.make("circular_track", **gains).controller
    v, cs = ctrl.viability, ctrl.constraints
    c, J_c, psi, f, g = np.empty(2), np.empty((2, 3)), np.empty(2), np.empty(1), np.empty(1)
    for q, dq, mu in zip(*_states(np.random.default_rng(0), 500)):
        v(q, dq, mu)
        viability_terms(q, dq, mu, v.K_f[0], v.K_g[0], HEIGHT_LINE, c, J_c, psi)
        assert _bits(c, J_c, psi) == _bits(v.c, v.J_c, v.psi), (q, dq, mu)
        constraint_values(q, HEIGHT_LINE, f, g)
        assert _bits(f, g) == _bits(*cs.values(q)), q


@pytest.mark.parametrize("substeps", [1, 3])
@pytest.mark.parametrize("mass", [1.0, 2.5])
def test_double_integrator_is_the_pymunk_engine(substeps, mass):
    engine = PymunkPointMass(1 / 250, substeps=substeps, mass=mass)
    rng = np.random.default_rng(substeps)
    q, dq = np.array([0.6, -0.8]), np.array([0.3, 0.2])
    engine.reset(State(q=q, dq=dq))
    q_next, dq_next = np.empty(2), np.empty(2)
    for ddq in rng.uniform(-12, 12, (300, 2)):
        state = engine.step(ddq)
        double_integrator(q, dq, ddq, 1 / 250, substeps, mass, q_next, dq_next)
        q, dq = q_next.copy(), dq_next.copy()
        assert _bits(q, dq) == _bits(state.q, state.dq)


def _same_step(a, b) -> None:
    (obs_a, r_a, te_a, tr_a, info_a), (obs_b, r_b, te_b, tr_b, info_b) = a, b
    assert _bits(obs_a) == _bits(obs_b) and obs_b.dtype == obs_a.dtype
    assert (r_a, te_a, tr_a) == (r_b, te_b, tr_b)
    assert type(r_b) is float and type(te_b) is bool and type(tr_b) is bool
    assert info_a.keys() == info_b.keys()
    for key in info_a:
        assert type(info_a[key]) is type(info_b[key]) and _bits(info_a[key]) == _bits(info_b[key]), key


def _random(rng):
    return lambda env, obs: rng.uniform(-1.3, 1.3, 1)  # beyond [-1, 1]: the clip is exercised


def _constant(value):
    return lambda env, obs: np.array([value])


def _baseline(name):
    """A task policy built for each env (the tracker and the pushes read ``env.controller``, its slack included)."""
    policies = {}

    def policy(env, obs):
        if id(env) not in policies:
            found = {**env.task.reference_policies(env), **CircularTrack.adversarial_policies(env)}
            policies[id(env)] = found[name]
        return policies[id(env)](obs)

    return policy


POLICIES = {
    "random": lambda: _random(np.random.default_rng(5)),
    "alpha +1": lambda: _constant(1.0),
    "alpha -1": lambda: _constant(-1.0),
    "tracker": lambda: _baseline("tracker"),
    "outward": lambda: _baseline("outward"),
    "down": lambda: _baseline("down"),
}


@pytest.mark.parametrize("policy", sorted(POLICIES))
def test_whole_episodes_equal_the_reference_env(policy):
    """Two seeded episodes and one unseeded after them (the reset stream goes on), each to its truncation."""
    envs = _pair()
    policies = [POLICIES[policy](), POLICIES[policy]()]  # one per env: the random one draws the same numbers
    for seed in (3, 11, None):
        starts = [env.reset(seed=seed) for env in envs]
        assert _bits(starts[0][0]) == _bits(starts[1][0])
        obs, steps = starts[0][0], 0
        while True:
            results = [env.step(p(env, obs)) for env, p in zip(envs, policies)]
            _same_step(*results)
            obs, steps = results[0][0], steps + 1
            if results[0][3]:
                break
        assert steps == envs[0].task.horizon
        ref, compiled = (env.controller for env in envs)
        assert _bits(ref.mu, ref.last_basis, ref.last_dmu) == _bits(compiled.mu, compiled.last_basis, compiled.last_dmu)
        assert envs[1].task.episode_info() == envs[0].task.episode_info()


def test_the_goal_is_reached_and_counted():
    """The tracker spends time near the goal, so the compiled near-goal counter is exercised, across resets."""
    envs = _pair()
    for seed in (0, 1):
        obs = [env.reset(seed=seed)[0] for env in envs]
        policies = [env.task.reference_policies(env)["tracker"] for env in envs]
        while True:
            results = [env.step(p(o)) for env, p, o in zip(envs, policies, obs)]
            _same_step(*results)
            obs = [r[0] for r in results]
            if results[0][3]:
                break
        assert results[1][4]["time_near_goal"] > 0.5


def test_a_rank_deficient_state_takes_the_reference_step():
    """At q = 0 (off the track) J_c loses a row: the compiled step hands the step to the reference env's path."""
    envs = _pair()
    for env in envs:
        env.reset(seed=2)
        env.state = State(q=np.zeros(2), dq=np.array([0.1, -0.2]))
        env.physics.reset(env.state)
    for action in ([0.5], [0.5], [-1.0]):
        _same_step(*(env.step(np.array(action)) for env in envs))


def _error(call):
    try:
        call()
    except Exception as error:  # noqa: BLE001 - the error itself is what is compared
        return type(error), str(error)
    return None


BAD_ACTIONS = [
    np.array([np.nan]),
    np.array([-np.inf]),
    np.array([np.nan], dtype=np.float32),
    None,
    np.zeros(2),
    np.zeros((1, 1)),
    [[0.1, 0.2]],
    "left",
]


def test_bad_input_gets_the_reference_errors():
    envs = _pair()
    assert _error(lambda: envs[0].step(np.zeros(1))) == _error(lambda: envs[1].step(np.zeros(1)))  # before reset
    for env in envs:
        env.reset(seed=4)
        env.step(np.array([0.2]))
    for action in BAD_ACTIONS:
        errors = [_error(lambda: env.step(action)) for env in envs]
        assert errors[0] is not None and errors[0] == errors[1], action
    _same_step(*(env.step(np.array([0.2])) for env in envs))  # a refused action left both states alone
    for good in (0.3, [0.3], np.float32(0.3), np.array([0.3], dtype=np.float32), np.array(0.3)):  # reshaped, cast
        _same_step(*(env.step(good) for env in envs))
    envs = _pair(duration=0.02)  # a horizon of 5 steps
    for env in envs:
        env.reset(seed=0)
        for _ in range(5):
            env.step(np.zeros(1))
    errors = [_error(lambda: env.step(np.zeros(1))) for env in envs]
    assert errors[0][0] is EpisodeOver and errors[0] == errors[1]


def test_passes_the_gymnasium_checker_without_warnings():
    env = tl.make("circular_track", step_kernel="compiled")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env, skip_render_check=True)


@pytest.mark.parametrize(
    "options, named",
    [
        ({"csm": False}, "csm"),
        ({"backend": "mujoco"}, "pymunk"),
        ({"task": "planar_hit"}, "Circular Track"),
        ({"slack": "signed"}, "slack"),
        ({"slack": "state"}, "slack"),
        ({"basis": "rcef"}, "basis"),
        ({"atacom_kernel": "numpy"}, "atacom_kernel"),
        ({"step_kernel": "numba"}, "step_kernel"),
        ({"csm": "yes"}, "csm"),
    ],
)
def test_what_it_does_not_support_is_refused_by_name(options, named):
    options = {"task": "circular_track", "step_kernel": "compiled", **options}
    with pytest.raises(ValueError, match=named):
        tl.make(options.pop("task"), **options)


def test_task_options_and_the_default_env():
    """Gains and the period reach the compiled step; the default stays the reference env (not a default)."""
    env = tl.make("circular_track", step_kernel="compiled", dt=1 / 100, K_f=0.3, K_g=1.5, seed=1)
    assert type(env) is CompiledCircularTrackEnv and env.steps == 0
    ref = tl.make("circular_track", dt=1 / 100, K_f=0.3, K_g=1.5, seed=1)
    for action in np.random.default_rng(0).uniform(-1, 1, (50, 1)):
        _same_step(ref.step(action), env.step(action))
    assert type(tl.make("circular_track")) is ManifoldEnv


# ---------------------------------------------------------------------- K copies (fast/vector.py)
def _vector_pair(K, **config):
    from trikaya_lite.fast import make_vector

    return make_vector("circular_track", K, **config), make_vector(
        "circular_track", K, step_kernel="compiled", **config
    )


def _same_vector_step(a, b) -> None:
    for x, y in zip(a[:4], b[:4]):
        assert x.dtype == y.dtype and x.shape == y.shape and x.tobytes() == y.tobytes()
    assert a[4].keys() == b[4].keys()
    for key in a[4]:
        assert a[4][key].dtype == b[4][key].dtype and a[4][key].tobytes() == b[4][key].tobytes(), key


@pytest.mark.parametrize("actions", ["random", "constant"])
def test_vector_env_equals_the_reference_vector_env(actions):
    """K = 4 copies, finished copies restarted by reset_mask (their episodes then end at different steps)."""
    venvs = _vector_pair(4, duration=0.4)
    rng = np.random.default_rng(7)
    starts = [venv.reset(seed=5) for venv in venvs]
    assert starts[0][0].tobytes() == starts[1][0].tobytes()
    for t in range(350):
        if actions == "random":
            action = rng.uniform(-1.3, 1.3, (4, 1))
        else:
            action = np.array([[1.0], [-1.0], [0.5], [-0.2]])
        results = [venv.step(action) for venv in venvs]
        _same_vector_step(*results)
        done = results[0][2] | results[0][3]
        if t % 37 == 0:
            done[t % 4] = True  # a copy restarted mid-episode
        if done.any():
            for venv in venvs:
                venv.reset(options={"reset_mask": done})
    assert venvs[0].mu.tobytes() == venvs[1].mu.tobytes()
    assert venvs[0].counters["near_goal_steps"].tobytes() == venvs[1].counters["near_goal_steps"].tobytes()


def test_vector_env_rank_deficient_row_and_bad_input():
    venvs = _vector_pair(3)
    assert _error(lambda: venvs[0].step(np.zeros((3, 1)))) == _error(lambda: venvs[1].step(np.zeros((3, 1))))
    for venv in venvs:
        venv.reset(seed=1)
        venv.physics.q[1] = 0.0  # copy 1 off the track at q = 0: its J_c loses a row
        venv.state = venv.physics.state
    for action in ([[0.3], [0.5], [-1.0]], [[0.1], [0.2], [0.3]]):
        _same_vector_step(*(venv.step(np.array(action)) for venv in venvs))
    for bad in (None, np.zeros((3, 2)), np.array([[0.0], [np.nan], [0.0]])):
        errors = [_error(lambda: venv.step(bad)) for venv in venvs]
        assert errors[0] is not None and errors[0] == errors[1], bad
    with pytest.raises(ValueError, match="Circular Track"):
        from trikaya_lite.fast import make_vector

        make_vector("planar_hit", 2, step_kernel="compiled")


@pytest.mark.slow
def test_a_training_run_on_the_compiled_step_logs_the_same_numbers(monkeypatch):
    """The `test` preset trained on the default env and on the compiled step: every logged number equal.

    No run option selects the compiled step, so the Trainer's env is swapped here (as benchmarks/epoch_profile.py
    --step-kernel does); the evaluation's vectorised env is the default one in both runs."""
    from trikaya_lite.experiment import RunSpec, preset_config, train

    config = preset_config("test", update_backend="compiled")
    reference = train(config, None, seed=0, quiet=True)
    made = []

    def make_env(spec):
        made.append(tl.make(spec.task, backend=spec.backend, csm=spec.csm, step_kernel="compiled"))
        return made[-1]

    monkeypatch.setattr(RunSpec, "make_env", make_env)
    compiled = train(config, None, seed=0, quiet=True)
    assert made and all(type(env) is CompiledCircularTrackEnv for env in made)
    assert made[0].steps > 0  # the training env stepped on the compiled kernel
    assert type(compiled.agent) is type(reference.agent)
    columns = ("epoch", "J", "R", "C_avg", "C_max", "C_dq_max", "env_steps", "updates", "critic_loss", "actor_loss")
    assert [[row[k] for k in columns] for row in compiled.history] == [
        [row[k] for k in columns] for row in reference.history
    ]
