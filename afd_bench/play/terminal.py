"""The terminal session: curses draws the game and reads the arrow keys on the game's clock.

The game advances on its own: the k-th step is taken ``k / speed`` seconds after the game
starts (deadlines from the start, so waiting never accumulates drift), with the last arrow
pressed since the previous step, or the board's idle action when none was.  SPACE starts
each game (arrow keys do not, so a held key cannot start the next game by accident); ``q``
stops the session (a game in progress is dropped), as do Ctrl-C, a closed terminal and
SIGTERM (raised here as ``KeyboardInterrupt``).  Every finished game is recorded before the
next one starts.
"""

from __future__ import annotations

import curses
import math
import os
import signal
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager, suppress
from typing import Any

from afd_bench.errors import InputError
from afd_bench.play.boards import Board
from afd_bench.play.recorder import Game, Recorder

QUIT = (ord("q"), ord("Q"))
START = (ord(" "),)
ARROW_KEYS = {
    curses.KEY_UP: "up",
    curses.KEY_DOWN: "down",
    curses.KEY_LEFT: "left",
    curses.KEY_RIGHT: "right",
}
MIN_COLUMNS = 40


class _Stop(Exception):
    """The player pressed q."""


class Interrupted(KeyboardInterrupt):
    """Ctrl-C, a closed terminal or SIGTERM stopped the session; ``dropped`` says what.

    ``hangup``: the terminal closed (SIGHUP), so nothing can be shown any more.
    """

    def __init__(self, dropped: str | None, hangup: bool = False):
        super().__init__(dropped or "")
        self.dropped, self.hangup = dropped, hangup


class _HangUp(KeyboardInterrupt):
    """SIGHUP: the terminal is gone."""


@contextmanager
def _signals_interrupt() -> Iterator[None]:
    """SIGHUP (the terminal closed) and SIGTERM stop the session as Ctrl-C does."""
    hangup = getattr(signal, "SIGHUP", None)

    def interrupt(signum: int, frame: Any) -> None:
        raise _HangUp if signum == hangup else KeyboardInterrupt

    saved = {}
    for sig in (hangup, signal.SIGTERM):
        if sig is None:
            continue
        try:
            saved[sig] = signal.signal(sig, interrupt)
        except (ValueError, OSError):  # not the main thread: leave the defaults
            pass
    try:
        yield
    finally:
        for sig, handler in saved.items():
            signal.signal(sig, handler)


@contextmanager
def _curses_screen() -> Iterator[Any]:
    """``curses.wrapper`` as a context, whose restoring never hides why the session ended.

    A closed terminal makes ``endwin`` fail; that failure must not replace the hang-up.
    """
    screen = curses.initscr()
    try:
        curses.noecho()
        curses.cbreak()
        screen.keypad(True)
        yield screen
    finally:
        for restore in (lambda: screen.keypad(False), curses.echo, curses.nocbreak, curses.endwin):
            with suppress(curses.error):
                restore()


def play_session(
    recorder: Recorder,
    env: Any,
    board: Board,
    *,
    speed: float,
    practice: int = 0,
    games: int | None = None,
) -> str | None:
    """Play ``practice`` unrecorded games, then recorded ones until ``games`` or q.

    Returns what q dropped (the game in progress, as "game 3 at step 41"), or None.  Raises
    ``InputError`` when stdin/stdout are not a terminal, the terminal cannot be driven, or
    it is too small; ``Interrupted`` on Ctrl-C (every finished game is already recorded).
    """
    if not (sys.stdin.isatty() and sys.stdout.isatty()):
        raise InputError(
            "afd-bench play needs a terminal: run it in a terminal window, with stdin and "
            "stdout not redirected"
        )
    session = _Session(recorder, env, board, speed, practice, games)
    with _signals_interrupt():
        try:
            with _curses_screen() as screen:
                session.run(screen)
        except curses.error as exc:
            raise InputError(
                f"cannot drive this terminal (TERM={os.environ.get('TERM', '')!r}): {exc}"
            ) from None
        except KeyboardInterrupt as exc:
            raise Interrupted(session.in_progress(), isinstance(exc, _HangUp)) from None
    return session.in_progress()


class _Session:
    def __init__(
        self,
        recorder: Recorder,
        env: Any,
        board: Board,
        speed: float,
        practice: int,
        games: int | None,
    ):
        self.recorder, self.env, self.board = recorder, env, board
        self.speed, self.practice, self.games = float(speed), int(practice), games
        self.screen: Any = None
        self.message = "SPACE: start   " + board.legend
        #: the game being played and its steps so far (None between games)
        self.playing: tuple[str, Game] | None = None

    def in_progress(self) -> str | None:
        if self.playing is None:
            return None
        label, game = self.playing
        return f"{label} at step {len(game)}"

    # -- drawing --------------------------------------------------------------------------------
    def _needed(self, picture: list[str]) -> tuple[int, int]:
        return len(picture) + 3, max(MIN_COLUMNS, max(len(line) for line in picture) + 1)

    def _check_size(self, picture: list[str]) -> None:
        rows, cols = self.screen.getmaxyx()
        need_rows, need_cols = self._needed(picture)
        if rows < need_rows or cols < need_cols:
            raise InputError(
                f"the terminal is {cols} columns x {rows} lines; playing "
                f"{self.board.domain} needs at least {need_cols} x {need_rows}: "
                "enlarge the window"
            )

    def _put(self, row: int, text: str) -> None:
        width = self.screen.getmaxyx()[1]
        try:
            self.screen.addstr(row, 0, text[: width - 1])
        except curses.error:
            pass  # the bottom-right cell: curses reports writing it, the text is shown

    def _draw(self, picture: list[str], status: str) -> None:
        self.screen.erase()
        self._put(0, status)
        for i, line in enumerate(picture):
            self._put(i + 1, line)
        self._put(len(picture) + 2, self.message)
        self.screen.refresh()

    def _status(self, label: str, step: int, score: float) -> str:
        rec = self.recorder
        wins = "" if rec.wins is None else f", {rec.wins} won"
        return (
            f"{self.board.domain} | {label} | step {step} | score {score:g} | "
            f"{self.speed:g}/s | {rec.teacher}: {len(rec.games)} recorded{wins}"
        )

    # -- the session ----------------------------------------------------------------------------
    def run(self, screen: Any) -> None:
        self.screen = screen
        with suppress(curses.error):  # a terminal that cannot hide the cursor
            curses.curs_set(0)
        try:
            for i in range(self.practice):
                seed = self.recorder.practice_seed(i)
                self._game(seed, f"practice {i + 1}/{self.practice}")
            while self.games is None or len(self.recorder.games) < self.games:
                total = "" if self.games is None else f"/{self.games}"
                label = f"game {len(self.recorder.games) + 1}{total}"
                game = self._game(self.recorder.next_seed(), label)
                self.recorder.add(game)
        except _Stop:
            return

    def _wait_for_start(self, picture: list[str], status: str) -> None:
        curses.flushinp()
        self.screen.timeout(-1)
        self._draw(picture, status)
        while True:
            ch = self.screen.getch()
            if ch in QUIT:
                raise _Stop
            if ch in START:
                return
            if ch == curses.KEY_RESIZE:
                self._check_size(picture)
                self._draw(picture, status)

    def _game(self, seed: int, label: str) -> Game:
        env, board = self.env, self.board
        obs, info = env.reset(seed=seed)
        picture = board.draw(env, obs)
        self._check_size(picture)
        self._wait_for_start(picture, self._status(label, 0, 0.0))
        self.message = board.legend
        curses.flushinp()
        game = Game(seed=seed)
        self.playing = (label, game)
        score = 0.0
        previous: int | None = None
        self._draw(picture, self._status(label, 0, score))
        start = time.monotonic()
        while True:
            pressed = self._keys_until(start + (len(game) + 1) / self.speed, picture)
            action = board.keys[pressed] if pressed else board.idle_action(previous)
            at = time.monotonic() - start
            nobs, reward, terminated, truncated, info = env.step(action)
            game.add(obs, action, float(reward), at)
            obs, previous, score = nobs, action, score + float(reward)
            picture = board.draw(env, obs)
            self._draw(picture, self._status(label, len(game), score))
            if terminated or truncated:
                break
        self.playing = None
        if getattr(env, "metric", None) == "success_rate":
            game.success = bool(info.get("success"))
        outcome = info.get("outcome") or ("time out" if truncated else "game over")
        game.outcome = str(outcome)
        won = {True: "won", False: "lost", None: "over"}[game.success]
        self.message = (
            f"{label} {won} ({game.outcome}, score {score:g}, {len(game)} steps)   "
            "SPACE: next game   q: finish"
        )
        return game

    def _keys_until(self, deadline: float, picture: list[str]) -> str | None:
        """Read keys until ``deadline``; return the last arrow pressed (None: none)."""
        pressed = None
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                return pressed
            self.screen.timeout(max(1, math.ceil(left * 1000)))
            ch = self.screen.getch()
            if ch in QUIT:
                raise _Stop
            if ch == curses.KEY_RESIZE:
                self._check_size(picture)
            name = ARROW_KEYS.get(ch)
            if name in self.board.keys:
                pressed = name
