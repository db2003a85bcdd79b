"""``python -m convexterrain``: the command line."""

from .cli import main

raise SystemExit(main())
