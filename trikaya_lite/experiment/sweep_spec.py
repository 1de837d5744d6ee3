"""A sweep's spec (docs/sweeps.md): the grid of cells, read from a YAML or JSON file and checked.

A sweep file names the grid::

    {"preset": "test", "tasks": ["circular_track"], "seeds": [0, 1], "sparsities": [0.99],
     "csm": [true], "backend": "pymunk", "out": "runs/sweep"}

Every cell (task x sparsity x CSM on/off x algorithm) is one pipeline folder
``<out>/<task>_csm-<on|off>_z<zeta>/`` (``..._z<zeta>_sac/`` for SAC cells, key ``algorithm``, default
``["ddpg"]``), with one :class:`~trikaya_lite.experiment.pipeline.PipelineSpec` for all its seeds.

Cell folder names are unique by construction: a grid whose cells would share a folder (``sparsities:
[0.9, 0.9000001]``, or ``null`` beside the task's Table 5.1 value) is refused, naming both. A sweep file is
read only if it is a regular file of at most ``MAX_FILE_BYTES``; a key given twice is refused, and so is a
file that expands (YAML aliases) to more than ``MAX_VALUES`` values.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

from .folders import read_regular
from .pipeline import PipelineSpec, check_lockstep

__all__ = ["MAX_FILE_BYTES", "MAX_VALUES", "SWEEP_KEYS", "SweepSpec", "cell_name", "load_sweep"]


SWEEP_KEYS = {
    "preset": str,
    "tasks": list,
    "seeds": list,
    "sparsities": list,
    "csm": list,
    "backend": str,
    "out": str,
    "method": str,
    "n_boot": int,
    "cell_reports": bool,
    "overrides": dict,
    "algorithm": list,
    "prune_critic": bool,
    "lockstep": bool,
    "atacom_rate": str,
    "heldout_score": bool,
}
REQUIRED_KEYS = ("tasks", "seeds", "out")
MAX_FILE_BYTES = 1024 * 1024  # a sweep file is a few hundred bytes
MAX_VALUES = 100_000  # values in a sweep once YAML aliases are expanded (an alias bomb has billions)
PIPELINE_SETS = {"hidden"}  # DDPGConfig fields the pipeline passes itself, so not allowed in 'overrides'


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
    overrides: dict = field(default_factory=dict)  # DDPGConfig fields for every run, e.g. {"gamma": 0.95}
    algorithm: list = field(default_factory=lambda: ["ddpg"])  # 'ddpg' and/or 'sac' (Appendix A)
    prune_critic: bool = False  # the critic pruned to the ticket's size too (Algorithm 4.4 builds Agent(pi, Q) at it)
    lockstep: bool = False  # one job per cell, its seeds in lockstep (run_lockstep), not one per (cell, seed)
    atacom_rate: str = "control"  # 'physics': ATACOM at every physics substep in every run (hockey tasks)
    heldout_score: bool = False  # every run scored by the protocol on held-out states (PipelineSpec.heldout_score)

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
            if zeta is not None and (
                isinstance(zeta, bool) or not isinstance(zeta, (int, float)) or not 0.0 < zeta < 1.0
            ):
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
            raise ValueError(
                f"sweep key 'overrides' may not set {key!r} (got {self.overrides[key]!r}): the "
                f"pipeline sets it (Table 5.1 / 5.4 for Full, the ticket's sizes after pruning); "
                f"run `python -m trikaya_lite pipeline --hidden N1 N2` for other full sizes"
            )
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
                            spec = PipelineSpec(
                                task=task,
                                backend=self.backend,
                                csm=csm,
                                preset=self.preset,
                                sparsity=zeta,
                                method=self.method,
                                seeds=tuple(self.seeds),
                                overrides=dict(self.overrides),
                                algo=algo,
                                prune_critic=self.prune_critic,
                                atacom_rate=self.atacom_rate,
                                heldout_score=self.heldout_score,
                            )
                            if self.lockstep:
                                check_lockstep(spec)
                        except ValueError as error:
                            raise ValueError(
                                f"sweep cell (task={task!r}, csm={csm}, sparsity={zeta}, algorithm={algo!r}): {error}"
                            ) from None
                        name = cell_name(spec)
                        if name in made_by:
                            raise ValueError(
                                f"sweep cells {made_by[name]} and {_cell_label(task, csm, zeta, algo)} "
                                f"would share the folder {name!r}: sparsities must differ in their "
                                f"first 6 significant digits (and null stands for the task's "
                                f"default, {spec.sparsity:g} here)"
                            )
                        cells[name], made_by[name] = spec, _cell_label(task, csm, zeta, algo)
        return cells

    def to_dict(self) -> dict:
        d = {k: getattr(self, k) for k in SWEEP_KEYS}
        if not self.lockstep:  # a sweep.json without lockstep stays as it was before the key existed
            del d["lockstep"]
        if self.atacom_rate == "control":  # and without atacom_rate as before that key
            del d["atacom_rate"]
        if not self.heldout_score:  # and without heldout_score as before that key
            del d["heldout_score"]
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
                        raise ValueError(
                            f"{where}: sweep key {key!r} is given twice (lines {seen[key]} and "
                            f"{line}); give each key once"
                        )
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
            raise ValueError(
                f"{where}: the sweep expands to more than {MAX_VALUES:,} values (YAML aliases "
                f"repeated?); a sweep names a few dozen"
            )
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
