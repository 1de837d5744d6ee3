"""docs/RESULTS.md generator: the verdict rule of the analysis layer and a page rendered from a real (tiny) sweep."""

import json
import shutil

import numpy as np
import pytest

from trikaya_lite.experiment import analysis, results
from trikaya_lite.experiment.presets import preset_config
from trikaya_lite.experiment.sweep import load_sweep, run_sweep


def test_judge_greater_follows_the_sign_of_the_confidence_interval():
    assert analysis.judge([5, 6, 7, 8, 9], [1, 2, 3, 4, 5], "greater")[0] == "reproduced"
    assert analysis.judge([1, 2, 3, 4, 5], [5, 6, 7, 8, 9], "greater")[0] == "contradicted"
    verdict, detail = analysis.judge([1, 5, 2, 6, 3], [4, 2, 5, 1, 4], "greater")
    assert verdict == "inconclusive"
    assert detail["ci95"][0] < 0 < detail["ci95"][1] and detail["n"] == 5


def test_judge_parity_names_the_side_of_a_detected_difference():
    assert analysis.judge([1, 2, 3, 4, 5], [5, 6, 7, 8, 9], "parity")[0] == "contradicted (lower)"
    assert analysis.judge([5, 6, 7, 8, 9], [1, 2, 3, 4, 5], "parity")[0] == "contradicted (higher)"
    assert analysis.judge([1, 5, 2, 6, 3], [4, 2, 5, 1, 4], "parity")[0] == "not contradicted"
    with pytest.raises(ValueError, match="'bigger'"):
        analysis.judge([1, 2], [2, 1], "bigger")


def test_judge_calls_branches_that_agree_on_every_seed_a_tie():
    """Measured (critic-pruned Circular Track, [1, 1] actor and critic): Ticket and Random Short end at the same
    saturated policies, J equal to 5e-4; the bootstrap CI [+0.0001, +0.0004] alone would call that 'reproduced'."""
    ticket, short = [48.3533, 54.3276, 54.3078, 54.2989, 48.3532], [48.3533, 54.3274, 54.3033, 54.2970, 48.3533]
    assert analysis.judge(ticket, short, "greater")[0] == "contradicted (a tie)"
    assert analysis.judge(ticket, short, "parity")[0] == "not contradicted"
    wider = [t + 0.1 for t in ticket]  # 0.1 J on every seed is 0.2 % of J: a difference, not a tie
    assert analysis.judge(wider, short, "greater")[0] == "reproduced"


def test_judge_gives_no_verdict_below_three_seeds():
    assert analysis.judge([5, 6], [1, 2], "greater")[0] == "too few seeds (2)"
    assert analysis.judge([5], [1], "parity")[0] == "too few seeds (1)"


def test_judge_pairs_by_seed():
    # every seed's A exceeds its own B by 1 although the samples overlap unpaired
    a, b = [10, 20, 30, 40, 50], [9, 19, 29, 39, 49]
    verdict, detail = analysis.judge(a, b, "greater")
    assert verdict == "reproduced" and detail["mean_diff"] == pytest.approx(1.0) and detail["p_paired"] == 1.0


@pytest.mark.slow
def test_page_is_rendered_from_the_sweep_logs(tmp_path):
    out = tmp_path / "main"
    run_sweep(
        load_sweep({"preset": "test", "tasks": ["circular_track"], "seeds": [0, 1], "out": str(out)}),
        workers=1,
        quiet=True,
    )
    data = analysis.cell_data(out / "circular_track_csm-on_z0.99", [0, 1])
    page = results.render(out, sparsity=out, machine="test machine")
    assert "### Circular Track" in page and "test machine" in page
    assert "## Sparsity sweep" in page and "ζ = 0.99" in page
    # the measured final J of the ticket appears as computed from the logs
    median = sorted(data["ticket"]["final_J"])
    assert f"{(median[0] + median[1]) / 2:.1f} (mean" in page
    assert "median J 21.0 vs 17.8" in page  # the thesis's Fig. 5.2 medians, quoted
    assert set(data["reference"]) >= {"zero", "random"}
    # the further claims of Chapter 5 (issue 18 §3), each from the analysis layer
    for title in ("## Learning dynamics", "## Resources", "## Behaviour", "## The thesis's budget", "## Which engine"):
        assert title in page
    dynamics = next(
        line for line in page.splitlines() if line.startswith("| Circular Track | ") and "(Full − Ticket)" in line
    )
    plateau = " / ".join(f"{np.median(data[b]['plateau_epoch']):.0f}" for b in analysis.BRANCHES)
    assert dynamics.startswith(f"| Circular Track | {plateau} | ")
    # whole agents: actor + critic of the report (the live networks' count) and their two targets
    summary = json.loads((out / "circular_track_csm-on_z0.99" / "summary.json").read_text())
    full = 2 * summary["branches"]["full"]["parameters"]
    assert f"| {full:,} | 100.0 % |" in page and "Chapter 6's claim on whole agents" in page
    # Circular Track's final distance per branch: the last evaluation's outcome means
    distance = " / ".join(
        f"{np.mean([o['distance'] for o in data[b]['final_outcomes']]):.2f}" for b in analysis.BRANCHES
    )
    assert f"final distance to the goal: {distance}" in page
    assert "No run is complete yet; the page gives no thesis-budget verdict." in page
    assert "mujoco.yaml --commit`. Until then the backends' agreement on learning is assumed" in page


def _rows(J, start=0.0, wall=2.0, cpu=50.0, rss=100.0):
    """Log rows of one run: the untrained evaluation (epoch 0, J = start), then one row per J."""
    return [
        {"epoch": e, "J": j, "wall_time_s": wall, "cpu_percent": cpu, "peak_rss_mb": rss + e}
        for e, j in enumerate([start, *J])
    ]


def test_plateau_epoch_is_the_first_epoch_90_percent_of_the_way_to_the_late_level():
    # late window of 10 trained epochs: 5 (half); plateau level 10, 90 % of the way from 0 is 9
    assert analysis.late_window(10) == 5 and analysis.late_window(50) == 10 and analysis.late_window(3) == 2
    assert analysis.plateau_epoch(_rows([2, 5, 8.9, 9.0, 10, 10, 10, 10, 10, 10])) == 4
    # relative to the untrained J: starting at 8, the plateau 10 is reached at 9.8
    assert analysis.plateau_epoch(_rows([9.0, 9.7, 9.85, 10, 10, 10, 10, 10], start=8.0)) == 3
    # a run that falls below its start "plateaus" at once (read it with its J)
    assert analysis.plateau_epoch(_rows([4, 3, 2, 1, 1, 1], start=5.0)) == 1
    with pytest.raises(ValueError, match="epoch 0"):
        analysis.plateau_epoch(_rows([1, 2, 3])[1:])
    with pytest.raises(ValueError, match="fraction must lie in"):
        analysis.plateau_epoch(_rows([1, 2, 3]), fraction=1.5)
    with pytest.raises(ValueError, match="at least 2 trained epochs, got 1"):
        analysis.late_window(1)


def test_late_std_and_the_gap_between_two_trajectories():
    steady, shaky = _rows([0, 0, 0, 0, 5, 5, 5, 5]), _rows([0, 0, 0, 0, 4, 6, 4, 6])
    assert analysis.late_std(steady) == 0.0 and analysis.late_std(shaky) == pytest.approx(1.0)
    # epochs >= 11 only: before it the curves differ by 3, after it by 1
    a, b = _rows([3.0] * 10 + [1.0] * 5), _rows([0.0] * 15)
    assert analysis.trajectory_gap(a, b) == pytest.approx(1.0)
    # a budget shorter than 11 epochs: the last half of training
    assert analysis.trajectory_gap(_rows([9, 9, 1, 1]), _rows([0, 0, 0, 0])) == pytest.approx(1.0)
    with pytest.raises(ValueError, match="share no trained epoch"):
        analysis.trajectory_gap(_rows([1, 2]), _rows([])[:1])


def test_run_resources_sum_the_log_and_weight_the_cpu_load_by_wall_time():
    rows = _rows([1, 2, 3], wall=2.0, cpu=50.0)
    rows[0]["wall_time_s"], rows[0]["cpu_percent"] = 4.0, 100.0  # a long warm-up at full load
    r = analysis.run_resources(rows)
    assert r["total_time_s"] == 10.0 and r["cpu_time_s"] == 7.0 and r["cpu_percent"] == pytest.approx(70.0)
    assert r["peak_rss_mb"] == 103.0


# ---------------------------------------------------------------------- synthetic sweep folders
FULL = [50.0, 52.0, 54.0, 56.0, 58.0]
KEPT = {"full": FULL, "ticket": [j + 2 for j in FULL], "random_short": [j - 2 for j in FULL]}
# the critic-pruned ticket loses ~5 J per seed, its random short moves by noise only
PRUNED = {
    "full": FULL,
    "ticket": [j - 3 + e for j, e in zip(FULL, [0, 0.5, -0.5, 0, 0])],
    "random_short": [j - 2 + e for j, e in zip(FULL, [0.3, -0.3, 0.1, 0, 0])],
}
SECONDS = {"full": 4.0, "ticket": 2.0, "random_short": 1.8}


def fake_sweep(root, finals, sizes, seconds, incomplete=(), prune_critic=False, tasks=("circular_track",), csm=(True,)):
    """A sweep folder laid out as run_sweep leaves it, whose seed k of branch b ends at J finals[b][k]; no training.

    Only circular_track cells get seeds; seeds in ``incomplete`` stop one epoch short of the budget.
    """
    sweep = load_sweep(
        {
            "preset": "test",
            "tasks": list(tasks),
            "seeds": [0, 1, 2, 3, 4],
            "out": str(root),
            "prune_critic": prune_critic,
            "csm": list(csm),
        }
    )
    root.mkdir(parents=True)
    (root / "sweep.json").write_text(json.dumps(sweep.to_dict()))
    last = preset_config("test").epochs
    for name, spec in sweep.cells().items():
        if spec.task != "circular_track":
            continue
        for seed in spec.seeds:
            seed_dir = root / name / f"seed_{seed}"
            for branch, per_seed in finals.items():
                rows = [
                    {
                        "epoch": e,
                        "J": per_seed[seed] - 10.0 * (e < last),
                        "R": 0.0,
                        "C_max": 0.0,
                        "train_time_s": seconds[branch],
                        "eval_time_s": 0.0,
                        "wall_time_s": seconds[branch],
                        "cpu_percent": 50.0,
                        "peak_rss_mb": 300.0 + seed,
                    }
                    for e in range(last + (seed not in incomplete))
                ]
                (seed_dir / branch).mkdir(parents=True)
                (seed_dir / branch / "log.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
            (seed_dir / "pruning.json").write_text(json.dumps({"actor_hidden": sizes[0], "critic_hidden": sizes[1]}))
    return root


@pytest.fixture
def sweeps(tmp_path):
    """Main sweep: seeds 0-3 complete, critic kept; critic-pruned sweep: seeds 0, 1, 2 and 4 complete."""
    main = fake_sweep(tmp_path / "main", KEPT, ([2, 1], [100, 100]), SECONDS, incomplete=(4,))
    pruned = fake_sweep(
        tmp_path / "prune_critic",
        PRUNED,
        ([2, 1], [2, 1]),
        {**SECONDS, "ticket": 1.5},
        incomplete=(3,),
        prune_critic=True,
        tasks=("circular_track", "planar_hit"),
    )
    return main, pruned


def test_the_page_says_only_the_actor_is_pruned_with_the_sizes_of_pruning_json(sweeps, tmp_path):
    main, _ = sweeps
    page = results.render(main)
    # near the top (before the first table) and in the task section's first line
    top = page[: page.index("## At a glance")]
    assert "In the main sweep only the actor is pruned" in top
    assert "Circular Track actor [2, 1], critic [100, 100]" in top
    section = page[page.index("### Circular Track") :].split("\n")[2]
    assert section.startswith("Only the actor is pruned: Ticket and Random Short have actor [2, 1], critic [100, 100]")
    assert results.CRITIC_TITLE not in page and "`--prune-critic` adds a section" in top
    # a critic of another size in pruning.json is reported as pruned, not assumed kept
    other = fake_sweep(tmp_path / "other", KEPT, ([2, 1], [7, 7]), SECONDS)
    page = results.render(other)
    assert "In the main sweep actor and critic are pruned" in page and "actor [2, 1], critic [7, 7]" in page
    assert "Actor and critic are pruned: Ticket and Random Short have actor [2, 1], critic [7, 7]" in page


def test_critic_pruned_section_pairs_the_seeds_complete_in_both_sweeps(sweeps):
    main, pruned = sweeps
    page = results.render(main, prune_critic=pruned)
    section = page[page.index(results.CRITIC_TITLE) :]
    both = [0, 1, 2]  # seed 3 is incomplete in the critic-pruned sweep, seed 4 in the main sweep
    row = next(line for line in section.splitlines() if line.startswith("| Circular Track | [0, 1, 2] |"))
    ticket = analysis.judge([PRUNED["ticket"][s] for s in both], [KEPT["ticket"][s] for s in both], "parity")
    short = analysis.judge([PRUNED["random_short"][s] for s in both], [KEPT["random_short"][s] for s in both], "parity")
    assert ticket[0] == "contradicted (lower)" and short[0] == "not contradicted"
    assert f"| {results._diff(*ticket)} | {results._diff(*short)} |" in row
    # the order of the medians flips: Ticket > Full > Short with the critic kept, Full first without (descriptive)
    assert "Ticket (LTH) > Full > Random Short → Full > Random Short > Ticket (LTH): different" in row
    assert "Full 4.0; Ticket 2.0 → 1.5; Short 1.8 → 1.8" in row
    # per-branch rows: sizes from pruning.json, Ticket − Short judged 'greater' over the same seeds
    pruned_row = next(line for line in section.splitlines() if "| pruned (this sweep) |" in line)
    gap = analysis.judge([PRUNED["ticket"][s] for s in both], [PRUNED["random_short"][s] for s in both], "greater")
    assert gap[0] == "inconclusive"  # three seeds: the t interval (4.30 x se) holds 0
    assert (
        f"| [2, 1] / [2, 1] | {results._ci([FULL[s] for s in both])} | "
        f"{results._ci([PRUNED['ticket'][s] for s in both])} |"
    ) in pruned_row
    assert pruned_row.endswith(f"| {results._diff(*gap)} |")
    assert "| kept (main sweep) | [0, 1, 2] | [2, 1] / [100, 100] |" in section
    assert "seed(s) [4] complete here but not in the main sweep, left out" in section
    assert "No complete seed yet: Planar Hit" in section and "Full was retrained" not in section
    assert f"python -m trikaya_lite sweep {results.CRITIC_SWEEP}" in section
    # the at-a-glance line carries the same verdicts
    glance = next(line for line in page.splitlines() if line.startswith("**Critic pruned too**"))
    assert page.index(glance) < page.index("## Table 5.1 branches")
    assert (
        "Circular Track (seeds [0, 1, 2]): Ticket > Short inconclusive; critic pruned vs kept: Ticket "
        "contradicted (lower), Short not contradicted"
    ) in glance
    assert "order" not in glance  # the order of medians is described in the section, not given as a verdict


def test_critic_pruned_section_withholds_the_order_verdict_below_three_seeds(tmp_path):
    main = fake_sweep(tmp_path / "main", KEPT, ([2, 1], [100, 100]), SECONDS, incomplete=(2, 3, 4))
    pruned = fake_sweep(tmp_path / "pc", PRUNED, ([2, 1], [2, 1]), SECONDS, prune_critic=True)
    page = results.render(main, prune_critic=pruned)
    assert "→ Full > Random Short > Ticket (LTH): too few seeds (2)" in page and ": different" not in page
    assert "Circular Track (seeds [0, 1]): too few seeds (2) for a verdict" in page
    # a retrained Full (final J off the main sweep's) is named
    retrained = fake_sweep(
        tmp_path / "pc2", {**PRUNED, "full": [j + 1 for j in FULL]}, ([2, 1], [2, 1]), SECONDS, prune_critic=True
    )
    assert "Circular Track: Full's final J differs" in results.render(main, prune_critic=retrained)


def test_critic_pruned_section_of_a_missing_or_empty_folder_says_no_seed_is_complete(sweeps, tmp_path):
    main, _ = sweeps
    page = results.render(main, prune_critic=tmp_path / "not_started")
    assert results.CRITIC_TITLE in page and "No seed is complete yet in" in page and "no sweep.json" in page
    empty = fake_sweep(
        tmp_path / "empty", PRUNED, ([2, 1], [2, 1]), SECONDS, incomplete=(0, 1, 2, 3, 4), prune_critic=True
    )
    page = results.render(main, prune_critic=empty)
    assert f"**Critic pruned too:** No seed is complete yet in `{empty}`." in page
    assert "| pruned (this sweep) |" not in page


def test_critic_pruned_section_refuses_a_sweep_that_keeps_the_critic(sweeps):
    main, _ = sweeps
    with pytest.raises(ValueError, match="not a prune_critic sweep: its cell 'circular_track_csm-on_z0.99'"):
        results.render(main, prune_critic=main)


def test_cli_takes_the_critic_pruned_folder(sweeps, tmp_path):
    main, pruned = sweeps
    out = tmp_path / "RESULTS.md"
    assert results.main(["--main", str(main), "--prune-critic", str(pruned), "--out", str(out)]) == 0
    assert results.CRITIC_TITLE in out.read_text()


def test_hypothesis_1_pairs_each_csm_off_cell_with_its_task_in_the_main_sweep(tmp_path):
    """Section 5.7 per task: the ticket gap with CSM (main sweep) against the gap without (the csm_off sweep)."""
    main = fake_sweep(tmp_path / "main", KEPT, ([2, 1], [100, 100]), SECONDS)
    behind = {
        "full": FULL,
        "ticket": [j - 6 + e for j, e in zip(FULL, [0, 1, -1, 0.5, 0])],
        "random_short": [j - 7 for j in FULL],
    }  # without CSM the ticket falls ~6 behind Full
    off = fake_sweep(tmp_path / "csm_off", behind, ([20, 20], [200, 200]), SECONDS, csm=(False,))
    page = results.render(main, csm_off=off)
    section = page[page.index("## Section 5.7") :]
    h = analysis.hypothesis_1(np.subtract(KEPT["full"], KEPT["ticket"]), np.subtract(behind["full"], behind["ticket"]))
    assert h["verdict"] == "supported"
    line = next(line for line in section.splitlines() if line.startswith("- Circular Track: Gap Full − Ticket"))
    assert (
        f"D = {h['D']:+.1f}, Welch t 95 % CI [{h['ci'][0]:+.1f}, {h['ci'][1]:+.1f}], p = {h['p']:.3f} "
        f"(permutation p = {h['p_permutation']:.3f}) → **supported**"
    ) in line
    assert "| Circular Track, CSM off, [200, 200], ζ 0.9 |" in section
    assert "| Circular Track, ATACOM on, [100, 100] → Table 5.1 ticket |" in section
    assert "csm_off.yaml --commit" not in page  # not listed as missing once it has runs


def test_engine_section_pairs_mujoco_and_pymunk_by_seed_over_the_seeds_both_completed(tmp_path):
    """MuJoCo cells beside pymunk's: medians over the seeds both sweeps completed, each branch's MuJoCo − pymunk
    difference judged as parity, and Ticket > Short judged on each engine over those seeds."""
    main = fake_sweep(tmp_path / "main", KEPT, ([2, 1], [100, 100]), SECONDS, incomplete=(4,))  # seeds 0-3
    moved = {
        "full": [j + 1.0 for j in KEPT["full"]],
        "ticket": KEPT["ticket"],
        "random_short": [j + 5.0 for j in KEPT["random_short"]],
    }
    mujoco = fake_sweep(tmp_path / "mujoco", moved, ([2, 1], [100, 100]), SECONDS, incomplete=(3, 4))  # 0-2
    page = results.render(main, mujoco=mujoco)
    # medians over seeds 0-2 only: Full 51, 53, 55 on MuJoCo; 50, 52, 54 on pymunk
    assert "| Circular Track | [0, 1, 2] | 53.0 / 54.0 / 55.0 | 52.0 / 54.0 / 50.0 |" in page
    row = next(line for line in page.splitlines() if line.startswith("| Circular Track | +"))
    full, ticket, short, on_mujoco, on_pymunk = row.split(" | ")[1:6]
    assert full.startswith("+1.0 [+1.0, +1.0]") and full.endswith("**contradicted (higher)**")
    assert ticket.endswith("**not contradicted**")  # the same J on every seed: a tie
    assert short.startswith("+5.0") and short.endswith("**contradicted (higher)**")
    assert on_mujoco.startswith("-1.0") and on_mujoco.endswith("**contradicted**")  # 54 - 55 on every seed
    assert on_pymunk.startswith("+4.0") and on_pymunk.rstrip(" |").endswith("**reproduced**")
    # both sweeps stopped short of their five seeds: the page lists each cell with its count
    assert "- `main`, circular_track_csm-on_z0.99: 4 of 5 seeds complete" in page
    assert "- `mujoco`, circular_track_csm-on_z0.99: 3 of 5 seeds complete" in page


def test_arithmetic_section_names_identical_runs_and_counts_the_differences_rounding_made(tmp_path):
    """main_auto beside main: Full is the same run (identical, not judged as a difference); a branch that moves by
    the same amount on every seed is counted as a difference the rounding made; one that moves by noise is not."""
    main = fake_sweep(tmp_path / "main", KEPT, ([2, 1], [100, 100]), SECONDS)
    moved = {
        "full": KEPT["full"],
        "ticket": [j + e for j, e in zip(KEPT["ticket"], [0.5, -0.5, 0.3, -0.3, 0.0])],
        "random_short": [j + 3.0 for j in KEPT["random_short"]],
    }
    auto = fake_sweep(tmp_path / "main_auto", moved, ([2, 1], [100, 100]), SECONDS)
    assert "## How robust the verdicts are to arithmetic" not in results.render(main)
    page = results.render(main, main_auto=auto)
    section = page[page.index("## How robust the verdicts are to arithmetic") :]
    row = next(line for line in section.splitlines() if line.startswith("| Circular Track | identical"))
    full, ticket, short, on_auto, on_numpy = row.split(" | ")[1:6]
    assert full == "identical on all 5 seeds → **not contradicted**"
    assert ticket.endswith("**not contradicted**") and short.startswith("+3.0 [+3.0, +3.0]")
    assert on_auto.startswith("+1.0") and on_auto.endswith("**reproduced**")  # (J + 2 + noise) − (J − 2 + 3)
    assert on_numpy.startswith("+4.0") and on_numpy.rstrip(" |").endswith("**reproduced**")
    assert "Of the 2 branch comparisons whose runs differ, 1 finds a difference" in section


def test_thesis_budget_rows_stand_beside_the_classroom_rows_and_name_their_seeds(tmp_path):
    """Two of five thesis-budget seeds done: its glance row names them and gives no verdict; the classroom row of
    the same task keeps its verdicts; the final-J table holds both budgets."""
    main = fake_sweep(tmp_path / "main", KEPT, ([2, 1], [100, 100]), SECONDS)
    budget = fake_sweep(tmp_path / "thesis_budget", KEPT, ([2, 1], [100, 100]), SECONDS, incomplete=(2, 3, 4))
    assert "No run is complete yet" in results.render(main, thesis_budget=tmp_path / "not_started")
    page = results.render(main, thesis_budget=budget)
    section = page[page.index("## The thesis's budget") : page.index("## Which engine")]
    classroom = next(line for line in section.splitlines() if line.startswith("| Circular Track, classroom |"))
    assert classroom.split(" | ")[1] == "reproduced"  # Ticket = Full + 2 > Short = Full − 2 on all five seeds
    thesis = next(line for line in section.splitlines() if line.startswith("| Circular Track, thesis budget (seeds"))
    assert thesis.startswith("| Circular Track, thesis budget (seeds [0, 1]) | too few seeds (2) |")
    assert "| Circular Track, classroom budget | 5 |" in section
    assert f"| Circular Track, thesis budget ({preset_config('test').epochs} × " in section
    assert "- `thesis_budget`, circular_track_csm-on_z0.99: 2 of 5 seeds complete" in page


def test_the_protocol_section_corrects_the_claims_and_names_the_pilot_without_a_re_run(sweeps):
    """The section applies the protocol's rule (analysis.decide + decide_family) to the logs' last-k scores."""
    from trikaya_lite.experiment.protocol import load_protocol

    main, _ = sweeps
    protocol = load_protocol()
    page = results.render(main)
    section = page[page.index("## Under the protocol") : page.index("### Across tasks")]
    assert "- **Circular Track**: the committed pilot run (4 seeds)" in section  # no re-run beside main
    assert f"version {protocol.version}, fixed in commit `" in section
    seeds = [0, 1, 2, 3]
    data = analysis.cell_data(main / "circular_track_csm-on_z0.99", seeds)
    claims = [c for c in protocol.family("chapter_5") if c.kind == "greater"]  # parity needs reference policies
    decided = analysis.decide_family(
        [
            analysis.decide(
                analysis.claim_values(data, c.a, c.metric),
                analysis.claim_values(data, c.b, c.metric),
                c,
                "circular_track",
                protocol,
            )
            for c in claims
        ],
        protocol,
    )
    for claim, d in zip(claims, decided):
        row = next(line for line in section.splitlines() if line.startswith(f"| {claim.label} | Circular Track |"))
        assert f"| {d['p']:.3f} → {d['p_adjusted']:.3f} |" in row and f"**{d['verdict']}**" in row
    assert "no CSM-off cell committed" in section  # Hypothesis 1 without a csm_off sweep


def _rerun(tmp_path, monkeypatch, incomplete=()):
    """A finished (or, with ``incomplete``, unfinished) re-run of the Circular Track beside the fixture's main sweep:
    its sweep file in a sweeps folder of its own, its folder ``verdicts_circular_track``, other J than the pilot."""
    sweeps_dir = tmp_path / "sweeps"
    sweeps_dir.mkdir()
    folder = tmp_path / "verdicts_circular_track"
    (sweeps_dir / "verdicts_circular_track.yaml").write_text(
        f"preset: test\ntasks: [circular_track]\nseeds: [0, 1, 2, 3, 4]\nout: {folder}\n"
    )
    monkeypatch.setattr(results, "SWEEP_FILES", sweeps_dir)
    finals = {b: [j + 3 * (b == "ticket") for j in v] for b, v in KEPT.items()}
    return fake_sweep(folder, finals, ([2, 1], [100, 100]), SECONDS, incomplete=incomplete)


def test_a_finished_re_run_decides_its_task_and_hypothesis_1_keeps_the_pilots_cells(sweeps, tmp_path, monkeypatch):
    main, _ = sweeps
    rerun = _rerun(tmp_path, monkeypatch)
    cell = "circular_track_csm-on_z0.99"
    assert results.rerun_cells(tmp_path)["circular_track"]["complete"] == 5
    off = fake_sweep(tmp_path / "csm_off", KEPT, ([20, 20], [200, 200]), SECONDS, csm=(False,))
    page = results.render(main, csm_off=off)
    section = page[page.index("## Under the protocol") : page.index("### Across tasks")]
    assert "- **Circular Track**: its decisive re-run (`verdicts_circular_track`, 5 seeds at the task's own" in section
    rows, _ = results.protocol_decisions(
        {"circular_track": analysis.cell_data(rerun / cell, [0, 1, 2, 3, 4])},
        {"circular_track": analysis.cell_data(off / "circular_track_csm-off_z0.9", [0, 1, 2, 3, 4])},
        csm_on={"circular_track": analysis.cell_data(main / cell, [0, 1, 2, 3])},
    )
    for label, _, d, fmt in rows:
        row = next(line for line in section.splitlines() if line.startswith(f"| {label} | Circular Track |"))
        assert f"| {d['n']} | {d['mean']:+{fmt}}" in row and f"**{d['verdict']}**" in row
        assert d["n"] == (4 if label.startswith("Hypothesis 1") else 5)  # H1: the pilot's 4 seeds on both sides


def test_an_unfinished_re_run_leaves_its_task_to_the_pilot_and_says_how_far_it_is(sweeps, tmp_path, monkeypatch):
    main, _ = sweeps
    _rerun(tmp_path, monkeypatch, incomplete=(3,))
    assert "data" not in results.rerun_cells(tmp_path)["circular_track"]
    section = results.render(main).split("## Under the protocol", 1)[1].split("### Across tasks", 1)[0]
    assert "- **Circular Track**: the committed pilot run (4 seeds)" in section
    assert "Its re-run has 4 of 5 seeds committed; its verdicts wait for all of them" in section
    assert "| Ticket > Random Short | Circular Track | 4 |" in section


def _hypothesis_rerun(tmp_path, monkeypatch, incomplete=()):
    """A Hypothesis 1 re-run of the Circular Track: a CSM-on and a CSM-off cell at the same seeds, in
    ``hypothesis1_circular_track`` beside the fixture's main sweep, its sweep file in a sweeps folder of its own."""
    sweeps_dir = tmp_path / "sweeps"
    sweeps_dir.mkdir(exist_ok=True)
    folder = tmp_path / "hypothesis1_circular_track"
    (sweeps_dir / "hypothesis1_circular_track.yaml").write_text(
        f"preset: test\ntasks: [circular_track]\ncsm: [true, false]\nseeds: [0, 1, 2, 3, 4]\nout: {folder}\n"
    )
    monkeypatch.setattr(results, "SWEEP_FILES", sweeps_dir)
    finals = {b: [j + 2 * (b == "full") * k for k, j in enumerate(v)] for b, v in KEPT.items()}
    return fake_sweep(folder, finals, ([2, 1], [100, 100]), SECONDS, incomplete=incomplete, csm=(True, False))


def test_a_finished_hypothesis_1_re_run_decides_it_on_its_own_two_cells(sweeps, tmp_path, monkeypatch):
    main, _ = sweeps
    folder = _hypothesis_rerun(tmp_path, monkeypatch)
    off = fake_sweep(tmp_path / "csm_off", KEPT, ([20, 20], [200, 200]), SECONDS, csm=(False,))
    entry = results.hypothesis_reruns(tmp_path)["circular_track"]
    assert entry["complete"] == entry["planned"] == 5 and {"on", "off"} <= set(entry)
    page = results.render(main, csm_off=off)
    section = page[page.index("## Under the protocol") : page.index("### Across tasks")]
    assert "- **Circular Track**: decided on its Hypothesis 1 re-run (`hypothesis1_circular_track`, 5 seeds" in section
    seeds = [0, 1, 2, 3, 4]
    rows, _ = results.protocol_decisions(
        {},
        {"circular_track": analysis.cell_data(folder / "circular_track_csm-off_z0.9", seeds)},
        csm_on={"circular_track": analysis.cell_data(folder / "circular_track_csm-on_z0.99", seeds)},
    )
    (label, _, d, fmt), *_ = [r for r in rows if r[1] == "circular_track"]
    row = next(line for line in section.splitlines() if line.startswith(f"| {label} | Circular Track |"))
    assert d["n"] == 5 and f"| 5 | {d['mean']:+{fmt}}" in row  # the pilot has 4 complete seeds


def test_an_unfinished_hypothesis_1_re_run_leaves_it_to_the_pilot_and_says_how_far_it_is(sweeps, tmp_path, monkeypatch):
    main, _ = sweeps
    _hypothesis_rerun(tmp_path, monkeypatch, incomplete=(1, 3))
    off = fake_sweep(tmp_path / "csm_off", KEPT, ([20, 20], [200, 200]), SECONDS, csm=(False,))
    assert "on" not in results.hypothesis_reruns(tmp_path)["circular_track"]
    section = results.render(main, csm_off=off).split("## Under the protocol", 1)[1].split("### Across tasks", 1)[0]
    assert "its Hypothesis 1 re-run has 3 of 5 seeds committed in both cells" in section
    assert "| Hypothesis 1: a larger Full - Ticket gap without CSM | Circular Track | 4 |" in section


def test_a_hypothesis_1_sweep_file_must_hold_both_sides_of_one_task(tmp_path, monkeypatch):
    sweeps_dir = tmp_path / "sweeps"
    sweeps_dir.mkdir()
    (sweeps_dir / "hypothesis1_circular_track.yaml").write_text(
        f"preset: test\ntasks: [circular_track]\nseeds: [0]\nout: {tmp_path / 'hypothesis1_circular_track'}\n"
    )
    (tmp_path / "hypothesis1_circular_track").mkdir()
    (tmp_path / "hypothesis1_circular_track" / "sweep.json").write_text("{}")
    monkeypatch.setattr(results, "SWEEP_FILES", sweeps_dir)
    with pytest.raises(ValueError, match="two cells of circular_track: CSM on and CSM off"):
        results.hypothesis_reruns(tmp_path)


def _arithmetic_check(tmp_path, finals, incomplete=()):
    """The re-run's arithmetic check beside ``_rerun``'s: the same cell and seeds on update_backend numpy."""
    folder = tmp_path / "arithmetic_circular_track"
    (tmp_path / "sweeps" / "arithmetic_circular_track.yaml").write_text(
        "preset: test\ntasks: [circular_track]\nseeds: [0, 1, 2, 3, 4]\noverrides: {update_backend: numpy}\n"
        f"out: {folder}\n"
    )
    fake_sweep(folder, finals, ([2, 1], [100, 100]), SECONDS, incomplete=incomplete)
    spec = json.loads((folder / "sweep.json").read_text())
    (folder / "sweep.json").write_text(json.dumps({**spec, "overrides": {"update_backend": "numpy"}}))
    return folder


def _check_section(main) -> str:
    page = results.render(main)
    return page[page.index("### The arithmetic check") : page.index("### Across tasks")]


def test_the_arithmetic_check_sets_both_paths_verdicts_side_by_side_and_names_those_that_differ(
    sweeps, tmp_path, monkeypatch
):
    main, _ = sweeps
    _rerun(tmp_path, monkeypatch)  # Ticket − Random Short = +7 on every seed
    same = {b: [j + 3 * (b == "ticket") for j in v] for b, v in KEPT.items()}
    _arithmetic_check(tmp_path, same)
    section = _check_section(main)
    row = next(line for line in section.splitlines() if line.startswith("| Ticket > Random Short | Circular Track |"))
    assert "(auto, n = 5)" in row and "(numpy, n = 5)" in row and row.endswith("| yes |")
    assert "The two paths give the same verdict on every claim of Circular Track." in section

    # on the other path the ticket's lead is gone: the same claim now differs, and the page says so
    shutil.rmtree(tmp_path / "arithmetic_circular_track")
    noise = [0.5, -0.5, 0.3, -0.3, 0.0]
    gone = {**KEPT, "ticket": [j - 2 + e for j, e in zip(FULL, noise)]}
    _arithmetic_check(tmp_path, gone)
    section = _check_section(main)
    row = next(line for line in section.splitlines() if line.startswith("| Ticket > Random Short | Circular Track |"))
    assert row.endswith("| **no** |")
    assert (
        "The verdicts differ between the paths on: " in section and "Ticket > Random Short on Circular Track" in section
    )


def test_an_unfinished_arithmetic_check_compares_nothing_and_says_how_far_it_is(sweeps, tmp_path, monkeypatch):
    main, _ = sweeps
    _rerun(tmp_path, monkeypatch)
    _arithmetic_check(tmp_path, KEPT, incomplete=(2, 4))
    section = _check_section(main)
    assert "- **Circular Track**: the check has 3 of 5 seeds committed; no verdict is compared before all are in." in (
        section
    )
    assert "| same verdict |" not in section


def test_a_secondary_sweep_is_re_scored_with_the_protocol_as_an_exploratory_table_of_its_own(sweeps, tmp_path):
    main, _ = sweeps
    sac = fake_sweep(tmp_path / "sac", PRUNED, ([2, 1], [100, 100]), SECONDS)
    page = results.render(main, sac=sac)
    section = page.split("#### SAC, under the protocol", 1)[1].split("\n## ", 1)[0]
    assert "Exploratory: Holm's correction runs over this table's own tests" in section
    rows, _ = results.protocol_decisions(results.csm_on_cells(sac), {})
    assert rows and all(d["n"] == 5 for _, _, d, _ in rows)  # all five seeds of the fake SAC sweep
    protocol = results.load_protocol()
    for label, task, d, fmt in rows:
        assert results.protocol_row(protocol, d, label, task, fmt) in section
    assert "Hypothesis 1" not in section  # it needs CSM-off cells, which a secondary sweep does not have
    assert "#### SAC, under the protocol" not in results.render(main)  # no SAC sweep, no table


def test_the_readme_results_summary_is_the_one_rendered_from_the_committed_sweeps():
    """The README's verdict bullets are generated (results.readme_summary), so they cannot go stale by hand."""
    begin, end = results.SUMMARY_BLOCK
    block = results.README.read_text().split(begin, 1)[1].split(end, 1)[0].strip()
    assert block == results.readme_summary().strip(), (
        "the README's results summary is stale: run python -m trikaya_lite.experiment.results"
    )


def test_a_readme_without_the_summary_block_is_refused_by_name():
    with pytest.raises(ValueError, match="no <!-- results-summary:begin -->"):
        results.replace_summary("# a README\n", "- a bullet")
    text = "a\n<!-- results-summary:begin -->\nold\n<!-- results-summary:end -->\nb\n"
    assert (
        results.replace_summary(text, "new")
        == "a\n<!-- results-summary:begin -->\nnew\n<!-- results-summary:end -->\nb\n"
    )


def test_the_results_command_leaves_the_readme_alone_for_another_sweep(tmp_path):
    """Only the page of the committed main sweep rewrites the README's summary (a test's tiny sweep must not)."""
    before = results.README.read_text()
    out = tmp_path / "main"
    run_sweep(
        load_sweep({"preset": "test", "tasks": ["circular_track"], "seeds": [0], "out": str(out)}),
        workers=1,
        quiet=True,
    )
    assert results.main(["--main", str(out), "--out", str(tmp_path / "RESULTS.md")]) == 0
    assert results.README.read_text() == before
    readme = tmp_path / "README.md"
    readme.write_text("# x\n<!-- results-summary:begin -->\n<!-- results-summary:end -->\n")
    assert results.main(["--main", str(out), "--out", str(tmp_path / "RESULTS.md"), "--readme", str(readme)]) == 0
    assert "little is decided" in readme.read_text()
