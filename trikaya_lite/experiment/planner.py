"""The sweep planner (docs/sweeps.md): what a sweep file will cost, per cell, before anything runs.

::

    python -m trikaya_lite sweep SWEEP_FILE --dry-run [--workers N]
    python -m trikaya_lite.experiment.planner SWEEP_FILE [--workers N] [--seeds N]

A run (one cell, one seed: Full, the pruning, Ticket, Random Short) costs what the committed runs of the same cell
cost: per seed, the wall time of its three branch logs (every epoch, the warm-up's included) plus the pruning,
which IMP spends training Full for ``rounds_run x epochs_between`` epochs (estimated at Full's mean training
seconds per epoch; OSMP prunes in one step and costs nothing here). A cell is "the same" when everything but its
seeds matches (:func:`cell_key`); without such a cell, one of the same network and task at another budget is scaled
by the ratio of environment steps (epochs x steps per epoch + warm-up), and said so; without that, the committed cell
of the same task, engine, manifold and network that differs from it in the fewest settings is scaled the same way,
and the plan names the settings it differs in (a rough estimate: an ATACOM rate or TD3's twin critics change the cost
per step; the cell's own first committed seed replaces it); else the cell is "not measured".
A cell scored by the protocol (``heldout_score``) costs what the same cell unscored costs, plus the scoring: each
branch's last k actors on the protocol's held-out episodes, estimated from the branch's own per-epoch evaluation
time (``episodes_per_test`` episodes) scaled by k x episodes / episodes_per_test.
The runs still to do (the sweep resumes: complete runs are skipped) go to ``workers`` processes longest first
(the LPT rule); with more workers than cores each run slows by workers / cores. The committed runs were timed two
at a time on two shared cores, which is what the estimate assumes.
"""

from __future__ import annotations

import argparse
import functools
import json
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .analysis import BRANCHES, run_resources, trained_rows
from .logs import read_log
from .protocol import load_protocol
from .sweep import SweepSpec, complete_cells, load_sweep, run_is_complete

__all__ = ["CellPlan", "cell_key", "measured_costs", "per_seed_cost", "plan", "print_plan", "main"]

RESULTS_DIR = Path(__file__).resolve().parent.parent / "pretrained" / "results"


def cell_key(spec) -> str:
    """What makes two cells the same experiment for their cost: the spec without its seeds (and without the
    held-out score, whose cost is added on its own: :func:`scoring_cost`)."""
    return json.dumps({k: v for k, v in spec.to_dict().items() if k not in ("seeds", "heldout_score")}, sort_keys=True)


def _shape_key(spec) -> str:
    """The same network on the same task, at any budget: the spec without seeds, preset and budget overrides."""
    budget = {"epochs", "steps_per_epoch", "warmup", "episodes_per_test"}
    d = {k: v for k, v in spec.to_dict().items() if k not in ("seeds", "preset", "heldout_score")}
    d["overrides"] = {k: v for k, v in d.get("overrides", {}).items() if k not in budget}
    return json.dumps(d, sort_keys=True)


def _steps(spec) -> int:
    c = spec.full_config()
    return c.epochs * c.steps_per_epoch + c.warmup


def per_seed_cost(spec, cell_dir: Path, seed: int) -> float:
    """Wall seconds of one complete run of a cell: its three branch logs plus IMP's training rounds (estimated).

    A held-out score's evaluation is not in the logs (it runs after training): :func:`cost_of` adds its estimate."""
    seed_dir = Path(cell_dir) / f"seed_{seed}"
    logs = {b: read_log(seed_dir / b) for b in BRANCHES}
    total = sum(run_resources(rows)["total_time_s"] for rows in logs.values())
    found = json.loads((seed_dir / "pruning.json").read_text())
    if found.get("method") == "imp":
        train = [row["train_time_s"] for row in trained_rows(logs["full"])]
        total += found.get("rounds_run", spec.rounds) * spec.epochs_between * float(np.mean(train))
    return float(total)


def evaluation_s(spec, cell_dir: Path, seed: int) -> float:
    """Wall seconds of one training evaluation (``episodes_per_test`` episodes) per branch, summed over the branches."""
    seed_dir = Path(cell_dir) / f"seed_{seed}"
    return float(sum(np.mean([row["eval_time_s"] for row in trained_rows(read_log(seed_dir / b))]) for b in BRANCHES))


def scoring_cost(spec, evaluation_seconds: float) -> float:
    """Estimated wall seconds of the protocol's score of one seed's branches (0 for a cell without it): each
    branch's last k actors on the held-out episodes, at its training evaluation's cost per episode."""
    if not spec.heldout_score:
        return 0.0
    protocol = load_protocol()
    per_test = spec.full_config().episodes_per_test
    return evaluation_seconds * min(protocol.last_k, spec.full_config().epochs) * protocol.episodes / per_test


@dataclass
class Measured:
    seconds: float  # mean wall seconds per seed (without a held-out score)
    seeds: int  # how many committed runs it rests on
    source: str  # the sweep folder and cell it comes from
    steps: int  # the cell's environment steps per branch (for scaling)
    evaluation_s: float  # mean wall seconds of one training evaluation, summed over the branches


def _kin_key(spec) -> tuple:
    """The same task, engine, manifold and network: cells whose cost per step is comparable at all."""
    return spec.task, spec.backend, spec.csm, tuple(spec.hidden)


def _differences(a: dict, b: dict) -> list[str]:
    """The settings (``overrides.<key>`` for an override) in which two cells' dicts differ, seeds and budget aside."""
    skip = {"seeds", "preset", "heldout_score"}
    budget = {"epochs", "steps_per_epoch", "warmup", "episodes_per_test"}
    keys = sorted((set(a) | set(b)) - skip - {"overrides"})
    out = [k for k in keys if a.get(k) != b.get(k)]
    oa, ob = a.get("overrides", {}), b.get("overrides", {})
    out += [f"overrides.{k}" for k in sorted((set(oa) | set(ob)) - budget) if oa.get(k) != ob.get(k)]
    return out


@functools.lru_cache(maxsize=4)
def _measured(results_dir: str) -> tuple[dict, dict, dict]:
    exact, shape, kin = {}, {}, {}
    for sweep_json in sorted(Path(results_dir).glob("*/sweep.json")):
        folder = sweep_json.parent
        for name, spec, cell_dir, seeds in complete_cells(folder):
            if not seeds:
                continue
            seconds = [per_seed_cost(spec, cell_dir, s) for s in seeds]
            evaluations = [evaluation_s(spec, cell_dir, s) for s in seeds]
            m = Measured(
                float(np.mean(seconds)), len(seeds), f"{folder.name}/{name}", _steps(spec), float(np.mean(evaluations))
            )
            for table, key in ((exact, cell_key(spec)), (shape, _shape_key(spec))):
                if key not in table or table[key].seeds < m.seeds:
                    table[key] = m
            kin.setdefault(_kin_key(spec), []).append((spec.to_dict(), m))
    return exact, shape, kin


def measured_costs(results_dir: str | Path = RESULTS_DIR) -> tuple[dict, dict, dict]:
    """The committed runs' costs: ({cell_key: Measured}, {shape key: Measured}), the cell with most seeds kept, and
    {(task, backend, csm, hidden): [(cell dict, Measured), ...]} for the rough estimate."""
    return _measured(str(Path(results_dir).resolve()))


def cost_of(spec, results_dir: str | Path = RESULTS_DIR) -> tuple[float | None, str]:
    """(wall seconds per seed, where the number comes from) for a cell's PipelineSpec; (None, why) if unmeasured."""
    exact, shape, kin = measured_costs(results_dir)
    scored = " + the held-out score" if spec.heldout_score else ""
    if cell_key(spec) in exact:
        m = exact[cell_key(spec)]
        return m.seconds + scoring_cost(spec, m.evaluation_s), f"{m.source} ({m.seeds} runs){scored}"
    if _shape_key(spec) in shape:
        m = shape[_shape_key(spec)]
        factor = _steps(spec) / m.steps
        seconds = m.seconds * factor + scoring_cost(spec, m.evaluation_s)
        return seconds, f"{m.source} ({m.seeds} runs) x {factor:.2f} (environment steps){scored}"
    if _kin_key(spec) in kin:
        mine = spec.to_dict()
        # fewest differing settings first, then the most seeds, then the folder's name (a stable choice)
        d, m = min(kin[_kin_key(spec)], key=lambda dm: (len(_differences(mine, dm[0])), -dm[1].seeds, dm[1].source))
        factor = _steps(spec) / m.steps
        seconds = m.seconds * factor + scoring_cost(spec, m.evaluation_s)
        differs = ", ".join(_differences(mine, d))
        return seconds, (
            f"rough: {m.source} ({m.seeds} runs) x {factor:.2f} (environment steps){scored}; differs in {differs}"
        )
    return None, "not measured: no committed cell of this task and network"


@dataclass
class CellPlan:
    name: str
    seeds: int  # seeds in the sweep
    to_run: int  # seeds not yet complete
    per_seed_s: float | None
    source: str

    @property
    def cpu_s(self) -> float | None:
        return None if self.per_seed_s is None else self.per_seed_s * self.to_run


def _makespan(jobs: list[float], workers: int) -> float:
    """The wall time of ``jobs`` (seconds each) on ``workers`` processes, longest first to the least loaded."""
    loads = np.zeros(workers)
    for job in sorted(jobs, reverse=True):
        loads[np.argmin(loads)] += job
    return float(loads.max()) if jobs else 0.0


def plan(
    sweep: SweepSpec | str | Path,
    workers: int | None = None,
    cores: int | None = None,
    results_dir: str | Path = RESULTS_DIR,
    seeds: int | None = None,
) -> dict:
    """Per cell of ``sweep`` its seconds per seed, seeds to run and the runs' total; and the sweep's expected
    wall time on ``workers`` processes (default: one per core) of ``cores``. ``seeds``: plan that many seeds per
    cell instead of the file's (0..seeds-1, the committed ones counted as done)."""
    sweep = load_sweep(sweep) if not isinstance(sweep, SweepSpec) else sweep
    cores = cores or os.cpu_count() or 1
    workers = workers or cores
    out = Path(sweep.out)
    cells, jobs = [], []
    for name, spec in sweep.cells().items():
        wanted = list(range(seeds)) if seeds is not None else list(spec.seeds)
        todo = [s for s in wanted if not run_is_complete(spec, out / name, s)]
        seconds, source = cost_of(spec, results_dir)
        cells.append(CellPlan(name, len(wanted), len(todo), seconds, source))
        if seconds is not None:
            if sweep.lockstep and todo:
                jobs.append(seconds * len(todo))  # one job per cell; lockstep's saving is not counted
            else:
                jobs += [seconds] * len(todo)
    slowdown = max(1.0, workers / cores)
    wall = _makespan([j * slowdown for j in jobs], workers)
    unmeasured = [c.name for c in cells if c.per_seed_s is None and c.to_run]
    return {
        "cells": cells,
        "workers": workers,
        "cores": cores,
        "wall_s": wall,
        "unmeasured": unmeasured,
        "runs": sum(c.to_run for c in cells),
        "cpu_s": float(sum(c.cpu_s or 0.0 for c in cells)),
    }


def _duration(seconds: float | None) -> str:
    if seconds is None:
        return "—"
    return f"{seconds / 3600:.1f} h" if seconds >= 3600 else f"{seconds / 60:.1f} min"


def format_plan(p: dict, title: str = "") -> str:
    """The plan as a markdown table and a closing line."""
    lines = [
        f"Plan{f' of {title}' if title else ''}: {p['runs']} run(s) to do on {p['workers']} worker(s), "
        f"{p['cores']} core(s)",
        "",
        "| cell | seeds | to run | per seed | runs' total | measured on |",
        "|---|---|---|---|---|---|",
    ]
    for c in p["cells"]:
        lines.append(
            f"| {c.name} | {c.seeds} | {c.to_run} | {_duration(c.per_seed_s)} | {_duration(c.cpu_s)} | {c.source} |"
        )
    lines += [
        "",
        f"Expected wall time: {_duration(p['wall_s'])}"
        + (f" (without the unmeasured cells: {', '.join(p['unmeasured'])})" if p["unmeasured"] else "")
        + ".",
    ]
    return "\n".join(lines)


def print_plan(sweep_file: str | Path, workers: int | None = None, seeds: int | None = None) -> int:
    """The ``sweep --dry-run`` hook: print the plan of ``sweep_file``; nothing runs."""
    print(format_plan(plan(sweep_file, workers, seeds=seeds), str(sweep_file)))
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m trikaya_lite.experiment.planner", description=__doc__.split("\n")[0]
    )
    parser.add_argument("sweep_file", nargs="+", help="one or more sweep files (YAML or JSON)")
    parser.add_argument("--workers", type=int, default=None, help="worker processes (default: one per core)")
    parser.add_argument("--seeds", type=int, default=None, help="plan this many seeds per cell instead of the file's")
    args = parser.parse_args(argv)
    for path in args.sweep_file:
        print(format_plan(plan(path, args.workers, seeds=args.seeds), path), end="\n\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
