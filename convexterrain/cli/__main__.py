"""``python -m convexterrain.cli``."""

from . import main

raise SystemExit(main())
