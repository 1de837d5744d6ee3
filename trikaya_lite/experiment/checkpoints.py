"""One checkpoint format: ``<stem>.pt`` (tensors, read with ``torch.load(weights_only=True)``) plus
``<stem>.json`` (metadata: kind, config, package versions, seed, epoch, sha256 of the ``.pt``, and
``metadata_sha256``, the sha256 of the metadata itself).

The metadata hash matters because the JSON is not just a label: an agent is rebuilt from it
(``obs_low``/``obs_high`` normalise the observations, ``action_scale`` scales the actions), so an
edited JSON would silently change the policy; an edit is refused like a corrupt ``.pt``. Format-1
files (which carry no hash) load with a warning, unless the caller vouches for them
(the pretrained agents, whose JSON the manifest's sha256 covers).

Writes are atomic (temporary file, then ``os.replace``) and the JSON is written **last**: it is
the commit marker. A ``.pt`` without its JSON, or whose sha256 differs from the one recorded,
is refused with a ValueError; so is a file that ``torch.load`` cannot read. A write that fails
(disk full, permission) removes its temporary file and raises a ValueError naming the file.
Both files are read only if they are regular files under a size cap (``JSON_LIMIT``, ``PT_LIMIT``): a named
pipe or a link to ``/dev/zero`` in their place is refused by name instead of hanging.

Agent checkpoints (Algorithm 4.1, lines 7, 14 and 16) hold the four networks and both Adam
states; :func:`load_agent` rebuilds the agent from the JSON and checks the architecture.
"""

from __future__ import annotations

import hashlib
import io
import json
import platform
import sys
import warnings
from importlib import metadata as importlib_metadata
from pathlib import Path

import torch

from ..agents import DDPG
from ..agents.sac import SAC
from ..fast import accelerate
from .folders import read_regular, write_atomic

__all__ = [
    "save_checkpoint",
    "load_checkpoint",
    "save_agent",
    "load_agent",
    "load_agent_with_metadata",
    "checkpoint_exists",
    "metadata_digest",
    "package_versions",
    "sha256_of",
    "FORMAT_VERSION",
]

FORMAT_VERSION = 2  # 2: metadata_sha256 (docs/reliability.md); 1: the .pt hash only
JSON_LIMIT = 256 * 1024 * 1024  # a checkpoint's metadata (a resume state's history included)
PT_LIMIT = 4 * 1024 * 1024 * 1024  # its tensors (a resume state's replay buffer included)
PACKAGES = ("trikaya-lite", "torch", "numpy", "gymnasium", "casadi", "pymunk", "mujoco")


def package_versions() -> dict[str, str]:
    versions = {"python": platform.python_version()}
    for name in PACKAGES:
        try:
            versions[name] = importlib_metadata.version(name)
        except importlib_metadata.PackageNotFoundError:
            versions[name] = "not installed"
    return versions


def sha256_of(path: str | Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            digest.update(chunk)
    return digest.hexdigest()


def _paths(stem: str | Path) -> tuple[Path, Path]:
    stem = Path(stem)
    return stem.with_name(stem.name + ".pt"), stem.with_name(stem.name + ".json")


def metadata_digest(meta: dict) -> str:
    """sha256 of a checkpoint's metadata as written (every key but ``metadata_sha256`` itself)."""
    body = {key: value for key, value in meta.items() if key != "metadata_sha256"}
    return hashlib.sha256(json.dumps(body, sort_keys=True, separators=(",", ":")).encode()).hexdigest()


def checkpoint_exists(stem: str | Path) -> bool:
    return all(p.exists() for p in _paths(stem))


def save_checkpoint(stem: str | Path, tensors: dict, metadata: dict) -> Path:
    """Write ``tensors`` to ``<stem>.pt`` and ``metadata`` (+ sha256, versions) to ``<stem>.json``."""
    pt, js = _paths(stem)
    pt.parent.mkdir(parents=True, exist_ok=True)

    def write(f):
        buffer = io.BytesIO()
        torch.save(tensors, buffer)  # in memory first: a full disk is then the write's ENOSPC, not 'unexpected pos'
        f.write(buffer.getbuffer())

    write_atomic(pt, b"", write)
    meta = {
        "format": FORMAT_VERSION,
        **metadata,
        "weights_file": pt.name,
        "sha256": sha256_of(pt),
        "versions": package_versions(),
    }
    meta = json.loads(json.dumps(meta))  # the digest is of what a reader gets back (tuples become lists)
    meta["metadata_sha256"] = metadata_digest(meta)
    text = json.dumps(meta, indent=1, sort_keys=True)
    write_atomic(js, text)
    return js


def load_checkpoint(stem: str | Path, vouched: bool = False) -> tuple[dict, dict]:
    """Read ``<stem>.pt`` and ``<stem>.json``; a missing, mismatched, edited or corrupt file raises ValueError.

    ``vouched``: the caller has checked the JSON itself (a manifest hash), so a format-1 file
    without a metadata hash loads without the warning.
    """
    pt, js = _paths(stem)
    if not js.exists() or not pt.exists():
        raise ValueError(f"no complete checkpoint at {stem}: need both {pt.name} and {js.name}")
    try:
        meta = json.loads(read_regular(js, JSON_LIMIT, "checkpoint metadata"))
    except (json.JSONDecodeError, UnicodeDecodeError) as error:
        raise ValueError(f"checkpoint metadata {js} is corrupt: {error}") from None
    if not isinstance(meta, dict) or "sha256" not in meta:
        raise ValueError(f"checkpoint metadata {js} has no sha256 entry")
    if "metadata_sha256" in meta or meta.get("format") != 1:
        if meta.get("metadata_sha256") != metadata_digest(meta):
            raise ValueError(
                f"checkpoint metadata {js} was edited or is corrupt: its content does not match "
                f"its metadata_sha256 (an edited obs_low or action_scale would change the policy)"
            )
    elif not vouched:
        warnings.warn(
            f"{js} is a format-1 checkpoint (written before metadata hashing): its .pt is verified, "
            f"its metadata is not",
            stacklevel=2,
        )
    weights = read_regular(pt, PT_LIMIT, "checkpoint")
    actual = hashlib.sha256(weights).hexdigest()
    if actual != meta["sha256"]:
        raise ValueError(
            f"checkpoint {pt} is corrupt or was replaced: sha256 {actual[:16]}... does not match "
            f"{meta['sha256'][:16]}... recorded in {js.name}"
        )
    try:
        tensors = torch.load(io.BytesIO(weights), map_location="cpu", weights_only=True)
    except Exception as error:  # noqa: BLE001 - any unpickling failure means a bad file
        raise ValueError(f"checkpoint {pt} cannot be read safely: {type(error).__name__}: {error}") from None
    return tensors, meta


def save_agent(stem: str | Path, agent: DDPG | SAC, optimizers: bool = True, **metadata) -> Path:
    """An agent checkpoint: networks (+ Adam states) and the agent's spec in the JSON."""
    return save_checkpoint(
        stem,
        {"agent": agent.state_dict(optimizers)},
        {"kind": "agent", "agent": agent.spec(), "architecture": architecture(agent), **metadata},
    )


def load_agent(stem: str | Path, agent: DDPG | SAC | None = None, vouched: bool = False) -> DDPG | SAC:
    """Rebuild the agent of a checkpoint (or load into ``agent``, checking its architecture).

    A spec with ``algo: 'sac'`` is a SAC agent; any other (DDPG specs name no algo) a DDPG.
    ``vouched`` as in :func:`load_checkpoint`.
    """
    return load_agent_with_metadata(stem, agent, vouched)[0]


def load_agent_with_metadata(
    stem: str | Path, agent: DDPG | SAC | None = None, vouched: bool = False
) -> tuple[DDPG | SAC, dict]:
    """:func:`load_agent` and the checkpoint's (verified) metadata."""
    tensors, meta = load_checkpoint(stem, vouched)
    if "agent" not in tensors or "agent" not in meta:
        raise ValueError(f"checkpoint {stem} holds no agent (kind {meta.get('kind')!r})")
    if agent is None:  # on the update its config names (trikaya_lite.fast.accelerate), as training ran it
        agent = accelerate((SAC if meta["agent"].get("algo") == "sac" else DDPG).from_spec(meta["agent"]))
    try:
        agent.load_state_dict(tensors["agent"])
    except ValueError as error:  # another task or size: say which checkpoint holds what, and what was asked for
        raise ValueError(
            f"checkpoint {_paths(stem)[0]} holds {_described(meta)}; the agent to load it into has "
            f"observation size {agent.obs_dim}, actor hidden {list(agent.actor.hidden)}, critic hidden "
            f"{list(agent.critic.hidden)} ({error})"
        ) from None
    return agent, meta


def _described(meta: dict) -> str:
    """What a checkpoint's metadata says its agent is: task, observation size and actor hidden sizes."""
    run = meta.get("run") if isinstance(meta.get("run"), dict) else {}
    spec = meta.get("agent") if isinstance(meta.get("agent"), dict) else {}
    config = spec.get("config") if isinstance(spec.get("config"), dict) else {}
    return (
        f"an agent of task {run.get('task', meta.get('task', 'unknown'))!r} (observation size "
        f"{spec.get('obs_dim')}, actor hidden {config.get('hidden')})"
    )


def architecture(agent: DDPG | SAC) -> dict:
    """Layer shapes of every network, for humans reading the JSON."""
    names = ("actor", "critic", "critic2") if getattr(agent, "critic2", None) is not None else ("actor", "critic")
    return {name: {key: list(t.shape) for key, t in getattr(agent, name).state_dict().items()} for name in names}


if __name__ == "__main__":  # pragma: no cover - print a checkpoint's metadata
    print(json.dumps(load_checkpoint(sys.argv[1])[1], indent=1))
