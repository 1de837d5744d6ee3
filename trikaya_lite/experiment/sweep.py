"""Sweeps (docs/sweeps.md): a grid of pipeline runs on a local process pool, aggregated over seeds.

The sweep's parts, one module each: the spec (:mod:`.sweep_spec`: the grid, read and checked), running it
(here), its records on disk and in git (:mod:`.sweep_records`), the aggregate over seeds
(:mod:`.sweep_aggregate`) and the reports (:mod:`.sweep_report`). Everything a caller needs is importable
from this module.

Each cell is a pipeline folder laid out exactly as :func:`~trikaya_lite.experiment.pipeline.run_pipeline`
lays it out (so ``python -m trikaya_lite pipeline`` can finish or inspect it), and each of its seeds is one
run: :func:`~trikaya_lite.experiment.pipeline.run_seed`, which trains the three branches (Full, Ticket,
Random Short; Section 5.1.1). The runs go to a ``concurrent.futures.ProcessPoolExecutor`` (one
worker per core by default, each with ``torch.set_num_threads(1)``; no service to start), or, with
``ray="auto"`` or an address, to a Ray cluster as Ray tasks. A Ray task trains in a folder on its own node's
disk and hands its runs' compact records back; this process alone writes the sweep folder, so the nodes
share no filesystem (:func:`_submit_ray` says what does not travel).

Resumable: a run whose three branch logs reach the last epoch is complete and is not submitted
again; any other run is handed to ``run_seed``, which skips its finished stages and resumes an
interrupted training run from its last complete epoch (a crashed worker's run restarts there).
With the key ``lockstep: true`` a job is a whole cell instead: its incomplete seeds go through
:func:`~trikaya_lite.experiment.pipeline.run_lockstep` together (DDPG with the numpy update), into the same
folders.

With ``commit``, every complete run's record that git does not hold yet is committed, whatever stopped
an earlier invocation (a kill before its commit, a stale ``.git/index.lock``); a commit that fails is
reported on stderr, quiet or not, and makes ``summary['commit_failed']`` (the command exits 1).
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import tempfile
import time
import traceback
from concurrent.futures import ProcessPoolExecutor, as_completed
from contextlib import ExitStack
from pathlib import Path

from .folders import check_kind, checked_dir, locked
from .pipeline import PipelineSpec, _write_json, run_lockstep, run_seed
from .sweep_aggregate import aggregate
from .sweep_records import (
    CELL_RECORD,
    RUN_RECORD,
    SWEEP_RECORD,
    Records,
    commit_paths,
    complete_cells,
    git_commit,
    git_repository,
    run_is_complete,
    run_record,
    write_record,
)
from .sweep_report import markdown, write_cell_reports, write_summary
from .sweep_spec import MAX_FILE_BYTES, MAX_VALUES, SWEEP_KEYS, SweepSpec, cell_name, load_sweep

__all__ = [
    "CELL_RECORD",
    "MAX_FILE_BYTES",
    "MAX_VALUES",
    "RAY_WORKDIR_VAR",
    "RUN_RECORD",
    "SWEEP_KEYS",
    "SWEEP_RECORD",
    "SweepSpec",
    "aggregate",
    "cell_name",
    "commit_paths",
    "complete_cells",
    "git_commit",
    "git_repository",
    "load_sweep",
    "markdown",
    "ray_work_root",
    "run_is_complete",
    "run_record",
    "run_sweep",
    "write_record",
]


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
        raise ValueError(
            "--ray needs Ray, which is not installed (pip install 'ray[default]'); "
            "without --ray the sweep runs on a local process pool"
        ) from None
    return ray


RAY_WORKDIR_VAR = "TRIKAYA_RAY_WORKDIR"  # per node, in the environment of its `ray start`


def ray_work_root() -> Path:
    """This node's root for the working folders of Ray jobs: ``$TRIKAYA_RAY_WORKDIR``, else ``<temp dir>/trikaya_ray``."""
    root = Path(os.environ.get(RAY_WORKDIR_VAR) or Path(tempfile.gettempdir()) / "trikaya_ray")
    if not root.is_absolute():  # a Ray worker's current folder is not this node's to choose
        raise ValueError(f"{RAY_WORKDIR_VAR} must be an absolute path, got {str(root)!r}")
    return root


def _work_name(cell_dir: str, spec_dict: dict, seeds: list[int]) -> str:
    """The name of a Ray job's working folder in a node's work root, stable per (driver's cell folder, cell
    settings, job seeds).

    Stable, so that a task retried on that node, or the job of the next invocation sent back there
    (:func:`_submit_ray`), resumes from the checkpoints in it. The settings are in the key because a cell's name
    does not hold them all (the preset, the overrides): a folder left by another sweep into the same ``out`` is
    never resumed as this one.
    """
    settings = {k: v for k, v in spec_dict.items() if k != "seeds"}  # the cell's seeds grow as seeds are added
    digest = hashlib.sha256(json.dumps([cell_dir, settings, seeds], sort_keys=True).encode()).hexdigest()[:12]
    return f"{Path(cell_dir).name}_seed_{'-'.join(map(str, seeds))}_{digest}"


def _held_work() -> list[str]:
    """A Ray task on one node: the working folders in its work root (jobs begun there)."""
    root = ray_work_root()
    return sorted(path.name for path in root.iterdir()) if root.is_dir() else []


def _run_on_node(spec_dict: dict, cell_dir: str, seed: int | list[int]) -> dict:
    """A Ray task: the job (:func:`_run_one`) in this node's working folder, its runs' records returned as data.

    ``cell_dir`` (the driver's) only names the job: nothing is read or written there. Returns ``seconds`` (the
    wall time), ``node`` (the Ray node id), ``work`` (the working folder) and ``files``: {path relative to the cell
    folder: bytes} of each run's compact record (:func:`run_record`). The folder stays until the driver has
    written the record (:func:`_remove_work`); a job that raises leaves it to resume from.
    """
    import ray

    work = ray_work_root() / _work_name(cell_dir, spec_dict, _job_seeds(seed))
    _prepare_cell(PipelineSpec(**spec_dict), work)  # run_seed reads no pipeline.json; it makes work a pipeline folder
    seconds = _run_one(spec_dict, str(work), seed)
    files = {
        path.relative_to(work).as_posix(): path.read_bytes() for s in _job_seeds(seed) for path in run_record(work, s)
    }
    return {"seconds": seconds, "node": ray.get_runtime_context().get_node_id(), "work": str(work), "files": files}


def _remove_work(work: str) -> None:
    """A Ray task on the job's node: remove its working folder once the driver holds the record."""
    shutil.rmtree(work, ignore_errors=True)


def _write_job(cell_dir: Path, seed: int | list[int], files: dict[str, bytes]) -> None:
    """Make the job's seed folders in the driver's cell folder hold exactly the records a Ray task handed back.

    Whatever an earlier local attempt left there (its checkpoints, a partial log) is removed after the record is
    written: it would not match the logs beside it, and a cell report would read its agents.
    """
    written = set(write_record(cell_dir, files))
    for s in _job_seeds(seed):
        if not any(name.startswith(f"seed_{s}/") for name in files):
            continue  # no record of this run came back: leave what is here
        for path in sorted((cell_dir / f"seed_{s}").rglob("*"), reverse=True):  # a folder's files before it
            if path.is_dir() and not path.is_symlink():
                if not any(path.iterdir()):
                    path.rmdir()
            elif path not in written:
                path.unlink()


def _submit_ray(jobs: list, ray_address: str, log, done=lambda name, seed: None) -> dict:
    """Run the jobs as Ray tasks (one CPU each) on the cluster at ``ray_address`` ('auto', 'local' or host:port).

    No shared filesystem: each task trains in a working folder of its own node (:func:`_run_on_node`) and hands
    the compact records back; this process alone writes them into the cell folders (:func:`_write_job`), calls
    ``done`` (which commits), then has the node remove its folder. A job begun on a node that is still in the
    cluster (an interrupted invocation, a failed job) goes back to that node (soft affinity: it waits there for a
    free CPU, elsewhere only if the node is gone) and resumes from its folder. Lost on the way: a run partly done
    in the driver's folder (by a local run) is not shipped, so its Ray job starts from the worker node's own
    folder; a job whose node has left starts again elsewhere; checkpoints stay on the workers until the record
    is written, then go, so no cell report can describe a seed trained on Ray.
    """
    ray = _import_ray()
    from ray.util.scheduling_strategies import NodeAffinitySchedulingStrategy

    started = not ray.is_initialized()  # a caller's own connection is used and left open
    if started:
        ray.init(address=ray_address)
    try:

        def on(node: str, soft: bool = False):  # soft: there while the node is in the cluster, else anywhere
            return NodeAffinitySchedulingStrategy(node, soft=soft)

        listing = ray.remote(num_cpus=0)(_held_work)
        nodes = [node["NodeID"] for node in ray.nodes() if node["Alive"]]
        listings = {node: listing.options(scheduling_strategy=on(node)).remote() for node in nodes}
        held = {}  # working folder -> the node that holds it
        for node, names in listings.items():
            try:
                held.update(dict.fromkeys(ray.get(names), node))
            except Exception as error:  # noqa: BLE001 - a node that left meanwhile holds nothing to resume
                log(f"could not list the Ray working folders of node {node}: {error!r}")
        remote = ray.remote(num_cpus=1)(_run_on_node)
        remove = ray.remote(num_cpus=0)(_remove_work)
        futures = {}
        for name, spec, cell_dir, seed in jobs:
            spec_dict, where = spec.to_dict(), str(Path(cell_dir).resolve())
            node = held.get(_work_name(where, spec_dict, _job_seeds(seed)))
            back = on(node, soft=True) if node else "DEFAULT"
            futures[remote.options(scheduling_strategy=back).remote(spec_dict, where, seed)] = (name, cell_dir, seed)
        failures, removals, pending = {}, [], list(futures)
        while pending:  # as they finish, so that each run is written and committed at once
            [future], pending = ray.wait(pending, num_returns=1)
            name, cell_dir, seed = futures[future]
            try:
                result = ray.get(future)
                _write_job(cell_dir, seed, result["files"])
            except Exception as error:  # noqa: BLE001 - a failed run is reported, the others still count
                _job_failed(failures, name, seed, repr(error))
                continue
            log(f"done {name} {_job_label(seed)} in {result['seconds']:.1f} s (ray, in {result['work']})")
            for s in _job_seeds(seed):
                done(name, s)
            removal = remove.options(scheduling_strategy=on(result["node"])).remote(result["work"])
            removals.append((removal, result["work"]))
        for removal, work in removals:
            try:
                ray.get(removal)
            except Exception as error:  # noqa: BLE001 - e.g. the node is gone, and its folder with it
                log(f"could not remove the Ray working folder {work}: {error!r}")
        return failures
    finally:
        if started:
            ray.shutdown()


def run_sweep(
    sweep: SweepSpec,
    workers: int | None = None,
    ray: str | None = None,
    quiet: bool = False,
    commit: bool = False,
    report_only: bool = False,
) -> dict:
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


def _run_locked(
    sweep: SweepSpec,
    out: Path,
    cells: dict,
    workers: int | None,
    ray: str | None,
    log,
    commit: bool = False,
    report_only: bool = False,
) -> dict:
    """:func:`run_sweep` once the sweep folder and its cells are locked."""
    records = Records(commit, log)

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
    for name, _spec, _, seed in skipped:  # complete records that a stopped invocation may have left uncommitted
        done(name, seed)
    log(
        f"{len(cells)} cell(s) x {len(sweep.seeds)} seed(s): {len(skipped)} complete, {runs} to run"
        + (f" in {len(jobs)} lockstep job(s)" if sweep.lockstep else "")
        + (" (report only: none runs)" if report_only and jobs else "")
    )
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
                        log(f"done {name} {_job_label(seed)} in {_run_one(spec.to_dict(), str(cell_dir), seed):.1f} s")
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
            with ProcessPoolExecutor(
                workers,
                mp_context=multiprocessing.get_context("spawn"),
                initializer=_exit_with_parent,
                initargs=(os.getpid(),),
            ) as pool:
                futures = {
                    pool.submit(_run_one, spec.to_dict(), str(cell_dir), seed): (name, seed)
                    for name, spec, cell_dir, seed in jobs
                }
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
    write_summary(out, summary)
    if sweep.cell_reports:
        write_cell_reports(out, cells, records, log)
    records.commit(commit_paths(out), f"sweep {out.name}: summary")
    if commit:
        summary["commit_failed"] = records.failures
    return summary
