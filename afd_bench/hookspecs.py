"""Hook specifications: how plugins (built-in or third-party) add domains, selectors, solvers.

And suites, and teachers to domains (theirs or anyone's).

Plugin authors write::

    from afd_bench import hookimpl

    @hookimpl
    def afd_register_selectors(registry):
        registry.add(MySelector)

Each registered class carries a unique ``name`` attribute.
"""

from __future__ import annotations

import pluggy

PROJECT = "afd_bench"
hookspec = pluggy.HookspecMarker(PROJECT)
hookimpl = pluggy.HookimplMarker(PROJECT)


@hookspec
def afd_register_domains(registry):
    """Add domain classes (``gymnasium.Env`` subclasses of ``afd_bench.domains.Domain``)."""


@hookspec
def afd_register_selectors(registry):
    """Add feature-selector classes (scikit-learn ``SelectorMixin`` estimators)."""


@hookspec
def afd_register_solvers(registry):
    """Add solver classes (subclasses of ``afd_bench.solvers.Solver``)."""


@hookspec
def afd_register_suites(registry):
    """Add suites: ``registry.add(path_or_text, name=...)`` with a TOML suite definition.

    ``path_or_text`` is a ``pathlib.Path`` to a TOML file or the TOML text itself; ``name``
    is the suite's registry name (a suite has no ``name`` attribute to default to).
    """


@hookspec
def afd_register_teachers(registry):
    """Add teachers to domains: ``registry.add(domain, teachers)``.

    ``domain`` is a domain as spelled in run specs (``"frogger"``, ``"gym:FrozenLake-v1"``)
    or a shell-style pattern (``"gym:FrozenLake*"``); ``teachers`` a sequence of
    ``afd_bench.domains.Teacher`` or a callable ``teachers(env)`` returning one for the
    domain instance it is given.  They follow the domain's own ``teachers()``, so the
    domain can record demonstrations without a file.
    """
