"""Pong as a compiled kernel (``afd_bench.domains.kernel``): the same game on one flat state.

``afd_bench.domains.pong`` is the reference; this module plays the same game as numba
functions, so that the tabular solvers play whole Pong episodes inside compiled code.  The
geometry is the reference's (its constants are repeated here, since ``pong`` imports this
module); ``step`` reproduces ``Pong.step`` exactly and ``reset`` the distribution of
``Pong.reset``, ordinary and exploring starts, with numba's ``np.random``.

State layout (``int64``)::

    0 STATUS, 1 SUCCESS (always 0: Pong has no success), 2 PY paddle row, 3 OY opponent row,
    4 BX, 5 BY ball position (half columns, quarter rows), 6 VX, 7 VY its velocity,
    8 T elapsed steps, 9 HITS balls returned,
    10 MAX_STEPS, 11 RANDOM_SERVE (0/1), 12 EXPLORING_SERVE, 13 TRACKER_EPSILON (the bits of
    float64 values, so one compiled function serves every setting),
    14 ... 14 + MAX_STEPS: WANDER, the opponent's random moves (-1, 0, +1) drawn at the
    serve, one per step of the longest game, so ``step`` draws nothing.

An exploring start plays the noisy tracker (``Pong._rollout``) from the serve and keeps one
of the states it visited, uniformly (by reservoir sampling, so it stores no list).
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

PY, OY, BX, BY, VX, VY, T, HITS = 2, 3, 4, 5, 6, 7, 8, 9
MAX_STEPS, RANDOM_SERVE, EXPLORING_SERVE, TRACKER_EPSILON, WANDER = 10, 11, 12, 13, 14

# the reference's geometry (afd_bench.domains.pong)
N_COLS, N_ROWS, X_SUB, Y_SUB = 18, 24, 2, 4
BX_MAX, BY_MAX = N_COLS * X_SUB - 1, N_ROWS * Y_SUB - 1
HALF, OPP_SPEED, CENTRE = 2, 2, N_ROWS // 2
SERVE_BX, SERVE_BY, SERVE_VY = 18, CENTRE * Y_SUB + 1, 2
UP, DOWN = 0, 1
HIT_REWARD = 10.0
#: slopes (quarter rows per step) of the 12 angles of each horizontal direction
SLOPES = np.array((-6, -5, -4, -3, -2, -1, 1, 2, 3, 4, 5, 6), dtype=np.int64)
#: the angle index of each slope, by slope + 6 (slope 0 does not occur)
ANGLE_OF = np.full(13, -1, dtype=np.int64)
ANGLE_OF[SLOPES + 6] = np.arange(SLOPES.size)
#: the slope after our paddle returns the ball, by hit offset + HALF (0: keep the direction)
BOUNCE = np.array((-6, -3, 0, 3, 6), dtype=np.int64)
#: the slopes of a random serve
SERVE_SLOPES = np.array((-4, -3, -2, -1, 1, 2, 3, 4), dtype=np.int64)
#: wander moves per draw (3**20 < 2**32)
WANDER_DIGITS = 20
#: what ``_advance`` reports
NOTHING, HIT, MISSED = 0, 1, 2


# -- the game ----------------------------------------------------------------------------------
@numba.njit(cache=True)
def _param(s, slot):
    """The float64 parameter stored (as its bits) in ``slot``."""
    return s[slot : slot + 1].view(np.float64)[0]


@numba.njit(cache=True)
def _clip_row(y):
    return 0 if y < 0 else (N_ROWS - 1 if y >= N_ROWS else y)


@numba.njit(cache=True)
def _move_opponent(s):
    """Towards the ball's row (at most OPP_SPEED) while it approaches, else a wander move."""
    oy = s[OY]
    if s[VX] > 0:
        d = (s[BY] >> 2) - oy
        return oy + (d if -OPP_SPEED <= d <= OPP_SPEED else (OPP_SPEED if d > 0 else -OPP_SPEED))
    return _clip_row(oy + s[WANDER + min(s[T], s[MAX_STEPS])])


@numba.njit(cache=True)
def _advance(s, a):
    """One step of the game (``Pong._advance``); returns NOTHING, HIT or MISSED."""
    py = _clip_row(s[PY] + (-1 if a == UP else 1))
    s[PY] = py
    oy = _move_opponent(s)
    s[OY] = oy
    bx, by = s[BX] + s[VX], s[BY] + s[VY]
    if by < 0:
        by, s[VY] = -by, -s[VY]
    elif by > BY_MAX:
        by, s[VY] = 2 * BY_MAX - by, -s[VY]
    s[BX], s[BY] = bx, by
    s[T] += 1
    if bx == 0:
        off = (by >> 2) - py
        if off < -HALF or off > HALF:
            return MISSED
        s[VX] = 1
        s[VY] = BOUNCE[off + HALF] if off != 0 else (1 if s[VY] > 0 else -1)
        s[HITS] += 1
        return HIT
    if bx == BX_MAX:
        off = (by >> 2) - oy
        if off < -HALF or off > HALF:
            return MISSED
        s[VX] = -1
    return NOTHING


@numba.njit(STEP, cache=True)
def step(s, a):
    event = _advance(s, a)
    if event == MISSED:
        s[STATUS] = TERMINATED
    elif s[T] >= s[MAX_STEPS]:
        s[STATUS] = TRUNCATED
    else:
        s[STATUS] = RUNNING
    return HIT_REWARD if event == HIT else 0.0


@numba.njit(cache=True)
def _feature(s, f):
    if f == 0:
        return s[PY]
    if f == 1:
        return s[BX] >> 1
    if f == 2:
        return s[BY] >> 2
    if f == 3:
        return ANGLE_OF[s[VY] + 6] + (SLOPES.size if s[VX] > 0 else 0)
    return s[OY]


@numba.njit(OBSERVE, cache=True)
def observe(s, features, out):
    for i in range(features.size):
        out[i] = _feature(s, features[i])


# -- starts ------------------------------------------------------------------------------------
@numba.njit(cache=True)
def _serve(s):
    """``Pong._serve``: the serve, the opponent's row and its wander moves."""
    s[PY] = CENTRE
    s[OY] = np.random.randint(0, N_ROWS)
    s[BX], s[VX] = SERVE_BX, -1
    if s[RANDOM_SERVE]:
        s[BY] = np.random.randint(0, BY_MAX + 1)
        s[VY] = SERVE_SLOPES[np.random.randint(0, SERVE_SLOPES.size)]
    else:
        s[BY], s[VY] = SERVE_BY, SERVE_VY
    s[T], s[HITS] = 0, 0
    _draw_wander(s)


@numba.njit(cache=True)
def _draw_wander(s):
    """Uniform moves -1, 0, +1, the base-3 digits of one draw per 20 moves."""
    digits = 0
    for i in range(s[MAX_STEPS] + 1):
        if i % WANDER_DIGITS == 0:
            digits = np.random.randint(0, 3**WANDER_DIGITS)
        s[WANDER + i] = digits % 3 - 1
        digits //= 3


@numba.njit(cache=True)
def _fold(u):
    """Where an unfolded vertical position lands between the walls 0 and BY_MAX."""
    u %= 2 * BY_MAX
    return 2 * BY_MAX - u if u > BY_MAX else u


@numba.njit(cache=True)
def _intercept_row(bx, by, vx, vy):
    """``pong.intercept_row``: the row at which the ball next reaches our column."""
    steps = bx if vx < 0 else (BX_MAX - bx) + BX_MAX
    return _fold(by + vy * steps) // Y_SUB


@numba.njit(cache=True)
def _tracker_action(s, epsilon, aims, rows):
    """The noisy tracker's key (``Pong._rollout``), aims and rows drawn per rally."""
    if np.random.random() < epsilon:
        return np.random.randint(0, 2)
    if s[VX] < 0:
        target = _intercept_row(s[BX], s[BY], s[VX], s[VY]) + aims[s[HITS] % aims.size]
    else:
        target = rows[s[HITS] % rows.size]
    return UP if s[PY] > target else (DOWN if s[PY] < target else np.random.randint(0, 2))


@numba.njit(cache=True)
def _exploring_start(s):
    """Play the tracker from the serve; restore a uniformly chosen state it visited."""
    epsilon = _param(s, TRACKER_EPSILON)
    aims = np.random.randint(-HALF, HALF + 1, size=8)
    rows = np.random.randint(0, N_ROWS, size=8)
    pick = s[PY : HITS + 1].copy()
    for i in range(s[MAX_STEPS]):
        if i > 0 and np.random.randint(0, i + 1) == 0:  # keep the i-th state with chance 1/(i+1)
            pick[:] = s[PY : HITS + 1]
        if _advance(s, _tracker_action(s, epsilon, aims, rows)) == MISSED:
            break
    s[PY : HITS + 1] = pick


@numba.njit(RESET, cache=True)
def reset(s, exploring):
    _serve(s)
    if exploring and np.random.random() >= _param(s, EXPLORING_SERVE):
        _exploring_start(s)
    s[STATUS] = RUNNING
    s[SUCCESS] = 0


# -- the factory -------------------------------------------------------------------------------
def _bits(x: float) -> np.int64:
    return np.float64(x).view(np.int64)


def kernel(
    random_serve: bool = False,
    max_steps: int = 400,
    exploring_serve: float = 0.5,
    tracker_epsilon: float = 0.25,
) -> Kernel:
    """The kernel of a Pong game with these parameters (``Pong``'s, see its docstrings).

    Args:
        random_serve: Serve from a random row at a random slope, not the fixed serve.
        max_steps: Steps after which a game is cut.
        exploring_serve: Share of exploring starts at the serve itself.
        tracker_epsilon: Chance of a random key of the tracker giving the other exploring
            starts.
    """
    if max_steps < 1:
        raise ValueError(f"max_steps must be a positive number of steps, got {max_steps!r}")
    state = np.zeros(WANDER + max_steps + 1, dtype=np.int64)
    state[MAX_STEPS], state[RANDOM_SERVE] = max_steps, int(bool(random_serve))
    state[EXPLORING_SERVE] = _bits(exploring_serve)
    state[TRACKER_EPSILON] = _bits(tracker_epsilon)
    state[PY] = state[OY] = CENTRE
    state[BX], state[BY], state[VX], state[VY] = SERVE_BX, SERVE_BY, -1, SERVE_VY

    def state_of(env) -> np.ndarray:
        """The kernel state of the ``Pong`` game ``env`` (STATUS: RUNNING)."""
        s = state.copy()
        s[PY : HITS + 1] = (env._py, env._oy, env._bx, env._by, env._vx, env._vy, env._t, env._hits)
        wander = np.asarray(env._wander, dtype=np.int64)[: max_steps + 1]
        s[WANDER : WANDER + wander.size] = wander
        return s

    return Kernel(state, reset, step, observe, state_of)
