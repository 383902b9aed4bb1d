"""Small checks and codings shared by every layer (no afd_bench imports).

``is_integer`` is the one "an integer, not a bool" test parameter checks use;
``is_number`` the same for real numbers; ``rank_codes`` maps each column's distinct values
to 0..V-1 in sorted order, the integer coding discrete learners need.
"""

from __future__ import annotations

from typing import Any, TypeGuard

import numpy as np


def is_integer(value: Any) -> TypeGuard[int | np.integer]:
    """Whether ``value`` is an int or a numpy integer (``True`` and ``False`` are not)."""
    return isinstance(value, int | np.integer) and not isinstance(value, bool)


def is_number(value: Any) -> bool:
    """Whether ``value`` is a real number: int, float or numpy's (booleans are not)."""
    return isinstance(value, int | float | np.integer | np.floating) and not isinstance(value, bool)


def rank_codes(X: np.ndarray, dtype: Any = np.int64) -> np.ndarray:
    """Each column's values replaced by their rank among the column's distinct values."""
    X = np.asarray(X)
    out = np.empty(X.shape, dtype=dtype)
    for j in range(X.shape[1]):
        out[:, j] = np.unique(X[:, j], return_inverse=True)[1].ravel()
    return out
