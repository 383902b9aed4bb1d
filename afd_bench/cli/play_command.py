"""``afd-bench play``: record a person playing a domain in the terminal."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from afd_bench.cli.prepare import check_demos_output, load_plugins_reporting
from afd_bench.errors import InputError

if TYPE_CHECKING:
    from afd_bench.play import Recorder


def _summary(recorder: Recorder, asked: float, dropped: str | None = None) -> str:
    n = len(recorder.games)
    note = f" (stopped during {dropped}: that game is not recorded)" if dropped else ""
    if n == 0:
        return f"no game finished; {recorder.path} unchanged{note}"
    won = "" if recorder.wins is None else f", {recorder.wins} won"
    scores = [sum(g.rewards) for g in recorder.games]
    speed = recorder.measured_speed()
    clock = "" if speed is None else f"; clock {speed:.2f} steps/s (asked {asked:g})"
    return (
        f"recorded {n} game{'s' if n != 1 else ''} of {recorder.env.name} by "
        f"{recorder.teacher}{won}, mean score {sum(scores) / n:g}: {recorder.samples} "
        f"samples added to {recorder.path}{clock}{note}"
    )


def cmd_play(args: argparse.Namespace) -> int:
    try:
        # lazy: start-up time, and curses is missing from some Pythons (Windows)
        from afd_bench.play import Recorder, board_for, play_session
    except ImportError as exc:
        raise InputError(
            f"afd-bench play needs the standard library's curses ({exc}); on Windows, "
            "pip install windows-curses"
        ) from None
    load_plugins_reporting()
    out = Path(args.output)
    check_demos_output(out)
    teacher = str(args.teacher).strip()
    if not teacher or not teacher.isprintable():
        raise InputError(f"--teacher {args.teacher!r}: give the player a printable name")
    env, board = board_for(args.domain)
    speed = float(args.speed or board.speed)
    recorder = Recorder(out, env, teacher, speed=speed, seed=args.seed)
    try:
        dropped = play_session(
            recorder, env, board, speed=speed, practice=args.practice, games=args.games
        )
    except KeyboardInterrupt as exc:
        if getattr(exc, "hangup", False):
            return 130  # the terminal closed: nothing to show it on; the file is complete
        try:
            print(_summary(recorder, speed, getattr(exc, "dropped", None)))
            sys.stdout.flush()
        except OSError:
            pass  # the terminal is gone; the file holds every finished game
        raise
    print(_summary(recorder, speed, dropped))
    return 0
