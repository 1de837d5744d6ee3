"""The protocol's held-out score of a run (experiment.heldout, docs/protocol.md) and the pipelines that keep it."""

import json
from dataclasses import replace

import numpy as np
import pytest

from trikaya_lite.experiment import heldout
from trikaya_lite.experiment.evaluate import evaluate
from trikaya_lite.experiment.pipeline import PipelineSpec, check_lockstep, run_pipeline
from trikaya_lite.experiment.protocol import load_protocol
from trikaya_lite.experiment.report import reference_table
from trikaya_lite.experiment.sweep_records import RUN_RECORD, commit_paths, run_is_complete
from trikaya_lite.experiment.train import RunSpec, kept_actors, train

SMALL = replace(load_protocol(), episodes=4)  # the protocol with 4 held-out states: seconds, not minutes


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("heldout") / "run"
    result = train("test", out, task="circular_track", seed=3, keep_last_actors=SMALL.last_k)
    return out, RunSpec(result.agent.config, "circular_track", seed=3)


def test_the_score_is_the_mean_of_the_kept_actors_on_the_held_out_states(run):
    out, spec = run
    result = heldout.score_run(out, spec, SMALL)
    agents = kept_actors(out)
    trained = sorted(agents)[-spec.config.epochs :]  # the test preset's 2 trained epochs (fewer than k; 0 is untrained)
    assert list(result["per_epoch"]) == [str(e) for e in trained] == ["1", "2"]
    env = spec.make_env()
    direct = [evaluate(env, agents[e].frozen_policy(), SMALL.episodes, seed=SMALL.start_seed).J for e in trained]
    # the vectorised rollout is the plain one side by side (docs/fast.md): equal to rounding of the discounting
    assert [r["J"] for r in result["per_epoch"].values()] == pytest.approx(direct, abs=1e-9)
    assert result["score"]["J"] == pytest.approx(np.mean(direct), abs=1e-9)
    assert result["start_seed"] == SMALL.start_seed and result["episodes"] == 4
    assert json.loads((out / heldout.SCORE_FILE).read_text()) == result
    assert heldout.read_score(out) == result["score"]


def test_a_run_without_its_kept_actors_or_with_a_corrupt_score_is_refused(run, tmp_path):
    out, spec = run
    with pytest.raises(ValueError, match="holds no kept actors"):
        heldout.score_run(tmp_path, spec, SMALL)
    (tmp_path / heldout.SCORE_FILE).write_text("[1, 2]")
    with pytest.raises(ValueError, match="score.json: not a held-out score"):
        heldout.read_score(tmp_path)
    assert heldout.read_score(tmp_path / "nowhere") is None


@pytest.mark.slow
def test_a_lockstep_pipeline_keeps_and_scores_the_actors_its_plain_runs_keep(tmp_path, monkeypatch):
    """heldout_score in lockstep: each seed's branches keep the same last-k actors and get the same score.json as
    plain run_seed (lockstep's numbers are the plain run's, tests/test_pipeline.py), so a sweep may run either."""
    import torch

    from trikaya_lite.experiment import pipeline
    from trikaya_lite.experiment.pipeline import run_seed

    monkeypatch.setattr(heldout, "load_protocol", lambda: SMALL)  # 4 held-out states: seconds
    spec = PipelineSpec(
        task="circular_track",
        preset="test",
        seeds=(0, 1),
        overrides={"update_backend": "numpy", "steps_per_epoch": 100},
        heldout_score=True,
    )
    check_lockstep(spec)  # no longer refused
    run_pipeline(spec, tmp_path / "lockstep", quiet=True, lockstep=True)
    for seed in spec.seeds:
        run_seed(spec, tmp_path / "plain", seed, quiet=True)
    for seed in spec.seeds:
        assert run_is_complete(spec, tmp_path / "lockstep", seed)
        for branch in ("full", "ticket", "random_short"):
            ours, theirs = (tmp_path / side / f"seed_{seed}" / branch for side in ("lockstep", "plain"))
            kept = sorted(p.name for p in (ours / "actors").glob("*.pt"))
            assert kept == sorted(p.name for p in (theirs / "actors").glob("*.pt")) and kept
            assert len(kept) == min(pipeline._last_k(spec), spec.full_config().epochs + 1)
            for name in kept:
                a, b = (torch.load(d / "actors" / name, weights_only=True) for d in (ours, theirs))
                assert all(torch.equal(a[k], b[k]) for k in a), (seed, branch, name)
            # the same actors scored by the same call (heldout.score_run) on the same states: the same file
            assert (ours / heldout.SCORE_FILE).read_text() == (theirs / heldout.SCORE_FILE).read_text(), (seed, branch)


def test_pipeline_json_names_the_held_out_score_only_when_on():
    assert "heldout_score" not in PipelineSpec(task="circular_track", preset="test").to_dict()
    assert PipelineSpec(task="circular_track", preset="test", heldout_score=True).to_dict()["heldout_score"] is True


@pytest.mark.slow
def test_a_pipeline_with_the_held_out_score_keeps_one_per_branch_and_the_results_read_it(tmp_path):
    from trikaya_lite.experiment.analysis import cell_data

    spec = PipelineSpec(task="circular_track", preset="test", seeds=(0,), heldout_score=True)
    run_pipeline(spec, tmp_path, quiet=True)
    assert run_is_complete(spec, tmp_path, 0)
    scores = {b: heldout.read_score(tmp_path / "seed_0" / b) for b in ("full", "ticket", "random_short")}
    assert all(s is not None for s in scores.values())
    recorded = {p.relative_to(tmp_path.parent).as_posix() for p in commit_paths(tmp_path.parent, tmp_path.name, 0)}
    assert {f"{tmp_path.name}/seed_0/{b}/score.json" for b in scores} <= recorded and "*/score.json" in RUN_RECORD
    data = cell_data(tmp_path, [0])
    assert data["full"]["score_source"] == "held-out" and data["full"]["score_J"] == [scores["full"]["J"]]
    # margins and normalised scores use the reference policies on the same held-out states
    summary = json.loads((tmp_path / "summary.json").read_text())
    protocol = load_protocol()
    expected = reference_table("circular_track", "pymunk", True, protocol.episodes, protocol.start_seed)
    assert summary["reference_policies_heldout"]["zero"]["J"] == pytest.approx(expected["zero"]["J"], abs=1e-9)
    assert data["reference"] == summary["reference_policies_heldout"] != summary["reference_policies"]
    del summary["reference_policies_heldout"]
    (tmp_path / "summary.json").write_text(json.dumps(summary))
    with pytest.raises(ValueError, match="no reference policies there"):
        cell_data(tmp_path, [0])
    (tmp_path / "seed_0" / "ticket" / "score.json").unlink()
    assert not run_is_complete(spec, tmp_path, 0)  # a run is complete only with its score
