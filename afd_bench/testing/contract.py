"""``ContractViolation``, the error every check of ``afd_bench.testing`` raises."""

from __future__ import annotations

from typing import Any, NoReturn


class ContractViolation(AssertionError):
    """A plugin breaks the afd_bench contract; the message says which rule and how."""


def fail(what: str, message: str) -> NoReturn:
    """Raise ``ContractViolation`` for plugin ``what`` (e.g. ``"domain 'pong'"``)."""
    raise ContractViolation(f"{what}: {message}")


def same(a: Any, b: Any) -> bool:
    """Whether two parameter values are the same: identical, or equal (never raises)."""
    if a is b:
        return True
    try:
        return type(a) is type(b) and bool(a == b)
    except Exception:  # e.g. arrays, whose == is elementwise
        return False
