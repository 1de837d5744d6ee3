"""What a run cost and what its policies did (notebooks 06-08): Tables 5.6-5.12 and outcome tables.

A study module by theme (see :mod:`.returns` for the split): the resource columns of a pipeline summary
(:func:`resource_rows`, :func:`resource_table`), the outcome measures of agents and reference policies over
evaluation episodes (:func:`outcomes`, :func:`outcome_table`, :func:`format_outcome`: "no hit" where a
hit-only measure is undefined), shown as a pandas-free :class:`Table`.
"""

from __future__ import annotations

import html
from dataclasses import dataclass

import numpy as np

from ..experiment.analysis import BRANCHES
from ..experiment.analysis import reduction_percent, relative_speed_up
from ..pretrained import make_for
from .replays import _policy
from .returns import LABELS

__all__ = [
    "NO_HIT",
    "RESOURCE_COLUMNS",
    "Table",
    "format_outcome",
    "outcome_table",
    "outcomes",
    "resource_rows",
    "resource_table",
]


# ---------------------------------------------------------------------------------- resource table
def _duration(seconds: float) -> str:
    if seconds >= 3600:
        return f"{int(seconds // 3600)} h {int(seconds % 3600 // 60):02d} m"
    if seconds >= 120:
        return f"{seconds / 60:.1f} min"
    return f"{seconds:.1f} s"


def resource_rows(summary: dict) -> list[dict]:
    """One row per branch with the columns of Tables 5.6-5.12, measured in this run.

    Relative speed-up = 100 (t_full / t_branch - 1) per epoch (Table 5.6: 7.4 min vs 2.5 min is +197 %);
    parameter reduction = 100 (1 - N_branch / N_full) over actor and critic; layer-size reduction =
    100 (1 - sum of the actor's hidden sizes / the full actor's), the reduction Table 5.1 and the thesis's
    resource tables print (99 % for [1, 1] out of [100, 100]).
    """
    branches = summary.get("branches") if isinstance(summary, dict) else None
    if not branches or "full" not in branches:
        raise ValueError("summary must be a pipeline summary with summary['branches']['full']")
    full = branches["full"]
    rows = []
    for b in BRANCHES:
        if b not in branches:
            continue
        r = branches[b]
        layer = reduction_percent(sum(r["actor_hidden"]), sum(full["actor_hidden"]))
        rows.append(
            {
                "branch": b,
                "label": LABELS[b],
                "actor_hidden": list(r["actor_hidden"]),
                "critic_hidden": list(r["critic_hidden"]),
                "parameters": int(r["parameters"]),
                "total_time_s": float(r["total_time_s"]),
                "time_per_epoch_s": float(r["time_per_epoch_s"]),
                "cpu_percent": r.get("cpu_percent"),
                "peak_rss_mb": r.get("peak_rss_mb"),
                "speed_up_percent": relative_speed_up(full["time_per_epoch_s"], r["time_per_epoch_s"]),
                "parameter_reduction_percent": reduction_percent(r["parameters"], full["parameters"]),
                "layer_size_reduction_percent": layer,
            }
        )
    return rows


@dataclass
class Table:
    """A small table that shows itself as HTML in a notebook and as text (markdown) elsewhere; no pandas."""

    columns: list[str]
    rows: list[list[str]]
    caption: str = ""

    def _repr_html_(self) -> str:
        head = "".join(f"<th>{html.escape(c)}</th>" for c in self.columns)
        body = "".join("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in row) + "</tr>" for row in self.rows)
        caption = f"<caption>{html.escape(self.caption)}</caption>" if self.caption else ""
        return f"<table>{caption}<thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"

    def __str__(self) -> str:
        lines = [" | ".join(self.columns), " | ".join("---" for _ in self.columns)]
        lines += [" | ".join(row) for row in self.rows]
        return "\n".join(([self.caption] if self.caption else []) + lines)


RESOURCE_COLUMNS = [
    "branch",
    "hidden (actor / critic)",
    "parameters",
    "total training time",
    "time per epoch",
    "CPU load",
    "peak memory",
    "relative speed-up",
    "parameter reduction",
    "layer-size reduction",
]


def _resource_cells(r: dict) -> list[str]:
    reference = r["branch"] == "full"
    cpu = "–" if r["cpu_percent"] is None else f"{r['cpu_percent']:.0f} %"
    memory = "–" if r["peak_rss_mb"] is None else f"{r['peak_rss_mb']:.0f} MB"
    return [
        r["label"],
        f"{r['actor_hidden']} / {r['critic_hidden']}",
        f"{r['parameters']:,}",
        _duration(r["total_time_s"]),
        _duration(r["time_per_epoch_s"]),
        cpu,
        memory,
        "(reference)" if reference else f"{r['speed_up_percent']:+.0f} %",
        "(reference)" if reference else f"{r['parameter_reduction_percent']:.1f} %",
        "(reference)" if reference else f"{r['layer_size_reduction_percent']:.0f} %",
    ]


def resource_table(summary: dict, caption: str | None = None) -> Table:
    """The resource comparison of Tables 5.6-5.12 for a pipeline summary (the columns of :func:`resource_rows`)."""
    spec = summary.get("spec", {})
    seeds = len(spec.get("seeds", [])) or summary["branches"]["full"].get("seeds", "?")
    default = (
        f"{spec.get('task', '?')}: preset {spec.get('preset', '?')}, {seeds} seed(s), backend "
        f"{spec.get('backend', '?')}; total time per seed, on the machine that ran it"
    )
    return Table(
        RESOURCE_COLUMNS, [_resource_cells(r) for r in resource_rows(summary)], default if caption is None else caption
    )


def outcome_table(table: dict[str, dict], keys: list[str] | None = None, caption: str = "") -> Table:
    """:func:`outcomes` as a :class:`Table`, one row per policy (``keys``: the columns; default all)."""
    if not table:
        raise ValueError("outcome_table needs at least one row")
    keys = list(next(iter(table.values()))) if keys is None else keys
    rows = [
        [LABELS.get(name, name)] + [format_outcome(k, values.get(k, float("nan"))) for k in keys]
        for name, values in table.items()
    ]
    return Table(["policy"] + keys, rows, caption)


NO_HIT = ("time_to_hit",)  # outcome measures defined only for an episode with a hit (NaN otherwise)


def format_outcome(key: str, value) -> str:
    """One outcome measure for a reader: ``"no hit"`` where a hit-only measure is undefined, "–" for another
    missing value, else three significant digits (never the string ``nan``)."""
    value = float(value)
    if np.isfinite(value):
        return f"{value:.3g}"
    return "no hit" if key in NO_HIT else "–"


def _nan_mean(values) -> float:
    """The mean of the finite values (e.g. the time to the hit over the episodes that had one), NaN if none."""
    finite = [float(v) for v in values if np.isfinite(v)]
    return float(np.mean(finite)) if finite else float("nan")


def outcomes(
    task: str,
    agents: dict,
    episodes: int,
    seed: int = 12345,
    backend: str = "pymunk",
    csm: bool = True,
    references: bool = True,
) -> dict[str, dict]:
    """J, R and the task's outcome measures (hits, goals, ...: ``Task.episode_info``) of every agent and, with
    ``references``, of the task's reference policies, averaged over ``episodes`` evaluation episodes from the
    start states ``seed, seed + 1, ...`` (as the pipeline evaluates). Each policy gets an env of its own (a
    reference policy is built for the env it drives: scripted ones read its controller)."""
    from .. import make
    from ..experiment.evaluate import rollout
    from ..metrics import compute_metrics

    def score(env, policy) -> dict:
        records = rollout(env, policy, episodes, seed=seed)
        metrics = compute_metrics(records, env.unwrapped.task.gamma)
        keys = [
            k for k, v in records[0].outcome.items() if k != "has_hit" and isinstance(v, (int, float, np.floating))
        ]  # has_hit: a per-step flag
        env.close()
        return {"J": metrics.J, "R": metrics.R, **{k: _nan_mean([r.outcome[k] for r in records]) for k in keys}}

    table = {
        name: score(make_for(task, agent, backend=backend, csm=csm), _policy(agent)) for name, agent in agents.items()
    }
    if references:  # in the env the agents trained in (shipped agents carry its settings, pretrained.make_for)
        settings = next((getattr(agent, "env_settings", {}) for agent in agents.values()), {})
        probe = make(task, backend=backend, csm=csm, **settings)
        for name in probe.task.reference_policies(probe):
            env = make(task, backend=backend, csm=csm, **settings)
            table[name] = score(env, env.task.reference_policies(env)[name])
    return table
