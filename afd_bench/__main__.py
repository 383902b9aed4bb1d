"""``python -m afd_bench`` runs the command-line interface."""

from afd_bench.cli import main

raise SystemExit(main())
