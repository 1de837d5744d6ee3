"""The fast paths, attached from outside: the reference code (:mod:`trikaya_lite.agents`,
:mod:`trikaya_lite.atacom`, :mod:`trikaya_lite.tasks`) imports nothing of this package.

* :func:`accelerate` (:mod:`.agents`): a DDPG on the numpy or the compiled update
  (:mod:`.numpy_update`, :mod:`.compiled_update`), equal to its torch update to ~1e-6 per update;
* :func:`make` (:mod:`.envs`): an env whose ATACOM step is compiled (:mod:`.atacom_kernel`); with
  ``step_kernel="compiled"`` the Circular Track's whole step, one call (:mod:`.circular_track_step`, not a default);
* :func:`make_vector` (:mod:`.vector`): K copies of an env on arrays, bit for bit K plain envs,
  their engines side by side where the task has no engine of its own for K copies (:mod:`.copies`).

The training harness (:mod:`trikaya_lite.experiment`) uses them; docs/equations.md lists each
equation with its reference function, its fast twin here and the test that holds them equal.
"""

from importlib import import_module

from .atacom_kernel import ATACOM_KERNELS, CompiledAtacom
from .envs import make
from .vector import VectorManifoldEnv, make_vector, supports_vector

__all__ = [
    "ATACOM_KERNELS",
    "AUTO_COMPILED_WIDTH",
    "CompiledAtacom",
    "FastDDPG",
    "UPDATE_BACKENDS",
    "VectorManifoldEnv",
    "accelerate",
    "check_update_backend",
    "make",
    "make_vector",
    "resolve_update_backend",
    "supports_vector",
]

_AGENTS = (
    "AUTO_COMPILED_WIDTH",
    "FastDDPG",
    "UPDATE_BACKENDS",
    "accelerate",
    "check_update_backend",
    "resolve_update_backend",
)


def __getattr__(name: str):
    """The agent side (:mod:`.agents`) on first use, so that ``import trikaya_lite`` does not import torch."""
    if name in _AGENTS:
        return getattr(import_module(".agents", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
