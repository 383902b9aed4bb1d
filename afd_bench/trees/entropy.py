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
4. The memo is walked by compiled code (:mod:`afd_bench.trees.entropy_walk`, scores in
   :mod:`afd_bench.trees.entropy_kernel`, the same operations as ``TreeData``'s): a node's
   class counts are counted for its smaller child only (the other is the node's minus it),
   only for columns not constant at its parent, and from the codes that differ from their
   column's most frequent one; large nodes keep their counts between walks, for the splits
   later drops make there.

The fewer features the trees use, the less work is left; with ``split_alpha=None`` the
unpruned trees use most features and the fast path is still exact but saves less
(``benchmarks/bench_c45_greedy.py`` and ``bench_selection.py`` measure both).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.stats import chi2

import afd_bench.trees.entropy_kernel as ek
import afd_bench.trees.entropy_walk as ew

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
        self._XK: np.ndarray | None = None
        self.XK32 = np.zeros((len(y), 0), dtype=np.int32)
        self.sparse: tuple[np.ndarray, ...] = ()
        self.XT = np.ascontiguousarray(X.T, dtype=np.int32)  # a column per row: for splits
        self._data: tuple[Any, ...] | None = None
        self._version = 0  # of the histogram columns
        self.n_hist = 0  # histograms computed: the costly step, reported as "evaluations"

    def compact(self, allowed: np.ndarray) -> None:
        """Histogram columns: the allowed ones (re-packed once a quarter have gone)."""
        n_allowed = int(np.count_nonzero(allowed))
        kept = int(np.count_nonzero(allowed[self.cols]))
        if len(self.cols) and kept == n_allowed and 4 * n_allowed > 3 * len(self.cols):
            return
        cols = np.flatnonzero(allowed)
        self.cols = cols
        off = np.arange(len(cols), dtype=np.int32) * (self.V * self.C)
        self.XK32 = self.X[:, cols].astype(np.int32) * self.C + off
        self._XK = None
        self._version += 1
        # by row, the keys of the codes other than their column's most frequent one
        codes = self.X[:, cols]
        modes = np.array([np.bincount(c).argmax() if len(c) else 0 for c in codes.T], np.int64)
        other = codes != modes
        ptr = np.concatenate([[0], np.cumsum(other.sum(axis=1))]).astype(np.int64)
        self.sparse = (ptr, self.XK32[other], modes)

    @property
    def XK(self) -> np.ndarray:
        """``XK32`` as ``intp`` keys for ``np.bincount`` (made on first use after a re-pack)."""
        if self._XK is None:
            self._XK = self.XK32.astype(np.intp)
        return self._XK

    def kernel_data(self, top: int) -> tuple[Any, ...]:
        """The arrays the compiled walk reads (see :mod:`afd_bench.trees.entropy_kernel`)."""
        key = (self._version, top)
        if self._data is None or self._data[0] != key:
            depth = -1 if self.max_depth is None else int(self.max_depth)
            keep = max(256, len(self.y) // 32)  # nodes whose counts are kept between walks
            params = np.array([self.V, self.C, self.msl, depth, top, keep], dtype=np.int64)
            y = self.y.astype(np.int64, copy=False)
            cols = self.cols.astype(np.int64, copy=False)
            data = (self.XT, self.XK32, y, cols, params, self.nlogn, self.gcrit, *self.sparse)
            self._data = (key, data)
        return self._data[1]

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


class _View:
    """One fold tree in preorder, with its subtree ends, uses per feature and test score.

    ``rows`` holds (memo node, split feature or -1 at a leaf, leaf score) per node.
    """

    __slots__ = ("rows", "end", "counts", "correct")

    def __init__(self, rows, end, counts, correct):
        self.rows, self.end, self.counts, self.correct = rows, end, counts, int(correct)


class FoldTrees:
    """The trees of one fold -- of the current set, and of each used feature's drop.

    Trees are walked through a memo of nodes; dropping a feature ``f`` from a tree re-walks
    only the subtrees under its topmost ``f`` splits (nothing else can change).  The memo is
    a set of arrays walked by compiled code (:mod:`afd_bench.trees.entropy_walk`); a node
    remembers its ``_TOP`` best features and is re-ranked from its samples when they are
    all gone.
    """

    def __init__(self, d: TreeData, tr: np.ndarray, te: np.ndarray):
        self.d = d
        self.top = int(_TOP)
        n, C = len(d.y), d.C
        node = np.zeros((1024, ek.N_FIELDS), dtype=np.int64)
        index = np.uint16 if n <= 2**16 else np.int32  # sample numbers
        trpool = np.zeros(16 * len(tr) + 16, dtype=index)
        tepool = np.zeros(16 * len(te) + 16, dtype=index)
        trpool[: len(tr)], tepool[: len(te)] = tr, te
        node[0, ek.TR_LEN], node[0, ek.TE_LEN] = len(tr), len(te)
        meta = np.zeros(ek.N_COUNTERS, dtype=np.int64)
        meta[ek.M_NODES], meta[ek.M_TR], meta[ek.M_TE] = 1, len(tr), len(te)
        self.m: list[np.ndarray] = [
            node,
            np.zeros((1024, C), dtype=np.int64),  # class counts per node
            np.zeros((1024, 4), dtype=np.int64),  # children per feature, a list per node
            trpool,
            tepool,
            np.zeros(64 * self.top, dtype=np.int32),  # remembered features
            np.zeros(64 * self.top, dtype=np.int32),  # and their thresholds
            np.zeros((0, 0), dtype=np.int32),  # histograms, one row per slot
            np.zeros(1, dtype=np.int64),  # free slots (count, then ids)
            meta,
            np.zeros((0, 0), dtype=np.int64),  # per slot: its non-constant columns
            np.zeros(0, dtype=np.int64),  # and how many
            np.zeros((0, 3), dtype=np.int64),  # per slot: owner, state, last use
        ]
        self._slots(64 + (128 if len(tr) >= 4096 else 32))  # room to keep large nodes' counts
        data = d.kernel_data(self.top)
        ek.init_node(0, node, self.m[1], trpool, tepool, d.y, 0, data[4], d.nlogn, d.gcrit,
                     np.zeros(C))  # fmt: skip
        self._work: tuple[np.ndarray, ...] | None = None
        self.S: np.ndarray = np.zeros(0, dtype=bool)
        self.cur: _View | None = None
        self.views: dict[int, _View] = {}
        self._uses = np.zeros(0, dtype=bool)  # features some kept tree splits on
        self._res = np.zeros(0, dtype=np.int64)  # the last round's result

    def __getstate__(self) -> dict[str, Any]:  # shipped to joblib workers without the data
        return {k: v for k, v in self.__dict__.items() if k != "d"}

    def _slots(self, count: int) -> None:
        """``count`` free histogram slots of the current width (none is in use between calls)."""
        ncols = len(self.d.cols)
        dtype = np.uint16 if len(self.d.y) < 2**16 else np.int32  # counts of at most n
        self.m[7] = np.zeros((count, ncols * self.d.V * self.d.C), dtype=dtype)
        self.m[8] = np.concatenate([[count], np.arange(count)]).astype(np.int64)
        self.m[10] = np.zeros((count, ncols), dtype=np.int64)
        self.m[11] = np.zeros(count, dtype=np.int64)
        self.m[12] = np.zeros((count, 3), dtype=np.int64)
        self.m[0][: self.m[9][ek.M_NODES], ek.HSLOT] = -1

    def _enlarge(self, status: int) -> None:
        m = self.m
        if status == ek.FULL_SLOTS:
            self._slots(2 * len(m[7]))
            return
        self._slots(len(m[7]))  # an interrupted walk leaves histograms behind: free them
        grow = {ek.FULL_NODES: (0, 1), ek.FULL_KIDS: (2,), ek.FULL_TR: (3,), ek.FULL_TE: (4,),
                ek.FULL_RK: (5, 6)}[status]  # fmt: skip
        for k in grow:
            self._grow(k, len(m[k]))

    def _grow(self, k: int, extra: int) -> None:
        old = self.m[k]
        new = np.empty((len(old) + extra, *old.shape[1:]), dtype=old.dtype)
        new[: len(old)] = old
        self.m[k] = new

    def _reserve(self) -> None:
        """Room for a typical call, so that walks are seldom interrupted and repeated."""
        m, meta = self.m, self.m[9]
        wanted = (
            (0, meta[ek.M_NODES], 4096),
            (1, meta[ek.M_NODES], 4096),
            (2, meta[ek.M_KIDS], 2048),
            (3, meta[ek.M_TR], 8 * m[0][0, ek.TR_LEN] + 16),
            (4, meta[ek.M_TE], 8 * m[0][0, ek.TE_LEN] + 16),
            (5, meta[ek.M_RK], 2048 * self.top),
            (6, meta[ek.M_RK], 2048 * self.top),
        )
        for k, used, margin in wanted:
            if len(m[k]) - used < margin:
                self._grow(k, max(len(m[k]), 2 * margin))

    def _call(self, kernel: Any, *args: Any) -> _View:
        data = self.d.kernel_data(self.top)
        ncols = len(self.d.cols)
        if self.m[10].shape[1] != ncols or self._work is None:
            self._slots(len(self.m[7]))
            C = self.d.C
            self._work = (np.zeros(C), np.zeros(ncols, np.int64), np.zeros(ncols, np.int64),
                          np.zeros(ncols))  # fmt: skip
        work = self._work
        self._reserve()
        before = int(self.m[9][ek.M_HIST])
        while True:
            status, view = kernel(*args, tuple(self.m), data, work)
            if status == ek.OK:
                break
            self._enlarge(status)
        self.d.n_hist += int(self.m[9][ek.M_HIST]) - before
        return _View(*view)

    def _without(self, view: _View, f: int, g: int) -> _View:
        """``view``'s tree re-grown under its topmost ``f`` splits on the current set - ``g``."""
        return self._call(ew.without, view.rows, view.end, f, g, self.S)

    def round(self, S: np.ndarray) -> np.ndarray:
        """Correct test predictions of each feature's drop from ``S`` (last entry: of ``S``).

        ``S`` may only lose features between calls; each loss updates the kept trees.
        """
        if self.cur is None:
            self.S = S.copy()
            self.cur = self._call(ew.grow_view, 0, self.S)
        elif not (self._uses & ~S).any():  # no kept tree uses a dropped feature: no change
            self.S &= S
            return self._res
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
        self._uses = self.cur.counts > 0
        for g, view in self.views.items():
            res[g] = view.correct
            self._uses |= view.counts > 0
        self._res = res
        return res

    def prune(self) -> None:
        """Forget memo branches that split on dropped features (they can never recur)."""
        ew.prune(self.m[0], self.m[2], self.m[9], self.S)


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
