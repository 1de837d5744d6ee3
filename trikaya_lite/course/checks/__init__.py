"""Graders of the exercise notebooks: ``from trikaya_lite.course import checks; checks.check_x(f)``.

The framework (the ``checker`` decorator, calling the student's function, comparing, messages and
hints, ``last_failure``, the torch helpers) is :mod:`.framework`; the graders of each practice
notebook live in a module of their own, named for what they grade (as Tedrake's *manipulation*
keeps ``exercises/<chapter>/test_*.py``):

========================================  ==============================================================
module                                    practice notebook
========================================  ==============================================================
:mod:`.nb01_returns_bellman`              01: discounted returns, a Bellman backup, the horizon
:mod:`.nb02_ddpg`                         02: the Bellman target, the soft update, the actor loss
:mod:`.nb03_constraint_manifolds`         03: Jacobians and curvature terms of constraints
:mod:`.nb04_atacom`                       04: J_c, the null space, the tangent acceleration, the slack
:mod:`.nb05_pruning`                      05: IMP fraction, row scores, masks, slicing a ticket
:mod:`.nb06_circular_track_study`         06: speed-up, parameter reduction, reading a box plot
:mod:`.nb07_planar_hit_defend`            07: the before-the-hit reward, hit detection, a scripted alpha
:mod:`.nb08_iiwa_hit`                     08: the iiwa14's rod tip, the on-table J_f and b_f (CasADi)
:mod:`.nb09_controlled_comparison`        09: a controlled comparison, its bootstrap CI, the t test's power
:mod:`.nb10_deployment`                   10: an exported actor's numpy forward pass, FLOPs, memory
========================================  ==============================================================

Every checker registers itself in ``CHECKERS`` (by function name, with its ``title``) when its
module is imported; this package imports them all, so ``checks.check_x`` and ``checks.CHECKERS``
name every grader. ``grade`` executes a fresh copy of this package per graded cell
(:func:`trikaya_lite.course._grade_kernel.fresh_checks`), so the imports below are relative.
"""

from __future__ import annotations

from . import (
    nb01_returns_bellman,
    nb02_ddpg,
    nb03_constraint_manifolds,
    nb04_atacom,
    nb05_pruning,
    nb06_circular_track_study,
    nb07_planar_hit_defend,
    nb08_iiwa_hit,
    nb09_controlled_comparison,
    nb10_deployment,
)
from .framework import CHECKERS, checker, last_failure
from .nb01_returns_bellman import *  # noqa: F401,F403
from .nb02_ddpg import *  # noqa: F401,F403
from .nb03_constraint_manifolds import *  # noqa: F401,F403
from .nb04_atacom import *  # noqa: F401,F403
from .nb05_pruning import *  # noqa: F401,F403
from .nb06_circular_track_study import *  # noqa: F401,F403
from .nb07_planar_hit_defend import *  # noqa: F401,F403
from .nb08_iiwa_hit import *  # noqa: F401,F403
from .nb09_controlled_comparison import *  # noqa: F401,F403
from .nb10_deployment import *  # noqa: F401,F403

_MODULES = (
    nb01_returns_bellman,
    nb02_ddpg,
    nb03_constraint_manifolds,
    nb04_atacom,
    nb05_pruning,
    nb06_circular_track_study,
    nb07_planar_hit_defend,
    nb08_iiwa_hit,
    nb09_controlled_comparison,
    nb10_deployment,
)
__all__ = ["CHECKERS", "checker", "last_failure"] + [name for module in _MODULES for name in module.__all__]
