"""The ``chain`` MDP as a compiled kernel (``afd_bench.domains.kernel``): same game, flat state.

State layout: ``[status, success, position, lap parity, t, max_steps]``.
"""

from __future__ import annotations

import numba
import numpy as np

from afd_bench.domains.kernel import (
    OBSERVE,
    RESET,
    RUNNING,
    STATUS,
    STEP,
    SUCCESS,
    TRUNCATED,
    Kernel,
)

POS, LAP, T, MAX_STEPS = 2, 3, 4, 5
_ROW = np.array((1, 0, 0, 1, 0), dtype=np.int64)  # chain.ROW: D, U, U, D, U
_COLUMN = np.array((2, 1, 2, 0, 0), dtype=np.int64)
_NEXT = np.array(((1, 2), (2, 0), (3, 0), (4, 0), (1, 3)), dtype=np.int64)
_REWARD_STATE, _REWARD_ACTION, _N_POS = 2, 0, 5


@numba.njit(RESET, cache=True)
def reset(s, exploring):
    s[STATUS] = RUNNING
    s[SUCCESS] = 0
    s[T] = 0
    if exploring:
        k = np.random.randint(0, 2 * _N_POS)
        s[POS], s[LAP] = k % _N_POS, k // _N_POS
    else:
        s[POS], s[LAP] = 0, 0


@numba.njit(STEP, cache=True)
def step(s, a):
    reward = 0.0
    if s[POS] == _REWARD_STATE and a == _REWARD_ACTION:
        reward = 1.0
        s[LAP] ^= 1
    s[POS] = _NEXT[s[POS], a]
    s[T] += 1
    if s[T] >= s[MAX_STEPS]:
        s[STATUS] = TRUNCATED
    return reward


@numba.njit(OBSERVE, cache=True)
def observe(s, features, out):
    for i in range(features.size):
        f = features[i]
        out[i] = _ROW[s[POS]] if f == 0 else (_COLUMN[s[POS]] if f == 1 else s[LAP])


def kernel(max_steps: int) -> Kernel:
    """The kernel of a chain with episodes of ``max_steps`` steps."""
    state = np.zeros(6, dtype=np.int64)
    state[MAX_STEPS] = max_steps

    def state_of(env) -> np.ndarray:
        s = state.copy()
        s[POS], s[LAP], s[T] = env._s, env._lap, env._t
        return s

    return Kernel(state, reset, step, observe, state_of)
