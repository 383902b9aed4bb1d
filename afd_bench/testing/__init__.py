"""Contract checks for plugin authors: one per plugin kind, one for a domain's kernel.

The checks are ``check_domain``, ``check_kernel``, ``check_selector`` and ``check_solver``.

afd_bench runs these same checks on its built-in plugins, so a third-party domain, selector
or solver that passes them plugs into ``afd-bench compare`` like a built-in one::

    from afd_bench.testing import check_selector

    def test_my_selector():
        check_selector(MySelector)

Each check raises ``ContractViolation`` (an ``AssertionError``, so pytest reports it as a
failed assertion) whose message names the plugin and the broken rule.

The package also ships the fixtures the checks use: ``CorridorMDP``, a tiny deterministic
domain with a known optimal return, and ``synthetic_selection_data``, discrete
demonstrations whose action depends on exactly two known features.  One module a checker:
``domain``, ``kernel`` (a domain's compiled kernel against its ``Env``), ``selector``,
``solver``; the fixtures are in ``fixtures``.
"""

from __future__ import annotations

from afd_bench.testing.contract import ContractViolation
from afd_bench.testing.domain import check_domain
from afd_bench.testing.fixtures import (
    CorridorMDP,
    CorridorTeacher,
    corridor_task,
    synthetic_selection_data,
)
from afd_bench.testing.kernel import check_kernel
from afd_bench.testing.selector import check_selector
from afd_bench.testing.solver import check_solver

__all__ = [
    "ContractViolation",
    "CorridorMDP",
    "CorridorTeacher",
    "check_domain",
    "check_kernel",
    "check_selector",
    "check_solver",
    "corridor_task",
    "synthetic_selection_data",
]
