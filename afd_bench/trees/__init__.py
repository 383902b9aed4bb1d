"""Decision trees on nominal integer codes: C4.5, and the entropy trees of ``c45-greedy``.

``C45Classifier`` (:mod:`afd_bench.trees.c45`, growing in ``c45_grow``, pruning in
``c45_prune``; the same compiled in ``c45_kernel`` and ``c45_prune_kernel``) is C4.5 release 8
as a scikit-learn classifier; :mod:`afd_bench.trees.entropy` holds ``c45-greedy``'s binary
entropy trees and their exact incremental path (compiled in ``entropy_kernel`` and
``entropy_walk``); :mod:`afd_bench.trees.cart` computes the cross-validated accuracy of
scikit-learn's entropy CART without it (``cart_kernel``).  A low layer: it imports numpy,
scipy, scikit-learn and numba, nothing else of afd_bench.
"""

from afd_bench.trees.c45 import C45Classifier
from afd_bench.trees.c45_grow import split_scores
from afd_bench.trees.c45_prune import add_errors
from afd_bench.trees.entropy import Folds, FoldTrees, TreeData, plain_candidates, remote_round

__all__ = [
    "C45Classifier",
    "split_scores",
    "add_errors",
    "Folds",
    "FoldTrees",
    "TreeData",
    "plain_candidates",
    "remote_round",
]
