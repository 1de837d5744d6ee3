"""Graders of practice 09. A controlled comparison (practice 09, Section 5.7): the design of two arms that differ
in exactly one factor, the paired differences of their final J, the percentile bootstrap CI of their mean, and the
power of the paired t test (how many seeds a verdict needs; ``experiment.stats.t_power``).
The design checker compares every run with the base it was made from; the statistics are recomputed here
(``experiment.stats.bootstrap_ci``) from the same inputs.
"""

from __future__ import annotations

import numpy as np

from .framework import _call, checker, _close, _describe, _expect, _fmt

__all__ = ["check_design_comparison", "check_paired_differences", "check_bootstrap_ci", "check_paired_t_power"]


_RUN_FACTORS = ("task", "backend", "csm")


def _design_cases() -> list[tuple]:
    """(base RunSpec, factor, value_a, value_b, seeds): a RunSpec factor, config factors, unsorted seeds."""
    from dataclasses import replace

    from ...experiment import RunSpec, preset_config

    small = preset_config("test", hidden=(4, 4), update_backend="numpy")
    return [
        (RunSpec(small, "circular_track", "pymunk", True, 0, 777), "csm", True, False, [0, 1, 2]),
        (RunSpec(replace(small, tau=2e-3), "circular_track", "pymunk", True, 0, 12345), "tau", 1e-3, 1e-2, [3, 1, 4]),
        (RunSpec(small, "planar_hit", "pymunk", True, 5, 99), "hidden", (100, 100), (4, 4), [0, 1]),
        (RunSpec(small, "circular_track", "pymunk", False, 0, 5), "backend", "pymunk", "mujoco", [7]),
    ]


def _settings(spec) -> dict:
    """Everything a run is, but its seed: the RunSpec's fields and its config's, in one flat dict."""
    from dataclasses import fields

    flat = {name: getattr(spec, name) for name in (*_RUN_FACTORS, "eval_seed", "algo")}
    flat.update({f.name: getattr(spec.config, f.name) for f in fields(spec.config)})
    return flat


def _spec_text(spec) -> str:
    c = spec.config
    return (
        f"RunSpec(task={spec.task!r}, backend={spec.backend!r}, csm={spec.csm}, seed={spec.seed}, "
        f"eval_seed={spec.eval_seed}, config=<hidden {tuple(c.hidden)}, tau {c.tau:g}, {c.epochs} epochs>)"
    )


def _check_arm(call: str, name: str, arm, base, factor: str, value, seeds: list, other_seeds) -> None:
    """One arm of a design: RunSpecs, exactly the given seeds, the base's eval_seed, only ``factor`` changed."""
    from ...experiment import RunSpec

    if not isinstance(arm, (list, tuple)) or not arm or not all(isinstance(s, RunSpec) for s in arm):
        raise AssertionError(
            f"{call}\n  expected arm {name} as a list of RunSpec, one per seed, got {type(arm).__name__} {arm!r:.200}"
        )
    got_seeds = [s.seed for s in arm]
    if sorted(got_seeds) != sorted(seeds):
        hint = (
            "the two arms must run the same seeds: run s of arm A and run s of arm B then draw from the same "
            "random streams (initialisation, exploration noise, start states), so what differs between them is "
            "the factor, not the luck of the draw (and exercise 2 pairs them by seed)."
            if name == "B" and sorted(other_seeds) == sorted(seeds)
            else "one run per seed in `seeds`, each seed once."
        )
        raise AssertionError(
            f"{call}\n  expected arm {name} to run the seeds {sorted(seeds)}, got seeds {got_seeds}\n  hint: {hint}"
        )
    eval_seeds = sorted({s.eval_seed for s in arm})
    if eval_seeds != [base.eval_seed]:
        raise AssertionError(
            f"{call}\n  expected every run of arm {name} to evaluate with eval_seed "
            f"{base.eval_seed} (the base's), got eval seeds {eval_seeds}\n  hint: eval_seed picks "
            f"the start states of the evaluation episodes that give J; keep the base's in every "
            f"run of both arms, so that both arms are scored on the same start states."
        )
    wanted = {**_settings(base), factor: value}
    for spec in arm:
        have = _settings(spec)
        if have[factor] != value:
            raise AssertionError(
                f"{call}\n  expected arm {name}'s runs to have {factor} = {value!r}, got "
                f"{factor} = {have[factor]!r} (seed {spec.seed})\n  hint: arm A takes value_a, "
                f"arm B value_b. If both arms ended with the same value, they share one object: "
                f"build a new RunSpec (and a new config) for each arm instead of changing one."
            )
        others = {k: (wanted[k], have[k]) for k in wanted if k != factor and have[k] != wanted[k]}
        if others:
            changes = ", ".join(f"{k}: base {a!r}, this run {b!r}" for k, (a, b) in others.items())
            hint = (
                "exactly one factor may differ from the base, or a difference between the arms could come from "
                "any of them."
            )
            if factor == "csm" and "hidden" in others:
                hint = (
                    "that is how Table 5.4 compares CSM on and off (larger networks without the manifold): "
                    "a second factor, so a difference could come from either. Change the CSM only."
                )
            raise AssertionError(
                f"{call}\n  expected arm {name}'s run of seed {spec.seed} to differ from base in "
                f"{factor} only, got other changes: {changes}\n  hint: {hint}"
            )


@checker("Exercise: a controlled design, one factor changed (Section 5.7)")
def check_design_comparison(design_comparison) -> int:
    """``design_comparison(base, factor, value_a, value_b, seeds)`` -> (arm A, arm B), lists of RunSpec.

    Controlled: both arms run exactly ``seeds`` with the base's eval_seed (the same evaluation start
    states), arm A has ``factor`` = value_a and arm B value_b, and nothing else differs from ``base``;
    ``base`` itself stays as it was.
    """
    import copy

    cases = _design_cases()
    for base, factor, value_a, value_b, seeds in cases:
        args = {
            "base": copy.deepcopy(base),
            "factor": factor,
            "value_a": value_a,
            "value_b": value_b,
            "seeds": list(seeds),
        }
        call = (
            f"design_comparison(base={_spec_text(base)}, factor={factor!r}, value_a={value_a!r}, "
            f"value_b={value_b!r}, seeds={seeds})"
        )
        got = _call(design_comparison, "design_comparison", args)
        if _settings(args["base"]) != _settings(base) or args["base"].seed != base.seed:
            raise AssertionError(
                f"{call}\n  expected base to stay as it was, got it changed to "
                f"{_spec_text(args['base'])}\n  hint: the arms are new RunSpecs made from base; "
                f"changing base (or its config) in place changes every spec that shares it."
            )
        if not isinstance(got, (tuple, list)) or len(got) != 2:
            raise AssertionError(f"{call}\n  expected a pair (arm_a, arm_b), got {type(got).__name__} {got!r:.200}")
        arm_a, arm_b = got
        _check_arm(call, "A", arm_a, base, factor, value_a, seeds, seeds)
        _check_arm(call, "B", arm_b, base, factor, value_b, seeds, [s.seed for s in arm_a])
    return len(cases)


def _paired_cases() -> list[tuple[dict, dict]]:
    rng = np.random.default_rng(9)
    return [
        ({0: 50.0, 1: 52.0, 2: 47.5}, {0: 55.0, 1: 51.0, 2: 49.5}),
        ({2: 41.0, 0: 44.5, 1: 39.0}, {1: 47.0, 2: 40.0, 0: 52.0}),  # the same seeds, other orders
        (
            dict(zip([11, 3, 7, 5], rng.normal(50, 5, 4).tolist())),
            dict(zip([5, 7, 3, 11], rng.normal(53, 5, 4).tolist())),
        ),
        ({4: 60.0}, {4: 58.5}),
    ]


@checker("Exercise: the paired differences B - A, seed by seed")
def check_paired_differences(paired_differences) -> int:
    """``paired_differences(final_a, final_b)`` -> [b[s] - a[s] for s in sorted seeds] as an array; ValueError when
    the arms ran different seeds."""
    cases = _paired_cases()
    for a, b in cases:
        args = {"final_a": dict(a), "final_b": dict(b)}
        call = _describe("paired_differences", args)
        expected = np.array([b[s] - a[s] for s in sorted(a)])
        by_position = np.array(list(b.values())) - np.array(list(a.values()))
        hints = [
            (
                lambda got: expected.any() and _close(got, -expected),
                "that is A - B: the effect of the factor is arm B minus arm A.",
            ),
            (
                lambda got: _close(got, by_position) and not _close(by_position, expected),
                "the two dictionaries list their seeds in different orders: pair the values by seed, b[s] - a[s] for "
                "the same s, not by position.",
            ),
            (
                lambda got: got.size == expected.size > 1 and _close(np.sort(got), np.sort(expected)),
                "the differences are right, but not in increasing seed order; exercise 3 resamples them by "
                "position, so the order is fixed: sorted seeds.",
            ),
            (
                lambda got: got.size == 1 and expected.size > 1 and _close(got.ravel(), [expected.mean()]),
                "return one difference per seed (an array), not their mean: exercise 3 resamples them.",
            ),
        ]
        _expect(call, _call(paired_differences, "paired_differences", args), expected, vector=True, hints=hints)
    a, b = {0: 1.0, 1: 2.0, 2: 3.0}, {0: 1.5, 1: 2.5, 3: 3.5}
    call = _describe("paired_differences", {"final_a": a, "final_b": b})
    try:
        got = paired_differences(dict(a), dict(b))
    except ValueError:
        return len(cases) + 1
    except Exception as error:
        raise AssertionError(
            f"{call}\n  expected a ValueError naming the seeds that differ, got {type(error).__name__}: {error}"
        ) from error
    raise AssertionError(
        f"{call}\n  expected a ValueError (arm A ran the seeds [0, 1, 2], arm B [0, 1, 3]: they are "
        f"not paired), got {_fmt(got)}\n  hint: differences of the common seeds only would hide "
        f"that the design was not controlled; raise ValueError instead."
    )


def _symmetric(got: np.ndarray, centre: float, scale: float, z: float) -> bool:
    """True for centre +- k scale with k within 0.1 of z (so 1.96 for any confidence near 95 % counts too)."""
    half = (got[1] - got[0]) / 2
    return bool(scale > 0 and np.isclose((got[0] + got[1]) / 2, centre, atol=1e-9) and abs(half / scale - z) < 0.1)


def _bootstrap_means(d: np.ndarray, n_boot: int, seed: int) -> np.ndarray:
    return d[np.random.default_rng(seed).integers(0, d.size, size=(n_boot, d.size))].mean(axis=1)


@checker("Exercise: the percentile bootstrap CI of the mean difference")
def check_bootstrap_ci(bootstrap_ci) -> int:
    """``bootstrap_ci(differences, n_boot, confidence, seed)`` -> (lower, upper), compared with
    ``experiment.stats.bootstrap_ci(differences, np.mean, confidence, n_boot, seed)``."""
    from statistics import NormalDist

    from ...experiment.stats import bootstrap_ci as reference

    rng = np.random.default_rng(13)
    cases = [
        (np.array([5.0, -1.0, 2.0]), 1000, 0.95, 0),
        (rng.normal(1.0, 2.0, 5), 10_000, 0.95, 7),
        (rng.normal(-0.5, 1.0, 8), 2000, 0.9, 3),
        (np.array([4.2]), 500, 0.95, 1),
        (rng.normal(0.0, 3.0, 4), 5000, 0.8, 11),
    ]
    for d, n_boot, confidence, seed in cases:
        args = {"differences": d, "n_boot": n_boot, "confidence": confidence, "seed": seed}
        call = _describe("bootstrap_ci", args)
        expected = np.array(reference(d, np.mean, confidence, n_boot, seed))
        means = _bootstrap_means(d, n_boot, seed)
        z = NormalDist().inv_cdf((1 + confidence) / 2)
        tail = 100 * (1 - confidence) / 2
        hints = [
            (lambda got: d.size > 1 and _close(got, expected[::-1]), "return (lower, upper), the lower end first."),
            (
                lambda got: d.size > 1 and _symmetric(got, means.mean(), means.std(), z),
                "that is mean +- z std of the resampled means (a normal approximation); the percentile bootstrap "
                "takes the percentiles of the resampled means themselves.",
            ),
            (
                lambda got: d.size > 1 and _symmetric(got, d.mean(), d.std(ddof=1) / np.sqrt(d.size), z),
                "that is the normal-theory interval mean +- z s / sqrt(n), not the bootstrap.",
            ),
            (
                lambda got: _close(got, np.percentile(means, [100 * (1 - confidence), 100 * confidence])),
                f"the interval leaves (1 - confidence) / 2 on each side: for {confidence:.0%} the {tail:g}th and "
                f"{100 - tail:g}th percentiles.",
            ),
            (
                lambda got: d.size > 1 and _close(got, np.percentile(d, [tail, 100 - tail])),
                "these are percentiles of the differences themselves; take them of the n_boot resampled means.",
            ),
            (
                lambda got: d.size > 1 and _close(got, [d.mean(), d.mean()]),
                "resample with replacement: a resample that holds every value once always has the same mean.",
            ),
            (
                lambda got: d.size > 1 and got[0] <= d.mean() <= got[1],
                "the interval is plausible but comes from other draws: one generator numpy.random.default_rng(seed), "
                "one call of its integers(0, n, size=(n_boot, n)) for the indices, the mean of each row, then "
                "numpy.percentile.",
            ),
        ]
        _expect(call, _call(bootstrap_ci, "bootstrap_ci", args), expected, atol=1e-9, rtol=1e-9, hints=hints)
    return len(cases)


@checker("Exercise: the power of the paired t test at n seeds")
def check_paired_t_power(paired_t_power) -> int:
    """``paired_t_power(effect, sd, n, alpha)`` -> the probability that the two-sided paired t test at level alpha
    rejects when the true mean difference is ``effect`` and one seed's difference has SD ``sd``; compared with
    ``experiment.stats.t_power(effect, sd, n, alpha, "greater")`` (the noncentral t, exact)."""
    from scipy import stats as sps

    from ...experiment.stats import t_power as reference

    cases = [
        (31.0, 27.7, 5, 0.05),
        (15.5, 27.7, 27, 0.05),
        (3.2, 2.25, 7, 0.05),
        (1.0, 4.0, 12, 0.1),
        (0.0, 1.0, 8, 0.05),
    ]
    for effect, sd, n, alpha in cases:
        args = {"effect": effect, "sd": sd, "n": n, "alpha": alpha}
        call = _describe("paired_t_power", args)
        expected = reference(effect, sd, n, alpha, "greater")
        ncp, df = effect * np.sqrt(n) / sd, n - 1
        crit = sps.t.ppf(1 - alpha / 2, df)
        z = sps.norm.ppf(1 - alpha / 2)
        hints = [
            (
                lambda got, ncp=ncp, z=z: _close(got, sps.norm.sf(z - ncp) + sps.norm.cdf(-z - ncp), atol=1e-6),
                "that is the normal approximation; with few seeds the statistic follows the t distribution with "
                "n - 1 degrees of freedom (scipy.stats.t for the critical value, scipy.stats.nct for the power).",
            ),
            (
                lambda got, ncp=ncp, df=df: _close(got, sps.nct.sf(sps.t.ppf(1 - alpha, df), df, ncp), atol=1e-6),
                "the test is two-sided: its critical value is t_{1 - alpha/2, n - 1}, not t_{1 - alpha, n - 1}.",
            ),
            (
                lambda got, df=df, crit=crit: _close(got, sps.nct.sf(crit, df, effect / sd), atol=1e-6),
                "the noncentrality grows with the seeds: effect sqrt(n) / sd, not effect / sd.",
            ),
            (
                lambda got, df=df, crit=crit: effect > 0 and _close(got, sps.nct.sf(crit, df, ncp), atol=1e-6),
                "add the other tail, P(T < -crit): a two-sided test also rejects there (it matters for small effects).",
            ),
        ]
        _expect(call, _call(paired_t_power, "paired_t_power", args), expected, atol=1e-6, rtol=1e-6, hints=hints)
    return len(cases)
