"""Drawing a page's figures: here, one by one, or in forked workers when there are many.

Figures are most of the HTML report's time (matplotlib spends it laying out and measuring
text), and a paper-sized grid has a few dozen.  Each is its own ``Figure`` with SVG ids
seeded by its key, so the page collects them as :class:`FigureJob` and :func:`draw_all`
draws them together: in a pool of worker processes when cores are idle, else in this
process.  The SVG of a figure does not depend on which process drew it.

The workers are forked, so they start in milliseconds with matplotlib already imported.  The
pool is used only where that is safe and pays: on Linux (fork is not safe on macOS), no
other Python thread runs here (a forked child could inherit a lock another thread held),
there are at least :data:`MIN_PARALLEL` figures, and at least one core beyond this process's
is idle (load average).  If the pool cannot start or a worker dies, the figures are drawn
here instead; an error raised while drawing a figure is raised as it would be here.
"""

from __future__ import annotations

import gc
import multiprocessing
import os
import sys
import threading
import warnings
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from typing import Any

import afd_bench.reports.plots as plots

__all__ = ["FigureJob", "MIN_PARALLEL", "MAX_WORKERS", "draw", "draw_all", "workers_for"]

#: fewer figures than this are drawn in this process (a pool would not pay for itself)
MIN_PARALLEL = 4
#: at most this many worker processes
MAX_WORKERS = 4


@dataclass(frozen=True)
class FigureJob:
    """One figure of the page: ``plots.axes_svg(plot, key, size, **kwargs)``."""

    plot: Callable[..., Any]
    key: str
    size: tuple[float, float] = (6.0, 3.6)
    kwargs: Mapping[str, Any] = field(default_factory=dict)


def draw(job: FigureJob) -> str:
    """The inline SVG of one figure."""
    return plots.axes_svg(job.plot, job.key, job.size, **job.kwargs)


def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def _spare_cores() -> float:
    """Cores not busy on average over the last minute (all of them if unknown)."""
    cores = _cores()
    try:
        return cores - os.getloadavg()[0]
    except (AttributeError, OSError):
        return float(cores)


def workers_for(n_jobs: int) -> int:
    """How many worker processes to draw ``n_jobs`` figures with (0: draw them here).

    Workers only pay where cores are idle: on a machine already busy they add start-up and
    contention (more CPU in all) and take no wall time off.
    """
    if n_jobs < MIN_PARALLEL or threading.active_count() > 1:
        return 0
    if not sys.platform.startswith("linux"):  # macOS's system libraries do not survive fork
        return 0
    workers = min(int(_spare_cores()) + 1, _cores(), MAX_WORKERS, n_jobs)
    return workers if workers >= 2 else 0


def draw_all(jobs: Sequence[FigureJob]) -> list[str]:
    """The SVG of every job, in order (see the module's docstring for where they are drawn)."""
    jobs = list(jobs)
    workers = workers_for(len(jobs))
    if workers:
        try:
            return _in_pool(jobs, workers)
        except (OSError, BrokenProcessPool):
            pass  # no pool (process limit, memory) or a worker died: draw them here
    return [draw(job) for job in jobs]


def _in_pool(jobs: Sequence[FigureJob], workers: int) -> list[str]:
    pool = ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("fork"))
    try:
        with warnings.catch_warnings():
            # Python 3.12+ warns about fork() whenever the OS reports several threads (numpy's
            # BLAS pool counts); no other Python thread runs here (checked by workers_for)
            warnings.simplefilter("ignore", DeprecationWarning)
            # Objects the workers inherit stay out of their garbage collections, which would
            # otherwise touch, and so copy, most of the inherited memory (gc.freeze's purpose)
            gc.freeze()
            try:
                futures = [pool.submit(draw, jobs[0])]  # the first submit forks every worker
            finally:
                gc.unfreeze()
        futures += [pool.submit(draw, job) for job in jobs[1:]]
        return [f.result() for f in futures]
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
