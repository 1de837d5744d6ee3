"""The numpy and compiled updates attached to DDPG (``trikaya_lite.fast.accelerate``) and wired into training."""

import copy
import json
import pickle

import numpy as np
import pytest
import torch

from trikaya_lite import pruning
from trikaya_lite.agents import DDPG, DDPGConfig
from trikaya_lite.cli import main
from trikaya_lite.fast import FastDDPG, accelerate
from trikaya_lite.experiment import (
    VOLATILE_COLUMNS,
    load_run_agent,
    preset_config,
    read_log,
    train,
)

torch.set_num_threads(1)

LOGGED = ("J", "R", "C_avg", "C_max", "critic_loss", "actor_loss")


def filled(backend, hidden=(8, 6), seed=0, **options):
    config = DDPGConfig(
        hidden=hidden,
        warmup=64,
        batch_size=32,
        replay_capacity=500,
        actor_lr=5e-3,
        critic_lr=5e-3,
        tau=0.05,
        update_backend=backend,
        **options,
    )
    agent = accelerate(DDPG(4, 2, -2 * np.ones(4), 2 * np.ones(4), config, seed=seed))
    rng = np.random.default_rng(seed)
    for _ in range(300):
        agent.store(
            rng.uniform(-2, 2, 4),
            rng.uniform(-1, 1, 2),
            float(rng.normal()),
            rng.uniform(-2, 2, 4),
            bool(rng.random() < 0.1),
        )
    return agent


def params(agent):
    return torch.cat([p.detach().flatten().clone() for net in DDPG.NETWORKS for p in getattr(agent, net).parameters()])


def stable(rows):
    return [{k: v for k, v in row.items() if k not in VOLATILE_COLUMNS} for row in rows]


def test_bad_backend_is_refused_by_name():
    with pytest.raises(ValueError, match="update_backend.*'jax'"):
        DDPGConfig(update_backend="jax")


@pytest.mark.parametrize("backend", ["numpy", "compiled"])
def test_agent_update_with_numpy_backend_follows_the_torch_backend(backend):
    """Same seed, same replay: the replay draws are the same and so are the first updates (to 1e-6)."""
    ref, fast = filled("torch", actor_delay=2), filled(backend, actor_delay=2)
    assert isinstance(fast, FastDDPG) and type(ref) is DDPG
    for _ in range(6):
        ref.update()
        fast.update()
        assert set(fast.last_losses) == set(ref.last_losses)
        for key, value in ref.last_losses.items():
            assert float(fast.last_losses[key]) == pytest.approx(float(value), rel=1e-5, abs=1e-7)
    torch.testing.assert_close(params(fast), params(ref), atol=1e-6, rtol=1e-5)
    assert fast.updates == ref.updates == 6
    assert fast.replay.rng_state() == ref.replay.rng_state()


@pytest.mark.parametrize("backend", ["numpy", "compiled"])
def test_numpy_adam_state_is_saved_in_torch_format_and_resumes_bit_exactly(backend):
    fast = filled(backend)
    for _ in range(5):
        fast.update()
    state = fast.state_dict()
    torch_state = filled("torch")
    for _ in range(5):
        torch_state.update()
    reference = torch_state.state_dict()
    for name in ("actor_optim", "critic_optim"):  # same layout, same step counts, moments to ~1e-6
        assert state[name]["state"].keys() == reference[name]["state"].keys()
        for i, entry in state[name]["state"].items():
            assert float(entry["step"]) == float(reference[name]["state"][i]["step"]) == 5.0
            torch.testing.assert_close(entry["exp_avg"], reference[name]["state"][i]["exp_avg"], atol=1e-6, rtol=1e-4)
    # a fresh numpy agent loaded from the state continues exactly as the original
    again = filled(backend, seed=3)
    again.load_state_dict(state)
    again.set_rng_state(fast.rng_state())
    again.replay.load_state_dict(fast.replay.state_dict())
    for _ in range(5):
        fast.update()
        again.update()
    assert torch.equal(params(again), params(fast))
    assert again._numpy_update.actor.step == fast._numpy_update.actor.step == 10


def test_deepcopy_and_pickle_give_independent_agents_that_continue_identically():
    fast = filled("numpy")
    for _ in range(3):
        fast.update()
    for twin in (copy.deepcopy(fast), pickle.loads(pickle.dumps(fast))):
        # the copy's parameters are views of its own numpy buffers, not of the original's
        assert twin.actor.l1.weight.data_ptr() == twin._numpy_update.actor.flat.ctypes.data
        assert twin.actor.l1.weight.data_ptr() != fast.actor.l1.weight.data_ptr()
        assert twin._numpy_update.critic.step == 3 and np.array_equal(
            twin._numpy_update.critic.adam_v, fast._numpy_update.critic.adam_v
        )
    twin, before = copy.deepcopy(fast), params(fast)
    for _ in range(4):
        twin.update()
    assert torch.equal(params(fast), before)  # updating the copy left the original alone
    for _ in range(4):
        fast.update()
    assert torch.equal(params(twin), params(fast))


def test_load_state_dict_keeps_parameters_views_of_the_numpy_buffer():
    fast, other = filled("numpy"), filled("numpy", seed=7)
    for _ in range(2):
        other.update()
    fast.load_state_dict(other.state_dict())
    assert np.array_equal(fast._numpy_update.actor.flat[0], params(other)[: fast._numpy_update.actor.flat.size].numpy())
    fast.update()  # the update moves the torch parameters: they are still the buffer
    assert not torch.equal(fast.actor.l3.weight, other.actor.l3.weight)
    assert np.array_equal(fast._numpy_update.actor.params[4][0], fast.actor.l3.weight.detach().numpy())


@pytest.mark.parametrize("how", ["slice", "masks"])
@pytest.mark.parametrize("backend", ["numpy", "compiled"])
def test_set_networks_rebuilds_the_numpy_update(how, backend):
    """After slicing a ticket (set_networks) or enforcing masks, numpy and torch updates still agree."""
    agents = {"torch": filled("torch", hidden=(10, 10)), "numpy": filled(backend, hidden=(10, 10))}
    for agent in agents.values():
        if how == "slice":
            keep = ([0, 3, 4], [1, 2, 5, 9])
            agent.set_networks(
                agent.actor.sliced(*keep),
                agent.critic.sliced(*keep),
                agent.actor_target.sliced(*keep),
                agent.critic_target.sliced(*keep),
            )
        else:
            agent.actor.set_row_masks([1, 0] * 5, [0, 1] * 5)
            pruning.enforce_masks(agent)
        for _ in range(4):
            agent.update()
    fast = agents["numpy"]
    assert fast._numpy_update.actor.tensors[0] is fast.actor.l1.weight  # the new networks are the ones updated
    torch.testing.assert_close(params(fast), params(agents["torch"]), atol=1e-6, rtol=1e-5)
    if how == "masks":  # pruned rows stay exactly zero on the numpy path too
        assert torch.count_nonzero(fast.actor.l1.weight[1::2]) == 0


@pytest.mark.slow
def test_short_training_run_logs_the_same_with_both_backends():
    """The `test` preset (400 updates): float32 rounding differs, the logged metrics agree to 1e-4."""
    backends = ("torch", "numpy", "compiled")
    runs = {b: train(preset_config("test", update_backend=b), None, seed=0, quiet=True) for b in backends}
    for other in backends[1:]:
        for row_t, row_n in zip(runs["torch"].history, runs[other].history):
            assert row_t["updates"] == row_n["updates"] and row_t["env_steps"] == row_n["env_steps"]
            for key in LOGGED:
                if row_t[key] is None:
                    assert row_n[key] is None
                else:
                    assert row_n[key] == pytest.approx(row_t[key], rel=1e-4, abs=1e-7), (other, key)


@pytest.mark.slow
@pytest.mark.parametrize("backend", ["numpy", "compiled"])
def test_crash_then_resume_with_numpy_backend_is_exact(tmp_path, monkeypatch, backend):
    config = preset_config("test", update_backend=backend)
    reference = train(config, tmp_path / "reference", seed=0, quiet=True)
    calls, original = {"n": 0}, FastDDPG.update

    def crashing_update(self, batch=None):
        calls["n"] += 1
        if calls["n"] == 300:  # in the middle of epoch 2
            raise RuntimeError("simulated crash")
        return original(self, batch)

    monkeypatch.setattr(FastDDPG, "update", crashing_update)
    with pytest.raises(RuntimeError, match="simulated crash"):
        train(config, tmp_path / "run", seed=0, quiet=True)
    monkeypatch.setattr(FastDDPG, "update", original)
    resumed = train(config, tmp_path / "run", seed=0, quiet=True)
    assert stable(read_log(tmp_path / "run")) == stable(reference.history)
    assert torch.equal(params(resumed.agent), params(reference.agent))
    assert load_run_agent(tmp_path / "run", "last").config.update_backend == backend


def test_cli_update_backend_option_and_old_run_json(tmp_path, capsys):
    out = tmp_path / "run"
    base = ["train", "--preset", "test", "--epochs", "0", "--out", str(out), "--quiet"]
    assert main(base + ["--update-backend", "numpy"]) == 0
    assert json.loads((out / "run.json").read_text())["config"]["update_backend"] == "numpy"
    assert main(base) == 2  # the default (auto) now: a different run
    assert "update_backend: 'numpy' there, 'auto' now" in capsys.readouterr().err
    # a run.json written before the field existed ran the torch update: it resumes on torch, and only on torch
    old = tmp_path / "old"
    old_run = ["train", "--preset", "test", "--epochs", "0", "--out", str(old), "--quiet"]
    assert main(old_run + ["--update-backend", "torch"]) == 0
    spec = json.loads((old / "run.json").read_text())
    del spec["config"]["update_backend"]
    (old / "run.json").write_text(json.dumps(spec))
    assert main(old_run) == 2
    assert "update_backend: 'torch' there, 'auto' now" in capsys.readouterr().err
    assert main(old_run + ["--update-backend", "torch"]) == 0


def test_numpy_backend_runs_blas_on_one_thread():
    """A second OpenBLAS thread made a [100, 100] numpy update 25x slower on a loaded machine."""
    from threadpoolctl import threadpool_info

    from trikaya_lite.fast.numpy_update import single_threaded_blas

    assert single_threaded_blas() is True
    assert all(pool["num_threads"] == 1 for pool in threadpool_info() if pool["user_api"] == "blas")


@pytest.mark.parametrize(
    "source, target", [("torch", "numpy"), ("numpy", "torch"), ("numpy", "compiled"), ("compiled", "torch")]
)
def test_a_checkpoint_of_one_backend_continues_on_the_other(source, target):
    saved, loaded = filled(source), filled(target, seed=5)
    for _ in range(5):
        saved.update()
    loaded.load_state_dict(saved.state_dict())
    loaded.replay.load_state_dict(saved.replay.state_dict())
    loaded.set_rng_state(saved.rng_state())
    for _ in range(3):
        saved.update()
        loaded.update()
    torch.testing.assert_close(params(loaded), params(saved), atol=1e-6, rtol=1e-5)


@pytest.mark.parametrize("backend", ["numpy", "compiled"])
@pytest.mark.parametrize("hidden, action_dim", [((1, 1), 2), ((9, 9), 1), ((100, 100), 3)])
def test_numpy_exploration_forward_equals_the_torch_actor(hidden, action_dim, backend):
    """DDPG.explore on the numpy and compiled backends: its forward pass is the torch actor's pi(s) to 1e-6
    (Eq. 4.10), with the masks set after the agent was built, and the noise and clip of Algorithm 4.3, line 9."""
    config = DDPGConfig(hidden=hidden, update_backend=backend, noise_sigma=0.3)
    agent = accelerate(DDPG(4, action_dim, -2 * np.ones(4), 2 * np.ones(4), config, seed=3, action_scale=2.0))
    agent.actor.set_row_masks([1] * (hidden[0] - 1) + [0] if hidden[0] > 1 else [1], [1] * hidden[1])
    rng = np.random.default_rng(0)
    twin = copy.deepcopy(agent)  # same noise stream: explore = clip(pi(s) + eps) with the same eps
    for obs in rng.uniform(-3, 3, (50, 4)):  # also beyond the bounds, where tanh saturates
        np.testing.assert_allclose(agent._numpy_update.policy(obs), agent.act(obs), rtol=0, atol=1e-6)
        expected = np.clip(twin.act(obs) + twin.noise(), -2.0, 2.0)
        np.testing.assert_allclose(agent.explore(obs), expected, rtol=0, atol=1e-6)
    with pytest.raises(ValueError, match="finite vector of shape"):
        agent.explore(np.array([0.0, np.nan, 0.0, 0.0]))


@pytest.mark.parametrize("backend", ["numpy", "compiled"])
def test_masks_set_after_the_agent_is_built_hold_in_the_numpy_update(backend):
    """``initialize`` installs a ticket's masks on a built agent: pruned rows get no gradient on the numpy path."""
    agent = filled(backend, hidden=(6, 6))
    agent.actor.set_row_masks([1, 0, 1, 1, 0, 1], [1] * 6)
    before = agent.actor.l1.weight.detach().clone()
    for _ in range(5):
        agent.update()
    assert (agent.actor.l1.weight.detach() != before).any(dim=1).tolist() == [True, False, True, True, False, True]


@pytest.mark.parametrize(
    "hidden, critic_hidden, kernel",
    [
        ((1, 1), (100, 100), "compiled"),
        ((9, 9), (9, 9), "compiled"),
        ((100, 100), (100, 100), "numpy"),
        ((64, 64), (33, 40), "numpy"),
    ],
)
def test_auto_backend_is_the_compiled_update_for_small_networks_and_numpy_for_large(hidden, critic_hidden, kernel):
    """update_backend='auto' resolves by the networks' widths (AUTO_COMPILED_WIDTH) and then is that update, bit for
    bit: the same parameters after the same updates as an agent configured with the resolved backend."""
    auto = filled("auto", hidden=hidden, critic_hidden=critic_hidden)
    chosen = filled(kernel, hidden=hidden, critic_hidden=critic_hidden)
    assert auto.update_kernel == kernel and auto._numpy_update.kernel == kernel
    for _ in range(5):
        auto.update()
        chosen.update()
    assert torch.equal(params(auto), params(chosen))
    actor, critic = auto.actor.sliced([0], [0]), auto.critic  # a ticket installed later: re-resolved
    auto.set_networks(actor, critic)
    assert auto.update_kernel == "compiled"
