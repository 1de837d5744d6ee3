"""benchmarks/peer_sb3.py runs end to end on a tiny budget: every algorithm gets the preset's env steps and updates,
is scored on the held-out states, and its records give the same table again with --report."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("stable_baselines3", reason="stable-baselines3 is not installed (pip install -r environment.txt)")

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "peer_sb3.py"


def run(*args, check=True):
    return subprocess.run(
        [sys.executable, str(SCRIPT), *args], capture_output=True, text=True, check=check, cwd=SCRIPT.parents[1]
    )


@pytest.mark.slow
def test_tiny_budget_end_to_end(tmp_path):
    from trikaya_lite.experiment import preset_config

    out = tmp_path / "runs.jsonl"
    result = run("--test", "--tasks", "circular_track", "--seeds", "3", "--out", str(out))
    items = [json.loads(line) for line in out.read_text().splitlines()]
    runs = [item for item in items if item["kind"] == "run"]
    assert [r["algo"] for r in runs] == ["ddpg", "sb3-td3", "sb3-sac"]
    test = preset_config("test")
    for r in runs:
        assert r["env_steps"] == test.warmup + test.epochs * test.steps_per_epoch, r["algo"]
        assert r["updates"] == test.epochs * test.steps_per_epoch, r["algo"]
        assert len(r["curve"]) == test.epochs and len(r["heldout_J"]) == min(5, test.epochs)
        assert r["score"] == pytest.approx(sum(r["heldout_J"]) / len(r["heldout_J"]))
        assert r["last"] == r["heldout_J"][-1] and r["best_epoch_J"] == max(r["curve"])
        assert r["train_s"] > 0 and 0 < r["cpu_share"]
    table = result.stdout
    for algo in ("ddpg", "sb3-td3", "sb3-sac"):
        assert f"| circular_track (400 steps) | {algo} | 3 |" in table
    assert "reference policies on the same held-out states, circular_track: zero" in table
    assert "machine: " in table and "commit " in table
    again = run("--report", str(out)).stdout
    assert again.strip() == table.strip()


def test_bad_budget_is_refused_naming_it():
    result = run("--steps", "1234", "--tasks", "circular_track", check=False)
    assert result.returncode != 0
    assert "1234" in result.stderr and "steps_per_epoch 2000" in result.stderr


@pytest.mark.slow
def test_env_options_reach_every_algorithm_and_the_record(tmp_path):
    out = tmp_path / "runs.jsonl"
    options = '{"atacom_rate": "physics"}'
    run("--test", "--tasks", "planar_defend", "--algos", "ddpg", "sb3-td3", "--env", options, "--out", str(out))
    runs = [json.loads(line) for line in out.read_text().splitlines() if '"kind": "run"' in line]
    assert [r["env"] for r in runs] == [{"atacom_rate": "physics"}] * 2


def test_ddpg_refuses_env_options_training_would_not_see():
    sys.path.insert(0, str(SCRIPT.parent))
    try:
        import peer_sb3
    finally:
        sys.path.remove(str(SCRIPT.parent))
    with pytest.raises(ValueError, match="end_at_bounce"):
        peer_sb3.run_ddpg("planar_defend", "pymunk", True, 0, {}, None, None, {"end_at_bounce": True})


def test_the_hockey_records_sit_beside_sb3_only_with_the_same_setup(tmp_path):
    """The committed final-check records become DDPG rows; a record of another budget is refused, naming the task."""
    records = SCRIPT.parent / "learning_hockey" / "records" / "preset"
    table = run("--hockey-records", str(records)).stdout
    score = json.loads((records / "planar_hit_s101" / "score_heldout.json").read_text())["score"]
    assert f"| planar_hit (100,000 steps) | ddpg | 101 102 103 104 105 | {score:.1f} / " in table
    assert "held-out states reset(seed=9000000 + i), i < 100" in table
    other = tmp_path / "other.jsonl"
    other.write_text(
        json.dumps({"kind": "run", "task": "planar_hit", "algo": "sb3-td3", "seed": 101, "warmup": 5000, "epochs": 15})
        + "\n"
    )
    result = run("--report", str(other), "--hockey-records", str(records), check=False)
    assert result.returncode != 0 and "planar_hit: the records differ" in result.stderr


def test_the_docs_table_is_the_report_of_the_committed_records():
    """docs/peer_sb3.md's per-task table is the script's report of benchmarks/peer_sb3_records and the hockey
    records; a record added or changed without pasting the report again fails here."""
    root = SCRIPT.parents[1]
    records = sorted(str(p) for p in (root / "benchmarks" / "peer_sb3_records").glob("*.jsonl"))
    hockey = root / "benchmarks" / "learning_hockey" / "records" / "preset"
    report = run("--report", *records, "--hockey-records", str(hockey)).stdout.strip()
    doc = (root / "docs" / "peer_sb3.md").read_text()
    block = doc.split("<!-- peer-presets:begin -->\n", 1)[1].split("\n<!-- peer-presets:end -->", 1)[0]
    assert block.strip() == report, "paste the report of `python benchmarks/peer_sb3.py --report ...` into the doc"
