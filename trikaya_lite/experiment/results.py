"""``docs/RESULTS.md``: every Chapter 5 claim of the thesis next to what this project measures.

::

    python -m trikaya_lite.experiment.results [--out docs/RESULTS.md]

reads the sweeps committed under ``trikaya_lite/pretrained/results/<name>`` (``main``, ``csm_off``, ``gamma``,
``sparsity``, ``sac``, ``prune_critic``, ``thesis_budget``, ``mujoco``, ``main_auto``; each written by
``python -m trikaya_lite sweep trikaya_lite/pretrained/sweeps/<name>.yaml --commit``); ``--main DIR``,
``--csm-off DIR`` ... point elsewhere.

Every number on the page is read from finished sweep folders (``python -m trikaya_lite sweep``);
the thesis's numbers are the only constants here (:data:`THESIS`, quoted with their table or
section). Per seed a run contributes its **final J** (the last epoch's evaluation), its **best J**
(the highest evaluation, the thesis's "maximum" markers), and its J over all trained epochs (the
thesis's box plots). Comparisons are paired by seed (branches of one seed share the seed and the
evaluation start states) and judged by one rule, :func:`.analysis.judge`; every statistic comes from
:mod:`.analysis`, this module only lays the page out.
"""

from __future__ import annotations

import argparse
import functools
import json
from pathlib import Path

import numpy as np

from . import stats
from .analysis import (
    BRANCH_LABELS,
    BRANCHES,
    MIN_SEEDS,
    N_BOOT,
    PLATEAU_FRACTION,
    claim_values,
    cell_data,
    csm_off_full_gain,
    decide,
    decide_family,
    hypothesis_1,
    judge,
    late_window,
    reduction_percent,
    relative_speed_up,
)
from .presets import preset_config
from .protocol import PROTOCOL_FILE, load_protocol
from .sweep import complete_cells, load_sweep, run_is_complete
from .thesis_numbers import THESIS

__all__ = ["THESIS", "main", "render"]

# where trikaya_lite/pretrained/sweeps/*.yaml write, and git keeps each finished run (docs/sweeps.md)
RESULTS_DIR = Path(__file__).resolve().parent.parent / "pretrained" / "results"
SWEEP_FILES = RESULTS_DIR.parent / "sweeps"  # the grids the results were (or are to be) run on
TASK_LABEL = {
    "circular_track": "Circular Track",
    "planar_hit": "Planar Hit",
    "planar_defend": "Planar Defend",
    "iiwa_hit": "IIWA Hit",
}


def _cells(sweep_dir: Path) -> list[tuple]:
    """(spec, :func:`cell_data`, complete seeds) of the cells of a sweep folder with at least one complete seed."""
    return [
        (spec, cell_data(cell_dir, seeds), seeds) for _, spec, cell_dir, seeds in complete_cells(sweep_dir) if seeds
    ]


def csm_on_cells(folder: Path) -> dict:
    """``{task: cell_data}`` of the CSM-on cells of a sweep folder (the pilot's main sweep) with a complete seed."""
    return {spec.task: data for spec, data, _ in _cells(folder) if spec.csm}


def csm_off_cells(folder: Path | None) -> dict:
    """``{task: cell_data}`` of the CSM-off cells of a sweep folder; ``{}`` for no folder or an unstarted sweep."""
    if folder is None or not (Path(folder) / "sweep.json").is_file():
        return {}
    return {spec.task: data for spec, data, _ in _cells(Path(folder)) if not spec.csm}


def rerun_cells(results_dir: Path = RESULTS_DIR, kind: str = "verdicts") -> dict[str, dict]:
    """Per task, the state of its decisive re-run (docs/protocol.md, *The re-runs*): the sweep file
    ``pretrained/sweeps/verdicts_<task>.yaml`` and its folder ``verdicts_<task>`` beside the pilot's ``main``;
    ``kind="arithmetic"``: the re-run's arithmetic check, ``arithmetic_<task>.yaml`` into ``arithmetic_<task>``.

    Each entry has ``planned`` and ``complete`` (seed counts) and, once every planned seed is complete, ``data``
    (:func:`cell_data` of the cell). A re-run's verdicts wait for all its seeds: the protocol fixed n before the
    runs, and deciding on the seeds that happen to be done would be optional stopping."""
    reruns = {}
    for task in TASK_LABEL:
        grid, folder = SWEEP_FILES / f"{kind}_{task}.yaml", results_dir / f"{kind}_{task}"
        if not grid.is_file() or not (folder / "sweep.json").is_file():
            continue
        (cell, spec), *others = load_sweep(grid).cells().items()
        if others or spec.task != task:
            raise ValueError(f"{grid} must hold exactly one cell, of {task}")
        seeds = [s for s in spec.seeds if run_is_complete(spec, folder / cell, s)]
        entry = {"planned": len(spec.seeds), "complete": len(seeds), "folder": folder}
        if len(seeds) == len(spec.seeds):
            entry["data"] = cell_data(folder / cell, seeds)
        reruns[task] = entry
    return reruns


def hypothesis_reruns(results_dir: Path = RESULTS_DIR) -> dict[str, dict]:
    """Per task, the state of its Hypothesis 1 re-run (docs/protocol.md, *The re-runs*): the sweep file
    ``pretrained/sweeps/hypothesis1_<task>.yaml``, a CSM-on and a CSM-off cell at the same fresh seeds, and its
    folder ``hypothesis1_<task>``. Each entry has ``planned`` (seeds per cell) and ``complete`` (seeds complete in
    both cells) and, once every planned seed of both cells is complete, ``on`` and ``off`` (:func:`cell_data`):
    Welch's t on the gaps needs both sides scored alike, on the protocol's held-out states."""
    reruns = {}
    for task in TASK_LABEL:
        grid, folder = SWEEP_FILES / f"hypothesis1_{task}.yaml", results_dir / f"hypothesis1_{task}"
        if not grid.is_file() or not (folder / "sweep.json").is_file():
            continue
        cells = load_sweep(grid).cells()
        sides = {("on" if spec.csm else "off"): (name, spec) for name, spec in cells.items()}
        if len(cells) != 2 or set(sides) != {"on", "off"} or any(spec.task != task for spec in cells.values()):
            raise ValueError(f"{grid} must hold two cells of {task}: CSM on and CSM off")
        planned = sorted(sides["on"][1].seeds)
        if sorted(sides["off"][1].seeds) != planned:
            raise ValueError(f"{grid}: both cells must run the same seeds")
        done = [s for s in planned if all(run_is_complete(spec, folder / name, s) for name, spec in sides.values())]
        entry = {"planned": len(planned), "complete": len(done), "folder": folder}
        if done == planned:
            entry.update({side: cell_data(folder / name, done) for side, (name, _) in sides.items()})
        reruns[task] = entry
    return reruns


def hypothesis_cells(by_task: dict, off_cells: dict, results_dir: Path = RESULTS_DIR) -> tuple[dict, dict]:
    """The (CSM-on, CSM-off) cells Hypothesis 1 is decided on, per task: its finished re-run's two cells
    (:func:`hypothesis_reruns`), else the pilot's (``by_task``, ``off_cells``: both scored on the training's states)."""
    on, off = dict(by_task), dict(off_cells)
    for task, entry in hypothesis_reruns(results_dir).items():
        if "on" in entry:
            on[task], off[task] = entry["on"], entry["off"]
    return on, off


def _protocol_cells(by_task: dict, reruns: dict) -> dict:
    """The cells the protocol's chapter-5 claims are decided on: each task's finished re-run, else its pilot cell."""
    return {**by_task, **{t: r["data"] for t, r in reruns.items() if "data" in r}}


# ---------------------------------------------------------------------- rendering
def _ci(values) -> str:
    d = stats.describe(values, N_BOOT, seed=0)
    return f"{d['median']:.1f} (mean {d['mean']:.1f} [{d['ci95_mean'][0]:.1f}, {d['ci95_mean'][1]:.1f}])"


def _diff(verdict: str, detail: dict, fmt: str = "+.1f") -> str:
    lo, hi = detail["ci95"]
    return (
        f"{detail['mean_diff']:{fmt}} [{lo:{fmt}}, {hi:{fmt}}], wins {detail['p_paired'] * detail['n']:.0f}/"
        f"{detail['n']} → **{verdict}**"
    )


def _reference(ref: dict) -> str:
    return ", ".join(f"{name} {m['J']:.1f}" for name, m in ref.items()) or "(not computed)"


def _sizes(data: dict, key: str) -> str:
    """The distinct per-seed sizes of ``data[key]`` (``hidden``: actor, ``critic_hidden``), e.g. ``[1, 1]``."""
    return ", ".join(str(list(size)) for size in sorted({tuple(v) for v in data[key].values()}))


def _critic_kept(spec, data: dict) -> bool:
    """True if every seed's Ticket / Random Short critic has the Full critic's size: only the actor was pruned."""
    full = list(spec.full_config().critic_sizes)
    return all(list(size) == full for size in data["critic_hidden"].values())


def _what_is_pruned(spec, data: dict) -> str:
    """Which networks of Ticket and Random Short are pruned, with the sizes of each seed's ``pruning.json``."""
    sizes = f"actor {_sizes(data, 'hidden')}, critic {_sizes(data, 'critic_hidden')}"
    if _critic_kept(spec, data):
        return f"Only the actor is pruned: Ticket and Random Short have {sizes} (Table 5.1 gives one size per agent)"
    return f"Actor and critic are pruned: Ticket and Random Short have {sizes}"


def _pruning_note(cells: list[tuple], critic_section: bool) -> str:
    """The page's top statement of what the main sweep prunes (Table 5.1 vs Algorithm 4.4, line 3)."""
    if not cells:
        return "**What is pruned.** (no complete seed in the main sweep yet)"
    kept = [_critic_kept(spec, data) for spec, data, _ in cells]
    lead = (
        "only the actor is pruned: Ticket and Random Short keep Full's critic size"
        if all(kept)
        else "actor and critic are pruned"
        if not any(kept)
        else "the critic is pruned in some tasks only"
    )
    sizes = "; ".join(
        f"{TASK_LABEL[spec.task]} actor {_sizes(data, 'hidden')}, critic {_sizes(data, 'critic_hidden')}"
        for spec, data, _ in cells
    )
    then = (
        f"The section *{CRITIC_TITLE[3:]}* trains that reading."
        if critic_section
        else f"`--prune-critic` adds a section that trains that reading (`{CRITIC_SWEEP}`)."
    )
    return (
        f"**What is pruned.** In the main sweep {lead} (each seed's `pruning.json`: {sizes}). The thesis's "
        "Table 5.1 gives one hidden size per agent, and Algorithm 4.4 (line 3) builds the ticket agent Ω(π, Q) "
        f"at that size, its critic included. {then}"
    )


def _task_section(spec, data: dict, seeds: list[int], command: str) -> list[str]:
    thesis = THESIS[spec.task]
    t, f, s = data["ticket"], data["full"], data["random_short"]
    sizes = sorted({tuple(v) for v in data["hidden"].values()})
    lines = [
        f"### {TASK_LABEL[spec.task]} ({thesis['where']})",
        "",
        (
            f"{_what_is_pruned(spec, data)}. Full {list(spec.hidden)} (ζ = {spec.sparsity:g}, "
            f"{spec.method.upper()}); seeds {seeds}; reference policies on the same "
            f"start states: {_reference(data['reference'])}. Regenerate: `{command}`."
        ),
        "",
        "| claim | thesis | measured | paired difference, 95 % CI → verdict |",
        "|---|---|---|---|",
    ]
    med = thesis["median_J"]
    lines.append(
        f"| Ticket beats Random Short (final J) | median J {med.get('ticket', '—')} vs "
        f"{med.get('random_short', '—')} | {_ci(t['final_J'])} vs {_ci(s['final_J'])} | "
        f"{_diff(*judge(t['final_J'], s['final_J'], 'greater'))} |"
    )
    best = judge(t["best_J"], s["best_J"], "greater")[1]
    lines.append(
        f"| Ticket beats Random Short (best J) | max {thesis['max_J'].get('ticket', '—')} vs "
        f"{thesis['max_J'].get('random_short', '—')} | {_ci(t['best_J'])} vs {_ci(s['best_J'])} | "
        f"{_diff('not judged', best).replace('**not judged**', 'not judged')}: best J is picked on the "
        "evaluation states it is scored on, a learning-curve statistic (docs/protocol.md) |"
    )
    lines.append(
        f"| Ticket on par with Full (final J) | on par | {_ci(t['final_J'])} vs {_ci(f['final_J'])} | "
        f"{_diff(*judge(t['final_J'], f['final_J'], 'parity'))} |"
    )
    lines.append(
        f"| Ticket C_max not above Full's (final epoch) | lower or similar | "
        f"{np.median(t['final_C_max']):.2e} vs {np.median(f['final_C_max']):.2e} (medians) | "
        f"{_diff(*judge(f['final_C_max'], t['final_C_max'], 'greater'), fmt='+.1e')} (Full − Ticket) |"
    )
    speed = {b: relative_speed_up(f["epoch_s"], data[b]["epoch_s"]) for b in ("ticket", "random_short")}
    cpu = {b: relative_speed_up(f["epoch_cpu_s"], data[b]["epoch_cpu_s"]) for b in ("ticket", "random_short")}
    lines.append(
        f"| Relative speed-up per epoch vs Full | Ticket +{thesis['speed_up']['ticket']} %, Short "
        f"+{thesis['speed_up']['random_short']} % ({thesis['minutes_per_epoch']['full']} min/epoch Full) | "
        f"CPU time: Ticket {cpu['ticket']:+.0f} %, Short {cpu['random_short']:+.0f} % "
        f"({f['epoch_cpu_s']:.1f} CPU s/epoch Full); wall time: Ticket {speed['ticket']:+.0f} %, Short "
        f"{speed['random_short']:+.0f} % ({f['epoch_s']:.1f} s/epoch Full) | measured, not judged: wall "
        "times on shared cores measure the neighbours too |"
    )
    lines.append(
        f"| Layer-size reduction | −{thesis['size_reduction']} % | "
        f"−{reduction_percent(sum(sizes[0]), sum(spec.hidden)):.0f} % | by construction |"
    )
    lines += [
        "",
        "J over all trained epochs and seeds (the thesis's box plots): "
        + "; ".join(
            f"{BRANCH_LABELS[b]} median {np.median(data[b]['all_J']):.1f}, IQR "
            f"{np.subtract(*np.percentile(data[b]['all_J'], [75, 25])):.1f}"
            for b in BRANCHES
        )
        + ".",
        "",
    ]
    return lines


def _two_cells(title: str, rows: list[tuple[str, dict]], note: str) -> list[str]:
    """A table of final J per branch for a few cells, plus Ticket − Short and Ticket − Full verdicts."""
    header = (
        "| setting | seeds | Full | Ticket | Random Short | Ticket − Short | Ticket − Full | "
        "reference policies (J, same start states) |"
    )
    lines = [title, "", note, "", header, "|---|---|---|---|---|---|---|---|"]
    for label, data in rows:
        t, f, s = (data[b]["final_J"] for b in ("ticket", "full", "random_short"))
        lines.append(
            f"| {label} | {len(t)} | {_ci(f)} | {_ci(t)} | {_ci(s)} | {_diff(*judge(t, s, 'greater'))} | "
            f"{_diff(*judge(t, f, 'parity'))} | {_reference(data['reference'])} |"
        )
    return [*lines, ""]


CLAIMS = (
    ("Ticket > Random Short, final J", "ticket", "random_short", "final_J", "greater"),
    ("Ticket on par with Full, final J", "ticket", "full", "final_J", "parity"),
    ("Ticket C_max ≤ Full's", "full", "ticket", "final_C_max", "greater"),
    ("Ticket plateaus before Full", "full", "ticket", "plateau_epoch", "greater"),
    ("Ticket steadier late than Full", "full", "ticket", "late_std", "greater"),
)


def _glance(rows: dict) -> list[str]:
    """One row per task (``rows``: its label, or a task name, to its cell data): the verdict on each judged claim
    (details in the task's section)."""
    lines = ["| task | " + " | ".join(c[0] for c in CLAIMS) + " |", "|---" * (len(CLAIMS) + 1) + "|"]
    for label, data in rows.items():
        verdicts = [judge(data[a][key], data[b][key], claim)[0] for _, a, b, key, claim in CLAIMS]
        lines.append(f"| {TASK_LABEL.get(label, label)} | " + " | ".join(verdicts) + " |")
    return [*lines, ""]


def _gap_difference(on: dict, off: dict) -> str:
    """Hypothesis 1 as a sentence: the (Full − Ticket) gaps with and without CSM, :func:`.analysis.hypothesis_1`."""
    gaps = {side: np.subtract(d["full"]["final_J"], d["ticket"]["final_J"]) for side, d in (("on", on), ("off", off))}
    h = hypothesis_1(gaps["on"], gaps["off"])
    lo, hi = h["ci"]
    return (
        f"Gap Full − Ticket (final J): with CSM {h['mean_gap_on']:+.1f}, without {h['mean_gap_off']:+.1f}; "
        f"Hypothesis 1 predicts a larger gap without: D = {h['D']:+.1f}, Welch t 95 % CI [{lo:+.1f}, {hi:+.1f}], "
        f"p = {h['p']:.3f} (permutation p = {h['p_permutation']:.3f}) → **{h['verdict']}** ({h['n_on']} and "
        f"{h['n_off']} seeds)."
    )


CRITIC_TITLE = "## Table 5.1 read literally: the critic pruned too"
CRITIC_SWEEP = "trikaya_lite/pretrained/sweeps/prune_critic.yaml"
CRITIC_INTRO = (
    "Table 5.1 gives one hidden size per agent, and Algorithm 4.4 (line 3) builds the ticket agent Ω(π, Q) at it. "
    "Here the critic is pruned too, by its own row scores with the same ζ and method, and Random Short gets a "
    "critic of the same size; the *kept* rows are the main sweep's runs, whose critic keeps the size shown. Budget, "
    "seeds and evaluation start states are the main sweep's, so a seed's critic-pruned runs pair with its "
    "critic-kept ones; Full is the main sweep's run unless a note below says otherwise. Seconds per epoch come "
    "from sweep runs that shared the two cores with other work (the two sweeps at different times), so they "
    "are indicative only; "
    "`benchmarks/branch_costs.py` times both critic sizes on a quiet core. Regenerate: `python -m trikaya_lite "
    f"sweep {CRITIC_SWEEP}` (it resumes); the Full branch is the main sweep's (same seeds, budget and backend): "
    "copy `trikaya_lite/pretrained/results/main/<cell>/seed_k/full` to "
    "`trikaya_lite/pretrained/results/prune_critic/<cell>_critic-pruned/seed_k/full` first to skip "
    "retraining it."
)

CRITIC_ROWS_HEADER = (
    "| task | critic | seeds | Ticket & Short: actor / critic | Full | Ticket | Random Short | "
    "Ticket − Short, 95 % CI → verdict |"
)
CRITIC_PAIRS_HEADER = (
    "| task | seeds | Ticket: critic pruned − kept | Random Short: critic pruned − kept | "
    "order of the medians, critic kept → pruned (descriptive: medians a point apart swap with "
    "noise) | s/epoch (indicative): Full; critic kept → pruned |"
)


def _twin_key(spec) -> str:
    """A cell's spec without its seeds and ``prune_critic``: a critic-pruned cell and its critic-kept twin agree."""
    return json.dumps({k: v for k, v in spec.to_dict().items() if k not in ("seeds", "prune_critic")}, sort_keys=True)


def _order(data: dict) -> str:
    """The three branches by median final J, best first."""
    return " > ".join(BRANCH_LABELS[b] for b in sorted(BRANCHES, key=lambda b: -np.median(data[b]["final_J"])))


def _critic_row(task: str, critic: str, data: dict, seeds: list[int]) -> str:
    t, f, s = (data[b]["final_J"] for b in ("ticket", "full", "random_short"))
    return (
        f"| {task} | {critic} | {seeds} | {_sizes(data, 'hidden')} / {_sizes(data, 'critic_hidden')} | {_ci(f)} | "
        f"{_ci(t)} | {_ci(s)} | {_diff(*judge(t, s, 'greater'))} |"
    )


def _critic_pruned(folder: Path, main: Path) -> tuple[list[str], str]:
    """The section on tickets whose critic is pruned too (Table 5.1, Algorithm 4.4 line 3), and its glance line.

    Each cell of ``folder`` (a ``prune_critic: true`` sweep) is paired by seed with its critic-kept
    twin of the main sweep (the same spec but ``prune_critic``), over the seeds complete in both.
    A folder without ``sweep.json`` (not started) or without a complete seed gives a section saying so.
    """
    started = (folder / "sweep.json").is_file()
    cells = complete_cells(folder) if started else []
    for name, spec, _, _ in cells:
        if not spec.prune_critic:
            raise ValueError(f"{folder} is not a prune_critic sweep: its cell {name!r} keeps the critic")
    done = [(spec, cell_dir, seeds) for _, spec, cell_dir, seeds in cells if seeds]
    lines = [CRITIC_TITLE, "", CRITIC_INTRO, ""]
    if not done:
        note = f"No seed is complete yet in `{folder}`{'' if started else ' (no sweep.json: not started)'}."
        return [*lines, note, ""], f"**Critic pruned too:** {note}"
    twins = {_twin_key(spec): (cell_dir, seeds) for _, spec, cell_dir, seeds in complete_cells(main)}
    rows, pairs, notes, glance, shares = [], [], [], [], []
    for spec, cell_dir, seeds in done:
        task = TASK_LABEL[spec.task]
        twin_dir, twin_seeds = twins.get(_twin_key(spec), (None, []))
        both = [s for s in seeds if s in twin_seeds]
        pruned = cell_data(cell_dir, both or seeds)
        rows.append(_critic_row(task, "pruned (this sweep)", pruned, both or seeds))
        params = _parameters(pruned)
        if params:
            share = 100 * params["ticket"] / params["full"]
            shares.append(f"{task} {share:.1f} % ({'within' if share <= 10 else 'above'} 10 %)")
        if len(both) < len(seeds):
            notes.append(
                f"{task}: seed(s) {[s for s in seeds if s not in both]} complete here but not in the main "
                f"sweep{', left out' if both else ''}."
            )
        if not both:
            glance.append(f"{task}: nothing paired yet")
            continue
        kept = cell_data(twin_dir, both)
        rows.append(_critic_row(task, "kept (main sweep)", kept, both))
        if pruned["full"]["final_J"] != kept["full"]["final_J"]:
            notes.append(f"{task}: Full's final J differs from the main sweep's in the same seeds: Full was retrained.")
        verdict = {b: judge(pruned[b]["final_J"], kept[b]["final_J"], "parity") for b in ("ticket", "random_short")}
        order = (
            f"too few seeds ({len(both)})"
            if len(both) < MIN_SEEDS
            else "same"
            if _order(kept) == _order(pruned)
            else "different"
        )  # medians: descriptive, not judged
        seconds = (
            f"Full {kept['full']['epoch_s']:.1f}; Ticket {kept['ticket']['epoch_s']:.1f} → "
            f"{pruned['ticket']['epoch_s']:.1f}; Short {kept['random_short']['epoch_s']:.1f} → "
            f"{pruned['random_short']['epoch_s']:.1f}"
        )
        pairs.append(
            f"| {task} | {both} | {_diff(*verdict['ticket'])} | {_diff(*verdict['random_short'])} | "
            f"{_order(kept)} → {_order(pruned)}: {order} | {seconds} |"
        )
        beats = judge(pruned["ticket"]["final_J"], pruned["random_short"]["final_J"], "greater")[0]
        outcome = (
            f"too few seeds ({len(both)}) for a verdict"
            if len(both) < MIN_SEEDS
            else f"Ticket > Short {beats}; critic pruned vs kept: Ticket {verdict['ticket'][0]}, Short "
            f"{verdict['random_short'][0]}"
        )
        glance.append(f"{task} (seeds {both}): {outcome}")
    waiting = [TASK_LABEL[spec.task] for _, spec, _, seeds in cells if not seeds]
    if waiting:
        notes.append(f"No complete seed yet: {', '.join(waiting)}.")
        glance.append(f"no complete seed yet: {', '.join(waiting)}")
    sizes_note = (
        "Final J per branch over the seeds listed (Ticket and Random Short share their actor and critic "
        "sizes, read from each seed's `pruning.json`):"
    )
    pairs_note = (
        "Pruning the critic, paired by seed over the seeds complete in both sweeps (critic pruned − critic "
        "kept, final J; the claim is 'on par'), and whether it changes the branches' order:"
    )
    lines += [
        sizes_note,
        "",
        CRITIC_ROWS_HEADER,
        "|---" * 8 + "|",
        *rows,
        "",
        pairs_note,
        "",
        CRITIC_PAIRS_HEADER,
        "|---" * 6 + "|",
        *pairs,
        "",
        *(f"- {note}" for note in notes),
    ]
    if shares:
        lines += [
            "",
            'Chapter 6\'s "5–10 % of the original parameter count" on these whole agents (actor, critic, both '
            "targets; the Ticket's share of Full's): " + "; ".join(shares) + ".",
        ]
    return [*lines, ""], "**Critic pruned too** (Table 5.1 read literally): " + "; ".join(glance) + "."


# ---------------------------------------------------------------------- Chapter 5's further claims (Sections 5.2-5.7)
DYNAMICS_INTRO = (
    "Section 5.2.1.1 reads the learning curves for *sample efficiency* (the ticket reaches its plateau earlier: "
    '"well before epoch 20" on the Circular Track, Full later) and *convergence stability* (a steadier late '
    "plateau), and Section 5.3 sees Full's and the Ticket's curves coincide \"after about 11 epochs\". Measured per "
    "seed (`trikaya_lite.experiment.analysis`): the **plateau epoch**, the first trained epoch whose J gets "
    f"{PLATEAU_FRACTION:.0%} of the way from the untrained J to the mean J of the late window; the **late std**, the "
    "standard deviation of J over the late window (the last 10 trained epochs, at most half of training: "
    "{window} here); the **gap to Full**, the mean |J − J_Full| over the epochs from 11 on (the last half of "
    "training when the budget is shorter). Each claim is judged paired by seed, as above."
)

OUTCOMES = {  # the outcome means shown per task: (key in the log, label, scale); save = 1 - goal conceded
    "circular_track": (("distance", "final distance to the goal", 1.0), ("time_near_goal", "s near the goal", 1.0)),
    "planar_hit": (("hit", "hit rate", 100.0), ("goal", "goal rate", 100.0), ("puck_out", "puck off the table", 100.0)),
    "planar_defend": (("save", "save rate", 100.0), ("hit", "hit rate", 100.0), ("stopped", "stopped", 100.0)),
    "iiwa_hit": (
        ("hit", "hit rate", 100.0),
        ("goal", "goal rate", 100.0),
        ("mallet_out", "mallet off the table", 100.0),
    ),
}
BEHAVIOUR_CLAIMS = {  # (the thesis's qualitative claim, outcome key, branch a, branch b): judged "a > b"
    "circular_track": (
        'Random Short "struggles to develop a sufficiently adequate policy to accomplish the target '
        'task" (Sec. 5.3): it ends farther from the goal than the Ticket',
        "distance",
        "random_short",
        "ticket",
    ),
    "iiwa_hit": (
        'Random Short reward-hacks, "occasionally contacting the puck", while Ticket and Full "even '
        "successfully [score] goals\" (Sec. 5.6): the Ticket's goal rate above Random Short's",
        "goal",
        "ticket",
        "random_short",
    ),
}


def _outcome(data: dict, branch: str, key: str) -> list[float]:
    """Per seed, the last evaluation's outcome mean ``key`` (``save``: 1 - the rate of conceded goals)."""
    finals = data[branch]["final_outcomes"]
    if key == "save":
        return [1.0 - o["goal_conceded"] for o in finals if "goal_conceded" in o]
    return [o[key] for o in finals if key in o]


def _dynamics(main_cells: list[tuple]) -> list[str]:
    """Learning dynamics: plateau epoch, late std and the gap to Full, per task, judged paired by seed."""
    if not main_cells:
        return []
    n_trained = len(main_cells[0][1]["full"]["all_J"]) // len(main_cells[0][2])
    lines = [
        "## Learning dynamics: sample efficiency, stability, coinciding curves",
        "",
        DYNAMICS_INTRO.format(window=late_window(n_trained)),
        "",
        (
            "| task | plateau epoch, median: Full / Ticket / Short | Ticket plateaus before Full | late std of J, "
            "median: Full / Ticket / Short | Ticket steadier than Full | gap to Full: Ticket / Short | "
            "Ticket's curve closer to Full's than Short's |"
        ),
        "|---" * 7 + "|",
    ]
    for spec, data, _ in main_cells:
        f, t, r = (data[b] for b in BRANCHES)
        med = lambda key, fmt: " / ".join(f"{np.median(x[key]):{fmt}}" for x in (f, t, r))  # noqa: E731
        gaps = f"{np.median(t['gap_to_full']):.2f} / {np.median(r['gap_to_full']):.2f}"
        lines.append(
            f"| {TASK_LABEL[spec.task]} | {med('plateau_epoch', '.0f')} | "
            f"{_diff(*judge(f['plateau_epoch'], t['plateau_epoch'], 'greater'))} (Full − Ticket) | "
            f"{med('late_std', '.2f')} | "
            f"{_diff(*judge(f['late_std'], t['late_std'], 'greater'), fmt='+.2f')} (Full − Ticket) | {gaps} | "
            f"{_diff(*judge(r['gap_to_full'], t['gap_to_full'], 'greater'), fmt='+.2f')} (Short − Ticket) |"
        )
    return [*lines, ""]


def _parameters(data: dict) -> dict:
    """Whole-agent parameters per branch: actor + critic (the cell report's count) and their two target copies."""
    return {b: 2 * n for b, n in data["parameters"].items()}


def _hours(seconds: float) -> str:
    return f"{seconds / 3600:.1f} h" if seconds >= 3600 else f"{seconds / 60:.1f} min"


def _resources(main_cells: list[tuple]) -> list[str]:
    """Tables 5.6-5.12 side by side: costs per branch, whole-agent parameters, and Chapter 6's "5-10 %" claim."""
    if not main_cells:
        return []
    lines = [
        "## Resources (Tables 5.6, 5.8, 5.10, 5.12)",
        "",
        (
            "Per branch, median over seeds of each run's log (`analysis.run_resources`): total training time (all "
            "epochs, the warm-up's included), CPU time and its ratio to the wall time (the process's share of one "
            'core, the tables\' "Avg. CPU Load"), peak memory. The sweep ran two runs at a time on two shared '
            "cores, so times are indicative. *Parameters* count the whole agent: actor, critic and both target "
            "networks (Algorithm 4.1 keeps the targets in memory and updates them every step). Chapter 6 says "
            'the sub-networks "operate with as little as 5–10% of the original parameter count".'
        ),
        "",
        (
            "| task | branch | total training time (thesis) | s per epoch (thesis) | CPU time | CPU load % (thesis) | "
            "peak memory MB | parameters, whole agent | % of Full |"
        ),
        "|---" * 9 + "|",
    ]
    claims = []
    for spec, data, _ in main_cells:
        thesis, params = THESIS[spec.task], _parameters(data)
        for b in BRANCHES:
            res = data[b]["resources"]
            median = lambda key: float(np.median([r[key] for r in res]))  # noqa: E731
            count = f"{params[b]:,} | {100 * params[b] / params['full']:.1f} %" if params else "— | —"
            lines.append(
                f"| {TASK_LABEL[spec.task] if b == 'full' else ''} | {BRANCH_LABELS[b]} | "
                f"{_hours(median('total_time_s'))} ({thesis['total_time'][b]}) | {data[b]['epoch_s']:.1f} "
                f"({thesis['minutes_per_epoch'][b] * 60:.0f}) | {_hours(median('cpu_time_s'))} | "
                f"{median('cpu_percent'):.0f} ({thesis['cpu_load'][b]}) | {median('peak_rss_mb'):.0f} | "
                f"{count} |"
            )
        if params:
            share = 100 * params["ticket"] / params["full"]
            claims.append(f"{TASK_LABEL[spec.task]} {share:.1f} % ({'within' if share <= 10 else 'above'} 10 %)")
    if claims:
        lines += [
            "",
            "Chapter 6's claim on whole agents (the Ticket's parameters as a share of Full's): "
            + "; ".join(claims)
            + ". With the critic kept at Full's size the claim cannot hold: the critic "
            "carries most of the parameters; the critic-pruned sweep (`prune_critic.yaml`) trains agents "
            "pruned whole.",
        ]
    return [*lines, ""]


def _behaviour(main_cells: list[tuple]) -> list[str]:
    """What the agents do at the last evaluation: outcome rates per branch, and the thesis's qualitative claims."""
    rows, claims = [], []
    for spec, data, _ in main_cells:
        cells = []
        for key, label, scale in OUTCOMES.get(spec.task, ()):
            values = [_outcome(data, b, key) for b in BRANCHES]
            if all(values):
                digits = 0 if scale > 1 else 2
                cells.append(f"{label}: " + " / ".join(f"{scale * np.mean(v):.{digits}f}" for v in values))
        if cells:
            rows.append(f"| {TASK_LABEL[spec.task]} | " + "; ".join(cells) + " |")
        if spec.task in BEHAVIOUR_CLAIMS:
            text, key, a, b = BEHAVIOUR_CLAIMS[spec.task]
            va, vb = _outcome(data, a, key), _outcome(data, b, key)
            if va and len(va) == len(vb):
                claims.append(
                    f"- {TASK_LABEL[spec.task]}: {text}: {_diff(*judge(va, vb, 'greater'), fmt='+.2f')} "
                    f"({BRANCH_LABELS[a]} − {BRANCH_LABELS[b]})."
                )
    if not rows:
        return []
    return [
        "## Behaviour: what the agents do",
        "",
        (
            "The last evaluation's outcome means per branch (mean over seeds; per seed, the mean over its evaluation "
            "episodes, `metrics.outcome_means`): rates in % of episodes, the Circular Track's final distance in "
            "the task's units. The thesis's qualitative claims, where a number can test them, are judged paired "
            "by seed."
        ),
        "",
        "| task | Full / Ticket / Random Short |",
        "|---|---|",
        *rows,
        "",
        *claims,
        "",
    ]


def _j_scale(main_cells: list[tuple]) -> list[str]:
    """Why the Circular Track's J here and the thesis's 21 vs 17.8 are not on one scale (docs/j_scale.md)."""
    from ..tasks import TASKS

    data = next((d for spec, d, _ in main_cells if spec.task == "circular_track"), None)
    if data is None:
        return []
    task = TASKS["circular_track"]()
    ceiling = float(np.sum(task.gamma ** np.arange(task.horizon)))  # r = 1 at every step (Algorithm 4.2)
    floor = float(np.exp(-2.0)) * ceiling  # r = exp(-2): the point at (-1, 0) throughout
    zero = data["reference"].get("zero", {}).get("J")
    standing = f"; standing still scores {zero:.1f} on this page's start states" if zero is not None else ""
    return [
        "## The J scale (Circular Track)",
        "",
        (
            f"The thesis's Circular Track medians (Ticket {THESIS['circular_track']['median_J']['ticket']}, Random "
            f"Short {THESIS['circular_track']['median_J']['random_short']}) and this page's J are **not on one "
            f"scale**. Under Tables 5.3 and 5.5 as printed (γ = {task.gamma:g} per 1/{round(1 / task.dt)} s step, "
            f"{task.horizon} steps, r = exp(−‖q − (1, 0)‖) ≥ e⁻² on the track), every policy's J lies between "
            f"{floor:.1f} (the point parked opposite the goal) and {ceiling:.1f}{standing}, so both thesis medians "
            "sit near the floor, below what doing nothing scores. `docs/j_scale.md` "
            "(`python -m trikaya_lite.experiment.j_scale`) scores the reference policies under each reading of "
            "the thesis's setting it can name (control periods, normalisations, Algorithm 4.2 as printed, start "
            "states): none that the text supports puts random near the one median and a loop-completing policy "
            "near the other; only a reward rescaled to fit does, a fit rather than an explanation. Compare a branch here "
            "with the reference policies of its own row, not with the thesis's number."
        ),
    ]


ENGINES = {
    "circular_track": "pymunk: a point mass in 2-D, the plane of Table 5.5",
    "planar_hit": "pymunk: the 3-link planar arm and the puck in 2-D (Table 5.7)",
    "planar_defend": "pymunk: the 3-link planar arm and the puck in 2-D (Table 5.9)",
    "iiwa_hit": (
        "pymunk's projected mallet: the iiwa14's 7 joints by CasADi kinematics, the mallet's "
        "contact with the puck in the table's plane (docs/iiwa_hit.md); MuJoCo runs the full 3-D "
        "robot"
    ),
}


def _engines(main: Path, mujoco: Path | None, main_cells: list[tuple]) -> list[str]:
    """Which engine each task's numbers come from, and the MuJoCo cells (``mujoco.yaml``) beside pymunk's."""
    backend = json.loads((main / "sweep.json").read_text()).get("backend", "pymunk")
    lines = ["## Which engine", "", f"Every row above comes from the `{backend}` backend:", ""]
    lines += [f"- {TASK_LABEL[t]}: {ENGINES[t]}." for t in TASK_LABEL]
    command = "python -m trikaya_lite sweep trikaya_lite/pretrained/sweeps/mujoco.yaml --commit"
    done = _cells(mujoco) if mujoco is not None and (mujoco / "sweep.json").is_file() else []
    if not done:
        return [
            *lines,
            "",
            (
                f"The same cells on MuJoCo (three seeds per task) are not run yet: `{command}`. Until "
                "then the backends' agreement on learning is assumed, not measured (their agreement "
                "on single steps is tested: `tests/test_vector_env.py`, `tests/test_iiwa_hit.py`)."
            ),
            "",
        ]
    table, _ = _side_by_side(
        done,
        main_cells,
        ("MuJoCo", "pymunk"),
        command,
        (
            "Do the engines agree on learning? Per branch, MuJoCo − pymunk final J paired by seed (the same "
            "seed gives both engines the same initial networks, noise and start states, so a difference is "
            "the engine's), judged as a parity claim; and the page's main claim, Ticket > Random Short, "
            "judged on each engine over the same seeds:"
        ),
    )
    return [*lines, "", *table]


def _arithmetic(auto: Path | None, main_cells: list[tuple]) -> list[str]:
    """The main sweep re-run on ``update_backend='auto'`` (``main_auto``) beside the page's numpy runs."""
    command = "python -m trikaya_lite sweep trikaya_lite/pretrained/sweeps/main_auto.yaml --commit"
    done = _cells(auto) if auto is not None and (auto / "sweep.json").is_file() else []
    if not done:
        return []
    table, verdicts = _side_by_side(
        done,
        main_cells,
        ("auto", "numpy"),
        command,
        (
            "Per branch, auto − numpy final J paired by seed, judged as a parity claim; and Ticket > Random "
            "Short judged on each over the same seeds:"
        ),
    )
    moved = sum(v.startswith("contradicted") for v in verdicts)
    return [
        "## How robust the verdicts are to arithmetic",
        "",
        (
            "The main sweep ran a second time with `update_backend='auto'`: Full and IMP's rounds on numpy as "
            "above (so Full is the same run), Ticket and Random Short on the compiled update "
            "(`fast/compiled_update.py`), which computes the same equations and differs from numpy's only in "
            "float32 rounding (≈ 1e-7 per update, tested to 1e-6 against torch). Over thousands of updates a "
            "last-bit difference grows into a different trajectory, as a different seed would. A verdict that "
            "changes between the two is one that five seeds do not settle."
        ),
        "",
        *table,
        (
            f"Of the {len(verdicts)} branch comparisons whose runs differ, {moved} "
            f"{'finds' if moved == 1 else 'find'} a difference (a 95 % t interval that excludes 0) that only the "
            f"rounding made; with the coverage of the t interval at five seeds (*How much a verdict says*, above) "
            f"about {len(verdicts) * (1 - _coverage('t', 5)):.1f} would come out so by chance alone."
        ),
        "",
    ]


def _cell_key(spec) -> tuple:
    """What makes two sweeps' cells the same experiment: the task, the sparsity and the manifold."""
    return spec.task, spec.sparsity, spec.csm


def _side_by_side(
    done: list[tuple], reference: list[tuple], names: tuple[str, str], command: str, question: str
) -> tuple[list[str], list[str]]:
    """The cells of one sweep (``done``) beside the same cells of another (``reference``), over the seeds both
    completed: medians per branch; each branch's difference paired by seed, judged as parity; Ticket > Short
    on each side. ``names`` labels the two sides, e.g. ("MuJoCo", "pymunk"). Returns the lines and the parity
    verdicts of the branches whose runs are not identical on every seed."""
    a, b = names
    ref = {_cell_key(spec): (data, seeds) for spec, data, seeds in reference}
    lines = [
        f"Final J on {a} beside {b}, median over the same seeds (`{command}`):",
        "",
        f"| task | seeds | {a}: Full / Ticket / Short | {b}: Full / Ticket / Short |",
        "|---|---|---|---|",
    ]
    judged, verdicts = [], []
    for spec, data, seeds in done:
        ref_data, ref_seeds = ref.get(_cell_key(spec), (None, []))
        shared = [s for s in seeds if s in ref_seeds]
        ours = {br: [data[br]["final_J"][seeds.index(s)] for s in shared or seeds] for br in BRANCHES}
        theirs = {br: [ref_data[br]["final_J"][ref_seeds.index(s)] for s in shared] for br in BRANCHES}
        medians = " / ".join(f"{np.median(ours[br]):.1f}" for br in BRANCHES)
        ref_medians = " / ".join(f"{np.median(theirs[br]):.1f}" for br in BRANCHES) if shared else "—"
        lines.append(f"| {TASK_LABEL[spec.task]} | {shared or seeds} | {medians} | {ref_medians} |")
        if not shared:
            continue
        cells = []
        for br in BRANCHES:
            verdict, detail = judge(ours[br], theirs[br], "parity")
            if ours[br] == theirs[br]:  # the same run on both sides: no difference to judge
                cells.append(f"identical on all {len(shared)} seeds → **{verdict}**")
            else:
                cells.append(_diff(verdict, detail))
                verdicts.append(verdict)
        cells += [_diff(*judge(side["ticket"], side["random_short"], "greater")) for side in (ours, theirs)]
        judged.append(f"| {TASK_LABEL[spec.task]} | " + " | ".join(cells) + " |")
    return [
        *lines,
        "",
        question,
        "",
        f"| task | Full: {a} − {b} | Ticket: {a} − {b} | Short: {a} − {b} | Ticket > Short on {a} | on {b} |",
        "|---|---|---|---|---|---|",
        *judged,
        "",
    ], verdicts


def _thesis_budget(folder: Path | None, classroom: dict) -> list[str]:
    """The thesis-budget cells (Table 5.2 as printed) beside the classroom cells of the same tasks (``classroom``:
    task to cell data), judged as the main rows, with the seeds each rests on."""
    command = "python -m trikaya_lite sweep trikaya_lite/pretrained/sweeps/thesis_budget.yaml --commit"
    lines = [
        "## The thesis's budget (Table 5.2 as printed)",
        "",
        (
            "50 epochs × 5,000 steps, 25 test episodes, on the Circular Track and Planar Hit, all three branches, "
            "Full and IMP on numpy, Ticket and Random Short on the compiled update (`update_backend='auto'`). "
            "Table 5.2 as printed also means τ = 0.001 and no pre-tanh penalty, the two settings the classroom "
            "preset changes (τ 0.01, penalty 1e-3; `experiment/presets.py`, measured in docs/learning.md), so "
            "the two budgets differ in those too, not only in length. "
            f"Hours per run: it is committed run by run as it finishes (`{command}` resumes)."
        ),
        "",
    ]
    started = folder is not None and (folder / "sweep.json").is_file()
    done = _cells(folder) if started else []
    if not done:
        return [*lines, "No run is complete yet; the page gives no thesis-budget verdict.", ""]
    budget = preset_config(json.loads((folder / "sweep.json").read_text())["preset"])
    glance, rows = {}, []
    for spec, data, seeds in done:
        label = TASK_LABEL[spec.task]
        if spec.task in classroom:
            glance[f"{label}, classroom"] = classroom[spec.task]
            rows.append((f"{label}, classroom budget", classroom[spec.task]))
        glance[f"{label}, thesis budget (seeds {seeds})"] = data
        rows.append((f"{label}, thesis budget ({budget.epochs} × {budget.steps_per_epoch:,})", data))
    lines += [f"Below {MIN_SEEDS} seeds no verdict is given; each row names its seeds.", "", *_glance(glance)]
    return [
        *lines,
        *_two_cells(
            "### Final J per branch, both budgets",
            rows,
            "Each row's reference policies are scored on its own evaluation episodes (25 at "
            "the thesis budget, 10 at the classroom's).",
        ),
        *_rescored(folder, "The thesis's budget"),
    ]


def _rescored(folder: Path | None, what: str) -> list[str]:
    """A secondary sweep's cells (SAC, the thesis's budget) re-scored with the protocol from their committed logs:
    each chapter-5 claim tested as the protocol section tests it (:func:`protocol_decisions`), on the logged
    stand-in score (the mean of the last k logged evaluations: these sweeps did not keep their agents). Exploratory:
    Holm runs over this table's own tests, not the page's chapter-5 family, and nothing here decides a claim."""
    if folder is None or not (folder / "sweep.json").is_file():
        return []
    cells = csm_on_cells(folder)
    if not cells:
        return []
    protocol = load_protocol()
    rows, _ = protocol_decisions(cells, {}, protocol)  # no CSM-off cells: Hypothesis 1 is not asked here
    return [
        f"#### {what}, under the protocol",
        "",
        (
            f"The same runs, scored as the protocol scores the pilot (the mean of each run's last {protocol.last_k} "
            "logged evaluations, on the training's own start states: these runs did not keep their agents) and "
            "tested as *Under the protocol* tests the chapter-5 claims (t / TOST / non-inferiority, the thesis-Δ "
            "exclusion). Exploratory: Holm's correction runs over this table's own tests, and no verdict here "
            "enters the at-a-glance claims."
        ),
        "",
        *protocol_header(),
        *(protocol_row(protocol, d, label, task, fmt) for label, task, d, fmt in rows),
        "",
    ]


def _protocol_commit() -> str:
    """The commit that last changed the protocol file, as git knows it ("uncommitted" if it has changes)."""
    import subprocess

    where = {"cwd": PROTOCOL_FILE.parent, "capture_output": True, "text": True}
    try:
        dirty = subprocess.run(["git", "status", "--porcelain", "--", PROTOCOL_FILE.name], **where).stdout.strip()
        commit = subprocess.run(["git", "log", "-1", "--format=%h", "--", PROTOCOL_FILE.name], **where).stdout.strip()
    except OSError:
        return "unknown (no git)"
    return "uncommitted" if dirty or not commit else commit


def _verdict_text(d: dict) -> str:
    text = f"**{d['verdict']}**"
    if d["thesis_excluded"]:
        text += "; thesis-sized effect excluded"
    if d["exact_agrees"] is False:
        text += f" (t only: exact p {d['p_exact']:.3f})"
    return text


def protocol_header(where: str = "task") -> tuple[str, str]:
    """The protocol table's header (``where``: the second column's name) and rule, above :func:`protocol_row`s."""
    return (
        f"| claim | {where} | n | a − b [t interval] | thesis Δ | p → Holm | exact p | verdict |",
        "|---|---|---|---|---|---|---|---|",
    )


def protocol_row(protocol, d: dict, label: str, task: str, fmt: str, where: str | None = None) -> str:
    """One decision as a row under :func:`protocol_header`; ``where`` replaces the task column's text."""
    claim = protocol.claims[d["claim"]]
    where = TASK_LABEL[task] if where is None else where
    if d["n"] < protocol.min_seeds:
        return f"| {label} | {where} | {d['n']} | — | — | — | — | {d['verdict']} |"
    lo, hi = d["ci"]
    level = "95 %" if claim.kind == "greater" else f"{100 * (1 - 2 * protocol.alpha):.0f} %"
    margin = (
        f", margin ±{d['margin']:{fmt}}"
        if claim.kind == "parity"
        else (f", margin {d['margin']:{fmt}}" if claim.kind == "noninferior" else "")
    )
    delta = "—" if d["thesis_delta"] is None else f"{d['thesis_delta']:+{fmt}}"
    exact = (
        f"{d['p_exact']:.3f} ({'sign-flip' if d['paired'] else 'permutation'})" if claim.kind == "greater" else "—"
    )  # the exact tests test a zero difference, not a margin
    return (
        f"| {label} | {where} | {d['n']} | {d['mean']:+{fmt}} [{lo:+{fmt}}, {hi:+{fmt}}] ({level}"
        f"{margin}) | {delta} | {d['p']:.3f} → {d['p_adjusted']:.3f} | {exact} | {_verdict_text(d)} |"
    )


def protocol_decisions(
    by_task: dict, off_cells: dict, protocol=None, csm_on: dict | None = None
) -> tuple[list[tuple], list[str]]:
    """Every claim of the protocol decided on the committed cells, Holm-corrected within its family: a list of
    (claim label, task, decision of :func:`.analysis.decide_family`, number format) and the claims that could not be
    decided, each as a sentence. The results page's protocol table and the README's summary both read this.

    ``csm_on`` (default ``by_task``): the CSM-on cells Hypothesis 1 sets against ``off_cells``. Its gap
    difference needs both sides scored alike, so with re-runs in ``by_task`` it stays the pilot's CSM-on cells."""
    protocol = protocol or load_protocol()
    csm_on = by_task if csm_on is None else csm_on
    rows, missing = [], []
    for family in dict.fromkeys(c.family for c in protocol.claims.values()):
        decided, labels = [], []
        for claim in protocol.family(family):
            for task in claim.tasks:
                if claim.a.startswith("csm_"):
                    if task not in csm_on or task not in off_cells:
                        missing.append(f"{claim.label} on {TASK_LABEL[task]}: no CSM-off cell committed")
                        continue
                    gaps = {
                        side: np.subtract(d["full"][f"score_{claim.metric}"], d["ticket"][f"score_{claim.metric}"])
                        for side, d in (("on", csm_on[task]), ("off", off_cells[task]))
                    }
                    d = decide(
                        gaps["off"],
                        gaps["on"],
                        claim,
                        task,
                        protocol,
                        paired=False,
                        thesis_delta=csm_off_full_gain(off_cells[task]),
                    )
                elif task in by_task:
                    data = by_task[task]
                    try:
                        protocol.margin(claim, task, data["reference"])
                    except ValueError as error:
                        missing.append(f"{claim.label} on {TASK_LABEL[task]}: {error}")
                        continue
                    d = decide(
                        claim_values(data, claim.a, claim.metric),
                        claim_values(data, claim.b, claim.metric),
                        claim,
                        task,
                        protocol,
                        reference=data["reference"],
                    )
                else:
                    continue
                decided.append(d)
                labels.append((claim.label, task, ".1e" if claim.metric == "C_max" else ".1f"))
        rows += [(label, task, d, fmt) for d, (label, task, fmt) in zip(decide_family(decided, protocol), labels)]
    return rows, missing


def _protocol_sources(main: Path, by_task: dict, reruns: dict, protocol) -> list[str]:
    """Which cells the protocol's table decides on, per task: the finished re-run (held-out score) or the pilot
    (its logs' stand-in score), with the re-runs still under way and how far they are."""
    config = preset_config(json.loads((main / "sweep.json").read_text())["preset"])
    pilot = (
        f"the committed pilot run ({{n}} seeds), each run scored by the mean of its last {protocol.last_k} "
        f"logged evaluations on the training's own {config.episodes_per_test} start states (the pilot did not "
        "keep its agents)"
    )
    heldout = (
        f"its decisive re-run (`verdicts_{{task}}`, {{n}} seeds at the task's own preset, "
        f"`pretrained/sweeps/verdicts_{{task}}.yaml`), each run scored by its last {protocol.last_k} agents on the "
        f"protocol's {protocol.episodes} held-out start states"
    )
    lines = ["Each task's claims are decided on:", ""]
    for task in TASK_LABEL:
        rerun = reruns.get(task, {})
        if "data" in rerun:
            source = heldout.format(task=task, n=rerun["complete"])
        elif task in by_task:
            source = pilot.format(n=len(by_task[task]["full"]["final_J"]))
            if rerun:
                source += (
                    f". Its re-run has {rerun['complete']} of {rerun['planned']} seeds committed; its verdicts "
                    "wait for all of them (n was fixed before the runs)"
                )
        else:
            continue
        lines.append(f"- **{TASK_LABEL[task]}**: {source}.")
    return lines


def _hypothesis_sources(results_dir: Path) -> list[str]:
    """One line per Hypothesis 1 re-run: decided on it, or how far it is."""
    lines = []
    for task, entry in hypothesis_reruns(results_dir).items():
        state = (
            f"decided on its Hypothesis 1 re-run (`hypothesis1_{task}`, {entry['planned']} seeds per cell)"
            if "on" in entry
            else f"its Hypothesis 1 re-run has {entry['complete']} of {entry['planned']} seeds committed in both "
            "cells; until all are in, the pilot's cells decide"
        )
        lines.append(f"- **{TASK_LABEL[task]}**: {state}.")
    return ["", *lines] if lines else []


def _protocol_section(main: Path, by_task: dict, off_cells: dict, csm_off: Path | None) -> list[str]:
    """The claims of the protocol (docs/protocol.md) on the committed runs: t / TOST / non-inferiority with the
    exact p, Holm within each family, the thesis-effect exclusion; the cross-task aggregates; the seeds needed."""
    from . import aggregates, power

    protocol = load_protocol()
    if not by_task:
        return []
    reruns = rerun_cells(main.parent)
    cells = _protocol_cells(by_task, reruns)
    all_rerun = all("data" in reruns.get(t, {}) for t in by_task)  # else the aggregates stay on the pilot
    lines = [
        "## Under the protocol",
        "",
        (
            f"The protocol (`trikaya_lite/pretrained/sweeps/protocol.yaml`, version {protocol.version}, fixed in "
            f"commit `{_protocol_commit()}`; docs/protocol.md) scores a run by its last-k mean, never by best J. "
            "It tests each claim as it states it: paired t for 'A beats B', TOST against ± "
            f"{100 * protocol.parity_margin:.0f} % of the task's zero-to-scripted J range for 'on par', a "
            f"one-sided t against {protocol.c_max_margin:g} for C_max, Welch t for Hypothesis 1, each at "
            f"alpha = {protocol.alpha:g} with Holm's correction within its family. The exact p (sign-flip, "
            f"permutation) is shown beside; at five paired seeds it cannot fall below 2/32 = 0.0625."
        ),
        "",
        *_protocol_sources(main, by_task, reruns, protocol),
        "",
        *protocol_header(),
    ]
    h1_on, h1_off = hypothesis_cells(by_task, off_cells, main.parent)
    rows, missing = protocol_decisions(cells, h1_off, protocol, csm_on=h1_on)
    lines += [protocol_row(protocol, d, label, task, fmt) for label, task, d, fmt in rows]
    lines += [f"| {m} | | | | | | | |" for m in missing]
    sources = [
        f"{TASK_LABEL[t]} {protocol.thesis_delta_source(c, t)}"
        for c in protocol.claims.values()
        if isinstance(c.thesis_delta, tuple)
        for t in c.tasks
        if t in cells
    ]
    lines += [
        "",
        (
            f"Thesis Δ read from the thesis's numbers ({', '.join(sources)}): `max_J` where it gives no median, a "
            "larger effect than the medians', so the seeds it asks for are a floor. On the Circular Track the "
            "thesis's J is not on this page's scale (*The J scale*, below), so there its Δ, and whether an "
            "interval excludes it, compare numbers from two scales."
        ),
    ]
    lines += [
        "",
        (
            "Hypothesis 1's tasks: Table 5.4 lists the Circular Track and Planar Hit, while the thesis's Figs. "
            "5.14–5.15 show it on the Circular Track and Planar Defend; the protocol names all three. Its "
            "thesis Δ is Full's gain without CSM (the thesis: the ticket stays at its initial return while "
            "Full learns), measured on the CSM-off runs. The pilot's CSM-off runs are scored on the training's "
            "states, so Hypothesis 1 sets them against the pilot's CSM-on cells, scored alike, even where a "
            "task's re-run has finished; a task's own Hypothesis 1 re-run (`pretrained/sweeps/hypothesis1_<task>"
            ".yaml`: a CSM-on and a CSM-off cell at the same fresh seeds, both scored on the held-out states) "
            "replaces them once all its seeds are in."
        ),
        *_hypothesis_sources(main.parent),
        "",
    ]
    lines += _arithmetic_check(by_task, off_cells, main.parent)
    lines += [
        "### Across tasks (rliable's aggregates)",
        "",
        (
            f"Each run's last-{protocol.last_k} score normalised to zero policy = 0 and scripted policy = 1 "
            "(`experiment/aggregates.py`; the figure: `aggregates.plot_aggregates`). "
            + (
                "On the re-runs of every task."
                if all_rerun
                else "On the pilot's cells, scored alike on every task: the re-runs join once all four have "
                "finished (one task's many seeds would outweigh the others' few, scored on other states)."
            )
        ),
        "",
        *aggregates.aggregate_table(cells if all_rerun else by_task, protocol=protocol),
    ]
    lines += [
        "### How many seeds (`python -m trikaya_lite.experiment.power`)",
        "",
        power.format_rows(power.power_rows(main, csm_off, protocol), protocol),
        "",
    ]
    return lines


@functools.lru_cache(maxsize=None)
def _update_path(folder: Path) -> str:
    """The ``update_backend`` a one-cell sweep folder ran with ('auto' when its overrides do not set it)."""
    return json.loads((folder / "sweep.json").read_text()).get("overrides", {}).get("update_backend", "auto")


def _arithmetic_check(by_task: dict, off_cells: dict, results_dir: Path) -> list[str]:
    """Issue 35's arithmetic check: each finished re-run's verdicts beside those of the same seeds on the other
    update path (``arithmetic_<task>``), every claim decided as the protocol section decides it (Holm within the
    family, the other tasks' cells unchanged); the claims whose verdicts differ are named. While a check is
    unfinished, its progress."""
    reruns, checks = rerun_cells(results_dir), rerun_cells(results_dir, "arithmetic")
    if not checks:
        return []
    protocol = load_protocol()
    recommended = _protocol_cells(by_task, reruns)
    lines = [
        "### The arithmetic check",
        "",
        (
            "The re-runs train on the update path the project recommends (`auto`); the check trains the same "
            "seeds of the same cell on the other path (`pretrained/sweeps/arithmetic_<task>.yaml`), which computes "
            "the same equations and rounds differently in the last bit. A verdict that both paths give is one "
            "the seeds settle; one that differs, the arithmetic decided."
        ),
        "",
    ]
    finished = [t for t in TASK_LABEL if "data" in checks.get(t, {}) and "data" in reruns.get(t, {})]
    for task in TASK_LABEL:
        if task in checks and task not in finished:
            c = checks[task]
            waits = "" if "data" in reruns.get(task, {}) else " (and its re-run is not finished)"
            lines.append(
                f"- **{TASK_LABEL[task]}**: the check has {c['complete']} of {c['planned']} seeds committed{waits}; "
                "no verdict is compared before all are in."
            )
    if not finished:
        return [*lines, ""]
    decided = {}
    for path, cells in (
        ("re-run", recommended),
        ("check", {**recommended, **{t: checks[t]["data"] for t in finished}}),
    ):
        rows, _ = protocol_decisions(cells, off_cells, protocol, csm_on=by_task)
        decided[path] = {(d["claim"], t): (label, d, fmt) for label, t, d, fmt in rows if t in finished}
    lines += [
        "",
        "| claim | task | re-run (path) | check (path) | same verdict |",
        "|---|---|---|---|---|",
    ]
    differ = []
    for key, (label, d, fmt) in decided["re-run"].items():
        if protocol.claims[d["claim"]].a.startswith("csm_"):
            continue  # Hypothesis 1 stays on the pilot's cells: the check does not touch it
        task = key[1]
        e = decided["check"][key][1]
        paths = (_update_path(reruns[task]["folder"]), _update_path(checks[task]["folder"]))
        same = d["verdict"] == e["verdict"]
        if not same:
            differ.append(f"{label} on {TASK_LABEL[task]}")
        lines.append(
            f"| {label} | {TASK_LABEL[task]} | {d['mean']:+{fmt}} → {d['verdict']} ({paths[0]}, n = {d['n']}) | "
            f"{e['mean']:+{fmt}} → {e['verdict']} ({paths[1]}, n = {e['n']}) | {'yes' if same else '**no**'} |"
        )
    lines += [
        "",
        (
            "The two paths give the same verdict on every claim of " + ", ".join(TASK_LABEL[t] for t in finished) + "."
            if not differ
            else "The verdicts differ between the paths on: " + "; ".join(differ) + ". There the arithmetic, not the "
            "seeds, decided, and the page's verdict (on the recommended path) should be read as undecided."
        ),
        "",
    ]
    return lines


def _coverage(method: str, n: int) -> float:
    return stats.interval_coverage(method, n, trials=COVERAGE_TRIALS)


COVERAGE_TRIALS = 4000


def _coverage_note() -> str:
    """How often 95 % intervals hold the truth at few seeds (:func:`.stats.interval_coverage`), and why t decides."""
    cov = {(m, n): 100 * _coverage(m, n) for m in ("t", "percentile", "bca") for n in (5, 20)}
    return (
        f"**How much a verdict says.** On normally distributed values a nominal 95 % interval of the mean holds "
        f"the true mean in this share of samples ({COVERAGE_TRIALS:,} simulated samples each, "
        f"`stats.interval_coverage`): the paired Student t interval {cov['t', 5]:.0f} % at five seeds and "
        f"{cov['t', 20]:.0f} % at twenty; the percentile bootstrap {cov['percentile', 5]:.0f} % and "
        f"{cov['percentile', 20]:.0f} %; BCa {cov['bca', 5]:.0f} % and {cov['bca', 20]:.0f} %. So the page "
        "judges with t intervals: with a bootstrap over five seeds a claim 'A beats B' between two equal "
        f"branches would come out reproduced about {(100 - cov['percentile', 5]) / 2:.0f} % of the time instead "
        "of 2.5 %. Five seeds still decide little: the section *Under the protocol* says how many each claim "
        "needs, and *How robust the verdicts are to arithmetic* how much five seeds move."
    )


def render(
    main: Path,
    csm_off: Path | None = None,
    gamma: Path | None = None,
    sparsity: Path | None = None,
    sac: Path | None = None,
    prune_critic: Path | None = None,
    thesis_budget: Path | None = None,
    mujoco: Path | None = None,
    main_auto: Path | None = None,
    machine: str = "",
) -> str:
    """The whole page as markdown."""
    main_cells = _cells(main)
    critic_lines, critic_glance = _critic_pruned(prune_critic, main) if prune_critic is not None else ([], "")
    sweep = json.loads((main / "sweep.json").read_text())
    budget = preset_config(sweep["preset"])
    lines = [
        "# Results: the thesis side by side with what this project measures",
        "",
        "Generated by `python -m trikaya_lite.experiment.results` from finished sweeps; do not edit by hand.",
        (
            f"Machine: {machine or 'see docs/speed.md'}. Budget: preset `{sweep['preset']}` "
            f"({budget.epochs} epochs × {budget.steps_per_epoch:,} steps, {budget.episodes_per_test} evaluation "
            "episodes; the thesis used 50 × 5,000 and 25) with the numpy update path (equal to the torch update "
            "to 1e-6). Two runs shared the two cores with other work, so seconds per epoch are indicative only."
        ),
        "",
        _pruning_note([c for c in main_cells if c[0].csm], prune_critic is not None),
        "",
        (
            "**How to read a row.** Per seed, *final J* is the last epoch's evaluation and *best J* the highest "
            "one. `median (mean [95 % CI])` over seeds; the CI is a percentile bootstrap of the mean (descriptive). "
            "The paired difference is over seeds (each seed's branches share their seed and evaluation start "
            "states), with its paired Student t 95 % interval and how many seeds the first branch won. Verdicts "
            "(uncorrected; the section *Under the protocol* corrects them): a claim "
            "'A beats B' is **reproduced** when the interval lies above 0, **contradicted** below 0, "
            "**inconclusive** otherwise; 'A on par with B' is **not contradicted** when the interval holds 0 — five "
            "seeds cannot prove equality, only fail to find a difference. Branches that agree on every seed "
            "to 0.1 % (tiny networks ending at the same saturated policy) are a **tie**: 'A beats B' is then "
            "**contradicted (a tie)** however narrow the CI. Below three seeds no verdict is "
            "given. J uses the task's γ = 0.99 per step, so on the Circular Track it looks only 0.4 s "
            "ahead: compare every J with the reference policies of the same row."
        ),
        "",
        _coverage_note(),
        "",
    ]
    by_task = {spec.task: data for spec, data, _ in main_cells if spec.csm}
    off_cells = csm_off_cells(csm_off)
    lines += [
        "## At a glance",
        "",
        *_glance(by_task),
        *([critic_glance, ""] if critic_glance else []),
        *_protocol_section(main, by_task, off_cells, csm_off),
        "## Table 5.1 branches on the four tasks (ATACOM on)",
        "",
    ]
    for spec, data, seeds in main_cells:
        if spec.csm:
            lines += _task_section(
                spec, data, seeds, "python -m trikaya_lite sweep trikaya_lite/pretrained/sweeps/main.yaml"
            )
    on_cells = [c for c in main_cells if c[0].csm]
    on_specs = {spec.task: spec for spec, _, _ in on_cells}
    lines += [
        *_j_scale(on_cells),
        "",
        *_dynamics(on_cells),
        *_resources(on_cells),
        *_behaviour(on_cells),
        *critic_lines,
    ]
    off = [(spec, data) for spec, data, _ in _cells(csm_off) if not spec.csm] if csm_off is not None else []
    off = [(spec, data) for spec, data in off if spec.task in by_task]
    if off:
        rows = []
        for spec, data in off:
            rows += [
                (
                    f"{TASK_LABEL[spec.task]}, ATACOM on, {list(on_specs[spec.task].hidden)} → Table 5.1 ticket",
                    by_task[spec.task],
                ),
                (f"{TASK_LABEL[spec.task]}, CSM off, {list(spec.hidden)}, ζ {spec.sparsity:g}", data),
            ]
        lines += [
            "## Section 5.7: does the manifold make tickets? (Hypothesis 1)",
            "",
            *(f"- {TASK_LABEL[spec.task]}: {_gap_difference(by_task[spec.task], data)}" for spec, data in off),
            "",
        ]
        lines += _two_cells(
            "### CSM on and off, per branch",
            rows,
            "The thesis: without CSM the ticket fails to learn (stays near its initial return) while "
            "Full converges; with CSM the ticket matches Full. Regenerate: `python -m trikaya_lite "
            "sweep trikaya_lite/pretrained/sweeps/csm_off.yaml`. Table 5.4 lists the CSM-on ticket "
            "as [4, 4], Table 5.1 as [1, 1]; the CSM-on row uses Table 5.1's.",
        )
    if gamma is not None and "circular_track" in by_task:
        rows = [("γ = 0.99 per 1/250 s step (thesis; 0.4 s horizon)", by_task["circular_track"])]
        rows += [
            (f"γ = {spec.full_config().gamma:g} per step (critic)", data)
            for spec, data, _ in _cells(gamma)
            if spec.task == "circular_track"
        ]
        lines += _two_cells(
            "## Discount study (Circular Track)",
            rows,
            "The critic's γ changes; J is still scored with the task's γ = 0.99 per step so the "
            "columns stay comparable. Does the branch ranking change? Regenerate: "
            "`python -m trikaya_lite sweep trikaya_lite/pretrained/sweeps/gamma.yaml`.",
        )
        lines += [
            "Final R (undiscounted return, the task's own score), median over seeds: "
            + "; ".join(
                f"{label.split(' (')[0]}: "
                + ", ".join(f"{BRANCH_LABELS[b]} {np.median(data[b]['final_R']):.0f}" for b in BRANCHES)
                for label, data in rows
            )
            + ".",
            "",
        ]
    if sparsity is not None:
        cells = [
            (spec.sparsity, data) for spec, data, _ in _cells(sparsity) if spec.csm and spec.task == "circular_track"
        ]
        cells += [(spec.sparsity, data) for spec, data, _ in main_cells if spec.csm and spec.task == "circular_track"]
        rows = [(f"Circular Track, ζ = {zeta:g}", data) for zeta, data in sorted(cells, key=lambda c: c[0])]
        lines += _two_cells(
            "## Sparsity sweep (Circular Track, the notebooks' slider)",
            rows,
            "Full is the same run at every ζ (same seed and budget). Regenerate: `python -m "
            "trikaya_lite sweep trikaya_lite/pretrained/sweeps/sparsity.yaml`.",
        )
    if sac is not None:
        rows = [(f"{TASK_LABEL[spec.task]}, SAC", data) for spec, data, _ in _cells(sac)]
        rows += [
            (f"{TASK_LABEL[t]}, DDPG", by_task[t]) for t in ("circular_track", "planar_hit", "iiwa_hit") if t in by_task
        ]
        lines += _two_cells(
            "## Appendix A: SAC instead of DDPG",
            rows,
            "The thesis: SAC tickets track the full SAC agent as DDPG's do, at a higher cost. SAC and "
            "DDPG rows of a task share the evaluation start states, so the DDPG row's reference "
            "policies hold for the SAC row. Regenerate: `python -m trikaya_lite sweep "
            "trikaya_lite/pretrained/sweeps/sac.yaml` (it resumes).",
        )
        lines += _rescored(sac, "SAC")
    lines += [
        *_thesis_budget(thesis_budget, by_task),
        *_engines(main, mujoco, main_cells),
        *_arithmetic(main_auto, main_cells),
    ]
    given = {"csm_off": csm_off, "gamma": gamma, "sparsity": sparsity, "sac": sac, "prune_critic": prune_critic}
    missing = [name for name, folder in given.items() if folder is None or not (folder / "sweep.json").is_file()]
    partial = _partial_cells(
        {"main": main, **given, "mujoco": mujoco, "thesis_budget": thesis_budget, "main_auto": main_auto}
    )
    if missing or partial:
        lines += ["## Not yet measured with the fixed controller", ""]
    if missing:
        lines += [
            (
                "These sweeps have no committed runs yet, so the page has no section for them. Their earlier "
                "figures came from the controller whose slack flipped α's meaning (docs/learning.md) and were "
                "removed rather than shown beside the new ones; git history keeps them. Each resumes where it "
                "stops:"
            ),
            "",
            *(
                f"- `python -m trikaya_lite sweep trikaya_lite/pretrained/sweeps/{name}.yaml --commit`"
                for name in missing
            ),
            "",
        ]
    if partial:
        lines += [
            "Started sweeps whose cells are not all complete (the sections above use the complete seeds):",
            "",
            *partial,
            "",
        ]
    return "\n".join(lines) + "\n"


def _partial_cells(folders: dict) -> list[str]:
    """One line per cell of a started sweep with fewer complete seeds than the sweep asks for.

    The cells are those the folder's ``sweep.json`` records and, for a sweep started on part of its
    grid (it records only that part), the rest of its sweep file's (``pretrained/sweeps/<name>.yaml``)
    when both use the same preset.
    """
    lines = []
    for name, folder in folders.items():
        if folder is None or not (folder / "sweep.json").is_file():
            continue
        recorded = load_sweep(json.loads((folder / "sweep.json").read_text()) | {"out": str(folder)})
        grid = SWEEP_FILES / f"{name}.yaml"
        wanted = load_sweep(grid) if grid.is_file() else None
        cells = {
            **(wanted.cells() if wanted is not None and wanted.preset == recorded.preset else {}),
            **recorded.cells(),
        }
        for cell, spec in cells.items():
            seeds = [s for s in spec.seeds if run_is_complete(spec, folder / cell, s)]
            if len(seeds) < len(spec.seeds):
                lines.append(
                    f"- `{name}`, {cell}: {len(seeds)} of {len(spec.seeds)} seeds complete (`{name}.yaml` resumes it)"
                )
    return lines


SWEEPS = (
    "csm-off",
    "gamma",
    "sparsity",
    "sac",
    "prune-critic",
    "thesis-budget",
    "mujoco",  # besides main
    "main-auto",
)


README = Path(__file__).resolve().parents[2] / "README.md"
SUMMARY_BLOCK = ("<!-- results-summary:begin -->", "<!-- results-summary:end -->")


def readme_summary(main: Path = RESULTS_DIR / "main", csm_off: Path | None = RESULTS_DIR / "csm_off") -> str:
    """The README's two bullets on the verdicts, rendered from the committed sweeps as the results page is: what the
    protocol decides on them (Holm within each family), where a thesis-sized effect is excluded, and the seeds that
    Ticket > Random Short needs for 80 % power (:func:`.power.power_rows`)."""
    from . import power

    protocol = load_protocol()
    by_task = csm_on_cells(Path(main))
    off_cells = csm_off_cells(csm_off)
    reruns = rerun_cells(Path(main).parent)
    h1_on, h1_off = hypothesis_cells(by_task, off_cells, Path(main).parent)
    rows, _ = protocol_decisions(_protocol_cells(by_task, reruns), h1_off, protocol, csm_on=h1_on)
    finished = [f"{TASK_LABEL[t]} ({r['complete']} seeds)" for t, r in reruns.items() if "data" in r]
    sources = (
        f"the re-runs of {' and '.join(finished)} and the committed pilot on the other tasks"
        if finished
        else "the committed pilot"
    )
    undecided = ("inconclusive", "undecided", "not enough seeds")
    decided = [
        f"{label} on {TASK_LABEL[task]}: {d['verdict']}" for label, task, d, _ in rows if d["verdict"] not in undecided
    ]
    excluded: dict[str, list[str]] = {}
    for label, task, d, _ in rows:
        if d["thesis_excluded"]:
            excluded.setdefault(label, []).append(TASK_LABEL[task])
    n = sorted({d["n"] for _, _, d, _ in rows})
    seeds = {r.task: r.needed for r in power.power_rows(main, csm_off, protocol) if r.claim == "ticket_beats_short"}
    tasks = [t for t in TASK_LABEL if t in seeds]
    return "\n".join(
        [
            f"- **At {'/'.join(map(str, n))} seeds little is decided.** Under the protocol (paired t, TOST parity, "
            f"Holm within each family) {sources} decide {len(decided)} of {len(rows)} claims"
            + (f" ({'; '.join(decided)})" if decided else "")
            + "; a thesis-sized effect is excluded for "
            + ("; ".join(f"{label} on {', '.join(t)}" for label, t in excluded.items()) or "no claim")
            + ". Everything else is undecided at this n.",
            "- **How many seeds** (`python -m trikaya_lite.experiment.power`): for 80 % power on Ticket > Random Short, "
            + " / ".join(str(seeds[t]["full"]) for t in tasks)
            + f" seeds ({' / '.join(TASK_LABEL[t] for t in tasks)}) at the thesis's effect, "
            + " / ".join(str(seeds[t]["half"]) for t in tasks)
            + " at half of it; `python -m trikaya_lite sweep FILE --dry-run` prints any sweep's plan and wall time.",
        ]
    )


def replace_summary(text: str, summary: str) -> str:
    """``text`` (the README) with its results-summary block replaced by ``summary``; a README without it is refused."""
    begin, end = SUMMARY_BLOCK
    if begin not in text or end not in text:
        raise ValueError(f"the README has no {begin} ... {end} block for the results summary")
    head, rest = text.split(begin, 1)
    return head + begin + "\n" + summary + "\n" + end + rest.split(end, 1)[1]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m trikaya_lite.experiment.results", description=__doc__.split("\n")[0]
    )
    parser.add_argument(
        "--main",
        default=str(RESULTS_DIR / "main"),
        help="the main sweep folder (four tasks, Table 5.1; default: the committed one)",
    )
    for name in SWEEPS:
        default = RESULTS_DIR / name.replace("-", "_")
        parser.add_argument(
            f"--{name}",
            default=str(default) if (default / "sweep.json").exists() else None,
            help=f"the {name} sweep folder (default: the committed one, if any)",
        )
    parser.add_argument("--machine", default="", help="machine description for the header")
    parser.add_argument("--out", default="docs/RESULTS.md")
    parser.add_argument(
        "--readme",
        default=None,
        help="the README whose results summary is rewritten too (default: the repository's README, but only when "
        "the page is rendered from the committed main sweep; 'none': never)",
    )
    args = parser.parse_args(argv)
    folders = {k: Path(getattr(args, k)) if getattr(args, k) else None for k in (n.replace("-", "_") for n in SWEEPS)}
    Path(args.out).write_text(render(Path(args.main), machine=args.machine, **folders))
    if args.readme is None:  # by default only the committed main sweep's page rewrites the README
        readme = README if Path(args.main).resolve() == (RESULTS_DIR / "main").resolve() else None
    else:
        readme = None if args.readme == "none" else Path(args.readme)
    if readme is None:
        print(f"wrote {args.out}")
        return 0
    readme.write_text(replace_summary(readme.read_text(), readme_summary(Path(args.main), folders.get("csm_off"))))
    print(f"wrote {args.out} and the results summary of {readme}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
