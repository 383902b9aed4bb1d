"""Seeds: every random choice of a run derives from its seed through ``SeedSequence`` streams.

``child_seed(ss, k)`` is the ``k``-th independent stream of ``ss`` without mutating it
(``SeedSequence.spawn`` would), so the same stream number always gives the same numbers,
whatever was drawn before, in whatever process.
"""

from __future__ import annotations

import numpy as np


def child_seed(seed: np.random.SeedSequence, stream: int) -> np.random.SeedSequence:
    """The ``stream``-th child of ``seed``, without mutating it (unlike ``spawn``)."""
    return np.random.SeedSequence(seed.entropy, spawn_key=(*seed.spawn_key, stream))


def integer_seeds(seed: np.random.SeedSequence, stream: int, n: int) -> tuple[int, ...]:
    """``n`` integer seeds (for ``env.reset(seed=...)``) from stream ``stream`` of ``seed``."""
    rng = np.random.default_rng(child_seed(seed, stream))
    return tuple(int(s) for s in rng.integers(0, 2**31 - 1, size=n))
