"""Frogger: lead the frog from the bottom row to a goal cell at the top (the paper's Sec. 4.1).

The domain is split into four modules, each importing only the ones before it
(``board`` <- ``teachers`` <- ``env``):

- ``board``: the 8 x 9 screen (goal row, river, banks, road lanes), the cars, the cell values,
  the 254 relative-cell features and the five key cells, the observation maps and the
  scripted ``key_cell_action`` policy -- plain data and numpy, no Gymnasium;
- ``teachers``: the fourteen synthetic non-expert teachers standing in for the paper's subjects;
- ``env``: the ``Frogger`` environment (the rules, rewards, rendering) and the
  ``afd_register_domains`` hook;
- ``kernel``: the same game compiled for the tabular solvers' fast path (imported by
  ``Frogger.kernel()`` only when a run takes it).

This package re-exports their public names, hook included, so ``afd_bench.domains.frogger`` is
the built-in plugin module (``afd_bench.plugins.DEFAULT_PLUGINS``).
"""

from afd_bench.domains.frogger.board import (
    ACTIONS,
    BANK_ROW,
    CAR_L,
    CAR_R,
    COLS,
    DOWN,
    EMPTY,
    FEATURE_NAMES,
    GOAL_ROW,
    GOALS,
    GOOD,
    INDEX,
    KEY_FEATURES,
    LEFT,
    MEDIAN_ROW,
    MOVES,
    OFFSETS,
    PERIOD,
    RIGHT,
    RIVER_ROW,
    ROAD_ROWS,
    ROWS,
    START_ROW,
    STATIC,
    STAY,
    STONE_COLS,
    UP,
    VALUE_LABELS,
    WATER,
    key_cell_action,
    locate,
    observe,
    offset_name,
    screen_of,
)
from afd_bench.domains.frogger.env import Frogger, afd_register_domains
from afd_bench.domains.frogger.teachers import (
    FroggerPlayer,
    FroggerTeacher,
    HumanModel,
    extrapolate,
)

__all__ = [
    "ACTIONS",
    "BANK_ROW",
    "CAR_L",
    "CAR_R",
    "COLS",
    "DOWN",
    "EMPTY",
    "FEATURE_NAMES",
    "GOALS",
    "GOAL_ROW",
    "GOOD",
    "INDEX",
    "KEY_FEATURES",
    "LEFT",
    "MEDIAN_ROW",
    "MOVES",
    "OFFSETS",
    "PERIOD",
    "RIGHT",
    "RIVER_ROW",
    "ROAD_ROWS",
    "ROWS",
    "START_ROW",
    "STATIC",
    "STAY",
    "STONE_COLS",
    "UP",
    "VALUE_LABELS",
    "WATER",
    "Frogger",
    "FroggerPlayer",
    "FroggerTeacher",
    "HumanModel",
    "afd_register_domains",
    "extrapolate",
    "key_cell_action",
    "locate",
    "observe",
    "offset_name",
    "screen_of",
]
