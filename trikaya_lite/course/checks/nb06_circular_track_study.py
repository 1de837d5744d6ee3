"""Graders of practice 06. The Circular Track study: the resource columns of Tables 5.6-5.12 from the shipped
logs and agents, and reading Fig. 5.2's box plot. Each checker recomputes its answers from the data it passes
(the shipped pretrained runs of all four tasks and hand-made cases), never from stored numbers.
"""

from __future__ import annotations

import numpy as np

from .framework import _call, checker, _expect, _fmt

__all__ = ["check_relative_speed_up", "check_parameter_reduction", "check_read_box_plot"]


_STUDY_TASKS = ("circular_track", "planar_hit", "planar_defend", "iiwa_hit")


def _mean_of(seeds: dict, key, first: int = 1) -> float:
    """Mean of ``key(row)`` over the epochs >= ``first`` of every seed (the usual mistakes' versions)."""
    return float(np.mean([key(r) for rows in seeds.values() for r in rows if r["epoch"] >= first]))


def _synthetic_logs() -> dict:
    """Hand-made logs in which each usual mistake gives a different number: an expensive epoch 0 (the
    untrained evaluation), evaluation as long as training, and a wall time with a fixed overhead."""

    def rows(train: float, evaluate: float, epochs: int = 3, seed: int = 0) -> list[dict]:
        jitter = np.random.default_rng(seed).uniform(-0.05, 0.05, epochs + 1)
        out = [{"epoch": 0, "train_time_s": 0.0, "eval_time_s": 5.0, "wall_time_s": 5.5}]
        for epoch in range(1, epochs + 1):
            t, e = train + jitter[epoch], evaluate
            out.append({"epoch": epoch, "train_time_s": t, "eval_time_s": e, "wall_time_s": t + e + 0.5})
        return out

    return {
        "full": {0: rows(2.0, 1.0, seed=0), 1: rows(2.2, 1.0, seed=1)},
        "ticket": {0: rows(0.5, 1.0, seed=2), 1: rows(0.6, 1.0, seed=3)},
        "random_short": {0: rows(0.4, 1.1, seed=4), 1: rows(0.45, 1.1, seed=5)},
    }


@checker("Exercise: the relative speed-up per epoch (Tables 5.6-5.12)")
def check_relative_speed_up(relative_speed_up) -> int:
    """``relative_speed_up(logs, branch)`` -> 100 (t_full / t_branch - 1), t = mean seconds per trained epoch.

    Checked on hand-made logs and on the shipped logs of all four tasks, recomputed here from the rows.
    """
    import copy

    from ...experiment import analysis
    from ...pretrained import load_logs

    cases = [("hand-made logs", _synthetic_logs())] + [
        (f"pretrained.load_logs({t!r})", load_logs(t)) for t in _STUDY_TASKS
    ]
    count = 0
    for name, logs in cases:
        for branch in ("ticket", "random_short", "full"):
            call = f"relative_speed_up(logs=<{name}>, branch={branch!r})"
            full, mine = logs["full"], logs[branch]
            t_full, t_branch = analysis.epoch_seconds(full), analysis.epoch_seconds(mine)
            expected = 100.0 * (t_full / t_branch - 1.0)

            def speed_up(key, first=1, f=full, b=mine):
                return 100.0 * (_mean_of(f, key, first) / _mean_of(b, key, first) - 1.0)

            hints = [
                (
                    lambda got: branch != "full" and np.isclose(got, 100.0 * (t_branch / t_full - 1.0)),
                    "the ratio is upside down: a branch that needs less time per epoch than Full has a positive "
                    "speed-up, 100 (t_full / t_branch - 1).",
                ),
                (
                    lambda got: np.isclose(got, 100.0 * t_full / t_branch),
                    "that is the ratio t_full / t_branch in percent; the speed-up is the change, "
                    "100 (t_full / t_branch - 1), so Full itself scores 0 %.",
                ),
                (
                    lambda got: branch != "full" and np.isclose(got, 100.0 * (1.0 - t_branch / t_full)),
                    "that is the share of time saved, 100 (1 - t_branch / t_full); Table 5.6's speed-up is "
                    "100 (t_full / t_branch - 1) (7.4 min vs 2.5 min per epoch: +197 %).",
                ),
                (
                    lambda got: branch != "full" and np.isclose(got, expected / 100.0),
                    "return a percentage, not a fraction.",
                ),
                (
                    lambda got: np.isclose(got, speed_up(lambda r: r["train_time_s"])),
                    "an epoch of Algorithm 4.1 ends with its evaluation: its time is train_time_s + eval_time_s.",
                ),
                (
                    lambda got: np.isclose(got, speed_up(lambda r: r["train_time_s"] + r["eval_time_s"], first=0)),
                    "row 0 is the evaluation of the untrained agent, not a training epoch: average over the rows "
                    "with epoch >= 1.",
                ),
                (
                    lambda got: np.isclose(got, speed_up(lambda r: r["wall_time_s"])),
                    "use train_time_s + eval_time_s (the time of the epoch's work); wall_time_s also counts "
                    "checkpoints and logging.",
                ),
            ]
            got = _call(relative_speed_up, "relative_speed_up", {"logs": copy.deepcopy(logs), "branch": branch})
            _expect(call, got, np.array(expected), vector=True, hints=hints)
            count += 1
    return count


def _synthetic_agents() -> list[tuple[str, object, object]]:
    """(name, full agent, small agent) pairs in which the critic is pruned too, so that counting only the
    actor, only weights, or hidden units gives a different number from counting every parameter."""
    from ...agents import DDPG, DDPGConfig

    def agent(obs_dim, action_dim, hidden, critic_hidden):
        config = DDPGConfig(hidden=hidden, critic_hidden=critic_hidden, replay_capacity=10, warmup=10)
        return DDPG(obs_dim, action_dim, -np.ones(obs_dim), np.ones(obs_dim), config)

    return [
        (
            "DDPG(obs 4, action 1, actor [20, 10], critic [30, 30])",
            agent(4, 1, (20, 10), (30, 30)),
            "DDPG(obs 4, action 1, actor [2, 1], critic [6, 3])",
            agent(4, 1, (2, 1), (6, 3)),
        ),
        (
            "DDPG(obs 12, action 3, actor [50, 40], critic [60, 50])",
            agent(12, 3, (50, 40), (60, 50)),
            "DDPG(obs 12, action 3, actor [5, 4], critic [60, 50])",
            agent(12, 3, (5, 4), (60, 50)),
        ),
    ]


def _count(net, weights_only: bool = False) -> int:
    return sum(p.numel() for name, p in net.named_parameters() if not (weights_only and name.endswith("bias")))


@checker("Exercise: the parameter reduction against Full (Tables 5.6-5.12)")
def check_parameter_reduction(parameter_reduction) -> int:
    """``parameter_reduction(full_agent, branch_agent)`` -> 100 (1 - N_branch / N_full), N = actor + critic parameters.

    Checked on hand-made agents (critic pruned too) and on the shipped agents of all four tasks.
    """
    from ...pretrained import load_agent

    cases = []
    for full_name, full, small_name, small in _synthetic_agents():
        cases += [(full_name, full, small_name, small), (full_name, full, full_name, full)]
    for task in _STUDY_TASKS:
        full = load_agent(task, "full")
        cases += [
            (
                f"pretrained.load_agent({task!r}, 'full')",
                full,
                f"pretrained.load_agent({task!r}, {b!r})",
                load_agent(task, b),
            )
            for b in ("ticket", "random_short")
        ]
    for full_name, full, small_name, small in cases:
        call = f"parameter_reduction(full_agent=<{full_name}>, branch_agent=<{small_name}>)"
        n_full, n_small = _count(full.actor) + _count(full.critic), _count(small.actor) + _count(small.critic)
        expected = 100.0 * (1.0 - n_small / n_full)
        same = small is full
        units = sum(small.actor.hidden) / sum(full.actor.hidden)
        hints = [
            (
                lambda got: not same and np.isclose(got, 100.0 * (1.0 - _count(small.actor) / _count(full.actor))),
                "that counts the actor only; the agent trains its critic too: count the parameters of actor and "
                "critic (the pipeline's 'parameters' column).",
            ),
            (
                lambda got: not same and np.isclose(got, 100.0 * (1.0 - units)),
                "that is the reduction in hidden units (Table 5.1's layer sizes); count the parameters, weights "
                "and biases of every layer of actor and critic.",
            ),
            (
                lambda got: (
                    not same
                    and np.isclose(
                        got,
                        100.0
                        * (
                            1.0
                            - (_count(small.actor, True) + _count(small.critic, True))
                            / (_count(full.actor, True) + _count(full.critic, True))
                        ),
                    )
                ),
                "the biases are parameters too.",
            ),
            (
                lambda got: np.isclose(got, 100.0 * n_small / n_full),
                "that is the share that is kept; the reduction is the share removed, 100 (1 - N_branch / N_full).",
            ),
            (
                lambda got: not same and np.isclose(got, 100.0 * (n_full / n_small - 1.0)),
                "the reduction compares with Full's count: 100 (1 - N_branch / N_full), at most 100 %.",
            ),
            (lambda got: not same and np.isclose(got, expected / 100.0), "return a percentage, not a fraction."),
        ]
        got = _call(parameter_reduction, "parameter_reduction", {"full_agent": full, "branch_agent": small})
        _expect(call, got, np.array(expected), vector=True, hints=hints)
    return len(cases)


def _box(values) -> tuple[float, float]:
    """(median, IQR) as a box plot draws them (numpy's linear-interpolation percentiles, as matplotlib)."""
    q1, median, q3 = np.percentile(np.asarray(values, dtype=float), [25, 50, 75])
    return float(median), float(q3 - q1)


def _box_cases() -> list[tuple[str, dict]]:
    """Hand-made boxes (mean and median disagree; range and IQR disagree; the ticket far below) and the final
    J per seed of the shipped runs of all four tasks."""
    from ...pretrained import load_logs

    cases = [
        (
            "hand-made: one outlier lifts Full's mean",
            {
                "full": np.array([1.0, 2.0, 3.0, 100.0]),
                "ticket": np.array([10.0, 11.0, 12.0, 13.0, 14.0]),
                "random_short": np.array([9.0, 9.5, 10.0, 30.0]),
            },
        ),
        (
            "hand-made: narrow boxes, long whiskers",
            {
                "full": np.array([15.0, 16.0, 18.0]),
                "ticket": np.array([20.0, 21.0, 21.5, 22.0, 40.0]),
                "random_short": np.array([0.0, 17.0, 17.5, 18.0, 19.0]),
            },
        ),
        (
            "hand-made: the ticket far below",
            {
                "full": np.array([5.0, 6.0, 7.0]),
                "ticket": np.array([1.0, 2.0, 3.0]),
                "random_short": np.array([10.0, 11.0, 12.0]),
            },
        ),
    ]
    for task in _STUDY_TASKS:
        logs = load_logs(task)
        cases.append(
            (
                f"final J per seed of pretrained.load_logs({task!r})",
                {b: np.array([seeds[s][-1]["J"] for s in sorted(seeds)]) for b, seeds in logs.items()},
            )
        )
    return cases


@checker("Exercise: read Fig. 5.2's box plot (median, gap, IQR)")
def check_read_box_plot(read_box_plot) -> int:
    """``read_box_plot(values)`` -> (branch with the highest median, median gap ticket - random short,
    whether that gap is larger than the larger of the two boxes' IQRs)."""
    cases = _box_cases()
    for name, values in cases:
        call = f"read_box_plot(values=<{name}: " + ", ".join(f"{b}={_fmt(v)}" for b, v in values.items()) + ">)"
        got = _call(read_box_plot, "read_box_plot", {"values": values})
        if not isinstance(got, (tuple, list)) or len(got) != 3:
            raise AssertionError(
                f"{call}\n  expected a tuple (branch, gap, gap_exceeds_iqr), got {type(got).__name__} {got!r}"
            )
        best, gap, exceeds = got
        medians = {b: _box(v)[0] for b, v in values.items()}
        means = {b: float(np.mean(v)) for b, v in values.items()}
        top = max(medians.values())
        winners = sorted(b for b, m in medians.items() if np.isclose(m, top, rtol=0, atol=1e-12))
        if best not in winners:
            hint = (
                "\n  hint: that branch has the highest mean; the box's middle line is the median."
                if best == max(means, key=means.get)
                else ""
            )
            raise AssertionError(
                f"{call} returned the branch {best!r} first\n  expected {' or '.join(map(repr, winners))}"
                f" (the highest median line: {', '.join(f'{b} {m:.4g}' for b, m in medians.items())})"
                f"\n  got      {best!r}{hint}"
            )
        (m_t, iqr_t), (m_s, iqr_s) = _box(values["ticket"]), _box(values["random_short"])
        expected_gap = m_t - m_s
        t, s = values["ticket"], values["random_short"]
        _expect(
            f"{call}\n  returned the gap (second item)",
            gap,
            np.array(expected_gap),
            vector=True,
            hints=[
                (
                    lambda g: np.isclose(g, -expected_gap) and expected_gap != 0,
                    "the gap is ticket minus random short: positive when the ticket's median is higher.",
                ),
                (
                    lambda g: np.isclose(g, np.mean(t) - np.mean(s)),
                    "compare the medians (the boxes' middle lines), not the means.",
                ),
            ],
        )
        expected_exceeds = bool(abs(expected_gap) > max(iqr_t, iqr_s))
        if not isinstance(exceeds, (bool, np.bool_)) or bool(exceeds) != expected_exceeds:
            spans = {b: float(np.ptp(v)) for b, v in (("ticket", t), ("random_short", s))}
            if not isinstance(exceeds, (bool, np.bool_)):
                hint = "\n  hint: the third item is True or False."
            elif bool(exceeds) == (abs(expected_gap) > min(iqr_t, iqr_s)):
                hint = "\n  hint: compare with the larger of the two IQRs: the gap must clear the wider box."
            elif bool(exceeds) == (abs(expected_gap) > max(spans.values())):
                hint = (
                    "\n  hint: the IQR is the height of the box, Q3 - Q1, not the span of the whiskers or "
                    "of all values."
                )
            elif bool(exceeds) == (expected_gap > max(iqr_t, iqr_s)):
                hint = "\n  hint: a gap counts whichever branch is ahead: compare its size, |gap|."
            else:
                hint = ""
            raise AssertionError(
                f"{call} returned gap_exceeds_iqr (third item)\n  expected {expected_exceeds} "
                f"(|gap| {abs(expected_gap):.4g}, IQR ticket {iqr_t:.4g}, random short "
                f"{iqr_s:.4g})\n  got      {exceeds!r}{hint}"
            )
    return len(cases)
