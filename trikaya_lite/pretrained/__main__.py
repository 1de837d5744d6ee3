"""``python -m trikaya_lite.pretrained MAIN_SWEEP [--sparsity SWEEP]``: rebuild the shipped data."""

from .build import main

raise SystemExit(main())
