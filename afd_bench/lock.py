"""One writer per output folder: an exclusive lock on ``DIR/.afd-bench.lock``.

``run_grid`` (so ``afd-bench compare``) holds ``FolderLock(DIR)`` for its whole grid: an
``fcntl.flock`` on the open lock file, which the operating system releases when the holder
exits or dies.  While held, the file records the holder as JSON (``pid``, ``host``,
``started_at``, ``command``, ``argv``); a clean release empties it.  A second writer is
refused at once (``StoreRefused``, exit code 2) with one line naming the holder.  A record
left in an unlocked file means the previous holder died: the new writer takes over and
says so (``FolderLock.previous``).  Readers (``report``, ``status``) never take the lock;
``holder(DIR)`` tells who has it.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import socket
import sys
import time
from pathlib import Path
from typing import Any

from afd_bench.errors import StoreRefused
from afd_bench.store import database_path, now, refused

FILENAME = ".afd-bench.lock"
#: a busy lock is tried again for this long before refusing (a ``status`` probe holds it
#: for an instant)
PATIENCE = 0.25


def lock_path(folder: str | Path) -> Path:
    """The lock file of an output folder (beside its ``results.sqlite``)."""
    return database_path(folder).parent / FILENAME


def describe(record: dict[str, Any] | None) -> str:
    """``afd-bench compare (pid 123 on host, since 2026-...)`` for a holder record."""
    if not record:
        return "another afd-bench process"
    return (
        f"{record.get('command', 'afd-bench')} (pid {record.get('pid', '?')} on "
        f"{record.get('host', '?')}, since {record.get('started_at', '?')})"
    )


def pid_alive(record: dict[str, Any]) -> bool | None:
    """Whether the recorded process runs (None: on another host, or not recorded)."""
    pid = record.get("pid")
    if record.get("host") != socket.gethostname() or not isinstance(pid, int):
        return None
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _read(fd: int) -> dict[str, Any] | None:
    """The record in an open lock file: None when empty, {} when unreadable."""
    try:
        text = os.pread(fd, 65536, 0).decode("utf-8", "replace").strip()
    except OSError:
        return {}
    try:
        record = json.loads(text) if text else None
    except ValueError:
        return {}
    return record if isinstance(record, dict) or record is None else {}


def holder(folder: str | Path) -> dict[str, Any] | None:
    """Who holds the folder's lock, for readers: they never take it.

    Its record plus ``held`` (True) and ``alive``; or the record a holder that died left
    behind (``held`` False); None when nobody holds it or left a record.
    """
    try:
        fd = os.open(lock_path(folder), os.O_RDONLY)
    except OSError:
        return None
    try:
        record = _read(fd)
        try:
            fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
        except BlockingIOError:
            held = True
        else:
            held = False
            fcntl.flock(fd, fcntl.LOCK_UN)
    finally:
        os.close(fd)
    if not held and not record:
        return None
    out = dict(record or {})
    alive = pid_alive(out)
    out["held"] = held
    out["alive"] = held if alive is None else alive
    return out


def in_use(folder: Path, record: dict[str, Any] | None) -> StoreRefused:
    """The refusal a second writer gets: one line naming the folder's holder."""
    return refused(
        f"{folder} is in use by {describe(record)}; wait for it or use another output folder"
    )


def check_free(folder: str | Path) -> None:
    """Refuse at once when a live process holds ``folder``'s lock (a reader's early check)."""
    found = holder(folder)
    if found is not None and found.get("held") and found.get("alive"):
        raise in_use(database_path(folder).parent, found)


class FolderLock:
    """The exclusive lock of an output folder, as a context manager.

    Args:
        folder: the output folder (created if missing) or its database file.
        command: what the holder is, for the message a second writer gets.
    """

    def __init__(self, folder: str | Path, command: str = "afd-bench compare"):
        self.folder = database_path(folder).parent
        self.path = self.folder / FILENAME
        self.command = command
        self.fd: int | None = None
        #: the record a holder that died left behind (taken over), else None
        self.previous: dict[str, Any] | None = None

    def acquire(self) -> FolderLock:
        """Take the lock, or raise ``StoreRefused`` (exit code 2) naming its holder."""
        problem = None
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            problem = exc.strerror
        if problem is None and not os.access(self.folder, os.W_OK):
            problem = "the folder is read-only for you"
        if problem is None:
            try:
                fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            except OSError as exc:
                problem = exc.strerror
        if problem is not None:
            raise refused(
                f"{self.folder}: cannot take its lock {self.path.name} ({problem}); make "
                "the folder writable (chmod u+w) or choose another output folder"
            )
        deadline = time.monotonic() + PATIENCE
        while True:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except BlockingIOError:
                if time.monotonic() < deadline:
                    time.sleep(0.05)
                    continue
                record = _read(fd)
                os.close(fd)
                raise in_use(self.folder, record) from None
        self.previous = _read(fd)
        record = {
            "pid": os.getpid(),
            "host": socket.gethostname(),
            "started_at": now(),
            "command": self.command,
            "argv": list(sys.argv),
        }
        os.ftruncate(fd, 0)
        os.pwrite(fd, json.dumps(record).encode("utf-8") + b"\n", 0)
        self.fd = fd
        return self

    def took_over(self) -> str | None:
        """One line about the dead holder whose lock was taken over, or None."""
        if self.previous is None:
            return None
        return (
            f"{self.folder}: the previous holder of its lock, {describe(self.previous)}, "
            "died without releasing it; taking over (its unfinished runs will run again)"
        )

    def release(self) -> None:
        """Empty the record and release the lock (also done by the OS if we die)."""
        if self.fd is None:
            return
        fd, self.fd = self.fd, None
        with contextlib.suppress(OSError):
            os.ftruncate(fd, 0)
        os.close(fd)

    def __enter__(self) -> FolderLock:
        return self.acquire()

    def __exit__(self, *exc: object) -> None:
        self.release()
