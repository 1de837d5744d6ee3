"""The pure functions behind the sliders, at their defaults and extremes, and interact under test mode."""

from __future__ import annotations

import ipywidgets as W
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from matplotlib.figure import Figure

from trikaya_lite.course import TEST_MODE_VARIABLE, widgets


# ---------------------------------------------------------------------------------- interact
@pytest.fixture
def displayed(monkeypatch):
    """What interact displays and updates, in order: ('display' | 'update', object)."""
    log = []
    monkeypatch.setattr("IPython.display.display", lambda *objs, **kw: log.extend(("display", o) for o in objs))
    monkeypatch.setattr("IPython.display.DisplayHandle.display", lambda self, obj, **kw: log.append(("display", obj)))
    monkeypatch.setattr("IPython.display.DisplayHandle.update", lambda self, obj, **kw: log.append(("update", obj)))
    return log


@pytest.fixture
def no_output_widget(monkeypatch):
    """An Output widget is what made headless runs stall (issue 20): interact must never build one."""

    def refuse(*args, **kwargs):
        raise AssertionError("interact built an ipywidgets.Output")

    monkeypatch.setattr(W, "Output", refuse)
    monkeypatch.setattr(W.widgets.interaction, "Output", refuse)


@pytest.mark.parametrize("test_mode", ["1", ""])
def test_interact_builds_the_same_widgets_and_draws_once_in_every_mode(
    monkeypatch, displayed, no_output_widget, test_mode
):
    monkeypatch.setenv(TEST_MODE_VARIABLE, test_mode)
    calls = []

    def plot(a=1.0, b="x", c=3):
        calls.append((a, b, c))
        print("drawn at", a)

    live = widgets.interact(
        plot, a=W.FloatSlider(value=2.5, min=0, max=5), b=W.Dropdown(options=["y", "z"], value="z"), c=W.fixed(7)
    )
    assert calls == [(2.5, "z", 7)] and live.values == {"a": 2.5, "b": "z", "c": 7}
    assert [child.description for child in live.widget.children] == ["a", "b"]
    assert live.text == "drawn at 2.5\n"  # the printed caption is captured, not lost
    assert displayed[0] == ("display", live.widget) and [kind for kind, _ in displayed] == ["display"] * 3


def test_moving_a_slider_redraws_in_place_through_the_display_ids(displayed, no_output_widget):
    live = widgets.interact(
        widgets.plot_truncation,
        v_max=W.FloatSlider(value=1.0, min=0.2, max=2.0),
        a_max=W.fixed(10.0),
        K_q=W.fixed(20.0),
    )
    first = displayed[-1][1]
    live.controls["v_max"].value = 0.5
    assert live.values["v_max"] == 0.5 and live.draws == 2
    kinds = [kind for kind, _ in displayed]
    assert kinds == ["display"] * 3 + ["update"] * 2  # no new output: the caption and figure are replaced
    figure = displayed[-1][1]
    assert figure.format == "png" and figure.data[:4] == b"\x89PNG" and figure.data != first.data


def test_a_figures_label_is_part_of_the_caption(displayed):
    live = widgets.interact(widgets.plot_sparsity, zeta=W.FloatSlider(value=0.9, min=0.5, max=0.99), rounds=W.fixed(3))
    assert live.text.startswith("zeta = 0.9, R = 3: ticket")


def test_interact_falls_back_to_the_functions_defaults_like_ipywidgets(displayed):
    seen = []
    live = widgets.interact(
        lambda gamma=0.9, names="b": seen.append((gamma, names)), gamma=(0.5, 0.99), names=["b", "c"]
    )
    assert seen == [(0.9, "b")] and isinstance(live.controls["gamma"], W.FloatSlider)


def test_interact_lets_errors_of_the_first_drawing_through(displayed):
    def broken(x=1):
        raise RuntimeError("a broken slider callback must fail the notebook")

    with pytest.raises(RuntimeError, match="must fail"):
        widgets.interact(broken, x=W.IntSlider(value=1))


def test_a_failing_redraw_shows_its_traceback_instead_of_raising(displayed):
    def fragile(x=1):
        if x > 1:
            raise RuntimeError("x too large")

    live = widgets.interact(fragile, x=W.IntSlider(value=1, min=0, max=3))
    live.controls["x"].value = 3
    assert "RuntimeError: x too large" in live.error and displayed[-2] == (
        "update",
        {"text/plain": live.error.rstrip()},
    )


# ---------------------------------------------------------------------------------- 01
def test_discount_weights_at_the_defaults_look_0_4_s_ahead():
    d = widgets.discount_weights_data()
    assert d["horizon_steps"] == pytest.approx(100.0)
    assert d["horizon_seconds"] == pytest.approx(0.4)
    assert d["weight_within_horizon"] == pytest.approx((1 - 0.99**100) / (1 - 0.99**1000))
    assert d["t"].shape == d["weights"].shape == (1000,) and d["weights"][0] == 1.0


@pytest.mark.parametrize("gamma, rate", [(0.9, 30), (0.999, 1000), (0.9, 1000), (0.999, 30)])
def test_discount_weights_at_the_slider_extremes(gamma, rate):
    d = widgets.discount_weights_data(gamma, rate)
    assert d["horizon_seconds"] == pytest.approx(1 / (rate * (1 - gamma)))
    assert 0.5 < d["weight_within_horizon"] <= 1.0
    assert np.all(np.diff(d["weights"]) < 0)


@settings(max_examples=40, deadline=None)
@given(st.floats(0.5, 0.9999), st.floats(10.0, 2000.0), st.floats(0.1, 10.0))
def test_discount_weights_carry_most_weight_within_the_horizon(gamma, rate, duration):
    d = widgets.discount_weights_data(gamma, rate, duration)
    assert d["weight_within_horizon"] > 0.5
    assert d["episode_weight"] <= d["max_weight"] + 1e-9


@pytest.mark.parametrize("bad", [{"gamma": 1.0}, {"gamma": 0.0}, {"rate_hz": 0.0}])
def test_discount_weights_reject_impossible_values(bad):
    with pytest.raises(ValueError):
        widgets.discount_weights_data(**bad)


# ---------------------------------------------------------------------------------- 03
def test_arm_jacobian_at_the_defaults():
    d = widgets.arm_jacobian_data()
    assert d["points"].shape == (4, 2) and d["J"].shape == (2, 3)
    assert np.linalg.norm(d["points"][1]) == pytest.approx(0.5)
    assert d["singular_values"][1] > 0.1


@pytest.mark.parametrize("q", [(np.pi, np.pi, np.pi), (-np.pi, -np.pi, -np.pi), (0.0, 0.0, 0.0), (1.0, 0.0, 0.0)])
def test_arm_jacobian_at_the_extremes_and_the_singular_straight_arm(q):
    d = widgets.arm_jacobian_data(*q)
    assert np.isfinite(d["J"]).all()
    if q[1] == q[2] == 0.0:  # stretched out: the Jacobian loses rank
        assert d["singular_values"][1] < 1e-8
        assert np.linalg.norm(d["points"][-1]) == pytest.approx(1.3)


# ---------------------------------------------------------------------------------- 04
def test_error_correction_at_the_defaults_pulls_the_point_onto_the_track():
    d = widgets.error_correction_data()
    assert d["abs_f"][0] == pytest.approx((1.05) ** 2 - 1)
    assert d["abs_c_f"][40] < 1e-2 * d["abs_c_f"][0]  # the residual is gone within 0.16 s
    assert d["abs_f"][-1] < 0.05 * d["abs_f"][0]
    assert d["speed"].max() <= 1.0 + 1e-6  # truncation keeps |q_dot| <= v_max
    assert (d["g"] <= 0).all()


@pytest.mark.parametrize(
    "K_c, alpha, offset", [(1.0, -1.0, 0.0), (1.0, 1.0, 0.3), (500.0, 1.0, 0.3), (500.0, -1.0, 0.0), (10.0, 0.0, 0.3)]
)
def test_error_correction_at_the_slider_extremes(K_c, alpha, offset):
    d = widgets.error_correction_data(K_c, alpha, offset)
    assert np.isfinite(d["q"]).all()
    assert d["abs_f"].max() < 0.2 + d["abs_f"][0] and (d["g"] <= 0).all()
    if alpha == 0.0:  # no push: nothing but the error correction acts
        assert d["abs_f"][-1] < 0.1 * d["abs_f"][0]


def test_a_larger_K_c_holds_the_point_closer_to_the_track_when_truncation_pushes_it_off():
    worst = [widgets.error_correction_data(K_c, alpha=-1.0, offset=0.0)["abs_f"].max() for K_c in (1, 10, 100, 500)]
    assert worst == sorted(worst, reverse=True) and worst[2] < 0.02


def test_error_correction_rejects_a_non_positive_gain():
    with pytest.raises(ValueError):
        widgets.error_correction_data(K_c=0.0)


@settings(max_examples=40, deadline=None)
@given(st.floats(0.1, 5.0), st.floats(0.5, 50.0), st.floats(0.5, 200.0))
def test_the_truncation_band_is_never_empty_and_pushes_back_above_v_max(v_max, a_max, K_q):
    d = widgets.truncation_data(v_max, a_max, K_q)
    assert (d["lower"] <= d["upper"] + 1e-12).all()
    assert (d["upper"] <= a_max + 1e-12).all() and (d["lower"] >= -a_max - 1e-12).all()
    above, below = d["dq"] > v_max, d["dq"] < -v_max
    assert (d["upper"][above] <= 1e-12).all() and (d["lower"][below] >= -1e-12).all()


def test_truncation_at_the_defaults_leaves_the_full_range_at_rest():
    d = widgets.truncation_data()
    rest = np.argmin(np.abs(d["dq"]))
    assert d["upper"][rest] == pytest.approx(10.0) and d["lower"][rest] == pytest.approx(-10.0)


@pytest.mark.parametrize("policy", ["zero", "random", "constant", "tracker"])
def test_csm_keeps_every_policy_on_the_track_and_random_leaves_it_without(policy):
    d = widgets.csm_comparison_data(policy, seconds=2.0)
    assert d["on"]["abs_f"].max() < 0.05 and (d["on"]["g"] <= 0).all()
    assert d["on"]["q"].shape == d["off"]["q"].shape == (501, 2) and d["t"].shape == (501,)
    if policy in ("random", "constant"):
        assert d["off"]["abs_f"].max() > 1.0


def test_csm_comparison_rejects_an_unknown_policy():
    with pytest.raises(ValueError, match="unknown policy"):
        widgets.csm_comparison_data("clever")


# ---------------------------------------------------------------------------------- 02
def test_polyak_at_the_defaults_averages_over_1000_updates_4_s():
    d = widgets.polyak_data()
    assert d["time_constant_updates"] == pytest.approx(1000.0) and d["time_constant_seconds"] == pytest.approx(4.0)
    assert d["t"].shape == d["online"].shape == d["target"].shape == (2001,)
    jump = int(round(d["jump_at"] * 250))
    covered = (d["target"][jump + 1000] - d["target"][jump]) / (d["online"][jump] - d["online"][jump - 1])
    assert 0.5 < covered < 0.75  # about 1 - 1/e of the jump after 1/tau updates


@pytest.mark.parametrize("tau, rate", [(1e-4, 30.0), (1.0, 1000.0), (1e-4, 1000.0), (1.0, 30.0)])
def test_polyak_at_the_slider_extremes(tau, rate):
    d = widgets.polyak_data(tau, rate)
    assert np.isfinite(d["target"]).all()
    assert d["time_constant_seconds"] == pytest.approx(1 / (tau * rate))
    if tau == 1.0:  # a hard copy: the target is the online parameter
        np.testing.assert_allclose(d["target"], d["online"])
    else:  # the target stays within the range the online value visited
        assert d["online"].min() - 1e-12 <= d["target"].min() and d["target"].max() <= d["online"].max() + 1e-12


@pytest.mark.parametrize("bad", [{"tau": 0.0}, {"tau": 1.5}, {"rate_hz": 0.0}])
def test_polyak_rejects_impossible_values(bad):
    with pytest.raises(ValueError):
        widgets.polyak_data(**bad)


# ---------------------------------------------------------------------------------- 05
def test_sparsity_at_the_defaults_gives_the_table_5_1_ticket():
    d = widgets.sparsity_data()  # zeta 0.99, R = 3 on a [100, 100] actor
    assert d["q"] == pytest.approx(1 - 0.01 ** (1 / 3))
    assert d["alive"].tolist() == [[100, 100], [21, 21], [4, 4], [1, 1]] and d["rounds_run"] == 3
    assert d["ticket_hidden"] == d["short_hidden"] == (1, 1)
    assert [len(s) for s in d["survivors"]] == [1, 1]
    # actor 4 -> 100 -> 100 -> 1: 500 + 10,100 + 101 = 10,701 parameters; the ticket 5 + 2 + 2 = 9
    assert d["report"]["parameters"] == {"full": 10_701, "ticket": 9, "removed": pytest.approx(1 - 9 / 10_701)}
    assert d["report"]["flops"]["full"] == 2 * (400 + 10_000 + 100) and d["report"]["flops"]["ticket"] == 2 * 6
    for layer in range(2):  # the survivor is the unit with the best score (no retraining)
        assert d["survivors"][layer] == [int(np.argmax(d["scores"][layer]))]
        assert (d["removed_in"][layer] == 0).sum() == 1 and d["removed_in"][layer].max() == 3


@pytest.mark.parametrize("zeta, rounds", [(0.5, 1), (0.5, 10), (0.99, 1), (0.99, 10)])
def test_sparsity_at_the_slider_extremes_reaches_the_target_shape(zeta, rounds):
    d = widgets.sparsity_data(zeta, rounds)
    target = tuple(d["target"])
    assert d["ticket_hidden"] == target == d["short_hidden"]
    assert tuple(d["alive"][-1]) == target and d["rounds_run"] <= rounds
    assert np.all(np.diff(d["alive"], axis=0) <= 0)  # units are only ever removed
    assert d["alive"][-1].min() >= 1
    for layer in range(2):  # every removed unit scored below every survivor
        removed = d["removed_in"][layer] > 0
        assert d["scores"][layer][removed].max() <= d["scores"][layer][~removed].min()
        assert set(np.flatnonzero(~removed)) == set(d["survivors"][layer])


def test_sparsity_without_retraining_ends_where_one_shot_pruning_ends():
    """K = 0: IMP's survivors equal OSMP's whatever R, since the scores never change."""
    from trikaya_lite import pruning

    net = widgets._default_actor()
    pruning.osmp(net, 0.9)
    for rounds in (1, 3, 7):
        assert widgets.sparsity_data(0.9, rounds)["survivors"] == pruning.survivors(net)


@settings(max_examples=25, deadline=None)
@given(st.floats(0.05, 0.99), st.integers(1, 10))
def test_sparsity_never_prunes_below_the_target_and_counts_consistently(zeta, rounds):
    """Unequal layers: pruning stops when the first layer reaches 1 - zeta (rho_min, Eq. 4.9), so the
    other may stay a unit or two above its target size (e.g. zeta 0.75, R 4 on [20, 12] ends at [6, 3])."""
    d = widgets.sparsity_data(zeta, rounds, widgets._default_actor((20, 12), seed=3))
    final, n = d["alive"][-1], np.array(d["hidden"])
    assert (final >= d["target"]).all() and tuple(final) == d["ticket_hidden"]
    assert (final / n).min() <= 1 - zeta + 1e-12 or d["rounds_run"] == rounds
    rep = d["report"]
    assert rep["parameters"]["ticket"] <= rep["parameters"]["full"] and rep["flops"]["ticket"] <= rep["flops"]["full"]


def test_sparsity_leaves_the_given_network_untouched():
    net = widgets._default_actor()
    before = [p.detach().clone() for p in net.parameters()]
    widgets.sparsity_data(0.9, 3, net)
    assert all(torch_equal(a, b) for a, b in zip(before, net.parameters())) and net.mask1.sum() == 100


def torch_equal(a, b) -> bool:
    return bool((a == b).all())


@pytest.mark.parametrize("bad", [{"zeta": 0.0}, {"zeta": 1.0}, {"rounds": 0}])
def test_sparsity_rejects_impossible_values(bad):
    with pytest.raises(ValueError):
        widgets.sparsity_data(**bad)


# ---------------------------------------------------------------------------------- the figures
@pytest.mark.parametrize(
    "plot, extremes",
    [
        (widgets.plot_discount_weights, {"gamma": 0.999, "rate_hz": 30}),
        (widgets.plot_arm_jacobian, {"q1": np.pi, "q2": 0.0, "q3": 0.0}),
        (widgets.plot_error_correction, {"K_c": 500.0, "alpha": -1.0, "offset": 0.3}),
        (widgets.plot_truncation, {"v_max": 0.2, "a_max": 20.0, "K_q": 100.0}),
        (widgets.plot_csm_comparison, {"policy": "constant", "seed": 9}),
        (widgets.plot_polyak, {"tau": 1.0, "rate_hz": 30.0}),
        (widgets.plot_sparsity, {"zeta": 0.5, "rounds": 10}),
    ],
    ids=lambda x: getattr(x, "__name__", ""),
)
def test_every_plot_draws_at_its_defaults_and_extremes(plot, extremes):
    drawn = []
    for kwargs in ({}, extremes):
        figure = plot(**kwargs)
        assert isinstance(figure, Figure) and figure.axes
        data = _drawn_data(figure)
        assert data.size and np.isfinite(data).any()
        drawn.append(data)
    # the slider values reach the figure: the extremes draw other data than the defaults
    assert drawn[0].shape != drawn[1].shape or not np.allclose(drawn[0], drawn[1], equal_nan=True)


def _drawn_data(figure) -> np.ndarray:
    """Everything a figure plots, flattened: lines' y data, scatter points, bar heights and images."""
    parts = []
    for ax in figure.axes:
        parts += [np.asarray(line.get_ydata(), float).ravel() for line in ax.get_lines()]
        parts += [np.asarray(c.get_offsets(), float).ravel() for c in ax.collections]
        parts += [np.array([p.get_height() for p in ax.patches if hasattr(p, "get_height")], float)]
        parts += [np.asarray(im.get_array(), float).ravel() for im in ax.get_images()]
    return np.concatenate([p for p in parts if p.size]) if any(p.size for p in parts) else np.array([])


def test_show_displays_a_figure_as_png(monkeypatch):
    shown = []
    monkeypatch.setattr("IPython.display.display", lambda obj: shown.append(obj))
    widgets.show(widgets.plot_truncation())
    widgets.show(None)
    assert len(shown) == 1 and shown[0].format == "png" and shown[0].data[:4] == b"\x89PNG"


# ---------------------------------------------------------------------------------- 04: the slack's sign
def test_reversal_steps_ignore_standing_still_and_count_every_turn():
    assert widgets.reversal_steps([0.0, 0.5, 0.2, 0.0, -0.1, -0.3, 0.0, 0.4]) == [4, 7]
    assert widgets.reversal_steps([0.0, 0.0]) == [] and widgets.reversal_steps([-1.0, -2.0]) == []


@pytest.fixture(scope="module")
def slack_runs():
    return widgets.slack_sign_data(alpha=1.0, seed=0)


def test_a_constant_alpha_turns_round_mid_track_only_with_the_signed_slack(slack_runs):
    """Issue 15's reproduction: with Algorithm 2.1's line 10 as printed, alpha = +1 from seed 0 turns the point
    round near (-0.68, 0.74) at step ~546 and near (0.68, 0.74) at ~930 (mu down to about -2.6); kept canonical,
    mu >= 0 and the point never turns."""
    signed, canonical = slack_runs["signed"], slack_runs["canonical"]
    assert signed["mu"].min() < -2.0 and canonical["mu"].min() >= 0.0
    assert canonical["reversals"] == []
    far = [(k, at) for k, at in zip(signed["reversals"], signed["at"]) if k > 300]
    assert [k for k, _ in far] == pytest.approx([546, 930], abs=5)
    np.testing.assert_allclose([at for _, at in far], [[-0.68, 0.74], [0.68, 0.74]], atol=0.02)
    # what alpha does along the tangent has the opposite sign of mu, step for step (the q-part of N_c ~ mu (y, -x))
    mu, push = signed["mu"][:-1], signed["tangential"][1:]
    moving = np.abs(mu) > 1e-3
    assert (np.sign(push[moving]) == -np.sign(mu[moving])).all()
    assert slack_runs["t"].shape == signed["mu"].shape == canonical["mu"].shape


def test_the_slack_figure_and_its_animation_draw(slack_runs):
    from trikaya_lite.render_animation import animate_side_by_side
    from trikaya_lite.tasks.circular_track import CircularTrack

    figure = widgets.plot_slack_sign(slack_runs)
    assert isinstance(figure, Figure) and len(figure.axes) == 3
    animation = animate_side_by_side(
        CircularTrack(),
        {r: slack_runs[r]["states"] for r in ("signed", "canonical")},
        slack_runs["dt"],
        traces={r: slack_runs[r]["mu"] for r in ("signed", "canonical")},
        trace_label="mu",
        max_frames=3,
    )
    html = animation.to_html()
    assert html.count("data:image/png;base64") >= 3 and len(animation.figure.axes) == 3
    with pytest.raises(ValueError, match="empty"):
        animate_side_by_side(CircularTrack(), {}, 0.004)


@pytest.mark.parametrize("zeta, rounds", [(0.99, 3), (0.5, 1), (0.99, 10), (0.05, 1)])
def test_the_sparsity_legend_covers_no_bar_and_no_label(zeta, rounds):
    """Notebook 05's savings panel: the legend sits above every bar and every "-x %" label."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    fig = widgets.plot_sparsity(zeta, rounds)
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    renderer = canvas.get_renderer()
    middle = fig.axes[1]
    legend = middle.get_legend().get_window_extent(renderer)
    drawn = [bar.get_window_extent(renderer) for bar in middle.patches]
    drawn += [text.get_window_extent(renderer) for text in middle.texts]
    assert len(drawn) == 9
    overlapping = [box for box in drawn if box.overlaps(legend)]
    assert not overlapping, f"legend {legend} overlaps {overlapping}"
