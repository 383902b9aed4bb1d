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
    """Mutual-information ranking, cut where a tree on the top k matches all features.

    Args:
        tol: Relative-accuracy tolerance of the cut: the shortest prefix of the ranking
            whose cross-validated gain over the majority classifier is at least ``1 - tol``
            of the best gain (of all features or of any prefix scored) is kept.
        cv: Number of cross-validation folds, grouped by episode (else by teacher, else 20
            contiguous blocks); capped at the number of groups, at least 2.
        max_features: Longest prefix of the ranking that is scored (None: all features);
            if none of those prefixes is within ``tol``, every feature is kept.
        lookahead: How many prefixes past a qualifying cut are scored before it is accepted
            (an integer >= 1), in case a longer one raises the best gain; ``"auto"``:
            ``ceil(sqrt(p))`` for ``p`` features, at least 2.
        min_samples_leaf: Fewest training samples in a leaf of the entropy-split CART trees
            that score the prefixes.
        max_depth: Depth limit of those trees (None: unlimited).
        random_state: Seed of those trees (scikit-learn breaks ties between equally good
            splits at random); None: a run draws one from its seed.
    """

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
