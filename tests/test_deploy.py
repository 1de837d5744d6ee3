"""Exported actors (trikaya_lite.deploy, issue 9 section 3) act as the torch actor does, to 1e-6."""

import importlib.util
import inspect
import json

import numpy as np
import pytest
import torch

from trikaya_lite import deploy
from trikaya_lite.agents import DDPG, DDPGConfig
from trikaya_lite.cli import main
from trikaya_lite.experiment import load_run_agent, preset_config, train

torch.set_num_threads(1)


def torch_actions(agent, obs):
    with torch.no_grad():
        return agent.actor(agent.normalize(torch.as_tensor(obs, dtype=torch.float32))).numpy()


def observations(agent, n=200, seed=0):
    """Random observations inside and somewhat beyond the normalisation bounds."""
    rng = np.random.default_rng(seed)
    centre, half = (agent.obs_high + agent.obs_low) / 2, (agent.obs_high - agent.obs_low) / 2
    return (centre + half * rng.uniform(-1.5, 1.5, (n, agent.obs_dim))).astype(np.float32)


def trained_looking_agent(hidden=(12, 10), seed=0):
    """An agent whose actor is not near zero (the 3e-3 output init would make every comparison easy)."""
    agent = DDPG(
        5, 2, -3 * np.ones(5), np.arange(1, 6, dtype=float), DDPGConfig(hidden=hidden), seed=seed, action_scale=1.5
    )
    with torch.no_grad():
        agent.actor.l3.weight.normal_(0, 1.0, generator=torch.Generator().manual_seed(seed))
        agent.actor.l3.bias.normal_(0, 0.3, generator=torch.Generator().manual_seed(seed + 1))
    return agent


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("runs") / "full"
    train(preset_config("test", epochs=1), out, seed=0, quiet=True)
    return out


@pytest.mark.slow
@pytest.mark.parametrize("which", ["best", "last", "0"])
def test_cli_export_matches_the_run_agent(run_dir, tmp_path, which, capsys):
    path = tmp_path / "ticket.npz"
    assert main(["export", str(run_dir), "--out", str(path), "--which", which]) == 0
    assert "wrote" in capsys.readouterr().out
    agent = load_run_agent(run_dir, int(which) if which.isdigit() else which)
    policy, obs = deploy.load_policy(path), observations(agent)
    np.testing.assert_allclose(policy(obs), torch_actions(agent, obs), atol=1e-6, rtol=0)
    np.testing.assert_allclose(policy(obs[3]), agent.act(obs[3]), atol=1e-6, rtol=0)
    assert policy.meta["which"] == (int(which) if which.isdigit() else which)


def test_masked_actor_is_exported_at_ticket_size(tmp_path):
    agent = trained_looking_agent()
    agent.actor.set_row_masks([1, 0, 1, 1, 0, 0, 1, 1, 0, 1, 1, 0], [0, 1, 1, 0, 1, 1, 1, 0, 0, 1])
    policy = deploy.load_policy(deploy.export_actor(agent, tmp_path / "masked.npz"))
    assert policy.meta["hidden"] == [7, 6] and policy.meta["full_hidden"] == [12, 10]
    obs = observations(agent)
    np.testing.assert_allclose(policy(obs), torch_actions(agent, obs), atol=1e-6, rtol=0)
    assert np.abs(torch_actions(agent, obs)).max() > 0.5  # a comparison of non-trivial actions


def test_sliced_actor_and_a_layer_pruned_away(tmp_path):
    agent = trained_looking_agent(hidden=(9, 9))
    big = trained_looking_agent(hidden=(20, 20), seed=1)
    keep = ([0, 2, 5, 7, 11, 13, 17, 18, 19], [1, 3, 4, 6, 8, 10, 12, 15, 16])
    agent.set_networks(big.actor.sliced(*keep), big.critic.sliced(*keep))
    obs = observations(agent)
    policy = deploy.load_policy(deploy.export_actor(agent, tmp_path / "sliced.npz"))
    np.testing.assert_allclose(policy(obs), torch_actions(agent, obs), atol=1e-6, rtol=0)
    agent.actor.set_row_masks(torch.ones(9), torch.zeros(9))  # nothing survives in layer 2: a constant policy
    policy = deploy.load_policy(deploy.export_actor(agent, tmp_path / "dead.npz"))
    np.testing.assert_allclose(policy(obs), torch_actions(agent, obs), atol=1e-6, rtol=0)


def test_forward_is_short_and_needs_only_numpy():
    source = inspect.getsource(deploy.forward)
    assert len(source.splitlines()) <= 40
    assert set(deploy.forward.__code__.co_names) <= {"np", "asarray", "float32", "maximum", "T", "tanh"}


def test_wrong_observation_shape_is_refused(tmp_path):
    agent = trained_looking_agent()
    policy = deploy.load_policy(deploy.export_actor(agent, tmp_path / "a.npz"))
    for bad in (np.zeros(4), np.zeros((3, 6)), np.zeros((2, 2, 5))):
        with pytest.raises(ValueError, match=r"observation must have shape \(5,\)"):
            policy(bad)


def test_corrupt_or_mismatched_exports_are_refused(tmp_path):
    agent = trained_looking_agent()
    good = deploy.export_actor(agent, tmp_path / "good.npz")
    (tmp_path / "garbage.npz").write_bytes(b"not a zip file at all")
    with pytest.raises(ValueError, match="not a readable actor export"):
        deploy.load_policy(tmp_path / "garbage.npz")
    (tmp_path / "truncated.npz").write_bytes(good.read_bytes()[:300])
    with pytest.raises(ValueError, match="not a readable actor export"):
        deploy.load_policy(tmp_path / "truncated.npz")
    with np.load(good) as data:
        arrays = {key: data[key] for key in data.files}
    variants = {
        "missing": ({k: v for k, v in arrays.items() if k != "b2"}, r"missing arrays \['b2'\]"),
        "shape": ({**arrays, "W2": arrays["W2"][:, :-1]}, r"W2 has shape \(10, 11\), expected \(10, 12\)"),
        "nan": ({**arrays, "W1": arrays["W1"] * np.nan}, r"non-finite arrays \['W1'\]"),
        "format": ({**arrays, "meta": np.array(json.dumps({"format": "other"}))}, "format 'other'"),
    }
    for name, (contents, message) in variants.items():
        with open(tmp_path / f"{name}.npz", "wb") as f:
            np.savez(f, **contents)
        with pytest.raises(ValueError, match=message):
            deploy.load_policy(tmp_path / f"{name}.npz")


@pytest.mark.skipif(importlib.util.find_spec("onnx") is not None, reason="onnx is installed")
def test_onnx_export_without_onnx_says_so(run_dir, tmp_path, capsys):
    assert main(["export", str(run_dir), "--out", str(tmp_path / "t.npz"), "--onnx", str(tmp_path / "t.onnx")]) == 0
    assert "onnx package is not installed" in capsys.readouterr().err
    assert (tmp_path / "t.npz").exists() and not (tmp_path / "t.onnx").exists()


def test_one_step_path_agrees_with_forward_and_leaves_no_shared_state(tmp_path):
    agent = trained_looking_agent()
    path = deploy.export_actor(agent, tmp_path / "a.npz")
    policy, (p, _) = deploy.load_policy(path), deploy.load_arrays(path)
    obs = observations(agent).astype(np.float64)
    first = policy(obs[0])
    singles = np.stack([policy(o) for o in obs])
    np.testing.assert_allclose(singles, deploy.forward(p, obs), atol=1e-6, rtol=0)
    np.testing.assert_allclose(singles, policy(list(map(list, obs))), atol=1e-6, rtol=0)  # lists: forward's path
    assert np.array_equal(first, singles[0]) and first.dtype == np.float64  # a new array per call
    assert np.abs(singles).max() > 0.5
