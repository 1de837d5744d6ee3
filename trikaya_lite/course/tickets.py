"""The views of the shipped sweeps of notebooks 09 and 10 under one name, as the notebooks import them.

The code lives in one module per view: :mod:`.sparsity_sweep` (the sparsity slider of notebook 09),
:mod:`.csm_toggle` (Section 5.7's CSM on vs off, the verdict on Hypothesis 1, bootstrap coverage and
practice 09's controlled comparison) and :mod:`.deployment` (notebook 10), with shared helpers in
:mod:`.sweeps`. Import from there in new code; this module re-exports their public names.
"""

from __future__ import annotations

from . import csm_toggle, deployment, sparsity_sweep, sweeps
from .csm_toggle import *  # noqa: F403
from .deployment import *  # noqa: F403
from .sparsity_sweep import *  # noqa: F403
from .sweeps import *  # noqa: F403

__all__ = sorted({*csm_toggle.__all__, *deployment.__all__, *sparsity_sweep.__all__, *sweeps.__all__})
