"""Checkpoint format: round trip, sha256 checks (weights and metadata), unsafe pickles, architecture, failed writes."""

import json
import pickle
import warnings

import numpy as np
import pytest
import torch

from trikaya_lite.agents import DDPG, DDPGConfig
from trikaya_lite.experiment import load_agent, load_checkpoint, save_agent, save_checkpoint
from trikaya_lite.experiment.checkpoints import metadata_digest, sha256_of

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
    meta = {"format": 2, "sha256": sha256_of(pt)}
    (tmp_path / "ck.json").write_text(json.dumps({**meta, "metadata_sha256": metadata_digest(meta)}))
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


@pytest.mark.parametrize("key, value", [("obs_low", [-9.0, -0.5, -1.0, -1.0]), ("action_scale", 3.0)])
def test_edited_metadata_is_refused(tmp_path, key, value):
    """Issue 19 §6: the agent is rebuilt from the JSON, so an edit there would silently change the policy."""
    save_agent(tmp_path / "ck", agent())
    js = tmp_path / "ck.json"
    meta = json.loads(js.read_text())
    meta["agent"][key] = value
    js.write_text(json.dumps(meta, indent=1, sort_keys=True))
    with pytest.raises(ValueError, match=r"ck\.json was edited or is corrupt"):
        load_agent(tmp_path / "ck")


def test_a_format_1_checkpoint_without_a_metadata_hash_loads_with_a_warning(tmp_path):
    """Files written before metadata hashing (the shipped pretrained agents among them) stay loadable."""
    original = agent()
    save_agent(tmp_path / "ck", original)
    js = tmp_path / "ck.json"
    meta = json.loads(js.read_text())
    del meta["metadata_sha256"]
    js.write_text(json.dumps({**meta, "format": 1}))
    with pytest.warns(UserWarning, match="format-1 checkpoint"):
        loaded = load_agent(tmp_path / "ck")
    assert np.array_equal(loaded.act(OBS), original.act(OBS))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        load_agent(tmp_path / "ck", vouched=True)  # a manifest checked the JSON: no warning
    js.write_text(json.dumps({**meta, "format": 2}))  # a format-2 file must carry its hash
    with pytest.raises(ValueError, match="was edited or is corrupt"):
        load_agent(tmp_path / "ck")


def test_a_failed_write_is_one_error_naming_the_file_and_leaves_no_tmp(tmp_path, monkeypatch):
    """Issue 19 §9: a full disk made torch.save raise 'unexpected pos' and left ck.pt.tmp behind."""

    def full_disk(obj, f):
        f.write(b"partial")
        raise RuntimeError("[enforce fail at inline_container.cc:595] . unexpected pos 64 vs 0")

    monkeypatch.setattr(torch, "save", full_disk)
    with pytest.raises(ValueError, match=r"cannot write .*ck\.pt: .*unexpected pos"):
        save_agent(tmp_path / "ck", agent())
    assert list(tmp_path.iterdir()) == []
