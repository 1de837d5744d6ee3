"""The evaluation protocol file and its loader, the sweep planner and the power analysis on the committed pilot."""

from pathlib import Path

import numpy as np
import pytest
import yaml

from trikaya_lite.experiment import planner, power, stats
from trikaya_lite.experiment.protocol import PROTOCOL_FILE, load_protocol
from trikaya_lite.experiment.thesis_numbers import THESIS
from trikaya_lite.experiment.sweep import complete_cells

RESULTS = Path(__file__).resolve().parent.parent / "trikaya_lite" / "pretrained" / "results"


def _write(tmp_path, **changes):
    data = yaml.safe_load(PROTOCOL_FILE.read_text())
    for key, value in changes.items():
        node, *path = key.split(".")
        target = data
        for part in [node, *path][:-1]:
            target = target[part]
        target[[node, *path][-1]] = value
    path = tmp_path / "protocol.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_the_committed_protocol_loads_and_states_every_claim_of_chapter_5():
    p = load_protocol()
    assert p.last_k >= 1 and p.episodes >= 100 and p.correction == "holm"
    assert set(p.claims) == {
        "ticket_beats_short",
        "ticket_on_par_with_full",
        "ticket_c_max_not_above_full",
        "ticket_plateaus_first",
        "hypothesis_1",
    }
    training = range(12345, 12345 + 25)
    assert not set(training) & set(p.held_out_seeds())
    # the thesis's effect is read from thesis_numbers.THESIS, not typed again
    claim = p.claims["ticket_beats_short"]
    assert p.thesis_delta(claim, "planar_hit") == THESIS["planar_hit"]["median_J"]["ticket"] - 9.0
    assert p.thesis_delta_source(claim, "iiwa_hit") == "max_J"  # IIWA Hit has no ticket median
    reference = {"zero": {"J": 2.0}, "striker": {"J": 82.0}}
    assert p.margin(p.claims["ticket_on_par_with_full"], "planar_hit", reference) == pytest.approx(8.0)
    assert p.margin(p.claims["ticket_c_max_not_above_full"], "planar_hit") == p.c_max_margin
    assert p.margin(claim, "planar_hit") is None


@pytest.mark.parametrize(
    "change, message",
    [
        ({"score.start_seed": 12340}, "overlaps the training's evaluation states"),
        ({"score.episodes": 20}, "score.episodes"),
        ({"alpha": 0.7}, "alpha"),
        ({"correction": "bonferroni"}, "'bonferroni' is not one of"),
        ({"claims.ticket_beats_short.kind": "bigger"}, "kind 'bigger' is not one of"),
        ({"claims.ticket_beats_short.thesis_delta": ["mean_J"]}, "'mean_J' is not a THESIS key"),
        ({"claims.hypothesis_1.tasks": ["air_hockey"]}, "'air_hockey' is not one of the protocol's tasks"),
        ({"scripted": {"circular_track": "tracker"}}, "scripted must name one reference policy for each task"),
    ],
)
def test_bad_protocols_are_refused_with_the_key_named(tmp_path, change, message):
    with pytest.raises(ValueError, match=message) as error:
        load_protocol(_write(tmp_path, **change))
    assert "protocol.yaml" in str(error.value)


def test_the_planner_costs_a_cell_from_its_committed_runs():
    spec = next(iter(planner.load_sweep(RESULTS.parent / "sweeps" / "main.yaml").cells().values()))
    seconds, source = planner.cost_of(spec)
    cell = RESULTS / "main" / complete_cells(RESULTS / "main")[0][0]
    expected = np.mean([planner.per_seed_cost(spec, cell, s) for s in range(5)])
    assert seconds == pytest.approx(expected) and source.startswith("main/") and "5 runs" in source
    # a branch's three logs are part of the cost
    logs = sum(planner.run_resources(planner.read_log(cell / "seed_0" / b))["total_time_s"] for b in planner.BRANCHES)
    assert planner.per_seed_cost(spec, cell, 0) >= logs


def test_a_held_out_scored_cell_costs_its_unscored_twin_plus_the_estimated_scoring():
    from dataclasses import replace

    spec = next(iter(planner.load_sweep(RESULTS.parent / "sweeps" / "main.yaml").cells().values()))
    scored = replace(spec, heldout_score=True)
    plain_s, _ = planner.cost_of(spec)
    scored_s, source = planner.cost_of(scored)
    assert source.endswith("+ the held-out score") and planner.cell_key(scored) == planner.cell_key(spec)
    cell = RESULTS / "main" / complete_cells(RESULTS / "main")[0][0]
    evaluation = np.mean([planner.evaluation_s(spec, cell, s) for s in range(5)])
    # three branches' last 5 actors on 100 held-out episodes, at the training evaluation's cost per episode
    per_test = spec.full_config().episodes_per_test
    assert scored_s - plain_s == pytest.approx(evaluation * 5 * 100 / per_test)
    assert planner.scoring_cost(spec, evaluation) == 0.0


def test_a_cell_without_a_committed_twin_is_costed_roughly_from_its_nearest_kin_and_says_how_it_differs():
    from dataclasses import replace

    main_auto = planner.load_sweep(RESULTS.parent / "sweeps" / "main_auto.yaml").cells()
    spec = next(s for s in main_auto.values() if s.task == "planar_defend")
    # a setting no committed cell has, at twice the epochs: no exact twin, no same-shape cell
    unseen = replace(spec, rewind_epoch=0, overrides={**spec.overrides, "epochs": 2 * spec.full_config().epochs})
    seconds, source = planner.cost_of(unseen)
    assert source.startswith("rough: ") and source.endswith("differs in rewind_epoch")
    measured, _ = planner.cost_of(spec)  # the kin with no difference but the budget: main_auto's own cell
    c = spec.full_config()
    factor = (2 * c.epochs * c.steps_per_epoch + c.warmup) / (c.epochs * c.steps_per_epoch + c.warmup)
    assert seconds == pytest.approx(measured * factor)  # scaled by the environment steps; the warm-up is not doubled
    other_net = replace(unseen, hidden=[7, 7])
    assert planner.cost_of(other_net) == (None, "not measured: no committed cell of this task and network")


def test_the_plan_skips_complete_runs_and_spreads_the_rest_over_the_workers():
    sweep = RESULTS.parent / "sweeps" / "main.yaml"
    done = planner.plan(sweep, workers=2, cores=2)
    assert done["runs"] == 0 and done["wall_s"] == 0.0  # every committed seed is complete
    more = planner.plan(sweep, workers=2, cores=2, seeds=7)  # seeds 5 and 6 of four cells: 8 runs
    assert more["runs"] == 8
    total = sum(c.cpu_s for c in more["cells"])
    assert total / 2 <= more["wall_s"] <= total / 2 + max(c.per_seed_s for c in more["cells"])
    one = planner.plan(sweep, workers=1, cores=2, seeds=7)
    assert one["wall_s"] == pytest.approx(total)
    assert "Expected wall time" in planner.format_plan(more)


def test_makespan_is_longest_first():
    assert planner._makespan([3.0, 3.0, 2.0, 2.0, 2.0], 2) == 7.0  # LPT: {3, 2, 2} and {3, 2}
    assert planner._makespan([], 4) == 0.0


def test_the_dry_run_prints_the_plan_and_runs_nothing(capsys):
    from trikaya_lite.cli import main

    assert main(["sweep", str(RESULTS.parent / "sweeps" / "main.yaml"), "--dry-run", "--workers", "2"]) == 0
    out = capsys.readouterr().out
    assert "circular_track_csm-on_z0.99" in out and "Expected wall time" in out


def test_the_power_analysis_sizes_each_claim_from_the_sd_bound_of_the_pilot():
    p = load_protocol()
    rows = {(r.claim, r.task): r for r in power.power_rows(protocol=p)}
    r = rows[("ticket_beats_short", "planar_hit")]
    assert r.n_pilot == 5 and r.sd_bound == pytest.approx(stats.sd_upper_bound(r.sd, 5, p.sd_confidence))
    assert r.effect == pytest.approx(p.thesis_delta(p.claims["ticket_beats_short"], "planar_hit"))
    assert r.needed["full"] == stats.seeds_needed(r.effect, r.sd_bound, p.alpha, p.power)
    assert r.needed["half"] > r.needed["full"]
    # the wall time of n seeds at the planner's cost per seed, on the protocol's workers
    assert r.cost_s["full"] == pytest.approx(
        planner._makespan([r.seconds_per_seed] * r.needed["full"], p.budget_workers)
    )
    # a count beyond the budget gets the largest affordable n and its minimum detectable effect
    over = [r for r in rows.values() if r.affordable_n is not None and r.mde is not None and not r.two_sample]
    assert over
    for r in over:
        assert planner._makespan([r.seconds_per_seed] * r.affordable_n, p.budget_workers) <= p.budget_hours * 3600
    assert ("hypothesis_1", "circular_track") in rows and rows[("hypothesis_1", "circular_track")].two_sample
    assert "| Ticket > Random Short | Planar Hit | 5 |" in power.format_rows(list(rows.values()), p)
