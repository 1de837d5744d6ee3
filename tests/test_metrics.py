"""Metrics J, R, C_avg, C_max, C_q_dot_max (Algorithm 4.2, Section 5.1.3)."""

import numpy as np
import pytest

from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from trikaya_lite import metrics
from trikaya_lite.fast import violations as compiled
from trikaya_lite.metrics import EpisodeRecord, compute_metrics, episode_returns

# the numpy reference and its compiled twin (trikaya_lite.fast.violations): both held to the same definitions
VIOLATIONS = pytest.mark.parametrize("impl", [metrics, compiled], ids=["numpy", "compiled"])


def test_returns_restart_at_every_episode_end():
    """Two episodes [1, 1, 1] and [2, 2] with gamma 0.5: J = 1.75 and 3 (not one summed episode)."""
    rewards = [1, 1, 1, 2, 2]
    ends = [False, False, True, False, True]
    np.testing.assert_allclose(episode_returns(rewards, ends, 0.5), [1.75, 3.0])
    np.testing.assert_allclose(episode_returns(rewards, ends, 1.0), [3.0, 4.0])


def test_an_unfinished_last_episode_still_counts_and_empty_gives_zero():
    np.testing.assert_allclose(episode_returns([1, 1, 4], [True, False, False], 0.5), [1.0, 3.0])
    np.testing.assert_allclose(episode_returns([], [], 0.9), [0.0])


@pytest.mark.parametrize(
    "args, message",
    [
        (([1, 2], [True], 0.9), "must be 1-D of equal length"),
        (([1], [True], 1.5), r"gamma must lie in \[0, 1\]"),
    ],
)
def test_bad_inputs_raise(args, message):
    with pytest.raises(ValueError, match=message):
        episode_returns(*args)


def test_compute_metrics_on_a_hand_made_dataset():
    episodes = [
        EpisodeRecord(np.array([1.0, 1.0]), np.array([0.1, -0.2]), np.array([-0.5, 0.3])),
        EpisodeRecord(np.array([2.0]), np.array([0.4]), np.array([-1.0])),
    ]
    m = compute_metrics(episodes, gamma=0.5)
    assert m.J == pytest.approx((1.5 + 2.0) / 2)
    assert m.R == pytest.approx((2.0 + 2.0) / 2)
    assert m.C_avg == pytest.approx((0.1 - 0.2 + 0.4) / 3)  # mean over all steps, as the reference
    assert m.C_max == pytest.approx(0.4)
    assert m.C_dq_max == pytest.approx(0.3)
    np.testing.assert_allclose(m.per_episode["C_max"], [0.1, 0.4])
    np.testing.assert_array_equal(m.per_episode["length"], [2, 1])
    assert set(m.summary()) == {"J", "R", "C_avg", "C_max", "C_dq_max"}


def test_compute_metrics_needs_episodes():
    with pytest.raises(ValueError, match="at least one episode"):
        compute_metrics([], 0.99)


def test_outcome_means_give_rates_skip_undefined_values_and_keys_some_episode_lacks():
    from trikaya_lite.metrics import EpisodeRecord, outcome_means

    step = dict(rewards=np.ones(2), c=np.zeros(2), c_dq=np.zeros(2))
    episodes = [
        EpisodeRecord(**step, outcome={"hit": 1.0, "goal": True, "time_to_hit": 0.5, "only_here": 1.0, "name": "a"}),
        EpisodeRecord(**step, outcome={"hit": 0.0, "goal": False, "time_to_hit": float("nan"), "name": "b"}),
        EpisodeRecord(**step, outcome={"hit": 1.0, "goal": False, "time_to_hit": 1.5, "name": "c"}),
    ]
    means = outcome_means(episodes)
    assert means == {"hit": pytest.approx(2 / 3), "goal": pytest.approx(1 / 3), "time_to_hit": 1.0}
    assert compute_metrics(episodes, 0.99).outcomes == means
    never = [EpisodeRecord(**step, outcome={"time_to_hit": float("nan")})]
    assert outcome_means(never) == {} and outcome_means([]) == {}


def _numpy_violations(f, g, dq, v_max):
    """The definitions written out with Python's max over numpy reductions, an independent third form."""
    c = max(np.abs(f).max(initial=-np.inf), g.max(initial=-np.inf))
    return float(c), float((np.abs(dq) - v_max).max())


finite = st.floats(-1e6, 1e6, allow_nan=False)


@VIOLATIONS
@settings(max_examples=200, deadline=None)
@given(
    arrays(np.float64, st.integers(0, 2), elements=finite),
    arrays(np.float64, st.integers(0, 12), elements=finite),
    arrays(np.float64, 7, elements=finite),
    arrays(np.float64, 7, elements=st.floats(0.1, 10)),
)
def test_step_violations_equal_the_numpy_reductions_bit_for_bit(impl, f, g, dq, v_max):
    """max, abs and a subtraction are exact: the compiled loop must give numpy's values, not approximately."""
    step_violations, step_violations_rows = impl.step_violations, impl.step_violations_rows
    c, c_dq = step_violations(f, g, dq, v_max)
    got, expected = np.array([c, c_dq]), np.array(_numpy_violations(f, g, dq, v_max))
    same_bits = got.view(np.int64) == expected.view(np.int64)
    assert (same_bits | ((got == 0.0) & (expected == 0.0))).all(), (
        got,
        expected,
    )  # a max of +0.0 and -0.0 may pick either
    rows = step_violations_rows(np.stack([f, f]), np.stack([g, -g]), np.stack([dq, dq]), v_max)
    assert rows[0][0] == c and rows[1].tolist() == [c_dq, c_dq]
    assert rows[0][1] == _numpy_violations(f, -g, dq, v_max)[0]


@VIOLATIONS
@pytest.mark.parametrize("where", ["f", "g", "dq"])
def test_a_nan_anywhere_makes_the_violation_nan_as_numpy_max_does(impl, where):
    """Python's max and C's fmax would drop a NaN and report a diverged state as feasible."""
    f, g, dq, v_max = np.array([0.1]), np.array([-0.5, 0.2, -0.1]), np.array([0.3, -2.0]), np.ones(2)
    {"f": f, "g": g, "dq": dq}[where][-1] = np.nan
    c, c_dq = impl.step_violations(f, g, dq, v_max)
    assert np.isnan(c) == (where != "dq") and np.isnan(c_dq) == (where == "dq")


@VIOLATIONS
def test_no_constraints_of_a_kind_gives_minus_infinity(impl):
    assert impl.step_violations(np.zeros(0), np.zeros(0), np.zeros(1), np.ones(1))[0] == -np.inf
    assert impl.step_violations(np.zeros(0), np.array([-0.3]), np.zeros(1), np.ones(1)) == (-0.3, -1.0)


def test_the_reference_env_and_the_fast_env_report_the_same_violations():
    """tasks.make uses the numpy reference, trikaya_lite.make the compiled twin: the same info, bit for bit."""
    from trikaya_lite import make, tasks

    reference = tasks.make("planar_hit", controller_class=make("planar_hit").controller.__class__, seed=2)
    fast = make("planar_hit", seed=2)
    assert reference._violations is metrics.step_violations and fast._violations is compiled.step_violations
    for action in np.random.default_rng(0).uniform(-1, 1, (40,) + fast.action_space.shape):
        a, b = reference.step(action)[4], fast.step(action)[4]
        assert (a["c"], a["c_dq"]) == (b["c"], b["c_dq"])
