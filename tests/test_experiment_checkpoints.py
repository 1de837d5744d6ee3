"""Checkpoint format: round trip, sha256 check, unsafe pickles, architecture mismatch, metadata."""
import json
import pickle

import numpy as np
import pytest
import torch

from trikaya_lite.agents import DDPG, DDPGConfig
from trikaya_lite.experiment import load_agent, load_checkpoint, save_agent, save_checkpoint
from trikaya_lite.experiment.checkpoints import sha256_of

torch.set_num_threads(1)

LOW, HIGH = np.array([-1.0, -0.5, -1.0, -1.0]), np.ones(4)
OBS = np.array([0.2, 0.4, -0.3, 0.1])


def agent(hidden=(6, 5), seed=0) -> DDPG:
    a = DDPG(4, 1, LOW, HIGH, DDPGConfig(hidden=hidden, warmup=8, batch_size=8, replay_capacity=100), seed=seed)
    rng = np.random.default_rng(0)
    for _ in range(16):
        a.store(rng.uniform(LOW, HIGH), rng.uniform(-1, 1, 1), 0.5, rng.uniform(LOW, HIGH), False)
    a.update()
    return a


def test_agent_round_trip_with_metadata(tmp_path):
    original = agent()
    js = save_agent(tmp_path / "ck", original, epoch=3)
    meta = json.loads(js.read_text())
    assert meta["sha256"] == sha256_of(tmp_path / "ck.pt")
    assert meta["epoch"] == 3 and meta["kind"] == "agent" and meta["agent"]["seed"] == 0
    assert meta["agent"]["config"]["hidden"] == [6, 5]
    assert {"torch", "numpy", "python", "trikaya-lite"} <= set(meta["versions"])
    assert meta["architecture"]["critic"]["l2.weight"] == [5, 7]
    loaded = load_agent(tmp_path / "ck")
    assert np.array_equal(loaded.act(OBS), original.act(OBS))
    assert loaded.updates == 1
    for key, value in original.actor_optim.state_dict()["state"][0].items():
        assert torch.equal(loaded.actor_optim.state_dict()["state"][0][key], value)


def test_corrupt_weights_file_is_refused(tmp_path):
    save_agent(tmp_path / "ck", agent())
    pt = tmp_path / "ck.pt"
    data = bytearray(pt.read_bytes())
    data[len(data) // 2] ^= 0xFF
    pt.write_bytes(bytes(data))
    with pytest.raises(ValueError, match="sha256"):
        load_agent(tmp_path / "ck")


def test_missing_or_broken_metadata_is_refused(tmp_path):
    with pytest.raises(ValueError, match="no complete checkpoint"):
        load_checkpoint(tmp_path / "nothing")
    save_agent(tmp_path / "ck", agent())
    (tmp_path / "ck.json").write_text("{not json")
    with pytest.raises(ValueError, match="corrupt"):
        load_checkpoint(tmp_path / "ck")


class Evil:
    def __reduce__(self):
        return (print, ("this must never run",))


def test_unsafe_pickle_is_refused_even_with_a_matching_sha(tmp_path):
    pt = tmp_path / "ck.pt"
    with open(pt, "wb") as f:
        pickle.dump({"agent": Evil()}, f, protocol=2)
    (tmp_path / "ck.json").write_text(json.dumps({"sha256": sha256_of(pt)}))
    with pytest.raises(ValueError, match="cannot be read safely"):
        load_checkpoint(tmp_path / "ck")


def test_architecture_mismatch_names_the_shapes(tmp_path):
    save_agent(tmp_path / "ck", agent(hidden=(6, 5)))
    with pytest.raises(ValueError, match=r"actor\.l1\.weight has shape \(6, 4\) in the checkpoint but \(9, 4\)"):
        load_agent(tmp_path / "ck", agent(hidden=(9, 9)))


def test_plain_checkpoint_holds_nested_tensors_and_numbers(tmp_path):
    save_checkpoint(tmp_path / "x", {"a": torch.arange(3), "nested": {"b": torch.ones(2), "n": 4}}, {"kind": "test"})
    tensors, meta = load_checkpoint(tmp_path / "x")
    assert torch.equal(tensors["a"], torch.arange(3)) and tensors["nested"]["n"] == 4
    assert meta["kind"] == "test" and not list(tmp_path.glob("*.tmp"))
