"""Registries: the named entries of one plugin kind, each with the origin it came from.

``Registry.add`` raises on a name two plugins claim; ``Registry.get`` on an unknown name
lists what exists with the closest match.  Entries are frozen, with a ``to_json`` that goes
into ``afd-bench list --json`` and every result's provenance.
"""

from __future__ import annotations

import os
import tomllib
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
