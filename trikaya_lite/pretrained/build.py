"""Package finished sweeps into ``trikaya_lite/pretrained/data`` with a manifest (docs/pretrained.md).

::

    python -m trikaya_lite sweep trikaya_lite/pretrained/sweeps/main.yaml          # the four tasks, 5 seeds
    python -m trikaya_lite sweep trikaya_lite/pretrained/sweeps/sparsity.yaml      # several zeta per task
    python -m trikaya_lite sweep trikaya_lite/pretrained/sweeps/csm_off.yaml       # Section 5.7, Table 5.4
    python -m trikaya_lite.pretrained [MAIN] [--sparsity DIR] [--csm-off DIR]   # default MAIN: the committed sweep
    python -m trikaya_lite.pretrained --keep-agents --csm-off DIR               # only the sweep files, from logs

A sweep not given keeps its earlier file (the sparsity sweep, the CSM comparison), and the manifest's
``carried_over`` names the build and commit it comes from. ``--keep-agents`` (:func:`refresh`) rewrites only the
sweep files it is given, from committed logs, and keeps the shipped agents: their checkpoints stay on the machine
that trained them, the logs are in git.

For each task of the main sweep, the ``best`` checkpoint of seed 0 of every branch (networks only,
no optimiser state) is re-saved with :func:`~trikaya_lite.experiment.checkpoints.save_agent`, and
re-evaluated on a few fixed start states; that J goes into the manifest so a test can check that the
shipped file still plays the way it did. Logs are trimmed to the metric and time columns.
"""

from __future__ import annotations

import argparse
import datetime
import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
from scipy.stats import rankdata

from .. import make
from ..experiment.checkpoints import package_versions, save_agent, sha256_of
from ..experiment.evaluate import evaluate
from ..experiment.logs import read_log
from ..experiment.pipeline import PipelineSpec
from ..experiment.sweep import complete_cells
from ..experiment.heldout import read_score
from ..experiment.train import load_run_agent, read_run_spec
from . import BRANCHES, DATA

__all__ = ["build", "refresh", "reship", "env_settings", "representative_seed", "LOG_COLUMNS", "MAX_BYTES"]

LOG_COLUMNS = (
    "epoch",
    "J",
    "R",
    "C_avg",
    "C_max",
    "C_dq_max",
    "env_steps",
    "updates",
    "critic_loss",
    "actor_loss",
    "wall_time_s",
    "train_time_s",
    "eval_time_s",
    "peak_rss_mb",
)
MAX_BYTES = 20 * 1024 * 1024  # docs/pretrained.md: at most 20 MB in all
CHECK_EPISODES = 3
SWEEPS = "trikaya_lite/pretrained/sweeps"
RESULTS = Path(__file__).with_name("results") / "main"  # where sweeps/main.yaml writes (and git keeps its runs)


def _trim(rows: list[dict]) -> list[dict]:
    return [{k: row[k] for k in LOG_COLUMNS if k in row} for row in rows]


def _branch_logs(cell_dir: Path, seeds: list[int]) -> dict:
    return {b: {str(s): _trim(read_log(cell_dir / f"seed_{s}" / b)) for s in seeds} for b in BRANCHES}


def env_settings(run: dict) -> dict:
    """The ``make`` settings besides backend and csm that a run (its ``run.json``) trained with.

    Today ``atacom_rate`` when it is not the thesis's ``"control"`` (the hockey presets re-project at every
    physics step, docs/learning_hockey.md section 8); a shipped agent is replayed and shown in that env.
    """
    rate = run.get("atacom_rate", "control")
    return {} if rate == "control" else {"atacom_rate": rate}


def _ship_agent(
    task: str, branch: str, spec: PipelineSpec, cell_dir: Path, seed: int, out: Path, checkpoint: str = "best"
) -> dict:
    """Re-save seed ``seed``'s ``checkpoint`` ('best' or 'last') agent of ``branch`` under ``out/task/``, described."""
    run_dir = cell_dir / f"seed_{seed}" / branch
    agent = load_run_agent(run_dir, checkpoint)
    rows = read_log(run_dir)
    run = read_run_spec(run_dir)
    best = json.loads((run_dir / "checkpoints" / "best.json").read_text())
    epoch = best.get("epoch") if checkpoint == "best" else rows[-1]["epoch"]
    settings = env_settings(run)
    stem = out / task / branch
    save_agent(
        stem,
        agent,
        optimizers=False,
        task=task,
        branch=branch,
        seed=seed,
        preset=spec.preset,
        best_epoch=best.get("epoch"),
        checkpoint=checkpoint,
        epoch=epoch,
        env=settings,
    )
    env = make(task, backend=spec.backend, csm=spec.csm, **settings)
    check = evaluate(env, agent.frozen_policy(), CHECK_EPISODES, seed=spec.eval_seed)
    final = rows[-1]
    return {
        "stem": f"{task}/{branch}",
        "files": [f"{task}/{branch}.pt", f"{task}/{branch}.json"],
        "seed": seed,
        "preset": spec.preset,
        "backend": spec.backend,
        "csm": spec.csm,
        "env": settings,
        "checkpoint": checkpoint,
        "epoch": epoch,
        "best_epoch": best.get("epoch"),
        "actor_hidden": list(agent.actor.hidden),
        "critic_hidden": list(agent.critic.hidden),
        "config": run["config"],
        "run_metrics": {
            "best_J": best["metrics"]["J"],
            "final_J": final["J"],
            "final_R": final["R"],
            "final_C_max": final["C_max"],
            "epochs": final["epoch"],
        },
        "check": {
            "episodes": CHECK_EPISODES,
            "eval_seed": spec.eval_seed,
            "backend": spec.backend,
            "csm": spec.csm,
            "slack": env.controller.slack,
            "J": float(check.J),
            "R": float(check.R),
            "C_max": float(check.C_max),
        },
    }


def _sparsity_sweep(sweep_dir: Path, main_cells: list) -> dict:
    """{task: {zeta: {"ticket_hidden": {seed: sizes}, branch: {seed: rows}}}} over the sparsity and main sweeps."""
    result: dict = {}
    for _, spec, cell_dir, seeds in [*main_cells, *complete_cells(sweep_dir)]:
        if not seeds or not spec.csm:
            continue
        cell = _branch_logs(cell_dir, seeds)
        cell["ticket_hidden"] = {
            str(s): json.loads((cell_dir / f"seed_{s}" / "pruning.json").read_text())["actor_hidden"] for s in seeds
        }
        result.setdefault(spec.task, {})[f"{spec.sparsity:g}"] = cell
    return result


def _csm_comparison(sweep_dir: Path, main_cells: list) -> dict:
    """{task: {"on"|"off": {"hidden", "sparsity", "ticket_hidden", "logs"}}} for Section 5.7 (CSM toggle)."""
    result: dict = {}
    for _, spec, cell_dir, seeds in [*main_cells, *complete_cells(sweep_dir)]:
        if not seeds:
            continue
        side = {
            "hidden": list(spec.hidden),
            "sparsity": spec.sparsity,
            "logs": _branch_logs(cell_dir, seeds),
            "ticket_hidden": {
                str(s): json.loads((cell_dir / f"seed_{s}" / "pruning.json").read_text())["actor_hidden"] for s in seeds
            },
        }
        result.setdefault(spec.task, {})["on" if spec.csm else "off"] = side
    return {task: sides for task, sides in result.items() if len(sides) == 2}


def _carry_over(out: Path, rebuilt: dict) -> dict:
    """The files of sweeps not rebuilt this time (``rebuilt[name]`` None), kept with where they came from.

    A partial rebuild (say, the main sweep re-run, the sparsity sweep not yet) keeps the earlier sparsity
    and CSM files rather than dropping them, and the manifest says which build and commit they are from
    (``carried_over``), so a notebook reading them can say so. ``{name: (text, provenance)}``.
    """
    old = out / "manifest.json"
    if not old.exists():
        return {}
    earlier = json.loads(old.read_text())
    carried = {}
    for name, source in rebuilt.items():
        if source is None and (out / name).exists():
            slacks = {
                e["check"].get("slack") for branches in earlier.get("agents", {}).values() for e in branches.values()
            }
            provenance = earlier.get("carried_over", {}).get(name) or {
                "built": earlier.get("built"),
                "git_commit": earlier.get("git_commit"),
                # builds before the slack option existed ran the thesis-literal signed slack
                "slack": ", ".join(sorted(str(x) for x in slacks if x)) or "signed",
                "regenerate": [c for c in earlier.get("regenerate", []) if "sweep" in c],
            }
            carried[name] = ((out / name).read_text(), provenance)
    return carried


def _git_commit() -> str:
    try:
        return subprocess.run(
            ["git", "rev-parse", "HEAD"], capture_output=True, text=True, check=True, cwd=Path(__file__).parent
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def _file_table(out: Path) -> tuple[dict, int]:
    """``({relative path: {"sha256", "bytes"}}, total bytes)`` of every data file but the manifest, within MAX_BYTES."""
    files = {
        str(p.relative_to(out)): {"sha256": sha256_of(p), "bytes": p.stat().st_size}
        for p in sorted(out.rglob("*"))
        if p.is_file() and p.name != "manifest.json"
    }
    total = sum(f["bytes"] for f in files.values())
    if total > MAX_BYTES:
        raise ValueError(f"pretrained data is {total / 2**20:.1f} MB, over the {MAX_BYTES / 2**20:.0f} MB limit")
    return files, total


def _write(path: Path, data) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data, indent=1, sort_keys=True))


def build(
    main: str | Path,
    sparsity: str | Path | None = None,
    csm_off: str | Path | None = None,
    out: str | Path = DATA,
    seed: int = 0,
) -> dict:
    """Write agents, logs, summaries, the sparsity sweep, the CSM comparison and ``manifest.json`` to ``out``."""
    main, out = Path(main), Path(out)
    carried = _carry_over(out, {"sparsity_sweep.json": sparsity, "csm_comparison.json": csm_off})
    kept = _reshipped_tasks(out)
    if out.exists():
        shutil.rmtree(out)
    for name, (text, _provenance) in carried.items():
        out.mkdir(parents=True, exist_ok=True)
        (out / name).write_text(text)
    for relative, blob in kept["files"].items():
        (out / relative).parent.mkdir(parents=True, exist_ok=True)
        (out / relative).write_bytes(blob)
    cells = [c for c in complete_cells(main) if c[1].csm]
    agents, tasks_seeds = dict(kept["agents"]), dict(kept["seeds_in_logs"])
    for _, spec, cell_dir, seeds in cells:
        if spec.task in kept["reshipped"]:  # shipped from its decisive re-run: not reverted to the main sweep's
            continue
        if seed not in seeds:
            raise ValueError(f"{cell_dir}: seed {seed} is not complete; finish the sweep first")
        agents[spec.task] = {b: _ship_agent(spec.task, b, spec, cell_dir, seed, out) for b in BRANCHES}
        _write(out / spec.task / "logs.json", _branch_logs(cell_dir, seeds))
        if (cell_dir / "summary.json").exists():
            shutil.copy(cell_dir / "summary.json", out / spec.task / "summary.json")
        tasks_seeds[spec.task] = seeds
    if sparsity is not None:
        _write(out / "sparsity_sweep.json", _sparsity_sweep(Path(sparsity), cells))
    if csm_off is not None:
        _write(out / "csm_comparison.json", _csm_comparison(Path(csm_off), cells))
    files, total = _file_table(out)
    regenerate = [
        f"python -m trikaya_lite sweep {SWEEPS}/main.yaml",
        *([f"python -m trikaya_lite sweep {SWEEPS}/sparsity.yaml"] if sparsity is not None else []),
        *([f"python -m trikaya_lite sweep {SWEEPS}/csm_off.yaml"] if csm_off is not None else []),
        "python -m trikaya_lite.pretrained "
        + str(main)
        + (f" --sparsity {sparsity}" if sparsity else "")
        + (f" --csm-off {csm_off}" if csm_off else ""),
    ]
    manifest = {
        "built": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "git_commit": _git_commit(),
        "versions": package_versions(),
        "regenerate": regenerate,
        "carried_over": {name: provenance for name, (_, provenance) in carried.items()},
        "shipped_seed": seed,
        "seeds_in_logs": tasks_seeds,
        "total_bytes": total,
        "agents": agents,
        "files": files,
        **({"reshipped": kept["reshipped"]} if kept["reshipped"] else {}),
    }
    _write(out / "manifest.json", manifest)
    return manifest


def _reshipped_tasks(out: Path) -> dict:
    """What a rebuild keeps of the tasks :func:`reship` replaced: their files (bytes), entries, seeds and records.

    Their agents come from checkpoints that stay on the machine that trained the re-run, so rebuilding from the
    main sweep must not throw them away; ``reship`` again (or delete the task's ``reshipped`` record) to change them.
    """
    kept = {"files": {}, "agents": {}, "seeds_in_logs": {}, "reshipped": {}}
    if not (out / "manifest.json").exists():
        return kept
    earlier = json.loads((out / "manifest.json").read_text())
    for task, info in earlier.get("reshipped", {}).items():
        kept["reshipped"][task] = info
        kept["agents"][task] = earlier["agents"][task]
        kept["seeds_in_logs"][task] = earlier["seeds_in_logs"][task]
        kept["files"].update({f: (out / f).read_bytes() for f in earlier["files"] if f.startswith(f"{task}/")})
    return kept


def refresh(
    main: str | Path, sparsity: str | Path | None = None, csm_off: str | Path | None = None, out: str | Path = DATA
) -> dict:
    """Rewrite only the sweep files given (sparsity sweep, CSM comparison) in ``out``; keep the shipped agents.

    What :func:`build` would write for them, from the committed logs of ``main`` (the CSM-on sides and the
    ζ of the main sweep) and the given sweep. The agents, their logs and checks are untouched, so their
    checkpoints need not be on this machine. The manifest's file table is renewed, and ``refreshed`` records
    per file when, from which commit and from which sweep it was rewritten; a ``carried_over`` entry for it
    is dropped.
    """
    main, out = Path(main), Path(out)
    if sparsity is None and csm_off is None:
        raise ValueError("nothing to refresh: give --sparsity and/or --csm-off")
    manifest_path = out / "manifest.json"
    if not manifest_path.exists():
        raise ValueError(f"{manifest_path} is missing: build the data first (python -m trikaya_lite.pretrained)")
    manifest = json.loads(manifest_path.read_text())
    cells = [c for c in complete_cells(main) if c[1].csm]
    now = datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")
    for name, source, make_file in (
        ("sparsity_sweep.json", sparsity, _sparsity_sweep),
        ("csm_comparison.json", csm_off, _csm_comparison),
    ):
        if source is None:
            continue
        _write(out / name, make_file(Path(source), cells))
        manifest.setdefault("refreshed", {})[name] = {"built": now, "git_commit": _git_commit(), "from": str(source)}
        manifest.get("carried_over", {}).pop(name, None)
    manifest["files"], manifest["total_bytes"] = _file_table(out)
    _write(manifest_path, manifest)
    return manifest


def representative_seed(cell_dir: Path, seeds: list[int]) -> tuple[int, dict]:
    """The seed to ship from a cell scored by the protocol: the one nearest the middle on every branch at once.

    Each branch's held-out scores (docs/protocol.md) are ranked over every complete seed; a seed's distance
    is its largest |rank - middle rank| over the three branches (then their sum, then the lower seed).
    Only seeds whose runs still have their checkpoints on this machine can be shipped (the committed
    records keep none), so the ranks use every seed and the choice is among those present. Picking the
    middle rather than the best seed ships agents that play as typical runs of the cell do, the ticket and
    Random-Short beside Full from the same seed. Returns ``(seed, {"rule", "seeds", "candidates",
    "median_J", "seed_J"})`` (per branch), what the manifest records of the choice.
    """
    scores: dict[str, dict[int, float]] = {b: {} for b in BRANCHES}
    for s in seeds:
        for b in BRANCHES:
            score = read_score(cell_dir / f"seed_{s}" / b)
            if score is None:
                raise ValueError(
                    f"{cell_dir}/seed_{s}/{b} has no held-out score.json: only a protocol cell can be reshipped"
                )
            scores[b][s] = float(score["J"])
    present = [s for s in seeds if all((cell_dir / f"seed_{s}" / b / "checkpoints").is_dir() for b in BRANCHES)]
    if not present:
        raise ValueError(
            f"{cell_dir}: no seed has its checkpoints here (the committed records keep none); "
            "point at the folder the sweep trained in"
        )
    middle = (len(seeds) + 1) / 2
    ranks = {b: dict(zip(seeds, rankdata([scores[b][s] for s in seeds]))) for b in BRANCHES}

    def distance(s: int) -> tuple:
        gaps = [abs(ranks[b][s] - middle) for b in BRANCHES]
        return max(gaps), sum(gaps), s

    seed = min(present, key=distance)
    return seed, {
        "rule": "held-out scores (docs/protocol.md) ranked per branch; the seed with checkpoints whose largest "
        "distance from the middle rank over the branches is smallest",
        "seeds": len(seeds),
        "candidates": len(present),
        "median_J": {b: float(np.median(list(scores[b].values()))) for b in BRANCHES},
        "seed_J": {b: scores[b][seed] for b in BRANCHES},
    }


def _repository_path(path: Path) -> str:
    """``path`` from its ``trikaya_lite/`` folder on, so the manifest names no machine's directories."""
    parts = path.resolve().parts
    return str(Path(*parts[parts.index("trikaya_lite") :])) if "trikaya_lite" in parts else str(path)


def reship(sweep_dir: str | Path, out: str | Path = DATA, seed: int | None = None, checkpoint: str = "last") -> dict:
    """Replace one task's shipped agents, logs and summary by those of a finished protocol cell (issue 32, item 6).

    ``sweep_dir`` holds one cell of one task (a ``verdicts_<task>`` re-run, in the folder it trained in, with
    checkpoints). Each branch's ``checkpoint`` agent (default ``last``: the protocol scores the last agents and
    never the best) of ``seed`` (default :func:`representative_seed`) is shipped with the env settings it trained
    with (``entry["env"]``, which :func:`trikaya_lite.pretrained.make_for` applies), the cell's logs of every seed
    and its summary replace the task's, and ``manifest["reshipped"][task]`` records from where, when, which
    commit and why that seed. The other tasks and the sweep files stay as they are.
    """
    sweep_dir, out = Path(sweep_dir), Path(out)
    manifest_path = out / "manifest.json"
    if not manifest_path.exists():
        raise ValueError(f"{manifest_path} is missing: build the data first (python -m trikaya_lite.pretrained)")
    cells = [c for c in complete_cells(sweep_dir) if c[3]]
    if len(cells) != 1:
        raise ValueError(f"{sweep_dir}: reshipping takes a sweep of one cell with finished seeds, found {len(cells)}")
    _, spec, cell_dir, seeds = cells[0]
    if seed is None:
        seed, choice = representative_seed(cell_dir, seeds)
    elif seed not in seeds:
        raise ValueError(f"{cell_dir}: seed {seed} is not complete; complete seeds: {seeds}")
    else:
        choice = {"rule": "given", "seeds": len(seeds)}
    manifest = json.loads(manifest_path.read_text())
    task = spec.task
    if task not in manifest["agents"]:
        raise ValueError(f"{task!r} has no shipped agents to replace; shipped: {sorted(manifest['agents'])}")
    manifest["agents"][task] = {b: _ship_agent(task, b, spec, cell_dir, seed, out, checkpoint) for b in BRANCHES}
    _write(out / task / "logs.json", _branch_logs(cell_dir, seeds))
    shutil.copy(cell_dir / "summary.json", out / task / "summary.json")
    manifest["seeds_in_logs"][task] = seeds
    sweep_file = Path(__file__).with_name("sweeps") / f"{sweep_dir.name}.yaml"
    manifest.setdefault("reshipped", {})[task] = {
        "built": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "git_commit": _git_commit(),
        "from": _repository_path(cell_dir),
        "seed": seed,
        "checkpoint": checkpoint,
        "choice": choice,
        "regenerate": [
            *([f"python -m trikaya_lite sweep {SWEEPS}/{sweep_dir.name}.yaml"] if sweep_file.exists() else []),
            f"python -m trikaya_lite.pretrained --reship {_repository_path(sweep_dir)}",
        ],
    }
    manifest["files"], manifest["total_bytes"] = _file_table(out)
    _write(manifest_path, manifest)
    return manifest


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m trikaya_lite.pretrained", description=__doc__.split("\n")[0])
    parser.add_argument(
        "main",
        nargs="?",
        default=str(RESULTS),
        help="folder of the finished main sweep (all four "
        "tasks; default: the committed one, trikaya_lite/pretrained/results/main)",
    )
    parser.add_argument("--sparsity", help="folder of the finished sparsity sweep")
    parser.add_argument("--csm-off", help="folder of the finished CSM-off sweep (Section 5.7)")
    parser.add_argument("--out", default=str(DATA), help="where to write (default: the package's data folder)")
    parser.add_argument(
        "--seed", type=int, help="the seed whose agents are shipped (default 0; with --reship, the median one)"
    )
    parser.add_argument(
        "--keep-agents",
        action="store_true",
        help="rewrite only the sweep files given, from "
        "committed logs, and keep the shipped agents (no checkpoints needed)",
    )
    parser.add_argument(
        "--reship",
        metavar="SWEEP",
        help="replace one task's agents, logs and summary by a finished protocol sweep's (its training folder, "
        "with checkpoints); --seed picks the seed, else the one nearest the cell's median score",
    )
    args = parser.parse_args(argv)
    try:
        if args.reship:
            manifest = reship(args.reship, args.out, args.seed)
        elif args.keep_agents:
            manifest = refresh(args.main, args.sparsity, args.csm_off, args.out)
        else:
            manifest = build(args.main, args.sparsity, args.csm_off, args.out, 0 if args.seed is None else args.seed)
    except ValueError as error:
        parser.exit(2, f"error: {error}\n")
    for task, branches in manifest["agents"].items():
        print(task, {b: round(e["check"]["J"], 3) for b, e in branches.items()})
    print(f"{len(manifest['files'])} files, {manifest['total_bytes'] / 2**20:.2f} MB -> {args.out}")
    return 0
