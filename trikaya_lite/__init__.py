"""trikaya_lite: the helper package of the Trikaya course.

Three bodies as in the thesis: the constraint manifold (:mod:`.constraints`, :mod:`.atacom`),
off-policy RL (:mod:`.agents`) and lottery tickets (:mod:`.pruning`), plus the tasks they act on
(:mod:`.tasks`), metrics and experiments, and the course layer. The fast paths (:mod:`.fast`) attach
to the reference code from outside; :func:`make` is :func:`trikaya_lite.fast.make` (ATACOM's step compiled).
"""

from .atacom import Atacom
from .constraints import ConstraintSet
from .fast import make

__version__ = "0.1.0"
__all__ = ["Atacom", "ConstraintSet", "make", "__version__"]
