"""``python -m afd_bench`` runs the command-line interface."""

from afd_bench.cli import main

if __name__ == "__main__":
    raise SystemExit(main())
