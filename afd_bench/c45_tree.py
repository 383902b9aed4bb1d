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
"""

from __future__ import annotations

import math
from functools import lru_cache
from statistics import NormalDist
from typing import Any

import numpy as np
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.utils.multiclass import check_classification_targets
from sklearn.utils.validation import check_is_fitted, validate_data

EPSILON = 1e-3  # C4.5's Epsilon
#: confidence levels and normal deviates C4.5 interpolates between (Documenta Geigy)
_CF_LEVELS = (0.0, 0.001, 0.005, 0.01, 0.05, 0.10, 0.20, 0.40, 1.00)
_CF_DEVIATES = (4.0, 3.09, 2.58, 2.33, 1.65, 1.28, 0.84, 0.25, 0.00)
_DIRECT_MAX = 1 << 15  # largest code used as it is
VARIANTS = ("j48", "c4.5")


def _coefficient(cf: float) -> float:
    """The squared normal deviate C4.5 uses for confidence ``cf`` (linear interpolation)."""
    i = next(k for k, level in enumerate(_CF_LEVELS) if cf <= level)
    i = max(i, 1)
    lo, hi = _CF_LEVELS[i - 1], _CF_LEVELS[i]
    dev = _CF_DEVIATES[i - 1] + (_CF_DEVIATES[i] - _CF_DEVIATES[i - 1]) * (cf - lo) / (hi - lo)
    return dev * dev


@lru_cache(maxsize=16)
def _deviate(cf: float) -> float:
    """The normal deviate of upper tail ``cf`` (J48's exact one)."""
    return NormalDist().inv_cdf(1.0 - cf)


def add_errors(n: float, e: float, cf: float = 0.25, variant: str = "j48") -> float:
    """The extra errors when ``e`` errors in ``n`` cases rise to their upper ``cf`` limit.

    ``variant="c4.5"`` is C4.5's ``AddErrs`` (an interpolated normal deviate, ``0.67 (N -
    e)`` within half an error of ``N``); ``"j48"`` is WEKA's ``Stats.addErrs`` (the exact
    deviate, ``N - e`` there).  Both use the exact binomial limit at ``e = 0`` and interpolate
    linearly for ``0 < e < 1``.
    """
    if n <= 0:
        return 0.0
    if e < 1e-6:
        return n * (1.0 - math.exp(math.log(cf) / n))
    if e < 0.9999:
        base = n * (1.0 - math.exp(math.log(cf) / n))
        return base + e * (add_errors(n, 1.0, cf, variant) - base)
    if variant == "j48":
        if e + 0.5 >= n:
            return max(n - e, 0.0)
        z = _deviate(cf)
        f = (e + 0.5) / n
        r = (f + z * z / (2 * n) + z * math.sqrt(f / n - f * f / n + z * z / (4 * n * n))
             ) / (1 + z * z / n)
        return r * n - e
    if e + 0.5 >= n:
        return 0.67 * (n - e)
    coeff = _coefficient(cf)
    pr = (e + 0.5 + coeff / 2 + math.sqrt(coeff * ((e + 0.5) * (1 - (e + 0.5) / n) + coeff / 4))
          ) / (n + coeff)
    return n * pr - e


def _xlog2x(a: np.ndarray | float) -> Any:
    """``a * log2(a)`` with ``0 log 0 = 0``."""
    return a * np.log2(np.maximum(a, 1))


def split_scores(X: np.ndarray, y: np.ndarray, min_samples_leaf: int = 2
                 ) -> dict[str, np.ndarray]:
    """Information gain, split information and gain ratio (bits) of every feature of a node.

    ``X`` holds non-negative integer codes, ``y`` class codes ``0..C-1``.  ``valid`` marks the
    features with at least two values of ``min_samples_leaf`` or more cases (C4.5 considers no
    other split).
    """
    X = np.asarray(X, dtype=np.intp)
    y = np.asarray(y, dtype=np.intp)
    n_classes = int(y.max()) + 1 if len(y) else 1
    n_values = X.max(axis=0) + 1 if X.size else np.ones(X.shape[1], dtype=np.intp)
    starts = np.concatenate([[0], np.cumsum(n_values)[:-1]]).astype(np.intp)
    size = int(n_values.sum())
    z = (X + starts) + (y * size)[:, None]
    counts = np.bincount(z.ravel(), minlength=size * n_classes).reshape(n_classes, size)
    return _scores(counts, starts, np.bincount(y, minlength=n_classes).astype(np.float64),
                   min_samples_leaf, _xlog2x(np.arange(len(y) + 1, dtype=np.float64)))


def _scores(counts: np.ndarray, starts: np.ndarray, dist: np.ndarray, m: int,
            xlx: np.ndarray) -> dict[str, np.ndarray]:
    """Per-feature scores from class counts of every (feature, value).

    ``counts`` holds one row per class and one column per value; feature ``j``'s values are
    the columns from ``starts[j]`` to the next start (no padding, so a feature with many
    values costs no more than its values).  ``xlx`` tabulates ``_xlog2x`` of ``0..n``.
    """
    n = float(dist.sum())
    per_value = counts.sum(axis=0)  # integers: exact in any order
    xlx_values = xlx[per_value]
    base = (_xlog2x(n) - _xlog2x(dist).sum()) / n
    info = np.add.reduceat(xlx_values - _class_sums(xlx[counts]), starts)
    gain = base - info / n
    split = (_xlog2x(n) - np.add.reduceat(xlx_values, starts)) / n
    ratio = np.divide(gain, split, out=np.zeros_like(gain), where=split > 0)
    valid = np.add.reduceat((per_value >= m).astype(np.intp), starts) >= 2
    return {"gain": gain, "split_info": split, "gain_ratio": ratio, "valid": valid}


def _class_sums(a: np.ndarray) -> np.ndarray:
    """Sums over the classes (rows) of ``a``, bit for bit as ``a.T.sum(axis=1)`` gives them.

    numpy sums fewer than 8 numbers left to right, as adding whole rows of ``a`` does (many
    times faster than summing many short rows); from 8 classes on it sums pairwise, so
    those take the rows of ``a.T``.
    """
    if len(a) < 8:
        return a.sum(axis=0)
    return np.ascontiguousarray(a.T).sum(axis=1)


class _Node:
    """A tree node while fitting: a leaf when ``feature < 0``."""

    __slots__ = ("feature", "children", "dist", "cls", "n", "errors")

    def __init__(self, dist: np.ndarray, cls: int, n: int):
        self.feature = -1
        self.children: list[_Node] | None = None
        self.dist = dist  # class counts (an empty leaf keeps its parent's, for probabilities)
        self.cls = cls
        self.n = n  # training cases that reach the node
        # training errors of the subtree; once pruned, its pessimistic errors
        self.errors = float(n - dist[cls]) if n else 0.0

    def make_leaf(self) -> None:
        self.feature, self.children = -1, None


class _Builder:
    """Grows and prunes one tree over integer codes ``codes`` (n x f) and classes ``y``."""

    def __init__(self, codes: np.ndarray, y: np.ndarray, n_classes: int, n_values: np.ndarray,
                 m: int, max_depth: int | None, variant: str):
        self.codes, self.y, self.C = codes, y, n_classes
        self.variant = variant
        self.n_values = n_values
        self.m, self.max_depth = m, max_depth
        self.active = np.flatnonzero(n_values > 1)  # constant features never split
        fa = len(self.active)
        cards = n_values[self.active]
        self.starts = np.concatenate([[0], np.cumsum(cards)[:-1]]).astype(np.intp)
        # combined (feature, value) codes; a case of class c adds c x the number of them
        self.z = codes[:, self.active].astype(np.intp) + self.starts
        self.n_fv = int(cards.sum())
        n = len(y)
        self.xlx = _xlog2x(np.arange(n + 1, dtype=np.float64))
        many = n_values[self.active] >= 0.3 * n
        self.in_average = np.ones(fa, dtype=bool) if many.all() else ~many
        self.tested = np.zeros(fa, dtype=bool)
        # pruning settings and its cache of leaf estimates (set by ``prune``)
        self.cf, self.raising = 0.25, True
        self._estimates: dict[tuple[int, float], float] = {}

    def _counts(self, idx: np.ndarray) -> np.ndarray:
        """Class counts of every (active feature, value) among the cases ``idx`` (class-major)."""
        zn = self.z[idx]
        zn += (self.y[idx] * self.n_fv)[:, None]
        return np.bincount(zn.ravel(), minlength=self.n_fv * self.C)

    def _by_branch(self, idx: np.ndarray, feature: int, k: int
                   ) -> tuple[np.ndarray, np.ndarray]:
        """``feature``'s values among the cases ``idx``, and the class counts per value (k x C)."""
        col = self.codes[idx, feature]
        rows = np.bincount(col * self.C + self.y[idx], minlength=k * self.C)
        return col, rows.reshape(k, self.C)

    def _best(self, counts: np.ndarray, dist: np.ndarray) -> int | None:
        """The active-feature position C4.5 would split on (from ``_counts``), or None."""
        s = _scores(counts.reshape(self.C, -1), self.starts, dist, self.m, self.xlx)
        valid = s["valid"] & ~self.tested
        possible = valid & self.in_average
        if not possible.any():
            return None
        avg = float(s["gain"][possible].mean())
        ok = valid & (s["gain"] >= avg - EPSILON)
        if self.variant == "c4.5":
            ok &= s["split_info"] > EPSILON
        if not ok.any():
            return None
        ratio = s["gain_ratio"]
        if self.variant == "c4.5":  # the first highest ratio above -Epsilon
            masked = np.where(ok, ratio, -np.inf)
            best = int(np.argmax(masked))
            return best if masked[best] > -EPSILON else None
        # J48: a later attribute must beat the best so far by more than 1e-6, and 0 by as much
        found, top = None, 0.0
        for f in np.flatnonzero(ok).tolist():
            if ratio[f] - top > 1e-6:
                found, top = f, float(ratio[f])
        return found

    def _stops(self, dist: np.ndarray, n: int, depth: int) -> bool:
        """Whether a node of ``n`` cases with class counts ``dist`` at ``depth`` is a leaf."""
        return bool(dist.max() == n or n < 2 * self.m or not len(self.active) or (
            self.max_depth is not None and depth >= self.max_depth))

    def grow(self, idx: np.ndarray, depth: int, dist: np.ndarray | None = None,
             counts: np.ndarray | None = None) -> _Node:
        """Grow the subtree of cases ``idx`` (class counts ``dist``, ``_counts`` if known)."""
        n = len(idx)
        if dist is None:
            dist = np.bincount(self.y[idx], minlength=self.C).astype(np.float64)
        node = _Node(dist, int(dist.argmax()), n)  # most frequent class, lowest on ties
        if self._stops(dist, n, depth):
            return node
        if counts is None:
            counts = self._counts(idx)
        pos = self._best(counts, dist)
        if pos is None:
            return node
        feature = int(self.active[pos])
        col, rows = self._by_branch(idx, feature, int(self.n_values[feature]))
        order = idx[np.argsort(col, kind="stable")]
        sizes = rows.sum(axis=1)
        dists = rows.astype(np.float64)
        bounds = np.concatenate([[0], np.cumsum(sizes)])
        subs = [order[bounds[v]:bounds[v + 1]] for v in range(len(sizes))]
        # the largest branch's counts are the node's minus the others' (integers: exact)
        big = int(sizes.argmax())
        known: list[np.ndarray | None] = [None] * len(subs)
        if not self._stops(dists[big], len(subs[big]), depth + 1):
            rest = np.zeros_like(counts)
            for v, sub in enumerate(subs):
                if v != big and len(sub):
                    known[v] = self._counts(sub)
                    rest += known[v]
            known[big] = counts - rest
        self.tested[pos] = True
        children = []
        for v, sub in enumerate(subs):
            if len(sub):
                children.append(self.grow(sub, depth + 1, dists[v], known[v]))
            else:
                children.append(_Node(dist.copy(), node.cls, 0))
        self.tested[pos] = False
        tree_errors = float(sum(c.errors for c in children))
        if tree_errors < node.errors - EPSILON:
            node.feature, node.children, node.errors = feature, children, tree_errors
        return node

    def prune(self, root: _Node, idx: np.ndarray, cf: float, raising: bool) -> None:
        """Prune the tree grown on cases ``idx`` in place (C4.5's ``EstimateErrors``)."""
        self.cf, self.raising = cf, raising
        self._estimates = {}
        self._prune(root, idx)

    def _prune(self, node: _Node, idx: np.ndarray, dist: np.ndarray | None = None,
               again: bool = False) -> float:
        """Prune ``node``'s subtree on cases ``idx`` (class counts ``dist``); its errors.

        Afterwards every node of the subtree holds the counts of the cases that reach it and,
        in ``errors``, its pessimistic errors on them, which ``_what_if`` relies on.  A raised
        branch is pruned ``again`` on a superset of its cases; a node whose cases stay the
        same is left as it is (pruning it again would change nothing).
        """
        n = len(idx)
        if n == 0:
            return 0.0
        if again and n == node.n:
            return node.errors
        if dist is None:
            dist = np.bincount(self.y[idx], minlength=self.C).astype(np.float64)
        cls, leaf = self._leaf(dist.tolist(), n, node.cls)
        node.dist, node.cls, node.n = dist, cls, n
        if node.children is None:
            node.errors = leaf
            return leaf
        col, rows = self._by_branch(idx, node.feature, len(node.children))
        sizes = rows.sum(axis=1).tolist()
        rows = rows.astype(np.float64)
        order = idx[col.argsort(kind="stable")]
        tree, largest, most, begin = 0.0, 0, -1, 0
        for v, child in enumerate(node.children):
            start = begin
            begin += sizes[v]
            if sizes[v]:
                if sizes[v] >= most:  # C4.5 and J48 keep the last of equally large ones
                    largest, most = v, sizes[v]
                tree += self._prune(child, order[start:begin], rows[v], again)
            elif self.variant == "j48":  # J48: an empty leaf follows its parent
                child.dist, child.cls = dist.copy(), cls
        branch = math.inf
        if self.raising:  # the largest branch on all the cases: its own plus the others'
            big = node.children[largest]
            if big.children is None:  # a leaf: it would hold the node's counts
                branch = self._leaf(dist.tolist(), n, big.cls)[1]
            else:
                start = sum(sizes[:largest])
                others = np.concatenate([order[:start], order[start + most:]])
                branch = self._what_if(big, others)
        if leaf <= branch + 0.1 and leaf <= tree + 0.1:
            node.make_leaf()
            node.errors = leaf
        elif branch <= tree + 0.1:
            raised = node.children[largest]
            self._prune(raised, idx, dist, True)
            node.feature, node.children = raised.feature, raised.children
            node.dist, node.cls, node.n = raised.dist, raised.cls, raised.n
            node.errors = raised.errors
        else:
            node.errors = tree
        return node.errors

    def _what_if(self, node: _Node, extra: np.ndarray) -> float:
        """Pessimistic errors of the pruned subtree ``node`` on its own cases plus ``extra``.

        C4.5 routes all the cases through the subtree afresh.  The result is the same when
        each node's own class counts are added to those of the extra cases that reach it, and
        a node that no extra case reaches keeps the errors ``_prune`` left there (the sums
        run over the same branches in the same order), so only the extra cases are routed.
        """
        if not len(extra):
            return node.errors
        if node.children is None:
            return self._leaf_plus(node, np.bincount(self.y[extra], minlength=self.C).tolist())
        col, counts = self._by_branch(extra, node.feature, len(node.children))
        rows = counts.tolist()
        order = None
        tree, begin = 0.0, 0
        for v, child in enumerate(node.children):
            nv, start = sum(rows[v]), begin
            begin += nv
            if not nv:
                if child.n:
                    tree += child.errors
            elif child.children is None:
                tree += self._leaf_plus(child, rows[v])
            else:
                if order is None:
                    order = extra[col.argsort(kind="stable")]
                tree += self._what_if(child, order[start:begin])
        return tree

    def _leaf_plus(self, leaf: _Node, extra: list[int]) -> float:
        """Pessimistic errors of ``leaf`` on its own cases plus cases of class counts ``extra``."""
        own = leaf.dist.tolist() if leaf.n else [0.0] * self.C
        counts = [a + b for a, b in zip(own, extra, strict=True)]
        return self._leaf(counts, leaf.n + sum(extra), leaf.cls)[1]

    def _leaf(self, counts: list[float], n: int, cls: int) -> tuple[int, float]:
        """A leaf's class and pessimistic errors on ``n`` cases with class ``counts``.

        C4.5 keeps the leaf's class ``cls`` on a tie; J48 reads the most frequent class
        afresh (lowest index on ties).  Estimates are cached by ``(n, errors)``.
        """
        top = max(counts)
        if not (self.variant == "c4.5" and counts[cls] >= top):
            cls = counts.index(top)
        e = float(n - counts[cls])
        key = (n, e)
        est = self._estimates.get(key)
        if est is None:
            est = self._estimates[key] = e + add_errors(n, e, self.cf, self.variant)
        return cls, est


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

    def __init__(self, confidence: float | None = 0.25, min_samples_leaf: int = 2,
                 max_depth: int | None = None, subtree_raising: bool = True,
                 variant: str = "j48"):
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
        if d is not None and (isinstance(d, bool) or not isinstance(d, int | np.integer)
                              or d < 0):
            raise ValueError(f"max_depth must be None or an integer >= 0, got {d!r}")
        if self.variant not in VARIANTS:
            raise ValueError(f"variant must be one of {', '.join(VARIANTS)}, got "
                             f"{self.variant!r}")

    def fit(self, X: Any, y: Any) -> C45Classifier:
        """Grow (and prune) the tree on nominal codes ``X`` and labels ``y``."""
        self._check_params()
        X, y = validate_data(self, X, y, dtype="numeric")
        check_classification_targets(y)
        self.classes_, y_codes = np.unique(y, return_inverse=True)
        codes = self._encode_fit(X)
        builder = _Builder(codes, y_codes.astype(np.intp), len(self.classes_),
                           self.n_values_, int(self.min_samples_leaf), self.max_depth,
                           self.variant)
        idx = np.arange(len(y_codes), dtype=np.intp)
        root = builder.grow(idx, 0)
        if self.confidence is not None:
            builder.prune(root, idx, float(self.confidence), bool(self.subtree_raising))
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

    def _flatten(self, root: _Node) -> None:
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
        self._walk = (self.feature_.tolist(), self.first_child_.tolist(), self.children_.tolist(),
                      self.n_branches_.tolist(), self.classes_[self.class_].tolist())
        self._maps = [None if c is None else {v: k for k, v in enumerate(c.tolist())}
                      for c in self.categories_]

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
                depth[self.children_[start:start + self.n_branches_[i]]] = depth[i] + 1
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
        names = (list(feature_names) if feature_names is not None
                 else [f"x{j}" for j in range(self.n_features_in_)])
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
