"""The vectorised env: K copies stepping on arrays compute what K plain envs compute, bit for bit, on every task."""

import numpy as np
import pytest

from trikaya_lite import make
from trikaya_lite.agents import DDPG, DDPGConfig
from trikaya_lite.agents.sac import SAC, SACConfig
from trikaya_lite.experiment.evaluate import rollout, rollout_vector
from trikaya_lite.fast.vector import VectorManifoldEnv, make_vector, supports_vector
from trikaya_lite.metrics import compute_metrics
from trikaya_lite.tasks import TASKS, CircularTrack
from trikaya_lite.tasks.base import State
from trikaya_lite.tasks.physics.pymunk_point import PymunkPointMass, PymunkPointMasses


@pytest.mark.parametrize("mass, substeps", [(1.0, 1), (0.7, 3)])
def test_point_masses_equal_pymunk_bit_for_bit(mass, substeps):
    rng = np.random.default_rng(1)
    K = 4
    singles = [PymunkPointMass(1 / 250, substeps, mass) for _ in range(K)]
    batch = PymunkPointMasses(1 / 250, K, substeps, mass)
    for k, single in enumerate(singles):
        state = State(q=rng.normal(size=2), dq=rng.normal(size=2))
        single.reset(state)
        batch.reset(k, state)
    for _ in range(300):
        ddq = rng.normal(scale=10.0, size=(K, 2))
        state = batch.step(ddq)
        q, dq = state.q, state.dq
        for k, single in enumerate(singles):
            state = single.step(ddq[k])
            assert np.array_equal(state.q, q[k]) and np.array_equal(state.dq, dq[k])


@pytest.mark.parametrize("kernel", ["compiled", "numpy"])
@pytest.mark.parametrize("slack", ["canonical", "signed"])
@pytest.mark.parametrize("task", ["circular_track", "planar_hit", "iiwa_hit"])
def test_step_batch_equals_step_on_every_row(task, slack, kernel):
    env = make(task, slack=slack, atacom_kernel=kernel)
    controller, rng, K = env.controller, np.random.default_rng(0), 6
    states = []
    for k in range(K):
        env.reset(seed=k)
        for _ in range(int(rng.integers(0, 20))):
            env.step(env.action_space.sample())
        states.append((env.state.q.copy(), env.state.dq.copy()))
    q, dq = (np.stack(x) for x in zip(*states))
    mu = rng.uniform(0.0, 0.5, size=(K, controller.G))
    mu[0] = 1e-4  # small enough for one Euler step to cross zero: the rule (reflect or not) must agree too
    alpha = rng.uniform(-1.2, 1.2, size=(K, controller.action_dim))
    ddq, mu_next = controller.step_batch(q, dq, alpha, mu)
    for k in range(K):
        controller.mu = mu[k].copy()
        assert np.array_equal(controller.step(q[k], dq[k], alpha[k]), ddq[k])
        assert np.array_equal(controller.mu, mu_next[k])
    assert np.array_equal(controller.reset_batch(q, dq)[2], controller.reset(q[2], dq[2]))


@pytest.mark.parametrize("kernel", ["compiled", "numpy"])
def test_step_batch_handles_a_rank_deficient_row_as_step_does(kernel):
    controller = make("circular_track", atacom_kernel=kernel).controller
    q = np.array([[0.0, 0.0], [0.6, 0.8]])  # the centre: J_f = 0, J_c loses a rank
    dq, mu, alpha = np.zeros((2, 2)), np.zeros((2, 1)), np.array([[0.5], [0.5]])
    ddq, _ = controller.step_batch(q, dq, alpha, mu)
    controller.mu = np.zeros(1)
    assert np.isfinite(ddq).all()
    assert np.array_equal(controller.step(q[0], dq[0], alpha[0]), ddq[0])


@pytest.mark.parametrize("csm, slack", [(True, "canonical"), (True, "signed"), (False, "canonical")])
def test_vector_env_equals_plain_envs_across_resets(csm, slack):
    K, seeds = 3, [7, 8, 9]
    envs = [make("circular_track", csm=csm, slack=slack) for _ in range(K)]
    venv = make_vector("circular_track", K, csm=csm, slack=slack)
    obs = np.stack([env.reset(seed=s)[0] for env, s in zip(envs, seeds)])
    vobs, _ = venv.reset(seed=seeds)
    assert np.array_equal(obs, vobs)
    rng, ended = np.random.default_rng(2), 0
    horizon = venv.task.horizon
    for _ in range(horizon + 300):  # past one episode end, then on from the generators' next draws
        actions = rng.uniform(-1.3, 1.3, size=venv.action_space.shape)  # outside [-1, 1]: clipped alike
        vobs, vreward, vterm, vtrunc, vinfo = venv.step(actions)
        for k, env in enumerate(envs):
            obs, reward, terminated, truncated, info = env.step(actions[k])
            assert np.array_equal(obs, vobs[k]) and reward == vreward[k]
            assert (terminated, truncated) == (vterm[k], vtrunc[k])
            for key in ("c", "c_dq", "distance"):
                assert info[key] == vinfo[key][k], key
            assert np.array_equal(info["f"], vinfo["f"][k]) and np.array_equal(info["g"], vinfo["g"][k])
            if truncated:
                assert vinfo["_time_near_goal"][k] and info["time_near_goal"] == vinfo["time_near_goal"][k]
                env.reset()
                ended += 1
        if vtrunc.any():
            venv.reset(options={"reset_mask": vtrunc})
    assert ended == K
    assert venv.observation_space.contains(vobs)


def _ddpg_policy(env, hidden):
    return DDPG.for_env(env, DDPGConfig(hidden=hidden), seed=3).frozen_policy()


@pytest.mark.parametrize(
    "make_policy",
    [
        lambda env: _ddpg_policy(env, [9, 9]),
        lambda env: _ddpg_policy(env, [100, 100]),
        lambda env: SAC.for_env(env, SACConfig(hidden=[16, 16]), seed=1).frozen_policy(),
    ],
)
def test_batched_frozen_policy_rows_equal_single_calls(make_policy):
    policy = make_policy(make("circular_track"))
    obs = np.random.default_rng(0).normal(size=(12, 4))
    assert np.array_equal(policy(obs), np.stack([policy(o) for o in obs]))


def test_rollout_vector_equals_rollout():
    env = make("circular_track", duration=0.4)
    venv = VectorManifoldEnv(CircularTrack(duration=0.4), 5)
    policy = _ddpg_policy(env, [9, 9])
    plain, visited_plain = [], []

    def recording(obs):
        visited_plain.append(obs)
        return policy(obs)

    plain = rollout(env, recording, 5, seed=40)
    visited = []
    vector = rollout_vector(venv, policy, seed=40, visited=visited)
    for a, b in zip(plain, vector):
        assert np.array_equal(a.rewards, b.rewards) and np.array_equal(a.c, b.c) and np.array_equal(a.c_dq, b.c_dq)
        assert a.outcome == b.outcome
    assert len(visited) == len(visited_plain) and all(np.array_equal(a, b) for a, b in zip(visited, visited_plain))


def test_rollout_vector_groups_repeat_the_start_states():
    venv = VectorManifoldEnv(CircularTrack(duration=0.2), 6)
    records = rollout_vector(venv, lambda obs: np.zeros((len(obs), 1)), seed=3, episodes=3)
    for i in range(3):
        assert np.array_equal(records[i].rewards, records[i + 3].rewards)
    assert not np.array_equal(records[0].rewards, records[1].rewards)


def test_bad_input_is_named():
    venv = make_vector("circular_track", 3)
    with pytest.raises(RuntimeError, match="reset"):
        venv.step(np.zeros((3, 1)))
    venv.reset(seed=0)
    with pytest.raises(ValueError, match=r"shape \(3, 1\)"):
        venv.step(np.zeros((2, 1)))
    actions = np.zeros((3, 1))
    actions[1] = np.nan
    with pytest.raises(ValueError, match="copy 1"):
        venv.step(actions)
    with pytest.raises(ValueError, match="reset_mask"):
        venv.reset(options={"reset_mask": [True]})
    with pytest.raises(ValueError, match="one seed per copy"):
        venv.reset(seed=[1, 2])
    with pytest.raises(ValueError, match="num_envs"):
        make_vector("circular_track", 0)


class _PlainOnly(CircularTrack):
    """A task without the batch hooks (as a course participant's own task may be)."""

    name = "plain_only"

    def make_vector_physics(self, backend, num_envs):
        raise NotImplementedError(f"the {self.name} task has no vectorised version")


def test_tasks_without_a_vectorised_version_say_so():
    for name, task in TASKS.items():
        for backend in ("pymunk", "mujoco"):
            assert supports_vector(task(), backend), (name, backend)
    assert not supports_vector(_PlainOnly(), "pymunk")
    with pytest.raises(NotImplementedError, match="plain_only"):
        VectorManifoldEnv(_PlainOnly(), 2)
    with pytest.raises(ValueError, match="backend"):
        make_vector("planar_hit", 2, backend="bullet")


def test_finished_copies_keep_stepping_until_reset_mask_resets_them():
    """Documented (issue 19 §4): unlike a plain env, which raises after its episode ended, the copies step on."""
    venv = make_vector("circular_track", 2, duration=0.02)  # a horizon of 5 steps
    venv.reset(seed=0)
    truncated = [venv.step(np.zeros((2, 1)))[3] for _ in range(7)]
    assert [t.tolist() for t in truncated[4:]] == [[True, True]] * 3
    venv.reset(options={"reset_mask": np.array([True, False])})
    assert venv.step(np.zeros((2, 1)))[3].tolist() == [False, True]


# ---------------------------------------------------------------------- the hockey tasks (Planar Hit, Defend, IIWA Hit)
def _same(a, b) -> bool:
    """Equal bit for bit, shape and dtype kind included; NaN equals NaN (``time_to_hit`` before a hit)."""
    a, b = np.asarray(a), np.asarray(b)
    return a.shape == b.shape and np.array_equal(a, b, equal_nan=a.dtype.kind == "f")


def _step_side_by_side(task, steps, actions_of, K=3, backend="pymunk", **kwargs):
    """Step K plain envs and ``make_vector(task, K)`` alike, restarting finished copies, and compare every value.

    ``actions_of(envs, obs)`` gives the [K, a] actions. Returns what happened: (episodes ended, of them
    terminated, copies that hit the puck).
    """
    envs = [make(task, backend=backend, **kwargs) for _ in range(K)]
    venv = make_vector(task, K, backend=backend, **kwargs)
    seeds = [21 + k for k in range(K)]
    obs = np.stack([env.reset(seed=s)[0] for env, s in zip(envs, seeds)])
    vobs, _ = venv.reset(seed=seeds)
    assert _same(obs, vobs)
    ended = terminations = hits = 0
    for t in range(steps):
        actions = actions_of(envs, vobs)
        vobs, vreward, vterm, vtrunc, vinfo = venv.step(actions)
        for k, env in enumerate(envs):
            obs, reward, terminated, truncated, info = env.step(actions[k])
            assert _same(obs, vobs[k]), (t, k)
            assert reward == vreward[k], (t, k)
            assert (terminated, truncated) == (vterm[k], vtrunc[k]), (t, k)
            assert set(info) <= set(vinfo), set(info) - set(vinfo)
            for key, value in info.items():
                assert _same(value, vinfo[key][k]), (t, k, key)
            if terminated or truncated:
                assert all(vinfo[f"_{key}"][k] for key in env.task.episode_info())
                ended, terminations, hits = ended + 1, terminations + terminated, hits + info["has_hit"]
                env.reset()
        done = vterm | vtrunc
        if done.any():
            vobs = venv.reset(options={"reset_mask": done})[0]
    assert venv.observation_space.contains(vobs)
    return ended, terminations, hits


def _random(seed=0, low=-1.3, high=1.3):
    rng = np.random.default_rng(seed)
    return lambda envs, obs: rng.uniform(low, high, size=(len(envs),) + envs[0].action_space.shape)


def _constant(value):
    return lambda envs, obs: np.full((len(envs),) + envs[0].action_space.shape, value)


HOCKEY_TASKS = ["planar_hit", "planar_defend", "iiwa_hit"]


@pytest.mark.parametrize("actions", ["random", "constant"])
@pytest.mark.parametrize("task", HOCKEY_TASKS)
def test_hockey_vector_env_equals_plain_envs(task, actions):
    """Two and a half short episodes per copy (finished copies restarted); random alpha outside [-1, 1], or constant."""
    policy = _random() if actions == "random" else _constant(0.6)
    ended, _, _ = _step_side_by_side(task, 65, policy, duration=0.5)
    assert ended == 3 * 2


@pytest.mark.parametrize("option", ["csm off", "signed slack", "memory not as default"])
@pytest.mark.parametrize("task", HOCKEY_TASKS)
def test_hockey_vector_env_takes_makes_options(task, option):
    """The keyword arguments of ``make``: without ATACOM, the printed (signed) slack, the reward's memory."""
    options = {
        "csm off": {"csm": False},
        "signed slack": {"slack": "signed"},
        "memory not as default": {"observe_memory": not TASKS[task].OBSERVE_MEMORY},
    }[option]
    _step_side_by_side(task, 30, _random(1), K=2, duration=0.4, **options)


@pytest.mark.parametrize(
    "task, scripted", [("planar_hit", "striker"), ("planar_defend", "goalkeeper"), ("iiwa_hit", "striker")]
)
def test_scripted_play_hits_and_terminates_alike(task, scripted):
    """The scripted strikes and saves: hits, the frozen r_hit and v_x,hit, goals and terminations, row by row."""

    def play(envs, obs):
        return np.stack([env.task.reference_policies(env)[scripted](o) for env, o in zip(envs, obs)])

    ended, terminations, hits = _step_side_by_side(task, 150, play, K=2, observe_memory=True)
    assert hits >= 2 and ended >= 2
    if task != "planar_defend":  # a strike that ends with the puck out of the table or stopped
        assert terminations >= 1


def test_csm_off_terminations_equal_on_iiwa_hit():
    """Raw accelerations drive the iiwa's mallet off the table: the IIWA terminations (mallet_out) alike."""
    _, terminations, _ = _step_side_by_side("iiwa_hit", 60, _random(2, -1.0, 1.0), K=2, csm=False, duration=1.0)
    assert terminations >= 1


@pytest.mark.parametrize("task", sorted(TASKS))
def test_mujoco_vector_env_equals_plain_envs(task):
    """MuJoCo: K engines (MjData) side by side, the rest on arrays."""
    _step_side_by_side(task, 25, _random(3), K=2, backend="mujoco")


def _numpy_policy(action_dim):
    """A fixed numpy policy whose row k is what it computes for obs k alone (elementwise)."""
    return lambda obs: np.tanh(0.8 * obs[..., :action_dim] - 0.3 * obs[..., -action_dim:] + 0.1)


@pytest.mark.parametrize("task", sorted(TASKS))
def test_side_by_side_evaluation_equals_plain_on_every_task(task):
    """``rollout_vector`` over ``make_vector`` gives the records and metrics of ``rollout`` over one plain env."""
    kwargs = {"duration": 0.4} if task == "circular_track" else {"duration": 0.6}
    env = make(task, **kwargs)
    venv = make_vector(task, 4, **kwargs)
    policy = _numpy_policy(env.action_space.shape[0])
    plain, vector = rollout(env, policy, 4, seed=70), rollout_vector(venv, policy, seed=70)
    for a, b in zip(plain, vector):
        assert _same(a.rewards, b.rewards) and _same(a.c, b.c) and _same(a.c_dq, b.c_dq)
        assert a.outcome.keys() == b.outcome.keys() and all(_same(a.outcome[k], b.outcome[k]) for k in a.outcome)
    gamma = env.task.gamma
    plain_metrics, vector_metrics = compute_metrics(plain, gamma).summary(), compute_metrics(vector, gamma).summary()
    assert plain_metrics.keys() == vector_metrics.keys()
    assert all(_same(plain_metrics[k], vector_metrics[k]) for k in plain_metrics)


@pytest.mark.parametrize("task", sorted(TASKS))
def test_training_evaluates_every_task_side_by_side(task):
    """``Trainer.evaluate`` takes the side-by-side path (``rollout_vector``) on every task, plain and lockstep."""
    from trikaya_lite.experiment import preset_config
    from trikaya_lite.experiment.train import RunSpec, vector_eval_env

    spec = RunSpec(config=preset_config("test"), task=task)
    venv = vector_eval_env(spec, copies=2)
    assert isinstance(venv, VectorManifoldEnv) and venv.num_envs == 2 * spec.config.episodes_per_test
