"""The task studies of notebooks 06-08 under one name, as the notebooks import them.

The code lives in four modules by theme, because notebooks 06, 07 and 08 each use all of them on a
different task (a module per notebook would repeat the same code three times): :mod:`.returns` (returns,
constraint violations and the ticket's paired differences from logs: Figs. 5.2 and 5.4), :mod:`.resources`
(Tables 5.6-5.12, outcome tables), :mod:`.replays` (episodes side by side, two engines, constraint values
along an episode) and :mod:`.live_runs` (a live pipeline run). Import from there in new code; this module
re-exports their public names, and the analysis layer's ``box_stats``.
"""

from __future__ import annotations

from ..experiment.analysis import box_stats  # noqa: F401 - re-exported
from . import live_runs, replays, resources, returns
from .live_runs import *  # noqa: F403
from .replays import *  # noqa: F403
from .resources import *  # noqa: F403
from .returns import *  # noqa: F403

__all__ = sorted({"box_stats", *live_runs.__all__, *replays.__all__, *resources.__all__, *returns.__all__})
