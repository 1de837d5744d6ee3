"""The shipped pretrained agents (issue 8 §1): provenance, integrity, and that they still play as recorded."""

import json
import shutil

import pytest

from trikaya_lite import pretrained
from trikaya_lite.experiment.checkpoints import sha256_of
from trikaya_lite.experiment.sweep import load_sweep, run_sweep
from trikaya_lite.pretrained.build import MAX_BYTES, build, refresh, representative_seed, reship
from trikaya_lite.tasks import TASKS

# Re-evaluation runs the same code on the same start states, but on another CPU (another OpenBLAS
# kernel, another libm) the last bits differ and the dynamics amplify them over a few hundred steps.
# Measured 2026-12-18 on an AMD EPYC against the recordings made on Intel Xeon (3 episodes each,
# ATACOM with the slack the agents were recorded with, slack="signed"): the Circular Track (no
# contacts) agrees to 2e-10 relative; the hockey tasks to 2.3e-5, except IIWA Hit's Full agent,
# 29.86 against 30.96 (-3.5 %): a contact (the hit) is a discontinuity, a last-bit difference can
# move it by a step, and one of three episodes then returns a few percent less. Hence a tolerance
# per kind of task, about 1.4x the worst spread measured where there are contacts.
J_TOLERANCE = {"circular_track": 1e-3}  # smooth dynamics
CONTACT_J_TOLERANCE = 5e-2  # planar_hit, planar_defend, iiwa_hit: puck contacts


@pytest.fixture(autouse=True)
def fresh_manifest():
    pretrained.manifest.cache_clear()
    yield
    pretrained.manifest.cache_clear()


def test_manifest_covers_every_task_and_branch_with_provenance():
    manifest = pretrained.manifest()
    assert sorted(manifest["agents"]) == sorted(TASKS)
    assert manifest["total_bytes"] <= MAX_BYTES
    assert any("trikaya_lite sweep" in command for command in manifest["regenerate"])
    reshipped = manifest.get("reshipped", {})
    for task, branches in manifest["agents"].items():
        assert sorted(branches) == sorted(pretrained.BRANCHES)
        seed = reshipped[task]["seed"] if task in reshipped else manifest["shipped_seed"]
        for entry in branches.values():
            assert entry["seed"] == seed and entry["preset"]
            assert {"best_J", "final_J"} <= set(entry["run_metrics"])
        assert len(manifest["seeds_in_logs"][task]) >= 1


def test_every_listed_file_matches_its_hash():
    for relative, meta in pretrained.manifest()["files"].items():
        assert sha256_of(pretrained.DATA / relative) == meta["sha256"], relative


def test_tickets_are_smaller_than_full_agents():
    for task in pretrained.tasks():
        full, ticket = (pretrained.load_agent(task, b) for b in ("full", "ticket"))
        assert sum(ticket.actor.hidden) < sum(full.actor.hidden)
        assert list(ticket.actor.hidden) == pretrained.manifest()["agents"][task]["ticket"]["actor_hidden"]


@pytest.mark.parametrize("task", sorted(TASKS))
@pytest.mark.parametrize("branch", pretrained.BRANCHES)
def test_shipped_agent_replays_its_recorded_return(task, branch):
    now, recorded = pretrained.verify(task, branch)
    tolerance = J_TOLERANCE.get(task, CONTACT_J_TOLERANCE)
    assert now == pytest.approx(recorded, rel=tolerance, abs=1e-3)


def test_logs_and_summary_load_for_every_task():
    for task in pretrained.tasks():
        logs = pretrained.load_logs(task)
        assert sorted(logs) == sorted(pretrained.BRANCHES)
        for seeds in logs.values():
            for rows in seeds.values():
                assert [r["epoch"] for r in rows] == list(range(len(rows)))
        assert "reference_policies" in pretrained.load_summary(task)


def test_sparsity_sweep_has_several_zetas_with_both_small_branches():
    sweep = pretrained.load_sparsity_sweep("circular_track")
    assert len(sweep) >= 3
    for cell in sweep.values():
        assert cell["ticket"] and cell["random_short"] and cell["ticket_hidden"]


def _copy_data(tmp_path, monkeypatch):
    data = tmp_path / "data"
    shutil.copytree(pretrained.DATA, data)
    monkeypatch.setattr(pretrained, "DATA", data)
    pretrained.manifest.cache_clear()
    return data


def test_a_corrupt_agent_file_is_refused_naming_it(tmp_path, monkeypatch):
    data = _copy_data(tmp_path, monkeypatch)
    weights = data / "circular_track" / "ticket.pt"
    blob = bytearray(weights.read_bytes())
    blob[len(blob) // 2] ^= 0xFF
    weights.write_bytes(bytes(blob))
    with pytest.raises(ValueError, match="ticket.pt is corrupt"):
        pretrained.load_agent("circular_track", "ticket")


def test_unknown_names_and_missing_data_are_clear_errors(tmp_path, monkeypatch):
    with pytest.raises(ValueError, match="'pendulum'"):
        pretrained.load_agent("pendulum", "full")
    with pytest.raises(ValueError, match="'winner'"):
        pretrained.load_agent("circular_track", "winner")
    monkeypatch.setattr(pretrained, "DATA", tmp_path / "nowhere")
    pretrained.manifest.cache_clear()
    with pytest.raises(ValueError, match="manifest.json is missing"):
        pretrained.manifest()


@pytest.mark.slow
def test_build_packages_a_sweep_and_records_what_it_measured(tmp_path):
    sweep = load_sweep(
        {"preset": "test", "tasks": ["circular_track"], "seeds": [0], "out": str(tmp_path / "s"), "cell_reports": False}
    )
    run_sweep(sweep, workers=1, quiet=True)
    manifest = build(tmp_path / "s", sparsity=tmp_path / "s", out=tmp_path / "data")
    entry = manifest["agents"]["circular_track"]["ticket"]
    assert entry["preset"] == "test" and entry["check"]["episodes"] >= 1
    assert json.loads((tmp_path / "data" / "manifest.json").read_text())["files"] == manifest["files"]
    assert (tmp_path / "data" / "circular_track" / "ticket.pt").exists()
    with pytest.raises(ValueError, match="seed 3 is not complete"):
        build(tmp_path / "s", out=tmp_path / "other", seed=3)


@pytest.mark.slow
def test_a_partial_rebuild_carries_the_other_sweeps_over_and_says_where_they_came_from(tmp_path, monkeypatch):
    sweep = load_sweep(
        {"preset": "test", "tasks": ["circular_track"], "seeds": [0], "out": str(tmp_path / "s"), "cell_reports": False}
    )
    run_sweep(sweep, workers=1, quiet=True)
    first = build(tmp_path / "s", sparsity=tmp_path / "s", out=tmp_path / "data")
    assert first["carried_over"] == {}
    shipped = (tmp_path / "data" / "sparsity_sweep.json").read_text()
    second = build(tmp_path / "s", out=tmp_path / "data")  # the sparsity sweep not given this time
    assert (tmp_path / "data" / "sparsity_sweep.json").read_text() == shipped
    assert "sparsity_sweep.json" in second["files"] and "csm_comparison.json" not in second["files"]
    kept = second["carried_over"]["sparsity_sweep.json"]
    assert kept["built"] == first["built"] and kept["git_commit"] == first["git_commit"]
    assert kept["slack"] == "canonical"
    # a third build keeps the first provenance, not the second build's
    assert build(tmp_path / "s", out=tmp_path / "data")["carried_over"]["sparsity_sweep.json"] == kept
    monkeypatch.setattr(pretrained, "DATA", tmp_path / "data")
    pretrained.manifest.cache_clear()
    try:
        note = pretrained.provenance_note("sparsity_sweep.json")
        assert f"build of {first['built']}" in note and "signed slack" not in note
        assert pretrained.provenance_note("csm_comparison.json") == ""
    finally:
        pretrained.manifest.cache_clear()


@pytest.mark.slow
def test_keep_agents_rewrites_only_the_sweep_file_and_its_hash(tmp_path, monkeypatch):
    """``--keep-agents``: the CSM comparison rebuilt from logs alone, the agents and their records untouched."""
    sweep = load_sweep(
        {
            "preset": "test",
            "tasks": ["circular_track"],
            "seeds": [0],
            "csm": [True, False],
            "out": str(tmp_path / "s"),
            "cell_reports": False,
        }
    )
    run_sweep(sweep, workers=1, quiet=True)
    first = build(tmp_path / "s", sparsity=tmp_path / "s", out=tmp_path / "data")
    assert "csm_comparison.json" not in first["files"]
    agent_file = (tmp_path / "data" / "circular_track" / "ticket.pt").read_bytes()
    for checkpoints in (tmp_path / "s").rglob("checkpoints"):  # as on a machine that did not train them
        shutil.rmtree(checkpoints)
    refreshed = refresh(tmp_path / "s", csm_off=tmp_path / "s", out=tmp_path / "data")
    assert refreshed["agents"] == first["agents"]
    assert (tmp_path / "data" / "circular_track" / "ticket.pt").read_bytes() == agent_file
    assert refreshed["refreshed"]["csm_comparison.json"]["from"] == str(tmp_path / "s")
    assert set(refreshed["files"]) == set(first["files"]) | {"csm_comparison.json"}
    monkeypatch.setattr(pretrained, "DATA", tmp_path / "data")
    pretrained.manifest.cache_clear()
    try:
        sides = pretrained.load_csm_comparison("circular_track")  # checks the renewed sha256
        assert set(sides) == {"on", "off"} and set(sides["off"]["logs"]["ticket"]) == {0}
    finally:
        pretrained.manifest.cache_clear()
    with pytest.raises(ValueError, match="nothing to refresh"):
        refresh(tmp_path / "s", out=tmp_path / "data")


def test_a_manifest_without_files_is_a_clear_error(tmp_path, monkeypatch):
    """Issue 19 §12: KeyError: 'files' before."""
    data = tmp_path / "data"
    data.mkdir()
    manifest = json.loads((pretrained.DATA / "manifest.json").read_text())
    del manifest["files"]
    (data / "manifest.json").write_text(json.dumps(manifest))
    monkeypatch.setattr(pretrained, "DATA", data)
    pretrained.manifest.cache_clear()
    with pytest.raises(ValueError, match=r"manifest\.json is incomplete: no 'files' mapping"):
        pretrained.load_agent("circular_track", "ticket")


def _fake_cell(root, scores: dict, with_checkpoints) -> object:
    """A cell folder with a held-out score.json per seed and branch (``scores[seed] = (full, ticket, rs)``) and
    empty checkpoint folders for the seeds in ``with_checkpoints``: what representative_seed reads."""
    for seed, row in scores.items():
        for branch, value in zip(pretrained.BRANCHES, row):
            run = root / f"seed_{seed}" / branch
            run.mkdir(parents=True)
            (run / "score.json").write_text(json.dumps({"score": {"J": value}}))
            if seed in with_checkpoints:
                (run / "checkpoints").mkdir()
    return root


def test_the_shipped_seed_of_a_reshipped_cell_is_the_middle_one_on_every_branch(tmp_path):
    scores = {1: (10, 90, 50), 2: (50, 50, 40), 3: (90, 10, 60), 4: (40, 60, 50), 5: (60, 40, 30)}
    cell = _fake_cell(tmp_path, scores, with_checkpoints={1, 2, 3, 4, 5})
    seed, choice = representative_seed(cell, sorted(scores))
    assert seed == 2  # ranks (3, 3, 2): at most 1 from the middle rank 3, 1 in sum; seed 4 (2, 4, 3.5): 1, but 2.5
    assert choice["seed_J"] == {"full": 50.0, "ticket": 50.0, "random_short": 40.0}
    assert choice["median_J"]["full"] == 50.0 and choice["seeds"] == 5 and choice["candidates"] == 5
    # the ranks use every seed; the choice is among the seeds whose checkpoints are here
    seed, choice = representative_seed(_fake_cell(tmp_path / "b", scores, {1, 4, 5}), sorted(scores))
    assert seed == 4 and choice["candidates"] == 3


def test_reshipping_refuses_a_cell_it_cannot_ship_naming_why(tmp_path, monkeypatch):
    scores = {1: (10, 20, 30), 2: (30, 20, 10)}
    with pytest.raises(ValueError, match="no seed has its checkpoints here"):
        representative_seed(_fake_cell(tmp_path / "a", scores, set()), [1, 2])
    cell = _fake_cell(tmp_path / "b", scores, {1, 2})
    (cell / "seed_2" / "ticket" / "score.json").unlink()
    with pytest.raises(ValueError, match="seed_2/ticket has no held-out score.json"):
        representative_seed(cell, [1, 2])
    with pytest.raises(ValueError, match="manifest.json is missing"):
        reship(tmp_path / "s", out=tmp_path / "nowhere")


def test_make_for_builds_the_env_a_shipped_agent_trained_in():
    class Agent:  # a shipped agent carries the settings of its run (load_agent sets them from the manifest)
        env_settings = {"atacom_rate": "physics"}

    env = pretrained.make_for("planar_hit", Agent())
    assert env.unwrapped.atacom_substeps == env.unwrapped.task.substeps > 1
    assert pretrained.make_for("planar_hit", Agent(), atacom_rate="control").unwrapped.atacom_substeps == 1
    for task, branches in pretrained.manifest()["agents"].items():
        for branch, entry in branches.items():
            assert pretrained.load_agent(task, branch).env_settings == entry.get("env", {})


@pytest.mark.slow
def test_reship_replaces_one_task_by_a_protocol_cell_with_its_env_settings(tmp_path, monkeypatch):
    """``--reship``: one hockey task's agents, logs and summary from a held-out-scored cell trained at the physics
    rate; the shipped agents replay their check in that env, the other tasks stay as they were."""
    from dataclasses import replace

    from trikaya_lite.experiment import heldout
    from trikaya_lite.experiment.protocol import load_protocol

    monkeypatch.setattr(heldout, "load_protocol", lambda: replace(load_protocol(), episodes=2))  # seconds
    sweep = load_sweep(
        {
            "preset": "test",
            "tasks": ["planar_hit"],
            "seeds": [0, 1],
            "out": str(tmp_path / "s"),
            "atacom_rate": "physics",
            "heldout_score": True,
            "n_boot": 100,
        }
    )
    run_sweep(sweep, workers=1, quiet=True)
    data = _copy_data(tmp_path, monkeypatch)
    before = json.loads((data / "manifest.json").read_text())
    manifest = reship(tmp_path / "s", out=data)
    shipped = manifest["reshipped"]["planar_hit"]
    assert shipped["seed"] in (0, 1) and shipped["checkpoint"] == "last" and shipped["choice"]["seeds"] == 2
    assert manifest["seeds_in_logs"]["planar_hit"] == [0, 1]
    for branch, entry in manifest["agents"]["planar_hit"].items():
        assert entry["env"] == {"atacom_rate": "physics"} and entry["seed"] == shipped["seed"]
        now, recorded = pretrained.verify("planar_hit", branch)
        assert now == pytest.approx(recorded, rel=1e-9)  # same machine, same arithmetic
    assert manifest["agents"]["iiwa_hit"] == before["agents"]["iiwa_hit"]
    assert sorted(pretrained.load_logs("planar_hit")["full"]) == [0, 1]
    for relative, meta in manifest["files"].items():
        assert sha256_of(data / relative) == meta["sha256"], relative
    # a later rebuild from the main sweep keeps the reshipped task instead of reverting it to the main sweep's agents
    main = load_sweep(
        {"preset": "test", "tasks": ["circular_track"], "seeds": [0], "out": str(tmp_path / "m"), "cell_reports": False}
    )
    run_sweep(main, workers=1, quiet=True)
    rebuilt = build(tmp_path / "m", out=data)
    assert (
        rebuilt["reshipped"] == manifest["reshipped"]
        and rebuilt["agents"]["planar_hit"] == manifest["agents"]["planar_hit"]
    )
    assert rebuilt["seeds_in_logs"]["planar_hit"] == [0, 1]
    pretrained.manifest.cache_clear()
    for branch in pretrained.BRANCHES:
        now, recorded = pretrained.verify("planar_hit", branch)
        assert now == pytest.approx(recorded, rel=1e-9)
    for relative, meta in rebuilt["files"].items():
        assert sha256_of(data / relative) == meta["sha256"], relative


def test_the_provenance_sentences_say_which_tasks_were_reshipped_and_from_where():
    from trikaya_lite.course import provenance

    manifest = pretrained.manifest()
    reshipped = manifest.get("reshipped", {})
    for task in pretrained.tasks():
        text = provenance.shipped_provenance(task)
        if task in reshipped:
            info = reshipped[task]
            assert f"`{task}`'s agents and logs come from its decisive re-run (`{info['from']}`)" in text
            assert f"seed {info['seed']}'s `{info['checkpoint']}` agent" in text
            assert "ATACOM at every physics step" in text  # the hockey presets' rate, from the entries' env
        else:
            assert f"the agents and logs of `{task}` were built on {manifest['built'][:10]}" in text
    commands = provenance.regenerate_commands()
    assert all(any(c in commands for c in info["regenerate"]) for info in reshipped.values())
