"""The J-scale study (trikaya_lite/experiment/j_scale.py, docs/j_scale.md): its readings of Algorithm 4.2."""

import numpy as np
import pytest

from trikaya_lite import make
from trikaya_lite.experiment.evaluate import rollout
from trikaya_lite.experiment.j_scale import (
    POLICIES,
    as_printed_return,
    held,
    j_scale_rows,
    markdown_table,
    per_period_returns,
    period_rewards,
    record,
    shifted_returns,
)
from trikaya_lite.metrics import EpisodeRecord, compute_metrics

FAST = dict(episodes=2, duration=0.1)  # 2 episodes of 25 steps: seconds in all


def _episodes(*rewards):
    return [EpisodeRecord(np.array(r, float), np.zeros(len(r)), np.zeros(len(r))) for r in rewards]


@pytest.fixture(scope="module")
def rows():
    return j_scale_rows(periods=(1, 5), reference_rows=False, **FAST)


def test_reading_a_is_compute_metrics_on_the_same_episodes_exactly(rows):
    env = make("circular_track", backend="pymunk", duration=0.1)
    for name in POLICIES:
        policy = env.task.reference_policies(env)[name]  # fresh, as the study builds it: same random draws
        expected = compute_metrics(rollout(env, policy, FAST["episodes"], seed=54321), env.task.gamma).J
        assert rows[0][name] == expected, name


def test_a_control_period_of_one_step_is_reading_a(rows):
    period_1 = next(r for r in rows if r["group"] == "b" and r["reading"].startswith("control period 1 steps (1/"))
    assert [period_1[n] for n in POLICIES] == [rows[0][n] for n in POLICIES]
    assert period_1["max_J"] == rows[0]["max_J"]


def test_a_longer_control_period_changes_j_and_its_ceiling(rows):
    period_5 = next(r for r in rows if r["reading"].startswith("control period 5 steps (1/50 s)"))
    assert period_5["max_J"] == pytest.approx((1 - 0.99**5) / 0.01)  # 25 steps = 5 periods
    assert all(0 < period_5[n] <= period_5["max_J"] for n in POLICIES)
    assert all(period_5[n] < rows[0][n] for n in POLICIES)  # 5 terms instead of 25, each at most 1


def test_the_scale_row_puts_random_at_17_8_and_the_table_prints(rows):
    scaled = next(r for r in rows if r["reading"].startswith("reward scaled"))
    assert scaled["random"] == pytest.approx(17.8, rel=1e-12) and scaled["random_near_17_8"]
    assert markdown_table(rows).count("\n") == len(rows) + 1


def test_an_obs_independent_policy_held_or_not_gives_the_same_rewards():
    """Holding a constant action changes nothing, so the held rollout is the unheld one sampled per period."""
    every_step, _ = record(episodes=2, period=1, duration=0.1)
    per_5, _ = record(episodes=2, period=5, duration=0.1)
    for name in ("zero", "constant"):
        for a, b in zip(every_step[name], per_5[name]):
            np.testing.assert_array_equal(a.rewards, b.rewards)
    # the random policy's held actions do differ
    assert not np.array_equal(every_step["random"][0].rewards, per_5["random"][0].rewards)


def test_held_calls_the_policy_once_per_period():
    calls = []
    policy = held(lambda obs: np.array([len(calls.append(obs) or calls)], float), 3)
    actions = [policy(np.zeros(1))[0] for _ in range(7)]
    assert actions == [1, 1, 1, 2, 2, 2, 3] and len(calls) == 3


def test_period_rewards_by_hand():
    r = np.arange(1.0, 7.0)
    np.testing.assert_array_equal(period_rewards(r, 3), [3.0, 6.0])
    np.testing.assert_array_equal(period_rewards(r, 3, "sum"), [6.0, 15.0])
    np.testing.assert_allclose(per_period_returns(_episodes(r), 0.5, 2), [2 + 0.5 * 4 + 0.25 * 6])


def test_j_is_monotone_and_linear_in_the_reward_scale():
    episodes = _episodes([0.2, 0.5, 0.9, 0.4], [0.7, 0.1])
    J = {c: shifted_returns(episodes, 0.99, scale=c) for c in (0.25, 0.5, 1.0, 2.0)}
    for lo, hi in ((0.25, 0.5), (0.5, 1.0), (1.0, 2.0)):
        assert np.all(J[lo] < J[hi])
    # linear up to rounding: scaling before or after the sum differs by a few ulps (measured < 1e-15 relative)
    np.testing.assert_allclose(J[2.0], 2.0 * J[1.0], rtol=1e-12)
    np.testing.assert_allclose(
        shifted_returns(episodes, 0.5, offset=1.0) - shifted_returns(episodes, 0.5), [1 + 0.5 + 0.25 + 0.125, 1.5]
    )


def test_algorithm_4_2_as_printed_runs_one_return_over_all_episodes():
    # [1, 1] then [2], gamma 0.5: 1 + 0.5 + 0.25 * 2, not the per-episode mean (1.5 + 2) / 2
    assert as_printed_return(_episodes([1, 1], [2]), 0.5) == pytest.approx(2.0)


def test_the_reference_start_keeps_the_zero_policy_at_minus_one():
    """At rest at (-1, 0) with alpha = 0 the point stays: r = exp(-2) at every step, in every episode."""
    recorded, _ = record(episodes=2, start="reference", duration=0.1)
    for e in recorded["zero"]:
        np.testing.assert_allclose(e.rewards, np.exp(-2.0), rtol=1e-9)


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda: held(lambda o: o, 0), "period must be an integer of at least 1, got 0"),
        (lambda: period_rewards(np.ones(4), -2), "period must be an integer of at least 1, got -2"),
        (lambda: period_rewards(np.ones(5), 2), "an episode of 5 steps is not a whole number of periods of 2"),
        (lambda: period_rewards(np.ones(4), 2, "mean"), "how must be 'end' or 'sum', got 'mean'"),
        (lambda: record(episodes=0, duration=0.1), "episodes must be an integer of at least 1, got 0"),
        (lambda: record(episodes=1, period=7, duration=0.1), "period 7 does not divide the horizon of 25 steps"),
        (lambda: record(episodes=1, start="left", duration=0.1), "start must be 'random' or 'reference', got 'left'"),
        (lambda: j_scale_rows(episodes=0), "episodes must be an integer of at least 1, got 0"),
        (lambda: j_scale_rows(episodes=1, periods=(0,)), "period must be an integer of at least 1, got 0"),
        (lambda: shifted_returns(_episodes([1.0]), 0.9, scale=float("nan")), "scale and offset must be finite"),
    ],
)
def test_bad_arguments_raise_naming_the_value(call, message):
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)")):
        call()


def test_the_out_file_keeps_its_text_around_the_measured_block(tmp_path):
    from trikaya_lite.experiment.j_scale import BEGIN, END, _write_block

    page = tmp_path / "page.md"
    page.write_text(f"intro\n{BEGIN}\nold table\n{END}\nconclusion\n")
    _write_block(page, "new table")
    assert page.read_text() == f"intro\n{BEGIN}\nnew table\n{END}\nconclusion\n"
    page.write_text("no markers")
    with pytest.raises(ValueError, match="lacks the markers"):
        _write_block(page, "x")
