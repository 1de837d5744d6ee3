"""The seam between the reference code and the fast paths: the reference imports nothing compiled, the fast
paths attach from outside (``trikaya_lite.fast``), and the default update is the fast one."""

import ast
import copy
import inspect
from pathlib import Path

import numpy as np
import pytest
import torch

import trikaya_lite
from trikaya_lite.agents import DDPG, DDPGConfig
from trikaya_lite.agents.sac import SAC, SACConfig
from trikaya_lite.fast import FastDDPG, accelerate

PACKAGE = Path(trikaya_lite.__file__).parent
REFERENCE = [
    *sorted((PACKAGE / "agents").glob("*.py")),
    *sorted((PACKAGE / "tasks").rglob("*.py")),
    PACKAGE / "atacom.py",
    PACKAGE / "constraints.py",
]


def imported_modules(path: Path) -> set[str]:
    """Every module a file imports, relative imports resolved against the package (at any depth of the file)."""
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = ".".join(parts[: len(parts) - node.level]) if node.level else ""
            module = ".".join(p for p in (base, node.module) if p)
            names.add(module)
            names.update(f"{module}.{alias.name}" for alias in node.names)
    return names


@pytest.mark.parametrize("path", REFERENCE, ids=lambda p: str(p.relative_to(PACKAGE)))
def test_the_reference_code_imports_neither_numba_nor_the_fast_paths(path):
    bad = sorted(
        name for name in imported_modules(path) if name == "numba" or name.startswith(("numba.", "trikaya_lite.fast"))
    )
    assert not bad, f"{path.relative_to(PACKAGE)} imports {bad}"


def test_ddpg_update_is_the_torch_update_alone():
    """Lecture 02 prints this source: the thesis' update, no dispatch to another implementation."""
    source = inspect.getsource(DDPG.update)
    assert "self.update_critic(" in source and "self.polyak_update()" in source
    assert "numpy" not in source and "backend" not in source


def agent_with_replay(backend: str, seed: int = 0) -> DDPG:
    config = DDPGConfig(hidden=(6, 5), warmup=64, batch_size=32, replay_capacity=400, update_backend=backend)
    agent = DDPG(3, 1, -np.ones(3), np.ones(3), config, seed=seed)
    rng = np.random.default_rng(seed)
    for _ in range(200):
        agent.store(rng.uniform(-1, 1, 3), rng.uniform(-1, 1, 1), float(rng.normal()), rng.uniform(-1, 1, 3), False)
    return agent


def test_a_hand_built_ddpg_runs_the_torch_update_until_accelerated():
    agent = agent_with_replay("auto")
    assert type(agent) is DDPG and DDPGConfig().update_backend == "auto"
    assert accelerate(agent) is agent and type(agent) is FastDDPG and agent.update_kernel == "compiled"


def test_accelerate_and_back_to_torch_keeps_the_adam_state():
    """numpy for 4 updates, then torch: the optimisers hold the 4 steps, and the agent goes on as a torch agent would
    that loaded the same state (the checkpoint format is one for all backends)."""
    agent = accelerate(agent_with_replay("torch"), "numpy")
    assert agent.config.update_backend == "numpy"  # recorded, so that checkpoints name the update that ran
    for _ in range(4):
        agent.update()
    state = copy.deepcopy(agent.state_dict())
    accelerate(agent, "torch")
    assert type(agent) is DDPG and agent.config.update_backend == "torch" and not hasattr(agent, "_numpy_update")
    assert float(agent.actor_optim.state_dict()["state"][0]["step"]) == 4.0
    twin = agent_with_replay("torch", seed=1)
    twin.load_state_dict(state)
    twin.replay.load_state_dict(agent.replay.state_dict())
    twin.set_rng_state(agent.rng_state())
    for _ in range(3):
        agent.update()
        twin.update()
    for a, b in zip(agent.actor.parameters(), twin.actor.parameters()):
        assert torch.equal(a, b)


def test_accelerate_refuses_what_has_no_fast_update():
    sac = SAC(3, 1, -np.ones(3), np.ones(3), SACConfig(hidden=(4, 4)))
    assert accelerate(sac) is sac
    with pytest.raises(ValueError, match="SAC has the torch update only.*'numpy'"):
        accelerate(sac, "numpy")
    with pytest.raises(ValueError, match=r"update_backend must be one of .*'jax'"):
        accelerate(agent_with_replay("torch"), "jax")
