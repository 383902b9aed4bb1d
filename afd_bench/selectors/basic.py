"""Baseline selectors: ``all`` keeps every feature ("RL alone" and direct LfD use it)."""

from __future__ import annotations

import numpy as np

from afd_bench.hookspecs import hookimpl
from afd_bench.selectors.base import DemoSelector


class AllFeatures(DemoSelector):
    """Keep every feature: the identity selector behind RL alone and direct LfD."""

    name = "all"

    def _select(self, X, y, groups, episodes):
        return np.ones(X.shape[1], dtype=bool)


@hookimpl
def afd_register_selectors(registry):
    registry.add(AllFeatures)
