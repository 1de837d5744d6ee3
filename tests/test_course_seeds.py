"""Notebook 09's "how many seeds" helpers: the power curves agree with the power analysis they draw."""

from __future__ import annotations

import numpy as np
import pytest

from trikaya_lite.course import seeds
from trikaya_lite.experiment import power, stats
from trikaya_lite.experiment.protocol import load_protocol


@pytest.fixture(scope="module")
def rows():
    return power.power_rows()


def test_each_curve_crosses_the_protocols_power_at_the_analysis_seed_count(rows):
    target = load_protocol().power
    curves = seeds.power_curves("ticket_beats_short", n_max=80, rows=rows)
    assert curves, "the shipped pilot sizes Ticket > Random Short on at least one task"
    for task, c in curves.items():
        for key in ("full", "half"):
            needed, curve = c["needed"][key], c[f"power_{key}"]
            if needed is None or needed > 80:
                assert (curve < target).all(), task
                continue
            i = int(np.flatnonzero(c["n"] == needed)[0])
            assert curve[i] >= target and (i == 0 or curve[i - 1] < target), (task, key, needed)
        assert np.all(np.diff(c["power_full"]) >= -1e-12), f"{task}: power must not fall with more seeds"
        assert (c["power_half"] <= c["power_full"] + 1e-12).all()


def test_the_curves_use_the_sd_bound_not_the_pilots_sd(rows):
    row = next(r for r in rows if r.claim == "ticket_beats_short" and r.effect is not None)
    c = seeds.power_curves("ticket_beats_short", rows=[row])[row.task]
    assert c["sd_bound"] > c["sd"]
    at_5 = c["power_full"][c["n"] == 5][0]
    assert at_5 == pytest.approx(stats.t_power(abs(row.effect), row.sd_bound, 5, load_protocol().alpha, "greater"))


@pytest.mark.parametrize(
    "claim, n_max, message",
    [
        ("no_such_claim", 80, "unknown claim 'no_such_claim'"),
        ("ticket_on_par_with_full", 80, "is a parity claim"),
        ("ticket_beats_short", 2, "n_max must be an integer of at least 3"),
    ],
)
def test_bad_arguments_are_named(rows, claim, n_max, message):
    with pytest.raises(ValueError, match=message):
        seeds.power_curves(claim, n_max=n_max, rows=rows)


def test_the_figures_draw_one_panel_per_task_and_the_three_aggregate_panels(rows):
    import matplotlib.pyplot as plt

    fig = seeds.plot_power_curves("ticket_beats_short", rows=rows)
    assert len(fig.axes) == len(seeds.power_curves("ticket_beats_short", rows=rows))
    plt.close(fig)
    fig = seeds.plot_cross_task_aggregates()
    assert len(fig.axes) == 3
    plt.close(fig)


def test_the_re_run_gaps_are_the_seeds_and_decisions_of_the_results_page():
    """Notebook 09's pilot-beside-re-run figure reads what the results page decides (results.protocol_decisions)."""
    from trikaya_lite.experiment import results
    from trikaya_lite.experiment.analysis import claim_values

    gaps = seeds.rerun_gaps("ticket_beats_short")
    reruns = results.rerun_cells()
    assert set(gaps) == {t for t, r in reruns.items() if "data" in r}
    pilot = results.csm_on_cells(results.RESULTS_DIR / "main")
    cells = {**pilot, **{t: r["data"] for t, r in reruns.items() if "data" in r}}
    rows, _ = results.protocol_decisions(cells, results.csm_off_cells(results.RESULTS_DIR / "csm_off"), csm_on=pilot)
    for task, sides in gaps.items():
        rerun = sides["re-run"]
        assert len(rerun["diffs"]) == reruns[task]["planned"] == rerun["decision"]["n"]
        assert len(sides["pilot"]["diffs"]) == len(pilot[task]["full"]["final_J"])
        data = reruns[task]["data"]
        want = np.subtract(claim_values(data, "ticket", "J"), claim_values(data, "random_short", "J"))
        assert np.array_equal(rerun["diffs"], want)
        row = next(d for _, t, d, _ in rows if t == task and d["claim"] == "ticket_beats_short")
        assert rerun["decision"] == row
        assert rerun["decision"]["mean"] == pytest.approx(float(np.mean(want)), abs=1e-12)


def test_the_re_run_gaps_refuse_hypothesis_1_and_unknown_claims_by_name():
    for claim in ("hypothesis_1", "ticket_beats_ful"):
        with pytest.raises(ValueError, match=claim):
            seeds.rerun_gaps(claim)


def test_the_re_run_figure_has_one_panel_per_finished_re_run():
    import matplotlib.pyplot as plt

    fig = seeds.plot_rerun_gaps("ticket_on_par_with_full")
    assert len(fig.axes) == len(seeds.rerun_gaps("ticket_on_par_with_full"))
    plt.close(fig)


def test_one_task_s_re_run_view_covers_every_paired_claim_with_the_page_s_decisions():
    from trikaya_lite.experiment import results

    finished = [t for t, r in results.rerun_cells().items() if "data" in r]
    assert finished, "the committed Circular Track and Planar Hit re-runs are finished"
    paired = [n for n, c in load_protocol().claims.items() if not c.a.startswith("csm_")]
    for task in finished:
        claims = seeds.task_reruns(task)
        assert list(claims) == paired
        for claim, sides in claims.items():
            gap = seeds.rerun_gaps(claim)[task]
            for side in ("pilot", "re-run"):
                assert sides[side]["decision"] == gap[side]["decision"]
                assert np.array_equal(sides[side]["diffs"], gap[side]["diffs"])
        table = seeds.describe_task_reruns(task).splitlines()
        assert table[0].startswith("| claim | run |") and len(table) == 2 + 2 * len(paired)
        n = results.rerun_cells()[task]["planned"]
        assert sum(f"| re-run | {n} |" in row for row in table) == len(paired)


def test_an_unfinished_re_run_reports_its_progress_and_draws_nothing(tmp_path):
    import json

    from trikaya_lite.experiment import results
    from trikaya_lite.experiment.sweep import load_sweep

    spec = load_sweep(results.SWEEP_FILES / "verdicts_iiwa_hit.yaml")
    folder = tmp_path / "verdicts_iiwa_hit"
    folder.mkdir()
    (folder / "sweep.json").write_text(json.dumps(spec.to_dict()))
    planned = len(spec.seeds)
    assert f"has 0 of its {planned} seeds committed" in seeds.rerun_progress("iiwa_hit", tmp_path)
    assert "has not started" in seeds.rerun_progress("planar_defend", tmp_path)
    with pytest.raises(ValueError, match="wait for all"):
        seeds.plot_task_reruns("iiwa_hit", tmp_path)
    with pytest.raises(ValueError, match="'ice_hockey'"):
        seeds.task_reruns("ice_hockey")
