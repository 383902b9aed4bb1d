"""The Frogger screen: layout, lanes and cars, cell values, the relative-cell features.

Plain data and numpy functions, no Gymnasium: the game itself is ``env.Frogger``.

The screen is a grid of 8 rows x 9 columns (rows numbered from the top)::

    row 0  ~G~~G~~G~   goal row: goal cells (G) in columns 1, 4, 7, water (~) between
    row 1  ~S~~S~~S~   river: stepping stones (S) lined up under the goals, water between
    row 2  .........   river bank (safe)
    row 3  =========   road lanes: each lane has 2 cars, both moving one cell per step in the
    row 4  =========   lane's direction (left or right) and wrapping around at the screen edge
    row 5  .........   median strip (safe)
    row 6  =========   (car positions and lane directions are drawn for every game from
                       ``self.np_random``)
    row 7  .........   start bank: the frog starts in a random column of this row

State features are the contents of every cell of the screen *relative to the frog*, named as
in the paper: ``3u2l`` is three rows up and two columns left, ``X1r`` the cell just right of
the frog, ``1uX`` the cell just above, ``2d1r`` two rows down one right.  Values (see
``value_labels``): ``empty`` (outside the screen), ``good`` (a safe cell: bank, empty road,
stone or goal), ``water``, ``carR``, ``carL`` (a car moving right / left).  The window spans
every offset at which another screen cell can lie, rows -7..+7 by columns -8..+8: 15 x 17 =
255 cells.  The frog's own cell is *not* a feature: it always reads ``good`` while the game
runs (the frog is never on water or under a car in a live state), so it carries no
information.  That leaves **254 features**, (2R-1)(2C-1)-1 for R=8, C=9.  The paper counted
306 = 17 x 18, a window larger than the offsets an 8 x 9 screen can reach; cells beyond
ours would always read ``empty``, so we leave them out.

The five ground-truth ``key_features`` are the cells at both sides of the frog and the three
closest cells of the row above (``X1l, X1r, 1u1l, 1uX, 1u1r``).  ``key_cell_action`` is a
scripted policy that reads only those five cells; it won all of 10,000 games (98.7% from
exploring starts, which may put the frog beside a car), and Monte Carlo control on the five
cells reaches >99% -- so the abstraction the selectors should find is good enough to learn
from.  Two design choices make that possible: every lane borders a bank (the median strip),
so a frog about to be hit can always step back; and the stones line up under the goals every
third column, so from any column one of the three cells above is a stone.

Implementation: every lane moves one cell per step on a 9-cell ring, so the whole screen
repeats every ``PERIOD`` = 9 steps.  The board is padded with ``empty`` by 7 rows and 8
columns on each side (``_PADDED_STATIC``: the 9 phases without cars; ``_SOURCE`` says where
each lane's cars are at each phase); an observation is then one numpy fancy-index of the
padded board with a precomputed map from frog position to the 254 cells (``_OBS_INDEX``).
"""

from __future__ import annotations

import numpy as np

ROWS, COLS = 8, 9
EMPTY, GOOD, WATER, CAR_R, CAR_L = range(5)
VALUE_LABELS = ("empty", "good", "water", "carR", "carL")
ACTIONS = ("stay", "up", "down", "left", "right")
STAY, UP, DOWN, LEFT, RIGHT = range(5)
MOVES = ((0, 0), (-1, 0), (1, 0), (0, -1), (0, 1))

GOAL_ROW, RIVER_ROW, BANK_ROW, MEDIAN_ROW, START_ROW = 0, 1, 2, 5, 7
ROAD_ROWS = (3, 4, 6)
STONE_COLS = (1, 4, 7)
PERIOD = COLS  # every lane is a ring of COLS cells, so the screen repeats every COLS steps


def _static_board() -> np.ndarray:
    board = np.full((ROWS, COLS), GOOD, dtype=np.int64)
    for row in (GOAL_ROW, RIVER_ROW):
        board[row, :] = WATER
        board[row, list(STONE_COLS)] = GOOD
    return board


STATIC = _static_board()
GOALS = frozenset((GOAL_ROW, c) for c in STONE_COLS)


def offset_name(dr: int, dc: int) -> str:
    """The paper's name of the cell ``dr`` rows down (negative: up), ``dc`` columns right."""
    rows = "X" if dr == 0 else f"{abs(dr)}{'u' if dr < 0 else 'd'}"
    cols = "X" if dc == 0 else f"{abs(dc)}{'l' if dc < 0 else 'r'}"
    return rows + cols


OFFSETS: tuple[tuple[int, int], ...] = tuple(
    (dr, dc)
    for dr in range(-(ROWS - 1), ROWS)
    for dc in range(-(COLS - 1), COLS)
    if (dr, dc) != (0, 0)
)
FEATURE_NAMES: tuple[str, ...] = tuple(offset_name(dr, dc) for dr, dc in OFFSETS)
#: observation index of the cell at (rows down, columns right) of the frog
INDEX: dict[tuple[int, int], int] = {off: i for i, off in enumerate(OFFSETS)}
KEY_FEATURES = ("X1l", "X1r", "1u1l", "1uX", "1u1r")

_PAD_R, _PAD_C = ROWS - 1, COLS - 1
_PW = COLS + 2 * _PAD_C


def _index_map() -> np.ndarray:
    """``map[r, c]``: flat indices into the padded board of the 254 cells around (r, c)."""
    out = np.empty((ROWS, COLS, len(OFFSETS)), dtype=np.intp)
    drs = np.array([o[0] for o in OFFSETS])
    dcs = np.array([o[1] for o in OFFSETS])
    for r in range(ROWS):
        for c in range(COLS):
            out[r, c] = (r + _PAD_R + drs) * _PW + (c + _PAD_C + dcs)
    return out


_OBS_INDEX = _index_map()
_UP_CELLS = np.array([INDEX[(-k, 0)] for k in range(1, ROWS)])
_LEFT_CELLS = np.array([INDEX[(0, -k)] for k in range(1, COLS)])


def _screen_map() -> np.ndarray:
    """``map[r, c]``: for each screen cell, its index in the frog's observation (frog: 254)."""
    out = np.empty((ROWS, COLS, ROWS * COLS), dtype=np.intp)
    for r in range(ROWS):
        for c in range(COLS):
            out[r, c] = [
                INDEX.get((rr - r, cc - c), len(OFFSETS))
                for rr in range(ROWS)
                for cc in range(COLS)
            ]
    return out


_SCREEN_INDEX = _screen_map()


def observe(screen: np.ndarray, frog: tuple[int, int]) -> np.ndarray:
    """The observation of a frog at ``frog`` (row, column) on ``screen`` (ROWS x COLS codes)."""
    padded = np.full((ROWS + 2 * _PAD_R, _PW), EMPTY, dtype=np.int64)
    padded[_PAD_R : _PAD_R + ROWS, _PAD_C : _PAD_C + COLS] = screen
    return padded.ravel()[_OBS_INDEX[frog[0], frog[1]]]


def locate(obs: np.ndarray) -> tuple[int, int]:
    """The frog's (row, column), read from how many cells above and left are on the screen."""
    return (
        int(np.count_nonzero(obs[_UP_CELLS] != EMPTY)),
        int(np.count_nonzero(obs[_LEFT_CELLS] != EMPTY)),
    )


def screen_of(obs: np.ndarray) -> tuple[np.ndarray, tuple[int, int]]:
    """Rebuild the whole screen and the frog's position from an observation.

    The window spans every offset, so an observation holds the whole screen; the frog's own
    cell (not a feature) is ``good`` in any live state.
    """
    frog = locate(obs)
    ext = np.append(obs, GOOD)
    return ext[_SCREEN_INDEX[frog[0], frog[1]]].reshape(ROWS, COLS), frog


_PHASE_CELLS = ROWS * COLS
_PADDED_STATIC = np.full((PERIOD, ROWS + 2 * _PAD_R, _PW), EMPTY, dtype=np.int64)
_PADDED_STATIC[:, _PAD_R : _PAD_R + ROWS, _PAD_C : _PAD_C + COLS] = STATIC
_ROAD_PADDED_ROWS = np.array(ROAD_ROWS) + _PAD_R
#: _SOURCE[rightward][p, c]: the phase-0 column whose car is in column c at phase p
_SOURCE = np.stack(
    [(np.arange(COLS)[None, :] - step * np.arange(PERIOD)[:, None]) % COLS for step in (-1, 1)]
)
_KEY_INDEX = tuple(FEATURE_NAMES.index(n) for n in KEY_FEATURES)


def key_cell_action(obs: np.ndarray) -> int:
    """A scripted policy that reads only the five key cells.

    Below the river, move under the stone among the three cells above.  Go up when the cell
    above is safe and no car can move into it -- but not from an edge column, where a car
    wrapping around the screen would enter unseen (off-screen cells read ``empty``).  When a
    car is about to enter the frog's cell, step back down (every lane borders a bank, and
    the policy only enters a lane from below or from the lane below, so the cell it left is
    clear).  At an edge, step inward.  Otherwise wait.
    """
    left, right, up_l, up, up_r = (int(obs[i]) for i in _KEY_INDEX)
    if up == WATER:
        return LEFT if up_l == GOOD else RIGHT
    if up == GOOD and up_l not in (CAR_R, EMPTY) and up_r not in (CAR_L, EMPTY):
        return UP
    if right == CAR_L or left == CAR_R:
        return DOWN
    if left == EMPTY and right == GOOD:
        return RIGHT
    if right == EMPTY and left == GOOD:
        return LEFT
    return STAY
