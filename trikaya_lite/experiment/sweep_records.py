"""A sweep's records: which runs are complete on disk, and committing them to git (docs/sweeps.md).

A run is complete when its ``pruning.json`` exists and its three branch logs reach the last epoch. Its
compact record (:func:`commit_paths`: logs, ``pruning.json``, the cell's and the sweep's spec; no
checkpoints) is what a clone needs to skip it, and what a Ray worker hands back to the driver
(:func:`run_record`, written by :func:`write_record`). :class:`Records` commits them: every complete record that
git does not hold yet, whatever stopped an earlier invocation (a kill before its commit, a stale
``.git/index.lock``); a commit that fails is printed on stderr, quiet or not, and remembered, so that the
sweep can say so and exit 1.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path, PurePosixPath

from .analysis import BRANCHES
from .folders import write_atomic
from .logs import read_log
from .pipeline import PipelineSpec
from .sweep_spec import load_sweep

__all__ = [
    "CELL_RECORD",
    "RUN_RECORD",
    "SWEEP_RECORD",
    "Records",
    "commit_paths",
    "complete_cells",
    "git_commit",
    "git_repository",
    "run_is_complete",
    "run_record",
    "write_record",
]


def run_is_complete(spec: PipelineSpec, cell_dir: Path, seed: int) -> bool:
    """True if the pruning result exists and all three branch logs of ``seed`` reach the last epoch (and, with
    ``heldout_score``, each branch has its held-out ``score.json``)."""
    seed_dir = Path(cell_dir) / f"seed_{seed}"
    if not (seed_dir / "pruning.json").exists():
        return False
    last = spec.full_config().epochs
    for branch in BRANCHES:
        try:
            rows = read_log(seed_dir / branch)
        except (FileNotFoundError, ValueError):  # unreadable, corrupt, not a regular file
            return False
        if not rows or rows[-1]["epoch"] < last:
            return False
        if spec.heldout_score and not (seed_dir / branch / "score.json").exists():
            return False
    return True


def complete_cells(sweep_dir: str | Path) -> list[tuple[str, PipelineSpec, Path, list[int]]]:
    """(cell name, spec, folder, complete seeds) of every cell of a (finished or partly finished) sweep folder."""
    sweep_dir = Path(sweep_dir)
    sweep = load_sweep(json.loads((sweep_dir / "sweep.json").read_text()) | {"out": str(sweep_dir)})
    return [
        (name, spec, sweep_dir / name, [s for s in spec.seeds if run_is_complete(spec, sweep_dir / name, s)])
        for name, spec in sweep.cells().items()
    ]


RUN_RECORD = ("pruning.json", "*/log.jsonl", "*/log.csv", "*/run.json", "*/score.json")  # compact, no checkpoints
CELL_RECORD = ("pipeline.json", "summary.json", "summary.md")
SWEEP_RECORD = ("sweep.json", "sweep_summary.json", "sweep_summary.md")


def commit_paths(out: Path, name: str | None = None, seed: int | None = None) -> list[Path]:
    """The files that record a finished run (``name``, ``seed``), its cell, or (no name) the sweep's summary.

    Logs, ``pruning.json``, the cell's spec and report: what :func:`complete_cells` and the results page read,
    a few kB per run. Checkpoints and replay buffers stay out (a committed run is complete, so nothing resumes
    from them).
    """
    out = Path(out)
    if name is None:
        return _globbed([(out, SWEEP_RECORD)])
    if seed is None:
        return _globbed([(out / name, CELL_RECORD)])
    # with the sweep's and the cell's spec, so that a sweep stopped before its summary still reads back
    return _globbed([(out, SWEEP_RECORD[:1]), (out / name, CELL_RECORD[:1])]) + run_record(out / name, seed)


def _globbed(where: list[tuple[Path, tuple[str, ...]]]) -> list[Path]:
    return [path for folder, patterns in where for pattern in patterns for path in sorted(folder.glob(pattern))]


def run_record(cell_dir: Path, seed: int) -> list[Path]:
    """The compact record of one run: the files of ``RUN_RECORD`` in ``cell_dir/seed_<seed>``."""
    return _globbed([(Path(cell_dir) / f"seed_{seed}", RUN_RECORD)])


def write_record(cell_dir: Path, files: dict[str, bytes]) -> list[Path]:
    """Write files handed back by a Ray worker, ``{path relative to the cell folder: bytes}``, into ``cell_dir``.

    Each file whole or not at all (:func:`~.folders.write_atomic`: a temporary name, then ``os.replace``). A path
    that is absolute or leaves the cell folder (``..``, a symlink out of it) is a ValueError naming it, raised
    before anything is written. Returns the files written.
    """
    cell_dir = Path(cell_dir)
    inside = cell_dir.resolve()
    targets = []
    for name, data in files.items():
        relative = PurePosixPath(name)  # the worker sends POSIX paths
        target = cell_dir / relative
        if relative.is_absolute() or ".." in relative.parts or not relative.parts or target.resolve() == inside:
            raise ValueError(f"refusing record file {name!r}: not a file path inside the cell folder {cell_dir}")
        if not target.resolve().is_relative_to(inside):
            raise ValueError(f"refusing record file {name!r}: it leads out of the cell folder {cell_dir}")
        targets.append((target, data))
    for target, data in targets:
        target.parent.mkdir(parents=True, exist_ok=True)
        write_atomic(target, data)
    return [target for target, _ in targets]


def _git(args: list[str], where: Path):
    import subprocess

    return subprocess.run(["git", *args], cwd=where, capture_output=True, text=True)


def git_repository(out: str | Path) -> Path:
    """The top folder of the git repository that holds (or will hold) ``out``; a ValueError if there is none."""
    out = Path(out).absolute()
    where = next(p for p in (out, *out.parents) if p.is_dir())
    try:
        found = _git(["rev-parse", "--show-toplevel"], where)
    except OSError as error:
        raise ValueError(f"--commit needs git, which cannot be run: {error.strerror or error}") from None
    if found.returncode != 0:
        raise ValueError(
            f"--commit: sweep key 'out' {str(out)!r} is not inside a git repository "
            f"({found.stderr.strip() or 'git rev-parse failed'}); run `git init` above it or leave "
            f"out --commit"
        )
    return Path(found.stdout.strip())


def git_commit(paths: list[Path], message: str, log) -> str | None:
    """``git add`` and ``git commit`` exactly ``paths`` (other staged work is left alone).

    Returns None when they are committed (now, or already as they are), else git's reason: the caller
    reports it, quiet or not. A sweep longer than a session commits each finished run, so that a later
    session on a fresh machine resumes from the committed runs (docs/sweeps.md, *Committing as it goes*).
    """
    if not paths:
        return None
    where = paths[0].resolve().parent
    names = [str(p.resolve()) for p in paths]
    try:
        added = _git(["add", "--", *names], where)
        if added.returncode != 0:
            return added.stderr.strip() or f"git add exited with status {added.returncode}"
        if _git(["diff", "--cached", "--quiet", "--", *names], where).returncode == 0:
            return None  # already committed as it is
        done = _git(["commit", "--quiet", "-m", message, "--", *names], where)
        if done.returncode != 0:
            return done.stderr.strip() or done.stdout.strip() or f"git commit exited with status {done.returncode}"
    except OSError as error:
        return f"git cannot be run: {error.strerror or error}"
    log(f"committed: {message}")
    return None


class Records:
    """Commits records as :func:`run_sweep` asks, and remembers each commit that failed."""

    def __init__(self, enabled: bool, log):
        self.enabled, self.log, self.failures = enabled, log, []

    def commit(self, paths: list[Path], message: str) -> None:
        if not self.enabled:
            return
        error = git_commit(paths, message, self.log)
        if error:
            self.failures.append(f"{message}: {error}")
            print(f"sweep: could not commit {message!r}: {error}", file=sys.stderr, flush=True)
