"""Plug-in information measures for integer-coded discrete data, vectorised over columns.

Entropies are in bits and use the empirical (maximum-likelihood) distribution, as WEKA and
most feature-selection papers do.  Joint counts for all columns at once come from a single
``np.bincount`` over offset codes; ``ColumnInformation`` serves mRMR's many calls against
the columns themselves with compiled counting.
"""

from __future__ import annotations

import numba
import numpy as np


def _entropy_from_counts(counts: np.ndarray, axis: int = -1) -> np.ndarray:
    total = counts.sum(axis=axis, keepdims=True)
    with np.errstate(divide="ignore", invalid="ignore"):
        p = np.where(total > 0, counts / np.maximum(total, 1), 0.0)
        logp = np.where(p > 0, np.log2(np.where(p > 0, p, 1.0)), 0.0)
    return -(p * logp).sum(axis=axis)


def entropy(x: np.ndarray) -> float:
    """Entropy H(x) of one integer-coded column."""
    return float(_entropy_from_counts(np.bincount(np.asarray(x, dtype=np.int64))))


def column_entropies(X: np.ndarray) -> np.ndarray:
    """H(X_j) for every column j."""
    X = np.asarray(X, dtype=np.int64)
    k = int(X.max()) + 1 if X.size else 1
    p = X.shape[1]
    counts = np.bincount((X + np.arange(p) * k).ravel(), minlength=p * k).reshape(p, k)
    return _entropy_from_counts(counts)


def joint_entropies(X: np.ndarray, y: np.ndarray) -> np.ndarray:
    """H(X_j, y) for every column j of ``X`` against one column ``y``."""
    X = np.asarray(X, dtype=np.int64)
    y = np.asarray(y, dtype=np.int64)
    kx = int(X.max()) + 1 if X.size else 1
    ky = int(y.max()) + 1 if y.size else 1
    p = X.shape[1]
    codes = X * ky + y[:, None] + np.arange(p) * (kx * ky)
    counts = np.bincount(codes.ravel(), minlength=p * kx * ky).reshape(p, kx * ky)
    return _entropy_from_counts(counts)


def mutual_information(X: np.ndarray, y: np.ndarray) -> np.ndarray:
    """I(X_j; y) = H(X_j) + H(y) - H(X_j, y) for every column j (bits, >= 0)."""
    mi = column_entropies(X) + entropy(y) - joint_entropies(X, y)
    return np.maximum(mi, 0.0)


@numba.njit(cache=True)
def _joint_counts(ptr, cols, codes, modes, y, kx, ky, cy):
    """Counts of (X_j, y) for every column j, from the codes that differ from each mode."""
    p = modes.shape[0]
    counts = np.zeros((p, kx * ky), dtype=np.int64)
    for i in range(ptr.shape[0] - 1):
        b = y[i]
        for e in range(ptr[i], ptr[i + 1]):
            counts[cols[e], codes[e] * ky + b] += 1
    for j in range(p):
        m = modes[j]
        for b in range(ky):
            rest = 0
            for a in range(kx):
                if a != m:
                    rest += counts[j, a * ky + b]
            counts[j, m * ky + b] = cy[b] - rest
    return counts


class ColumnInformation:
    """``mutual_information(X, X[:, j])`` for many ``j``: the same numbers, counted faster.

    ``column_entropies(X)`` is computed once, and the joint counts come from the codes that
    differ from their column's most frequent one (the rest follow from the totals); the
    counts are the integers ``np.bincount`` gives, and the entropies are computed from them
    by the same numpy code, so the results are identical.
    """

    def __init__(self, X: np.ndarray):
        self.X = np.asarray(X, dtype=np.int64)
        self.exact = bool(self.X.size) and int(self.X.min()) >= 0
        if not self.exact:
            return
        self.h = column_entropies(self.X)
        self.kx = int(self.X.max()) + 1
        self.modes = np.array([np.bincount(c).argmax() for c in self.X.T], dtype=np.int64)
        other = self.X != self.modes
        self.ptr = np.concatenate([[0], np.cumsum(other.sum(axis=1))]).astype(np.int64)
        rows, cols = np.nonzero(other)
        self.cols = cols.astype(np.int64)
        self.codes = self.X[rows, cols]

    def with_column(self, j: int) -> np.ndarray:
        """``mutual_information(X, X[:, j])``."""
        y = self.X[:, j]
        if not self.exact:
            return mutual_information(self.X, y)
        ky = int(y.max()) + 1
        cy = np.bincount(y, minlength=ky)
        counts = _joint_counts(self.ptr, self.cols, self.codes, self.modes, y, self.kx, ky, cy)
        mi = self.h + entropy(y) - _entropy_from_counts(counts)
        return np.maximum(mi, 0.0)
