"""The course's envs with ATACOM's compiled step: :func:`make`, which ``trikaya_lite.make`` is."""

from __future__ import annotations

from ..tasks import TASKS, ManifoldEnv
from ..tasks import make as make_reference
from .atacom_kernel import controller_class
from .violations import step_violations

__all__ = ["STEP_KERNELS", "make"]

STEP_KERNELS = ("reference", "compiled")  # ManifoldEnv.step, or the Circular Track's step as one compiled call


def make(
    task: str,
    backend: str = "pymunk",
    csm: bool = True,
    seed: int | None = None,
    render_mode: str | None = None,
    basis: str = "svd",
    slack: str = "canonical",
    atacom_kernel: str = "compiled",
    atacom_rate: str = "control",
    step_kernel: str = "reference",
    **config,
) -> ManifoldEnv:
    """:func:`trikaya_lite.tasks.make` with ATACOM's step on ``atacom_kernel``: ``make("circular_track")``.

    'compiled' (the default): :class:`~trikaya_lite.fast.atacom_kernel.CompiledAtacom`, lines 7-10 of
    Algorithm 2.1 as one compiled call; 'numpy': :class:`~trikaya_lite.atacom.Atacom`'s numpy calls. The
    two agree to rounding (tests/test_atacom_kernel.py). The step's violations are compiled too
    (:mod:`.violations`, equal bit for bit). Every other argument is ``tasks.make``'s.

    ``step_kernel='compiled'``: the Circular Track's whole control step (ATACOM, the engine, the rules) as one
    compiled call (:class:`~trikaya_lite.fast.circular_track_step.CompiledCircularTrackEnv`), equal to the
    default env bit for bit; CSM on pymunk only, not a default (no committed run used it).
    """
    if step_kernel not in STEP_KERNELS:
        raise ValueError(f"step_kernel must be one of {STEP_KERNELS}, got {step_kernel!r}")
    env_class = ManifoldEnv
    if step_kernel == "compiled":
        from .circular_track_step import CompiledCircularTrackEnv  # it refuses the settings it lacks

        if task in TASKS and task != "circular_track":
            raise ValueError(f"step_kernel='compiled' is the Circular Track's only, got task={task!r}")
        env_class = CompiledCircularTrackEnv
    return make_reference(
        task,
        backend=backend,
        csm=csm,
        seed=seed,
        render_mode=render_mode,
        basis=basis,
        slack=slack,
        controller_class=controller_class(atacom_kernel),
        atacom_rate=atacom_rate,
        violations=step_violations,
        env_class=env_class,
        **config,
    )
