"""Wall time of a whole sweep on this machine, e.g. the main classroom sweep (issue 17's "in <= 25 min on 2 cores").

    python benchmarks/sweep_time.py                                          # main.yaml as committed (numpy update)
    python benchmarks/sweep_time.py --update-backend auto                    # tickets on the compiled loop
    python benchmarks/sweep_time.py --update-backend compiled --lockstep     # one worker per cell, seeds together
    python benchmarks/sweep_time.py --tasks circular_track --seeds 0 1       # a part of the grid
    python benchmarks/sweep_time.py --preset test --seeds 0 --workers 1      # a smoke run (a minute)

Runs the sweep file's grid (default ``trikaya_lite/pretrained/sweeps/main.yaml``) into a temporary folder with
``--workers`` processes (default 2), so nothing committed is touched and nothing is skipped, and prints the wall
time, the CPU time of every run from its logs (``analysis.run_resources``) and the final J medians per cell, so
that a faster configuration can be seen to learn the same. Lockstep on the compiled update gives each seed the
numbers of its plain run bit for bit (``tests/test_lockstep.py``); on the numpy update, to ~1e-6 where BLAS rounds
stacked and single products differently (AMD EPYC). The machine should be otherwise idle: the sweep uses every
worker it is given.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine

from trikaya_lite.experiment.analysis import BRANCHES, run_resources
from trikaya_lite.experiment.logs import read_log
from trikaya_lite.experiment.sweep import load_sweep, run_sweep

MAIN = Path(__file__).resolve().parent.parent / "trikaya_lite" / "pretrained" / "sweeps" / "main.yaml"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sweep", default=str(MAIN), help="the sweep file (default: main.yaml)")
    parser.add_argument(
        "--update-backend",
        choices=("numpy", "compiled", "auto"),
        help="override the file's update backend (default: the file's)",
    )
    parser.add_argument("--lockstep", action="store_true", help="one job per cell, its seeds in lockstep")
    parser.add_argument("--tasks", nargs="+", help="a subset of the file's tasks")
    parser.add_argument("--seeds", nargs="+", type=int, help="a subset of the file's seeds")
    parser.add_argument("--workers", type=int, default=2, help="worker processes (default %(default)s)")
    parser.add_argument("--preset", help="override the file's preset (e.g. test, for a smoke run)")
    args = parser.parse_args()
    sweep = load_sweep(args.sweep)
    data = sweep.to_dict()
    if args.update_backend:
        data["overrides"] = {**data.get("overrides", {}), "update_backend": args.update_backend}
    data.update({k: v for k, v in (("tasks", args.tasks), ("seeds", args.seeds), ("preset", args.preset)) if v})
    data.update(lockstep=args.lockstep, out=tempfile.mkdtemp(prefix="sweep_time_"))
    sweep = load_sweep(data)
    cells = sweep.cells()
    print(f"machine: {machine()}; load average at start {os.getloadavg()[0]:.2f}")
    print(
        f"sweep {Path(args.sweep).name}: {len(cells)} cells x {len(sweep.seeds)} seeds, update "
        f"{data.get('overrides', {}).get('update_backend', 'auto')}, lockstep {args.lockstep}, "
        f"{args.workers} workers, into {sweep.out}"
    )
    start = time.perf_counter()
    summary = run_sweep(sweep, workers=args.workers, quiet=True)
    wall = time.perf_counter() - start
    print(
        f"{'cell':<32}{'seed':>5}"
        + "".join(f"{b + ' CPU s':>19}" for b in BRANCHES)
        + "".join(f"{b + ' final J':>21}" for b in BRANCHES)
    )
    cpu_total = 0.0
    for name in cells:
        for seed in sweep.seeds:
            logs = {b: read_log(Path(sweep.out) / name / f"seed_{seed}" / b) for b in BRANCHES}
            cpu = {b: run_resources(rows)["cpu_time_s"] for b, rows in logs.items()}
            cpu_total += sum(cpu.values())
            print(
                f"{name:<32}{seed:>5}"
                + "".join(f"{cpu[b]:>19.0f}" for b in BRANCHES)
                + "".join(f"{logs[b][-1]['J']:>21.2f}" for b in BRANCHES)
            )
    print(f"runs: {summary['runs']}; failed: {sorted(summary['failed']) or 'none'}")
    print(
        f"wall time {wall / 60:.1f} min on {args.workers} workers; CPU time of the runs' epochs {cpu_total / 60:.1f} "
        f"min (IMP's pruning and the reports not included); load average at end {os.getloadavg()[0]:.2f}"
    )


if __name__ == "__main__":
    main()
