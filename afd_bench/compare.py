"""Run a grid of runs into a results store, with an executor; resume; progress; Ctrl-C.

``compare(specs, store)`` skips the runs already stored with status ``ok`` (failed and
timed-out runs are tried again), runs the others and commits each result from this, the
coordinating, process as soon as it finishes.  Executors:

- in-process (``jobs=1``): progress reports each run's episodes;
- local processes (``jobs=N``): a ``ProcessPoolExecutor`` with the ``spawn`` start method;
  workers ignore Ctrl-C, so only the coordinator handles it;
- Dask distributed (``dask="tcp://scheduler:8786"`` or a ``distributed.Client``): workers
  need afd_bench and the same plugins installed.

A run's numbers depend only on its spec (``afd_bench.experiment``), so every executor gives
the same results.  On Ctrl-C the finished runs stay in the store, the workers are stopped and
``CompareInterrupted`` (exit code 130) says how to resume.

Progress events are dicts passed to ``progress``: ``{"event": "start", "total", "todo",
"skipped"}``, ``{"event": "run_start", "spec"}`` and ``{"event": "episodes", "spec",
"episodes", "budget", "steps", "metric"}`` (in-process only), and ``{"event": "run_done",
"result", "done", "todo", "skipped", "total"}``.
"""

from __future__ import annotations

import contextlib
import importlib
import os
import signal
import traceback
import uuid
import warnings
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from afd_bench.errors import AfdBenchError, InputError
from afd_bench.experiment import RunResult, RunSpec, provenance, run
from afd_bench.plugins import DISABLE_ENV, PluginLoadWarning, extra_plugins, load_plugins
from afd_bench.store import Store, now
from afd_bench.suites import Suite, expand, load_suite

__all__ = ["CompareInterrupted", "CompareSummary", "WorkersDied", "compare", "expand",
           "load_suite", "Suite"]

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

    @property
    def ok(self) -> bool:
        """Whether every run of the grid is stored with status ``ok``."""
        return self.counts.get("ok", 0) == self.total

    @property
    def exit_code(self) -> int:
        return 0 if self.ok else 1

    def lines(self) -> list[str]:
        """A human-readable summary: counts, then one line per failed or timed-out run."""
        counts = ", ".join(f"{self.counts.get(s, 0)} {s}" for s in ("ok", "failed", "timeout")
                           if self.counts.get(s, 0) or s == "ok")
        out = [f"{self.total} runs: {counts} ({self.ran} run now, {self.skipped} already done)"]
        for spec, status, error in self.failures:
            out.append(f"  {status}: {describe(spec)} (run {spec.run_id}): {error}")
        return out


class CompareInterrupted(AfdBenchError):
    """Ctrl-C during ``compare``: finished runs are saved; running the same again resumes."""

    exit_code = 130

    def __init__(self, saved: int, total: int):
        self.saved, self.total = saved, total
        super().__init__(f"interrupted; {saved} runs saved; "
                         "run the same command again to resume")


class WorkersDied(AfdBenchError):
    """A worker process died (killed, out of memory, could not start): the pool is gone."""


def describe(spec: RunSpec) -> str:
    """A one-line name for a run: experiment, method label, demo set, seed."""
    return (f"{spec.experiment or spec.domain} / {spec.label or spec.method} / "
            f"demos {spec.demos} / seed {spec.seed}")


def compare(specs: Sequence[RunSpec], store: Store | str | Path, *, jobs: int = 1,
            dask: Any = None, progress: Progress | None = None) -> CompareSummary:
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


def _compare(specs: list[RunSpec], store: Store, jobs: int, dask: Any,
             progress: Progress | None) -> CompareSummary:
    emit = progress or (lambda event: None)
    finished = store.finished_ids()
    todo = [s for s in specs if s.run_id not in finished]
    skipped = len(specs) - len(todo)
    emit({"event": "start", "total": len(specs), "todo": len(todo), "skipped": skipped})
    done = 0
    results: Iterator[tuple[RunResult, str, str]] = iter(())
    try:
        if not todo:
            pass
        elif dask is not None:
            results = _run_dask(todo, dask)
        elif jobs > 1 and len(todo) > 1:
            results = _run_processes(todo, min(jobs, len(todo)))
        else:
            results = _run_serial(todo, emit)
        for result, started, ended in results:
            store.put(result, started, ended)
            done += 1
            emit({"event": "run_done", "result": result, "done": done, "todo": len(todo),
                  "skipped": skipped, "total": len(specs)})
    except KeyboardInterrupt:
        statuses = store.statuses()
        saved = sum(1 for s in specs if s.run_id in statuses)
        raise CompareInterrupted(saved, len(specs)) from None
    finally:
        close = getattr(results, "close", None)
        if close is not None:
            close()  # stops the workers when the loop did not run to the end
    return _summary(specs, store, skipped, done)


def _summary(specs: list[RunSpec], store: Store, skipped: int, ran: int) -> CompareSummary:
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
    return CompareSummary(total=len(specs), skipped=skipped, ran=ran, counts=counts,
                          failures=failures, store_path=store.path)


# -- executors --------------------------------------------------------------------------------
def _run_serial(todo: list[RunSpec], emit: Progress) -> Iterator[tuple[RunResult, str, str]]:
    for spec in todo:
        emit({"event": "run_start", "spec": spec})

        def on_episodes(info: dict[str, Any], spec: RunSpec = spec) -> None:
            emit({"event": "episodes", "spec": spec, **info})

        started = now()
        result = run(spec, on_episodes)
        yield result, started, now()


def run_in_worker(spec: RunSpec, extra: tuple[str, ...] = ()) -> tuple[RunResult, str, str]:
    """Run one spec in a worker (process pool or Dask); plugins are loaded on first use.

    ``extra`` names plugin modules registered in the coordinator with
    ``load_plugins(extra=...)``; the worker imports and registers the same.
    """
    _ensure_plugins(extra)
    started = now()
    return run(spec), started, now()


def _ensure_plugins(extra: tuple[str, ...]) -> None:
    current = tuple(getattr(m, "__name__", "") for m in extra_plugins())
    if current != tuple(extra):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", PluginLoadWarning)
            load_plugins(extra=[importlib.import_module(n) for n in extra])


def _init_worker(extra: tuple[str, ...], disable: str | None) -> None:
    """Process-pool initializer: ignore Ctrl-C (the coordinator handles it), load plugins."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if disable is not None:
        os.environ[DISABLE_ENV] = disable
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PluginLoadWarning)
        load_plugins(refresh=True, extra=[importlib.import_module(n) for n in extra])


def _extra_names() -> tuple[str, ...]:
    """Module names of the extra plugins, which worker processes import again."""
    names = []
    for module in extra_plugins():
        name = getattr(module, "__name__", None)
        if not isinstance(name, str) or getattr(module, "__spec__", None) is None:
            raise AfdBenchError(f"the extra plugin {module!r} is not an importable module, so "
                                "worker processes cannot load it; run with jobs=1")
        names.append(name)
    return tuple(names)


def _crashed(spec: RunSpec, exc: BaseException) -> RunResult:
    """A run whose worker died or could not return it: stored as failed."""
    tb = "".join(traceback.format_exception(exc))
    return RunResult(spec=spec, status="failed",
                     error=f"the worker running it failed: {type(exc).__name__}: {exc}\n\n{tb}",
                     provenance=provenance(spec))


@contextlib.contextmanager
def _sigint_ignored() -> Iterator[None]:
    """Ignore SIGINT in this block (main thread only), so processes started in it do too."""
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def _run_processes(todo: list[RunSpec], jobs: int) -> Iterator[tuple[RunResult, str, str]]:
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed
    from concurrent.futures.process import BrokenProcessPool

    pool = ProcessPoolExecutor(max_workers=jobs, mp_context=multiprocessing.get_context("spawn"),
                               initializer=_init_worker,
                               initargs=(_extra_names(), os.environ.get(DISABLE_ENV)))
    clean = False
    try:
        with _sigint_ignored():  # workers start with Ctrl-C ignored (inherited)
            futures = {pool.submit(run_in_worker, spec, _extra_names()): spec for spec in todo}
        for fut in as_completed(futures):
            try:
                out = fut.result()
            except BrokenProcessPool as exc:
                # Which run killed its worker is unknown, and the others did not fail: keep
                # what finished and let a rerun retry the rest.
                raise WorkersDied(f"a worker process died ({exc}); finished runs are saved; "
                                  "run the same command again to resume") from exc
            except Exception as exc:
                out = (_crashed(futures[fut], exc), now(), now())
            yield out
        clean = True
    finally:
        if clean:
            pool.shutdown(wait=True)
        else:
            # Interrupted (or the consumer stopped): stop the workers now instead of waiting
            # for their runs; ProcessPoolExecutor has no public way to do that before 3.14.
            processes = list(getattr(pool, "_processes", {}).values())
            pool.shutdown(wait=False, cancel_futures=True)
            for proc in processes:
                proc.terminate()
            for proc in processes:
                proc.join(timeout=5)


def _run_dask(todo: list[RunSpec], dask: Any) -> Iterator[tuple[RunResult, str, str]]:
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise InputError("the Dask executor needs the 'distributed' package: "
                         "pip install 'afd-bench[dask]'") from None
    own = not isinstance(dask, Client)
    if own:
        try:
            client = Client(dask, timeout="20s")
        except (OSError, TimeoutError, ValueError) as exc:
            raise InputError(f"cannot connect to the Dask scheduler at {dask!r}: {exc}") from None
    else:
        client = dask
    futures = []
    try:
        extra, token = _extra_names(), uuid.uuid4().hex[:8]
        futures = [client.submit(run_in_worker, spec, extra, pure=False,
                                 key=f"afd-run-{spec.run_id}-{token}") for spec in todo]
        by_key = {f.key: spec for f, spec in zip(futures, todo, strict=True)}
        for fut in as_completed(futures):
            try:
                yield fut.result()
            except Exception as exc:
                yield _crashed(by_key[fut.key], exc), now(), now()
    finally:
        pending = [f for f in futures if not f.done()]
        if pending:
            client.cancel(pending)
        if own:
            client.close()
