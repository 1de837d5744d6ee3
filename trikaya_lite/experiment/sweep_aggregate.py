"""A sweep's aggregate: per cell and branch, the final J over the complete seeds (docs/sweeps.md).

Median, IQR, IQM and the bootstrap 95 % CI of the mean (:mod:`~trikaya_lite.experiment.stats`), and the
probability that the Ticket beats Random Short, over all seed pairs, paired seeds and by bootstrap.
"""

from __future__ import annotations

import json
from pathlib import Path

from . import stats
from .analysis import BRANCHES
from .logs import read_log
from .sweep_records import run_is_complete
from .sweep_spec import SweepSpec

__all__ = ["aggregate"]


def aggregate(sweep: SweepSpec, failures: dict | None = None) -> dict:
    """Per cell and branch: final J over the complete seeds (median, IQR, IQM, bootstrap CI) and P(Ticket > Short).

    The final J of a run is the J of its last epoch's evaluation. Branches of a cell share seeds
    and evaluation start states, so P(Ticket > Short) is given over all seed pairs, over seeds
    paired, and as a bootstrap probability of the mean.
    """
    out = Path(sweep.out)
    result = {"sweep": sweep.to_dict(), "cells": {}, "failed": dict(failures or {})}
    for name, spec in sweep.cells().items():
        done = [s for s in spec.seeds if run_is_complete(spec, out / name, s)]
        cell = {
            "task": spec.task,
            "csm": spec.csm,
            "sparsity": spec.sparsity,
            "method": spec.method,
            "algo": spec.algo,
            "hidden": list(spec.hidden),
            "seeds": list(spec.seeds),
            "complete_seeds": done,
            "branches": {},
        }
        if done:
            finals = {}
            for branch in BRANCHES:
                last = [read_log(out / name / f"seed_{s}" / branch)[-1] for s in done]
                finals[branch] = [row["J"] for row in last]
                row = stats.describe(finals[branch], sweep.n_boot, seed=0)
                row["final_R_median"] = stats.median([r["R"] for r in last])
                row["final_C_max_median"] = stats.median([r["C_max"] for r in last])
                cell["branches"][branch] = row
            for s in done:
                found = json.loads((out / name / f"seed_{s}" / "pruning.json").read_text())
                cell.setdefault("ticket_actor_hidden", {})[str(s)] = found["actor_hidden"]
            ticket, short = finals["ticket"], finals["random_short"]
            cell["p_ticket_beats_short"] = {
                "pairs": stats.prob_greater(ticket, short),
                "paired_seeds": stats.paired_prob_greater(ticket, short),
                "bootstrap": stats.bootstrap_prob_greater(ticket, short, sweep.n_boot, seed=0),
            }
        result["cells"][name] = cell
    return result
