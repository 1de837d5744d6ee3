"""The helpers of the task studies (notebooks 06-08): numbers from logs, figures, tables, episodes, live runs."""

from __future__ import annotations

import json

import numpy as np
import pytest
from matplotlib import cbook
from matplotlib.figure import Figure

from trikaya_lite import make, pretrained
from trikaya_lite.course import replays, studies
from trikaya_lite.course.live_runs import BUDGET_KEYS, budget_sentence, run_budget
from trikaya_lite.experiment.report import moving_average

TASKS = ("circular_track", "planar_hit", "planar_defend", "iiwa_hit")


def _rows(values, train=1.0, evaluate=0.5):
    """Epoch rows with J = values (epoch 0 first) and fixed times."""
    return [
        {
            "epoch": i,
            "J": float(v),
            "C_max": 0.01 * (i + 1),
            "train_time_s": 0.0 if i == 0 else train,
            "eval_time_s": evaluate,
            "wall_time_s": train + evaluate,
        }
        for i, v in enumerate(values)
    ]


def _logs():
    return {
        "random_short": {1: _rows([0, 1, 2, 3]), 0: _rows([0, 2, 2, 2])},
        "full": {0: _rows([0, 5, 6, 7], train=3.0), 1: _rows([0, 4, 4, 9], train=3.0)},
        "ticket": {0: _rows([0, 3, 4, 5], train=0.5), 1: _rows([0, 6, 6, 6], train=0.5)},
    }


# ---------------------------------------------------------------------------------- numbers from logs
def test_final_and_trained_values_pick_the_rows_in_branch_and_seed_order():
    final, trained = studies.final_values(_logs()), studies.trained_values(_logs())
    assert list(final) == list(trained) == list(studies.BRANCHES)
    assert final["random_short"].tolist() == [2.0, 3.0]  # seed 0 first, whatever the dict order
    assert trained["full"].tolist() == [5, 6, 7, 4, 4, 9]  # epoch 0 (untrained) left out


@pytest.mark.parametrize(
    "logs, problem",
    [
        ({}, "non-empty"),
        ({"fulll": {0: _rows([1])}}, "unknown branches"),
        ({"full": {}}, "no seeds"),
        ({"full": {0: []}}, "no epoch rows"),
    ],
)
def test_bad_logs_are_an_error_naming_the_problem(logs, problem):
    with pytest.raises(ValueError, match=problem):
        studies.final_values(logs)


def test_a_missing_metric_is_an_error_naming_it():
    with pytest.raises(ValueError, match="'R'"):
        studies.final_values(_logs(), "R")


@pytest.mark.parametrize("seed", range(4))
def test_box_stats_are_what_matplotlib_draws(seed):
    values = np.random.default_rng(seed).standard_t(2, size=7 + 5 * seed)  # heavy tails: outliers likely
    ours, theirs = studies.box_stats(values), cbook.boxplot_stats(values, whis=1.5)[0]
    for key, other in (
        ("q1", "q1"),
        ("median", "med"),
        ("q3", "q3"),
        ("iqr", "iqr"),
        ("whisker_low", "whislo"),
        ("whisker_high", "whishi"),
    ):
        assert ours[key] == pytest.approx(theirs[other]), key
    assert sorted(ours["outliers"]) == pytest.approx(sorted(theirs["fliers"]))


def test_box_stats_refuse_empty_or_non_finite_values():
    for bad in ([], [1.0, np.nan]):
        with pytest.raises(ValueError, match="finite values"):
            studies.box_stats(bad)


def test_learning_curves_are_the_moving_means_and_their_spread_over_seeds():
    curves = studies.learning_curves(_logs(), window=2)
    ticket = np.array([moving_average([0, 3, 4, 5], 2), moving_average([0, 6, 6, 6], 2)])
    assert curves["ticket"]["epochs"].tolist() == [0, 1, 2, 3]
    assert np.allclose(curves["ticket"]["mean"], ticket.mean(0)) and np.allclose(curves["ticket"]["std"], ticket.std(0))


def test_learning_curves_need_seeds_of_equal_length_and_a_positive_window():
    logs = _logs()
    logs["full"][1] = logs["full"][1][:2]
    with pytest.raises(ValueError, match="different numbers of epochs"):
        studies.learning_curves(logs)
    with pytest.raises(ValueError, match="window"):
        studies.learning_curves(_logs(), window=0)


@pytest.mark.parametrize("task", TASKS)
def test_time_per_epoch_and_the_resource_rows_are_the_pipelines(task):
    logs, summary = pretrained.load_logs(task), pretrained.load_summary(task)
    rows = {r["branch"]: r for r in studies.resource_rows(summary)}
    for branch in studies.BRANCHES:
        recorded = summary["branches"][branch]
        assert studies.time_per_epoch(logs[branch]) == pytest.approx(recorded["time_per_epoch_s"])
        assert rows[branch]["speed_up_percent"] == pytest.approx(recorded["relative_speed_up_percent"])
        assert rows[branch]["parameter_reduction_percent"] == pytest.approx(recorded["parameter_reduction_percent"])
        hidden = sum(recorded["actor_hidden"]) / sum(summary["branches"]["full"]["actor_hidden"])
        assert rows[branch]["layer_size_reduction_percent"] == pytest.approx(100 * (1 - hidden))


def test_time_per_epoch_leaves_out_the_untrained_evaluation():
    assert studies.time_per_epoch(_logs()["full"]) == pytest.approx(3.5)
    with pytest.raises(ValueError, match="no trained epochs"):
        studies.time_per_epoch({0: _rows([1.0])})


# ---------------------------------------------------------------------------------- sentences
def test_compare_measures_the_gap_against_the_wider_box():
    c = studies.compare({"ticket": [1.0, 2.0, 3.0, 4.0, 5.0], "random_short": [0.0, 0.5, 1.0, 1.5, 2.0]})
    assert c["gap"] == 2.0 and c["larger_iqr"] == 2.0 and not c["exceeds_iqr"] and c["wins"] == 5


@pytest.mark.parametrize(
    "ticket, short, words",
    [
        ([10, 11, 12], [1, 2, 3], ("is above", "larger than the wider", "ahead in 3 of 3")),
        ([1, 2, 3], [10, 11, 12], ("is below", "larger than the wider", "ahead in 0 of 3")),
        ([1, 5, 9], [2, 4, 8], ("is above", "not larger", "ahead in 2 of 3")),
        ([1, 2, 3], [3, 2, 1], ("same median", "not larger", "ahead in 1 of 3")),
    ],
)
def test_the_sentence_follows_the_numbers_whichever_way_they_go(ticket, short, words):
    sentence = studies.describe_comparison({"ticket": np.array(ticket, float), "random_short": np.array(short, float)})
    for word in words:
        assert word in sentence, (word, sentence)


def test_compare_names_a_missing_branch():
    with pytest.raises(ValueError, match="'random_short'"):
        studies.compare({"ticket": [1.0]})


# ---------------------------------------------------------------------------------- figures and tables
def _dashed(ax) -> int:
    return sum(line.get_linestyle() == "--" for line in ax.get_lines())


def test_fig_5_2_has_a_box_per_branch_curves_and_the_reference_lines():
    references = {"zero": {"J": 1.0}, "random": {"J": 2.0}}
    fig = studies.plot_returns(_logs(), references)
    box, curve = fig.axes
    assert isinstance(fig, Figure) and [t.get_text() for t in box.get_xticklabels()] == [
        studies.LABELS[b] for b in studies.BRANCHES
    ]
    assert _dashed(box) == _dashed(curve) == 2
    assert len(curve.get_legend().get_texts()) == 3


def test_the_final_value_and_constraint_box_plots_draw_every_branch():
    assert len(studies.plot_final_returns(_logs()).axes[0].get_xticklabels()) == 3
    ax = studies.plot_constraint(_logs()).axes[0]
    assert ax.get_yscale() == "log" and len(ax.get_xticklabels()) == 3


def test_the_resource_table_shows_one_row_per_branch_as_html_and_text():
    table = studies.resource_table(pretrained.load_summary("planar_hit"))
    page, text = table._repr_html_(), str(table)
    assert page.count("<tr>") == 4 and "(reference)" in page and "relative speed-up" in page
    assert len(text.splitlines()) == 1 + 2 + 3  # caption, header and rule, three branches


def test_tables_escape_their_cells():
    assert "&lt;b&gt;" in studies.Table(["a"], [["<b>"]])._repr_html_()


def test_the_resource_rows_need_a_summary_with_full():
    with pytest.raises(ValueError, match="branches"):
        studies.resource_rows({"branches": {"ticket": {}}})


def test_two_summaries_compare_side_by_side_with_each_runs_reference_policies():
    summary = pretrained.load_summary("circular_track")
    same = studies.plot_run_comparison(summary, summary).axes[0]
    other = json.loads(json.dumps(summary))
    other["reference_policies"]["random"]["J"] += 1.0  # another preset: other start states, other values
    dotted = studies.plot_run_comparison(summary, other).axes[0]
    lines = len(summary["reference_policies"])
    assert len(same.get_legend().get_texts()) == 2 and _dashed(same) == _dashed(dotted) == lines
    assert sum(line.get_linestyle() == ":" for line in dotted.get_lines()) == lines
    assert not any(line.get_linestyle() == ":" for line in same.get_lines())


# ---------------------------------------------------------------------------------- episodes and animations
def test_frame_indices_keep_the_first_and_last_and_respect_the_bound():
    for length, bound in ((1000, 6), (7, 60), (2, 2), (101, 11)):
        indices = replays._frame_indices(length, bound)
        assert indices[0] == 0 and indices[-1] == length - 1 and len(indices) <= bound + 1
        assert indices == sorted(set(indices))
    with pytest.raises(ValueError, match="max_frames"):
        replays._frame_indices(10, 1)


@pytest.fixture(scope="module")
def circle_agents():
    return {b: pretrained.load_agent("circular_track", b) for b in studies.BRANCHES}


def test_every_branch_starts_from_the_same_state(circle_agents):
    episodes = studies.record_branches("circular_track", circle_agents, seed=3, max_steps=5)
    starts = [e.states[0].q for e in episodes.values()]
    assert all(np.array_equal(starts[0], q) for q in starts)
    assert all(e.steps == 5 and not e.finished for e in episodes.values())
    assert len({float(e.states[-1].q[0]) for e in episodes.values()}) > 1, "the agents act differently"


def test_a_matplotlib_animation_has_three_panels_and_few_frames(circle_agents):
    animation = studies.branch_animation("circular_track", circle_agents, max_frames=3, max_steps=8)
    assert animation.renderer == "matplotlib drawing" and len(animation.figure.axes) == 3
    assert animation.to_html().count("data:image/png;base64") == 3  # 9 states (8 steps): frames 0, 4 and 8


def test_a_mujoco_animation_uses_mujoco_frames_or_says_why_not(circle_agents, monkeypatch, capsys):
    animation = studies.branch_animation("circular_track", circle_agents, backend="mujoco", max_frames=2, max_steps=3)
    works, _ = studies.mujoco_frames(make("circular_track", backend="mujoco"), (32, 32))
    assert animation.renderer == ("MuJoCo offscreen" if works else "matplotlib drawing")
    monkeypatch.setattr(replays, "mujoco_frames", lambda env, size: (False, "no OpenGL in this test"))
    fallback = studies.branch_animation("circular_track", circle_agents, backend="mujoco", max_frames=2, max_steps=3)
    assert fallback.renderer == "matplotlib drawing" and "no OpenGL in this test" in capsys.readouterr().out
    for player in (animation, fallback):
        assert player.to_html().count("data:image/png;base64") == 2


def test_pymunk_frames_are_never_mujoco_frames():
    works, reason = studies.mujoco_frames(make("circular_track", backend="pymunk"), (32, 32))
    assert not works and "pymunk" in reason


def test_a_policy_must_be_an_agent_or_a_callable():
    with pytest.raises(ValueError, match="frozen_policy"):
        studies.record_branches("circular_track", {"full": 3})


# ---------------------------------------------------------------------------------- notebooks 07 and 08
def test_two_engines_start_alike_and_their_gaps_are_the_state_differences():
    agent = pretrained.load_agent("planar_hit", "ticket")
    result = studies.backend_comparison("planar_hit", agent, seed=1, max_steps=20)
    a, b = (result["runs"][k] for k in ("pymunk", "mujoco"))
    assert result["start_gap"] == 0.0 and a["steps"] == b["steps"] == 20
    common = min(len(a["q"]), len(b["q"]))
    assert np.allclose(result["difference"]["q"], np.linalg.norm(a["q"][:common] - b["q"][:common], axis=1))
    assert set(result["difference"]) == {"t", "q", "effector", "puck"}
    assert a["J"] == pytest.approx(np.sum(0.99 ** np.arange(20) * a["rewards"]))
    assert len(studies.plot_backend_comparison(result).axes) == 2


def test_backend_comparison_needs_two_different_engines():
    with pytest.raises(ValueError, match="two different engines"):
        studies.backend_comparison("circular_track", lambda obs: np.zeros(1), backends=("pymunk", "pymunk"))


@pytest.mark.parametrize("csm", [True, False])
def test_a_constraint_trace_records_f_g_and_their_violation(csm):
    env = make("circular_track", csm=csm)
    rng = np.random.default_rng(0)
    trace = studies.constraint_trace(env, lambda obs: rng.uniform(-1, 1, env.action_space.shape), seed=0, max_steps=30)
    assert trace["f"].shape == (31, 1) and trace["g"].shape == (31, env.task.constraints.G)
    assert np.allclose(trace["c"], np.maximum(np.abs(trace["f"]).max(1), trace["g"].max(1)))
    assert np.allclose(np.diff(trace["t"]), env.task.dt) and trace["csm"] is csm
    assert len(studies.plot_constraint_traces({"run": trace}).axes) == 2


def test_outcomes_score_agents_and_the_reference_policies_on_the_same_start_states():
    agents = {"ticket": pretrained.load_agent("planar_hit", "ticket")}
    table = studies.outcomes("planar_hit", agents, episodes=1)
    env = make("planar_hit")
    assert list(table) == ["ticket", *env.task.reference_policies(env)]
    assert {"J", "R", "hit", "goal"} <= set(table["striker"]) and "has_hit" not in table["striker"]
    assert str(studies.outcome_table(table, ["J", "hit"])).count("\n") == 1 + len(table)


# ---------------------------------------------------------------------------------- live runs
def test_a_live_spec_is_the_shipped_one_with_one_seed_and_the_test_preset():
    spec, shipped = studies.live_spec("planar_defend", seed=4), pretrained.load_summary("planar_defend")["spec"]
    assert spec.seeds == (4,) and spec.preset == "test"  # conftest: test mode
    for key in ("task", "backend", "csm", "sparsity", "method", "overrides", "prune_critic"):
        assert getattr(spec, key) == shipped[key], key
    assert studies.live_spec("planar_defend", preset="classroom").preset == "classroom"


def test_a_live_spec_takes_its_budget_from_its_preset_and_keeps_the_shipped_settings():
    """A reshipped task's run (a decisive re-run: 50 epochs, held-out score, ATACOM at the physics rate) is
    replayed live at the preset's budget, without the protocol's score, with everything else as shipped."""
    shipped = pretrained.load_summary("planar_hit")["spec"]
    spec = studies.live_spec("planar_hit", preset="classroom")
    assert not set(spec.overrides) & set(BUDGET_KEYS) and spec.heldout_score is False
    assert spec.overrides == {k: v for k, v in shipped.get("overrides", {}).items() if k not in BUDGET_KEYS}
    assert spec.atacom_rate == shipped.get("atacom_rate", "control") and spec.sparsity == shipped["sparsity"]
    live = {"spec": spec.to_dict()}
    assert run_budget(live) == "15 epochs x 2,000 steps"  # the classroom preset (Table 5.2's budget, shortened)
    assert (
        budget_sentence(live, live)
        == "Per run: the shipped run trained 15 epochs x 2,000 steps, yours 15 epochs x 2,000 steps."
    )
    epochs = {**shipped, "overrides": {"epochs": 50}, "seeds": [0]}
    assert run_budget({"spec": epochs}).startswith("50 epochs")


def test_a_live_run_runs_the_pipeline_into_a_folder_and_reads_its_logs(tmp_path, monkeypatch):
    shipped = pretrained.load_logs("circular_track")
    seen = {}

    def fake_pipeline(spec, out, quiet=False):  # writes what run_pipeline writes, from the shipped logs
        seen.update(spec=spec, quiet=quiet)
        (out / "pipeline.json").write_text(json.dumps(spec.to_dict()))
        for branch in studies.BRANCHES:
            folder = out / f"seed_{spec.seeds[0]}" / branch
            folder.mkdir(parents=True)
            folder.joinpath("log.jsonl").write_text("\n".join(json.dumps(r) for r in shipped[branch][0]))
        return {"verdict": "fake"}

    monkeypatch.setattr("trikaya_lite.experiment.pipeline.run_pipeline", fake_pipeline)
    live = studies.live_pipeline("circular_track", seed=0, out=tmp_path)
    assert live.out == tmp_path and live.summary == {"verdict": "fake"} and seen["quiet"] is True
    assert seen["spec"].seeds == (0,) and live.logs == {b: {0: shipped[b][0]} for b in studies.BRANCHES}


def test_reading_logs_needs_a_pipeline_folder(tmp_path):
    with pytest.raises(ValueError, match="pipeline.json"):
        studies.read_pipeline_logs(tmp_path)


def test_close_reference_lines_are_named_without_overlapping_labels():
    """Issue 20, section 5: Fig. 5.2's 'random policy' and 'zero policy' labels were drawn on top of each other."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6, 4))
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    ax.plot([0, 10], [40, 60])
    studies.draw_references(
        ax,
        {
            "zero": {"J": 47.9},
            "random": {"J": 47.5},
            "tracker": {"J": 54.6},
            "a": {"J": 44.0},
            "b": {"J": 44.1},
            "c": {"J": 44.2},
        },
    )
    fig.canvas.draw()
    texts = [t for t in ax.texts]
    assert sorted(t.get_text() for t in texts) == [
        "c / b / a policies",
        "random policy",
        "tracker policy",
        "zero policy",
    ]
    boxes = [t.get_window_extent() for t in texts]
    assert not any(a.overlaps(b) for i, a in enumerate(boxes) for b in boxes[i + 1 :])


# ---------------------------------------------------------------------------------- the same seeds, two runs
def test_rerun_final_values_reads_both_committed_sweeps_over_their_shared_seeds():
    from trikaya_lite.experiment.analysis import cell_data
    from trikaya_lite.experiment.results import RESULTS_DIR

    runs = studies.rerun_final_values("planar_hit")
    seeds = runs["seeds"]
    for name in ("main", "main_auto"):
        expected = cell_data(RESULTS_DIR / name / "planar_hit_csm-on_z0.97", seeds)
        for branch in studies.BRANCHES:
            np.testing.assert_array_equal(runs[name][branch], expected[branch]["final_J"])
    np.testing.assert_array_equal(runs["main"]["full"], runs["main_auto"]["full"])  # Full is numpy in both


def test_rerun_final_values_names_a_missing_sweep_or_task():
    with pytest.raises(FileNotFoundError):
        studies.rerun_final_values("planar_hit", sweeps=("main", "no_such_sweep"))
    with pytest.raises(ValueError, match="'planar_hit'"):
        studies.rerun_final_values("planar_hit", sweeps=("main", "sparsity"))  # the sparsity sweep: Circular Track


def test_plot_paired_gaps_labels_each_run_with_its_verdict():
    from trikaya_lite.experiment.analysis import judge

    runs = {
        "a": {"ticket": np.array([5.0, 6, 7]), "random_short": np.array([1.0, 2, 3])},
        "b": {"ticket": np.array([1.0, 2, 3]), "random_short": np.array([5.0, 6, 7])},
        "seeds": [0, 1, 2],
    }
    fig = studies.plot_paired_gaps(runs)
    ax = fig.axes[0]
    labels = [t.get_text() for t in ax.get_xticklabels()]
    assert labels[0].endswith(judge([5, 6, 7], [1, 2, 3], "greater")[0]) and labels[0].endswith("reproduced")
    assert labels[1].startswith("b\nmean -4.0") and labels[1].endswith("contradicted")
    np.testing.assert_array_equal(ax.lines[0].get_ydata(), [4.0, -4.0])  # seed 0 in run a, then in run b


def test_the_final_returns_figure_draws_the_tickets_paired_differences_on_their_own_scale():
    """Issue 37: a verdict that lives in a difference far smaller than the returns' axis gets its own panel."""
    from matplotlib.collections import PathCollection
    from trikaya_lite.experiment import analysis

    logs = _logs()
    found = studies.final_differences(logs)
    assert list(found) == ["full", "random_short"]
    # seeds 0, 1: ticket 5, 6; full 7, 9; random short 2, 3
    np.testing.assert_array_equal(found["full"]["per_seed"], [-2.0, -3.0])
    np.testing.assert_array_equal(found["random_short"]["per_seed"], [3.0, 3.0])
    assert found["random_short"]["verdict"] == analysis.judge([5, 6], [2, 3], "greater")[0] == "too few seeds (2)"
    right = studies.plot_final_returns(logs).axes[1]
    dots = [c.get_offsets()[:, 1] for c in right.collections if isinstance(c, PathCollection)]
    np.testing.assert_array_equal(sorted(dots[0]), [-3.0, -2.0])
    assert right.get_ylim()[0] < -3.0 and right.get_ylim()[1] < 5.0  # the differences' scale, not J's
    assert "too few seeds" in right.get_xticklabels()[1].get_text()
