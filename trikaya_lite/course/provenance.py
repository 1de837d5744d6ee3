"""What produced the shipped agents, logs and sweeps, in sentences read from the pretrained manifest.

A lecture never types where its shipped data came from (controller, slack rule, commit, date, seeds,
budget): those facts change whenever the data are rebuilt, and a typed sentence then contradicts the
manifest (``tests/test_lecture_claims.py`` fails on one). A notebook calls these functions instead:

* :func:`shipped_provenance`: one paragraph (markdown) on the build, the commands, the presets, seeds,
  budgets, engines and slack rules of the shipped agents of some tasks, and which files were refreshed
  or carried over since;
* :func:`controller_sentence`: which ATACOM slack rule the shipped agents were trained and checked with;
* :func:`regenerate_commands`: the commands that rebuild the data, with paths relative to the
  repository (the manifest records the paths of the machine that built it).
"""

from __future__ import annotations

import re

from .. import pretrained

__all__ = ["controller_sentence", "regenerate_commands", "shipped_provenance"]

_MACHINE_PATH = re.compile(r"(?<![\w.])/(?:[^\s/]+/)*?(?=trikaya_lite/)")  # "/work/sweep/" before trikaya_lite/...


def regenerate_commands() -> list[str]:
    """The manifest's ``regenerate`` commands, every absolute path cut to its part inside the repository."""
    return [_MACHINE_PATH.sub("", command) for command in pretrained.manifest().get("regenerate", [])]


def _day(stamp: str | None) -> str:
    return (stamp or "an unrecorded date")[:10]


def _commit(commit: str | None) -> str:
    return (commit or "unrecorded")[:10]


def _entries(tasks) -> list[tuple[str, str, dict]]:
    agents = pretrained.manifest()["agents"]
    tasks = sorted(agents) if tasks is None else [tasks] if isinstance(tasks, str) else list(tasks)
    unknown = [t for t in tasks if t not in agents]
    if unknown:
        raise ValueError(f"no shipped agents for task {unknown[0]!r}; shipped: {sorted(agents)}")
    return [(task, branch, entry) for task in tasks for branch, entry in agents[task].items()]


def _listed(values) -> str:
    values = sorted({str(v) for v in values})
    return ", ".join(f"`{v}`" for v in values)


def controller_sentence(tasks=None) -> str:
    """Which slack rule (Algorithm 2.1, line 10) the shipped agents of ``tasks`` (None: all) were trained and
    checked with, read from each agent's manifest entry (an entry without one predates the rule's record)."""
    entries = _entries(tasks)
    by_rule: dict[str, list[str]] = {}
    for task, branch, entry in entries:
        if entry.get("csm", True):
            by_rule.setdefault(entry.get("check", {}).get("slack", "unrecorded"), []).append(f"{task}/{branch}")
    if not by_rule:
        return "None of these shipped agents acts through ATACOM (all were trained with the CSM off)."
    if len(by_rule) == 1:
        rule, names = next(iter(by_rule.items()))
        return (
            f"All {len(names)} shipped ATACOM agents were trained and checked with the **{rule}** slack "
            f"(the manifest's `check.slack` of each agent)."
        )
    parts = "; ".join(f"the **{rule}** slack: {', '.join(names)}" for rule, names in sorted(by_rule.items()))
    return f"The shipped ATACOM agents were not all trained with one slack rule ({parts})."


def shipped_provenance(tasks=None) -> str:
    """A markdown paragraph on what produced the shipped data of ``tasks`` (None: every task), from the manifest."""
    m = pretrained.manifest()
    entries = _entries(tasks)
    names = sorted({task for task, _, _ in entries})
    seeds = {task: m.get("seeds_in_logs", {}).get(task, []) for task in names}
    budgets = {(e["config"]["epochs"], e["config"]["steps_per_epoch"]) for _, _, e in entries if "config" in e}
    budget = "; ".join(f"{epochs} epochs x {steps:,} steps" for epochs, steps in sorted(budgets)) or "unrecorded"
    lines = [
        f"**Where the shipped data come from** (read from `trikaya_lite/pretrained/data/manifest.json`): "
        f"the agents and logs of {', '.join(f'`{t}`' for t in names)} were built on {_day(m.get('built'))} at "
        f"commit `{_commit(m.get('git_commit'))}`, preset {_listed(e.get('preset') for _, _, e in entries)}, "
        f"engine {_listed(e.get('backend') for _, _, e in entries)}, {budget} per run; logs of seeds "
        + (
            f"{list(next(iter(seeds.values())))}" + (" for each" if len(seeds) > 1 else "")
            if len({tuple(s) for s in seeds.values()}) == 1
            else "; ".join(f"{list(s)} ({t})" for t, s in seeds.items())
        )
        + f"; the agent shipped per branch is seed {m.get('shipped_seed', 0)}'s "
        f"`{_listed(e.get('checkpoint') for _, _, e in entries).strip('`')}` checkpoint. " + controller_sentence(names)
    ]
    for name, info in sorted(m.get("refreshed", {}).items()):
        lines.append(
            f"`{name}` was refreshed on {_day(info.get('built'))} at commit `{_commit(info.get('git_commit'))}`."
        )
    for name in sorted(m.get("carried_over", {})):
        lines.append(pretrained.provenance_note(name))
    commands = regenerate_commands()
    if commands:
        lines.append("Rebuilt by:\n\n" + "\n".join(f"    {c}" for c in commands))
    return "\n\n".join(lines)
