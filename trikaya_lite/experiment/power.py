"""How many seeds each claim needs (docs/protocol.md), from the committed pilot runs and the protocol.

::

    python -m trikaya_lite.experiment.power [--main DIR] [--csm-off DIR] [--hours H] [--workers N]

Per claim of the protocol and task: the pilot's per-seed values of the claim's metric (the protocol's last-k
score, :func:`.analysis.last_k_mean`, on the logs' evaluation states), the SD of the paired difference (for
Hypothesis 1: of one CSM-off gap minus one CSM-on gap) and its chi-square upper confidence bound
(:func:`.stats.sd_upper_bound`, the protocol's ``sd_confidence``); then the seeds the protocol's test needs for its
``power`` at ``alpha`` (:func:`.stats.seeds_needed`) at the thesis's effect and at half of it ('greater'), or at
the margin and half of it when the truth is 0 (parity, non-inferiority); and what those seeds cost in wall time on
the protocol's workers, from the committed runs' costs (:mod:`.planner`). A count whose runs exceed the protocol's
budget gets the largest affordable n instead and the minimum detectable effect (or margin) at that n.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import stats
from .analysis import cell_data, csm_off_full_gain
from .planner import _duration, _makespan, cost_of
from .protocol import Claim, Protocol, load_protocol
from .sweep import complete_cells

__all__ = ["PowerRow", "power_rows", "format_rows", "main"]

RESULTS_DIR = Path(__file__).resolve().parent.parent / "pretrained" / "results"
LABEL = {
    "circular_track": "Circular Track",
    "planar_hit": "Planar Hit",
    "planar_defend": "Planar Defend",
    "iiwa_hit": "IIWA Hit",
}


@dataclass
class PowerRow:
    claim: str
    task: str
    kind: str
    n_pilot: int
    sd: float
    sd_bound: float
    effect: float | None  # the thesis's effect ('greater') or the margin (parity, non-inferiority)
    effect_label: str
    needed: dict  # {"full": n, "half": n} at effect and effect / 2 (None: not reached)
    seconds_per_seed: float | None
    cost_s: dict  # {"full": s, "half": s}: the runs' wall time on the protocol's workers
    affordable_n: int | None  # the largest n within the budget, when a count exceeds it
    mde: float | None  # the minimum detectable effect / margin at affordable_n
    two_sample: bool


def _cells(folder: Path) -> dict:
    """{(task, csm): (spec, cell data)} of a sweep folder's cells with at least one complete seed."""
    if folder is None or not (Path(folder) / "sweep.json").is_file():
        return {}
    return {
        (spec.task, spec.csm): (spec, cell_data(cell_dir, seeds))
        for _, spec, cell_dir, seeds in complete_cells(folder)
        if seeds
    }


def _values(data: dict, arm: str, metric: str) -> np.ndarray:
    return np.asarray(data[arm][f"score_{metric}" if metric in ("J", "R", "C_max") else metric], dtype=float)


def _wall(seconds: list[float], workers: int) -> float:
    return _makespan(seconds, workers)


def _affordable(per_seed: list[float], budget_s: float, workers: int, limit: int = 10_000) -> int:
    """The largest n whose runs (n of each per-seed cost in ``per_seed``) fit in ``budget_s`` on ``workers``."""
    n = 0
    while n < limit and _wall(per_seed * (n + 1), workers) <= budget_s:
        n += 1
    return n


def _row(
    protocol: Protocol,
    claim: Claim,
    task: str,
    diffs: np.ndarray | None,
    sd: float,
    n_pilot: int,
    per_seed: list[float | None],
    effect: float | None,
    effect_label: str,
    two_sample: bool,
) -> PowerRow:
    bound = stats.sd_upper_bound(sd, n_pilot, protocol.sd_confidence) if sd > 0 else 0.0
    workers, budget = protocol.budget_workers, protocol.budget_hours * 3600
    measured = all(s is not None for s in per_seed)
    seconds = float(sum(per_seed)) if measured else None
    needed, cost = {}, {}
    for key, scale in (("full", 1.0), ("half", 0.5)):
        if effect is None or bound == 0:
            needed[key] = None
        elif claim.kind == "greater":
            needed[key] = stats.seeds_needed(
                abs(effect) * scale, bound, protocol.alpha, protocol.power, "greater", two_sample=two_sample
            )
        else:
            needed[key] = stats.seeds_needed(
                0.0, bound, protocol.alpha, protocol.power, claim.kind, margin=effect * scale, two_sample=two_sample
            )
        cost[key] = _wall(list(per_seed) * needed[key], workers) if (measured and needed[key]) else None
    over = measured and any(c is None or c > budget for c in cost.values()) and bound > 0
    affordable = _affordable(list(per_seed), budget, workers) if over else None
    mde = (
        stats.min_detectable_effect(affordable, bound, protocol.alpha, protocol.power, claim.kind, two_sample)
        if affordable and affordable >= 2
        else None
    )
    return PowerRow(
        claim.name,
        task,
        claim.kind,
        n_pilot,
        sd,
        bound,
        effect,
        effect_label,
        needed,
        seconds,
        cost,
        affordable,
        mde,
        two_sample,
    )


def power_rows(
    main: Path = RESULTS_DIR / "main", csm_off: Path | None = RESULTS_DIR / "csm_off", protocol: Protocol | None = None
) -> list[PowerRow]:
    """One :class:`PowerRow` per claim and task that the pilot sweeps (``main``, ``csm_off``) can size."""
    protocol = protocol or load_protocol()
    on, off = _cells(main), _cells(csm_off)
    rows = []
    for claim in protocol.claims.values():
        for task in claim.tasks:
            if claim.name == "hypothesis_1" or claim.a.startswith("csm_"):
                if (task, True) not in on or (task, False) not in off:
                    continue
                (spec_on, d_on), (spec_off, d_off) = on[(task, True)], off[(task, False)]
                gaps = {
                    side: _values(d, "full", claim.metric) - _values(d, "ticket", claim.metric)
                    for side, d in (("on", d_on), ("off", d_off))
                }
                n = min(gaps["on"].size, gaps["off"].size)
                sd = float(np.sqrt(gaps["on"].var(ddof=1) + gaps["off"].var(ddof=1)))
                effect = csm_off_full_gain(d_off) if claim.thesis_delta == "csm_off_full_gain" else None
                per_seed = [cost_of(spec_on)[0], cost_of(spec_off)[0]]
                rows.append(_row(protocol, claim, task, None, sd, n, per_seed, effect, "Full's gain without CSM", True))
                continue
            if (task, True) not in on:
                continue
            spec, data = on[(task, True)]
            diffs = _values(data, claim.a, claim.metric) - _values(data, claim.b, claim.metric)
            sd = float(diffs.std(ddof=1))
            if claim.kind == "greater":
                effect = protocol.thesis_delta(claim, task)
                label = (
                    f"thesis {protocol.thesis_delta_source(claim, task)}"
                    if effect is not None
                    else "no number in the thesis"
                )
            else:
                try:
                    effect = protocol.margin(claim, task, data["reference"])
                except ValueError:  # a cell without reference policies has no J range for a margin
                    effect = None
                label = "margin" if effect is not None else "no reference policies for the margin"
            rows.append(_row(protocol, claim, task, diffs, sd, diffs.size, [cost_of(spec)[0]], effect, label, False))
    return rows


def _n(n: int | None) -> str:
    return "—" if n is None else str(n)


def format_rows(rows: list[PowerRow], protocol: Protocol | None = None) -> str:
    """The power analysis as a markdown table and the per-task seed counts the main sweep needs."""
    protocol = protocol or load_protocol()
    limit = f"{protocol.budget_hours:g} h on {protocol.budget_workers} workers"
    lines = [
        (
            f"Seeds for {protocol.power:.0%} power at alpha {protocol.alpha:g} (protocol v{protocol.version}); SD: "
            f"the pilot's, bound: its {protocol.sd_confidence:.0%} chi-square upper bound, which the counts use; "
            f"wall time of the runs on the protocol's budget ({limit}) at the committed runs' measured speed."
        ),
        "",
        "| claim | task | pilot n | SD (bound) | effect sized for | n at it / at half | wall time at it / at "
        "half | within the budget: largest n → minimum detectable effect |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        effect = "—" if r.effect is None else f"{r.effect:.3g} ({r.effect_label})"
        if r.effect is None:
            effect = f"— ({r.effect_label})"
        budget = (
            "fits"
            if r.affordable_n is None and r.needed["full"] is not None
            else f"n = {r.affordable_n} → {r.mde:.3g}"
            if r.mde is not None
            else f"n = {r.affordable_n}"
            if r.affordable_n is not None
            else "—"
        )
        lines.append(
            f"| {protocol.claims[r.claim].label} | {LABEL.get(r.task, r.task)} | {r.n_pilot} | "
            f"{r.sd:.3g} ({r.sd_bound:.3g}) | {effect} | {_n(r.needed['full'])} / {_n(r.needed['half'])} "
            f"| {_duration(r.cost_s['full'])} / {_duration(r.cost_s['half'])} | {budget} |"
        )
    for claim in protocol.claims.values():  # the whole main sweep at the counts of each claim sized on the thesis
        sized = [
            r
            for r in rows
            if r.claim == claim.name
            and isinstance(claim.thesis_delta, tuple)
            and r.seconds_per_seed is not None
            and None not in r.needed.values()
        ]
        if not sized:
            continue
        walls = {
            key: _wall([r.seconds_per_seed for r in sized for _ in range(r.needed[key])], protocol.budget_workers)
            for key in ("full", "half")
        }
        counts = {key: ", ".join(f"{LABEL.get(r.task, r.task)} {r.needed[key]}" for r in sized) for key in walls}
        lines += [
            "",
            (
                f"The main sweep at the seeds that size '{claim.label}' at the thesis's effect ({counts['full']}) "
                f"takes {_duration(walls['full'])} on {protocol.budget_workers} workers; at half of it "
                f"({counts['half']}) {_duration(walls['half'])}."
            ),
        ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m trikaya_lite.experiment.power", description=__doc__.split("\n")[0])
    parser.add_argument("--main", default=str(RESULTS_DIR / "main"), help="the pilot's main sweep folder")
    parser.add_argument("--csm-off", default=str(RESULTS_DIR / "csm_off"), help="the pilot's CSM-off sweep folder")
    parser.add_argument("--protocol", default=None, help="the protocol file (default: the committed one)")
    args = parser.parse_args(argv)
    protocol = load_protocol(args.protocol)
    print(format_rows(power_rows(Path(args.main), Path(args.csm_off), protocol), protocol))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
