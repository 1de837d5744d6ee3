"""The course layer: test mode, graders, widgets, the set-up check and the exercise builder.

* :mod:`.testing` — ``running_as_test()`` and ``budget(test=..., classroom=...)``.
* :mod:`.checks` — the graders the exercise notebooks call (``checks.check_...``).
* :mod:`.widgets` — pure functions behind the sliders, and ``interact`` over them.
* :mod:`.examples` — the ring MDP and the planar 3-link arm used by notebooks and checkers.
* :mod:`.setup_check` — versions, MuJoCo rendering backends, every task rendered.
* :mod:`.build`, :mod:`.grade` — ``python -m trikaya_lite.course build | grade | clean``.
"""

from .testing import TEST_MODE_VARIABLE, budget, running_as_test

__all__ = ["TEST_MODE_VARIABLE", "budget", "running_as_test"]
