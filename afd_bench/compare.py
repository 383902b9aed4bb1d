"""Run a grid of runs into a results store, with an executor; resume; progress; Ctrl-C.

``compare(specs, store)`` skips the runs already stored with status ``ok`` under their
current identity (``plan``: failed, timed-out and stale runs are tried again), runs the
others and commits each result from this, the coordinating, process as soon as it
finishes.  Executors:

- in-process (``jobs=1``): progress reports each run's episodes;
- local processes (``jobs=N``): a ``ProcessPoolExecutor`` with the ``spawn`` start method;
  workers ignore Ctrl-C, so only the coordinator handles it;
- Dask distributed (``dask="tcp://scheduler:8786"`` or a ``distributed.Client``): workers
  need afd_bench and the same plugins installed.

A run's numbers depend only on its spec (``afd_bench.experiment``), so every executor gives
the same results.  On Ctrl-C the finished runs stay in the store, the workers are stopped and
``CompareInterrupted`` (exit code 130) says how to resume.

Progress events are dicts passed to ``progress`` (``afd_bench.progress.ProgressPrinter``
shows them); events and keys may be added, so ignore the ones you do not know:

- ``{"event": "start", "total", "todo", "skipped"}``: once, before the first run;
- ``{"event": "run_start", "spec", "in_flight"}``: a run was handed to a worker (for local
  processes, seen at the next poll; for Dask, approximated from the tasks the scheduler sent
  to each worker, up to its threads); ``in_flight`` lists the runs started and not finished;
- ``{"event": "episodes", "spec", "episodes", "budget", "steps", "metric"}``: in-process only;
- ``{"event": "tick", "in_flight", "elapsed", "workers"}``: about every ``executors.TICK_SECONDS``
  (1 s) while runs are in flight, also between finished runs (in-process: between episodes);
  ``elapsed`` is seconds since the executor started, ``workers`` the number of runs it can
  run at once (0 when a Dask scheduler does not say);
- ``{"event": "run_done", "result", "done", "todo", "skipped", "total"}``: a run finished
  and was stored; every ``run_done`` follows the run's ``run_start``;
- ``{"event": "interrupted", "saved", "total", "in_flight"}``: Ctrl-C, just before
  ``CompareInterrupted`` (whose message names the runs that were in flight) is raised.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from afd_bench.errors import AfdBenchError, InputError
from afd_bench.executors import WorkersDied, run_dask, run_processes, run_serial
from afd_bench.grid import expand
from afd_bench.provenance import Identities
from afd_bench.records import RunResult, RunSpec
from afd_bench.store import Store
from afd_bench.suites import Suite, load_suite

__all__ = [
    "CompareInterrupted",
    "CompareSummary",
    "WorkersDied",
    "compare",
    "expand",
    "load_suite",
    "Suite",
]

Progress = Callable[[dict[str, Any]], None]


@dataclass
class CompareSummary:
    """What a ``compare`` call did: grid size, runs skipped and run, final status counts."""

    total: int
    skipped: int
    ran: int
    counts: dict[str, int]
    failures: list[tuple[RunSpec, str, str]] = field(default_factory=list)
    store_path: Path | None = None
    stale: int = 0
    report_path: Path | None = None

    @property
    def ok(self) -> bool:
        """Whether every run of the grid is stored with status ``ok``."""
        return self.counts.get("ok", 0) == self.total

    @property
    def exit_code(self) -> int:
        return 0 if self.ok else 1

    def lines(self) -> list[str]:
        """A human-readable summary: counts, then one line per failed or timed-out run."""
        counts = ", ".join(
            f"{self.counts.get(s, 0)} {s}"
            for s in ("ok", "failed", "timeout")
            if self.counts.get(s, 0) or s == "ok"
        )
        stale = f", {self.stale} of them stale results recomputed" if self.stale else ""
        out = [
            f"{self.total} runs: {counts} ({self.ran} run now{stale}, {self.skipped} already done)"
        ]
        for spec, status, error in self.failures:
            out.append(f"  {status}: {describe(spec)} (run {spec.run_id}): {error}")
        return out


class CompareInterrupted(AfdBenchError):
    """Ctrl-C during ``compare``: finished runs are saved; running the same again resumes.

    ``in_flight`` lists the runs that were running and were stopped (not saved).
    """

    exit_code = 130
    #: at most this many runs in flight are named in the message
    NAMED = 10

    def __init__(self, saved: int, total: int, in_flight: Sequence[RunSpec] = ()):
        self.saved, self.total = saved, total
        self.in_flight = list(in_flight)
        message = f"interrupted; {saved} runs saved; run the same command again to resume"
        n = len(self.in_flight)
        if n:
            names = ", ".join(describe(s) for s in self.in_flight[: self.NAMED])
            if n > self.NAMED:
                names += f" and {n - self.NAMED} more"
            message += (
                f"; {n} run{' in flight was' if n == 1 else 's in flight were'} stopped: {names}"
            )
        super().__init__(message)


def describe(spec: RunSpec) -> str:
    """A one-line name for a run: experiment, method label, demo set, seed."""
    return (
        f"{spec.experiment or spec.domain} / {spec.label or spec.method} / "
        f"demos {spec.demos} / seed {spec.seed}"
    )


def compare(
    specs: Sequence[RunSpec],
    store: Store | str | Path,
    *,
    jobs: int = 1,
    dask: Any = None,
    progress: Progress | None = None,
) -> CompareSummary:
    """Run the runs of ``specs`` not yet stored as ``ok``, committing each as it finishes.

    Args:
        specs: the grid (e.g. from ``expand``); duplicates (same run id) run once.
        store: a ``Store`` or an output folder.
        jobs: 1 runs in this process; N > 1 uses N local worker processes.
        dask: a Dask scheduler address (``"tcp://host:8786"``) or a ``distributed.Client``;
            overrides ``jobs``.
        progress: called with progress events (see the module docstring).

    Returns:
        The summary; ``summary.exit_code`` is 1 when a run failed or timed out.

    Raises:
        CompareInterrupted: on Ctrl-C, after the pool is shut down.
    """
    if jobs < 1:
        raise InputError(f"jobs must be at least 1, got {jobs}")
    db = store if isinstance(store, Store) else Store(store)
    try:
        return _compare(list({s.run_id: s for s in specs}.values()), db, jobs, dask, progress)
    finally:
        if db is not store:
            db.close()


def _compare(
    specs: list[RunSpec], store: Store, jobs: int, dask: Any, progress: Progress | None
) -> CompareSummary:
    emit = progress or (lambda event: None)
    todo, stale = plan(specs, store)
    skipped = len(specs) - len(todo)
    emit(
        {
            "event": "start",
            "total": len(specs),
            "todo": len(todo),
            "skipped": skipped,
            "stale": stale,
        }
    )
    done = 0
    results: Iterator[tuple[RunResult, str, str]] = iter(())
    try:
        if not todo:
            pass
        elif dask is not None:
            results = run_dask(todo, dask, emit)
        elif jobs > 1 and len(todo) > 1:
            results = run_processes(todo, min(jobs, len(todo)), emit)
        else:
            results = run_serial(todo, emit)
        for result, started, ended in results:
            store.put(result, started, ended)
            done += 1
            emit(
                {
                    "event": "run_done",
                    "result": result,
                    "done": done,
                    "todo": len(todo),
                    "skipped": skipped,
                    "total": len(specs),
                }
            )
    except KeyboardInterrupt:
        statuses = store.statuses()
        saved = sum(1 for s in specs if s.run_id in statuses)
        stopped = list(getattr(results, "in_flight", ()))
        # Lets a live progress display stop before the message; a second Ctrl-C or a failing
        # callback here must not hide CompareInterrupted.
        with contextlib.suppress(Exception, KeyboardInterrupt):
            emit(
                {"event": "interrupted", "saved": saved, "total": len(specs), "in_flight": stopped}
            )
        raise CompareInterrupted(saved, len(specs), stopped) from None
    finally:
        close = getattr(results, "close", None)
        if close is not None:
            close()  # stops the workers when the loop did not run to the end
    return _summary(specs, store, skipped, done, stale)


def plan(specs: Sequence[RunSpec], store: Store) -> tuple[list[RunSpec], int]:
    """The runs still to do, and how many of them are stale.

    A run is done when it is stored ``ok`` under its current identity
    (``afd_bench.provenance``); one stored ``ok`` under another identity -- its demos file,
    a default, a plugin's version or a domain's data version changed -- is stale and is
    recomputed (the store keeps the old row among the superseded ones).
    """
    stored = store.identities()
    ids = Identities()
    todo, stale = [], 0
    for spec in specs:
        status, identity = stored.get(spec.run_id, (None, None))
        if status == "ok" and identity == ids.of(spec):
            continue
        stale += status == "ok"
        todo.append(spec)
    return todo, stale


def _summary(
    specs: list[RunSpec], store: Store, skipped: int, ran: int, stale: int = 0
) -> CompareSummary:
    statuses = store.statuses()
    counts: dict[str, int] = {}
    failures = []
    for spec in specs:
        status = statuses.get(spec.run_id, "missing")
        counts[status] = counts.get(status, 0) + 1
        if status != "ok":
            stored = store.get(spec.run_id)
            error = (stored.error or "") if stored is not None else "not stored"
            failures.append((spec, status, error.strip().splitlines()[0] if error else ""))
    return CompareSummary(
        total=len(specs),
        skipped=skipped,
        ran=ran,
        counts=counts,
        failures=failures,
        store_path=store.path,
        stale=stale,
    )
