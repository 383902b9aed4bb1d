"""Built-in suites (TOML files in this folder), registered like any plugin's."""

from __future__ import annotations

from pathlib import Path

from afd_bench.hookspecs import hookimpl

HERE = Path(__file__).resolve().parent


@hookimpl
def afd_register_suites(registry):
    for path in sorted(HERE.glob("*.toml")):
        registry.add(path, name=path.stem)
