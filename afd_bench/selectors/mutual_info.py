"""``mutual-info``: rank features by mutual information with the teacher's action.

The discrete plug-in estimate I(X_j; action) in bits orders the features; the number kept
is the smallest k whose cross-validated tree accuracy is within ``tol`` relative accuracy
of the best seen, checked ``lookahead`` prefixes further (``"auto"``: ``ceil(sqrt(p))``;
``afd_bench.selectors.ranking``).  Ties in MI keep the original order.
"""

from __future__ import annotations

import numpy as np

from afd_bench.hookspecs import hookimpl
from afd_bench.selectors.information import mutual_information
from afd_bench.selectors.ranking import RankingSelector


class MutualInfoSelector(RankingSelector):
    """Mutual-information ranking, cut where a tree on the top k matches all features."""

    name = "mutual-info"

    def __init__(
        self,
        *,
        tol: float = 0.02,
        cv: int = 10,
        max_features: int | None = None,
        lookahead: int | str = "auto",
        min_samples_leaf: int = 1,
        max_depth: int | None = None,
        random_state: int | None = None,
    ):
        self.tol = tol
        self.cv = cv
        self.max_features = max_features
        self.lookahead = lookahead
        self.min_samples_leaf = min_samples_leaf
        self.max_depth = max_depth
        self.random_state = random_state

    def _order(self, X, y):
        mi = mutual_information(X, y)
        return np.argsort(-mi, kind="stable"), mi


@hookimpl
def afd_register_selectors(registry):
    registry.add(MutualInfoSelector)
