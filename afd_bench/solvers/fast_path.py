"""When the tabular solvers take the compiled path, and which path a run took.

Where a run's domain offers a kernel (``Domain.kernel()``, ``afd_bench.domains.kernel``) and
the solver's ``kernel`` parameter is on (the default), ``mc`` (and ``mc-prior``),
``q-learning`` and ``sarsa-lambda`` train and evaluate in compiled code
(``solvers.compiled_run``); otherwise through the Gymnasium ``Env``, the reference and the
path of every domain without a kernel.
Every run's ``info["path"]`` says which ran: ``"compiled"`` or ``"gymnasium"``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from afd_bench.solvers.base import Task

if TYPE_CHECKING:
    from afd_bench.solvers.compiled_run import CompiledRun


def compiled_run(task: Task, enabled: bool, init: float = 0.0) -> CompiledRun | None:
    """A compiled run for ``task`` when ``enabled`` and its domain offers a kernel, else None."""
    if not enabled:
        return None
    env = task.domain_factory()
    kernel = env.kernel()
    if kernel is None:
        return None
    # lazy: loading the compiled solvers takes a moment; only runs on a kernel need them
    from afd_bench.solvers.compiled_run import CompiledRun

    return CompiledRun(task, env, kernel, init)
