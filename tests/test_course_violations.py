"""course.violations: the measurement notebook 08 uses to explain where a trained agent leaves the manifold."""

from __future__ import annotations

import numpy as np
import pytest

from trikaya_lite import make, pretrained
from trikaya_lite.course import violations


class Counting:
    """A policy that counts its calls and returns a fixed action."""

    def __init__(self, value: float, dim: int = 5):
        self.calls, self.value, self.dim = 0, value, dim

    def __call__(self, obs):
        self.calls += 1
        return np.full(self.dim, self.value)


@pytest.mark.parametrize("hold, asked", [(1, 10), (5, 2), (3, 4)])
def test_the_policy_is_asked_once_per_hold(hold, asked):
    policy = Counting(0.3)
    trace = violations.violation_trace(make("iiwa_hit"), policy, seed=0, hold=hold, max_steps=10)
    assert policy.calls == trace["decisions"] == asked
    assert trace["g"].shape == (11, 11) and len(trace["saturated"]) == len(trace["truncated"]) == 10


def test_saturation_and_truncation_are_seen_when_they_happen_and_only_then():
    still = violations.violation_trace(make("iiwa_hit"), Counting(0.0), seed=0, max_steps=8)
    assert not still["saturated"].any()
    env = make("iiwa_hit")
    env.unwrapped.controller.v_max = env.unwrapped.controller.v_max * 1e3
    free = violations.violation_trace(env, Counting(1.0), seed=0, max_steps=8)
    assert free["saturated"].all() and not free["truncated"].any()
    env = make("iiwa_hit")
    env.unwrapped.controller.v_max = env.unwrapped.controller.v_max * 1e-3  # every joint at its speed limit
    tight = violations.violation_trace(env, Counting(1.0), seed=0, max_steps=8)
    assert tight["truncated"].all()


def test_bad_arguments_are_named():
    with pytest.raises(ValueError, match="hold"):
        violations.violation_trace(make("iiwa_hit"), Counting(0.0), hold=0)
    with pytest.raises(ValueError, match="csm=True"):
        violations.violation_trace(make("iiwa_hit", csm=False), Counting(0.0, 6))
    with pytest.raises(ValueError, match="faster=3"):
        violations.violation_causes(Counting(0.0), faster=3, seeds=(0,), max_steps=2)
    with pytest.raises(ValueError, match="seeds"):
        violations.violation_causes(Counting(0.0), seeds=(), max_steps=2)


def test_every_variant_runs_the_same_start_states_and_the_figure_draws_them():
    result = violations.violation_causes(Counting(0.5), seeds=(0, 1), max_steps=4)
    assert set(result["summary"]) == set(violations.VARIANTS)
    for per_seed in result["traces"].values():
        assert sorted(per_seed) == [0, 1]
    starts = {name: per_seed[1]["g"][0] for name, per_seed in result["traces"].items()}
    np.testing.assert_allclose(starts["once per period"], starts["ATACOM faster"])  # the same start state
    faster = result["traces"]["ATACOM faster"][0]
    assert len(faster["saturated"]) == 4 * result["faster"] and faster["decisions"] == 4
    fig = violations.plot_violation_causes(result, seed=1)
    assert len(fig.axes) == 2
    with pytest.raises(ValueError, match="seed 7"):
        violations.plot_violation_causes(result, seed=7)


def test_the_shipped_iiwa_agent_stays_closer_to_the_manifold_when_atacom_runs_faster():
    """The finding notebook 08 shows, on one start state: the same decisions, re-projected 5x per period."""
    result = violations.violation_causes(pretrained.load_agent("iiwa_hit", "full"), seeds=(0,))
    trained, faster = result["summary"]["once per period"][0], result["summary"]["ATACOM faster"][0]
    assert faster["max_g"] < trained["max_g"]


def _result(trained, faster, free):
    summary = {
        name: {s: {"max_g": g, "worst": "elbow_z", "saturated": 0.5, "truncated": 0.25} for s, g in enumerate(v)}
        for name, v in (("once per period", trained), ("ATACOM faster", faster), ("no velocity truncation", free))
    }
    return {"summary": summary, "dt": 0.02, "atacom_dt": 0.004, "faster": 5}


@pytest.mark.parametrize(
    "trained, faster, free, says",
    [
        ([0.05, 0.02], [-0.01, -0.01], [0.01, 0.03], ["violate nothing", "lower in 1 of 2", "in some episodes"]),
        ([0.05, 0.02], [0.01, -0.01], [0.06, 0.03], ["some of the violations", "lower in 0 of 2", "not what drives"]),
        ([0.05, 0.02], [0.06, 0.03], [0.01, 0.01], ["does not remove", "lower in 2 of 2", "adds to it."]),
        ([-0.05, -0.02], [-0.06, -0.03], [-0.01, -0.01], ["violates nothing"]),
    ],
)
def test_the_sentences_follow_the_numbers(trained, faster, free, says):
    text = violations.describe_causes(_result(trained, faster, free))
    for phrase in says:
        assert phrase in text, (phrase, text)
    assert "50 %" in text and "25 %" in text
