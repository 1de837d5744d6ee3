"""A trained actor as plain arrays: export to ``.npz`` and a numpy-only policy (Section 4.2.1, Eqs. 4.4-4.5).

The exported policy is Eq. 4.10 after the min-max preprocessing of Algorithm 4.1, line 4:

    s  = (obs - centre) / half_range
    h1 = relu(W1 s + b1),  h2 = relu(W2 h1 + b2),  alpha = sc_a tanh(W3 h2 + b3)      (Eq. 4.10)

A masked (ticket) actor is exported at its ticket size: the pruned units are sliced away
(Eq. 4.11), which changes the output only by float32 rounding. :func:`forward` needs nothing but
numpy; :func:`load_policy` checks the file first, so a corrupt or mismatched export is refused
with a ValueError instead of giving wrong actions. :func:`deployment_costs` counts what an export
costs; :func:`standalone_script` writes a policy program that needs numpy alone and
:func:`run_standalone` runs it with torch and this package blocked.

    python -m trikaya_lite export runs/circ_ticket --out ticket.npz [--which best|last|0|1|2]
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

__all__ = [
    "FORMAT",
    "deployment_costs",
    "export_actor",
    "export_run",
    "forward",
    "load_arrays",
    "load_policy",
    "one_step_policy",
    "run_standalone",
    "standalone_script",
]

FORMAT = "trikaya-actor-npz-1"
ARRAYS = ("W1", "b1", "W2", "b2", "W3", "b3", "centre", "half_range", "action_scale")


def forward(p: dict, obs: np.ndarray) -> np.ndarray:
    """alpha = sc_a tanh(W3 relu(W2 relu(W1 s + b1) + b2) + b3), s = (obs - centre) / half_range (Eq. 4.10).

    ``p`` holds float32 arrays as written by :func:`export_actor`; ``obs`` is one observation
    (obs_dim,) or a batch (n, obs_dim). Only numpy is needed.
    """
    s = (np.asarray(obs, dtype=np.float32) - p["centre"]) / p["half_range"]
    h1 = np.maximum(s @ p["W1"].T + p["b1"], 0.0)
    h2 = np.maximum(h1 @ p["W2"].T + p["b2"], 0.0)
    return p["action_scale"] * np.tanh(h2 @ p["W3"].T + p["b3"])


def export_actor(agent, path: str | Path, **metadata) -> Path:
    """Write ``agent``'s actor (sliced to its surviving units) and observation normalisation to ``path``.

    DDPG agents only: a SAC agent (a Gaussian policy, Appendix A) is refused before anything is written.
    """
    if getattr(agent, "ALGO", None) == "sac":
        raise ValueError(
            "export writes the deterministic DDPG actor of Eq. 4.10; a SAC agent's actor is a Gaussian "
            "policy (Appendix A): nothing was written"
        )
    actor = agent.actor
    keep1, keep2 = actor.alive()
    if keep1 and keep2 and (len(keep1), len(keep2)) != tuple(actor.hidden):
        actor = actor.sliced(keep1, keep2)  # Eq. 4.11: the ticket's own size
    elif not (keep1 and keep2):  # a layer pruned away entirely: keep the shape, fold the masks in
        actor = _masks_folded(actor)
    layers = (actor.l1, actor.l2, actor.l3)
    arrays = {f"W{i + 1}": layer.weight.detach().numpy().astype(np.float32) for i, layer in enumerate(layers)}
    arrays.update({f"b{i + 1}": layer.bias.detach().numpy().astype(np.float32) for i, layer in enumerate(layers)})
    arrays.update(
        centre=agent._centre.numpy().astype(np.float32),
        half_range=agent._half_range.numpy().astype(np.float32),
        action_scale=np.float32(actor.action_scale),
    )
    meta = {
        "format": FORMAT,
        "obs_dim": agent.obs_dim,
        "action_dim": agent.action_dim,
        "hidden": list(actor.hidden),
        "full_hidden": list(agent.actor.hidden),
        **metadata,
    }
    from .experiment.folders import checked_dir

    path = Path(path)
    if not path.name or path.is_dir():
        raise ValueError(f"export --out {str(path)!r} is a folder; name the .npz file to write")
    try:
        checked_dir(path.parent, "its folder")
    except ValueError as error:
        raise ValueError(f"export --out {str(path)!r}: {error}") from None
    try:
        with open(path, "wb") as f:  # an explicit file: np.savez would append '.npz' to other names
            np.savez(f, **arrays, meta=np.array(json.dumps(meta)))
    except OSError as error:  # disk full, permission: no half-written export left behind
        path.unlink(missing_ok=True)
        raise ValueError(f"cannot write {path}: {error.strerror or error}") from None
    return path


def export_run(run_dir: str | Path, out: str | Path, which: str | int = "best") -> Path:
    """Export the actor of a DDPG training run's checkpoint ``which`` ('best', 'last', 0, 1, 2).

    Refused before anything is written: a folder that is not a training run (a pipeline or a sweep folder:
    the error names its runs, ``seed_N/<branch>``) and a SAC run (its actor is a Gaussian policy, Appendix A,
    not the deterministic Eq. 4.10 this format holds).
    """
    from .experiment.folders import folder_kinds
    from .experiment.train import load_run_agent, read_run_spec

    run_dir = Path(run_dir)
    kinds = folder_kinds(run_dir)
    if "run" not in kinds and ("pipeline" in kinds or "sweep" in kinds):
        runs = sorted(str(p.parent.relative_to(run_dir)) for p in run_dir.glob("**/run.json"))
        example = f"e.g. {run_dir / runs[0]}" if runs else "none has started yet"
        where = "seed_N/<branch>" if "pipeline" in kinds else "<cell>/seed_N/<branch>"
        raise ValueError(
            f"{run_dir} is a {'pipeline' if 'pipeline' in kinds else 'sweep'} folder, not a training "
            f"run: export one of its runs, {run_dir / where} (branches full, ticket, random_short), "
            f"{example}"
        )
    if read_run_spec(run_dir).get("algo", "ddpg") != "ddpg":
        raise ValueError(
            f"{run_dir} is a SAC run: its actor is a Gaussian policy (Appendix A), and export writes "
            f"the deterministic DDPG actor of Eq. 4.10; nothing was written"
        )
    agent = load_run_agent(run_dir, which)
    return export_actor(agent, out, run=str(run_dir), which=which)


def load_arrays(path: str | Path) -> tuple[dict, dict]:
    """The arrays and metadata of an export, checked: a corrupt or inconsistent file raises ValueError."""
    if Path(path).exists() and not Path(path).is_file():  # a named pipe or a device would block or never end
        raise ValueError(f"{path} is not a readable actor export: not a regular file")
    try:
        with np.load(path, allow_pickle=False) as data:
            contents = {key: data[key] for key in data.files}
    except (OSError, ValueError, EOFError) as error:
        raise ValueError(f"{path} is not a readable actor export: {type(error).__name__}: {error}") from None
    except Exception as error:  # noqa: BLE001 - zipfile errors of a truncated or garbled file
        raise ValueError(f"{path} is not a readable actor export: {type(error).__name__}: {error}") from None
    missing = [key for key in (*ARRAYS, "meta") if key not in contents]
    if missing:
        raise ValueError(f"{path} is not an actor export: missing arrays {missing}")
    try:
        meta = json.loads(str(contents.pop("meta")))
    except json.JSONDecodeError as error:
        raise ValueError(f"{path}: metadata is corrupt: {error}") from None
    if meta.get("format") != FORMAT:
        raise ValueError(f"{path}: format {meta.get('format')!r}, expected {FORMAT!r}")
    p = {key: np.asarray(contents[key], dtype=np.float32) for key in ARRAYS}
    d, a = int(meta["obs_dim"]), int(meta["action_dim"])
    n1, n2 = p["W1"].shape[0], p["W2"].shape[0]
    expected = {
        "W1": (n1, d),
        "b1": (n1,),
        "W2": (n2, n1),
        "b2": (n2,),
        "W3": (a, n2),
        "b3": (a,),
        "centre": (d,),
        "half_range": (d,),
        "action_scale": (),
    }
    wrong = [
        f"{key} has shape {p[key].shape}, expected {shape}" for key, shape in expected.items() if p[key].shape != shape
    ]
    if wrong:
        raise ValueError(f"{path}: inconsistent arrays: " + "; ".join(wrong))
    bad = [key for key in ARRAYS if not np.isfinite(p[key]).all()]
    if bad or not (p["half_range"] > 0).all():
        raise ValueError(f"{path}: non-finite arrays {bad} or a non-positive half_range")
    return p, meta


def load_policy(path: str | Path):
    """A callable obs -> alpha (float64, like :meth:`DDPG.act`) from an export; checks the observation shape.

    One observation as an array of shape (obs_dim,) takes :func:`one_step_policy`'s path (a few
    microseconds); lists and batches (n, obs_dim) go through :func:`forward`.
    """
    p, meta = load_arrays(path)
    obs_dim = int(meta["obs_dim"])
    p = {key: np.ascontiguousarray(v) for key, v in p.items()}
    one, shape = one_step_policy(p), (obs_dim,)

    def policy(obs) -> np.ndarray:
        if getattr(obs, "shape", None) == shape:
            return one(obs)
        obs = np.asarray(obs, dtype=np.float32)
        if obs.shape[-1:] != (obs_dim,) or obs.ndim > 2:
            raise ValueError(f"observation must have shape ({obs_dim},) or (n, {obs_dim}), got {obs.shape}")
        return forward(p, obs).astype(np.float64)

    policy.meta = meta
    return policy


def one_step_policy(p: dict):
    """:func:`forward` (Eq. 4.10 after the min-max preprocessing) for one observation, in eight numpy calls.

    The normalisation is folded into layer 1 (W1' = W1 / half_range, b1' = b1 - W1' centre) and
    each bias into its matrix as a last column that meets a constant 1 in preallocated buffers, so
    a call is: copy obs in, then dot, relu, dot, relu, dot, tanh, scale. Agrees with
    :func:`forward` to float32 rounding (~1e-7). The buffers make it unsafe to share between
    threads; the returned array is new each call.
    """
    W1 = p["W1"].astype(np.float64) / p["half_range"]
    b1 = p["b1"] - W1 @ p["centre"]
    pairs = ((W1, b1), (p["W2"], p["b2"]), (p["W3"], p["b3"]))
    layers = [np.hstack((W, b[:, None])).astype(np.float32) for W, b in pairs]
    (n1, d), n2 = p["W1"].shape, p["W2"].shape[0]
    x, h1, h2 = np.ones(d + 1, np.float32), np.ones(n1 + 1, np.float32), np.ones(n2 + 1, np.float32)
    x_in, h1_out, h2_out = x[:d], h1[:n1], h2[:n2]  # the trailing 1 of each buffer stays 1
    z, scale = np.empty(layers[2].shape[0], np.float32), np.float32(p["action_scale"])
    dot, relu, tanh, multiply = np.dot, np.maximum, np.tanh, np.multiply

    def policy(obs) -> np.ndarray:
        x_in[...] = obs
        dot(layers[0], x, out=h1_out)
        relu(h1, 0.0, out=h1)
        dot(layers[1], h1, out=h2_out)
        relu(h2, 0.0, out=h2)
        dot(layers[2], h2, out=z)
        tanh(z, out=z)
        return multiply(z, scale, dtype=np.float64)

    return policy


def export_onnx(agent, path: str | Path) -> Path:
    """The actor with its normalisation as ONNX (obs -> alpha); needs the ``onnx`` package."""
    import importlib.util

    if importlib.util.find_spec("onnx") is None:
        raise ImportError("the onnx package is not installed: ONNX export skipped (pip install onnx)")
    import torch

    class Policy(torch.nn.Module):
        def __init__(self):
            super().__init__()
            self.actor = agent.actor

        def forward(self, obs):
            return self.actor(agent.normalize(obs))

    torch.onnx.export(
        Policy(),
        (torch.zeros(1, agent.obs_dim),),
        str(path),
        input_names=["obs"],
        output_names=["alpha"],
        dynamic_axes={"obs": {0: "batch"}, "alpha": {0: "batch"}},
    )
    return Path(path)


def _masks_folded(actor):
    import copy

    from .pruning import apply_masks

    actor = copy.deepcopy(actor)
    apply_masks(actor)  # pruned rows and biases become 0: relu(0) = 0 is the masked output
    return actor


# ---------------------------------------------------------------------- what deploying costs, and numpy alone
def deployment_costs(agent, path: str | Path) -> dict:
    """What deploying ``agent``'s actor costs: export it to ``path`` (.npz) and count from the file.

    Parameters (weights + biases at the ticket's own size, Eq. 4.11), FLOPs of one forward pass (2 per
    weight, as ``pruning.flops``), bytes of the float32 weights (M_parameters of Eq. 4.4 for the
    actor, 4 bytes each), bytes of the normalisation arrays, floats of activations held during a
    forward pass (n_1 + n_2 + d_a, Eq. 4.5a's activation part) and the file's size on disk.
    """
    path = export_actor(agent, path)
    p, meta = load_arrays(path)
    weights = [p[k] for k in ("W1", "b1", "W2", "b2", "W3", "b3")]
    return {
        "hidden": tuple(meta["hidden"]),
        "full_hidden": tuple(meta["full_hidden"]),
        "parameters": int(sum(w.size for w in weights)),
        "flops": int(2 * sum(p[k].size for k in ("W1", "W2", "W3"))),
        "weight_bytes": int(sum(w.nbytes for w in weights)),
        "normalisation_bytes": int(sum(p[k].nbytes for k in ("centre", "half_range", "action_scale"))),
        "activation_floats": int(p["b1"].size + p["b2"].size + p["b3"].size),
        "file_bytes": int(Path(path).stat().st_size),
        "path": Path(path),
    }


def standalone_script(npz_name: str = "policy.npz") -> str:
    """A policy program that needs Python and numpy only: this module's :func:`load_arrays` and :func:`forward`.

    Run as ``python policy.py '[x, y, x_dot, y_dot]'``: prints the action as JSON. The file carries
    the very source of :func:`load_arrays` (so the export is checked as :func:`load_policy` checks
    it) and of :func:`forward` (the observation normalisation and Eq. 4.10); the weights are in the
    .npz beside it.
    """
    import inspect

    return "\n".join(
        [
            '"""A Trikaya actor with numpy only: python policy.py \'[obs...]\' prints the action (Eq. 4.10)."""',
            "import json",
            "import sys",
            "from pathlib import Path",
            "",
            "import numpy as np",
            "",
            f"FORMAT = {FORMAT!r}",
            f"ARRAYS = {ARRAYS!r}",
            "",
            "",
            inspect.getsource(forward).rstrip(),
            "",
            "",
            inspect.getsource(load_arrays).rstrip(),
            "",
            "",
            "if __name__ == '__main__':",
            f"    p, meta = load_arrays(Path(__file__).with_name({npz_name!r}))",
            "    obs = np.array(json.loads(sys.argv[1]), dtype=np.float32)",
            "    print(json.dumps(forward(p, obs).tolist()))",
            "",
        ]
    )


def run_standalone(folder: str | Path, obs, blocked=("torch", "trikaya_lite")) -> np.ndarray:
    """Run ``folder/policy.py`` (from :func:`standalone_script`) in a fresh, isolated Python on ``obs``.

    The modules ``blocked`` are made unimportable in that process (``sys.modules[name] = None``), so
    the run fails if the policy needs anything but numpy. Returns the printed action.
    """
    import subprocess
    import sys

    folder = Path(folder)
    if not (folder / "policy.py").exists():
        raise ValueError(f"no policy.py in {folder}: write standalone_script() there first")
    code = (
        "import runpy, sys\n"
        + "".join(f"sys.modules[{name!r}] = None\n" for name in blocked)
        + f"sys.argv = ['policy.py', {json.dumps(np.asarray(obs, dtype=float).tolist())!r}]\n"
        + "runpy.run_path('policy.py', run_name='__main__')\n"
    )
    done = subprocess.run(
        [sys.executable, "-I", "-c", code], cwd=folder, capture_output=True, text=True, timeout=60, check=False
    )
    if done.returncode != 0:
        raise RuntimeError(f"policy.py failed in {folder}: {done.stderr.strip()[-800:]}")
    return np.array(json.loads(done.stdout), dtype=float)
