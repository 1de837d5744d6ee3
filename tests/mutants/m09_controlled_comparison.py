"""Mutants of practice 09: the controlled design, the paired differences, the bootstrap CI, the t test's power."""

import copy
from dataclasses import replace

import numpy as np

_RUN_FACTORS = ("task", "backend", "csm")


def _with(spec, factor, value):
    if factor in _RUN_FACTORS:
        return replace(spec, **{factor: value})
    return replace(spec, config=replace(spec.config, **{factor: value}))


# ---------------------------------------------------------------------- the design
def design_fresh_seeds_for_b(base, factor, value_a, value_b, seeds):
    """Gives arm B its own seeds "so the two samples are independent": the runs are no longer paired."""
    arm_a = [replace(_with(base, factor, value_a), seed=s) for s in seeds]
    arm_b = [replace(_with(base, factor, value_b), seed=s + 100) for s in seeds]
    return arm_a, arm_b


def design_eval_seed_per_arm(base, factor, value_a, value_b, seeds):
    """Evaluates arm B on other start states (a new eval_seed per arm)."""
    arms = []
    for index, value in enumerate((value_a, value_b)):
        spec = replace(_with(base, factor, value), eval_seed=base.eval_seed + index)
        arms.append([replace(spec, seed=s) for s in seeds])
    return tuple(arms)


def design_csm_with_table_5_4_sizes(base, factor, value_a, value_b, seeds):
    """Switches the CSM off the way Table 5.4 does, with a [200, 200] network: two factors at once."""
    arms = []
    for value in (value_a, value_b):
        spec = _with(base, factor, value)
        if factor == "csm" and value is False:
            spec = _with(spec, "hidden", (200, 200))
        arms.append([replace(spec, seed=s) for s in seeds])
    return tuple(arms)


def design_changes_the_shared_config(base, factor, value_a, value_b, seeds):
    """Sets the factor on a shallow copy: both arms (and base) share one config, which ends with value_b."""
    arms = []
    for value in (value_a, value_b):
        spec = copy.copy(base)
        if factor in _RUN_FACTORS:
            setattr(spec, factor, value)
        else:
            setattr(spec.config, factor, value)
        arms.append([replace(spec, seed=s) for s in seeds])
    return tuple(arms)


def design_one_seed_per_arm(base, factor, value_a, value_b, seeds):
    """Runs only the first seed in each arm."""
    return [replace(_with(base, factor, value_a), seed=seeds[0])], [
        replace(_with(base, factor, value_b), seed=seeds[0])
    ]


# ---------------------------------------------------------------------- the paired differences
def differences_by_position(final_a, final_b):
    """Pairs the values by their position in the dictionaries, not by seed."""
    return np.array(list(final_b.values())) - np.array(list(final_a.values()))


def differences_a_minus_b(final_a, final_b):
    """A - B instead of B - A."""
    return np.array([final_a[s] - final_b[s] for s in sorted(final_a)])


def differences_of_common_seeds(final_a, final_b):
    """Silently keeps the seeds both arms ran instead of refusing an unpaired design."""
    return np.array([final_b[s] - final_a[s] for s in sorted(set(final_a) & set(final_b))])


def differences_in_insertion_order(final_a, final_b):
    """Pairs by seed, but in final_a's order instead of increasing seed order."""
    return np.array([final_b[s] - final_a[s] for s in final_a])


def differences_mean_only(final_a, final_b):
    """Returns the mean difference instead of one difference per seed."""
    if set(final_a) != set(final_b):
        raise ValueError("different seeds")
    return float(np.mean([final_b[s] - final_a[s] for s in final_a]))


# ---------------------------------------------------------------------- the bootstrap CI
def _means(differences, n_boot, seed):
    d = np.asarray(differences, dtype=float)
    return d[np.random.default_rng(seed).integers(0, d.size, size=(n_boot, d.size))].mean(axis=1)


def ci_normal_approximation(differences, n_boot, confidence, seed):
    """mean +- 1.96 std of the bootstrap means, whatever the confidence."""
    means = _means(differences, n_boot, seed)
    return means.mean() - 1.96 * means.std(), means.mean() + 1.96 * means.std()


def ci_one_sided_percentiles(differences, n_boot, confidence, seed):
    """Takes the (1 - confidence) and confidence percentiles: a narrower, 90 % interval for 95 %."""
    return tuple(np.percentile(_means(differences, n_boot, seed), [100 * (1 - confidence), 100 * confidence]))


def ci_without_replacement(differences, n_boot, confidence, seed):
    """Resamples by permutation: every resample has the same mean."""
    d = np.asarray(differences, dtype=float)
    rng = np.random.default_rng(seed)
    means = np.array([rng.permutation(d).mean() for _ in range(n_boot)])
    tail = 100 * (1 - confidence) / 2
    return tuple(np.percentile(means, [tail, 100 - tail]))


def ci_legacy_random(differences, n_boot, confidence, seed):
    """The right method with numpy's legacy global generator: other draws."""
    d = np.asarray(differences, dtype=float)
    np.random.seed(seed)
    means = d[np.random.randint(0, d.size, size=(n_boot, d.size))].mean(axis=1)
    tail = 100 * (1 - confidence) / 2
    return tuple(np.percentile(means, [tail, 100 - tail]))


def ci_of_the_data(differences, n_boot, confidence, seed):
    """Percentiles of the differences themselves, no resampling."""
    tail = 100 * (1 - confidence) / 2
    return tuple(np.percentile(np.asarray(differences, dtype=float), [tail, 100 - tail]))


# ---------------------------------------------------------------------- the power of the paired t test
def power_normal_approximation(effect, sd, n, alpha):
    """The z test's power: right for many seeds, too optimistic for few."""
    from scipy import stats

    z, ncp = stats.norm.ppf(1 - alpha / 2), effect * np.sqrt(n) / sd
    return stats.norm.sf(z - ncp) + stats.norm.cdf(-z - ncp)


def power_one_sided_critical_value(effect, sd, n, alpha):
    """t_{1 - alpha} as the critical value of a two-sided test."""
    from scipy import stats

    crit, ncp = stats.t.ppf(1 - alpha, n - 1), effect * np.sqrt(n) / sd
    return stats.nct.sf(crit, n - 1, ncp)


def power_noncentrality_without_n(effect, sd, n, alpha):
    """effect / sd as the noncentrality: the power no longer grows with the seeds."""
    from scipy import stats

    return stats.nct.sf(stats.t.ppf(1 - alpha / 2, n - 1), n - 1, effect / sd)


def power_upper_tail_only(effect, sd, n, alpha):
    """P(T > crit) alone: misses the lower rejection region (visible for small effects)."""
    from scipy import stats

    return stats.nct.sf(stats.t.ppf(1 - alpha / 2, n - 1), n - 1, effect * np.sqrt(n) / sd)


MUTANTS = {
    "check_design_comparison": [
        design_fresh_seeds_for_b,
        design_eval_seed_per_arm,
        design_csm_with_table_5_4_sizes,
        design_changes_the_shared_config,
        design_one_seed_per_arm,
    ],
    "check_paired_differences": [
        differences_by_position,
        differences_a_minus_b,
        differences_of_common_seeds,
        differences_in_insertion_order,
        differences_mean_only,
    ],
    "check_bootstrap_ci": [
        ci_normal_approximation,
        ci_one_sided_percentiles,
        ci_without_replacement,
        ci_legacy_random,
        ci_of_the_data,
    ],
    "check_paired_t_power": [
        power_normal_approximation,
        power_one_sided_critical_value,
        power_noncentrality_without_n,
        power_upper_tail_only,
    ],
}
