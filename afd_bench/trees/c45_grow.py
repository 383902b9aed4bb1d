"""Growing C4.5 trees: split scores from class counts, and the recursive growth.

The rules (gain ratio among attributes of at least average gain, ``min_samples_leaf``, "no
worse off with a leaf") are described in :mod:`afd_bench.trees.c45`; pruning is in
:mod:`afd_bench.trees.c45_prune`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

EPSILON = 1e-3  # C4.5's Epsilon


def _xlog2x(a: np.ndarray | float) -> Any:
    """``a * log2(a)`` with ``0 log 0 = 0``."""
    return a * np.log2(np.maximum(a, 1))


def split_scores(X: np.ndarray, y: np.ndarray, min_samples_leaf: int = 2) -> dict[str, np.ndarray]:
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
    return _scores(
        counts,
        starts,
        np.bincount(y, minlength=n_classes).astype(np.float64),
        min_samples_leaf,
        _xlog2x(np.arange(len(y) + 1, dtype=np.float64)),
    )


def _scores(
    counts: np.ndarray, starts: np.ndarray, dist: np.ndarray, m: int, xlx: np.ndarray
) -> dict[str, np.ndarray]:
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


class Node:
    """A tree node while fitting: a leaf when ``feature < 0``."""

    __slots__ = ("feature", "children", "dist", "cls", "n", "errors")

    def __init__(self, dist: np.ndarray, cls: int, n: int):
        self.feature = -1
        self.children: list[Node] | None = None
        self.dist = dist  # class counts (an empty leaf keeps its parent's, for probabilities)
        self.cls = cls
        self.n = n  # training cases that reach the node
        # training errors of the subtree; once pruned, its pessimistic errors
        self.errors = float(n - dist[cls]) if n else 0.0

    def make_leaf(self) -> None:
        self.feature, self.children = -1, None


def branch_counts(
    codes: np.ndarray, y: np.ndarray, n_classes: int, idx: np.ndarray, feature: int, k: int
) -> tuple[np.ndarray, np.ndarray]:
    """``feature``'s values among the cases ``idx``, and the class counts per value (k x C)."""
    col = codes[idx, feature]
    rows = np.bincount(col * n_classes + y[idx], minlength=k * n_classes)
    return col, rows.reshape(k, n_classes)


class Grower:
    """Grows one tree over integer codes ``codes`` (n x f) and classes ``y``."""

    def __init__(
        self,
        codes: np.ndarray,
        y: np.ndarray,
        n_classes: int,
        n_values: np.ndarray,
        m: int,
        max_depth: int | None,
        variant: str,
    ):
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

    def _counts(self, idx: np.ndarray) -> np.ndarray:
        """Class counts of every (active feature, value) among the cases ``idx`` (class-major)."""
        zn = self.z[idx]
        zn += (self.y[idx] * self.n_fv)[:, None]
        return np.bincount(zn.ravel(), minlength=self.n_fv * self.C)

    def _by_branch(self, idx: np.ndarray, feature: int, k: int) -> tuple[np.ndarray, np.ndarray]:
        """``feature``'s values among the cases ``idx``, and the class counts per value (k x C)."""
        return branch_counts(self.codes, self.y, self.C, idx, feature, k)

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
        return bool(
            dist.max() == n
            or n < 2 * self.m
            or not len(self.active)
            or (self.max_depth is not None and depth >= self.max_depth)
        )

    def grow(
        self,
        idx: np.ndarray,
        depth: int,
        dist: np.ndarray | None = None,
        counts: np.ndarray | None = None,
    ) -> Node:
        """Grow the subtree of cases ``idx`` (class counts ``dist``, ``_counts`` if known)."""
        n = len(idx)
        if dist is None:
            dist = np.bincount(self.y[idx], minlength=self.C).astype(np.float64)
        node = Node(dist, int(dist.argmax()), n)  # most frequent class, lowest on ties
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
        subs = [order[bounds[v] : bounds[v + 1]] for v in range(len(sizes))]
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
                children.append(Node(dist.copy(), node.cls, 0))
        self.tested[pos] = False
        tree_errors = float(sum(c.errors for c in children))
        if tree_errors < node.errors - EPSILON:
            node.feature, node.children, node.errors = feature, children, tree_errors
        return node
