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
    """The manifest's ``regenerate`` commands, then each reshipped task's, every absolute path cut to its part
    inside the repository."""
    m = pretrained.manifest()
    commands = [*m.get("regenerate", [])]
    for info in m.get("reshipped", {}).values():
        commands += [c for c in info.get("regenerate", []) if c not in commands]
    return [_MACHINE_PATH.sub("", command) for command in commands]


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


def _budget(entries) -> str:
    budgets = {(e["config"]["epochs"], e["config"]["steps_per_epoch"]) for _, _, e in entries if "config" in e}
    return "; ".join(f"{epochs} epochs x {steps:,} steps" for epochs, steps in sorted(budgets)) or "unrecorded"


def _settings(entries) -> str:
    """The env settings beyond backend and csm the agents trained with (the manifest's ``env``), in words."""
    rates = {e.get("env", {}).get("atacom_rate", "control") for _, _, e in entries}
    return "ATACOM " + " / ".join(
        "at every physics step" if r == "physics" else "once per control period" for r in sorted(rates)
    )


def _reshipped_sentence(task: str, info: dict, entries) -> str:
    """One task's agents replaced from its decisive re-run (``manifest["reshipped"]``), in a sentence."""
    choice = info.get("choice", {})
    why = (
        " (the seed nearest the middle of the "
        f"{choice['seeds']} seeds' held-out scores on every branch, among the {choice['candidates']} whose "
        "checkpoints were kept: "
        + ", ".join(
            f"{b} {choice['seed_J'][b]:.1f} against a median {choice['median_J'][b]:.1f}" for b in choice["seed_J"]
        )
        + ")"
        if isinstance(choice.get("seed_J"), dict)
        else ""
    )
    return (
        f"`{task}`'s agents and logs come from its decisive re-run (`{info.get('from', 'unrecorded')}`), "
        f"shipped on {_day(info.get('built'))} at commit `{_commit(info.get('git_commit'))}`: seed "
        f"{info.get('seed')}'s `{info.get('checkpoint', 'last')}` agent of each branch{why}; preset "
        f"{_listed(e.get('preset') for _, _, e in entries)}, {_budget(entries)} per run, {_settings(entries)}; logs "
        f"of its {len(pretrained.manifest().get('seeds_in_logs', {}).get(task, []))} seeds."
    )


def shipped_provenance(tasks=None) -> str:
    """A markdown paragraph on what produced the shipped data of ``tasks`` (None: every task), from the manifest."""
    m = pretrained.manifest()
    reshipped = m.get("reshipped", {})
    every = _entries(tasks)
    entries = [x for x in every if x[0] not in reshipped]
    names = sorted({task for task, _, _ in entries})
    seeds = {task: m.get("seeds_in_logs", {}).get(task, []) for task in names}
    lines = []
    if entries:
        lines.append(
            f"**Where the shipped data come from** (read from `trikaya_lite/pretrained/data/manifest.json`): "
            f"the agents and logs of {', '.join(f'`{t}`' for t in names)} were built on {_day(m.get('built'))} at "
            f"commit `{_commit(m.get('git_commit'))}`, preset {_listed(e.get('preset') for _, _, e in entries)}, "
            f"engine {_listed(e.get('backend') for _, _, e in entries)}, {_budget(entries)} per run, "
            f"{_settings(entries)}; logs of seeds "
            + (
                f"{list(next(iter(seeds.values())))}" + (" for each" if len(seeds) > 1 else "")
                if len({tuple(s) for s in seeds.values()}) == 1
                else "; ".join(f"{list(s)} ({t})" for t, s in seeds.items())
            )
            + f"; the agent shipped per branch is seed {m.get('shipped_seed', 0)}'s "
            f"`{_listed(e.get('checkpoint') for _, _, e in entries).strip('`')}` checkpoint."
        )
    for task in sorted({t for t, _, _ in every if t in reshipped}):
        sentence = _reshipped_sentence(task, reshipped[task], [x for x in every if x[0] == task])
        lines.append(sentence if lines else "**Where the shipped data come from** (the manifest): " + sentence)
    lines[-1] += " " + controller_sentence(sorted({t for t, _, _ in every}))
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
