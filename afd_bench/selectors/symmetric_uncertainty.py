"""Symmetric uncertainty between discrete columns and a class, as WEKA's ``CfsSubsetEval``.

The correlations CFS (``afd_bench.selectors.cfs``) scores subsets with: feature-class
correlations up front, feature-feature correlations lazily, one feature against all others at
a time, from bit-packed value indicators (joint counts are popcounts of ANDed bit sets), and
cached.  Subset merits are summed in WEKA's order for subsets up to 64 features.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from afd_bench.validation import rank_codes

_SMALL = 1e-6  # weka.core.Utils.SMALL: tolerance of Utils.eq
_BITSET_LIMIT = 256 * 2**20  # (values x samples) above which joint counts use bincount instead
_CHUNK_BYTES = 32 * 2**20  # scratch memory of one AND/popcount block
_EXACT_ORDER_MAX = 64  # subsets up to this size are summed in WEKA's order (else algebraically)


def _nlogn(counts: np.ndarray) -> np.ndarray:
    """WEKA's ``lnFunc``: n ln n, and 0 for n <= 0."""
    c = np.asarray(counts, dtype=np.float64)
    out = np.zeros_like(c)
    pos = c > 0
    out[pos] = c[pos] * np.log(c[pos])
    return out


def dense_codes(X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Non-negative codes and per-column cardinalities; sparse or negative codes are remapped."""
    X = np.asarray(X, dtype=np.int64)
    if X.shape[0] == 0:
        return X, np.ones(X.shape[1], dtype=np.int64)
    lo, hi = X.min(axis=0), X.max(axis=0)
    bad = np.flatnonzero((lo < 0) | (hi >= 64))
    if bad.size:
        X = X.copy()
        X[:, bad] = rank_codes(X[:, bad])
        hi = X.max(axis=0)
    return X, hi + 1


class SymmetricUncertainty:
    """Symmetric uncertainty between discrete columns and a class, as WEKA's CfsSubsetEval.

    ``class_corr`` holds SU(feature, class) for every feature; ``column(e)`` gives
    SU(e, every feature), computed on first use and cached.  Both are float32 like WEKA's
    correlation matrix.  Shared by ``cfs`` and ``cfs-voting`` (one instance per teacher).
    """

    def __init__(self, X: np.ndarray, y: np.ndarray, card: np.ndarray | None = None):
        if card is None:
            X, card = dense_codes(X)
        self.X = np.asarray(X, dtype=np.int64)
        self.card = np.asarray(card, dtype=np.int64)
        self.n, self.p = self.X.shape
        self.offsets = np.concatenate(([0], np.cumsum(self.card)))
        self.y = np.unique(np.asarray(y), return_inverse=True)[1].reshape(-1).astype(np.int64)
        self.y_card = int(self.y.max()) + 1 if self.n else 1
        self._words = -(-self.n // 64)
        self._bits = None
        if int(self.offsets[-1]) * self.n <= _BITSET_LIMIT:  # bounds the one-hot scratch too
            self._bits = self._bitsets(self.X, self.card)
            value_counts = np.bitwise_count(self._bits).sum(axis=1, dtype=np.int64)
        else:
            value_counts = np.concatenate(
                [np.bincount(self.X[:, g], minlength=c) for g, c in enumerate(self.card)]
            )
        self._marg = (
            np.add.reduceat(_nlogn(value_counts), self.offsets[:-1]) if self.p else np.zeros(0)
        )
        self._nlnn = float(_nlogn(self.n))
        self._cols: dict[int, np.ndarray] = {}
        y_marg = float(_nlogn(np.bincount(self.y, minlength=self.y_card)).sum())
        fast_y = self._bits_pay(self.y_card) and self.y_card * self.n <= _BITSET_LIMIT
        joint = self._joint(
            self.y, self.y_card, self._bitsets(self.y[:, None], [self.y_card]) if fast_y else None
        )
        # WEKA correlates (feature, class): the feature is the row attribute.
        su = self._su(self._marg, np.full(self.p, y_marg), joint)
        self.class_corr = np.where(np.abs(su) < _SMALL, 0.0, su).astype(np.float32)

    def _bitsets(self, codes: np.ndarray, card: Any) -> np.ndarray:
        """One row of packed bits per (column, value): bit r says sample r has that value."""
        card = np.asarray(card, dtype=np.int64)
        offsets = np.concatenate(([0], np.cumsum(card)))
        rows = np.zeros((int(offsets[-1]), self._words * 8), dtype=np.uint8)
        small = codes.astype(np.uint16 if card.max(initial=1) <= 2**16 else np.int64)
        for c in np.unique(card):  # columns of one cardinality at a time, in bounded blocks
            same = np.flatnonzero(card == c)
            step = max(1, _CHUNK_BYTES // max(1, int(c) * self.n))
            for lo in range(0, same.size, step):
                cols = same[lo : lo + step]
                onehot = small[:, cols].T[:, None, :] == np.arange(c, dtype=small.dtype)[:, None]
                packed = np.packbits(onehot.reshape(cols.size * int(c), self.n), axis=1)
                at = (offsets[cols][:, None] + np.arange(c)).ravel()
                rows[at, : packed.shape[1]] = packed
        return rows.view(np.uint64)

    def _bits_pay(self, ca: int) -> bool:
        """Whether AND/popcount beats counting codes for a ``ca``-valued column (word ops)."""
        return (
            self._bits is not None
            and ca * self._bits.shape[0] * self._words <= 4 * self.p * self.n + 4096
        )

    def _joint(self, a: np.ndarray, ca: int, bits_a: np.ndarray | None) -> np.ndarray:
        """Sum of n ln n over the joint counts of codes ``a`` with each feature."""
        bits = self._bits
        if bits is not None and bits_a is not None and self._bits_pay(ca):
            total = bits.shape[0]
            step = max(1, _CHUNK_BYTES // max(1, total * self._words * 8))
            cells = np.empty((ca, total), dtype=np.float64)
            for lo in range(0, ca, step):
                block = bits_a[lo : lo + step, None, :] & bits[None, :, :]
                cells[lo : lo + step] = _nlogn(np.bitwise_count(block).sum(axis=2, dtype=np.int64))
            return np.add.reduceat(cells.sum(axis=0), self.offsets[:-1])
        out = np.empty(self.p)
        for g, cg in enumerate(self.card):
            codes = a * int(cg) + self.X[:, g]
            if ca * int(cg) <= 4 * self.n + 64:
                counts = np.bincount(codes, minlength=ca * int(cg))
            else:
                counts = np.unique(codes, return_counts=True)[1]
            out[g] = _nlogn(counts).sum()
        return out

    def _su(self, rows: np.ndarray, cols: np.ndarray, joint: np.ndarray) -> np.ndarray:
        """``ContingencyTables.symmetricalUncertainty`` from the n ln n sums of a table."""
        col_e = cols - self._nlnn
        row_e = rows - self._nlnn
        info_gain = col_e - (joint - rows)
        degenerate = (np.abs(col_e) < _SMALL) | (np.abs(row_e) < _SMALL)
        with np.errstate(divide="ignore", invalid="ignore"):
            su = 2.0 * (info_gain / (col_e + row_e))
        return np.where(degenerate, 0.0, su)

    def column(self, e: int) -> np.ndarray:
        """SU between feature ``e`` and every feature (float32; WEKA's 0 -> 1.0 rule applied)."""
        col = self._cols.get(e)
        if col is None:
            bits_e = None
            if self._bits is not None:
                bits_e = self._bits[self.offsets[e] : self.offsets[e + 1]]
            joint = self._joint(self.X[:, e], int(self.card[e]), bits_e)
            # WEKA's row attribute of a pair is the one with the larger index.
            larger = np.arange(self.p) > e
            rows = np.where(larger, self._marg, self._marg[e])
            cols = np.where(larger, self._marg[e], self._marg)
            su = self._su(rows, cols, joint)
            col = np.where(np.abs(su) < _SMALL, 1.0, su).astype(np.float32)
            col[e] = 1.0
            self._cols[e] = col
        return col

    @property
    def n_columns(self) -> int:
        """How many feature-vs-all correlation columns have been computed."""
        return len(self._cols)

    def _table(self, anchors: Any) -> np.ndarray:
        """Correlation columns of ``anchors`` as float64 rows (computed if needed)."""
        if len(anchors) == 0:
            return np.zeros((0, self.p))
        return np.stack([self.column(int(f)) for f in anchors]).astype(np.float64)

    def _ordered_merits(self, subsets: np.ndarray, anchors: Any) -> np.ndarray:
        """Merits summed in ``CfsSubsetEval.evaluateSubset``'s order of additions.

        ``subsets`` holds sorted feature indexes, one subset per row; every pair in a row must
        include one of ``anchors`` (the expanded node), whose correlation columns are used.
        """
        n_sub, m = subsets.shape
        rcf = self.class_corr.astype(np.float64)
        anchor = np.full(self.p, -1, dtype=np.int64)
        anchor[np.asarray(anchors, dtype=np.int64)] = np.arange(len(anchors))
        table = self._table(anchors)
        num = np.zeros(n_sub)
        den = np.zeros(n_sub)
        for t in range(m):
            num += rcf[subsets[:, t]]
        for t in range(m):
            den += 1.0
            a = subsets[:, t]
            for u in range(t):
                b = subsets[:, u]
                ia, ib = anchor[a], anchor[b]
                den += 2.0 * np.where(ib >= 0, table[ib, a], table[ia, b])
        return _finish(num, den)

    def merit(self, subset: Any) -> float:
        """CFS merit of one subset of feature indexes."""
        subset = sorted(int(f) for f in subset)
        if len(subset) <= _EXACT_ORDER_MAX:
            return float(
                self._ordered_merits(
                    np.asarray([subset], dtype=np.int64).reshape(1, len(subset)), subset
                )[0]
            )
        block = self._table(subset)[:, subset]
        num = self.class_corr[subset].astype(np.float64).sum()
        den = len(subset) + (block.sum() - np.trace(block))
        return float(_finish(np.asarray([num]), np.asarray([den]))[0])

    def child_merits(self, node: tuple, forward: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Each one-feature addition (or deletion) of ``node``: changed feature, members, merit.

        Children of up to 64 features are summed in WEKA's order; larger ones (backward search
        on wide data) incrementally from the parent's sums, equal up to rounding.
        """
        changed, members = _children(node, self.p, forward)
        if changed.size == 0:
            return changed, members, np.zeros(0)
        if members.shape[1] <= _EXACT_ORDER_MAX:
            return changed, members, self._ordered_merits(members, node)
        parent = np.asarray(node, dtype=np.int64)
        rcf = self.class_corr.astype(np.float64)
        table = self._table(parent)
        block = table[:, parent]
        num_p = rcf[parent].sum()
        den_p = parent.size + (block.sum() - np.trace(block))
        if forward:
            num = num_p + rcf[changed]
            den = den_p + 1.0 + 2.0 * table[:, changed].sum(axis=0)
        else:
            num = num_p - rcf[parent]
            den = den_p - 1.0 - 2.0 * (block.sum(axis=1) - np.diag(block))
        return changed, members, _finish(num, den)


def _finish(num: np.ndarray, den: np.ndarray) -> np.ndarray:
    """Merit num / sqrt(den) with WEKA's guards (absolute values; 0 for an empty subset)."""
    den = np.abs(den)
    with np.errstate(divide="ignore", invalid="ignore"):
        merit = np.where(den == 0.0, 0.0, num / np.sqrt(den))
    return np.abs(merit)


def _children(node: tuple, p: int, forward: bool) -> tuple[np.ndarray, np.ndarray]:
    """Changed feature and sorted member matrix of each one-step neighbour, in index order."""
    parent = np.asarray(node, dtype=np.int64)
    if forward:
        changed = np.setdiff1d(np.arange(p), parent)
        members = np.sort(
            np.column_stack([np.broadcast_to(parent, (changed.size, parent.size)), changed]), axis=1
        )
    else:
        changed = parent
        keep = ~np.eye(parent.size, dtype=bool)
        members = np.broadcast_to(parent, (parent.size, parent.size))[keep]
        members = members.reshape(parent.size, parent.size - 1)
    return changed, members
