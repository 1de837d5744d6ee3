"""score.py with the hockey tasks' reference observation (observe_memory off), for runs trained on it.

python benchmarks/learning_hockey_iiwa/score_without_memory.py planar_defend runs/def_base/seed_1 ...
"""

import runpy
from pathlib import Path

from trikaya_lite.tasks.iiwa_hit import IiwaHit
from trikaya_lite.tasks.planar_hockey import PlanarDefend, PlanarHit, PlanarHockey

for cls in (PlanarHockey, PlanarDefend, PlanarHit, IiwaHit):
    cls.OBSERVE_MEMORY = False
runpy.run_path(str(Path(__file__).with_name("score.py")), run_name="__main__")
