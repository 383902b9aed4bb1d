"""Plug-in information measures for integer-coded discrete data, vectorised over columns.

Entropies are in bits and use the empirical (maximum-likelihood) distribution, as WEKA and
most feature-selection papers do.  Joint counts for all columns at once come from a single
``np.bincount`` over offset codes, so a 17,000 x 300 table costs a few milliseconds.
"""

from __future__ import annotations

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
