"""The entropy trees of ``c45-greedy``, and the exact incremental path that makes it fast.

The tree: binary splits ``x <= t`` on the integer codes chosen by information gain, like
scikit-learn's ``DecisionTreeClassifier(criterion="entropy")`` -- CART grown with the entropy
criterion, not Quinlan's C4.5 (no multiway splits, no gain ratio, no error-based pruning).
Two differences:

* **Ties are broken by column order** (lowest feature index, then lowest threshold) instead of
  scikit-learn's random feature permutation at each node.  With scikit-learn, dropping a column
  the tree never used can change the tree (measured: on 3,000 x 150 integer codes with
  ``min_samples_leaf=5``, all 47 unused columns did), so "unused feature = zero cost" would
  not hold.  With a fixed order the tree grown on features ``A`` is exactly the tree grown on
  any ``A'`` with ``used(A) <= A' <= A`` (the split chosen at every node is still available and
  still best).  Without ties the trees equal scikit-learn's.
* **Pre-pruning** by ``split_alpha``: a node is split only if its best split's likelihood-ratio
  statistic ``G = 2 N IG`` (nats) is significant at ``split_alpha`` against chi-square with
  ``(classes at the node - 1)`` degrees of freedom, Bonferroni-corrected for the number of
  candidate splits of the input, ``sum_j (distinct values of column j - 1)`` (fixed for the
  whole fit, so the rule does not depend on the current subset).  It stands in for C4.5's
  pruning and keeps noise out of the trees, which then use few features; ``split_alpha=None``
  grows the tree until the leaves are pure or ``min_samples_leaf``/``max_depth`` stop it, as
  scikit-learn does.

**Fast path** (``C45Greedy(fast=True)``).  ``fast=False`` grows every fold tree of every
candidate from scratch.  The fast path computes, in every round, the *same integers* -- the
correct test predictions per fold of the current set and of each candidate's drop -- so the
costs, choices, trace (but ``evaluations`` and ``seconds``) and subset are identical; this
rests only on the invariance above and on element-wise floating-point arithmetic being
reproducible (IEEE 754), and the tests compare both paths on many problems.  It does less work:

1. A feature unused by fold ``k``'s tree of ``S`` costs nothing in fold ``k`` (the invariance
   above): only used features are evaluated, fold by fold.
2. Dropping ``f`` changes a tree only under its topmost ``f`` splits.  Each fold keeps the
   tree of ``S`` and, for each feature ``g`` it uses, the tree of ``S - g``; dropping ``f``
   from ``S`` re-grows only those subtrees, only in the kept trees that use ``f``.
3. The trees of a fold share a memo of nodes (a node's samples are fixed by its path), so each
   node's best splits are computed once.

The fewer features the trees use, the less work is left: with the default pre-pruning a
17,000 x 306 table takes about a minute (``benchmarks/bench_c45_greedy.py``) and a 1,500 x 15
one is 18x faster than the plain path; with ``split_alpha=None`` the unpruned trees use most
features and the fast path is still exact but saves little (1.3x on the 1,500 x 15 table).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.stats import chi2

_TOP = 8  # features remembered per memo node, best first
Folds = list[tuple[np.ndarray, np.ndarray]]


class TreeData:
    """Fit-wide arrays: rank codes, classes, the ``n log n`` table and the growth rules."""

    def __init__(
        self,
        X: np.ndarray,
        y: np.ndarray,
        n_classes: int,
        min_samples_leaf: int,
        max_depth: int | None,
        split_alpha: float | None,
    ):
        self.X, self.y, self.C = X, y, n_classes
        self.V = max(int(X.max(initial=0)) + 1, 2)
        k = np.arange(len(y) + 1, dtype=np.float64)
        self.nlogn = k * np.log(np.maximum(k, 1.0))
        self.msl, self.max_depth = min_samples_leaf, max_depth
        if split_alpha is None:
            self.gcrit = np.full(n_classes + 1, -np.inf)
        else:  # Bonferroni over the candidate splits of the whole input
            m = max(sum(len(np.unique(X[:, j])) - 1 for j in range(X.shape[1])), 1)
            self.gcrit = chi2.isf(split_alpha / m, np.maximum(np.arange(n_classes + 1) - 1, 1))
        self.cols = np.zeros(0, dtype=np.intp)
        self.XK = np.zeros((len(y), 0), dtype=np.intp)
        self.n_hist = 0  # histograms computed: the costly step, reported as "evaluations"

    def compact(self, allowed: np.ndarray) -> None:
        """Histogram columns: the allowed ones (re-packed once a quarter have gone)."""
        cols = np.flatnonzero(allowed)
        if len(self.cols) and np.isin(cols, self.cols).all() and 4 * len(cols) > 3 * len(self.cols):
            return
        self.cols = cols
        off = np.arange(len(cols), dtype=np.intp) * (self.V * self.C)
        self.XK = self.X[:, cols].astype(np.intp) * self.C + off

    def hist(self, tr: np.ndarray) -> np.ndarray:
        """Class counts per (column, code) of the samples ``tr``: shape (cols, V, C)."""
        self.n_hist += 1
        keys = (self.XK[tr] + self.y[tr, None]).ravel()
        size = len(self.cols) * self.V * self.C
        return np.bincount(keys, minlength=size).reshape(len(self.cols), self.V, self.C)

    def static_leaf(self, tot: np.ndarray, depth: int) -> bool:
        """A node no feature set can split.

        Pure, too small, at the depth limit, or with too little entropy for any split to pass
        the significance test (a split gains at most ``N H(node)``).
        """
        k, n = np.count_nonzero(tot), int(tot.sum())
        if k <= 1 or n < 2 * self.msl or (self.max_depth is not None and depth >= self.max_depth):
            return True
        info = self.nlogn[n] - float(self.nlogn[tot].sum())
        return bool(2.0 * info < self.gcrit[k] - 1e-6)

    def ranking(
        self, H: np.ndarray, tot: np.ndarray, allowed: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Features (original ids) with a valid, significant split, best first, and thresholds.

        A feature's score depends only on its own counts (element-wise arithmetic on an exact
        ``n log n`` table), so rankings over different column sets agree exactly.
        """
        rows = np.flatnonzero(allowed[self.cols])
        if len(rows) == 0:
            return rows, rows
        n = int(tot.sum())
        Hs = H[rows]
        L = np.cumsum(Hs[:, :-1, :], axis=1)
        R = tot - L
        NL = L.sum(axis=2)
        NR = n - NL
        nl = self.nlogn
        A, B = nl[L], nl[R]
        score = -(nl[NL] + nl[NR])
        for c in range(self.C):  # explicit order: a feature's score never depends on the others
            score = score + (A[:, :, c] + B[:, :, c])
        score[(NL < self.msl) | (NR < self.msl)] = -np.inf
        best_t = np.argmax(score, axis=1)  # ties: lowest threshold
        best = score[np.arange(len(rows)), best_t]
        parent = float(nl[tot].sum()) - nl[n]
        ok = np.isfinite(best) & (2.0 * (best - parent) >= self.gcrit[np.count_nonzero(tot)])
        rows, best_t, best = rows[ok], best_t[ok], best[ok]
        order = np.lexsort((rows, -best))  # ties: lowest column
        rows, best_t = rows[order], best_t[order]
        present = Hs[ok][order].sum(axis=2) > 0  # codes present at the node, per feature
        idx = np.arange(self.V)
        lo = np.where(present & (idx <= best_t[:, None]), idx, -1).max(axis=1)
        hi = np.where(present & (idx > best_t[:, None]), idx, self.V).min(axis=1)
        return self.cols[rows], (lo + hi) // 2  # midpoint threshold, as scikit-learn's

    def leaf_correct(self, tot: np.ndarray, te: np.ndarray) -> int:
        """Test samples ``te`` a leaf with training counts ``tot`` predicts right."""
        return int(np.count_nonzero(self.y[te] == int(np.argmax(tot))))


def grow(
    d: TreeData, tr: np.ndarray, te: np.ndarray, allowed: np.ndarray
) -> tuple[int, np.ndarray]:
    """Grow the tree on features ``allowed`` from samples ``tr``, from scratch (no memo).

    Returns how many test samples ``te`` it predicts right, and the features it uses.
    """
    correct, used = 0, []
    stack = [(tr, te, 0)]
    while stack:
        tr, te, depth = stack.pop()
        tot = np.bincount(d.y[tr], minlength=d.C)
        js: np.ndarray = np.zeros(0, dtype=np.intp)
        if not d.static_leaf(tot, depth):
            js, ts = d.ranking(d.hist(tr), tot, allowed)
        if len(js) == 0:
            correct += d.leaf_correct(tot, te)
            continue
        j, t = int(js[0]), int(ts[0])
        used.append(j)
        left_tr, left_te = d.X[tr, j] <= t, d.X[te, j] <= t
        stack.append((tr[~left_tr], te[~left_te], depth + 1))
        stack.append((tr[left_tr], te[left_te], depth + 1))
    return correct, np.unique(np.asarray(used, dtype=np.intp))


class _Node:
    __slots__ = ("tr", "te", "depth", "tot", "correct", "leaf", "js", "ts", "more", "kids", "H")

    def __init__(
        self, d: TreeData, tr: np.ndarray, te: np.ndarray, depth: int, H: np.ndarray | None = None
    ):
        self.tr, self.te, self.depth = tr, te, depth
        self.tot = np.bincount(d.y[tr], minlength=d.C)
        self.correct = d.leaf_correct(self.tot, te)  # if it is a leaf
        self.leaf = d.static_leaf(self.tot, depth)
        self.js: list[int] | None = None
        self.ts: list[int] = []
        self.more = False
        self.kids: dict[int, tuple[_Node, _Node]] = {}
        self.H = None if self.leaf else H


class _View:
    """One fold tree in preorder: nodes, split features (-1: leaf), leaf scores, subtree ends."""

    __slots__ = ("nodes", "feat", "corr", "end", "counts", "correct")

    def __init__(self, nodes: list[_Node], feat: list[int], corr: list[int], p: int):
        self.nodes, self.feat, self.corr = nodes, np.asarray(feat), np.asarray(corr)
        end = [0] * len(feat)
        for i in range(len(feat) - 1, -1, -1):  # left child at i+1, right child at end[i+1]
            end[i] = i + 1 if feat[i] < 0 else end[end[i + 1]]
        self.end = end
        self.counts = np.bincount(self.feat[self.feat >= 0], minlength=p)
        self.correct = int(self.corr.sum())


class FoldTrees:
    """The trees of one fold -- of the current set, and of each used feature's drop.

    Trees are walked through a memo of nodes; dropping a feature ``f`` from a tree re-walks
    only the subtrees under its topmost ``f`` splits (nothing else can change).
    """

    def __init__(self, d: TreeData, tr: np.ndarray, te: np.ndarray):
        self.d = d
        self.root = _Node(d, tr, te, 0)
        self.S: np.ndarray = np.zeros(0, dtype=bool)
        self.cur: _View | None = None
        self.views: dict[int, _View] = {}

    def __getstate__(self) -> dict[str, Any]:  # shipped to joblib workers without the data
        return {k: v for k, v in self.__dict__.items() if k != "d"}

    def _rank(self, nd: _Node, basis: np.ndarray) -> None:
        if nd.H is None:
            nd.H = self.d.hist(nd.tr)
        js, ts = self.d.ranking(nd.H, nd.tot, basis)
        nd.js, nd.ts, nd.more = js[:_TOP].tolist(), ts[:_TOP].tolist(), len(js) > _TOP

    def _best(self, nd: _Node, allowed: np.ndarray) -> tuple[int, int] | None:
        if nd.js is None:
            self._rank(nd, self.S)
        for _pass in range(2):
            for j, t in zip(nd.js, nd.ts, strict=True):  # type: ignore[arg-type]
                if allowed[j]:
                    return j, t
            if not nd.more:
                return None
            if _pass == 0:  # the remembered features are gone: re-rank over the current set
                self._rank(nd, self.S)
        js, ts = self.d.ranking(nd.H, nd.tot, allowed)  # type: ignore[arg-type]
        return (int(js[0]), int(ts[0])) if len(js) else None

    def _kids(self, nd: _Node, j: int, t: int) -> tuple[_Node, _Node]:
        kids = nd.kids.get(j)
        if kids is None:
            d, X = self.d, self.d.X
            lt, le = X[nd.tr, j] <= t, X[nd.te, j] <= t
            tr_l, tr_r = nd.tr[lt], nd.tr[~lt]
            H_l = H_r = None
            if nd.H is not None:  # histogram subtraction: count the smaller child only
                if len(tr_l) <= len(tr_r):
                    H_l = d.hist(tr_l)
                    H_r = nd.H - H_l
                else:
                    H_r = d.hist(tr_r)
                    H_l = nd.H - H_r
            kids = (
                _Node(d, tr_l, nd.te[le], nd.depth + 1, H_l),
                _Node(d, tr_r, nd.te[~le], nd.depth + 1, H_r),
            )
            nd.kids[j] = kids
        nd.H = None
        return kids

    def _walk(self, start: _Node, allowed: np.ndarray, out: tuple[list, list, list]) -> None:
        """Append the preorder of the subtree grown from ``start`` on ``allowed`` to ``out``."""
        nodes, feat, corr = out
        stack = [start]
        while stack:
            nd = stack.pop()
            best = None if nd.leaf else self._best(nd, allowed)
            nodes.append(nd)
            if best is None:
                nd.H = None
                feat.append(-1)
                corr.append(nd.correct)
                continue
            feat.append(best[0])
            corr.append(0)
            left, right = self._kids(nd, *best)
            stack += (right, left)

    def _without(self, view: _View, f: int, g: int) -> _View:
        """``view``'s tree re-grown under its topmost ``f`` splits on the current set - ``g``."""
        allowed = self.S.copy()
        allowed[g] = False
        out: tuple[list, list, list] = ([], [], [])
        nodes, feat, corr = out
        last = 0
        for i in np.flatnonzero(view.feat == f).tolist():
            if i < last:
                continue  # inside a subtree already re-grown
            nodes += view.nodes[last:i]
            feat += view.feat[last:i].tolist()
            corr += view.corr[last:i].tolist()
            self._walk(view.nodes[i], allowed, out)
            last = view.end[i]
        nodes += view.nodes[last:]
        feat += view.feat[last:].tolist()
        corr += view.corr[last:].tolist()
        return _View(nodes, feat, corr, len(allowed))

    def round(self, S: np.ndarray) -> np.ndarray:
        """Correct test predictions of each feature's drop from ``S`` (last entry: of ``S``).

        ``S`` may only lose features between calls; each loss updates the kept trees.
        """
        if self.cur is None:
            self.S = S.copy()
            out: tuple[list, list, list] = ([], [], [])
            self._walk(self.root, self.S, out)
            self.cur = _View(*out, len(S))
        for f in np.flatnonzero(self.S & ~S).tolist():
            if self.cur.counts[f] and f not in self.views:
                self.views[f] = self._without(self.cur, f, f)
            self.S[f] = False
            if self.cur.counts[f]:
                self.cur = self.views[f]  # the tree of S - f is the new current tree
            self.views.pop(f, None)
            for g, view in list(self.views.items()):
                if not self.cur.counts[g]:
                    del self.views[g]  # g's drop now costs nothing
                elif view.counts[f]:
                    self.views[g] = self._without(view, f, g)
        for g in np.flatnonzero(self.cur.counts).tolist():
            if g not in self.views:
                self.views[g] = self._without(self.cur, g, g)
        res = np.full(len(S) + 1, self.cur.correct, dtype=np.int64)
        for g, view in self.views.items():
            res[g] = view.correct
        return res

    def prune(self) -> None:
        """Forget memo branches that split on dropped features (they can never recur)."""
        stack = [self.root]
        while stack:
            nd = stack.pop()
            for j in [j for j in nd.kids if not self.S[j]]:
                del nd.kids[j]
            for kids in nd.kids.values():
                stack += kids


def remote_round(fold: FoldTrees, d: TreeData, S: np.ndarray) -> tuple[FoldTrees, np.ndarray, int]:
    fold.d, before = d, d.n_hist
    return fold, fold.round(S), d.n_hist - before


def plain_candidates(
    d: TreeData, folds: Folds, S: np.ndarray, cands: list[int]
) -> tuple[np.ndarray, int]:
    before = d.n_hist
    out = np.zeros((len(cands), len(folds)), dtype=np.int64)
    for i, g in enumerate(cands):
        allowed = S.copy()
        if g >= 0:
            allowed[g] = False
        for k, (tr, te) in enumerate(folds):
            out[i, k] = grow(d, tr, te, allowed)[0]
    return out, d.n_hist - before
