"""The Q-table of the compiled path: plain arrays that numba code reads and grows in place.

The same table as ``solvers.qtable.QTable`` (dense when the abstract space is small, else a
hash of visited states capped at ``max_entries``), laid out for compiled code: ``q`` and ``n``
are ``(rows, actions)`` arrays, ``meta`` holds the counters, and a hashed table maps a state's
key to its row by open addressing (``slots`` / ``slot_keys``, at most half full).  Keys are
the ``Abstraction``'s exact mixed-radix index where the space fits 63 bits; beyond that a
64-bit hash of the chosen values (FNV-1a with a final mix), with the same collision odds as
the Python path's digest.  The table grows between episodes, from Python (``ensure_room``):
compiled code only ever fills rows it was given.
"""

from __future__ import annotations

import numba
import numpy as np
from numba import types

from afd_bench.abstraction import Abstraction

#: ``meta`` slots: rows in use, whether a new state was refused, dense (0/1), the cap on
#: stored states, and the rows allocated
ROWS, FULL, DENSE, MAX_ENTRIES, CAPACITY = range(5)
_EMPTY = -1

I64 = types.int64[::1]
Q2 = types.float64[:, ::1]
N2 = types.int64[:, ::1]


@numba.njit(cache=True, inline="always")
def state_key(values, radix, exact):
    """The key of an abstract state from its feature values (see the module docstring)."""
    if exact:
        k = 0
        for i in range(values.size):
            k += values[i] * radix[i]
        return k
    h = np.uint64(0xCBF29CE484222325)
    for i in range(values.size):
        h = (h ^ np.uint64(values[i] & 0xFFFFFFFF)) * np.uint64(0x100000001B3)
    h ^= h >> np.uint64(33)
    h *= np.uint64(0xFF51AFD7ED558CCD)
    h ^= h >> np.uint64(33)
    return np.int64(h)


@numba.njit(cache=True, inline="always")
def _slot(key, mask):
    h = np.uint64(key) * np.uint64(0x9E3779B97F4A7C15)
    return np.int64(h >> np.uint64(16)) & mask


@numba.njit(cache=True, inline="always")
def find_row(key, meta, slots, slot_keys, create):
    """The row of state ``key``; creates it when ``create`` and the cap allows (else -1)."""
    if meta[DENSE]:
        return key
    mask = slots.size - 1
    h = _slot(key, mask)
    while slots[h] != _EMPTY:
        if slot_keys[h] == key:
            return slots[h]
        h = (h + 1) & mask
    if not create:
        return -1
    if meta[ROWS] >= meta[MAX_ENTRIES]:
        meta[FULL] = 1
        return -1
    row = meta[ROWS]
    slots[h] = row
    slot_keys[h] = key
    meta[ROWS] = row + 1
    return row


@numba.njit(types.void(I64, I64, I64, I64), cache=True)
def _rehash(old_slots, old_keys, slots, slot_keys):
    mask = slots.size - 1
    for i in range(old_slots.size):
        if old_slots[i] != _EMPTY:
            h = _slot(old_keys[i], mask)
            while slots[h] != _EMPTY:
                h = (h + 1) & mask
            slots[h] = old_slots[i]
            slot_keys[h] = old_keys[i]


class CompiledTable:
    """A Q-table over an abstraction, as arrays for compiled code (see the module docstring).

    ``aux`` is scratch space of the table's shape for the solvers (first-visit marks).
    """

    def __init__(
        self, abstraction: Abstraction, n_actions: int, max_entries: int, init: float = 0.0
    ):
        self.abstraction = abstraction
        self.n_actions = int(n_actions)
        self.init = float(init)
        self.features = np.ascontiguousarray(abstraction.features, dtype=np.int64)
        self.radix = np.ascontiguousarray(abstraction._radix, dtype=np.int64)
        self.exact = bool(abstraction.exact)
        self.meta = np.zeros(5, dtype=np.int64)
        self.meta[DENSE] = int(abstraction.dense)
        self.meta[MAX_ENTRIES] = int(max_entries)
        rows = abstraction.n_states if abstraction.dense else min(1024, int(max_entries))
        self._allocate(rows)
        self.slots = np.full(1 if abstraction.dense else _pow2(2 * rows), _EMPTY, dtype=np.int64)
        self.slot_keys = np.zeros(self.slots.size, dtype=np.int64)

    def _allocate(self, rows: int) -> None:
        self.q = np.full((rows, self.n_actions), self.init)
        self.n = np.zeros((rows, self.n_actions), dtype=np.int64)
        self.aux = np.zeros((rows, self.n_actions), dtype=np.int64)
        self.meta[CAPACITY] = rows

    @property
    def dense(self) -> bool:
        return bool(self.meta[DENSE])

    @property
    def full(self) -> bool:
        """Whether a new state was refused because the table held ``max_entries`` states."""
        return bool(self.meta[FULL])

    def room(self) -> int:
        """New states the table can take before it must grow (dense: unlimited)."""
        if self.dense:
            return 1 << 62
        return int(self.meta[CAPACITY] - self.meta[ROWS])

    def ensure_room(self, rows: int) -> None:
        """Grow a hashed table so that ``rows`` more states fit (up to the cap)."""
        if self.dense or self.room() >= rows:
            return
        cap = int(self.meta[CAPACITY])
        used = int(self.meta[ROWS])
        want = min(max(cap * 3 // 2, used + rows), int(self.meta[MAX_ENTRIES]))
        if want <= cap:
            return  # at the cap: compiled code refuses new states (``full``)
        q, n = self.q, self.n
        self._allocate(want)
        self.q[:used], self.n[:used] = q[:used], n[:used]
        if self.slots.size < 2 * want:
            slots, keys = self.slots, self.slot_keys
            self.slots = np.full(_pow2(2 * want), _EMPTY, dtype=np.int64)
            self.slot_keys = np.zeros(self.slots.size, dtype=np.int64)
            _rehash(slots, keys, self.slots, self.slot_keys)

    def key(self, obs: np.ndarray) -> int:
        """The key of a full observation's abstract state (as compiled code computes it)."""
        values = np.ascontiguousarray(np.asarray(obs)[self.features], dtype=np.int64)
        return int(state_key(values, self.radix, self.exact))

    def values(self, key: int) -> np.ndarray | None:
        """The Q-values of state ``key``, or None when it was never stored."""
        if self.dense:
            return self.q[key]
        r = int(find_row(np.int64(key), self.meta, self.slots, self.slot_keys, False))
        return None if r < 0 else self.q[r]

    @property
    def size(self) -> int:
        """Policy size: stored state-action values (pairs visited at least once)."""
        rows = self.n if self.dense else self.n[: int(self.meta[ROWS])]
        return int(np.count_nonzero(rows))

    @property
    def n_states(self) -> int:
        """States with at least one stored value."""
        if self.dense:
            return int(np.count_nonzero(self.n.any(axis=1)))
        return int(self.meta[ROWS])


def _pow2(n: int) -> int:
    return 1 << max(int(n) - 1, 1).bit_length()
