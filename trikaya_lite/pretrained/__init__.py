"""Pretrained Full, Ticket and Random-Short agents of all four tasks, their learning logs and a sparsity sweep.

Everything here was produced by the project's own commands (``manifest.json`` names them, with the
seeds, preset and package versions) and is loaded, never recomputed, so a notebook can plot the
thesis's figures in a second. Loading an agent checks its sha256 against the manifest and reads the
tensors with ``torch.load(weights_only=True)``::

    from trikaya_lite import pretrained
    agent = pretrained.load_agent("planar_hit", "ticket")      # a DDPG, ready to act
    logs = pretrained.load_logs("planar_hit")                  # {branch: {seed: [epoch rows]}}
    sweep = pretrained.load_sparsity_sweep("circular_track")   # {zeta: {branch: {seed: rows}}}
    csm = pretrained.load_csm_comparison("circular_track")     # {"on"|"off": {..., "logs": ...}}

The manifest's sha256 covers every data file; an agent is loaded from the files its entry lists (the pair
``<stem>.pt``, ``<stem>.json``, whose ``stem`` must agree), never from a path the manifest names elsewhere, and
only from inside ``data/``. Every file is read only if it is a regular file under a size cap.

Which agent is shipped: by ``python -m trikaya_lite.pretrained`` (the main sweep), the ``best`` checkpoint
(highest J at an evaluation epoch) of seed 0 of each branch, whatever its rank among the seeds; by ``--reship``
(a task replaced from its decisive re-run, ``manifest["reshipped"]``), the ``last`` agent of the seed whose Full
score is nearest the cell's median. The logs of every seed of the same runs are shipped beside them.
"""

from __future__ import annotations

import hashlib
import json
from functools import lru_cache
from pathlib import Path, PurePosixPath

from ..experiment.analysis import BRANCHES
from ..experiment.checkpoints import load_agent as _load_checkpoint_agent
from ..experiment.folders import read_regular

__all__ = [
    "DATA",
    "BRANCHES",
    "manifest",
    "tasks",
    "load_agent",
    "load_logs",
    "load_summary",
    "load_sparsity_sweep",
    "load_csm_comparison",
    "provenance_note",
    "verify",
]

DATA = Path(__file__).with_name("data")
MANIFEST_KEYS = ("agents", "files")  # what loading needs: the entries and the sha256 of every file
MANIFEST_LIMIT = 16 * 1024 * 1024  # bytes of manifest.json (a few hundred kB)
FILE_LIMIT = 64 * 1024 * 1024  # bytes of one data file (docs/pretrained.md: 20 MB in all)


@lru_cache(maxsize=1)
def manifest() -> dict:
    """The parsed ``data/manifest.json``; a missing, unreadable or incomplete manifest is a ValueError."""
    path = DATA / "manifest.json"
    if not path.exists():
        raise ValueError(f"no pretrained data: {path} is missing (build it with python -m trikaya_lite.pretrained)")
    try:
        data = json.loads(read_regular(path, MANIFEST_LIMIT, "pretrained manifest"))
    except (json.JSONDecodeError, UnicodeDecodeError) as error:
        raise ValueError(f"{path} is corrupt: {error}") from None
    missing = [key for key in MANIFEST_KEYS if not isinstance(data, dict) or not isinstance(data.get(key), dict)]
    if missing:
        raise ValueError(
            f"{path} is incomplete: no {missing[0]!r} mapping (rebuild it with python -m trikaya_lite.pretrained)"
        )
    return data


def tasks() -> list[str]:
    """The tasks with shipped agents."""
    return sorted(manifest()["agents"])


def _entry(task: str, branch: str) -> dict:
    agents = manifest()["agents"]
    if task not in agents:
        raise ValueError(f"no pretrained agents for task {task!r}; shipped: {sorted(agents)}")
    if not isinstance(agents[task], dict) or branch not in agents[task]:
        raise ValueError(f"unknown branch {branch!r}; choose one of {list(BRANCHES)}")
    entry = agents[task][branch]
    if not isinstance(entry, dict):
        raise ValueError(f"{DATA / 'manifest.json'}: the entry of {task}/{branch} is not a mapping: {entry!r}")
    return entry


def _inside(relative, what: str) -> Path:
    """``DATA / relative`` for a relative path that stays inside ``data/``, else a ValueError naming it."""
    if not isinstance(relative, str) or not relative:
        raise ValueError(f"{DATA / 'manifest.json'}: {what} must be a file name inside data/, got {relative!r}")
    parts = PurePosixPath(relative)
    if parts.is_absolute() or ".." in parts.parts or "\\" in relative:
        raise ValueError(f"{DATA / 'manifest.json'}: {what} {relative!r} lies outside {DATA}; refusing it")
    return DATA / relative


def _stem(task: str, branch: str, entry: dict) -> str:
    """The agent's stem, derived from the hashed files its entry lists (``X.pt`` and ``X.json``)."""
    where = f"{DATA / 'manifest.json'}: the entry of {task}/{branch}"
    files = entry.get("files")
    if not isinstance(files, list) or not all(isinstance(f, str) for f in files):
        raise ValueError(f"{where} must list its files as a list of names, got 'files': {files!r}")
    stems = {f[: -len(suffix)] for f in files for suffix in (".pt", ".json") if f.endswith(suffix)}
    if len(files) != 2 or len(stems) != 1:
        raise ValueError(f"{where} must list exactly the pair X.pt, X.json of one checkpoint, got 'files': {files!r}")
    stem = stems.pop()
    if entry.get("stem", stem) != stem:
        raise ValueError(
            f"{where} names the stem {entry['stem']!r}, but its hashed files are {files!r}; the "
            f"manifest was edited (rebuild it with python -m trikaya_lite.pretrained)"
        )
    _inside(stem, "an agent's stem")
    return stem


def _checked(relative: str) -> bytes:
    """The bytes of the data file ``relative``, after checking its sha256 against the manifest."""
    path = _inside(relative, "a data file")
    files = manifest()["files"]
    if relative not in files:
        raise ValueError(f"{relative} is not listed in the manifest's files")
    if not path.exists():
        raise ValueError(f"pretrained file {path} is missing")
    data = read_regular(path, FILE_LIMIT, "pretrained file")
    actual = hashlib.sha256(data).hexdigest()
    expected = files[relative].get("sha256") if isinstance(files[relative], dict) else None
    if actual != expected:
        raise ValueError(
            f"pretrained file {path} is corrupt or was replaced: sha256 {actual[:16]}... differs from "
            f"the manifest's {str(expected)[:16]}..."
        )
    return data


def load_agent(task: str, branch: str):
    """The shipped agent (actor, critic and their targets) of ``task`` and ``branch``, hash-checked."""
    entry = _entry(task, branch)
    stem = _stem(task, branch, entry)
    for relative in entry["files"]:
        _checked(relative)
    # vouched: the manifest's sha256 covers the .json too, so a format-1 file needs no metadata hash
    agent = _load_checkpoint_agent(DATA / stem, vouched=True)
    settings = entry.get("env", {})
    if not isinstance(settings, dict):
        raise ValueError(
            f"{DATA / 'manifest.json'}: the entry of {task}/{branch} has 'env' {settings!r}, not a mapping"
        )
    agent.env_settings = dict(settings)  # what make_for builds its env with (e.g. atacom_rate='physics')
    return agent


def _json(relative: str):
    return json.loads(_checked(relative))


def _task_json(task: str, name: str):
    """``<task>/<name>`` of the data; an unknown task is a ValueError naming the shipped ones."""
    shipped = sorted({f.split("/")[0] for f in manifest()["files"] if f.endswith(f"/{name}")})
    if task not in shipped:
        raise ValueError(f"unknown task {task!r} for pretrained {name}; choose one of {shipped}")
    return _json(f"{task}/{name}")


def load_logs(task: str) -> dict:
    """Learning logs of every seed: ``{branch: {seed: [row per epoch]}}`` (epoch 0 = untrained)."""
    logs = _task_json(task, "logs.json")
    return {branch: {int(s): rows for s, rows in seeds.items()} for branch, seeds in logs.items()}


def load_summary(task: str) -> dict:
    """The pipeline report of the task's sweep cell (Tables 5.6-5.12 columns, reference policies, dead units)."""
    return _task_json(task, "summary.json")


def load_sparsity_sweep(task: str) -> dict:
    """``{zeta: {"ticket_hidden": {seed: [n1, n2]}, branch: {seed: rows}}}`` for the sparsity slider."""
    sweep = _json("sparsity_sweep.json")
    if task not in sweep:
        raise ValueError(f"no sparsity sweep for task {task!r}; shipped: {sorted(sweep)}")
    return {
        float(z): {key: {int(s): v for s, v in per_seed.items()} for key, per_seed in cell.items()}
        for z, cell in sweep[task].items()
    }


def load_csm_comparison(task: str) -> dict:
    """Section 5.7: ``{"on"|"off": {"hidden", "sparsity", "ticket_hidden": {seed: sizes}, "logs": {branch: {seed: rows}}}}``."""
    comparison = _json("csm_comparison.json")
    if task not in comparison:
        raise ValueError(f"no CSM comparison for task {task!r}; shipped: {sorted(comparison)}")
    return {
        side: {
            **cell,
            "ticket_hidden": {int(s): v for s, v in cell["ticket_hidden"].items()},
            "logs": {b: {int(s): rows for s, rows in seeds.items()} for b, seeds in cell["logs"].items()},
        }
        for side, cell in comparison[task].items()
    }


def provenance_note(name: str) -> str:
    """A sentence for a notebook if the shipped ``name`` (e.g. ``"sparsity_sweep.json"``) predates the agents.

    Empty when ``name`` was built with the agents; otherwise it names the build and commit it was carried
    over from (``manifest["carried_over"]``, written by a partial rebuild) and the command that renews it.
    """
    earlier = manifest().get("carried_over", {}).get(name)
    if not earlier:
        return ""
    commit = (earlier.get("git_commit") or "unknown")[:10]
    again = "; ".join(f"`{c}`" for c in earlier.get("regenerate", [])) or "its sweep"
    flipped = (
        " with the controller whose signed slack flipped α's meaning (docs/learning.md); read its numbers "
        "as a record of that controller"
        if earlier.get("slack") == "signed"
        else ""
    )
    return (
        f"**Earlier data.** `{name}` was not rebuilt with the agents: it comes from the build of "
        f"{earlier.get('built', 'an earlier date')} (commit {commit}){flipped}. Renew it with {again}, then "
        f"`python -m trikaya_lite.pretrained`."
    )


def make_for(task: str, agent, **kwargs):
    """``make(task, **kwargs)`` as ``agent`` was trained: its env settings and the observation it takes.

    A shipped agent carries the settings besides backend and csm that its run trained with
    (``agent.env_settings``, from the manifest's ``env``; e.g. ``atacom_rate='physics'`` for the hockey
    presets); ``kwargs`` override them. Agents shipped before Planar Defend observed its reward's memory
    (docs/learning_hockey_iiwa.md) take the reference's 12 values: for them the env is made with
    ``observe_memory=False``. Anything without an ``obs_dim`` (a plain policy) gets the default env.
    """
    from .. import make

    kwargs = {**getattr(agent, "env_settings", {}), **kwargs}
    env = make(task, **kwargs)
    dim = getattr(agent, "obs_dim", None)
    if dim is not None and dim != env.observation_space.shape[0] and hasattr(env.unwrapped.task, "observe_memory"):
        env.close()
        env = make(task, observe_memory=False, **kwargs)
    return env


def verify(task: str, branch: str) -> tuple[float, float]:
    """Re-evaluate a shipped agent on the manifest's start states: (J now, J recorded at build time)."""
    from ..experiment import evaluate

    entry = _entry(task, branch)
    check = entry["check"]
    # Agents built before the canonical slack (docs/learning.md) were trained and recorded with the signed one,
    # and their check says nothing about it: they replay their recorded J only with that controller.
    agent = load_agent(task, branch)
    env = make_for(task, agent, backend=check["backend"], csm=check["csm"], slack=check.get("slack", "signed"))
    metrics = evaluate(env, agent.frozen_policy(), check["episodes"], seed=check["eval_seed"])
    return float(metrics.J), float(check["J"])
