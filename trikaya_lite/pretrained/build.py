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

from .. import make
from ..experiment.checkpoints import package_versions, save_agent, sha256_of
from ..experiment.evaluate import evaluate
from ..experiment.logs import read_log
from ..experiment.pipeline import PipelineSpec
from ..experiment.sweep import complete_cells
from ..experiment.train import load_run_agent
from . import BRANCHES, DATA

__all__ = ["build", "refresh", "LOG_COLUMNS", "MAX_BYTES"]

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


def _ship_agent(task: str, branch: str, spec: PipelineSpec, cell_dir: Path, seed: int, out: Path) -> dict:
    """Re-save seed ``seed``'s best agent of ``branch`` under ``out/task/`` and describe it."""
    run_dir = cell_dir / f"seed_{seed}" / branch
    agent = load_run_agent(run_dir, "best")
    rows = read_log(run_dir)
    best = json.loads((run_dir / "checkpoints" / "best.json").read_text())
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
    )
    env = make(task, backend=spec.backend, csm=spec.csm)
    check = evaluate(env, agent.frozen_policy(), CHECK_EPISODES, seed=spec.eval_seed)
    final = rows[-1]
    return {
        "stem": f"{task}/{branch}",
        "files": [f"{task}/{branch}.pt", f"{task}/{branch}.json"],
        "seed": seed,
        "preset": spec.preset,
        "backend": spec.backend,
        "csm": spec.csm,
        "checkpoint": "best",
        "best_epoch": best.get("epoch"),
        "actor_hidden": list(agent.actor.hidden),
        "critic_hidden": list(agent.critic.hidden),
        "config": best["run"]["config"],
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
    if out.exists():
        shutil.rmtree(out)
    for name, (text, _provenance) in carried.items():
        out.mkdir(parents=True, exist_ok=True)
        (out / name).write_text(text)
    cells = [c for c in complete_cells(main) if c[1].csm]
    agents, tasks_seeds = {}, {}
    for _, spec, cell_dir, seeds in cells:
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
    }
    _write(out / "manifest.json", manifest)
    return manifest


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
    parser.add_argument("--seed", type=int, default=0, help="the seed whose agents are shipped (default 0)")
    parser.add_argument(
        "--keep-agents",
        action="store_true",
        help="rewrite only the sweep files given, from "
        "committed logs, and keep the shipped agents (no checkpoints needed)",
    )
    args = parser.parse_args(argv)
    try:
        if args.keep_agents:
            manifest = refresh(args.main, args.sparsity, args.csm_off, args.out)
        else:
            manifest = build(args.main, args.sparsity, args.csm_off, args.out, args.seed)
    except ValueError as error:
        parser.exit(2, f"error: {error}\n")
    for task, branches in manifest["agents"].items():
        print(task, {b: round(e["check"]["J"], 3) for b, e in branches.items()})
    print(f"{len(manifest['files'])} files, {manifest['total_bytes'] / 2**20:.2f} MB -> {args.out}")
    return 0
