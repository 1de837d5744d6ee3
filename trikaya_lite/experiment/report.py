"""Summaries and figures of a pipeline run: the columns of Tables 5.6-5.12 and Figs. 5.2 and 5.4.

Everything here is computed from the run's own logs and checkpoints; nothing is pasted in.
J alone says little on the Circular Track (gamma = 0.99 per 1/250 s step looks 0.4 s ahead), so
every summary also shows R, the task's reference policies on the same start states and a
dead-unit diagnostic of the small networks.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import torch

from .. import make, pruning
from .analysis import (
    BRANCH_COLOURS,
    BRANCH_LABELS,
    BRANCHES,
    box_stats,
    branch_logs,
    epoch_seconds,
    reduction_percent,
    relative_speed_up,
    run_resources,
    trained_rows,
)
from .evaluate import evaluate
from .train import latest_state, load_run_agent

__all__ = ["branch_summary", "dead_units", "reference_table", "write_report", "moving_average"]
# The branches, their labels and every statistic of a branch's logs live in .analysis; this module lays them out.


def moving_average(values, window: int = 10) -> np.ndarray:
    """The trailing moving mean over ``window`` epochs (shorter at the start), as in Section 5.2.1.1."""
    values = np.asarray(values, dtype=float)
    return np.array([values[max(0, i - window + 1) : i + 1].mean() for i in range(len(values))])


def _quartiles(values) -> dict:
    box = box_stats(values)
    return {"median": box["median"], "iqr": box["iqr"], "max": float(np.max(values))}


def branch_summary(rows_per_seed: list[list[dict]], agent) -> dict:
    """One branch over its seeds: J/R statistics over all trained epochs, costs and sizes."""
    trained = [row for rows in rows_per_seed for row in trained_rows(rows)]
    final = [rows[-1] for rows in rows_per_seed]
    costs = [run_resources(rows) for rows in rows_per_seed]
    return {
        "J": _quartiles([r["J"] for r in trained]),
        "R": _quartiles([r["R"] for r in trained]),
        "final_J_median": float(np.median([r["J"] for r in final])),
        "final_R_median": float(np.median([r["R"] for r in final])),
        "C_max_median": float(np.median([r["C_max"] for r in trained])),
        "time_per_epoch_s": epoch_seconds(rows_per_seed),
        "train_time_per_epoch_s": float(np.mean([r["train_time_s"] for r in trained])),
        "total_time_s": float(np.mean([r["total_time_s"] for r in costs])),
        "cpu_percent": float(np.mean([r["cpu_percent"] for r in costs])),
        "peak_rss_mb": float(max(r["peak_rss_mb"] for r in costs)),
        "actor_hidden": list(agent.actor.hidden),
        "critic_hidden": list(agent.critic.hidden),
        "parameters": pruning.parameter_count(agent.actor) + pruning.parameter_count(agent.critic),
        "actor_flops": pruning.flops(agent.actor),
        "seeds": len(rows_per_seed),
        "epochs": len(rows_per_seed[0]) - 1,
    }


def dead_units(agent, env, episodes: int = 2, seed: int = 777) -> dict:
    """How often each hidden unit is active on visited states, and whether the policy is constant.

    A unit that is dead on every visited state makes the actor constant there (with one second-layer
    unit, tanh(b3)). The prototype's constant [1, 1] policies were a symptom of the signed slack, not of
    the size (docs/learning.md): with the canonical slack, [1, 1] tickets learn the Circular Track.
    """
    policy, observations, actions = agent.frozen_policy(), [], []
    for i in range(episodes):
        obs, _ = env.reset(seed=seed + i)
        while True:
            action = policy(obs)
            observations.append(obs)
            actions.append(action)
            obs, _, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                break
    s = agent.normalize(torch.as_tensor(np.array(observations), dtype=torch.float32))
    a = torch.as_tensor(np.array(actions), dtype=torch.float32)
    with torch.no_grad():
        actor_h1 = torch.relu(agent.actor.l1(s)) * agent.actor.mask1
        actor_h2 = torch.relu(agent.actor.l2(actor_h1)) * agent.actor.mask2
        critic = agent.critic
        critic_in = torch.cat((s, a), -1) if critic.action_layer == 1 else s
        critic_h1 = torch.relu(critic.l1(critic_in)) * critic.mask1
        h1_in = critic_h1 if critic.action_layer == 1 else torch.cat((critic_h1, a), -1)
        critic_h2 = torch.relu(critic.l2(h1_in)) * critic.mask2
    active = {
        name: (h > 0).float().mean(0).tolist()
        for name, h in (
            ("actor_l1", actor_h1),
            ("actor_l2", actor_h2),
            ("critic_l1", critic_h1),
            ("critic_l2", critic_h2),
        )
    }
    actions = np.array(actions)
    return {
        "active_fraction": active,
        "dead_units": {k: int(sum(f == 0.0 for f in v)) for k, v in active.items()},
        "action_std": float(actions.std(axis=0).max()),
        "constant_policy": bool(actions.std(axis=0).max() < 1e-6),
        "saturated_fraction": float((np.abs(actions) > 0.999).mean()),
    }


def reference_table(task: str, backend: str, csm: bool, episodes: int, seed: int, atacom_rate: str = "control") -> dict:
    """The task's reference policies on the evaluation start states of the branches (and their ATACOM rate)."""
    env = make(task, backend=backend, csm=csm, atacom_rate=atacom_rate)
    return {
        name: evaluate(env, policy, episodes, seed=seed).summary()
        for name, policy in env.task.reference_policies(env).items()
    }


def seed_with_agents(out: Path, seeds, branches) -> int:
    """The first of ``seeds`` whose runs of every branch have their checkpoints in ``out``.

    The sizes, parameter counts and dead units of a report describe that seed's agents. A sweep
    commits logs, not checkpoints, so on another machine a seed trained elsewhere has none; a
    ValueError says so when no seed has them.
    """
    for seed in seeds:
        if all(latest_state(out / f"seed_{seed}" / b) is not None for b in branches):
            return seed
    raise ValueError(
        f"no seed {list(seeds)} of {out} has the checkpoints of every branch on this machine (a "
        f"committed run carries its logs only): the report's sizes and dead units need one seed's "
        f"agents; train one seed here, or keep the report written where they were trained"
    )


def write_report(out: str | Path, spec) -> dict:
    """``summary.json``, ``summary.md`` and ``figures/*.png`` for a finished pipeline folder.

    Sizes, parameters and dead units are those of the agents of one seed (``agent_seed``,
    :func:`seed_with_agents`); the statistics cover all ``spec.seeds``.
    """
    out = Path(out)
    logs = {b: list(per_seed.values()) for b, per_seed in branch_logs(out, spec.seeds).items()}
    agent_seed = seed_with_agents(out, spec.seeds, logs)
    agents = {b: load_run_agent(out / f"seed_{agent_seed}" / b, "last") for b in logs}
    summary = {
        "spec": spec.to_dict(),
        "agent_seed": agent_seed,
        "branches": {b: branch_summary(logs[b], agents[b]) for b in logs},
    }
    full_time = summary["branches"]["full"]["time_per_epoch_s"]
    for b in logs:
        row = summary["branches"][b]
        row["relative_speed_up_percent"] = relative_speed_up(full_time, row["time_per_epoch_s"])
        row["parameter_reduction_percent"] = reduction_percent(
            row["parameters"], summary["branches"]["full"]["parameters"]
        )
    env = make(spec.task, backend=spec.backend, csm=spec.csm, atacom_rate=spec.atacom_rate)
    summary["dead_units"] = {b: dead_units(agents[b], env) for b in ("ticket", "random_short")}
    config = spec.full_config()
    summary["reference_policies"] = reference_table(
        spec.task, spec.backend, spec.csm, config.episodes_per_test, spec.eval_seed, spec.atacom_rate
    )
    if spec.heldout_score:  # the runs' scores are on the protocol's held-out states: the references too
        from .protocol import load_protocol

        protocol = load_protocol()
        summary["reference_policies_heldout"] = reference_table(
            spec.task, spec.backend, spec.csm, protocol.episodes, protocol.start_seed, spec.atacom_rate
        )
    summary["pruning"] = [json.loads((out / f"seed_{s}" / "pruning.json").read_text()) for s in spec.seeds]
    summary["verdict"] = verdict(summary)
    (out / "summary.json").write_text(json.dumps(summary, indent=1))
    (out / "summary.md").write_text(markdown(summary))
    plot_figures(out, logs, summary["reference_policies"])
    return summary


def verdict(summary: dict) -> str:
    """A plain sentence on whether the ticket beat the random short network, and by how much."""
    b = summary["branches"]
    ticket, short, full = (b[k]["final_J_median"] for k in ("ticket", "random_short", "full"))
    random_J = summary["reference_policies"].get("random", {}).get("J", float("nan"))
    seeds = b["ticket"]["seeds"]
    if ticket > short:
        head = f"The ticket ended above Random Short (median final J {ticket:.2f} vs {short:.2f})"
    else:
        head = f"The ticket did NOT beat Random Short (median final J {ticket:.2f} vs {short:.2f})"
    return (
        f"{head}; Full ended at {full:.2f} and a random policy scores {random_J:.2f} on the same start "
        f"states ({seeds} seed{'s' if seeds != 1 else ''}; with this few seeds, differences of a few J "
        f"are within epoch-to-epoch noise)."
    )


def random_short_start(spec: dict) -> str:
    """Which critic Random Short started from (a pipeline.json written before Random Short shared the ticket's critic has no field: 'fresh'; docs/learning.md)."""
    if spec.get("random_short_critic", "fresh") == "ticket":
        return (
            "Random Short started from the ticket's critic (Full's late-rewind critic and target), so the "
            "actor's initialisation is the one difference between the two small branches."
        )
    return (
        "Random Short started from a fresh critic of its own, the ticket from Full's late-rewind critic: "
        "a gap between them mixes the actor's initialisation with the critic's head start."
    )


def markdown(summary: dict) -> str:
    b = summary["branches"]
    lines = [
        f"# Pipeline summary: {summary['spec']['task']} ({summary['spec']['backend']}, "
        f"CSM {'on' if summary['spec']['csm'] else 'off'})",
        "",
        summary["verdict"],
        "",
        random_short_start(summary["spec"]),
        "",
        "| branch | hidden (actor / critic) | J median [IQR] | J max | final J | R median | C_max median | "
        "s / epoch | CPU % | peak MB | params | speed-up | param. reduction |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for key in BRANCHES:
        r, label = b[key], BRANCH_LABELS[key]
        lines.append(
            f"| {label} | {r['actor_hidden']} / {r['critic_hidden']} | {r['J']['median']:.2f} "
            f"[{r['J']['iqr']:.2f}] | {r['J']['max']:.2f} | {r['final_J_median']:.2f} | "
            f"{r['R']['median']:.1f} | {r['C_max_median']:.2e} | {r['time_per_epoch_s']:.2f} | "
            f"{r['cpu_percent']:.0f} | {r['peak_rss_mb']:.0f} | {r['parameters']} | "
            f"{r['relative_speed_up_percent']:+.0f}% | {r['parameter_reduction_percent']:.1f}% |"
        )
    lines += ["", "Reference policies on the same start states:", "", "| policy | J | R | C_max |", "|---|---|---|---|"]
    for name, m in summary["reference_policies"].items():
        lines.append(f"| {name} | {m['J']:.2f} | {m['R']:.1f} | {m['C_max']:.2e} |")
    seed = summary.get("agent_seed", summary["spec"]["seeds"][0])
    lines += [
        "",
        f"Hidden sizes, parameters and this diagnostic describe the agents of seed {seed}.",
        "",
        "Dead-unit diagnostic of the small networks (units never active on visited states):",
        "",
    ]
    for key, d in summary["dead_units"].items():
        lines.append(
            f"- {BRANCH_LABELS[key]}: dead units {d['dead_units']}, action std {d['action_std']:.3g}, "
            f"constant policy: {d['constant_policy']}, saturated {100 * d['saturated_fraction']:.0f}%"
        )
    return "\n".join(lines) + "\n"


def plot_figures(out: Path, logs: dict, references: dict | None = None) -> None:
    """Box plots of J and C_max per branch and 10-epoch moving averages with a band over seeds (Figs. 5.2, 5.4).

    The reference policies' J on the same start states are drawn as dashed lines, so a reader sees
    whether a branch's J means anything.
    """
    from matplotlib.figure import Figure

    figures = out / "figures"
    figures.mkdir(exist_ok=True)
    colours = BRANCH_COLOURS
    fig = Figure(figsize=(11, 4))
    box, curve = fig.subplots(1, 2)
    parts = box.boxplot(
        [[r["J"] for rows in logs[b] for r in rows if r["epoch"] >= 1] for b in logs],
        tick_labels=[BRANCH_LABELS[b] for b in logs],
        patch_artist=True,
    )
    for patch, b in zip(parts["boxes"], logs):
        patch.set_facecolor(colours[b])
        patch.set_alpha(0.5)
    box.set_ylabel("discounted return J (all epochs, all seeds)")
    for name, metrics in (references or {}).items():
        for ax in (box, curve):
            ax.axhline(metrics["J"], color="gray", ls="--", lw=0.8)
        curve.annotate(name, (0, metrics["J"]), color="gray", fontsize=8, va="bottom")
    for b, runs in logs.items():
        curves = np.array([moving_average([r["J"] for r in rows]) for rows in runs])
        epochs = np.arange(curves.shape[1])
        mean, std = curves.mean(0), curves.std(0)
        curve.plot(epochs, mean, color=colours[b], label=BRANCH_LABELS[b])
        curve.fill_between(epochs, mean - std, mean + std, color=colours[b], alpha=0.2)
        for rows in runs:
            curve.scatter(epochs, [r["J"] for r in rows], color=colours[b], s=6, alpha=0.4)
    curve.set_xlabel("epoch")
    curve.set_ylabel("J, 10-epoch moving mean (band: ±1 sd over seeds)")
    curve.legend()
    fig.tight_layout()
    fig.savefig(figures / "returns.png", dpi=110)
    fig = Figure(figsize=(6, 4))
    ax = fig.subplots()
    ax.boxplot(
        [[r["C_max"] for rows in logs[b] for r in rows if r["epoch"] >= 1] for b in logs],
        tick_labels=[BRANCH_LABELS[b] for b in logs],
    )
    ax.set_ylabel("C_max per epoch")
    fig.tight_layout()
    fig.savefig(figures / "constraint_violation.png", dpi=110)
