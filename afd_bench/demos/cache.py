"""Recorded demonstrations kept on disk, so that one grid records each demo set once.

Recording the synthetic teachers' games is a run's largest fixed cost (Frogger's fourteen
teachers play in Python), and every method of a seed uses the same recording.  Within one
process ``experiment.recorded_demos`` keeps it in memory; across the worker processes of one
``compare``, this cache keeps it in the output folder: ``compare`` names the folder in the
environment variable ``CACHE_ENV`` (inherited by its workers), and ``cached(key, record)``
returns the demonstrations stored under ``key``, or records, stores and returns them.  One
process records a key at a time (a lock file per key); the others wait and read its file.

``key`` is a digest of everything the recording depends on (the caller's: the domain, its
parameters and versions, the episodes, the seed), so a changed domain never reads an old
recording.  The files are Parquet (the table) and JSON (the rest), never pickles: a results
folder stays safe to open.  A damaged file is recorded anew.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
from collections.abc import Callable, Iterator
from pathlib import Path

import pandas as pd

from afd_bench.demos.table import Demonstrations

CACHE_ENV = "AFD_BENCH_DEMOS_CACHE"


@contextlib.contextmanager
def cache_in(folder: Path) -> Iterator[None]:
    """Cache recordings in ``folder`` while the block runs (this process and its children)."""
    before = os.environ.get(CACHE_ENV)
    os.environ[CACHE_ENV] = str(folder)
    try:
        yield
    finally:
        if before is None:
            os.environ.pop(CACHE_ENV, None)
        else:
            os.environ[CACHE_ENV] = before


def cached(key: str, record: Callable[[], Demonstrations]) -> Demonstrations:
    """The demonstrations stored under ``key``, else ``record()``'s (stored for the others)."""
    where = os.environ.get(CACHE_ENV)
    if not where:
        return record()
    folder = Path(where)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        lock = open(folder / f"{key}.lock", "a+")  # noqa: SIM115 - held until the block ends
    except OSError:
        return record()  # a folder we cannot write: no cache, same demonstrations
    with lock:
        fcntl.flock(lock.fileno(), fcntl.LOCK_EX)
        found = _read(folder, key)
        if found is not None:
            return found
        demos = record()
        with contextlib.suppress(OSError, TypeError, ValueError):
            _write(folder, key, demos)
        # every process, the recording one too, then sees the same (JSON-shaped) record
        return _read(folder, key) or demos


def _read(folder: Path, key: str) -> Demonstrations | None:
    meta_path, table_path = folder / f"{key}.json", folder / f"{key}.parquet"
    if not (meta_path.exists() and table_path.exists()):
        return None
    try:
        meta = json.loads(meta_path.read_text())
        table = pd.read_parquet(table_path)
        return Demonstrations(
            table=table,
            feature_names=tuple(meta["feature_names"]),
            cardinalities=tuple(int(c) for c in meta["cardinalities"]),
            action_names=tuple(meta["action_names"]),
            domain=str(meta["domain"]),
            info=meta["info"],
            described=bool(meta["described"]),
        )
    except Exception:  # a damaged or foreign file: record anew
        return None


def _write(folder: Path, key: str, demos: Demonstrations) -> None:
    meta = {
        "feature_names": list(demos.feature_names),
        "cardinalities": [int(c) for c in demos.cardinalities],
        "action_names": list(demos.action_names),
        "domain": demos.domain,
        "info": demos.info,
        "described": demos.described,
    }
    text = json.dumps(meta)  # before any file is written: a non-JSON info stores nothing
    tmp = folder / f"{key}.parquet.tmp{os.getpid()}"
    demos.table.to_parquet(tmp)
    os.replace(tmp, folder / f"{key}.parquet")
    tmp_meta = folder / f"{key}.json.tmp{os.getpid()}"
    tmp_meta.write_text(text)
    os.replace(tmp_meta, folder / f"{key}.json")
