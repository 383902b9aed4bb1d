"""Map a full observation to the abstract state of a feature subset.

When the product of the chosen features' cardinalities is at most ``dense_limit`` the
abstract state is a mixed-radix integer (``index``), so tables can be plain arrays.
Otherwise the key is a 64-bit BLAKE2b digest of the chosen values: the raw Frogger space has
~10^200 states, so only visited states may be stored.  With 2 million stored states the chance
of any digest collision is about 1e-7.
"""

from __future__ import annotations

import hashlib
from collections.abc import Sequence

import numpy as np

DENSE_LIMIT = 1 << 22


class Abstraction:
    """Abstract-state keys for the features ``features`` (indices into the observation)."""

    def __init__(self, cardinalities: Sequence[int], features: Sequence[int] | None = None,
                 dense_limit: int = DENSE_LIMIT):
        card = np.asarray(cardinalities, dtype=np.int64)
        idx = np.arange(len(card)) if features is None else np.asarray(features, dtype=np.int64)
        if idx.size and (idx.min() < 0 or idx.max() >= len(card)):
            raise ValueError(f"feature indices {idx.tolist()} out of range 0..{len(card) - 1}")
        self.features = idx
        self.cardinalities = card[idx]
        size = 1
        for c in self.cardinalities.tolist():
            size *= int(c)
        self.n_states = size
        self.dense = size <= dense_limit
        if self.dense:
            radix = np.ones(len(idx), dtype=np.int64)
            for i in range(len(idx) - 2, -1, -1):
                radix[i] = radix[i + 1] * self.cardinalities[i + 1]
            self._radix = radix
        self._all = features is None

    def key(self, obs: np.ndarray) -> int:
        """The abstract state of ``obs``: a dense index, or a 64-bit digest when hashed."""
        sub = obs if self._all else obs[self.features]
        if self.dense:
            return int(np.dot(sub, self._radix))
        data = np.ascontiguousarray(sub, dtype=np.uint8 if self.cardinalities.max() < 256
                                    else np.int64).tobytes()
        return int.from_bytes(hashlib.blake2b(data, digest_size=8).digest(), "little")

    def keys(self, obs: np.ndarray) -> np.ndarray:
        """Dense indices of many observations (rows); only for dense abstractions."""
        if not self.dense:
            return np.array([self.key(o) for o in obs], dtype=np.uint64)
        sub = obs if self._all else obs[:, self.features]
        return sub.astype(np.int64) @ self._radix
