"""C4.5 decision trees for nominal features (Quinlan 1993, release 8), as a scikit-learn classifier.

scikit-learn ships only CART (binary splits on thresholds).  The paper's direct-LfD baseline
and its C4.5-greedy selector use C4.5, which on nominal attributes makes one branch per value
and chooses splits by gain ratio.  ``C45Classifier`` implements C4.5 release 8 on nominal
data, by default exactly as WEKA's J48 does (``variant="j48"``; on the tables we compared,
WEKA 3.6's ``J48 -C 0.25 -M 2``, with and without ``-S``, grew trees of the same size that
predict the same classes -- ``benchmarks/bench_c45_tree.py`` repeats the comparison where
WEKA is installed), or as Quinlan's own program does (``variant="c4.5"``).

Growing.  A node becomes a leaf when all its cases have one class or it has fewer than
``2 * min_samples_leaf`` cases (or it is at ``max_depth``).  Otherwise, for every attribute
not yet tested on the path, the information gain and the split information (entropy of the
attribute's values) are computed in bits; an attribute qualifies only if at least two of its
values have ``min_samples_leaf`` cases or more (C4.5's ``-m``).  Quinlan's rule then picks,
among qualifying attributes whose gain is at least the average gain (minus ``1e-3``), the one
with the highest gain ratio; attributes with very many values (at least 0.3 x the training
set size) are left out of the average unless all are.  Ties go to the lowest attribute index
(J48 keeps an earlier attribute unless a later one beats it by more than ``1e-6``, and splits
only on a positive ratio), and a leaf's class is the most frequent one, ties to the lowest
class.  The node gets one branch per value of the attribute seen in training; a value
without cases becomes an empty leaf that predicts the node's majority class, and so does a
value first seen at prediction time.  A split whose subtree makes no fewer training errors
than a leaf is undone ("no worse off with a leaf").

Pruning (``confidence``, C4.5's ``-c``; ``None`` keeps the grown tree).  Bottom-up, each
subtree's error is estimated pessimistically as the sum over its leaves of ``e + AddErrs(N,
e)``, the upper limit of a binomial confidence interval at level ``confidence``
(``add_errors``; C4.5 interpolates the normal deviate in a table and J48 computes it, a
difference in the second decimal that now and then flips a pruning decision).  The subtree
is replaced by a leaf when that is no worse (within 0.1 errors); with ``subtree_raising`` it
may instead be replaced by its largest branch, re-fitted to all of the node's cases, when
that is no worse than the subtree.

Inputs are integer codes (one column per nominal feature): non-negative integers are used as
they are; any other values (floats, negative numbers) are mapped to the rank of each distinct
value seen in training.  The work at a node is one ``np.bincount`` over combined
``(feature, value, class)`` codes of all its cases and features, so growing costs about
``depth x samples x features`` array operations; a node's largest branch takes its counts
as the node's minus its siblings' (exact, the counts are integers) instead of counting
afresh.  Pruning keeps each node's class counts and estimate, so subtree raising's what-if
pass (the largest branch on all of a node's cases) routes only the cases new to the branch,
and a raised branch is pruned again only where its cases change; the results are the same
as routing every case afresh.  ``predict`` walks the tree for all rows at once;
``predict_one(row)`` walks it for one observation in plain Python (a policy's inner loop).

This module holds the estimator; the split scores and the growing are in
:mod:`afd_bench.trees.c45_grow`, the pruning in :mod:`afd_bench.trees.c45_prune`.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from sklearn.base import BaseEstimator, ClassifierMixin, clone
from sklearn.utils.multiclass import check_classification_targets
from sklearn.utils.validation import check_is_fitted, validate_data

import afd_bench.trees.c45_kernel as c45_kernel
import afd_bench.trees.c45_prune_kernel as c45_prune_kernel
from afd_bench.trees.c45_grow import Grower, Node, _xlog2x
from afd_bench.trees.c45_prune import Pruner, _coefficient, _deviate

_DIRECT_MAX = 1 << 15  # largest code used as it is
VARIANTS = ("j48", "c4.5")


class C45Classifier(ClassifierMixin, BaseEstimator):
    """C4.5 (release 8) for nominal features: gain-ratio splits, one branch per value.

    Args:
        confidence: Pruning confidence level in (0, 0.5] (C4.5's ``-c``, 25%); ``None``
            leaves the tree unpruned.
        min_samples_leaf: C4.5's ``-m``: a split needs at least two branches with this many
            cases, and a node with fewer than twice as many is a leaf.
        max_depth: Deepest level of a split (root = 0); ``None``: no limit.
        subtree_raising: Whether pruning may replace a subtree by its largest branch.
        variant: ``"j48"`` (WEKA's J48, the default) or ``"c4.5"`` (Quinlan's program); they
            differ only in the pessimistic error estimate and in how near-ties between gain
            ratios are settled (see the module docstring).

    Attributes:
        classes_: The class labels.
        n_features_in_: Number of features seen in ``fit``.
        categories_: The values of each feature seen in ``fit`` (their codes are the
            positions), for features given as arbitrary values; ``None`` for features used
            as integer codes directly.
        n_values_: Number of branches a split on each feature makes.
        feature_, children_, first_child_, value_, class_: The fitted tree as arrays:
            ``feature_[i]`` is the feature node ``i`` tests (-1 at a leaf), its child for
            code ``v`` is ``children_[first_child_[i] + v]``, ``value_[i]`` the training
            class counts behind it (an empty leaf: its parent's), ``n_node_samples_[i]`` the
            number of training cases and ``class_[i]`` the index of the class it predicts.
    """

    def __init__(
        self,
        confidence: float | None = 0.25,
        min_samples_leaf: int = 2,
        max_depth: int | None = None,
        subtree_raising: bool = True,
        variant: str = "j48",
    ):
        self.confidence = confidence
        self.min_samples_leaf = min_samples_leaf
        self.max_depth = max_depth
        self.subtree_raising = subtree_raising
        self.variant = variant

    # -- fitting -----------------------------------------------------------------------------
    def _check_params(self) -> None:
        cf = self.confidence
        if cf is not None and not (isinstance(cf, int | float) and 0.0 < cf <= 0.5):
            raise ValueError(f"confidence must lie in (0, 0.5] or be None, got {cf!r}")
        m = self.min_samples_leaf
        if isinstance(m, bool) or not isinstance(m, int | np.integer) or m < 1:
            raise ValueError(f"min_samples_leaf must be an integer >= 1, got {m!r}")
        d = self.max_depth
        if d is not None and (isinstance(d, bool) or not isinstance(d, int | np.integer) or d < 0):
            raise ValueError(f"max_depth must be None or an integer >= 0, got {d!r}")
        if self.variant not in VARIANTS:
            raise ValueError(f"variant must be one of {', '.join(VARIANTS)}, got {self.variant!r}")

    def fit(self, X: Any, y: Any) -> C45Classifier:
        """Grow (and prune) the tree on nominal codes ``X`` and labels ``y``."""
        self._check_params()
        X, y = validate_data(self, X, y, dtype="numeric")
        check_classification_targets(y)
        self.classes_, y_codes = np.unique(y, return_inverse=True)
        codes = self._encode_fit(X)
        y_codes = y_codes.astype(np.intp)
        n_classes = len(self.classes_)
        grower = Grower(
            codes,
            y_codes,
            n_classes,
            self.n_values_,
            int(self.min_samples_leaf),
            self.max_depth,
            self.variant,
        )
        idx = np.arange(len(y_codes), dtype=np.intp)
        root = grower.grow(idx, 0)
        if self.confidence is not None:
            pruner = Pruner(
                codes,
                y_codes,
                n_classes,
                self.variant,
                float(self.confidence),
                bool(self.subtree_raising),
            )
            pruner.prune(root, idx)
        self._flatten(root)
        return self

    def _encode_fit(self, X: np.ndarray) -> np.ndarray:
        n_values = np.ones(X.shape[1], dtype=np.intp)
        codes = np.empty(X.shape, dtype=np.intp)
        self.categories_: list[np.ndarray | None] = []
        direct = np.issubdtype(X.dtype, np.integer)
        for j in range(X.shape[1]):
            col = X[:, j]
            if direct and col.min() >= 0 and col.max() < _DIRECT_MAX:
                codes[:, j] = col
                n_values[j] = int(col.max()) + 1
                self.categories_.append(None)
            else:
                cats, codes[:, j] = np.unique(col, return_inverse=True)
                n_values[j] = len(cats)
                self.categories_.append(cats)
        self.n_values_ = n_values
        return codes

    def _encode(self, X: np.ndarray) -> np.ndarray:
        """Codes of ``X`` under the fitted encoding; -1 for a value not seen in training."""
        codes = np.empty(X.shape, dtype=np.intp)
        for j, cats in enumerate(self.categories_):
            col = X[:, j]
            if cats is None:
                ok = (col >= 0) & (col < self.n_values_[j]) & (col == np.floor(col))
                codes[:, j] = np.where(ok, col, -1)
            else:
                pos = np.clip(np.searchsorted(cats, col), 0, len(cats) - 1)
                codes[:, j] = np.where(cats[pos] == col, pos, -1)
        return codes

    def _flatten(self, root: Node) -> None:
        nodes = [root]
        first: list[int] = []
        kids: list[int] = []
        i = 0
        while i < len(nodes):
            node = nodes[i]
            if node.children is None:
                first.append(-1)
            else:
                first.append(len(kids))
                for child in node.children:
                    kids.append(len(nodes))
                    nodes.append(child)
            i += 1
        self.feature_ = np.array([nd.feature for nd in nodes], dtype=np.intp)
        self.first_child_ = np.array(first, dtype=np.intp)
        self.children_ = np.array(kids, dtype=np.intp)
        self.value_ = np.array([nd.dist for nd in nodes], dtype=np.float64)
        self.class_ = np.array([nd.cls for nd in nodes], dtype=np.intp)
        self.n_node_samples_ = np.array([nd.n for nd in nodes], dtype=np.intp)
        n_branches = np.where(self.feature_ >= 0, self.n_values_[np.maximum(self.feature_, 0)], 0)
        self.n_branches_ = n_branches.astype(np.intp)
        # plain lists for predict_one, and value -> code maps for non-direct features
        self._walk = (
            self.feature_.tolist(),
            self.first_child_.tolist(),
            self.children_.tolist(),
            self.n_branches_.tolist(),
            self.classes_[self.class_].tolist(),
        )
        self._maps = [
            None if c is None else {v: k for k, v in enumerate(c.tolist())}
            for c in self.categories_
        ]

    # -- prediction --------------------------------------------------------------------------
    def apply(self, X: Any) -> np.ndarray:
        """The index of the node where each row's walk ends (a leaf, or an unseen value)."""
        check_is_fitted(self, "feature_")
        X = validate_data(self, X, dtype="numeric", reset=False)
        codes = self._encode(X)
        node = np.zeros(len(codes), dtype=np.intp)
        rows = np.arange(len(codes))
        while rows.size:
            f = self.feature_[node[rows]]
            inner = f >= 0
            rows, f = rows[inner], f[inner]
            v = codes[rows, f]
            here = node[rows]
            ok = (v >= 0) & (v < self.n_branches_[here])
            rows = rows[ok]
            node[rows] = self.children_[self.first_child_[here[ok]] + v[ok]]
        return node

    def predict(self, X: Any) -> np.ndarray:
        """The class of each row."""
        node = self.apply(X)
        return self.classes_[self.class_[node]]

    def predict_proba(self, X: Any) -> np.ndarray:
        """Class frequencies of the training cases at each row's final node."""
        node = self.apply(X)
        value = self.value_[node]
        total = value.sum(axis=1, keepdims=True)
        return value / np.where(total > 0, total, 1.0)

    def predict_one(self, row: Any) -> Any:
        """The class of one observation, walking plain lists (no validation; fast)."""
        feature, first, kids, branches, label = self._walk
        maps = self._maps
        node = 0
        while True:
            f = feature[node]
            if f < 0:
                return label[node]
            value = row[f]
            m = maps[f]
            if m is None:
                v = int(value)
                if v != value or not 0 <= v < branches[node]:
                    return label[node]
            else:
                v = m.get(value, -1)
                if v < 0:
                    return label[node]
            node = kids[first[node] + v]

    # -- inspection --------------------------------------------------------------------------
    def get_depth(self) -> int:
        """Depth of the fitted tree (a single leaf: 0)."""
        check_is_fitted(self, "feature_")
        depth = np.zeros(len(self.feature_), dtype=np.intp)
        for i in range(len(self.feature_)):
            if self.feature_[i] >= 0:
                start = self.first_child_[i]
                depth[self.children_[start : start + self.n_branches_[i]]] = depth[i] + 1
        return int(depth.max())

    def get_n_leaves(self) -> int:
        """Number of leaves (empty branches included)."""
        check_is_fitted(self, "feature_")
        return int(np.count_nonzero(self.feature_ < 0))

    def used_features(self) -> np.ndarray:
        """Sorted indices of the features the tree tests."""
        check_is_fitted(self, "feature_")
        return np.unique(self.feature_[self.feature_ >= 0])

    def export_text(self, feature_names: Any = None) -> str:
        """The tree as indented text, one line per branch (C4.5's layout)."""
        check_is_fitted(self, "feature_")
        names = (
            list(feature_names)
            if feature_names is not None
            else [f"x{j}" for j in range(self.n_features_in_)]
        )
        lines: list[str] = []

        def value_name(f: int, v: int) -> str:
            cats = self.categories_[f]
            return str(v if cats is None else cats[v])

        def leaf_text(i: int) -> str:
            n = int(self.n_node_samples_[i])
            wrong = int(n - self.value_[i][self.class_[i]]) if n else 0
            return f"{self.classes_[self.class_[i]]} ({n:g}" + (f"/{wrong:g})" if wrong else ")")

        def walk(i: int, depth: int) -> None:
            f = int(self.feature_[i])
            for v in range(int(self.n_branches_[i])):
                child = int(self.children_[self.first_child_[i] + v])
                head = "|   " * depth + f"{names[f]} = {value_name(f, v)}"
                if self.feature_[child] < 0:
                    lines.append(f"{head}: {leaf_text(child)}")
                else:
                    lines.append(head)
                    walk(child, depth + 1)

        if self.feature_[0] < 0:
            return leaf_text(0)
        walk(0, 0)
        return "\n".join(lines)


def correct_predictions(
    est: C45Classifier, X_train: Any, y_train: Any, X_test: Any, y_test: Any
) -> int:
    """How many of ``est.fit(X_train, y_train).predict(X_test)`` equal ``y_test``.

    Non-negative integer codes (below the direct-code limit) take the compiled grower and
    pruner of :mod:`afd_bench.trees.c45_kernel` and :mod:`afd_bench.trees.c45_prune_kernel`,
    which build the tree ``fit`` builds; anything else is fitted by ``est`` itself.
    """
    est._check_params()
    X_train, X_test = np.asarray(X_train), np.asarray(X_test)
    direct = (
        np.issubdtype(X_train.dtype, np.integer)
        and np.issubdtype(X_test.dtype, np.integer)
        and X_train.ndim == 2
        and len(X_train) > 0
        and X_train.shape[1] > 0
        and int(X_train.min()) >= 0
        and int(X_train.max()) < _DIRECT_MAX
    )
    if not direct:
        model = clone(est).fit(X_train, y_train)
        return int(np.count_nonzero(model.predict(X_test) == np.asarray(y_test)))
    classes, y_codes = np.unique(np.asarray(y_train), return_inverse=True)
    y_codes = y_codes.ravel().astype(np.int64)
    found = np.searchsorted(classes, np.asarray(y_test))
    found = np.clip(found, 0, len(classes) - 1)
    y_test_codes = np.where(classes[found] == np.asarray(y_test), found, -1).astype(np.int64)
    codes = X_train.astype(np.int64)
    n_values = (codes.max(axis=0) + 1).astype(np.int64)
    variant = VARIANTS.index(est.variant)
    xlx = _xlog2x(np.arange(len(codes) + 1, dtype=np.float64))
    max_depth = -1 if est.max_depth is None else int(est.max_depth)
    tree, dist, errors = c45_kernel.grow(
        codes, y_codes, len(classes), n_values, int(est.min_samples_leaf), max_depth, variant, xlx
    )
    if est.confidence is not None:
        cf = float(est.confidence)
        z = _deviate(cf) if variant == 0 else 0.0
        coeff = _coefficient(cf) if variant == 1 else 0.0
        c45_prune_kernel.prune(
            tree, dist, errors, codes, y_codes, len(classes), cf, z, variant, coeff,
            bool(est.subtree_raising),
        )  # fmt: skip
    test = np.where(X_test >= 0, X_test, -1).astype(np.int64)
    return int(c45_prune_kernel.predict_correct(tree, test, n_values, y_test_codes))
