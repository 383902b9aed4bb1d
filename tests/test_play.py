"""``afd-bench play``: a person's games, recorded through a real (pseudo-)terminal.

The command runs in a child process whose controlling terminal is a pty; the test types
the keys (SPACE starts a game, the up arrow moves the frog, Ctrl-C interrupts) and reads
the file each finished game is added to.  Known answers: a Frogger game with no key
pressed stays on the start bank until the 200-step cut (200 ``stay`` samples, a failure),
and a Pong game with no key pressed jitters Up, Down, Up, ... and misses the serve at step
18.  Every recorded game is replayed from its recorded seed and actions, so its features
and success are checked against the game itself; the recorded clock is checked against the
asked speed; Ctrl-C during a game keeps the games finished before it.
"""

from __future__ import annotations

import fcntl
import json
import os
import pty
import select
import struct
import sys
import termios
import textwrap
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest

from afd_bench.cli import main
from afd_bench.demos import META_PREFIX, PARQUET_KEY, Demonstrations, read_demos
from afd_bench.play import game_seed
from afd_bench.plugins import build

UP = b"\x1bOA"  # the up arrow as xterm sends it in keypad mode (curses switches it on)
SPEED = 50.0
READY = b"SPACE: start"  # the first screen's help line


class Terminal:
    """``afd-bench ARGS`` in a child process on a pseudo-terminal of ``cols`` x ``rows``."""

    def __init__(self, args: list[str], cwd: Path, cols: int = 80, rows: int = 30):
        pid, fd = pty.fork()
        if pid == 0:  # the child: the pty is its controlling terminal
            try:
                fcntl.ioctl(0, termios.TIOCSWINSZ, struct.pack("HHHH", rows, cols, 0, 0))
                os.chdir(cwd)
                # readline (imported by pytest) exports LINES and COLUMNS in the C environment,
                # which curses would believe over the terminal: pass a clean one
                env = {k: v for k, v in os.environ.items() if k not in ("LINES", "COLUMNS")}
                env["TERM"] = "xterm"
                os.execve(sys.executable, [sys.executable, "-m", "afd_bench", *args], env)
            finally:
                os._exit(127)
        self.pid, self.fd, self.output = pid, fd, bytearray()
        self.code: int | None = None

    def pump(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while (left := end - time.monotonic()) > 0:
            ready, _, _ = select.select([self.fd], [], [], min(left, 0.01))
            if ready:
                try:
                    self.output.extend(os.read(self.fd, 65536))
                except OSError:  # the child closed the terminal
                    time.sleep(min(left, 0.01))

    def send(self, keys: bytes) -> None:
        os.write(self.fd, keys)

    def wait_for(self, marker: bytes, timeout: float = 60) -> None:
        end = time.monotonic() + timeout
        while marker not in self.output:
            assert time.monotonic() < end, f"no {marker!r} on the screen: {self.text()[-500:]}"
            assert self.poll() is None, f"exited {self.code}: {self.text()[-500:]}"
            self.pump(0.05)

    def poll(self) -> int | None:
        if self.code is None:
            pid, status = os.waitpid(self.pid, os.WNOHANG)
            if pid:
                self.code = os.waitstatus_to_exitcode(status)
        return self.code

    def wait(self, timeout: float = 60, keys: bytes = b"") -> int:
        """The exit code; ``keys`` are typed every 0.2 s meanwhile (e.g. SPACE)."""
        end = time.monotonic() + timeout
        while self.poll() is None:
            if time.monotonic() > end:
                os.kill(self.pid, 9)
                self.poll()
                raise AssertionError(f"still running: {self.text()[-500:]}")
            if keys:
                self.send(keys)
            self.pump(0.2)
        self.pump(0.1)
        os.close(self.fd)
        return int(self.code or 0)

    def text(self) -> str:
        return self.output.decode("utf-8", "replace")


def played(path: Path) -> list[dict]:
    """The per-game records in a file's metadata (none while the file does not exist)."""
    if not path.exists():
        return []
    if path.suffix == ".csv":
        with open(path, encoding="utf-8") as fh:
            meta = json.loads(fh.readline()[len(META_PREFIX) :])
    else:
        meta = json.loads(pq.read_schema(path).metadata[PARQUET_KEY])
    return meta["info"]["played"]


def play_until(term: Terminal, path: Path, games: int, up: bool, timeout: float = 60) -> None:
    """SPACE (and with ``up`` the up arrow at every step) until ``path`` holds ``games``."""
    end = time.monotonic() + timeout
    while len(played(path)) < games:
        assert time.monotonic() < end, f"{path} has {len(played(path))} games"
        assert term.poll() is None, term.text()[-500:]
        term.send(b" ")  # starts a game, or does nothing during one
        for _ in range(50):  # going up, the frog reaches the goal or dies within 7 steps
            if up:
                term.send(UP)
            term.pump(1 / SPEED / 2)


def replay(demos: Demonstrations, record: dict) -> tuple[np.ndarray, bool, int]:
    """Replay one recorded game from its seed and actions: (features, success, steps left)."""
    env = build("domain", "frogger")
    rows = demos.table[demos.table["episode"] == record["episode"]]
    obs, _ = env.reset(seed=record["seed"])
    seen, info, left = [], {}, len(rows)
    for action in rows["action"]:
        seen.append(obs)
        obs, _, terminated, truncated, info = env.step(int(action))
        left -= 1
        if terminated or truncated:
            break
    return np.array(seen), bool(info.get("success")), left


def test_a_recorded_session_round_trips_into_compare(tmp_path, capsys):
    path = tmp_path / "games.csv"
    term = Terminal(
        ["play", "frogger", "-o", path.name, "--teacher", "alice", "--speed", str(SPEED),
         "--practice", "1", "--games", "3"],
        tmp_path,
    )  # fmt: skip
    term.wait_for(READY)
    play_until(term, path, 1, up=True)  # the practice game, then game 1
    play_until(term, path, 2, up=False)  # game 2: no key pressed at all
    for _ in range(3):  # start game 3 and leave the frog waiting (200 steps: 4 s) ...
        term.send(b" ")
        term.pump(0.2)
    term.send(b"\x03")  # ... and interrupt it
    assert term.wait(timeout=30) == 130
    text = term.text()
    assert "recorded 2 games of frogger by alice" in text
    assert "stopped during game 3/3 at step" in text and "that game is not recorded" in text
    assert "afd-bench: interrupted" in text and "Traceback" not in text
    assert sorted(p.name for p in tmp_path.iterdir()) == ["games.csv"]  # no .tmp left

    demos = read_demos(path, build("domain", "frogger"))
    records = played(path)
    assert demos.domain == "frogger" and set(demos.teachers) == {"alice"}
    assert [r["episode"] for r in records] == [0, 1] == sorted(demos.table["episode"].unique())
    # game K of a player starts from stream K of the seed; the practice game is not recorded
    assert [r["seed"] for r in records] == [game_seed(0, 0, 0), game_seed(0, 0, 1)]
    for record in records:
        features, success, left = replay(demos, record)
        rows = demos.table[demos.table["episode"] == record["episode"]]
        assert left == 0 and len(rows) == record["steps"]  # the game ended at its last sample
        assert np.array_equal(features, rows.loc[:, list(demos.feature_names)].to_numpy())
        assert set(rows["success"]) == {success} and record["success"] == success
    idle = demos.table[demos.table["episode"] == 1]
    assert len(idle) == 200 and set(idle["action"]) == {0}  # 200 x stay: cut at max_steps
    assert records[1]["outcome"] == "timeout" and records[1]["success"] is False
    assert records[1]["return"] == -200.0
    first = demos.table[demos.table["episode"] == 0]
    assert 1 in set(first["action"]) and len(first) < 200  # the frog went up, and ended

    # the clock: 199 intervals between the 200 steps of game 2, as recorded per step
    times = np.array(records[1]["step_times"])
    measured = (len(times) - 1) / (times[-1] - times[0])
    print(f"asked {SPEED} steps/s, measured {measured:.3f} over {times[-1] - times[0]:.2f} s")
    assert abs(measured - SPEED) / SPEED < 0.05
    assert records[1]["measured_speed"] == pytest.approx(measured, rel=1e-3)
    assert np.all(np.diff(times) > 0) and records[1]["speed"] == SPEED

    suite = tmp_path / "tiny.toml"
    suite.write_text(
        textwrap.dedent("""\
        name = "tiny"
        [defaults]
        seeds = 1
        evaluation = { every = 5, episodes = 2, final_episodes = 2 }
        [experiments.frogger]
        domain = "frogger"
        [[experiments.frogger.methods]]
        selector = "all"
        solver = "direct-lfd"
        """)
    )
    out = tmp_path / "out"
    code = main(
        ["compare", str(suite), "--domain", "frogger", "--demos", str(path), "--keep", "all",
         "--in-process", "-o", str(out)]
    )  # fmt: skip
    assert code == 0, capsys.readouterr().err
    capsys.readouterr()
    assert main(["report", str(out), "--format", "json"]) == 0
    [run] = json.loads(capsys.readouterr().out)
    assert run["status"] == "ok" and run["demos"] == str(path)
    assert run["n_demo_samples_recorded"] == len(demos) and run["n_demo_episodes_recorded"] == 2


def test_a_closed_terminal_keeps_the_finished_games(tmp_path):
    path = tmp_path / "games.parquet"
    term = Terminal(["play", "frogger", "-o", path.name, "--speed", str(SPEED)], tmp_path)
    term.wait_for(READY)
    play_until(term, path, 1, up=True)
    for _ in range(3):  # game 2 under way (200 steps: 4 s) ...
        term.send(b" ")
        term.pump(0.2)
    os.close(term.fd)  # ... when the terminal window closes: SIGHUP
    end = time.monotonic() + 30
    while term.poll() is None:
        assert time.monotonic() < end, "still running after its terminal closed"
        time.sleep(0.05)
    assert term.code == 130  # interrupted, quietly: there is no terminal to print on
    demos = read_demos(path, build("domain", "frogger"))
    assert demos.n_episodes == 1 and len(played(path)) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["games.parquet"]  # no .tmp left


def test_pong_with_no_key_jitters_and_misses_the_serve_and_q_stops(tmp_path):
    path = tmp_path / "pong.parquet"
    term = Terminal(["play", "pong", "-o", path.name, "--speed", str(SPEED), "--games", "2"],
                    tmp_path)  # fmt: skip
    term.wait_for(READY)
    term.send(b" ")  # game 1, no key pressed
    end = time.monotonic() + 30
    while not played(path):
        assert time.monotonic() < end and term.poll() is None, term.text()[-500:]
        term.pump(0.05)
    assert term.wait(keys=b"q") == 0, term.text()[-800:]  # q before game 2 starts
    demos = read_demos(path, build("domain", "pong"))
    # no idle action in Pong: a step without a key alternates Up (0) and Down (1)
    assert demos.table["action"].tolist() == [0, 1] * 9
    assert demos.table["reward"].sum() == 0 and demos.table["success"].isna().all()
    assert played(path)[0]["outcome"] == "game over"
    text = term.text()
    assert "recorded 1 game of pong by human, mean score 0: 18 samples" in text
    assert "stopped during" not in text and "Traceback" not in text


def test_a_terminal_too_small_is_a_clear_error(tmp_path):
    term = Terminal(["play", "frogger", "-o", "g.csv"], tmp_path, cols=30, rows=8)
    assert term.wait() == 2
    assert "the terminal is 30 columns x 8 lines; playing frogger needs at least 40 x 11" in (
        term.text()
    )
    assert not (tmp_path / "g.csv").exists()


def test_bad_play_arguments_exit_2_before_the_game(tmp_path, capsys):
    pong = build("domain", "pong")
    row = {"teacher": ["a"], "episode": [0], "step": [0]}
    row.update({name: [1] for name in pong.feature_names})
    other = Demonstrations(
        pd.DataFrame({**row, "action": [0]}),
        pong.feature_names,
        pong.cardinalities,
        pong.action_names,
        "pong",
    ).write(tmp_path / "pong.csv")
    cases = [
        (["play", "frogger", "-o", str(other)], "has features paddle-Y"),
        (["play", "chain", "-o", str(tmp_path / "c.csv")], "cannot be played in the terminal"),
        (["play", "frogger", "-o", str(tmp_path / "g.txt")], "unknown file type"),
        (["play", "frogger", "-o", str(tmp_path / "g.csv"), "--teacher", " "], "printable"),
        (["play", "frogger", "-o", str(tmp_path / "g.csv"), "--speed", "0"], "must be a positive"),
        # pytest's stdin is not a terminal
        (["play", "frogger", "-o", str(tmp_path / "g.csv")], "needs a terminal"),
    ]
    for argv, message in cases:
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert message in err and err.count("\n") == 1, (argv, err)
    assert not (tmp_path / "g.csv").exists()
