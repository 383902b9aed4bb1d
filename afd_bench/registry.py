"""Registries: the named entries of one plugin kind, each with the origin it came from.

``Registry.add`` raises on a name two plugins claim; ``Registry.get`` on an unknown name
lists what exists with the closest match.  Entries are frozen, with a ``to_json`` that goes
into ``afd-bench list --json`` and every result's provenance.  ``TeacherRegistry`` holds
the teachers plugins add to domains: many plugins may add to one domain, so it is keyed by
the teacher's name within each domain instead.
"""

from __future__ import annotations

import fnmatch
import os
import tomllib
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from afd_bench.errors import DuplicatePluginError, PluginError, UnknownPluginError


@dataclass(frozen=True)
class Origin:
    """Where a registered entry came from: plugin module, distribution and its version."""

    plugin: str
    package: str
    version: str

    def __str__(self) -> str:
        return f"{self.package} {self.version} ({self.plugin})"

    def to_json(self) -> dict[str, str]:
        return {"plugin": self.plugin, "package": self.package, "version": self.version}


@dataclass(frozen=True)
class Entry:
    """One registered plugin object (a class, or a suite path) with its origin."""

    kind: str
    name: str
    obj: Any
    origin: Origin

    def to_json(self) -> dict[str, Any]:
        return {
            "kind": self.kind,
            "name": self.name,
            "summary": self.summary(),
            **self.origin.to_json(),
        }

    def summary(self) -> str:
        """One line saying what the entry is: a suite's description, else the docstring's."""
        if self.kind == "suite" or isinstance(self.obj, str | os.PathLike):
            return _suite_summary(self.obj)
        if self.kind == "teachers" and not callable(self.obj):
            return "teachers " + ", ".join(str(getattr(t, "name", t)) for t in self.obj)
        doc = (getattr(self.obj, "__doc__", None) or "").strip().splitlines()
        return doc[0] if doc else ""


def _suite_summary(obj: Any) -> str:
    """The ``description`` (else ``name``) of a suite given as a TOML path or TOML text."""
    try:
        if isinstance(obj, str) and "\n" in obj:
            text = obj
        else:
            with open(obj, encoding="utf-8") as fh:
                text = fh.read()
        data = tomllib.loads(text)
    except (OSError, TypeError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        return f"(unreadable suite: {type(exc).__name__}: {exc})"
    return str(data.get("description") or data.get("name") or "")


class Registry:
    """Named entries of one kind; ``add`` raises on a name two plugins claim."""

    def __init__(self, kind: str):
        self.kind = kind
        self._entries: dict[str, Entry] = {}
        self._origin: Origin | None = None

    def add(self, obj: Any, name: str | None = None) -> Any:
        """Register ``obj`` under ``name`` (default: its ``name`` attribute); returns ``obj``."""
        name = name if name is not None else getattr(obj, "name", None)
        if not isinstance(name, str) or not name:
            raise PluginError(f"a {self.kind} plugin {obj!r} has no string 'name' attribute")
        origin = self._origin or Origin(getattr(obj, "__module__", "?"), "?", "?")
        if name in self._entries:
            other = self._entries[name].origin
            raise DuplicatePluginError(
                f"two plugins register a {self.kind} named {name!r}: {other} and {origin}"
            )
        self._entries[name] = Entry(self.kind, name, obj, origin)
        return obj

    def get(self, name: str) -> Any:
        """Return the object registered as ``name`` or raise ``UnknownPluginError``."""
        try:
            return self._entries[name].obj
        except KeyError:
            raise UnknownPluginError(self.kind, name, self._entries) from None

    def entry(self, name: str) -> Entry:
        self.get(name)
        return self._entries[name]

    def names(self) -> list[str]:
        return sorted(self._entries)

    def entries(self) -> list[Entry]:
        return [self._entries[n] for n in self.names()]

    def __contains__(self, name: object) -> bool:
        return name in self._entries

    def __len__(self) -> int:
        return len(self._entries)


class TeacherRegistry:
    """Teachers plugins add to domains: ``add(domain, teachers)``, any number per domain.

    ``domain`` is how a domain is spelled in run specs (``Domain.spec_name()``: ``"frogger"``,
    ``"gym:FrozenLake-v1"``) or a shell-style pattern over that (``"gym:FrozenLake*"``).
    ``teachers`` is a sequence of teachers (``afd_bench.domains.Teacher``), or a callable
    ``teachers(env)`` that returns one for the domain instance it is given -- an empty one
    where it has no teacher for that instance (say, parameters it does not know).
    """

    kind = "teachers"

    def __init__(self) -> None:
        self._entries: list[Entry] = []
        self._origin: Origin | None = None

    def add(self, domain: str, teachers: Any) -> Any:
        """Add ``teachers`` to the domains ``domain`` names or matches; returns ``teachers``."""
        origin = self._origin or Origin(getattr(teachers, "__module__", "?"), "?", "?")
        if not isinstance(domain, str) or not domain.strip():
            raise PluginError(
                f"the teachers plugin {origin.plugin} gives {domain!r} as the domain; "
                "it must be a domain's name or a pattern such as 'gym:FrozenLake*'"
            )
        if not callable(teachers):
            _check_teachers(teachers, f"the teachers plugin {origin.plugin} adds to {domain!r}")
        self._entries.append(Entry(self.kind, domain, teachers, origin))
        return teachers

    def entries(self) -> list[Entry]:
        """Every addition, in registration order (built-ins, entry points, extras)."""
        return list(self._entries)

    def __len__(self) -> int:
        return len(self._entries)

    def for_domain(self, spelled: str, env: Any) -> list[tuple[Any, Origin]]:
        """The teachers added to the domain spelled ``spelled`` (instance ``env``), in order.

        Raises:
            PluginError: a plugin's ``teachers(env)`` raised or returned no sequence of
                teachers.
            DuplicatePluginError: two added teachers share a name.
        """
        out: list[tuple[Any, Origin]] = []
        for entry in self._entries:
            if not fnmatch.fnmatchcase(spelled, entry.name):
                continue
            where = f"afd_bench plugin {entry.origin.plugin!r} from {entry.origin.package}"
            if callable(entry.obj):
                try:
                    found = entry.obj(env)
                except Exception as exc:
                    raise PluginError(
                        f"{where} failed to give teachers to domain {spelled!r}: "
                        f"{type(exc).__name__}: {exc}"
                    ) from exc
            else:
                found = entry.obj
            for teacher in _check_teachers(found, f"{where}, for domain {spelled!r},"):
                clash = next((o for t, o in out if t.name == teacher.name), None)
                if clash is not None:
                    raise DuplicatePluginError(
                        f"two plugins add a teacher named {teacher.name!r} to domain "
                        f"{spelled!r}: {clash} and {entry.origin}"
                    )
                out.append((teacher, entry.origin))
        return out


def _check_teachers(teachers: Any, where: str) -> list[Any]:
    """``teachers`` as a list, each with a non-empty string ``name`` and a ``start`` method."""
    if isinstance(teachers, str | bytes) or not isinstance(teachers, Sequence):
        raise PluginError(f"{where} gives {teachers!r}; expected a sequence of teachers")
    for t in teachers:
        name = getattr(t, "name", None)
        if not isinstance(name, str) or not name or not callable(getattr(t, "start", None)):
            raise PluginError(
                f"{where} gives {t!r}, which is not a teacher (an afd_bench.domains.Teacher "
                "with a name and start(env, rng))"
            )
    return list(teachers)
