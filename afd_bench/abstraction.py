"""Map a full observation to the abstract state of a feature subset.

The key of an abstract state is its mixed-radix index over the chosen features whenever the
state count fits in 63 bits (exact: no two states share a key).  When that count is at most
``dense_limit`` too, tables are plain arrays indexed by it (``dense``); otherwise they store
only visited states in a hash (Pong's full space: 6 million states).  Beyond 63 bits the key
is a 64-bit BLAKE2b digest of the chosen values: the raw Frogger space has ~10^150 states, and
with 2 million stored states the chance of any digest collision is about 1e-7.

``key`` runs once per environment step, so it is plain-integer arithmetic on ``tolist()``
values: several times faster than numpy calls on arrays of five elements.
"""

from __future__ import annotations

import hashlib
from collections.abc import Sequence

import numpy as np

DENSE_LIMIT = 1 << 22


class Abstraction:
    """Abstract-state keys for the features ``features`` (indices into the observation)."""

    def __init__(
        self,
        cardinalities: Sequence[int],
        features: Sequence[int] | None = None,
        dense_limit: int = DENSE_LIMIT,
    ):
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
        self.exact = size < 2**63
        radix = [1] * len(idx)
        if self.exact:
            for i in range(len(idx) - 2, -1, -1):
                radix[i] = radix[i + 1] * int(self.cardinalities[i + 1])
        self._radix = np.asarray(radix, dtype=np.int64)
        self._pairs = list(zip(idx.tolist(), radix, strict=True))
        self._wide = bool(self.cardinalities.size) and int(self.cardinalities.max()) >= 256

    def key(self, obs: np.ndarray) -> int:
        """The abstract state of ``obs``: its exact index, or a 64-bit digest (see above)."""
        if self.exact:
            values = obs.tolist()
            k = 0
            for f, r in self._pairs:
                k += values[f] * r
            return k
        sub = np.ascontiguousarray(obs[self.features], dtype=np.int64 if self._wide else np.uint8)
        return int.from_bytes(hashlib.blake2b(sub.tobytes(), digest_size=8).digest(), "little")

    def keys(self, obs: np.ndarray) -> np.ndarray:
        """Keys of many observations (rows), vectorised where they are exact indices."""
        if not self.exact:
            return np.array([self.key(o) for o in obs], dtype=np.uint64)
        return np.asarray(obs)[:, self.features].astype(np.int64) @ self._radix
