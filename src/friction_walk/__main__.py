"""``python -m friction_walk``: the command line (see friction_walk.cli)."""

from friction_walk.cli import main

raise SystemExit(main())
