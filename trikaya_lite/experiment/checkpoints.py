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

Agent checkpoints (Algorithm 4.1, lines 7, 14 and 16) hold the four networks and both Adam
states; :func:`load_agent` rebuilds the agent from the JSON and checks the architecture.
"""
from __future__ import annotations

import hashlib
import json
import os
import platform
import sys
import warnings
from importlib import metadata as importlib_metadata
from pathlib import Path

import torch

from ..agents import DDPG
from ..agents.sac import SAC

__all__ = ["save_checkpoint", "load_checkpoint", "save_agent", "load_agent", "load_agent_with_metadata",
           "checkpoint_exists", "metadata_digest", "package_versions", "sha256_of", "FORMAT_VERSION"]

FORMAT_VERSION = 2  # 2: metadata_sha256 (docs/reliability.md); 1: the .pt hash only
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


def _atomic_write(path: Path, write) -> None:
    tmp = path.with_name(path.name + ".tmp")
    try:
        with open(tmp, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except (OSError, RuntimeError) as error:  # torch.save reports a full disk as RuntimeError 'unexpected pos'
        tmp.unlink(missing_ok=True)
        reason = error.strerror if isinstance(error, OSError) and error.strerror else str(error).splitlines()[0]
        raise ValueError(f"cannot write {path}: {reason} (disk full or not writable?)") from None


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
    _atomic_write(pt, lambda f: torch.save(tensors, f))
    meta = {"format": FORMAT_VERSION, **metadata, "weights_file": pt.name, "sha256": sha256_of(pt),
            "versions": package_versions()}
    meta = json.loads(json.dumps(meta))  # the digest is of what a reader gets back (tuples become lists)
    meta["metadata_sha256"] = metadata_digest(meta)
    text = json.dumps(meta, indent=1, sort_keys=True)
    _atomic_write(js, lambda f: f.write(text.encode()))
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
        meta = json.loads(js.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as error:
        raise ValueError(f"checkpoint metadata {js} is corrupt: {error}") from None
    if not isinstance(meta, dict) or "sha256" not in meta:
        raise ValueError(f"checkpoint metadata {js} has no sha256 entry")
    if "metadata_sha256" in meta or meta.get("format") != 1:
        if meta.get("metadata_sha256") != metadata_digest(meta):
            raise ValueError(f"checkpoint metadata {js} was edited or is corrupt: its content does not match "
                             f"its metadata_sha256 (an edited obs_low or action_scale would change the policy)")
    elif not vouched:
        warnings.warn(f"{js} is a format-1 checkpoint (written before metadata hashing): its .pt is verified, "
                      f"its metadata is not", stacklevel=2)
    actual = sha256_of(pt)
    if actual != meta["sha256"]:
        raise ValueError(f"checkpoint {pt} is corrupt or was replaced: sha256 {actual[:16]}... does not match "
                         f"{meta['sha256'][:16]}... recorded in {js.name}")
    try:
        tensors = torch.load(pt, map_location="cpu", weights_only=True)
    except Exception as error:  # noqa: BLE001 - any unpickling failure means a bad file
        raise ValueError(f"checkpoint {pt} cannot be read safely: {type(error).__name__}: {error}") from None
    return tensors, meta


def save_agent(stem: str | Path, agent: DDPG | SAC, optimizers: bool = True, **metadata) -> Path:
    """An agent checkpoint: networks (+ Adam states) and the agent's spec in the JSON."""
    return save_checkpoint(stem, {"agent": agent.state_dict(optimizers)},
                           {"kind": "agent", "agent": agent.spec(), "architecture": architecture(agent),
                            **metadata})


def load_agent(stem: str | Path, agent: DDPG | SAC | None = None, vouched: bool = False) -> DDPG | SAC:
    """Rebuild the agent of a checkpoint (or load into ``agent``, checking its architecture).

    A spec with ``algo: 'sac'`` is a SAC agent; any other (DDPG specs name no algo) a DDPG.
    ``vouched`` as in :func:`load_checkpoint`.
    """
    return load_agent_with_metadata(stem, agent, vouched)[0]


def load_agent_with_metadata(stem: str | Path, agent: DDPG | SAC | None = None,
                             vouched: bool = False) -> tuple[DDPG | SAC, dict]:
    """:func:`load_agent` and the checkpoint's (verified) metadata."""
    tensors, meta = load_checkpoint(stem, vouched)
    if "agent" not in tensors or "agent" not in meta:
        raise ValueError(f"checkpoint {stem} holds no agent (kind {meta.get('kind')!r})")
    if agent is None:
        agent = (SAC if meta["agent"].get("algo") == "sac" else DDPG).from_spec(meta["agent"])
    agent.load_state_dict(tensors["agent"])
    return agent, meta


def architecture(agent: DDPG | SAC) -> dict:
    """Layer shapes of every network, for humans reading the JSON."""
    names = ("actor", "critic", "critic2") if isinstance(agent, SAC) else ("actor", "critic")
    return {name: {key: list(t.shape) for key, t in getattr(agent, name).state_dict().items()} for name in names}


if __name__ == "__main__":  # pragma: no cover - print a checkpoint's metadata
    print(json.dumps(load_checkpoint(sys.argv[1])[1], indent=1))
