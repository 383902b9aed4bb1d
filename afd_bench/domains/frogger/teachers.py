"""Fourteen synthetic non-expert Frogger teachers, standing in for the paper's 14 subjects.

The paper's teachers were people playing at 7 steps per second for 10 minutes each; they won
31-55% of their games.  These teachers are *synthetic*: scripted players with the traits that
the paper names in its Section 5 and that anyone playing at that speed shows.  Each teacher is
a ``FroggerTeacher`` whose ``params`` are the fields of ``HumanModel``:

Reaction latency (``lag``, ``anticipate``, ``trust``, ``track``)
    Every decision answers the screen of 0, 1 or 2 steps ago, drawn per decision with these
    probabilities (a reaction time of ~0.25 s is ~1.75 steps at 7 steps/s).  Only the car
    coming at the frog along its own lane is seen at once (``track``, on for every teacher):
    people follow the moving thing next to their character, and a car beside the frog ends a
    pause.  The frog's own lane is read on that screen too, so a runner runs away from the car
    it sees coming, and into a free cell.  Without it a lagging player never survives a car in
    its lane, so the successful games would show no reaction to the cells beside the frog at
    all.  Most players know where their own key presses have put the frog and only see the
    traffic late (``trust``); a player with ``trust=False`` waits after each move until the
    screen it is looking at shows where the frog went.  A player who has learnt its delay
    anticipates: it moves the cars of the stale screen ``anticipate`` steps ahead in its head;
    when the actual lag differs, it acts on a screen one step too old or one step too new --
    both kill.  With probability ``eager`` a move is followed at once by the same key (a
    double press).
Hesitation (``hesitate``, ``pause``, ``freeze``, ``situational``)
    The player stops to think or takes a small break: a run of idle ``stay`` samples of mean
    length ``pause``.  A ``situational`` player hesitates on a bank just before stepping onto
    the road (``hesitate`` per decision to go up); otherwise it pauses at random on a bank.
    On the road it sometimes freezes (``freeze``).
Lapses (``lapse``, ``slip``)
    An impatient ``up`` that ignores the traffic (``lapse``) and a mis-pressed random key
    (``slip``).
Aimless wandering (``wander``, ``walk``)
    On a bank the player walks sideways for no reason (mean ``walk`` steps): a
    ``situational`` player fidgets like this while waiting for a gap, others at any time.
Strategy
    ``look``: how many cells to each side of the cell above the player checks before going up
    (1 = the three key cells); ``watch``: how far along its own lane it watches for a car
    about to hit it; ``dodge``: what it does then (``down`` steps back, ``run`` runs ahead of
    the car, ``dash`` goes up if the cell above holds no car); ``align``: where it lines up
    under a stepping stone (``bank``: at the river bank, from the cells just above;
    ``start``: already in the start row, looking six rows up); ``edge_aware``: steps away
    from the screen edges, where wrapped cars arrive unseen.  Different teachers follow
    different but valid strategies, so the pooled demonstrations are not one policy.  Ten
    of the fourteen run ahead of a car along the lane, three dash up and only the careful
    ``t01`` steps back; only ``t01`` also watches further along its lane than the cell
    beside the frog.  A runner answers the cells beside the frog at every step the car
    follows it, a player stepping back only once, and a player watching two cells out
    answers the car a step early, in ``X2l``/``X2r``.  That trace decides whether
    C4.5-greedy keeps ``X1l`` and ``X1r``: with eight players stepping back (an earlier
    calibration) it dropped ``X1l`` in every seed, and with three runners watching two or
    three cells out it kept both in 12 of 20 demo sets (now 16 of 20).
Session (``episodes``)
    How many games the teacher plays in its 10-minute session (4-7 minutes of play at 7
    steps per second; fast, reckless players fit more games in).
    ``Frogger.default_demo_episodes`` is ``None``, so recorded demo sets use these counts.

The decisions read mostly the five key cells (of the seen screen), plus a few cells further
along the rows where a teacher looks further or watches its lane; the row the frog is on
(which a person simply sees) decides where wandering and lining up happen.

Calibration (measured; ``t01`` is the careful best player):

- success over 2,000 games each: t01 55%, the others 32-53% (the paper: 31-55%);
- demo sets after ``successful()`` and ``drop_idle`` with ``Frogger.idle_keep = 2`` (runs of
  idle samples cut to their first two, the paper's "redundant samples caused by the player not
  pressing keys while thinking or taking a small break"), seeds 0-4: all teachers 489-517
  demonstrations and 10,350-11,150 samples -- the paper: 464 and 17,221, so our games are
  shorter (about 22 samples each against the paper's 37); per teacher sd 11-14 demonstrations
  and 175-221 samples (the paper 9.3 and 274).  The measured best teacher is t01 in two of
  five seeds (24-28 demonstrations, 1,040-1,250 samples; the paper 24 and 1,252); the others'
  rates are within its sampling noise over a 40-game session;
- see the README for direct LfD, AfD and the selectors' choices on these sets.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields
from typing import Any

import numpy as np

from afd_bench.domains.base import Domain, Teacher, TeacherAgent
from afd_bench.domains.frogger.board import (
    BANK_ROW,
    CAR_L,
    CAR_R,
    COLS,
    DOWN,
    EMPTY,
    GOOD,
    INDEX,
    LEFT,
    MEDIAN_ROW,
    RIGHT,
    RIVER_ROW,
    ROAD_ROWS,
    START_ROW,
    STAY,
    UP,
    WATER,
    locate,
    observe,
    screen_of,
)
from afd_bench.domains.frogger.roster import TEACHERS

DODGES = ("down", "run", "dash")
ALIGNS = ("bank", "start")
_BANKS = (START_ROW, MEDIAN_ROW, BANK_ROW)
_STONE_VIEW = START_ROW - RIVER_ROW  # rows between the start bank and the stones


@dataclass(frozen=True)
class HumanModel:
    """The parameters of one synthetic teacher (see the module docstring)."""

    lag: tuple[float, float, float] = (0.2, 0.5, 0.3)
    anticipate: int = 0
    look: int = 1
    watch: int = 1
    dodge: str = "down"
    align: str = "bank"
    edge_aware: bool = True
    trust: bool = True
    situational: bool = False
    hesitate: float = 0.05
    freeze: float = 0.01
    pause: float = 3.0
    wander: float = 0.05
    walk: float = 2.0
    lapse: float = 0.01
    slip: float = 0.01
    eager: float = 0.0
    track: bool = True
    episodes: int = 80

    def __post_init__(self) -> None:
        lag = tuple(float(p) for p in self.lag)
        if len(lag) != 3 or min(lag) < 0 or abs(sum(lag) - 1.0) > 1e-6:
            raise ValueError(f"lag must be three probabilities summing to 1, got {self.lag!r}")
        object.__setattr__(self, "lag", lag)
        if self.dodge not in DODGES:
            raise ValueError(f"dodge must be one of {DODGES}, got {self.dodge!r}")
        if self.align not in ALIGNS:
            raise ValueError(f"align must be one of {ALIGNS}, got {self.align!r}")
        for name in ("hesitate", "freeze", "wander", "lapse", "slip", "eager"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"{name} must be a probability in [0, 1]")
        if self.anticipate not in (0, 1, 2):
            raise ValueError(f"anticipate must be 0, 1 or 2 steps, got {self.anticipate!r}")
        if self.look < 1 or self.watch < 1 or self.pause < 1 or self.walk < 1:
            raise ValueError("look, watch, pause and walk must be at least 1")
        if int(self.episodes) < 1:
            raise ValueError("episodes must be a positive integer")


@dataclass(frozen=True)
class FroggerTeacher(Teacher):
    """A synthetic Frogger player; ``params`` holds the fields of ``HumanModel``."""

    def model(self) -> HumanModel:
        known = {f.name for f in fields(HumanModel)}
        unknown = sorted(set(self.params) - known)
        if unknown:
            raise ValueError(
                f"teacher {self.name!r}: unknown parameter(s) {unknown}; known: {sorted(known)}"
            )
        return HumanModel(**self.params)

    def start(self, env: Domain, rng: np.random.Generator) -> TeacherAgent:
        return FroggerPlayer(self.model(), rng)


def extrapolate(view: np.ndarray, steps: int) -> np.ndarray:
    """The screen ``view`` as it will look ``steps`` steps later (cars moved, frog still)."""
    screen, frog = screen_of(view)
    for row in ROAD_ROWS:
        cells = screen[row]
        if (cells == CAR_R).any():
            screen[row] = np.roll(cells, steps)
        elif (cells == CAR_L).any():
            screen[row] = np.roll(cells, -steps)
    if screen[frog] != GOOD:  # a car will be on the frog: show it beside the frog instead
        screen[frog] = GOOD
    return observe(screen, frog)


def _teacher(name: str, skill: str, style: str, **params: Any) -> FroggerTeacher:
    model = HumanModel(**params)
    return FroggerTeacher(name=name, skill=skill, style=style, params=asdict(model))


class FroggerPlayer(TeacherAgent):
    """One game of one synthetic teacher: ``act(obs)`` answers a (possibly stale) screen."""

    def __init__(self, model: HumanModel, rng: np.random.Generator):
        self.m = model
        self.rng = rng
        self.history: list[np.ndarray] = []
        self.last_move = -1
        self.last_action = STAY
        self.pause = 0
        self.walk = 0
        self.walk_dir = LEFT
        self._lag_cdf = np.cumsum(model.lag)

    def act(self, obs: np.ndarray) -> int:
        self.history.append(obs)
        t = len(self.history) - 1
        m, rng = self.m, self.rng
        if self.pause > 0:
            if m.track and self._threat_side(obs):
                self.pause = 0  # a car coming beside the frog ends the pause
            else:
                self.pause -= 1
                return STAY
        on_bank = locate(obs)[0] in _BANKS
        p_pause = m.freeze if not on_bank else 0.0 if m.situational else m.hesitate
        if p_pause and rng.random() < p_pause:
            return self._start_pause()
        if m.eager and self.last_move == t - 1 and rng.random() < m.eager:
            return self._press(t, self.last_action)  # a double press, without looking
        lag = int(np.searchsorted(self._lag_cdf, rng.random(), side="right"))
        seen = max(t - lag, 0)
        view = self.history[seen]
        if seen <= self.last_move and seen < t:  # the screen seen predates the last move
            if not m.trust:
                return STAY  # wait until the screen shows where the frog went
            view = observe(screen_of(view)[0], locate(obs))  # old traffic, known frog
        if m.anticipate:
            view = extrapolate(view, m.anticipate)
        action = self.decide(view)
        if m.situational and action == UP and on_bank and rng.random() < m.hesitate:
            return self._start_pause()  # thinks twice before stepping onto the road
        if m.slip and rng.random() < m.slip:
            action = int(rng.integers(5))
        return self._press(t, action)

    def _start_pause(self) -> int:
        self.pause = int(self.rng.geometric(1.0 / self.m.pause)) - 1
        return STAY

    def _press(self, t: int, action: int) -> int:
        if action != STAY:
            self.last_move, self.last_action = t, action
        return action

    def decide(self, view: np.ndarray) -> int:
        """The teacher's choice for the screen ``view`` (an observation)."""
        m, rng = self.m, self.rng

        def cell(dr: int, dc: int) -> int:
            return _cell(view, dr, dc)

        row, col = locate(view)
        left, right, up = cell(0, -1), cell(0, 1), cell(-1, 0)
        on_bank = row in _BANKS
        if self.walk > 0 and not on_bank:
            self.walk = 0
        if self.walk > 0 or (
            on_bank and not m.situational and m.wander and rng.random() < m.wander
        ):
            return self._walk(left, right)
        if m.lapse and row != RIVER_ROW and rng.random() < m.lapse:
            return UP
        if row == RIVER_ROW:
            return UP
        if up == WATER:  # on the river bank: line up under a stone
            return LEFT if cell(-1, -1) == GOOD else RIGHT
        if m.align == "start" and row == START_ROW and cell(-_STONE_VIEW, 0) != GOOD:
            return LEFT if cell(-_STONE_VIEW, -1) == GOOD else RIGHT
        at_edge = col == 0 or col == COLS - 1
        if self._up_clear(cell) and not (m.edge_aware and at_edge):
            return UP
        # with ``track`` the frog's own lane is watched as the cars come, without delay
        lane = self.history[-1] if m.track and self.history else view
        side = self._threat_side(lane)
        if side:
            return self._dodge(side, lane, up)
        if m.edge_aware and at_edge:
            if col == 0 and right == GOOD:
                return RIGHT
            if col == COLS - 1 and left == GOOD:
                return LEFT
        if m.situational and on_bank and m.wander and rng.random() < m.wander:
            return self._walk(left, right)  # fidgets while waiting for a gap
        return STAY

    def _threat_side(self, obs: np.ndarray) -> int:
        """The side of the nearest car coming at the frog within ``watch`` cells of its lane.

        -1: on the left, +1: on the right, 0: none.
        """
        for k in range(1, self.m.watch + 1):
            if _cell(obs, 0, -k) == CAR_R:
                return -1
            if _cell(obs, 0, k) == CAR_L:
                return 1
        return 0

    def _walk(self, left: int, right: int) -> int:
        """One step of an aimless sideways walk on a bank (turning at the screen edge)."""
        if self.walk <= 0:
            self.walk = int(self.rng.geometric(1.0 / self.m.walk))
            self.walk_dir = LEFT if self.rng.random() < 0.5 else RIGHT
        self.walk -= 1
        if (self.walk_dir == LEFT and left == EMPTY) or (self.walk_dir == RIGHT and right == EMPTY):
            self.walk_dir = RIGHT if self.walk_dir == LEFT else LEFT
        return self.walk_dir

    def _up_clear(self, cell: Any) -> bool:
        if cell(-1, 0) != GOOD:
            return False
        for k in range(1, self.m.look + 1):
            if cell(-1, -k) == CAR_R or cell(-1, k) == CAR_L:
                return False
        return True

    def _dodge(self, side: int, lane: np.ndarray, up: int) -> int:
        """Get out of the way of the car coming from ``side``, read on the ``lane`` screen."""
        if self.m.dodge == "dash" and up == GOOD:
            return UP
        if self.m.dodge == "run" and _cell(lane, 0, -side) == GOOD:
            return LEFT if side > 0 else RIGHT  # run ahead of the car
        return DOWN


def _cell(obs: np.ndarray, dr: int, dc: int) -> int:
    """The cell ``dr`` rows down, ``dc`` columns right of the frog on ``obs`` (or ``empty``).

    Negative offsets are up and left; offsets beyond the window read ``empty``.
    """
    i = INDEX.get((dr, dc))
    return EMPTY if i is None else int(obs[i])


def teachers() -> list[FroggerTeacher]:
    """The fourteen synthetic Frogger teachers, in a fixed order."""
    return [_teacher(name, skill, style, **params) for name, skill, style, params in TEACHERS]
