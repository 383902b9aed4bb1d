"""The results store: an embedded SQLite database, ``DIR/results.sqlite`` (no server).

Each finished run is one row of the ``runs`` table, written by the coordinating process in a
single transaction, so after a crash or Ctrl-C a run is either fully stored or absent.  A
row holds the run's id, its spec (JSON), status (``ok``, ``failed`` or ``timeout``), the
error with its traceback, metrics, selected features, the selector's trace, the learning
curve, solver info, provenance (resolved spec, seed, versions of afd_bench, plugins and key
libraries, git commit) and when it started and finished.  A few columns (domain, selector,
solver, seed, ...) are copied out of the spec so the database is easy to query by hand::

    sqlite3 afd-results/results.sqlite \
        "select label, seed, json_extract(metrics, '$.final_mean') from runs"

Each row also records the run's identity (``afd_bench.provenance``: everything its numbers
depend on).  Storing a run again under another identity moves the old finished row to the
``superseded`` table first, so a recomputation never loses a result.

The database runs in WAL mode.  Its ``afd_bench_schema`` table records the schema version;
a version 1 database (from before identities) is upgraded in place, its rows stale until
recomputed; opening a folder whose database has another version, or a file that is not an
afd-bench results database, raises a ``StoreError`` that says so instead of touching it.
"""

from __future__ import annotations

import json
import sqlite3
from collections.abc import Iterator
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from afd_bench.errors import InputError, StoreError
from afd_bench.records import RunResult, RunSpec, jsonable
from afd_bench.version import __version__

SCHEMA_VERSION = 2
FILENAME = "results.sqlite"
STATUSES = ("ok", "failed", "timeout")

#: results replaced by a recomputation under another identity (stale ones), kept whole
_SUPERSEDED = """
CREATE TABLE superseded AS SELECT * FROM runs WHERE 0;
ALTER TABLE superseded ADD COLUMN superseded_at TEXT;
"""

#: from schema version 1, which had no identities: its rows are stale until recomputed
_MIGRATE_1 = "ALTER TABLE runs ADD COLUMN identity TEXT;" + _SUPERSEDED

_SCHEMA = (
    f"""
CREATE TABLE afd_bench_schema (
    version INTEGER NOT NULL,
    created_at TEXT NOT NULL,
    created_by TEXT NOT NULL
);
CREATE TABLE meta (
    key TEXT PRIMARY KEY,
    value TEXT NOT NULL
);
CREATE TABLE runs (
    run_id TEXT PRIMARY KEY,
    experiment TEXT NOT NULL,
    label TEXT NOT NULL,
    domain TEXT NOT NULL,
    demos TEXT NOT NULL,
    selector TEXT NOT NULL,
    solver TEXT NOT NULL,
    seed INTEGER NOT NULL,
    scale TEXT NOT NULL,
    status TEXT NOT NULL CHECK (status IN {STATUSES!r}),
    error TEXT,
    spec TEXT NOT NULL,
    metrics TEXT NOT NULL,
    selected_features TEXT NOT NULL,
    selector_trace TEXT,
    curve TEXT NOT NULL,
    info TEXT NOT NULL,
    provenance TEXT NOT NULL,
    started_at TEXT,
    finished_at TEXT NOT NULL,
    identity TEXT
);
CREATE INDEX runs_status ON runs (status);
"""
    + _SUPERSEDED
)

_COLUMNS = (
    "run_id, experiment, label, domain, demos, selector, solver, seed, scale, status, "
    "error, spec, metrics, selected_features, selector_trace, curve, info, provenance, "
    "started_at, finished_at, identity"
)


def now() -> str:
    """The current time as an ISO 8601 UTC timestamp (what the store records)."""
    return datetime.now(UTC).isoformat(timespec="milliseconds")


def database_path(path: str | Path) -> Path:
    """``path`` itself if it names a ``.sqlite``/``.db`` file, else ``path/results.sqlite``."""
    path = Path(path)
    if path.suffix.lower() in (".sqlite", ".sqlite3", ".db"):
        return path
    return path / FILENAME


class Store:
    """The results of one output folder.

    Args:
        path: the output folder (the database is ``path/results.sqlite``) or the database
            file itself.
        create: create the folder and the database when they do not exist (default); with
            ``False`` a missing database is an ``InputError``.

    Use it as a context manager, or call ``close()``.
    """

    def __init__(self, path: str | Path, create: bool = True):
        self.path = database_path(path)
        exists = self.path.exists() and self.path.stat().st_size > 0
        if not exists and not create:
            raise InputError(
                f"{self.path.parent}: no afd-bench results here "
                f"(no {self.path.name}); run 'afd-bench compare -o "
                f"{self.path.parent}' first"
            )
        if not exists:
            self.path.parent.mkdir(parents=True, exist_ok=True)
        try:
            self._conn = sqlite3.connect(self.path, timeout=30.0, isolation_level=None)
        except sqlite3.Error as exc:
            raise StoreError(f"{self.path}: cannot open the results database: {exc}") from None
        try:
            self._open(exists)
        except BaseException:
            self._conn.close()
            raise

    def _open(self, exists: bool) -> None:
        conn = self._conn
        try:
            tables = {
                r[0] for r in conn.execute("SELECT name FROM sqlite_master WHERE type = 'table'")
            }
        except sqlite3.DatabaseError as exc:
            raise StoreError(
                f"{self.path}: not an afd-bench results database ({exc}); "
                "move it away or choose another output folder"
            ) from None
        if exists and "afd_bench_schema" not in tables:
            raise StoreError(
                f"{self.path}: this SQLite database is not an afd-bench results "
                "database; move it away or choose another output folder"
            )
        try:
            conn.execute("PRAGMA journal_mode=WAL")
            conn.execute("PRAGMA synchronous=NORMAL")
            if "afd_bench_schema" not in tables:
                with self._transaction():
                    for statement in _SCHEMA.split(";"):
                        if statement.strip():
                            conn.execute(statement)
                    conn.execute(
                        "INSERT INTO afd_bench_schema VALUES (?, ?, ?)",
                        (SCHEMA_VERSION, now(), f"afd-bench {__version__}"),
                    )
            row = conn.execute("SELECT version, created_by FROM afd_bench_schema").fetchone()
            if row is not None and row[0] == 1:
                with self._transaction():
                    for statement in _MIGRATE_1.split(";"):
                        if statement.strip():
                            conn.execute(statement)
                    conn.execute("UPDATE afd_bench_schema SET version = ?", (SCHEMA_VERSION,))
                row = conn.execute("SELECT version, created_by FROM afd_bench_schema").fetchone()
        except sqlite3.DatabaseError as exc:
            raise StoreError(
                f"{self.path}: damaged results database ({exc}); "
                "move it away or choose another output folder"
            ) from None
        if row is None or row[0] != SCHEMA_VERSION:
            found = "no version" if row is None else f"schema version {row[0]} ({row[1]})"
            raise StoreError(
                f"{self.path}: results database has {found}; this afd-bench "
                f"reads schema version {SCHEMA_VERSION}. Use another output "
                "folder, or the afd-bench version that wrote it"
            )

    def _transaction(self) -> _Transaction:
        return _Transaction(self._conn)

    # -- writing ---------------------------------------------------------------------------
    def put(
        self, result: Any, started_at: str | None = None, finished_at: str | None = None
    ) -> None:
        """Store ``result`` (a ``RunResult``) in one transaction, replacing an older try."""
        if result.status not in STATUSES:
            raise StoreError(f"run {result.run_id}: unknown status {result.status!r}")
        spec = result.spec
        row = (
            spec.run_id,
            spec.experiment,
            spec.label,
            spec.domain,
            spec.demos,
            spec.selector,
            spec.solver,
            int(spec.seed),
            spec.scale,
            result.status,
            result.error,
            _dumps(spec.to_json()),
            _dumps(result.metrics),
            _dumps(list(result.selected_features)),
            None if result.selector_trace is None else _dumps(result.selector_trace),
            _dumps(result.curve),
            _dumps(result.info),
            _dumps(result.provenance),
            started_at,
            finished_at or now(),
            (result.provenance or {}).get("identity"),
        )
        with self._transaction():
            # a finished result made under another identity is kept, not overwritten
            self._conn.execute(
                f"INSERT INTO superseded SELECT {_COLUMNS}, ? FROM runs WHERE run_id = ? "
                "AND status = 'ok' AND identity IS NOT ?",
                (now(), spec.run_id, row[-1]),
            )
            self._conn.execute(
                f"INSERT OR REPLACE INTO runs ({_COLUMNS}) VALUES ({', '.join('?' * len(row))})",
                row,
            )

    def set_meta(self, key: str, value: Any) -> None:
        """Record a JSON value about the whole folder (e.g. the suite that produced it)."""
        with self._transaction():
            self._conn.execute("INSERT OR REPLACE INTO meta VALUES (?, ?)", (key, _dumps(value)))

    # -- reading ---------------------------------------------------------------------------
    def meta(self) -> dict[str, Any]:
        """Everything recorded with ``set_meta``."""
        return {k: json.loads(v) for k, v in self._conn.execute("SELECT key, value FROM meta")}

    def get(self, run_id: str) -> Any:
        """The stored ``RunResult`` with id ``run_id``, or None."""
        cur = self._conn.execute(f"SELECT {_COLUMNS} FROM runs WHERE run_id = ?", (run_id,))
        row = cur.fetchone()
        return None if row is None else self._result(row)

    def finished_ids(self) -> set[str]:
        """Ids of the runs stored with status ``ok`` (``compare`` skips those still current)."""
        return {r[0] for r in self._conn.execute("SELECT run_id FROM runs WHERE status = 'ok'")}

    def identities(self) -> dict[str, tuple[str, str | None]]:
        """``(status, identity)`` of every stored run, by run id (identity None: unknown)."""
        return {
            r[0]: (r[1], r[2])
            for r in self._conn.execute("SELECT run_id, status, identity FROM runs")
        }

    def superseded(self) -> list[Any]:
        """Results replaced by a recomputation under another identity, oldest first."""
        return [
            self._result(r[:-1])
            for r in self._conn.execute(
                f"SELECT {_COLUMNS}, superseded_at FROM superseded ORDER BY rowid"
            )
        ]

    def statuses(self) -> dict[str, str]:
        """Status of every stored run, by run id."""
        return dict(self._conn.execute("SELECT run_id, status FROM runs"))

    def results(self, status: str | None = None) -> list[Any]:
        """Stored results (all, or those with ``status``), in the order they were stored."""
        if status is not None and status not in STATUSES:
            raise InputError(f"unknown run status {status!r}; use one of {', '.join(STATUSES)}")
        query = f"SELECT {_COLUMNS} FROM runs"
        args: tuple[Any, ...] = ()
        if status is not None:
            query, args = query + " WHERE status = ?", (status,)
        return [self._result(r) for r in self._conn.execute(query + " ORDER BY rowid", args)]

    def timestamps(self, run_id: str) -> tuple[str | None, str | None]:
        """When the stored run ``run_id`` started and finished (ISO 8601, UTC)."""
        row = self._conn.execute(
            "SELECT started_at, finished_at FROM runs WHERE run_id = ?", (run_id,)
        ).fetchone()
        return (None, None) if row is None else (row[0], row[1])

    def __len__(self) -> int:
        return int(self._conn.execute("SELECT count(*) FROM runs").fetchone()[0])

    def __iter__(self) -> Iterator[Any]:
        return iter(self.results())

    def _result(self, row: tuple[Any, ...]) -> Any:
        names = [c.strip() for c in _COLUMNS.split(",")]
        r = dict(zip(names, row, strict=True))
        try:
            spec = RunSpec.from_json(json.loads(r["spec"]))
        except TypeError as exc:
            raise StoreError(
                f"{self.path}: run {r['run_id']} has a spec this afd-bench cannot read ({exc})"
            ) from None
        return RunResult(
            spec=spec,
            status=r["status"],
            error=r["error"],
            metrics=json.loads(r["metrics"]),
            selected_features=json.loads(r["selected_features"]),
            selector_trace=(
                None if r["selector_trace"] is None else json.loads(r["selector_trace"])
            ),
            curve=json.loads(r["curve"]),
            info=json.loads(r["info"]),
            provenance=json.loads(r["provenance"]),
        )

    # -- life cycle ------------------------------------------------------------------------
    def close(self) -> None:
        """Close the database (further use raises)."""
        self._conn.close()

    def __enter__(self) -> Store:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"Store({str(self.path)!r})"


class _Transaction:
    """``BEGIN IMMEDIATE`` ... ``COMMIT``, or ``ROLLBACK`` on any exception (Ctrl-C too)."""

    def __init__(self, conn: sqlite3.Connection):
        self.conn = conn

    def __enter__(self) -> sqlite3.Connection:
        self.conn.execute("BEGIN IMMEDIATE")
        return self.conn

    def __exit__(self, exc_type: object, exc: object, tb: object) -> None:
        if exc_type is None:
            self.conn.execute("COMMIT")
        else:
            self.conn.execute("ROLLBACK")


def _dumps(obj: Any) -> str:
    return json.dumps(jsonable(obj), sort_keys=True, allow_nan=True)
