"""How a domain looks and is played in a terminal: its picture, its keys, its clock.

A domain can be played when it draws itself as text (``render_mode="ansi"``, as Frogger
does) or has a drawing here (Pong, from its observation), and its actions are named after
arrow keys (``up``, ``down``, ``left``, ``right``, any case) -- apart from its
``idle_action``, the action of a step with no key pressed.  A domain without an idle action
(Pong: only Up and Down) waits by alternating its two moves, so the paddle jitters in place
as the domain describes.  The default clock is the domain's ``metadata["render_fps"]``
(Frogger: 7 steps per second, the paper's), else ``DEFAULT_SPEED`` (Pong: 10 -- the ball
then crosses the court in about 3.5 s and a game lasts at most 40 s).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from afd_bench.domains.pong import HALF, N_COLS, N_ROWS, Pong
from afd_bench.errors import InputError
from afd_bench.plugins import build, resolve

#: steps per second of a domain that names no ``render_fps``
DEFAULT_SPEED = 10.0
ARROWS = ("up", "down", "left", "right")


@dataclass(frozen=True)
class Board:
    """One playable domain: ``draw(env, obs)`` gives the picture's lines."""

    domain: str
    draw: Callable[[Any, np.ndarray], list[str]]
    #: arrow name -> action
    keys: dict[str, int]
    #: the action of a step with no key pressed (None: alternate the two moves)
    idle: int | None
    speed: float
    legend: str

    def idle_action(self, previous: int | None) -> int:
        """The action of a step with no key pressed, after ``previous``."""
        if self.idle is not None:
            return self.idle
        moves = sorted(set(self.keys.values()))
        if previous not in moves:
            return moves[0]
        return moves[(moves.index(previous) + 1) % len(moves)]


def _text_picture(env: Any, obs: np.ndarray) -> list[str]:
    """The domain's own text rendering, each cell two characters wide (squarer cells)."""
    text = env.render() or ""
    return ["".join(ch * 2 for ch in line) for line in text.rstrip("\n").split("\n")]


def pong_picture(env: Any, obs: np.ndarray) -> list[str]:
    """Pong's court from its observation: ``#`` paddles (ours on the left), ``()`` the ball."""
    paddle, ball_x, ball_y, _, opponent = (int(v) for v in obs)
    rows = []
    for r in range(N_ROWS):
        cells = ["  "] * N_COLS
        cells[N_COLS // 2] = ": " if r % 2 else "  "
        if abs(r - paddle) <= HALF:
            cells[0] = "##"
        if abs(r - opponent) <= HALF:
            cells[N_COLS - 1] = "##"
        if r == ball_y:
            cells[ball_x] = "()"
        rows.append("|" + "".join(cells) + "|")
    edge = "+" + "-" * (2 * N_COLS) + "+"
    return [edge, *rows, edge]


def _keys(name: str, actions: tuple[str, ...], idle: int | None) -> dict[str, int]:
    keys: dict[str, int] = {}
    for i, action in enumerate(actions):
        if action.lower() in ARROWS:
            keys[action.lower()] = i
        elif i != idle:
            raise InputError(
                f"domain {name!r} cannot be played with the arrow keys: its action "
                f"{action!r} is not up, down, left or right"
            )
    return keys


def board_for(name: str) -> tuple[Any, Board]:
    """The domain ``name`` built for play, with its board; an ``InputError`` if unplayable."""
    cls = resolve("domain", name)[0]
    modes = list(getattr(cls, "metadata", {}).get("render_modes", []))
    if isinstance(cls, type) and issubclass(cls, Pong):
        env, draw = build("domain", name), pong_picture
    elif "ansi" in modes:
        env, draw = build("domain", name, {"render_mode": "ansi"}), _text_picture
    else:
        raise InputError(
            f"domain {name!r} cannot be played in the terminal: it draws no text picture "
            "(render_mode 'ansi'); frogger and pong can be played"
        )
    actions = tuple(str(a) for a in env.action_names)
    idle = env.idle_action
    keys = _keys(name, actions, idle)
    if idle is None and len(keys) != 2:
        raise InputError(
            f"domain {name!r} has no idle action and {len(keys)} moves: a step with no key "
            "pressed has no action to take"
        )
    speed = float(getattr(env, "metadata", {}).get("render_fps") or DEFAULT_SPEED)
    arrows = "/".join(k for k in ARROWS if k in keys)
    if idle is not None:
        rest = f"no key: {actions[idle]}"
    else:
        rest = "no key: " + " and ".join(actions[v] for v in sorted(keys.values())) + " in turn"
    legend = f"arrows ({arrows}): move   {rest}   q: stop"
    return env, Board(name, draw, keys, idle, speed, legend)
