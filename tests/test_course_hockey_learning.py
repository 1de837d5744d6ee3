"""course.hockey_learning: notebook 07's drawing of the hockey tasks' held-out check (docs/learning_hockey.md)."""

import json

import numpy as np
import pytest

from trikaya_lite.course import hockey_learning


def cell(rate, steps, scores, target=50.0, above=0.0):
    return {
        "options": {"env": {"atacom_rate": rate} if rate != "control" else {}, "steps": steps},
        "scripted": {"name": "striker", "J": 2 * target},
        "zero_J": 3.0,
        "target": target,
        "target_share": 0.5,
        "seeds": {
            str(101 + i): {
                "score": s,
                "best_train_J": 1.2 * s + 2 * i,
                "C_max": 0.0,
                "above_bound": above,
                "outcomes": {},
            }
            for i, s in enumerate(scores)
        },
    }


def summary(**tasks_by_variant):
    return {
        "protocol": {"training_seeds": [101, 102, 103], "episodes": 100, "first_seed": 9_000_000},
        "variants": tasks_by_variant,
    }


def test_target_counts_count_the_scores_at_or_above_the_target():
    assert hockey_learning.target_counts(cell("physics", 100_000, [49.9, 50.0, 70.0])) == (2, 3)
    assert hockey_learning.target_counts(cell("control", 30_000, [10.0, 20.0, 30.0])) == (0, 3)


def test_the_description_orders_the_thesis_form_first_and_says_what_each_variant_reached():
    data = summary(
        preset={"planar_hit": cell("physics", 100_000, [60.0, 70.0, 40.0], above=0.02)},
        default={"planar_hit": cell("control", 30_000, [30.0, 35.0, 40.0], above=0.25)},
    )
    lines = hockey_learning.describe_heldout_check(data).splitlines()
    assert lines[0].startswith("- **Planar Hit**, Alg. 2.1 once per ΔT (thesis), 30k steps: 0 of 3 seeds")
    assert "scores 30.0–40.0; 25–25 % of episodes above the bound" in lines[0]
    assert lines[1].startswith("- **Planar Hit**, ATACOM at the physics rate, 100k steps: 2 of 3 seeds")
    assert "(50.0 = 0.5 × the striker's 100.0), 2 of 3 are steady" in lines[1]  # 40 < 0.8 x (1.2 x 40 + 4)


def test_a_variant_that_averaged_its_actors_says_so():
    averaged = cell("physics", 100_000, [60.0])
    averaged["options"]["config"] = {"twin_critics": True, "policy_average_epochs": 5}
    assert hockey_learning.variant_label(averaged) == "ATACOM at the physics rate, 100k steps, TD3, mean of 5 actors"
    averaged["options"]["config"] = {"policy_average_epochs": 1}
    assert hockey_learning.variant_label(averaged) == "ATACOM at the physics rate, 100k steps"


def test_the_figure_has_a_score_and_a_safety_panel_per_task():
    data = summary(
        default={"planar_hit": cell("control", 30_000, [30.0, 35.0]), "iiwa_hit": cell("control", 30_000, [20.0])}
    )
    fig = hockey_learning.plot_heldout_check(data)
    assert len(fig.axes) == 4
    assert [ax.get_title() for ax in fig.axes[:2]] == ["Planar Hit", "IIWA Hit"]


def test_the_shipped_summary_loads_and_holds_every_task(tmp_path):
    data = hockey_learning.load_heldout_check()
    tasks = {task for variant in data["variants"].values() for task in variant}
    assert tasks == set(hockey_learning.TASK_NAMES)
    assert hockey_learning.describe_heldout_check(data).count("\n") >= 5
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"runs": []}))
    with pytest.raises(ValueError, match="bad.json: not a held-out summary"):
        hockey_learning.load_heldout_check(bad)


def test_the_shipped_summary_is_the_one_the_committed_records_give():
    """final_check.py rebuilds the summary from benchmarks/learning_hockey/records; a record added or changed
    without re-running it leaves the notebook's figure stale, and this fails."""
    import importlib.util
    import sys
    from pathlib import Path

    folder = Path(__file__).resolve().parents[1] / "benchmarks" / "learning_hockey"
    sys.path[:0] = [str(folder), str(folder.parent)]
    try:
        spec = importlib.util.spec_from_file_location("final_check", folder / "final_check.py")
        final_check = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(final_check)
    finally:
        del sys.path[:2]
    rebuilt = json.loads(json.dumps(final_check.course_summary(folder / "records"), sort_keys=True))
    assert rebuilt == hockey_learning.load_heldout_check(), "run python benchmarks/learning_hockey/final_check.py"


def test_the_re_run_targets_read_each_full_run_s_held_out_score_from_its_own_files(tmp_path):
    from trikaya_lite.experiment.results import RESULTS_DIR

    found = hockey_learning.rerun_targets("planar_hit")
    assert found["complete"] == found["planned"] == len(found["seeds"])
    cell = next((RESULTS_DIR / "verdicts_planar_hit").glob("planar_hit_*"))
    summary = json.loads((cell / "summary.json").read_text())
    assert found["scripted_J"] == summary["reference_policies_heldout"]["striker"]["J"]  # the held-out states'
    for seed, row in found["seeds"].items():
        score = json.loads((cell / f"seed_{seed}" / "full" / "score.json").read_text())
        assert row["score"] == pytest.approx(np.mean([e["J"] for e in score["per_epoch"].values()]), abs=1e-9)
        logged = [json.loads(line)["J"] for line in (cell / f"seed_{seed}" / "full" / "log.jsonl").open()]
        assert row["best_training_J"] == max(logged[1:])  # epoch 0 is the untrained agent
        assert row["reached"] == (row["score"] >= 0.6 * found["scripted_J"])
        assert row["steady"] == (row["score"] >= 0.8 * row["best_training_J"])
    assert hockey_learning.rerun_targets("planar_defend", tmp_path) is None  # no re-run folder there
    assert "no seed of its decisive re-run" in hockey_learning.describe_rerun_targets("planar_defend", tmp_path)
    with pytest.raises(ValueError, match="'circular_track'"):
        hockey_learning.rerun_targets("circular_track")


def test_the_weight_averaging_line_is_computed_from_its_record(tmp_path):
    record = {
        "protocol": {"episodes": 3},
        "seeds": {"1": {}, "2": {}, "3": {}},
        "confirm": {
            "episodes": 3,
            "scripted_J": 50.0,
            "seeds": {
                "1": {"averaged_J": 60.0, "last_k_mean_J": 40.0},
                "2": {"averaged_J": 30.0, "last_k_mean_J": 35.0},
                "3": {"averaged_J": 45.0, "last_k_mean_J": 42.0},
            },
        },
    }
    (tmp_path / "best_planar_hit.json").write_text(json.dumps(record))
    line = hockey_learning.describe_weight_averaging("planar_hit", tmp_path)
    assert "3 re-run seeds, 3 fresh start states: the averaged actor 45.0 against 40.0" in line
    assert "+6.0 J on average, higher on 2 of 3 seeds; above the striker's 50.0 on 1." in line
    assert "not measured" in hockey_learning.describe_weight_averaging("planar_defend", tmp_path)
    (tmp_path / "best_iiwa_hit.json").write_text(json.dumps({"confirm": {}}))
    with pytest.raises(ValueError, match="no 'seeds' mapping"):
        hockey_learning.load_rerun_rescore("iiwa_hit", tmp_path)
    # the committed records read, with what the docs quote
    shipped = hockey_learning.load_rerun_rescore("planar_hit")
    assert shipped is not None and len(shipped["confirm"]["seeds"]) == len(shipped["seeds"])


def test_the_averaged_training_line_counts_both_sides_of_each_pair(tmp_path):
    def side(score, best):
        return {"score_J": score, "C_max": 0.0, "best_training_J": best, "steady": score >= 0.8 * best}

    record = {
        "task": "planar_hit",
        "window": 5,
        "target": 50.0,
        "scripted_J": 83.3,
        "seeds": {
            "1006": {"own": side(55.0, 72.0), "averaged": side(71.0, 78.0), "learning_identical": True},
            "1007": {"own": side(45.0, 50.0), "averaged": side(49.0, 70.0), "learning_identical": False},
        },
    }
    (tmp_path / "averaged_planar_hit.json").write_text(json.dumps(record))
    line = hockey_learning.describe_averaged_training("planar_hit", tmp_path)
    assert "2 re-run seeds" in line and "the re-run's on 1 of 2" in line
    assert "steady on 1 of 2 against 1 of 2" in line  # 71 >= 62.4 and 45 >= 40; 49 < 56 and 55 < 57.6
    assert "the target (50.0) on 1 against 1" in line and "median score 60.0 against 50.0, +10.0 J on average" in line
    assert (
        "higher on 2 of 2, paired t p = 0.34; above the striker's 83.3 on 0." in line
    )  # gains 16, 4: t = 10 / 6, df 1
    assert "not measured" in hockey_learning.describe_averaged_training("iiwa_hit", tmp_path)
    (tmp_path / "averaged_iiwa_hit.json").write_text(json.dumps({"seeds": []}))
    with pytest.raises(ValueError, match="averaged_iiwa_hit.json: not a record of averaged_pairs.py"):
        hockey_learning.load_averaged_pairs("iiwa_hit", tmp_path)
