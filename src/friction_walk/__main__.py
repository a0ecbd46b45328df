"""``python -m friction_walk``: the command line (see friction_walk.cli)."""

from friction_walk.cli import main

if __name__ == "__main__":  # not when a spawned worker process (build-oracle) imports this module
    raise SystemExit(main())
