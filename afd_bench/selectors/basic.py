"""Baseline selectors.

``all`` keeps every feature ("RL alone" and direct LfD use it).  ``features`` keeps the
features a user names (``features:1uX,X1l`` or ``names=[...]``): a hand-picked abstraction to
compare a selector's choice with, such as a domain's known key features.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from afd_bench.errors import InputError, did_you_mean
from afd_bench.hookspecs import hookimpl
from afd_bench.selectors.base import DemoSelector
from afd_bench.validation import is_integer


class AllFeatures(DemoSelector):
    """Keep every feature: the identity selector behind RL alone and direct LfD."""

    name = "all"

    def _select(self, X, y, groups, episodes):
        return np.ones(X.shape[1], dtype=bool)


class NamedFeatures(DemoSelector):
    """Keep exactly the features in ``names`` (names or column indices), whatever the data.

    Args:
        names: The features to keep: feature names or 0-based integer column indices, or a
            single name as a string; it must not be empty.  Written ``features:<name>,...``
            every item is a name (a digit string is not read as an index).  Unknown names
            and out-of-range indices are errors when the selector is fitted.
    """

    name = "features"

    def __init__(self, *, names: Any = ()):
        self.names = names

    @classmethod
    def from_spec(cls, argument: str, **params: Any) -> NamedFeatures:
        """Build from ``features:<name>,<name>,...``."""
        return cls(names=[n.strip() for n in argument.split(",") if n.strip()], **params)

    def _select(self, X, y, groups, episodes):
        wanted = [self.names] if isinstance(self.names, str) else list(self.names)
        if not wanted:
            raise InputError(
                "selector 'features' needs at least one feature name (features:<name>,<name>)"
            )
        known = self._input_names(X.shape[1])
        index = {n: j for j, n in enumerate(known)}
        mask = np.zeros(X.shape[1], dtype=bool)
        for n in wanted:
            if is_integer(n):
                if not 0 <= n < X.shape[1]:
                    raise InputError(
                        f"selector 'features': column {n} is out of range for {X.shape[1]} features"
                    )
                mask[n] = True
                continue
            if str(n) not in index:
                raise InputError(
                    f"selector 'features': unknown feature {str(n)!r}{did_you_mean(str(n), known)}"
                )
            mask[index[str(n)]] = True
        return mask


@hookimpl
def afd_register_selectors(registry):
    registry.add(AllFeatures)
    registry.add(NamedFeatures)
