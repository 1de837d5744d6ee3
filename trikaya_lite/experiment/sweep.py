"""Sweeps (docs/sweeps.md): a grid of pipeline runs on a local process pool, aggregated over seeds.

A sweep file (YAML or JSON) names the grid::

    {"preset": "test", "tasks": ["circular_track"], "seeds": [0, 1], "sparsities": [0.99],
     "csm": [true], "backend": "pymunk", "out": "runs/sweep"}

Every cell (task x sparsity x CSM on/off x algorithm) is one pipeline folder
``<out>/<task>_csm-<on|off>_z<zeta>/`` (``..._z<zeta>_sac/`` for SAC cells, key ``algorithm``, default
``["ddpg"]``) laid out exactly as :func:`~trikaya_lite.experiment.pipeline.run_pipeline` lays it out (so
``python -m trikaya_lite pipeline`` can finish or inspect it), and each of its seeds is one run:
:func:`~trikaya_lite.experiment.pipeline.run_seed`, which trains the three branches (Full, Ticket,
Random Short; Section 5.1.1). The runs go to a ``concurrent.futures.ProcessPoolExecutor`` (one
worker per core by default, each with ``torch.set_num_threads(1)``; no service to start), or, with
``ray="auto"`` or an address, to a Ray cluster as Ray tasks.

Resumable: a run whose three branch logs reach the last epoch is complete and is not submitted
again; any other run is handed to ``run_seed``, which skips its finished stages and resumes an
interrupted training run from its last complete epoch (a crashed worker's run restarts there).
With the key ``lockstep: true`` a job is a whole cell instead: its incomplete seeds go through
:func:`~trikaya_lite.experiment.pipeline.run_lockstep` together (DDPG with the numpy update), into the same
folders.

Cell folder names are unique by construction: a grid whose cells would share a folder (``sparsities:
[0.9, 0.9000001]``, or ``null`` beside the task's Table 5.1 value) is refused, naming both. A sweep file is
read only if it is a regular file of at most ``MAX_FILE_BYTES``; a key given twice is refused, and so is a
file that expands (YAML aliases) to more than ``MAX_VALUES`` values.

With ``commit``, every complete run's record that git does not hold yet is committed, whatever stopped
an earlier invocation (a kill before its commit, a stale ``.git/index.lock``); a commit that fails is
reported on stderr, quiet or not, and makes ``summary['commit_failed']`` (the command exits 1).

The aggregate, ``<out>/sweep_summary.json`` and ``<out>/sweep_summary.md``, gives per cell and
branch the final J over seeds (median, IQR, IQM, bootstrap 95 % CI of the mean; see
:mod:`~trikaya_lite.experiment.stats`) and the probability that the Ticket beats Random Short.
"""
from __future__ import annotations

import json
import os
import sys
import time
import traceback
from concurrent.futures import ProcessPoolExecutor, as_completed
from contextlib import ExitStack
from dataclasses import dataclass, field, replace
from pathlib import Path

from . import stats
from .folders import check_kind, checked_dir, locked, read_regular, write_atomic
from .analysis import BRANCH_LABELS, BRANCHES
from .logs import read_log
from .pipeline import PipelineSpec, _write_json, check_lockstep, run_lockstep, run_seed

__all__ = ["SWEEP_KEYS", "SweepSpec", "aggregate", "commit_paths", "complete_cells", "load_sweep", "run_is_complete",
           "run_sweep"]

SWEEP_KEYS = {"preset": str, "tasks": list, "seeds": list, "sparsities": list, "csm": list, "backend": str,
              "out": str, "method": str, "n_boot": int, "cell_reports": bool, "overrides": dict, "algorithm": list,
              "prune_critic": bool, "lockstep": bool}
REQUIRED_KEYS = ("tasks", "seeds", "out")
MAX_FILE_BYTES = 1024 * 1024   # a sweep file is a few hundred bytes
MAX_VALUES = 100_000            # values in a sweep once YAML aliases are expanded (an alias bomb has billions)
PIPELINE_SETS = {"hidden"}   # DDPGConfig fields the pipeline passes itself, so not allowed in 'overrides'


@dataclass
class SweepSpec:
    """The grid: tasks x sparsities x CSM on/off cells, each run for every seed.

    ``sparsities`` entries may be None (Table 5.1 / 5.4 default of the task); ``method`` None
    picks the pipeline's default (OSMP on the Circular Track, IMP elsewhere).
    """

    tasks: list
    seeds: list
    out: str
    preset: str = "classroom"
    sparsities: list = field(default_factory=lambda: [None])
    csm: list = field(default_factory=lambda: [True])
    backend: str = "pymunk"
    method: str | None = None
    n_boot: int = 10_000
    cell_reports: bool = True
    overrides: dict = field(default_factory=dict)   # DDPGConfig fields for every run, e.g. {"gamma": 0.95}
    algorithm: list = field(default_factory=lambda: ["ddpg"])   # 'ddpg' and/or 'sac' (Appendix A)
    prune_critic: bool = False   # the critic pruned to the ticket's size too (Algorithm 4.4 builds Agent(pi, Q) at it)
    lockstep: bool = False       # one job per cell, its seeds in lockstep (run_lockstep), not one per (cell, seed)

    def __post_init__(self):
        for key in ("tasks", "seeds", "sparsities", "csm", "algorithm"):
            value = getattr(self, key)
            if not isinstance(value, (list, tuple)) or not value:
                raise ValueError(f"sweep key {key!r} must be a non-empty list, got {value!r}")
            if len(set(map(repr, value))) != len(value):
                raise ValueError(f"sweep key {key!r} has repeated entries: {list(value)!r}")
        for seed in self.seeds:
            if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
                raise ValueError(f"sweep key 'seeds': every seed must be an integer >= 0, got {seed!r}")
        for algo in self.algorithm:
            if algo not in ("ddpg", "sac"):
                raise ValueError(f"sweep key 'algorithm': entries must be 'ddpg' or 'sac', got {algo!r}")
        for csm in self.csm:
            if not isinstance(csm, bool):
                raise ValueError(f"sweep key 'csm': entries must be true or false, got {csm!r}")
        for task in self.tasks:
            if not isinstance(task, str):
                raise ValueError(f"sweep key 'tasks': entries must be task names, got {task!r}")
        for zeta in self.sparsities:
            if zeta is not None and (isinstance(zeta, bool) or not isinstance(zeta, (int, float))
                                     or not 0.0 < zeta < 1.0):
                raise ValueError(f"sweep key 'sparsities': entries must lie in (0, 1) or be null, got {zeta!r}")
        if not isinstance(self.prune_critic, bool):
            raise ValueError(f"sweep key 'prune_critic' must be true or false, got {self.prune_critic!r}")
        if not isinstance(self.lockstep, bool):
            raise ValueError(f"sweep key 'lockstep' must be true or false, got {self.lockstep!r}")
        if not str(self.out).strip():
            raise ValueError(f"sweep key 'out' must name a folder, got {self.out!r}")
        # the pipeline sets hidden itself (Table 5.1 / 5.4, then the ticket's sizes): an override would collide
        clash = sorted(set(self.overrides) & PIPELINE_SETS)
        if clash:
            key = clash[0]
            raise ValueError(f"sweep key 'overrides' may not set {key!r} (got {self.overrides[key]!r}): the "
                             f"pipeline sets it (Table 5.1 / 5.4 for Full, the ticket's sizes after pruning); "
                             f"run `python -m trikaya_lite pipeline --hidden N1 N2` for other full sizes")
        if not isinstance(self.n_boot, int) or self.n_boot < 1:
            raise ValueError(f"sweep key 'n_boot' must be a positive integer, got {self.n_boot!r}")
        from ..tasks import BACKENDS, TASKS
        bad = [t for t in self.tasks if t not in TASKS]
        if bad:
            raise ValueError(f"sweep key 'tasks': unknown task {bad[0]!r}; choose from {sorted(TASKS)}")
        if self.backend not in BACKENDS:
            raise ValueError(f"sweep key 'backend': unknown backend {self.backend!r}; choose from {list(BACKENDS)}")
        self.seeds = [int(s) for s in self.seeds]
        self.cells()  # validates every cell's PipelineSpec (preset, method, CSM-off sizes)

    def cells(self) -> dict[str, PipelineSpec]:
        """Cell folder name -> the cell's PipelineSpec (all seeds), in grid order."""
        cells, made_by = {}, {}
        for task in self.tasks:
            for csm in self.csm:
                for zeta in self.sparsities:
                    for algo in self.algorithm:
                        try:
                            spec = PipelineSpec(task=task, backend=self.backend, csm=csm, preset=self.preset,
                                                sparsity=zeta, method=self.method, seeds=tuple(self.seeds),
                                                overrides=dict(self.overrides), algo=algo,
                                                prune_critic=self.prune_critic)
                            if self.lockstep:
                                check_lockstep(spec)
                        except ValueError as error:
                            raise ValueError(f"sweep cell (task={task!r}, csm={csm}, sparsity={zeta}, "
                                             f"algorithm={algo!r}): {error}") from None
                        name = cell_name(spec)
                        if name in made_by:
                            raise ValueError(f"sweep cells {made_by[name]} and {_cell_label(task, csm, zeta, algo)} "
                                             f"would share the folder {name!r}: sparsities must differ in their "
                                             f"first 6 significant digits (and null stands for the task's "
                                             f"default, {spec.sparsity:g} here)")
                        cells[name], made_by[name] = spec, _cell_label(task, csm, zeta, algo)
        return cells

    def to_dict(self) -> dict:
        d = {k: getattr(self, k) for k in SWEEP_KEYS}
        if not self.lockstep:  # a sweep.json without lockstep stays as it was before the key existed
            del d["lockstep"]
        return d


def _cell_label(task: str, csm: bool, zeta, algo: str) -> str:
    return f"(task={task!r}, csm={csm}, sparsity={zeta!r}, algorithm={algo!r})"


def cell_name(spec: PipelineSpec) -> str:
    """The folder of a cell: ``<task>_csm-<on|off>_z<zeta>``, e.g. ``circular_track_csm-on_z0.99``.

    A SAC cell adds ``_sac``, a cell whose critic is pruned too ``_critic-pruned``; other DDPG cells keep
    the names they had before either existed.
    """
    name = f"{spec.task}_csm-{'on' if spec.csm else 'off'}_z{spec.sparsity:g}"
    name = name if spec.algo == "ddpg" else f"{name}_{spec.algo}"
    return f"{name}_critic-pruned" if spec.prune_critic else name


def _unique_keys(pairs: list, where: str) -> dict:
    """A JSON object's pairs as a dict; a key given twice is a ValueError (json keeps the last silently)."""
    seen = {}
    for key, value in pairs:
        if key in seen:
            raise ValueError(f"{where}: sweep key {key!r} is given twice; give each key once")
        seen[key] = value
    return seen


def _yaml_load(yaml, text: str, where: str):
    """``yaml.safe_load`` refusing a mapping key given twice (PyYAML keeps the last silently)."""
    class UniqueKeyLoader(yaml.SafeLoader):
        def construct_mapping(self, node, deep=False):
            seen = {}
            for key_node, _ in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge":
                    continue
                key, line = self.construct_object(key_node, deep=deep), key_node.start_mark.line + 1
                try:
                    if key in seen:
                        raise ValueError(f"{where}: sweep key {key!r} is given twice (lines {seen[key]} and "
                                         f"{line}); give each key once")
                    seen[key] = line
                except TypeError:  # an unhashable key: SafeLoader names it
                    continue
            return super().construct_mapping(node, deep)
    return yaml.load(text, Loader=UniqueKeyLoader)


def _check_size(data, where: str) -> None:
    """A ValueError if ``data`` holds more than ``MAX_VALUES`` values, shared ones (YAML aliases) counted each time.

    The walk stops at the limit, so an alias bomb is refused in milliseconds, before anything expands it.
    """
    count, stack = 0, [data]
    while stack:
        item = stack.pop()
        count += 1
        if count > MAX_VALUES:
            raise ValueError(f"{where}: the sweep expands to more than {MAX_VALUES:,} values (YAML aliases "
                             f"repeated?); a sweep names a few dozen")
        if isinstance(item, dict):
            stack.extend(item.keys())
            stack.extend(item.values())
        elif isinstance(item, (list, tuple)):
            stack.extend(item)


def _parse(text: str, path: Path) -> object:
    if path.suffix.lower() in (".yaml", ".yml"):
        try:
            import yaml
        except ImportError:
            raise ValueError(f"{path}: reading YAML needs PyYAML; install it or write the sweep as JSON") from None
        try:
            return _yaml_load(yaml, text, str(path))
        except yaml.YAMLError as error:
            raise ValueError(f"{path}: not valid YAML: {error}") from None
    try:
        return json.loads(text, object_pairs_hook=lambda pairs: _unique_keys(pairs, str(path)))
    except json.JSONDecodeError as error:
        raise ValueError(f"{path}: not valid JSON: {error}") from None


def _read_sweep_file(path: Path) -> str:
    """The text of a sweep file: a regular file of at most ``MAX_FILE_BYTES``, else a ValueError naming it."""
    if path.is_dir():
        raise ValueError(f"sweep file {str(path)!r} is a folder; name the .yaml or .json file of the sweep")
    try:
        data = read_regular(path, MAX_FILE_BYTES, "sweep file")
    except FileNotFoundError:
        raise ValueError(f"sweep file {str(path)!r} does not exist") from None
    except OSError as error:
        raise ValueError(f"cannot read sweep file {str(path)!r}: {error.strerror or error}") from None
    try:
        return data.decode()
    except UnicodeDecodeError as error:
        raise ValueError(f"sweep file {str(path)!r} is not text: {error}") from None


def load_sweep(source: str | Path | dict) -> SweepSpec:
    """A :class:`SweepSpec` from a ``.yaml``/``.yml`` (needs PyYAML) or ``.json`` file, or a dict.

    Unknown keys, keys given twice, missing keys and values of the wrong type raise ValueError naming the key.
    """
    if isinstance(source, dict):
        data, where = dict(source), "sweep"
    else:
        path = Path(source)
        data, where = _parse(_read_sweep_file(path), path), str(path)
    _check_size(data, where)
    if not isinstance(data, dict):
        raise ValueError(f"{where}: a sweep must be a mapping of keys {sorted(SWEEP_KEYS)}, got {type(data).__name__}")
    unknown = sorted(set(map(str, data)) - set(SWEEP_KEYS))
    if unknown:
        raise ValueError(f"{where}: unknown sweep key {unknown[0]!r}; allowed keys are {sorted(SWEEP_KEYS)}")
    missing = [k for k in REQUIRED_KEYS if k not in data]
    if missing:
        raise ValueError(f"{where}: missing sweep key {missing[0]!r}")
    for key, value in data.items():
        kind = SWEEP_KEYS[key]
        if key == "method" and value is None:
            continue
        if kind is list and not isinstance(value, list):
            value = data[key] = [value]  # a single value stands for a one-entry list
        if not isinstance(value, kind) or (kind is int and isinstance(value, bool)):
            raise ValueError(f"{where}: sweep key {key!r} must be a {kind.__name__}, got {value!r}")
    return SweepSpec(**data)


# ---------------------------------------------------------------------- runs
def run_is_complete(spec: PipelineSpec, cell_dir: Path, seed: int) -> bool:
    """True if the pruning result exists and all three branch logs of ``seed`` reach the last epoch."""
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
    return True


def complete_cells(sweep_dir: str | Path) -> list[tuple[str, PipelineSpec, Path, list[int]]]:
    """(cell name, spec, folder, complete seeds) of every cell of a (finished or partly finished) sweep folder."""
    sweep_dir = Path(sweep_dir)
    sweep = load_sweep(json.loads((sweep_dir / "sweep.json").read_text()) | {"out": str(sweep_dir)})
    return [(name, spec, sweep_dir / name, [s for s in spec.seeds if run_is_complete(spec, sweep_dir / name, s)])
            for name, spec in sweep.cells().items()]


# ---------------------------------------------------------------------- committing finished runs
RUN_RECORD = ("pruning.json", "*/log.jsonl", "*/log.csv", "*/run.json")   # a run's compact record, no checkpoints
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
        where = [(out, SWEEP_RECORD)]
    elif seed is None:
        where = [(out / name, CELL_RECORD)]
    else:
        # with the sweep's and the cell's spec, so that a sweep stopped before its summary still reads back
        where = [(out, SWEEP_RECORD[:1]), (out / name, CELL_RECORD[:1]), (out / name / f"seed_{seed}", RUN_RECORD)]
    return [path for folder, patterns in where for pattern in patterns for path in sorted(folder.glob(pattern))]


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
        raise ValueError(f"--commit: sweep key 'out' {str(out)!r} is not inside a git repository "
                         f"({found.stderr.strip() or 'git rev-parse failed'}); run `git init` above it or leave "
                         f"out --commit")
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
            return (done.stderr.strip() or done.stdout.strip()
                    or f"git commit exited with status {done.returncode}")
    except OSError as error:
        return f"git cannot be run: {error.strerror or error}"
    log(f"committed: {message}")
    return None


class _Records:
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


def _exit_with_parent(parent_pid: int, period_s: float = 1.0) -> None:
    """Pool initializer: end this worker when the sweep process that started it is gone.

    A killed sweep (SIGKILL, a closed terminal) would otherwise leave its workers training on, orphaned,
    writing into the run folders that the next invocation resumes from. A daemon thread checks the
    parent's pid every ``period_s`` seconds; an interrupted run resumes from its last complete epoch.
    """
    import threading

    def watch():
        while os.getppid() == parent_pid:
            time.sleep(period_s)
        os._exit(1)
    threading.Thread(target=watch, name="exit-with-parent", daemon=True).start()


def _run_one(spec_dict: dict, cell_dir: str, seed: int | list[int]) -> float:
    """One job in a worker, with one torch thread: ``run_seed`` for a seed, ``run_lockstep`` for a list of seeds.

    Returns its wall time.
    """
    import torch
    torch.set_num_threads(1)
    t0 = time.perf_counter()
    if isinstance(seed, list):  # sweep key lockstep: the cell's seeds together
        run_lockstep(PipelineSpec(**spec_dict), Path(cell_dir), seed, quiet=True)
    else:
        run_seed(PipelineSpec(**spec_dict), Path(cell_dir), seed, quiet=True)
    return time.perf_counter() - t0


def _job_seeds(seed: int | list[int]) -> list[int]:
    """The seeds of a job: one, or a lockstep job's list."""
    return list(seed) if isinstance(seed, list) else [seed]


def _job_label(seed: int | list[int]) -> str:
    return f"seeds {seed} in lockstep" if isinstance(seed, list) else f"seed {seed}"


def _job_failed(failures: dict, name: str, seed: int | list[int], message: str) -> None:
    """Record a failed job as a failure of each of its (cell, seed) runs."""
    for s in _job_seeds(seed):
        failures[f"{name}/seed_{s}"] = message


def _prepare_cell(spec: PipelineSpec, cell_dir: Path) -> None:
    """Write the cell's ``pipeline.json``; refuse a folder holding a different pipeline (seeds may grow)."""
    cell_dir.mkdir(parents=True, exist_ok=True)
    check_kind(cell_dir, "pipeline", "sweep cell")
    spec_file = cell_dir / "pipeline.json"
    wanted = spec.to_dict()
    if spec_file.exists():
        held = json.loads(spec_file.read_text())
        if {k: v for k, v in held.items() if k != "seeds"} != {k: v for k, v in wanted.items() if k != "seeds"}:
            raise ValueError(f"{cell_dir} holds a different pipeline; use another 'out' or remove it")
        if held == wanted:
            return
    _write_json(spec_file, wanted)


def _import_ray():
    """The ``ray`` module, or ValueError saying that Ray is not installed."""
    try:
        import ray
    except ImportError:
        raise ValueError("--ray needs Ray, which is not installed (pip install 'ray[default]'); "
                         "without --ray the sweep runs on a local process pool") from None
    return ray


def _submit_ray(jobs: list, ray_address: str, log, done=lambda name, seed: None) -> dict:
    """Run the jobs as Ray tasks (one CPU each) on the cluster at ``ray_address`` ('auto' or host:port)."""
    ray = _import_ray()
    ray.init(address=ray_address, ignore_reinit_error=True)
    remote = ray.remote(num_cpus=1)(_run_one)
    futures = {remote.remote(spec.to_dict(), str(cell_dir), seed): (name, seed) for name, spec, cell_dir, seed in jobs}
    failures = {}
    for future, (name, seed) in futures.items():
        try:
            log(f"done {name} {_job_label(seed)} in {ray.get(future):.1f} s (ray)")
            for s in _job_seeds(seed):
                done(name, s)
        except Exception as error:  # noqa: BLE001 - a failed run is reported, the others still count
            _job_failed(failures, name, seed, repr(error))
    return failures


def run_sweep(sweep: SweepSpec, workers: int | None = None, ray: str | None = None, quiet: bool = False,
              commit: bool = False, report_only: bool = False) -> dict:
    """Run every incomplete (cell, seed) of ``sweep``, then write and return the aggregate summary.

    ``workers`` processes (default: one per core, at most the number of runs) each run one
    (cell, seed) at a time (with the sweep key ``lockstep``: one cell, its incomplete seeds together);
    ``workers=1`` runs them in this process. A run that raises is reported
    in ``summary['failed']`` and left for the next invocation to resume; the others still finish.
    With ``commit``, each finished run's compact record (:func:`commit_paths`) is committed to the git
    repository holding ``out`` as it completes, every complete run's record not yet committed (by an earlier,
    stopped invocation) before anything runs, and the cell reports and summary at the end; a commit that
    fails is printed on stderr and listed in ``summary['commit_failed']``. An ``out`` outside a git
    repository is refused before anything runs.
    A cell report covers the cell's complete seeds (it is rewritten as more complete). ``report_only``
    runs nothing: it only brings the reports and the summary up to date, e.g. after a stopped sweep.
    """
    if workers is not None and (not isinstance(workers, int) or workers < 1):
        raise ValueError(f"workers must be a positive integer, got {workers!r}")
    if ray:
        _import_ray()
    log = (lambda message: None) if quiet else (lambda message: print(f"sweep: {message}", flush=True))
    out = checked_dir(sweep.out, "sweep key 'out'")
    if commit:
        git_repository(out)
    with ExitStack() as stack:
        # one sweep per folder, and no `pipeline` command on its cells meanwhile (the workers' runs lock their own)
        stack.enter_context(locked(out, "sweep folder"))
        check_kind(out, "sweep", "sweep key 'out'")
        cells = sweep.cells()
        for name in cells:
            stack.enter_context(locked(checked_dir(out / name, "sweep cell"), "sweep cell"))
        return _run_locked(sweep, out, cells, workers, ray, log, commit, report_only)


def _run_locked(sweep: SweepSpec, out: Path, cells: dict, workers: int | None, ray: str | None, log,
                commit: bool = False, report_only: bool = False) -> dict:
    """:func:`run_sweep` once the sweep folder and its cells are locked."""
    records = _Records(commit, log)

    def done(name: str, seed: int) -> None:
        if commit and run_is_complete(cells[name], out / name, seed):
            records.commit(commit_paths(out, name, seed), f"sweep {out.name}: {name} seed {seed}")

    jobs, skipped = [], []
    for name, spec in cells.items():
        _prepare_cell(spec, out / name)
    # seed-major: every cell's first seed runs before any cell's second, so a stopped sweep has breadth
    for seed in sweep.seeds:
        for name, spec in cells.items():
            (skipped if run_is_complete(spec, out / name, seed) else jobs).append((name, spec, out / name, seed))
    runs = len(jobs)
    if sweep.lockstep:  # one job per cell: the cell's incomplete seeds together
        by_cell = {}
        for name, spec, cell_dir, seed in jobs:
            by_cell.setdefault(name, (name, spec, cell_dir, []))[3].append(seed)
        jobs = list(by_cell.values())
    _write_json(out / "sweep.json", sweep.to_dict())
    for name, spec, _, seed in skipped:  # complete records that a stopped invocation may have left uncommitted
        done(name, seed)
    log(f"{len(cells)} cell(s) x {len(sweep.seeds)} seed(s): {len(skipped)} complete, {runs} to run"
        + (f" in {len(jobs)} lockstep job(s)" if sweep.lockstep else "")
        + (" (report only: none runs)" if report_only and jobs else ""))
    if report_only:
        jobs, runs = [], 0
    failures: dict[str, str] = {}
    if jobs and ray:
        failures = _submit_ray(jobs, ray, log, done)
    elif jobs:
        workers = min(workers or os.cpu_count() or 1, len(jobs))
        if workers == 1:
            import torch
            threads = torch.get_num_threads()
            try:
                for name, spec, cell_dir, seed in jobs:
                    try:
                        log(f"done {name} {_job_label(seed)} in "
                            f"{_run_one(spec.to_dict(), str(cell_dir), seed):.1f} s")
                        for s in _job_seeds(seed):
                            done(name, s)
                    except Exception as error:  # noqa: BLE001
                        _job_failed(failures, name, seed, "".join(traceback.format_exception_only(error)).strip())
            finally:
                torch.set_num_threads(threads)
        else:
            import multiprocessing
            # spawn: a fresh interpreter per worker; forking a process that already ran torch's
            # thread pool can deadlock
            with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn"),
                                     initializer=_exit_with_parent, initargs=(os.getpid(),)) as pool:
                futures = {pool.submit(_run_one, spec.to_dict(), str(cell_dir), seed): (name, seed)
                           for name, spec, cell_dir, seed in jobs}
                for future in as_completed(futures):
                    name, seed = futures[future]
                    try:
                        log(f"done {name} {_job_label(seed)} in {future.result():.1f} s")
                        for s in _job_seeds(seed):
                            done(name, s)
                    except Exception as error:  # noqa: BLE001
                        _job_failed(failures, name, seed, "".join(traceback.format_exception_only(error)).strip())
    for key, message in failures.items():
        log(f"FAILED {key}: {message} (rerun the sweep to resume it)")
    summary = aggregate(sweep, failures)
    summary["runs"] = {"skipped": len(skipped), "ran": runs - len(failures), "failed": len(failures)}
    _write_json(out / "sweep_summary.json", summary)
    write_atomic(out / "sweep_summary.md", markdown(summary))
    if sweep.cell_reports:
        from .report import write_report
        for name, spec in cells.items():
            done_seeds = tuple(s for s in spec.seeds if run_is_complete(spec, out / name, s))
            if done_seeds and _report_stale(out / name, done_seeds):
                try:
                    write_report(out / name, replace(spec, seeds=done_seeds))
                except ValueError as error:  # e.g. no seed's checkpoints here: the other cells' reports still come
                    log(f"report of {name} not written: {error}")
                    continue
            if done_seeds and (out / name / "summary.json").exists():  # rewritten now, or left uncommitted before
                records.commit(commit_paths(out, name), f"sweep {out.name}: {name} report")
    records.commit(commit_paths(out), f"sweep {out.name}: summary")
    if commit:
        summary["commit_failed"] = records.failures
    return summary


def _report_stale(cell_dir: Path, seeds: tuple = ()) -> bool:
    """True unless the cell's ``summary.json`` covers ``seeds`` and is newer than its ``pipeline.json`` and logs."""
    report = cell_dir / "summary.json"
    if not report.exists():
        return True
    if seeds and tuple(json.loads(report.read_text())["spec"]["seeds"]) != tuple(seeds):
        return True   # written for other seeds (e.g. before more of them completed, or on another machine)
    inputs = [cell_dir / "pipeline.json", *cell_dir.glob("seed_*/*/log.jsonl")]
    return report.stat().st_mtime_ns < max(p.stat().st_mtime_ns for p in inputs)


# ---------------------------------------------------------------------- aggregate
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
        cell = {"task": spec.task, "csm": spec.csm, "sparsity": spec.sparsity, "method": spec.method, "algo": spec.algo,
                "hidden": list(spec.hidden), "seeds": list(spec.seeds), "complete_seeds": done, "branches": {}}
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
                "bootstrap": stats.bootstrap_prob_greater(ticket, short, sweep.n_boot, seed=0)}
        result["cells"][name] = cell
    return result


def markdown(summary: dict) -> str:
    """``sweep_summary.md``: one table of final J per cell and branch, then P(Ticket > Short)."""
    lines = ["# Sweep summary", "",
             (f"Preset `{summary['sweep']['preset']}`, backend `{summary['sweep']['backend']}`, seeds "
             f"{summary['sweep']['seeds']}. Final J = J of the last epoch's evaluation, over the complete seeds; "
             "CI = percentile bootstrap 95 % interval of the mean (too narrow below about five seeds; "
             "see docs/sweeps.md)."), "",
             ("| cell | branch | seeds | final J median [IQR] | IQM | mean | 95 % CI of mean | final R median | "
              "C_max median |"), "|---|---|---|---|---|---|---|---|---|"]
    for name, cell in summary["cells"].items():
        if not cell["branches"]:
            lines.append(f"| {name} | (no complete seed) | 0 | | | | | | |")
        for branch, r in cell["branches"].items():
            lo, hi = r["ci95_mean"]
            lines.append(f"| {name} | {BRANCH_LABELS[branch]} | {r['n']} | {r['median']:.2f} [{r['iqr']:.2f}] | "
                         f"{r['iqm']:.2f} | {r['mean']:.2f} | [{lo:.2f}, {hi:.2f}] | {r['final_R_median']:.1f} | "
                         f"{r['final_C_max_median']:.2e} |")
    lines += ["", "Probability that the Ticket beats Random Short (final J):", "",
              "| cell | all seed pairs | paired seeds | bootstrap of the mean |", "|---|---|---|---|"]
    for name, cell in summary["cells"].items():
        p = cell.get("p_ticket_beats_short")
        if p:
            lines.append(f"| {name} | {p['pairs']:.2f} | {p['paired_seeds']:.2f} | {p['bootstrap']:.2f} |")
    if summary.get("failed"):
        lines += ["", "Failed runs (rerun the sweep to resume them):", ""]
        lines += [f"- {key}: {message}" for key, message in summary["failed"].items()]
    return "\n".join(lines) + "\n"
