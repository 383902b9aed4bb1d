"""Frogger as a compiled kernel (``afd_bench.domains.kernel``): the same game on a flat state.

The reference is ``env.Frogger``; this module plays the same game in numba so that the tabular
solvers can run whole episodes in compiled code and look up only the cells an abstraction
reads (5 look-ups for the key cells instead of 254).

State layout (``int64``), one array for every parameter setting::

    [0] STATUS      RUNNING / TERMINATED / TRUNCATED (the contract's slot)
    [1] SUCCESS     1 exactly when the frog reached a goal (the contract's slot)
    [2] ROW, [3] COL   the frog's cell
    [4] T           steps taken this game
    [5] MAX_STEPS   parameter: the step cap (truncation)
    [6] LO, [7] HI  parameter: ``cars_per_lane``, the range of cars drawn per lane
    [8 ...]         SCREENS: the PERIOD (9) phases of the screen, ROWS x COLS value codes
                    each, row-major -- the same cells as ``Frogger._cells``; the screen at
                    step t is phase t mod PERIOD

``reset`` paints the phases once (all the game's draws); a step then reads two cells, the one
the frog moves into at phase t and the same cell at phase t + 1 (a car moving in), and draws
nothing, so given the state the game is deterministic.
"""

from __future__ import annotations

import numba
import numpy as np

from afd_bench.domains.frogger.board import (
    CAR_L,
    CAR_R,
    COLS,
    EMPTY,
    GOAL_ROW,
    GOOD,
    MOVES,
    OFFSETS,
    PERIOD,
    ROAD_ROWS,
    ROWS,
    START_ROW,
    STATIC,
    WATER,
)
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

ROW, COL, T, MAX_STEPS, LO, HI, SCREENS = 2, 3, 4, 5, 6, 7, 8
PHASE_CELLS = ROWS * COLS
STATE_SIZE = SCREENS + PERIOD * PHASE_CELLS

# frozen by numba as compile-time constants
_BLANK = np.tile(STATIC.ravel(), PERIOD).astype(np.int64)  # every phase without cars
_ROAD_ROWS = np.array(ROAD_ROWS, dtype=np.int64)
_MOVE_DR = np.array([m[0] for m in MOVES], dtype=np.int64)
_MOVE_DC = np.array([m[1] for m in MOVES], dtype=np.int64)
#: feature i is the cell (_DR[i], _DC[i]) rows down / columns right of the frog
_DR = np.array([o[0] for o in OFFSETS], dtype=np.int64)
_DC = np.array([o[1] for o in OFFSETS], dtype=np.int64)


@numba.njit(cache=True)
def _cell(phase, r, c):
    """The state slot of screen cell (r, c) at ``phase``."""
    return SCREENS + (phase * ROWS + r) * COLS + c


@numba.njit(cache=True)
def _paint_car(s, row, c0, rightward):
    """Paint the car in column ``c0`` of ``row`` at phase 0 into every phase (a cell a step)."""
    step = 1 if rightward else -1
    code = CAR_R if rightward else CAR_L
    for p in range(PERIOD):
        s[_cell(p, row, (c0 + step * p + COLS) % COLS)] = code


@numba.njit(cache=True)
def _new_lane(s, row):
    """A lane's cars: a count in [LO, HI], a direction, distinct columns, all uniform.

    Columns are drawn one at a time, redrawing any already taken: a uniform random subset in
    about ``count`` draws, with no allocation.
    """
    count = np.random.randint(s[LO], s[HI] + 1)
    rightward = np.random.random() < 0.5
    for _ in range(count):
        c0 = np.random.randint(0, COLS)
        while s[_cell(0, row, c0)] != GOOD:
            c0 = np.random.randint(0, COLS)
        _paint_car(s, row, c0, rightward)


@numba.njit(cache=True)
def _new_traffic(s):
    """Every phase of the screen: the board without cars, then each lane's random cars."""
    for k in range(_BLANK.size):  # a loop: faster than slice-assigning a constant
        s[SCREENS + k] = _BLANK[k]
    for row in _ROAD_ROWS:
        _new_lane(s, row)


@numba.njit(cache=True)
def _exploring_cell(s):
    """A uniformly random safe cell of phase 0 below the goal row, as ``row * COLS + col``."""
    n = 0
    for k in range(COLS, PHASE_CELLS):  # row 0 is the goal row
        n += s[SCREENS + k] == GOOD
    pick = np.random.randint(0, n)
    for k in range(COLS, PHASE_CELLS):
        if s[SCREENS + k] == GOOD:
            if pick == 0:
                return k
            pick -= 1
    return -1  # unreachable: the banks are always safe


@numba.njit(RESET, cache=True)
def reset(s, exploring):
    """A new game: new traffic; the frog in the start row (``exploring``: on any safe cell)."""
    s[STATUS] = RUNNING
    s[SUCCESS] = 0
    s[T] = 0
    _new_traffic(s)
    if exploring:
        k = _exploring_cell(s)
        s[ROW], s[COL] = k // COLS, k % COLS
    else:
        s[ROW], s[COL] = START_ROW, np.random.randint(0, COLS)


@numba.njit(STEP, cache=True)
def step(s, a):
    """``Frogger.step``: move (not off the screen), then the cars move; die, win or go on."""
    r, c = s[ROW], s[COL]
    nr, nc = r + _MOVE_DR[a], c + _MOVE_DC[a]
    if not (0 <= nr < ROWS and 0 <= nc < COLS):
        nr, nc = r, c  # a move off the screen stays
    phase = s[T] % PERIOD
    now = s[_cell(phase, nr, nc)]  # what the frog moves into
    after = s[_cell((phase + 1) % PERIOD, nr, nc)]  # what moves into the frog
    s[ROW], s[COL] = nr, nc
    s[T] += 1
    if now == WATER or now >= CAR_R or after >= CAR_R:
        s[STATUS] = TERMINATED
        return -100.0
    if nr == GOAL_ROW:
        s[STATUS] = TERMINATED
        s[SUCCESS] = 1
        return 100.0
    if s[T] >= s[MAX_STEPS]:
        s[STATUS] = TRUNCATED
    return -1.0


@numba.njit(OBSERVE, cache=True)
def observe(s, features, out):
    """The requested relative cells only: the current phase's code there, EMPTY off-screen."""
    base = SCREENS + (s[T] % PERIOD) * PHASE_CELLS
    r, c = s[ROW], s[COL]
    for i in range(features.size):
        rr, cc = r + _DR[features[i]], c + _DC[features[i]]
        inside = 0 <= rr < ROWS and 0 <= cc < COLS
        out[i] = s[base + rr * COLS + cc] if inside else EMPTY


def _status_of(screens: np.ndarray, frog: tuple[int, int], t: int) -> tuple[int, int]:
    """(STATUS, SUCCESS) of a finished game, from the cells the last step read."""
    r, c = frog
    now = screens[(t - 1) % PERIOD, r, c]
    after = screens[t % PERIOD, r, c]
    if now == WATER or now >= CAR_R or after >= CAR_R:
        return TERMINATED, 0
    if r == GOAL_ROW:
        return TERMINATED, 1
    return TRUNCATED, 0


def kernel(max_steps: int, cars_per_lane: tuple[int, int]) -> Kernel:
    """The kernel of a Frogger with these parameters (as ``Frogger``'s, validated there)."""
    state = np.zeros(STATE_SIZE, dtype=np.int64)
    state[MAX_STEPS] = max_steps
    state[LO], state[HI] = cars_per_lane
    state[SCREENS:] = _BLANK
    state[ROW] = START_ROW

    def state_of(env) -> np.ndarray:
        s = state.copy()
        s[SCREENS:] = np.asarray(env._screens, dtype=np.int64).ravel()
        s[ROW], s[COL] = env.frog
        s[T] = env._t
        if env._done and env._t > 0:  # a finished game (a fresh Env has _done and t = 0)
            s[STATUS], s[SUCCESS] = _status_of(env._screens, env.frog, env._t)
        return s

    return Kernel(state, reset, step, observe, state_of)
