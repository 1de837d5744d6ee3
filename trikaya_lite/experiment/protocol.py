"""The evaluation protocol (docs/protocol.md): ``trikaya_lite/pretrained/sweeps/protocol.yaml``, loaded and checked.

::

    python -m trikaya_lite.experiment.protocol [--file PATH]     # prints the protocol, margins resolved

The file fixes, before the runs that it judges, how a run is scored (the mean over its last k epochs' agents, each
on held-out start states disjoint from the training's evaluation states), which claims of Chapter 5 are tested
(metric, kind, the thesis's effect, family), the parity and C_max margins, alpha, the power the seeds are sized
for and the multiplicity correction. Every consumer (the results page, :mod:`.power`) reads it through
:func:`load_protocol`; bad content raises ValueError naming the file, the key and the allowed values.
"""

from __future__ import annotations

import argparse
import functools
from dataclasses import dataclass
from pathlib import Path

from .thesis_numbers import THESIS

__all__ = ["CLAIM_KINDS", "PROTOCOL_FILE", "Claim", "Protocol", "load_protocol", "main"]

PROTOCOL_FILE = Path(__file__).resolve().parent.parent / "pretrained" / "sweeps" / "protocol.yaml"
CLAIM_KINDS = ("greater", "parity", "noninferior")
METRICS = ("J", "R", "C_max", "plateau_epoch", "late_std")
ARMS = ("full", "ticket", "random_short", "csm_off_gap", "csm_on_gap")
DATA_DELTAS = ("csm_off_full_gain",)  # thesis effects that are a description, measured on the pilot data
TRAINING_EVAL_SEED = 12345  # RunSpec.eval_seed's default: training evaluates on reset(seed=12345 + i)
CORRECTIONS = ("holm", "none")
KEYS = {
    "version",
    "score",
    "alpha",
    "power",
    "sd_confidence",
    "min_seeds",
    "bootstrap_min_n",
    "correction",
    "scripted",
    "parity_margin",
    "c_max_margin",
    "claims",
    "tasks",
    "budget",
}
SCORE_KEYS = {"last_k", "episodes", "start_seed", "metrics", "learning_curve_only"}
CLAIM_KEYS = {"label", "where", "metric", "a", "b", "kind", "thesis_delta", "family", "tasks"}


@dataclass(frozen=True)
class Claim:
    """One claim of Chapter 5 as the protocol states it: ``a - b`` on ``metric``, tested as ``kind``."""

    name: str
    label: str
    where: str
    metric: str
    a: str
    b: str
    kind: str
    thesis_delta: tuple | str | None  # THESIS keys tried in order, a data-derived rule, or None
    family: str
    tasks: tuple


@dataclass(frozen=True)
class Protocol:
    """The loaded protocol file; see ``protocol.yaml`` for what each field means."""

    version: int
    last_k: int
    episodes: int
    start_seed: int
    metrics: tuple
    learning_curve_only: tuple
    alpha: float
    power: float
    sd_confidence: float
    min_seeds: int
    bootstrap_min_n: int
    correction: str
    scripted: dict
    parity_margin: float
    c_max_margin: float
    claims: dict
    tasks: tuple
    budget_hours: float
    budget_workers: int
    path: str

    def j_range(self, task: str, reference: dict) -> tuple[float, float]:
        """(zero policy's J, scripted policy's J) of ``task`` from its reference policies (``{name: {"J": ...}}``)."""
        scripted = self.scripted[task]
        missing = [name for name in ("zero", scripted) if name not in reference]
        if missing:
            raise ValueError(
                f"{task}: the reference policies {sorted(reference)} lack {missing[0]!r}, which the "
                f"protocol ({self.path}) uses for the J range"
            )
        return float(reference["zero"]["J"]), float(reference[scripted]["J"])

    def margin(self, claim: Claim, task: str, reference: dict | None = None) -> float | None:
        """The margin of a parity / non-inferiority claim on ``task``: for J, ``parity_margin`` x the zero-to-scripted
        J range (``reference``: the cell's reference policies); for C_max, ``c_max_margin``; None for 'greater'."""
        if claim.kind == "greater":
            return None
        if claim.metric == "C_max":
            return self.c_max_margin
        if reference is None:
            raise ValueError(f"the margin of {claim.name!r} on {task} needs the task's reference policies")
        zero, scripted = self.j_range(task, reference)
        return self.parity_margin * abs(scripted - zero)

    def thesis_delta(self, claim: Claim, task: str) -> float | None:
        """The thesis's effect a - b of ``claim`` on ``task`` read from :data:`.thesis_numbers.THESIS` (the first of
        the claim's sources that names both arms), or None (no number in the thesis, or a data-derived rule)."""
        if not isinstance(claim.thesis_delta, tuple):
            return None
        for source in claim.thesis_delta:
            values = THESIS[task][source]
            if claim.a in values and claim.b in values:
                return float(values[claim.a] - values[claim.b])
        return None

    def thesis_delta_source(self, claim: Claim, task: str) -> str | None:
        """Which THESIS entry :meth:`thesis_delta` read (e.g. ``median_J``), or None."""
        if not isinstance(claim.thesis_delta, tuple):
            return None
        return next((s for s in claim.thesis_delta if {claim.a, claim.b} <= set(THESIS[task][s])), None)

    def family(self, name: str) -> list[Claim]:
        """The claims corrected together under family ``name``."""
        return [c for c in self.claims.values() if c.family == name]

    def held_out_seeds(self) -> range:
        """The seeds of the held-out start states: ``reset(seed=s)`` for s in this range."""
        return range(self.start_seed, self.start_seed + self.episodes)


def _fail(path, message: str):
    raise ValueError(f"{path}: {message}")


def _number(path, key: str, value, low: float, high: float, integer: bool = False):
    kind = int if integer else (int, float)
    if isinstance(value, bool) or not isinstance(value, kind) or not low <= value <= high:
        _fail(path, f"{key} must be {'an integer' if integer else 'a number'} in [{low}, {high}], got {value!r}")
    return value


def _claim(path, name: str, d, tasks: tuple) -> Claim:
    if not isinstance(d, dict):
        _fail(path, f"claim {name!r} must be a mapping of {sorted(CLAIM_KEYS)}, got {d!r}")
    unknown = sorted(set(d) - CLAIM_KEYS)
    if unknown:
        _fail(path, f"claim {name!r}: unknown key {unknown[0]!r}; allowed: {sorted(CLAIM_KEYS)}")
    missing = sorted(CLAIM_KEYS - {"tasks", "thesis_delta"} - set(d))
    if missing:
        _fail(path, f"claim {name!r}: missing key {missing[0]!r}")
    for key, choices in (("kind", CLAIM_KINDS), ("metric", METRICS), ("a", ARMS), ("b", ARMS)):
        if d[key] not in choices:
            _fail(path, f"claim {name!r}: {key} {d[key]!r} is not one of {list(choices)}")
    if d["a"] == d["b"]:
        _fail(path, f"claim {name!r}: a and b are both {d['a']!r}")
    delta = d.get("thesis_delta")
    if isinstance(delta, list):
        known = set().union(*(set(v) for v in THESIS.values()))
        bad = [s for s in delta if s not in known]
        if bad or not delta:
            _fail(
                path,
                f"claim {name!r}: thesis_delta source {bad[0] if bad else delta!r} is not a THESIS key; "
                f"choose from {sorted(k for k in known if k.endswith('_J'))}",
            )
        delta = tuple(delta)
    elif delta is not None and delta not in DATA_DELTAS:
        _fail(
            path,
            f"claim {name!r}: thesis_delta must be a list of THESIS keys, one of {list(DATA_DELTAS)} or "
            f"null, got {delta!r}",
        )
    claim_tasks = tuple(d.get("tasks", tasks))
    bad = [t for t in claim_tasks if t not in tasks]
    if bad:
        _fail(path, f"claim {name!r}: task {bad[0]!r} is not one of the protocol's tasks {list(tasks)}")
    return Claim(
        name=name,
        label=str(d["label"]),
        where=str(d["where"]),
        metric=d["metric"],
        a=d["a"],
        b=d["b"],
        kind=d["kind"],
        thesis_delta=delta,
        family=str(d["family"]),
        tasks=claim_tasks,
    )


def _validate(data, path) -> Protocol:
    from ..tasks import TASKS
    from .presets import PRESETS

    if not isinstance(data, dict):
        _fail(path, f"a protocol is a mapping of {sorted(KEYS)}, got {type(data).__name__}")
    unknown, missing = sorted(set(data) - KEYS), sorted(KEYS - set(data))
    if unknown:
        _fail(path, f"unknown key {unknown[0]!r}; allowed keys are {sorted(KEYS)}")
    if missing:
        _fail(path, f"missing key {missing[0]!r}")
    score = data["score"]
    if not isinstance(score, dict) or set(score) != SCORE_KEYS:
        _fail(path, f"score must have exactly the keys {sorted(SCORE_KEYS)}, got {score!r}")
    last_k = _number(path, "score.last_k", score["last_k"], 1, 1000, integer=True)
    episodes = _number(path, "score.episodes", score["episodes"], 100, 100_000, integer=True)
    start = _number(path, "score.start_seed", score["start_seed"], 0, 2**31 - 1, integer=True)
    longest = max(int(p.get("episodes_per_test", 25)) for p in PRESETS.values())
    training = range(TRAINING_EVAL_SEED, TRAINING_EVAL_SEED + max(longest, 25))
    if start < training.stop and training.start < start + episodes:
        _fail(
            path,
            f"score.start_seed {start} with {episodes} episodes overlaps the training's evaluation states "
            f"reset(seed={training.start} + i), i < {len(training)}: choose a disjoint range",
        )
    tasks = tuple(data["tasks"]) if isinstance(data["tasks"], list) else ()
    bad = [t for t in tasks if t not in TASKS]
    if not tasks or bad:
        _fail(path, f"tasks must be a non-empty list of {sorted(TASKS)}, got {data['tasks']!r}")
    scripted = data["scripted"]
    if not isinstance(scripted, dict) or set(scripted) != set(tasks):
        _fail(path, f"scripted must name one reference policy for each task {list(tasks)}, got {scripted!r}")
    if data["correction"] not in CORRECTIONS:
        _fail(path, f"correction {data['correction']!r} is not one of {list(CORRECTIONS)}")
    budget = data["budget"]
    if not isinstance(budget, dict) or set(budget) != {"hours", "workers"}:
        _fail(path, f"budget must have the keys ['hours', 'workers'], got {budget!r}")
    claims = data["claims"]
    if not isinstance(claims, dict) or not claims:
        _fail(path, "claims must be a non-empty mapping of claim name to its definition")
    return Protocol(
        version=_number(path, "version", data["version"], 1, 10**6, integer=True),
        last_k=last_k,
        episodes=episodes,
        start_seed=start,
        metrics=tuple(score["metrics"]),
        learning_curve_only=tuple(score["learning_curve_only"]),
        alpha=_number(path, "alpha", data["alpha"], 1e-6, 0.5),
        power=_number(path, "power", data["power"], 0.5, 0.999),
        sd_confidence=_number(path, "sd_confidence", data["sd_confidence"], 0.5, 0.999),
        min_seeds=_number(path, "min_seeds", data["min_seeds"], 2, 1000, integer=True),
        bootstrap_min_n=_number(path, "bootstrap_min_n", data["bootstrap_min_n"], 3, 1000, integer=True),
        correction=data["correction"],
        scripted=dict(scripted),
        parity_margin=_number(path, "parity_margin", data["parity_margin"], 1e-6, 1.0),
        c_max_margin=_number(path, "c_max_margin", data["c_max_margin"], 0.0, 10.0),
        claims={name: _claim(path, name, d, tasks) for name, d in claims.items()},
        tasks=tasks,
        budget_hours=_number(path, "budget.hours", budget["hours"], 0.01, 10_000),
        budget_workers=_number(path, "budget.workers", budget["workers"], 1, 10_000, integer=True),
        path=str(path),
    )


@functools.lru_cache(maxsize=8)
def _load(path: str) -> Protocol:
    import yaml

    file = Path(path)
    if not file.is_file():
        raise ValueError(f"protocol file {path!r} does not exist")
    try:
        data = yaml.safe_load(file.read_text())
    except yaml.YAMLError as error:
        raise ValueError(f"{path}: not valid YAML: {error}") from None
    return _validate(data, path)


def load_protocol(path: str | Path | None = None) -> Protocol:
    """The :class:`Protocol` of ``path`` (default: the committed ``protocol.yaml``), validated; cached per path."""
    return _load(str(Path(path).resolve() if path is not None else PROTOCOL_FILE))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m trikaya_lite.experiment.protocol", description=__doc__.split("\n")[0]
    )
    parser.add_argument("--file", default=None, help=f"the protocol file (default: {PROTOCOL_FILE})")
    args = parser.parse_args(argv)
    p = load_protocol(args.file)
    print(f"protocol v{p.version} ({p.path})")
    print(
        f"score: mean over the last {p.last_k} epochs' agents of {', '.join(p.metrics)}, each on {p.episodes} "
        f"held-out start states reset(seed={p.start_seed} + i); learning-curve only: {', '.join(p.learning_curve_only)}"
    )
    print(
        f"alpha {p.alpha}, power {p.power}, SD bound {p.sd_confidence:.0%} chi-square UCB, correction {p.correction}, "
        f"budget {p.budget_hours:g} h on {p.budget_workers} workers"
    )
    for c in p.claims.values():
        deltas = {t: p.thesis_delta(c, t) for t in c.tasks}
        print(
            f"- {c.name} [{c.family}]: {c.label}: {c.a} - {c.b} on {c.metric}, {c.kind}; tasks {list(c.tasks)}; "
            f"thesis delta {deltas if isinstance(c.thesis_delta, tuple) else c.thesis_delta}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
