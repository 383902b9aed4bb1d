"""afd_bench: Abstraction from Demonstration, made comparable.

Select the few state features a teacher's choices depend on, learn a policy in that small
abstract space, and compare it with imitating the teacher and with RL on the full state.
"""

from typing import Any

from afd_bench.hookspecs import hookimpl
from afd_bench.plugins import get_domain, get_selector, get_solver, load_plugins
from afd_bench.version import __version__

#: the Python API (``afd_bench.api``), imported on first use: ``import afd_bench`` stays light
_API = ("run_grid", "load_results")


def __getattr__(name: str) -> Any:
    if name in _API:
        from afd_bench import api  # lazy: the whole stack; `import afd_bench` stays light

        return getattr(api, name)
    raise AttributeError(f"module 'afd_bench' has no attribute {name!r}")


__all__ = [
    "__version__",
    "hookimpl",
    "get_domain",
    "get_selector",
    "get_solver",
    "load_plugins",
    *_API,
]
