"""Pruning C4.5 trees: pessimistic error estimates and subtree replacement and raising.

The rules are described in :mod:`afd_bench.trees.c45`; the trees come from
:mod:`afd_bench.trees.c45_grow`.
"""

from __future__ import annotations

import math
from functools import lru_cache
from statistics import NormalDist

import numpy as np

from afd_bench.trees.c45_grow import Node, branch_counts

#: confidence levels and normal deviates C4.5 interpolates between (Documenta Geigy)
_CF_LEVELS = (0.0, 0.001, 0.005, 0.01, 0.05, 0.10, 0.20, 0.40, 1.00)
_CF_DEVIATES = (4.0, 3.09, 2.58, 2.33, 1.65, 1.28, 0.84, 0.25, 0.00)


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
        r = (f + z * z / (2 * n) + z * math.sqrt(f / n - f * f / n + z * z / (4 * n * n))) / (
            1 + z * z / n
        )
        return r * n - e
    if e + 0.5 >= n:
        return 0.67 * (n - e)
    coeff = _coefficient(cf)
    pr = (
        e + 0.5 + coeff / 2 + math.sqrt(coeff * ((e + 0.5) * (1 - (e + 0.5) / n) + coeff / 4))
    ) / (n + coeff)
    return n * pr - e


class Pruner:
    """Prunes a tree grown on integer codes ``codes`` (n x f) and classes ``y`` in place.

    ``cf`` is the confidence level of the pessimistic estimates and ``raising`` whether a
    subtree may be replaced by its largest branch; leaf estimates are cached by ``(n, errors)``.
    """

    def __init__(
        self,
        codes: np.ndarray,
        y: np.ndarray,
        n_classes: int,
        variant: str,
        cf: float,
        raising: bool,
    ):
        self.codes, self.y, self.C = codes, y, n_classes
        self.variant = variant
        self.cf, self.raising = cf, raising
        self._estimates: dict[tuple[int, float], float] = {}

    def _by_branch(self, idx: np.ndarray, feature: int, k: int) -> tuple[np.ndarray, np.ndarray]:
        """``feature``'s values among the cases ``idx``, and the class counts per value (k x C)."""
        return branch_counts(self.codes, self.y, self.C, idx, feature, k)

    def prune(self, root: Node, idx: np.ndarray) -> None:
        """Prune the tree grown on cases ``idx`` in place (C4.5's ``EstimateErrors``)."""
        self._prune(root, idx)

    def _prune(
        self, node: Node, idx: np.ndarray, dist: np.ndarray | None = None, again: bool = False
    ) -> float:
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
        if self.raising:
            start = sum(sizes[:largest])
            branch = self._raised(node.children[largest], dist, order, start, start + most)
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

    def _raised(
        self, big: Node, dist: np.ndarray, order: np.ndarray, start: int, end: int
    ) -> float:
        """Pessimistic errors of the largest branch ``big`` on all of a node's cases ``order``.

        ``order[start:end]`` are the branch's own cases and ``dist`` the node's class counts.
        """
        if big.children is None:  # a leaf: it would hold the node's counts
            return self._leaf(dist.tolist(), len(order), big.cls)[1]
        others = np.concatenate([order[:start], order[end:]])
        return self._what_if(big, others)

    def _what_if(self, node: Node, extra: np.ndarray) -> float:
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

    def _leaf_plus(self, leaf: Node, extra: list[int]) -> float:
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
