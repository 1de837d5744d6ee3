"""The protocol's inference (experiment/stats.py, analysis.decide): each statistic against scipy on fixed inputs,
rliable's aggregates against rliable 1.2.0's numbers, and the coverage of the intervals on simulated normal data."""

import numpy as np
import pytest
from scipy import stats as sps

from trikaya_lite.experiment import analysis, stats
from trikaya_lite.experiment.protocol import load_protocol

D = np.array([1.0, 2.0, 3.0, 4.0, 6.0])


def test_t_test_is_scipys_one_sample_t():
    r = sps.ttest_1samp(D, 0.0)
    t = stats.t_test(D)
    assert t["p"] == pytest.approx(r.pvalue, rel=1e-12)
    assert t["ci"] == pytest.approx(tuple(r.confidence_interval(0.95)), rel=1e-12)
    # by hand: mean 3.2, sd 1.9235, t_{0.975, 4} = 2.7764
    assert t["ci"][0] == pytest.approx(3.2 - 2.776445 * 1.923538 / np.sqrt(5), abs=1e-5)
    assert stats.t_test([2.0, 2.0, 2.0])["ci"] == (2.0, 2.0) and stats.t_test([0.0, 0.0])["p"] == 1.0
    with pytest.raises(ValueError, match="at least 2"):
        stats.t_test([1.0])


def test_welch_and_permutation_two_sample():
    a, b = [1.0, 2.0, 3.0, 5.0], [4.0, 5.0, 7.0]
    r = sps.ttest_ind(a, b, equal_var=False)
    w = stats.welch_test(a, b)
    assert w["p"] == pytest.approx(r.pvalue) and w["ci"] == pytest.approx(tuple(r.confidence_interval(0.95)))
    # exact over the C(7, 4) = 35 relabellings; two-sided as scipy defines it: twice the smaller tail
    x = np.array(a + b)
    from itertools import combinations

    observed = np.mean(a) - np.mean(b)
    diffs = np.array([np.mean(x[list(i)]) - np.mean(np.delete(x, list(i))) for i in combinations(range(7), 4)])
    tails = min(np.mean(diffs >= observed - 1e-12), np.mean(diffs <= observed + 1e-12))
    assert stats.permutation_p(a, b) == pytest.approx(min(1.0, 2 * tails))


def test_sign_flip_p_is_exact_and_bounded_below_by_two_over_two_to_the_n():
    # every difference positive: only the all-plus and all-minus patterns are as extreme
    assert stats.sign_flip_p(D) == pytest.approx(2 / 32)
    signs = np.array(np.meshgrid(*[[-1, 1]] * 5)).reshape(5, -1).T
    d = np.array([1.0, -2.0, 3.0, 4.0, 0.5])
    extreme = np.abs((signs * d).mean(1)) >= abs(d.mean()) - 1e-12
    assert stats.sign_flip_p(d) == pytest.approx(extreme.mean())


def test_bca_is_scipys_bootstrap():
    x = np.arange(12.0) ** 1.5
    ci = sps.bootstrap((x,), np.mean, method="BCa", n_resamples=9999, rng=0).confidence_interval
    assert stats.bca_ci(x) == pytest.approx((ci.low, ci.high), rel=1e-9)
    assert stats.bca_ci([3.0, 3.0, 3.0]) == (3.0, 3.0)


def test_tost_and_noninferiority_are_shifted_one_sided_t_tests():
    d = np.array([0.1, -0.2, 0.3, 0.0, 0.1])
    t = stats.tost(d, 1.0)
    assert t["p_lower"] == pytest.approx(sps.ttest_1samp(d, -1.0, alternative="greater").pvalue)
    assert t["p_upper"] == pytest.approx(sps.ttest_1samp(d, 1.0, alternative="less").pvalue)
    assert t["p"] < 0.05 and -1.0 < t["ci"][0] < t["ci"][1] < 1.0  # equivalence <=> the 90 % CI inside
    wide = stats.tost(d * 20, 1.0)
    assert wide["p"] > 0.05 and (wide["ci"][0] < -1.0 or wide["ci"][1] > 1.0)
    assert stats.noninferiority_p(d, 1.0) == pytest.approx(t["p_upper"])
    with pytest.raises(ValueError, match="margin"):
        stats.tost(d, 0.0)


def test_holm_step_down():
    p = [0.01, 0.04, 0.03, 0.5]
    # sorted 0.01, 0.03, 0.04, 0.5 times 4, 3, 2, 1 = 0.04, 0.09, 0.08 -> monotone 0.09, 0.5
    assert stats.holm(p).tolist() == pytest.approx([0.04, 0.09, 0.09, 0.5])
    assert stats.holm([0.5, 0.9]).tolist() == [1.0, 1.0]  # 2 x 0.5, then monotone
    with pytest.raises(ValueError, match="p-values"):
        stats.holm([0.1, 1.5])


def test_power_and_sample_size_against_textbook_values():
    # paired t, d = 1 (effect = sd), alpha .05 two-sided, 80 %: 10 pairs (Cohen 1988; G*Power 3)
    assert stats.seeds_needed(1.0, 1.0) == 10
    assert stats.seeds_needed(0.5, 1.0) == 34
    assert stats.t_power(1.0, 1.0, 10) == pytest.approx(0.8031, abs=2e-3)
    # power is exact: a simulation of the paired t test at n = 6, d = 1
    x = np.random.default_rng(3).normal(1.0, 1.0, (20_000, 6))
    simulated = np.mean(sps.ttest_1samp(x, 0.0, axis=1).pvalue < 0.05)
    assert stats.t_power(1.0, 1.0, 6) == pytest.approx(simulated, abs=0.012)
    # the minimum detectable effect inverts the power
    mde = stats.min_detectable_effect(10, 1.0)
    assert stats.t_power(mde, 1.0, 10) == pytest.approx(0.8, abs=1e-6)
    assert stats.seeds_needed(0.0, 1.0) is None or stats.seeds_needed(0.0, 1.0, n_max=50) is None
    # TOST at truth 0 and margin = sd: simulated power vs the bound
    y = np.random.default_rng(4).normal(0.0, 1.0, (20_000, 20))
    ok = (
        np.maximum(
            sps.ttest_1samp(y, -1.0, axis=1, alternative="greater").pvalue,
            sps.ttest_1samp(y, 1.0, axis=1, alternative="less").pvalue,
        )
        < 0.05
    )
    assert stats.t_power(0.0, 1.0, 20, kind="parity", margin=1.0) == pytest.approx(ok.mean(), abs=0.02)


def test_sd_upper_bound_is_the_chi_square_bound_and_covers():
    assert stats.sd_upper_bound(1.0, 5) == pytest.approx(np.sqrt(4 / sps.chi2.ppf(0.05, 4)))
    x = np.random.default_rng(5).normal(0.0, 2.0, (20_000, 5))
    bounds = np.array([stats.sd_upper_bound(s, 5) for s in x.std(axis=1, ddof=1)])
    assert np.mean(bounds >= 2.0) == pytest.approx(0.95, abs=0.01)


@pytest.mark.parametrize("n", [5, 20])
def test_the_t_interval_covers_at_its_nominal_rate(n):
    assert stats.interval_coverage("t", n, trials=4000) == pytest.approx(0.95, abs=0.02)


def test_the_bootstraps_fall_short_at_few_seeds_which_is_why_t_decides():
    """Measured: percentile 0.83 at n = 5; BCa 0.84 at n = 5 and 0.92 at n = 20 (4,000 normal samples each)."""
    assert stats.interval_coverage("percentile", 5, trials=2000) < 0.90
    bca = stats.interval_coverage("bca", 20, trials=2000)
    assert 0.85 < bca < 0.95 - 0.02


# rliable 1.2.0 (pip install rliable in a scratch venv; its metrics module) on these scores:
#   metrics.aggregate_iqm(X) = 0.5333333333333333, metrics.probability_of_improvement(X, Y) = 0.5466666666666667;
#   library.run_score_deviation(X, tau) = np.mean(X > tau) (the library module does not import with arch 7.2).
X = np.array([[0.1, 0.9, 0.4], [0.5, 0.2, 1.3], [0.8, 0.7, -0.1], [0.3, 1.1, 0.6], [0.0, 0.4, 0.9]])  # runs x tasks
Y = X[::-1] * 0.8 + 0.05


def test_aggregates_match_rliable():
    iqm, lo, hi = stats.aggregate_iqm(X.T)
    assert iqm == pytest.approx(0.5333333333333333) and lo < iqm < hi
    assert stats.probability_of_improvement(X.T, Y.T) == pytest.approx(0.5466666666666667)
    taus = [0.0, 0.25, 0.5, 1.0]
    assert stats.performance_profile(X.T, taus) == pytest.approx([np.mean(X > t) for t in taus])
    assert stats.normalise([2.0, 7.0], zero=2.0, scripted=12.0).tolist() == [0.0, 0.5]
    with pytest.raises(ValueError, match="distinct"):
        stats.normalise([1.0], 3.0, 3.0)


def test_stratified_bootstrap_resamples_within_tasks():
    # two tasks whose runs never mix: a task of constants keeps its value in every resample
    tasks = [np.zeros(4), np.ones(4)]
    iqm, lo, hi = stats.aggregate_iqm(tasks)
    assert (iqm, lo, hi) == (0.5, 0.5, 0.5)


# ---------------------------------------------------------------------- the protocol's verdicts
P = load_protocol()
CLAIMS = P.claims
REFERENCE = {"zero": {"J": 0.0}, "tracker": {"J": 10.0}}  # margin 10 % of 10 = 1


def test_decide_greater_uses_the_t_test_and_flags_the_thesis_sized_effect():
    a, b = [5.0, 6.0, 7.5, 8.0, 9.5], [4.0, 5.5, 6.0, 7.5, 8.0]
    d = analysis.decide(a, b, CLAIMS["ticket_beats_short"], "circular_track", P, thesis_delta=3.2)
    assert d["p"] == pytest.approx(sps.ttest_rel(a, b).pvalue) and d["p_exact"] == pytest.approx(2 / 32)
    assert d["ci95"][1] < 3.2 and d["thesis_excluded"]
    [v] = analysis.decide_family([d], P)
    assert v["verdict"] == "reproduced" and v["exact_agrees"] is False  # t decides; the exact p cannot at n = 5


def test_decide_parity_is_tost_against_ten_percent_of_the_task_range():
    claim = CLAIMS["ticket_on_par_with_full"]
    close = analysis.decide(
        [5.0, 6.1, 7.0, 8.05, 9.0], [5.1, 6.0, 7.0, 8.0, 9.1], claim, "circular_track", P, reference=REFERENCE
    )
    assert close["margin"] == pytest.approx(1.0)
    far = analysis.decide(
        [8.0, 9.1, 10.0, 11.05, 12.0], [5.1, 6.0, 7.0, 8.0, 9.1], claim, "circular_track", P, reference=REFERENCE
    )
    noisy = analysis.decide(
        [5.0, 9.0, 3.0, 8.0, 6.0], [6.0, 5.0, 7.0, 4.0, 9.0], claim, "circular_track", P, reference=REFERENCE
    )
    verdicts = [v["verdict"] for v in analysis.decide_family([close, far, noisy], P)]
    assert verdicts == ["equivalent", "not equivalent", "undecided"]


def test_holm_within_the_family_can_undo_a_single_significant_claim():
    claim = CLAIMS["ticket_beats_short"]
    b = np.linspace(10.0, 20.0, 8)
    barely = analysis.decide(b + [0.5, 1.5, -0.4, 1.8, 0.9, 1.1, -0.6, 1.2], b, claim, "planar_hit", P)
    assert barely["p"] == pytest.approx(0.0437, abs=1e-4)
    noise = [
        analysis.decide(b + np.roll([1.0, -1.0, 0.5, -0.5, 0.2, -0.3, 0.1, 0.0], k), b, claim, "planar_hit", P)
        for k in range(5)
    ]
    family = analysis.decide_family([barely, *noise], P)
    assert family[0]["p_adjusted"] > barely["p"]
    assert analysis.decide_family([barely], P)[0]["verdict"] == "reproduced"
    assert family[0]["p_adjusted"] == pytest.approx(6 * barely["p"]) and family[0]["verdict"] == "inconclusive"


def test_decide_below_min_seeds_gives_no_verdict():
    d = analysis.decide([1.0, 2.0], [0.0, 0.5], CLAIMS["ticket_beats_short"], "planar_hit", P)
    assert analysis.decide_family([d], P)[0]["verdict"] == "too few seeds (2)"


def test_noninferiority_of_c_max():
    claim = CLAIMS["ticket_c_max_not_above_full"]
    full = np.array([0.010, 0.012, 0.011, 0.013, 0.009])
    below = analysis.decide(full - 0.002, full, claim, "planar_hit", P)
    above = analysis.decide(full + np.array([0.03, 0.031, 0.029, 0.032, 0.03]), full, claim, "planar_hit", P)
    assert [v["verdict"] for v in analysis.decide_family([below, above], P)] == ["not above", "above"]


def test_last_k_mean_is_the_mean_of_the_last_trained_evaluations():
    rows = [{"epoch": e, "J": float(e * e)} for e in range(8)]  # epoch 0 is the untrained evaluation
    assert analysis.last_k_mean(rows, "J", 3) == pytest.approx(np.mean([25, 36, 49]))
    assert analysis.last_k_mean(rows[:3], "J", 5) == pytest.approx(np.mean([1, 4]))  # fewer epochs than k
    with pytest.raises(ValueError, match="trained epoch"):
        analysis.last_k_mean(rows[:1], "J", 3)


def test_aggregates_normalise_each_task_by_its_own_reference_policies():
    import matplotlib

    matplotlib.use("Agg")
    from trikaya_lite.experiment import aggregates

    cells = {
        "circular_track": {
            "reference": {"zero": {"J": 40.0}, "tracker": {"J": 60.0}},
            "full": {"score_J": [60.0, 50.0, 55.0]},
            "ticket": {"score_J": [50.0, 45.0, 60.0]},
            "random_short": {"score_J": [40.0, 42.0, 44.0]},
        },
        "planar_hit": {
            "reference": {"zero": {"J": 0.0}, "striker": {"J": 80.0}},
            "full": {"score_J": [40.0, 80.0, 20.0]},
            "ticket": {"score_J": [60.0, 20.0, 40.0]},
            "random_short": {"score_J": [0.0, 8.0, 16.0]},
        },
    }
    scores = aggregates.normalised_scores(cells, protocol=P)
    assert scores["full"]["circular_track"].tolist() == [1.0, 0.5, 0.75]
    assert scores["ticket"]["planar_hit"].tolist() == [0.75, 0.25, 0.5]
    s = aggregates.summary(cells, protocol=P)
    assert s["iqm"]["random_short"][0] == pytest.approx(stats.aggregate_iqm([[0, 0.1, 0.2], [0, 0.1, 0.2]])[0])
    assert s["poi"][("ticket", "random_short")] == pytest.approx(1.0)
    table = "\n".join(aggregates.aggregate_table(cells, protocol=P))
    assert "| Random Short | 0.10 [" in table and "P(Ticket (LTH) > Random Short) = 1.00" in table
    fig = aggregates.plot_aggregates(cells, protocol=P)
    assert len(fig.axes) == 3
    no_reference = {**cells, "planar_defend": {**cells["planar_hit"], "reference": {}}}
    assert "Left out (no reference policies to normalise by): planar_defend" in "\n".join(
        aggregates.aggregate_table(no_reference, protocol=P)
    )
