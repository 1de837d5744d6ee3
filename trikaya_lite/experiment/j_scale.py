"""On what scale are the thesis's Circular Track J figures? (Section 5.3, Table 5.5; docs/j_scale.md)

    python -m trikaya_lite.experiment.j_scale [--episodes 25] [--seed 54321] [--out docs/j_scale.md] [--json F]

Fig. 5.2 puts the Ticket's median J at about 21 and Random Short's at 17.8; this project's J (Algorithm 4.2,
gamma 0.99 per 1/250 s step, 4 s episodes, Tables 5.3 and 5.5) gives a zero or random policy about 36 on the
held-out start states. This study scores the task's reference policies (zero, random, constant, tracker) on
the same start states under candidate readings of the thesis's setting and says which, if any, puts random near
17.8 and the tracker (our stand-in for a policy that "completes the loop", as Ticket and Full do) near 21:

(a) J as this project computes it (:func:`trikaya_lite.metrics.compute_metrics`);
(b) a control period of N simulation steps: the policy acts every N steps, its action held in between, the
    reward read at the end of each period (MushroomRL's convention for intermediate steps) and gamma applied
    per period, so gamma's horizon grows N-fold; one row sums the rewards of each period instead;
(c) other normalisations of the same rewards: undiscounted R, mean reward x 1/(1 - gamma), the median over
    episodes (a box plot of per-episode J) and Algorithm 4.2 exactly as printed (one return over the whole
    dataset);
(d) the reward scale c or offset b that maps random's J of (a) onto 17.8, and what it does to the others;
(e) start states: the thesis's text says only that the spawn "varies randomly", which is what (a) uses. The
    reference code's default start (-1, 0) at rest and its own timing (1/100 s, 500 steps) are shown as such,
    not as the thesis's setting.

Every reading but (b) and (e) is computed from the rewards recorded once for (a); (b) and (e) change what the
policies do, so they are new rollouts. :func:`j_scale_rows` returns the table as plain dicts.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import time
from pathlib import Path
from typing import Callable

import numpy as np

from .. import make
from ..fast import CompiledAtacom
from ..fast.violations import step_violations
from ..metrics import EpisodeRecord, compute_metrics, episode_returns
from ..tasks import CircularTrack, ManifoldEnv, State
from .evaluate import rollout
from .learning import HELD_OUT_SEED

__all__ = [
    "THESIS_MEDIANS",
    "NEAR",
    "POLICIES",
    "held",
    "period_rewards",
    "per_period_returns",
    "shifted_returns",
    "as_printed_return",
    "record",
    "j_scale_rows",
    "markdown_table",
    "main",
]

THESIS_MEDIANS = {"ticket": 21.0, "random_short": 17.8}  # Fig. 5.2's box plots, as Section 5.3 reads them
NEAR = 0.10  # "near": within 10 % of the thesis figure, which is itself read off a box plot
POLICIES = ("zero", "random", "constant", "tracker")
DEFAULT_PERIODS = (5, 10, 20, 25, 50)  # 1/50, 1/25, 1/12.5, 1/10 and 1/5 s at the 1/250 s step
REFERENCE_START = State(q=np.array([-1.0, 0.0]), dq=np.zeros(2))  # rl_on_manifold's CircularMotion default

Policy = Callable[[np.ndarray], np.ndarray]


def _check_count(name: str, value) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ValueError(f"{name} must be an integer of at least 1, got {value!r}")
    return int(value)


def held(policy: Policy, period: int) -> Policy:
    """``policy`` acting once every ``period`` calls and repeating its action in between (a control period).

    The count runs across episodes, so every episode must last a multiple of ``period`` steps for each to
    start on a fresh action (:func:`record` checks this).
    """
    period = _check_count("period", period)
    calls, last = [0], [None]

    def policy_held(obs):
        if calls[0] % period == 0:
            last[0] = np.array(policy(obs), dtype=np.float64)
        calls[0] += 1
        return last[0].copy()

    return policy_held


def period_rewards(rewards: np.ndarray, period: int, how: str = "end") -> np.ndarray:
    """One reward per control period of ``period`` steps: the reward at the period's end, or the period's sum.

    "end" is what an env stepping ``period`` times per action reports (MushroomRL's intermediate steps);
    "sum" keeps all the reward the simulation steps gave.
    """
    period = _check_count("period", period)
    rewards = np.asarray(rewards, dtype=np.float64)
    if rewards.ndim != 1 or rewards.size % period:
        raise ValueError(f"an episode of {rewards.size} steps is not a whole number of periods of {period} steps")
    if how == "end":
        return rewards[period - 1 :: period]
    if how == "sum":
        return rewards.reshape(-1, period).sum(axis=1)
    raise ValueError(f"how must be 'end' or 'sum', got {how!r}")


def per_period_returns(episodes: list[EpisodeRecord], gamma: float, period: int, how: str = "end") -> np.ndarray:
    """Each episode's discounted return with gamma applied per control period (Algorithm 4.2 on periods).

    Algorithm 4.2's J_episode += gamma^steps r_i, where a step is one control period of ``period`` simulation
    steps and r_i that period's reward (:func:`period_rewards`). ``period = 1`` is :func:`compute_metrics`'s J.
    """
    return np.array([_return(period_rewards(e.rewards, period, how), gamma) for e in episodes])


def shifted_returns(episodes: list[EpisodeRecord], gamma: float, scale: float = 1.0, offset: float = 0.0) -> np.ndarray:
    """Each episode's discounted return (Algorithm 4.2) of the rewards ``scale * r + offset``."""
    if not (math.isfinite(scale) and math.isfinite(offset)):
        raise ValueError(f"scale and offset must be finite, got {scale!r} and {offset!r}")
    return np.array([_return(scale * np.asarray(e.rewards, dtype=np.float64) + offset, gamma) for e in episodes])


def as_printed_return(episodes: list[EpisodeRecord], gamma: float) -> float:
    """Algorithm 4.2 exactly as printed: J_episode is appended and reset only at i = |D|.

    All episodes are one return, discounting running on across them, so the first episode's J is all of it
    but 0.99^1000 = 4e-5 of the rest. ``metrics.py`` reads the printed line as a slip; this is the other reading.
    """
    return float(_return(np.concatenate([e.rewards for e in episodes]), gamma))


def _return(rewards: np.ndarray, gamma: float) -> float:
    ends = np.zeros(len(rewards), dtype=bool)
    ends[-1:] = True
    return float(episode_returns(rewards, ends, gamma)[0])


def _weights(gamma: float, steps: int) -> float:
    """sum_{k < steps} gamma^k: the largest J a reward of at most 1 can give over ``steps`` steps."""
    return float(steps) if gamma == 1.0 else (1.0 - gamma**steps) / (1.0 - gamma)


class _ReferenceStart(CircularTrack):
    """The Circular Track starting at rest at (-1, 0), rl_on_manifold's default (its ``random_init=False``)."""

    def initial_state(self, rng: np.random.Generator) -> State:
        return State(q=REFERENCE_START.q.copy(), dq=REFERENCE_START.dq.copy())


def _env(start: str, backend: str, **task_config) -> ManifoldEnv:
    if start == "random":
        return make("circular_track", backend=backend, **task_config)
    if start == "reference":
        return ManifoldEnv(
            _ReferenceStart(**task_config),
            backend=backend,
            controller_class=CompiledAtacom,
            violations=step_violations,
        )
    raise ValueError(f"start must be 'random' or 'reference', got {start!r}")


def record(
    episodes: int = 25,
    seed: int = HELD_OUT_SEED,
    period: int = 1,
    start: str = "random",
    backend: str = "pymunk",
    **task_config,
) -> tuple[dict[str, list[EpisodeRecord]], CircularTrack]:
    """Every reference policy's episodes from ``reset(seed=seed + i)``, acting once per ``period`` steps.

    Each policy is built afresh for its rollout, so the random policy draws the same actions whatever ran
    before it. ``task_config`` goes to :class:`CircularTrack` (``dt``, ``duration``).
    """
    episodes, period = _check_count("episodes", episodes), _check_count("period", period)
    env = _env(start, backend, **task_config)
    task = env.unwrapped.task
    if task.horizon % period:
        raise ValueError(f"period {period} does not divide the horizon of {task.horizon} steps")
    recorded = {}
    for name in POLICIES:
        policy = task.reference_policies(env)[name]
        recorded[name] = rollout(env, held(policy, period), episodes, seed=seed)
    return recorded, task


def _row(group: str, reading: str, J: dict[str, float], max_J: float) -> dict:
    def near(value, target):
        return bool(abs(value - target) <= NEAR * target)

    return {
        "group": group,
        "reading": reading,
        **{name: float(J[name]) for name in POLICIES},
        "max_J": max_J,
        "random_near_17_8": near(J["random"], THESIS_MEDIANS["random_short"]),
        "tracker_near_21": near(J["tracker"], THESIS_MEDIANS["ticket"]),
    }


def j_scale_rows(
    episodes: int = 25,
    seed: int = HELD_OUT_SEED,
    periods=DEFAULT_PERIODS,
    backend: str = "pymunk",
    duration: float = 4.0,
    reference_rows: bool = True,
) -> list[dict]:
    """The study's table: one plain dict per reading of the thesis's J (Algorithm 4.2), for the reference policies.

    Keys: ``group`` (a-e, as the module docstring), ``reading``, the mean J of ``zero``, ``random``,
    ``constant`` and ``tracker`` over ``episodes`` start states ``reset(seed=seed + i)`` (except the
    median and as-printed rows, which say so), ``max_J`` (the J of a reward of 1 at every step, the reading's
    ceiling), ``random_near_17_8`` and ``tracker_near_21`` (within :data:`NEAR` of Fig. 5.2's medians).
    ``duration`` shortens episodes for quick checks; ``reference_rows=False`` leaves out group (e)'s
    reference-code rows (three more rollouts of every policy).
    """
    episodes = _check_count("episodes", episodes)
    periods = [_check_count("period", p) for p in periods]
    base, task = record(episodes, seed, 1, "random", backend, duration=duration)
    gamma, T = task.gamma, task.horizon
    step = f"1/{round(1 / task.dt)} s"
    rows = []

    def mean_J(recorded, fn):
        return {name: float(np.mean(fn(recorded[name]))) for name in POLICIES}

    # (a) this project's J; a period N = 1 in (b) gives the same numbers by another path (tests)
    rows.append(
        _row(
            "a",
            f"this project: gamma {gamma} per {step} step, {T} steps, mean over episodes",
            {n: compute_metrics(base[n], gamma).J for n in POLICIES},
            _weights(gamma, T),
        )
    )
    # (b) control periods of N simulation steps
    for N in periods:
        recorded = base if N == 1 else record(episodes, seed, N, "random", backend, duration=duration)[0]
        hz = 1 / (task.dt * N)
        rows.append(
            _row(
                "b",
                f"control period {N} steps (1/{hz:g} s): action held, reward at period end, "
                f"gamma per period, {T // N} periods",
                mean_J(recorded, lambda e: per_period_returns(e, gamma, N)),
                _weights(gamma, T // N),
            )
        )
        if N == periods[0]:
            rows.append(
                _row(
                    "b",
                    f"control period {N} steps: as above but the period's rewards summed",
                    mean_J(recorded, lambda e: per_period_returns(e, gamma, N, "sum")),
                    N * _weights(gamma, T // N),
                )
            )
    # (c) the same rewards, other normalisations
    rows.append(_row("c", "undiscounted R (gamma = 1)", mean_J(base, lambda e: shifted_returns(e, 1.0)), float(T)))
    rows.append(
        _row(
            "c",
            f"mean reward x 1/(1 - gamma) = R / {T} x {1 / (1 - gamma):g}",
            mean_J(base, lambda e: shifted_returns(e, 1.0) / T / (1.0 - gamma)),
            1.0 / (1.0 - gamma),
        )
    )
    rows.append(
        _row(
            "c",
            "median over episodes of J (a box plot of per-episode J)",
            {n: float(np.median(shifted_returns(base[n], gamma))) for n in POLICIES},
            _weights(gamma, T),
        )
    )
    rows.append(
        _row(
            "c",
            "Algorithm 4.2 as printed: one return over all episodes (about the first episode's J)",
            {n: as_printed_return(base[n], gamma) for n in POLICIES},
            _weights(gamma, T * episodes),
        )
    )
    # (d) the reward scale or offset that maps random onto 17.8
    J_random = rows[0]["random"]
    scale = THESIS_MEDIANS["random_short"] / J_random
    offset = (THESIS_MEDIANS["random_short"] - J_random) / _weights(gamma, T)
    rows.append(
        _row(
            "d",
            f"reward scaled: r x {scale:.3f} (chosen so random = 17.8)",
            mean_J(base, lambda e: shifted_returns(e, gamma, scale=scale)),
            scale * _weights(gamma, T),
        )
    )
    rows.append(
        _row(
            "d",
            f"reward offset: r {offset:+.3f} (chosen so random = 17.8)",
            mean_J(base, lambda e: shifted_returns(e, gamma, offset=offset)),
            (1 + offset) * _weights(gamma, T),
        )
    )
    # (e) start states and the reference code's timing (not the thesis's setting)
    if reference_rows:
        fixed = record(episodes, seed, 1, "reference", backend, duration=duration)[0]
        rows.append(
            _row(
                "e",
                "reference code's start (-1, 0) at rest (thesis: 'varies randomly'), as (a)",
                mean_J(fixed, lambda e: shifted_returns(e, gamma)),
                _weights(gamma, T),
            )
        )
        ref_T = round(5.0 * duration / 4.0 / 0.01)
        for start, what in (("random", "random starts"), ("reference", "start (-1, 0) at rest")):
            ref, _ = record(episodes, seed, 1, start, backend, dt=0.01, duration=5.0 * duration / 4.0)
            rows.append(
                _row(
                    "e",
                    f"reference code's timing (1/100 s steps, {ref_T} steps, gamma {gamma}), {what}",
                    mean_J(ref, lambda e: shifted_returns(e, gamma)),
                    _weights(gamma, ref_T),
                )
            )
    return rows


def markdown_table(rows: list[dict]) -> str:
    """The rows of :func:`j_scale_rows` as a markdown table."""
    lines = [
        "| | reading | zero | random | constant | tracker | max J | random ≈ 17.8? | tracker ≈ 21? |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['group']} | {r['reading']} | "
            + " | ".join(f"{r[n]:.1f}" for n in POLICIES)
            + f" | {r['max_J']:.1f} | {'yes' if r['random_near_17_8'] else 'no'} "
            f"| {'yes' if r['tracker_near_21'] else 'no'} |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m trikaya_lite.experiment.j_scale",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--episodes", type=int, default=25, help="start states reset(seed=SEED + i)")
    parser.add_argument("--seed", type=int, default=HELD_OUT_SEED)
    parser.add_argument(
        "--periods",
        type=int,
        nargs="+",
        default=list(DEFAULT_PERIODS),
        help="control periods N, in 1/250 s simulation steps",
    )
    parser.add_argument("--backend", default="pymunk")
    parser.add_argument("--out", type=Path, help="also write the table into this markdown file's measured block")
    parser.add_argument("--json", type=Path, help='also write {"j_scale": {"command", "rows"}} to this file')
    args = parser.parse_args(argv)
    start = time.time()
    rows = j_scale_rows(args.episodes, args.seed, tuple(args.periods), args.backend)
    table = markdown_table(rows)
    stamp = (
        f"Measured by `python -m trikaya_lite.experiment.j_scale --episodes {args.episodes} --seed {args.seed}"
        f" --periods {' '.join(map(str, args.periods))}` ({args.backend}; {_machine()}, "
        f"Python {platform.python_version()}, numpy {np.__version__}; {time.time() - start:.0f} s)."
    )
    print(table)
    print()
    print(stamp)
    if args.out is not None:
        _write_block(args.out, table + "\n\n" + stamp)
    if args.json is not None:
        args.json.write_text(json.dumps({"j_scale": {"command": stamp, "rows": rows}}, indent=1) + "\n")
    return 0


def _machine() -> str:
    """The CPU's model name and core count, for the table's stamp."""
    try:
        names = [
            line.split(":", 1)[1].strip()
            for line in Path("/proc/cpuinfo").read_text().splitlines()
            if line.startswith("model name")
        ]
    except OSError:
        names = []
    return f"{names[0] if names else platform.processor() or platform.machine()}, {os.cpu_count()} cores"


BEGIN, END = "<!-- j_scale table: begin -->", "<!-- j_scale table: end -->"


def _write_block(path: Path, block: str) -> None:
    """Replace the text between the BEGIN and END markers of ``path`` (or create the file with them)."""
    text = path.read_text() if path.exists() else f"{BEGIN}\n{END}\n"
    if BEGIN not in text or END not in text:
        raise ValueError(f"{path} lacks the markers {BEGIN} and {END}")
    head, rest = text.split(BEGIN, 1)
    tail = rest.split(END, 1)[1]
    path.write_text(f"{head}{BEGIN}\n{block}\n{END}{tail}")


if __name__ == "__main__":
    raise SystemExit(main())
