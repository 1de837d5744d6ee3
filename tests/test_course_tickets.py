"""The helpers of notebooks 09 and 10 (trikaya_lite.course.tickets), on the shipped data and on synthetic input."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import ipywidgets as W
import numpy as np
import pytest
import torch
from matplotlib.figure import Figure

from trikaya_lite import deploy, pretrained, pruning
from trikaya_lite.agents import DDPG, DDPGConfig
from trikaya_lite.agents.networks import Actor
from trikaya_lite.course import TEST_MODE_VARIABLE, deployment, tickets, widgets
from trikaya_lite.experiment import RunSpec, analysis, preset_config, stats

torch.set_num_threads(1)
TASK = "circular_track"


# ---------------------------------------------------------------------------------- sizes
@pytest.mark.parametrize(
    "obs_dim, action_dim, hidden", [(4, 1, (100, 100)), (12, 3, (3, 3)), (4, 2, (20, 7)), (17, 5, (1, 1))]
)
def test_actor_parameters_count_what_the_actor_holds(obs_dim, action_dim, hidden):
    assert tickets.actor_parameters(obs_dim, action_dim, hidden) == pruning.parameter_count(
        Actor(obs_dim, action_dim, hidden)
    )


@pytest.mark.parametrize("bad", [(0, 1, (4, 4)), (4, 1, (0, 4)), (4, 0, (4, 4))])
def test_actor_parameters_reject_empty_layers(bad):
    with pytest.raises(ValueError, match="positive"):
        tickets.actor_parameters(*bad)


# ---------------------------------------------------------------------------------- the sparsity slider
def test_the_default_zeta_is_table_5_1_when_shipped():
    from trikaya_lite.experiment.pipeline import TABLE_5_1

    zetas = tickets.sweep_zetas(TASK)
    assert zetas == sorted(pretrained.load_sparsity_sweep(TASK)) and len(zetas) >= 2
    expected = TABLE_5_1[TASK] if any(math.isclose(z, TABLE_5_1[TASK]) for z in zetas) else zetas[-1]
    assert tickets.default_zeta(TASK) == pytest.approx(expected)


@pytest.mark.parametrize("which", ["first", "last"])
def test_sweep_data_at_the_extreme_zetas_is_the_shipped_data(which):
    zeta = tickets.sweep_zetas(TASK)[0 if which == "first" else -1]
    d = tickets.sparsity_sweep_data(TASK, zeta)
    cell = pretrained.load_sparsity_sweep(TASK)[zeta]
    assert d["zeta"] == zeta and d["seeds"] == sorted(cell["ticket"])
    for branch in ("ticket", "random_short"):
        assert d["curves"][branch].shape == (len(d["seeds"]), len(d["epochs"]))
        np.testing.assert_array_equal(d["final"][branch], [cell[branch][s][-1]["J"] for s in d["seeds"]])
    assert d["ticket_hidden"] == {s: tuple(cell["ticket_hidden"][s]) for s in d["seeds"]}
    n1, n2 = d["full_hidden"]
    assert d["short_hidden"] == (max(1, round((1 - zeta) * n1)), max(1, round((1 - zeta) * n2)))
    assert d["parameters"]["random_short"] <= d["parameters"]["full"]
    for seed, size in d["ticket_hidden"].items():
        assert f"{list(size)}" in d["sizes_text"] and str(seed) in d["sizes_text"]
    np.testing.assert_allclose(
        d["overview"]["ticket"][d["zetas"].index(zeta)], np.median([cell["ticket"][s][-1]["J"] for s in cell["ticket"]])
    )


def test_sweep_data_in_R_reads_R():
    d = tickets.sparsity_sweep_data(TASK, metric="R")
    cell = pretrained.load_sparsity_sweep(TASK)[d["zeta"]]
    np.testing.assert_array_equal(d["final"]["ticket"], [cell["ticket"][s][-1]["R"] for s in d["seeds"]])


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"zeta": 0.123}, "0.123 is not in the shipped sweep"),
        ({"metric": "C_max"}, "metric must be one of"),
        ({"task": "no_such_task"}, "no sparsity sweep for task"),
    ],
)
def test_sweep_data_rejects_what_is_not_shipped(kwargs, match):
    with pytest.raises(ValueError, match=match):
        tickets.sparsity_sweep_data(**{"task": TASK, **kwargs})


def test_the_sweep_plot_draws_at_every_zeta_and_names_the_layer_sizes():
    for zeta in tickets.sweep_zetas(TASK):
        fig = tickets.plot_sparsity_sweep(TASK, zeta)
        d = tickets.sparsity_sweep_data(TASK, zeta)
        assert isinstance(fig, Figure) and len(fig.axes) == 3
        assert f"zeta = {zeta:g}" in fig.get_label() and d["sizes_text"] in fig.get_label()
        assert str(list(d["short_hidden"])) in fig.get_label()


def test_sweep_comparison_pairs_ticket_and_random_short_by_seed():
    from trikaya_lite.experiment import stats

    found = tickets.sweep_comparison(TASK)
    assert sorted(found) == tickets.sweep_zetas(TASK)
    sweep = pretrained.load_sparsity_sweep(TASK)
    for zeta, row in found.items():
        seeds = sorted(sweep[zeta]["ticket"])
        diff = [sweep[zeta]["ticket"][s][-1]["J"] - sweep[zeta]["random_short"][s][-1]["J"] for s in seeds]
        assert row["n"] == len(seeds) and row["mean"] == pytest.approx(np.mean(diff))
        assert row["ci"] == pytest.approx(stats.t_test(diff)["ci"])  # the paired t interval, as the page
        lo, hi = row["ci"]
        ahead = len(seeds) >= 3 and (lo > 0 or hi < 0)
        assert row["verdict"].startswith("no difference shown") != ahead


def test_the_slider_offers_the_shipped_zetas_and_starts_at_the_default():
    slider = tickets.zeta_slider(TASK)
    assert isinstance(slider, W.SelectionSlider)
    assert [value for _, value in slider.options] == tickets.sweep_zetas(TASK)
    assert slider.value == tickets.default_zeta(TASK)
    with pytest.raises(ValueError, match="not in the shipped sweep"):
        tickets.zeta_slider(TASK, value=0.123)


@pytest.mark.parametrize("test_mode", ["1", ""])
def test_interact_builds_the_zeta_slider_and_draws_the_sweep_at_its_value(monkeypatch, test_mode):
    """The same slider and the same first figure in test and classroom mode (issue 20: no Output widget)."""
    monkeypatch.setenv(TEST_MODE_VARIABLE, test_mode)
    for target in (
        "IPython.display.display",
        "IPython.display.DisplayHandle.display",
        "IPython.display.DisplayHandle.update",
    ):
        monkeypatch.setattr(target, lambda *args, **kwargs: None)
    zeta = tickets.sweep_zetas(TASK)[0]
    live = widgets.interact(tickets.plot_sparsity_sweep, task=W.fixed(TASK), zeta=tickets.zeta_slider(TASK, zeta))
    assert live.values == {"task": TASK, "zeta": zeta} and live.draws == 1
    assert any(isinstance(child, W.SelectionSlider) for child in live.widget.children)


# ---------------------------------------------------------------------------------- the CSM toggle
@pytest.fixture(scope="module")
def toggle():
    return tickets.csm_toggle_data(TASK)


def test_csm_toggle_gaps_are_full_minus_ticket_of_the_same_seed(toggle):
    shipped = pretrained.load_csm_comparison(TASK)
    for side, s in toggle["sides"].items():
        logs = shipped[side]["logs"]
        assert s["csm"] == (side == "on") and s["hidden"] == tuple(shipped[side]["hidden"])
        expected = [logs["full"][seed][-1]["J"] - logs["ticket"][seed][-1]["J"] for seed in s["seeds"]]
        np.testing.assert_allclose(s["gap"], expected)
        assert s["short_hidden"] == pruning.short_hidden(s["hidden"], s["zeta"])


def test_csm_toggle_counts_parameters_of_the_actors_that_ran_and_of_table_5_4(toggle):
    for side, s in toggle["sides"].items():
        net = Actor(s["obs_dim"], s["action_dim"], s["hidden"])
        assert s["parameters"]["full"] == pruning.parameter_count(net)
        for seed, size in s["ticket_hidden"].items():
            small = Actor(s["obs_dim"], s["action_dim"], size)
            assert s["parameters"]["ticket"][seed] == pruning.parameter_count(small)
        table = tickets.TABLE_5_4[TASK][side]
        assert s["table_5_4"]["ticket"] == table[1]
        assert s["table_5_4"]["parameters"]["ticket"] == pruning.parameter_count(
            Actor(s["obs_dim"], s["action_dim"], table[1])
        )
    assert toggle["sides"]["off"]["action_dim"] == 2 and toggle["sides"]["on"]["action_dim"] == 1  # alpha vs q_ddot


def test_differing_factors_name_every_difference_of_the_two_sides(toggle):
    factors = tickets.differing_factors(TASK)
    on, off = toggle["sides"]["on"], toggle["sides"]["off"]
    assert factors["csm"] == (True, False)
    assert ("full hidden" in factors) == (on["hidden"] != off["hidden"])
    assert ("zeta" in factors) == (on["zeta"] != off["zeta"])
    assert all(a != b for a, b in factors.values())


def test_the_csm_plots_draw_the_shipped_curves_and_gaps(toggle):
    fig = tickets.plot_csm_curves(TASK)
    assert TASK in fig.get_label()
    for ax, side in zip(fig.axes, ("on", "off")):  # Figs. 5.14-5.15: each branch's median over the seeds
        s = toggle["sides"][side]
        lines = {line.get_label(): line.get_ydata() for line in ax.get_lines()}
        for b in tickets.BRANCHES:
            drawn = [y for label, y in lines.items() if label.startswith(tickets.BRANCH_LABELS[b])]
            assert len(drawn) == 1 and np.array_equal(drawn[0], np.median(s["curves"][b], axis=0))
    fig = tickets.plot_csm_toggle(TASK)
    middle = fig.axes[1]  # one dot per seed: the gaps the verdict compares
    dots = [c.get_offsets()[:, 1] for c in middle.collections if len(c.get_offsets())]
    assert [sorted(d) for d in dots] == [sorted(toggle["sides"][side]["gap"]) for side in ("on", "off")]


def test_csm_tasks_are_those_with_both_sides():
    found = tickets.csm_tasks()
    assert TASK in found
    for task in found:
        assert set(pretrained.load_csm_comparison(task)) == {"on", "off"}


# ---------------------------------------------------------------------------------- the verdict
def test_bootstrap_difference_ci_shifts_with_the_data_and_is_degenerate_for_constants():
    from trikaya_lite.experiment.stats import bootstrap_difference_ci

    rng = np.random.default_rng(1)
    a, b = rng.normal(0, 1, 6), rng.normal(0, 1, 4)
    lo, hi = bootstrap_difference_ci(a, b)
    lo2, hi2 = bootstrap_difference_ci(a + 3.0, b)  # the same draws, shifted by 3
    assert lo < a.mean() - b.mean() < hi
    assert (lo2, hi2) == pytest.approx((lo + 3.0, hi + 3.0))
    assert bootstrap_difference_ci([2.0, 2.0], [0.5, 0.5, 0.5]) == pytest.approx((1.5, 1.5))
    with pytest.raises(ValueError):
        bootstrap_difference_ci(a, b, confidence=1.0)


def _gaps(off_mean, on_mean, n, spread=1.0, seed=0):
    rng = np.random.default_rng(seed)
    return on_mean + spread * rng.standard_normal(n), off_mean + spread * rng.standard_normal(n)


@pytest.mark.parametrize(
    "off_mean, on_mean, n, expected",
    [
        (10.0, 0.0, 5, "supported"),  # tickets fall behind only without the manifold
        (0.0, 10.0, 5, "not supported (the opposite)"),  # ... only with it
        (0.3, 0.0, 5, "inconclusive"),  # a difference well inside the noise
        (10.0, 0.0, 2, "too few seeds"),  # too few seeds to say
    ],
)
def test_the_verdict_follows_its_rule(off_mean, on_mean, n, expected):
    on, off = _gaps(off_mean, on_mean, n)
    v = tickets.hypothesis_1_verdict(on, off)
    assert v["verdict"] == expected and v["sentence"].startswith(f"Hypothesis 1 is {expected}")
    assert v["D"] == pytest.approx(off.mean() - on.mean())
    if n >= 3:
        assert v["ci"] == pytest.approx(stats.welch_test(off, on)["ci"])  # Welch's t interval, as the page
    assert v["n_on"] == v["n_off"] == n


def test_the_verdict_rejects_bad_input():
    with pytest.raises(ValueError, match="gap_on"):
        tickets.hypothesis_1_verdict([], [1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="min_seeds"):
        tickets.hypothesis_1_verdict([1.0, 2.0, 3.0], [1.0, 2.0, 3.0], min_seeds=1)


def test_the_shipped_verdict_is_the_rule_applied_to_the_shipped_gaps(toggle):
    v = tickets.csm_verdict(TASK)
    on, off = toggle["sides"]["on"], toggle["sides"]["off"]
    assert v == {
        **tickets.hypothesis_1_verdict(on["gap"], off["gap"]),
        "task": TASK,
        "metric": "J",
        "gaps": {"on": dict(zip(on["seeds"], on["gap"].tolist())), "off": dict(zip(off["seeds"], off["gap"].tolist()))},
    }


# ---------------------------------------------------------------------------------- deployment
def _masked_agent():
    agent = DDPG(4, 2, -np.ones(4), np.ones(4), DDPGConfig(hidden=(12, 10)), seed=3)
    with torch.no_grad():
        agent.actor.l3.weight.normal_(0, 1.0, generator=torch.Generator().manual_seed(0))
    masks = [torch.zeros(12), torch.zeros(10)]
    masks[0][[1, 5, 7]], masks[1][[0, 9]] = 1.0, 1.0
    agent.actor.set_row_masks(*masks)
    return agent


def test_deployment_costs_count_the_ticket_at_its_own_size(tmp_path):
    agent = _masked_agent()
    costs = deploy.deployment_costs(agent, tmp_path / "ticket.npz")
    sliced = agent.actor.sliced(*agent.actor.alive())
    assert costs["hidden"] == (3, 2) and costs["full_hidden"] == (12, 10)
    assert costs["parameters"] == pruning.parameter_count(sliced) < pruning.parameter_count(agent.actor)
    assert costs["flops"] == pruning.flops(sliced)
    assert costs["weight_bytes"] == 4 * costs["parameters"]  # float32
    assert costs["activation_floats"] == 3 + 2 + 2
    assert costs["file_bytes"] == (tmp_path / "ticket.npz").stat().st_size > costs["weight_bytes"]


def test_deployment_costs_of_the_shipped_agents_shrink_with_the_ticket(tmp_path):
    full, ticket = (
        deploy.deployment_costs(pretrained.load_agent(TASK, b), tmp_path / f"{b}.npz") for b in ("full", "ticket")
    )
    assert ticket["hidden"] == tuple(pretrained.manifest()["agents"][TASK]["ticket"]["actor_hidden"])
    for key in ("parameters", "flops", "weight_bytes"):
        assert ticket[key] < full[key]


def test_the_standalone_policy_needs_only_numpy_and_acts_like_the_torch_actor(tmp_path):
    agent = _masked_agent()
    deploy.export_actor(agent, tmp_path / "policy.npz")
    (tmp_path / "policy.py").write_text(deploy.standalone_script("policy.npz"))
    obs = np.array([0.3, -0.2, 0.9, -0.7], dtype=np.float32)
    with torch.no_grad():
        expected = agent.actor(agent.normalize(torch.as_tensor(obs))).numpy()
    np.testing.assert_allclose(deploy.run_standalone(tmp_path, obs), expected, atol=1e-6)
    # the script checks the export with deploy.load_arrays itself: a corrupt file is refused, not played
    (tmp_path / "policy.npz").write_bytes(b"not an npz")
    with pytest.raises(RuntimeError, match="not a readable actor export"):
        deploy.run_standalone(tmp_path, obs)


def test_the_standalone_run_refuses_a_policy_that_imports_torch(tmp_path):
    (tmp_path / "policy.py").write_text("import torch\n")
    with pytest.raises(RuntimeError, match="policy.py failed"):
        deploy.run_standalone(tmp_path, [0.0])
    with pytest.raises(ValueError, match="no policy.py"):
        deploy.run_standalone(tmp_path / "missing", [0.0])


def test_the_deployment_plots_draw():
    cost = {"parameters": 10, "flops": 20, "weight_bytes": 40, "hidden": (1, 1)}
    costs = {
        "a": {"full": {**cost, "parameters": 1000, "hidden": (9, 9)}, "ticket": cost},
        "b": {"full": {**cost, "flops": 5000}, "ticket": cost},
    }
    latency = {"a": {"full": {"torch": 40.0, "numpy": 8.0}, "ticket": {"torch": 39.0, "numpy": 7.0}}}
    fig = tickets.plot_deployment_costs(costs)
    assert "full [9, 9]" in fig.get_label()
    heights = sorted(p.get_height() for p in fig.axes[0].patches)  # the parameters panel: one bar per value
    assert heights == sorted([1000, 10, 10, 10])
    assert isinstance(tickets.plot_latency(latency), Figure)
    assert len(tickets.plot_latency(latency, atacom={"a": 120.0}).axes[0].patches) == 5


# ---------------------------------------------------------------------------------- practice 09: running a design
def _spec(seed, csm=True):
    config = preset_config("test", hidden=(2, 2), epochs=0, episodes_per_test=1, update_backend="numpy")
    return RunSpec(config, TASK, "pymunk", csm, seed, 777)


def test_run_design_returns_the_final_J_of_every_run_and_runs_each_spec_once(monkeypatch):
    from trikaya_lite.experiment import train

    arms = {"A": [_spec(0), _spec(1)], "B": [_spec(0, csm=False)]}
    finals = tickets.run_design(arms)
    assert set(finals) == {"A", "B"} and set(finals["A"]) == {0, 1} and set(finals["B"]) == {0}
    s = arms["B"][0]
    direct = train(s.config, task=s.task, backend=s.backend, csm=s.csm, seed=s.seed, eval_seed=s.eval_seed, quiet=True)
    assert finals["B"][0] == direct.final["J"]

    def no_training(*args, **kwargs):
        raise AssertionError("a spec that already ran was trained again")

    monkeypatch.setattr("trikaya_lite.experiment.train", no_training)
    assert tickets.run_design(arms) == finals


@pytest.mark.parametrize("arms", [{"A": []}, {"A": [json.dumps({"seed": 0})]}])
def test_run_design_rejects_arms_that_are_not_lists_of_specs(arms):
    with pytest.raises(ValueError, match="non-empty list of RunSpec"):
        tickets.run_design(arms)


def test_run_design_keys_runs_by_their_whole_spec():
    """Two specs that differ in one field only are two runs (the memo must not merge them)."""
    a, b = _spec(4), _spec(4)
    b = replace(b, config=replace(b.config, hidden=(3, 3)))
    finals = tickets.run_design({"A": [a], "B": [b]})
    assert finals["A"][4] != finals["B"][4]


# ---------------------------------------------------------------------------------- what a ticket does not save
@pytest.fixture(scope="module")
def shipped_ticket():
    return pretrained.load_agent(TASK, "ticket")


def test_evaluation_step_costs_are_positive_and_add_up(shipped_ticket):
    costs = tickets.evaluation_step_costs(shipped_ticket, TASK, steps=60, repeats=2)
    us = costs["us"]
    assert set(us) == set(tickets.STEP_PARTS) and all(value > 0 for value in us.values())
    assert costs["env_step"] == pytest.approx(us["atacom"] + us["env_rest"])
    assert costs["total"] == pytest.approx(us["policy"] + costs["env_step"])
    assert costs["loop"] >= costs["total"]  # the whole loop holds every timed call
    assert sum(costs["share"].values()) == pytest.approx(1.0)
    assert costs["max_speed_up"] == pytest.approx(costs["total"] / costs["env_step"]) and costs["max_speed_up"] > 1
    assert costs["hidden"] == tuple(shipped_ticket.actor.hidden) and (costs["steps"], costs["repeats"]) == (60, 2)


def test_evaluation_step_costs_put_each_delay_where_it_happens(monkeypatch, shipped_ticket):
    """A 2 ms pause inside the ATACOM step counts as ATACOM, not as the rest of env.step; one in the policy as policy."""
    import time

    from trikaya_lite import make

    pause = 2e-3
    controller_class = type(make(TASK).controller)  # the default env's controller (the compiled ATACOM step)
    untimed = controller_class.step

    def slow_step(self, *args, **kwargs):
        time.sleep(pause)
        return untimed(self, *args, **kwargs)

    monkeypatch.setattr(controller_class, "step", slow_step)
    costs = tickets.evaluation_step_costs(shipped_ticket, TASK, steps=5, repeats=1)
    assert costs["us"]["atacom"] >= 1e6 * pause > costs["us"]["env_rest"]
    assert costs["us"]["policy"] < 1e6 * pause
    monkeypatch.setattr(controller_class, "step", untimed)

    fast_policy = shipped_ticket.frozen_policy()

    def slow_policy(obs):
        time.sleep(pause)
        return fast_policy(obs)

    monkeypatch.setattr(shipped_ticket, "frozen_policy", lambda: slow_policy)
    costs = tickets.evaluation_step_costs(shipped_ticket, TASK, steps=5, repeats=1)
    assert costs["us"]["policy"] >= 1e6 * pause > costs["us"]["atacom"]


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"steps": 0}, "steps must be a positive integer, got 0"),
        ({"steps": 2.5}, "steps must be a positive integer, got 2.5"),
        ({"repeats": -1}, "repeats must be a positive integer, got -1"),
    ],
)
def test_evaluation_step_costs_reject_bad_counts(kwargs, match, shipped_ticket):
    with pytest.raises(ValueError, match=match):
        tickets.evaluation_step_costs(shipped_ticket, TASK, **kwargs)


def test_evaluation_step_costs_reject_an_agent_of_another_env():
    with pytest.raises(ValueError, match=r"acts on \(obs_dim, action_dim\) = \(4, 2\)"):
        tickets.evaluation_step_costs(_masked_agent(), TASK, steps=5)


def test_vector_evaluation_gives_rollouts_returns_bit_for_bit(shipped_ticket):
    import trikaya_lite as tl
    from trikaya_lite.experiment.evaluate import rollout
    from trikaya_lite.metrics import compute_metrics

    speed = tickets.vector_evaluation_speed(shipped_ticket, TASK, episodes=3, duration=0.2, repeats=1, seed=40)
    env = tl.make(TASK, duration=0.2)
    expected = compute_metrics(rollout(env, shipped_ticket.frozen_policy(), 3, seed=40), env.task.gamma).per_episode
    assert speed["identical"] and speed["steps_per_episode"] == 50 and speed["episodes"] == 3
    for way in ("one_by_one", "side_by_side"):
        np.testing.assert_array_equal(speed["R"][way], expected["R"])
        np.testing.assert_array_equal(speed["J"][way], expected["J"])
        assert speed["seconds"][way] > 0
    assert speed["speed_up"] == pytest.approx(speed["seconds"]["one_by_one"] / speed["seconds"]["side_by_side"])


def test_identical_records_differ_at_the_last_bit_of_one_reward():
    from trikaya_lite.metrics import EpisodeRecord

    a = [EpisodeRecord(np.array([0.5, 0.25]), np.zeros(2), np.zeros(2), {"time_near_goal": 0.0})]
    b = [EpisodeRecord(np.array([0.5, np.nextafter(0.25, 1.0)]), np.zeros(2), np.zeros(2), {"time_near_goal": 0.0})]
    c = [EpisodeRecord(a[0].rewards.copy(), np.zeros(2), np.zeros(2), {"time_near_goal": 0.004})]
    assert deployment._identical(a, [EpisodeRecord(a[0].rewards.copy(), np.zeros(2), np.zeros(2), dict(a[0].outcome))])
    assert not deployment._identical(a, b) and not deployment._identical(a, c) and not deployment._identical(a, a + a)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"episodes": 0}, "episodes must be a positive integer, got 0"),
        ({"duration": -1.0}, "duration must be a positive number"),
        ({"duration": True}, "duration must be a positive number"),
        ({"repeats": 0}, "repeats must be a positive integer, got 0"),
        ({"backend": "bullet"}, "backend must be"),
        ({"task": "planar_hitt"}, "unknown task 'planar_hitt'"),
    ],
)
def test_vector_evaluation_speed_rejects_bad_input(kwargs, match, shipped_ticket):
    with pytest.raises(ValueError, match=match):
        tickets.vector_evaluation_speed(shipped_ticket, **{"task": TASK, "episodes": 2, "duration": 0.1, **kwargs})


def test_the_environment_plots_draw():
    step = {
        "task": TASK,
        "hidden": (1, 1),
        "steps": 10,
        "repeats": 2,
        "us": {"policy": 5.0, "atacom": 30.0, "env_rest": 25.0},
        "share": {"policy": 1 / 12, "atacom": 0.5, "env_rest": 5 / 12},
    }
    fig = tickets.plot_evaluation_step_costs({"full": {**step, "hidden": (100, 100)}, "ticket": step})
    assert isinstance(fig, Figure) and len(fig.axes[0].patches) == 2 * len(tickets.STEP_PARTS)
    assert "full [100, 100]" in fig.get_label() and "ticket [1, 1]" in fig.get_label()
    with pytest.raises(ValueError, match="at least one branch"):
        tickets.plot_evaluation_step_costs({})
    speed = {
        "task": TASK,
        "hidden": (1, 1),
        "episodes": 3,
        "steps_per_episode": 50,
        "speed_up": 4.0,
        "seconds": {"one_by_one": 0.4, "side_by_side": 0.1},
        "identical": True,
        "R": {"one_by_one": np.ones(3), "side_by_side": np.ones(3)},
    }
    fig = tickets.plot_vector_evaluation_speed(speed)
    assert isinstance(fig, Figure) and len(fig.axes) == 2 and "side by side 0.1 s" in fig.get_label()


def test_notebook_09_and_the_results_page_judge_hypothesis_1_with_one_function(toggle):
    """The same gaps give the same D, CI and verdict here and on docs/RESULTS.md (results._gap_difference)."""
    from trikaya_lite.experiment import results

    on, off = toggle["sides"]["on"], toggle["sides"]["off"]
    v = tickets.csm_verdict(TASK)
    cells = {
        side: {b: {"final_J": list(s["final"][b])} for b in ("full", "ticket")}
        for side, s in (("on", on), ("off", off))
    }
    page = results._gap_difference(cells["on"], cells["off"])
    lo, hi = v["ci"]
    assert f"D = {v['D']:+.1f}, Welch t 95 % CI [{lo:+.1f}, {hi:+.1f}]" in page and f"**{v['verdict']}**" in page
    assert {k: v[k] for k in ("D", "ci", "verdict")} == {
        k: analysis.hypothesis_1(on["gap"], off["gap"])[k] for k in ("D", "ci", "verdict")
    }


@pytest.mark.parametrize("which", [0, -1])
def test_the_sparsity_plot_draws_the_differences_its_verdicts_are_about(which):
    """Issue 37: the verdicts rest on differences of about 1 J; the figure plots those differences, with the
    analysis layer's CIs, on their own scale, and keeps the returns and reference policies as context."""
    zeta = tickets.sweep_zetas(TASK)[which]
    fig = tickets.plot_sparsity_sweep(TASK, zeta)
    sweep = pretrained.load_sparsity_sweep(TASK)
    left, middle, right = fig.axes
    for k, (other, claim) in enumerate((("full", "parity"), ("random_short", "greater"))):
        seeds = sorted(sweep[zeta]["ticket"])
        ticket = [sweep[zeta]["ticket"][s][-1]["J"] for s in seeds]
        rest = [sweep[zeta][other][s][-1]["J"] for s in seeds]
        verdict, detail = analysis.judge(ticket, rest, claim)
        from matplotlib.collections import PathCollection

        dots = [c for c in left.collections if isinstance(c, PathCollection)][k].get_offsets()[:, 1]
        np.testing.assert_allclose(sorted(dots), sorted(np.subtract(ticket, rest)))
        bars = left.containers[k].lines[2][0].get_segments()[0]
        np.testing.assert_allclose([bars[0][1], bars[1][1]], detail["ci95"])
        assert verdict in left.get_xticklabels()[k].get_text()
        over = middle.containers[k].lines[2][0].get_segments()
        at = tickets.sweep_zetas(TASK).index(zeta)
        np.testing.assert_allclose([over[at][0][1], over[at][1][1]], detail["ci95"])
    for ax in (left, middle):
        low, high = ax.get_ylim()
        assert low <= 0.0 <= high
        assert any(set(line.get_ydata()) == {0.0} for line in ax.get_lines())  # the no-difference line
    references = pretrained.load_summary(TASK)["reference_policies"]
    span = np.ptp([m["J"] for m in references.values()])
    assert np.ptp(left.get_ylim()) < span  # the differences, not the returns, set the scale
    flat = {line.get_ydata()[0] for line in right.get_lines() if len(set(line.get_ydata())) == 1}
    assert {references["random"]["J"], references["tracker"]["J"]} <= flat  # context on the same start states


def test_the_sweep_comparison_judges_ticket_against_full_too():
    found = tickets.sweep_comparison(TASK)
    sweep = pretrained.load_sparsity_sweep(TASK)
    for zeta, row in found.items():
        seeds = sorted(sweep[zeta]["ticket"])
        verdict, detail = analysis.judge(
            [sweep[zeta]["ticket"][s][-1]["J"] for s in seeds],
            [sweep[zeta]["full"][s][-1]["J"] for s in seeds],
            "parity",
        )
        assert row["vs_full"]["verdict"] == verdict and row["vs_full"]["mean"] == pytest.approx(detail["mean_diff"])


def test_plot_bootstrap_coverage_draws_the_simulated_coverage_against_the_nominal_level():
    from trikaya_lite.experiment import stats

    fig = tickets.plot_bootstrap_coverage(ns=(3, 5), trials=200)
    expected = [stats.bootstrap_coverage(n, trials=200, n_boot=1000) for n in (3, 5)]
    ax = fig.axes[0]
    curve, nominal = ax.lines[0], ax.lines[1]
    np.testing.assert_allclose(curve.get_ydata(), [100 * c for c in expected])
    assert list(curve.get_xdata()) == [3, 5] and set(nominal.get_ydata()) == {95.0}
    assert fig.get_label() == f"coverage: n=3 {expected[0]:.3f}, n=5 {expected[1]:.3f}"
