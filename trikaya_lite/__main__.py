"""``python -m trikaya_lite train ...``: see :mod:`trikaya_lite.cli`."""

import sys

from .cli import main

sys.exit(main())
