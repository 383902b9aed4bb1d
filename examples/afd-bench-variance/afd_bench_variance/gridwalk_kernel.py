"""``gridwalk`` as a compiled kernel (``afd_bench.domains.kernel``): the same game, flat state.

``afd_bench_variance.gridwalk`` is the reference; these numba functions play the same game
so that afd_bench's tabular solvers can play whole episodes in compiled code.  They are
compiled with the contract's signatures (``RESET``, ``STEP``, ``OBSERVE``) and keep the
grid's parameters in the state, so one compiled set serves every grid.

State layout (``int64``)::

    0 STATUS, 1 SUCCESS, 2 X, 3 Y, 4 T (steps taken), 5 SIZE, 6 MAX_STEPS,
    7 ... 7 + MAX_STEPS: NOISE, each step's distractor code (lamp = code & 1,
    vane = code >> 1), drawn by ``reset`` as the Env draws its own, so ``step`` draws nothing.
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
    TERMINATED,
    TRUNCATED,
    Kernel,
)

from afd_bench_variance.gridwalk import DX, DY, GOAL_REWARD, N_CODES, STEP_REWARD

X, Y, T, SIZE, MAX_STEPS, NOISE = 2, 3, 4, 5, 6, 7
_DX = np.array(DX, dtype=np.int64)
_DY = np.array(DY, dtype=np.int64)


@numba.njit(RESET, cache=True)
def reset(s, exploring):
    s[STATUS] = RUNNING
    s[SUCCESS] = 0
    s[T] = 0
    n = s[SIZE]
    if exploring:
        goal = n // 2
        k = np.random.randint(0, n * n - 1)  # a cell, skipping the goal's
        if k >= goal * (n + 1):
            k += 1
        s[X], s[Y] = k % n, k // n
    else:
        s[X], s[Y] = 0, 0
    for i in range(s[MAX_STEPS] + 1):
        s[NOISE + i] = np.random.randint(0, N_CODES)


@numba.njit(STEP, cache=True)
def step(s, a):
    last, goal = s[SIZE] - 1, s[SIZE] // 2
    s[X] = min(max(s[X] + _DX[a], 0), last)
    s[Y] = min(max(s[Y] + _DY[a], 0), last)
    s[T] += 1
    if s[X] == goal and s[Y] == goal:
        s[STATUS] = TERMINATED
        s[SUCCESS] = 1
        return GOAL_REWARD
    if s[T] >= s[MAX_STEPS]:
        s[STATUS] = TRUNCATED
    return STEP_REWARD


@numba.njit(OBSERVE, cache=True)
def observe(s, features, out):
    code = s[NOISE + s[T]]
    for i in range(features.size):
        f = features[i]
        if f == 0:
            out[i] = s[X]
        elif f == 1:
            out[i] = s[Y]
        elif f == 2:
            out[i] = code & 1
        else:
            out[i] = code >> 1


def kernel(size: int, max_steps: int) -> Kernel:
    """The kernel of a ``size`` x ``size`` grid with episodes of ``max_steps`` steps."""
    state = np.zeros(NOISE + max_steps + 1, dtype=np.int64)
    state[SIZE], state[MAX_STEPS] = size, max_steps

    def state_of(env) -> np.ndarray:
        s = state.copy()
        s[X], s[Y], s[T] = env._x, env._y, env._t
        s[NOISE:] = env._noise
        return s

    return Kernel(state, reset, step, observe, state_of)
