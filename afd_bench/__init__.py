"""afd_bench: Abstraction from Demonstration, made comparable.

Select the few state features a teacher's choices depend on, learn a policy in that small
abstract space, and compare it with imitating the teacher and with RL on the full state.
"""

from afd_bench.hookspecs import hookimpl
from afd_bench.plugins import get_domain, get_selector, get_solver, load_plugins

__version__ = "0.1.0"

__all__ = ["__version__", "hookimpl", "get_domain", "get_selector", "get_solver", "load_plugins"]
