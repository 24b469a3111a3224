"""``python -m lagpair``: the command line (see :mod:`lagpair.cli`)."""
from .cli import main

raise SystemExit(main())
