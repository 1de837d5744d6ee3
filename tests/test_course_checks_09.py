"""The graders of practice 09: each accepts the solution (and other correct answers), rejects the stub and every
mutant with the hint that names the mistake, and checks what it says it checks."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from course_notebooks import ROOT, exercises_of, namespace_of
from mutants import m09_controlled_comparison as m09
from trikaya_lite.course import checks
from trikaya_lite.experiment import stats

SOLUTION = ROOT / "solutions" / "09_does_the_manifold_make_tickets.ipynb"
EXERCISE = ROOT / "exercises" / "09_does_the_manifold_make_tickets.ipynb"
CHECKERS_09 = ("check_design_comparison", "check_paired_differences", "check_bootstrap_ci", "check_paired_t_power")


@pytest.fixture(scope="module")
def solution():
    return namespace_of(SOLUTION)


def test_the_practice_notebook_grades_with_the_four_checkers_in_order():
    assert [checker for checker, _, _ in exercises_of(SOLUTION)] == list(CHECKERS_09)
    assert [checker for checker, _, _ in exercises_of(EXERCISE)] == list(CHECKERS_09)


@pytest.mark.parametrize(
    "checker, function",
    [
        ("check_design_comparison", "design_comparison"),
        ("check_paired_differences", "paired_differences"),
        ("check_bootstrap_ci", "bootstrap_ci"),
        ("check_paired_t_power", "paired_t_power"),
    ],
)
def test_each_checker_accepts_the_solution(solution, checker, function, capsys):
    getattr(checks, checker)(solution[function])
    assert "passed" in capsys.readouterr().out


def test_the_solution_ran_a_paired_design_with_its_own_functions(solution):
    finals = solution["finals"]
    assert set(finals) == {"A", "B"} and sorted(finals["A"]) == sorted(finals["B"]) == solution["SEEDS"]
    d = solution["paired_differences"](finals["A"], finals["B"])
    np.testing.assert_allclose(d, [finals["B"][s] - finals["A"][s] for s in solution["SEEDS"]])


# ---------------------------------------------------------------------------------- mutants, with the right hint
HINTS = [
    (m09.design_fresh_seeds_for_b, "the two arms must run the same seeds"),
    (m09.design_eval_seed_per_arm, "same start states"),
    (m09.design_csm_with_table_5_4_sizes, "that is how Table 5.4 compares CSM on and off"),
    (m09.design_changes_the_shared_config, "expected base to stay as it was"),
    (m09.design_one_seed_per_arm, "one run per seed"),
    (m09.differences_by_position, "pair the values by seed"),
    (m09.differences_a_minus_b, "that is A - B"),
    (m09.differences_of_common_seeds, "expected a ValueError"),
    (m09.differences_in_insertion_order, "not in increasing seed order"),
    (m09.differences_mean_only, "one difference per seed"),
    (m09.ci_normal_approximation, "normal approximation"),
    (m09.ci_one_sided_percentiles, "on each side"),
    (m09.ci_without_replacement, "resample with replacement"),
    (m09.ci_legacy_random, "comes from other draws"),
    (m09.ci_of_the_data, "percentiles of the differences themselves"),
    (m09.power_normal_approximation, "normal approximation"),
    (m09.power_one_sided_critical_value, "the test is two-sided"),
    (m09.power_noncentrality_without_n, "the noncentrality grows with the seeds"),
    (m09.power_upper_tail_only, "add the other tail"),
]


@pytest.mark.parametrize("mutant, hint", HINTS, ids=[m.__name__ for m, _ in HINTS])
def test_each_mutant_gets_the_hint_for_its_mistake(mutant, hint):
    checker = next(name for name, found in m09.MUTANTS.items() if mutant in found)
    with pytest.raises(AssertionError) as failure:
        checks.CHECKERS[checker](mutant)
    assert hint in str(failure.value)


def test_every_mutant_of_09_has_a_hint_test():
    tested = {m.__name__ for m, _ in HINTS}
    assert tested == {m.__name__ for found in m09.MUTANTS.values() for m in found}
    assert set(m09.MUTANTS) == set(CHECKERS_09)


# ---------------------------------------------------------------------------------- other correct answers pass
def test_a_design_built_field_by_field_passes(capsys):
    def by_hand(base, factor, value_a, value_b, seeds):
        from trikaya_lite.experiment import RunSpec

        arms = []
        for value in (value_a, value_b):
            config = replace(base.config, **({} if factor in ("task", "backend", "csm") else {factor: value}))
            fields = {"task": base.task, "backend": base.backend, "csm": base.csm}
            fields.update({factor: value} if factor in fields else {})
            arms.append(
                [RunSpec(config, seed=s, eval_seed=base.eval_seed, algo=base.algo, **fields) for s in sorted(seeds)]
            )
        return tuple(arms)

    checks.check_design_comparison(by_hand)
    assert "passed" in capsys.readouterr().out


def test_a_bootstrap_with_generator_choice_passes(capsys):
    """Generator.choice with replacement draws the same indices as Generator.integers: also right."""

    def with_choice(differences, n_boot, confidence, seed):
        means = np.random.default_rng(seed).choice(np.asarray(differences), size=(n_boot, len(differences))).mean(1)
        return tuple(np.quantile(means, [(1 - confidence) / 2, (1 + confidence) / 2]))

    checks.check_bootstrap_ci(with_choice)
    assert "passed" in capsys.readouterr().out


def test_paired_differences_may_come_back_as_a_list(capsys):
    def as_list(final_a, final_b):
        if final_a.keys() != final_b.keys():
            raise ValueError("unpaired")
        return [final_b[s] - final_a[s] for s in sorted(final_a)]

    checks.check_paired_differences(as_list)
    assert "passed" in capsys.readouterr().out


# ---------------------------------------------------------------------------------- what the checkers check
def test_the_bootstrap_reference_is_the_specified_procedure():
    """The grader's reference (stats.bootstrap_ci) is exactly the procedure the exercise prescribes."""
    d = np.array([2.0, -1.0, 0.5, 3.0])
    rows = np.random.default_rng(4).integers(0, 4, size=(3000, 4))
    expected = np.percentile(d[rows].mean(axis=1), [5.0, 95.0])
    assert stats.bootstrap_ci(d, np.mean, 0.9, 3000, 4) == pytest.approx(tuple(expected), abs=1e-12)


def test_the_design_checker_catches_an_arm_without_runs():
    with pytest.raises(AssertionError, match="expected arm A as a list of RunSpec"):
        checks.check_design_comparison(lambda base, factor, value_a, value_b, seeds: ([], []))
    with pytest.raises(AssertionError, match=r"expected a pair \(arm_a, arm_b\)"):
        checks.check_design_comparison(lambda base, factor, value_a, value_b, seeds: base)


def test_a_paired_differences_that_raises_the_wrong_error_is_told_so():
    def key_error(final_a, final_b):
        return np.array([final_b[s] - final_a[s] for s in sorted(final_a)])

    with pytest.raises(AssertionError, match="expected a ValueError naming the seeds that differ, got KeyError"):
        checks.check_paired_differences(key_error)


def test_the_checkers_keep_the_inputs_of_the_last_failure():
    with pytest.raises(AssertionError):
        checks.check_bootstrap_ci(m09.ci_of_the_data)
    assert checks.last_failure["function"] == "bootstrap_ci"
    assert set(checks.last_failure["args"]) == {"differences", "n_boot", "confidence", "seed"}


def test_a_power_by_monte_carlo_is_not_mistaken_for_a_right_answer():
    """A simulated power is close but not within the checker's 1e-6: the exercise asks for the exact formula."""

    def simulated(effect, sd, n, alpha):
        from scipy import stats as sps

        d = np.random.default_rng(0).normal(effect, sd, size=(4000, n))
        t = d.mean(1) / (d.std(1, ddof=1) / np.sqrt(n))
        return float(np.mean(np.abs(t) > sps.t.ppf(1 - alpha / 2, n - 1)))

    with pytest.raises(AssertionError):
        checks.check_paired_t_power(simulated)


def test_the_power_reference_is_the_noncentral_t_and_matches_a_simulation():
    """The grader's reference (stats.t_power) against 20,000 simulated paired experiments: within 0.01."""
    from scipy import stats as sps

    effect, sd, n, alpha = 31.0, 27.7, 5, 0.05
    d = np.random.default_rng(1).normal(effect, sd, size=(20_000, n))
    t = d.mean(1) / (d.std(1, ddof=1) / np.sqrt(n))
    simulated = np.mean(np.abs(t) > sps.t.ppf(1 - alpha / 2, n - 1))
    assert stats.t_power(effect, sd, n, alpha, "greater") == pytest.approx(simulated, abs=0.01)
