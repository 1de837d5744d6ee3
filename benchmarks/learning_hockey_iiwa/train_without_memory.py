"""`python -m trikaya_lite train ...` with the hockey tasks' reference observation (observe_memory off).

python benchmarks/learning_hockey_iiwa/train_without_memory.py train --task iiwa_hit --preset classroom ...
"""

import sys

from trikaya_lite.cli import main
from trikaya_lite.tasks.planar_hockey import PlanarHockey, PlanarDefend, PlanarHit
from trikaya_lite.tasks.iiwa_hit import IiwaHit

for cls in (PlanarHockey, PlanarDefend, PlanarHit, IiwaHit):
    cls.OBSERVE_MEMORY = False
sys.exit(main(sys.argv[1:]))
