"""A person's games as demonstrations: each finished game is added to the file at once.

The file is an ordinary demonstrations file (``afd_bench.demos``): one row per sample, the
player's name as the teacher, the game's success where the domain measures it.  Adding a
game rewrites the file atomically (a temporary file, then a rename), so a session stopped
at any moment -- Ctrl-C, a closed terminal, a kill -- leaves every finished game and never a
half-written file.  An existing file is added to: it must be of the same domain, and a
player's episodes continue its numbering.

Each game's clock goes to the file's metadata, ``info["played"]``: the asked speed, the
seconds since the game's start at which each step was taken (``step_times``), the measured
speed over them, the wall-clock start, the reset seed (the game can be replayed from it and
the recorded actions) and the outcome.

Seeds: game K of a player (their episode K) starts from stream K of the session seed, so
every player of one seed meets the same sequence of games, and adding a session continues
the sequence; practice games use streams of their own.
"""

from __future__ import annotations

import datetime as dt
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from afd_bench.demos import Demonstrations, domain_name, read_demos
from afd_bench.seeding import child_seed, integer_seeds

STREAM_GAMES, STREAM_PRACTICE = 0, 1


@dataclass
class Game:
    """One game as it was played: the samples and the clock."""

    seed: int
    started: str = field(default_factory=lambda: _now())
    observations: list[np.ndarray] = field(default_factory=list)
    actions: list[int] = field(default_factory=list)
    rewards: list[float] = field(default_factory=list)
    #: seconds since the game started at which each step was taken
    step_times: list[float] = field(default_factory=list)
    success: bool | None = None
    outcome: str | None = None

    def add(self, obs: np.ndarray, action: int, reward: float, at: float) -> None:
        self.observations.append(np.asarray(obs, dtype=np.int64))
        self.actions.append(int(action))
        self.rewards.append(float(reward))
        self.step_times.append(float(at))

    def __len__(self) -> int:
        return len(self.actions)

    def measured_speed(self) -> float | None:
        """Steps per second between the first and the last step (None under two steps)."""
        if len(self.step_times) < 2 or self.step_times[-1] <= self.step_times[0]:
            return None
        return (len(self.step_times) - 1) / (self.step_times[-1] - self.step_times[0])


def _now() -> str:
    """The wall-clock time, to the second, in UTC (when a game started)."""
    return dt.datetime.now(dt.UTC).isoformat(timespec="seconds")


def game_seed(seed: int, stream: int, index: int) -> int:
    """The reset seed of game ``index`` of ``stream`` (games or practice) of ``seed``."""
    return integer_seeds(child_seed(np.random.SeedSequence(seed), stream), index, 1)[0]


class Recorder:
    """Adds a player's finished games to a demonstrations file (see the module docstring)."""

    def __init__(self, path: Path, env: Any, teacher: str, *, speed: float, seed: int):
        self.path, self.env, self.teacher = Path(path), env, teacher
        self.speed, self.seed = float(speed), int(seed)
        self.before: Demonstrations | None = None
        if self.path.exists():
            self.before = read_demos(self.path, env)
        mine = self._previous_episodes()
        self.first_episode = int(mine.max()) + 1 if len(mine) else 0
        self.games: list[Game] = []

    def _previous_episodes(self) -> np.ndarray:
        if self.before is None:
            return np.zeros(0, dtype=np.int64)
        t = self.before.table
        return t.loc[t["teacher"].astype(str) == self.teacher, "episode"].to_numpy()

    @property
    def next_episode(self) -> int:
        return self.first_episode + len(self.games)

    def next_seed(self) -> int:
        return game_seed(self.seed, STREAM_GAMES, self.next_episode)

    def practice_seed(self, index: int) -> int:
        return game_seed(self.seed, STREAM_PRACTICE, index)

    def add(self, game: Game) -> None:
        """Record a finished game: the file is rewritten, atomically, with it added."""
        episode = self.next_episode
        env = self.env
        n = len(game)
        table = pd.DataFrame(
            {"teacher": [self.teacher] * n, "episode": episode, "step": np.arange(n)}
        )
        feats = pd.DataFrame(
            np.vstack(game.observations) if n else np.zeros((0, len(env.feature_names))),
            columns=list(env.feature_names),
        ).astype(np.int64)
        table = pd.concat([table, feats], axis=1)
        table["action"] = np.asarray(game.actions, dtype=np.int64)
        table["reward"] = np.asarray(game.rewards, dtype=float)
        table["success"] = pd.Series([game.success] * n, dtype=object)
        info: dict[str, Any] = dict(self.before.info) if self.before is not None else {}
        played = list(info.get("played", []))
        speed = game.measured_speed()
        played.append(
            {
                "teacher": self.teacher,
                "episode": episode,
                "seed": game.seed,
                "started": game.started,
                "speed": self.speed,
                "measured_speed": None if speed is None else round(speed, 4),
                "steps": n,
                "outcome": game.outcome,
                "success": game.success,
                "return": float(sum(game.rewards)),
                "step_times": [round(t, 4) for t in game.step_times],
            }
        )
        info["played"] = played
        if self.before is not None:
            table = pd.concat([self.before.table, table], ignore_index=True)
        demos = Demonstrations(
            table,
            tuple(env.feature_names),
            tuple(int(c) for c in env.cardinalities),
            tuple(str(a) for a in env.action_names),
            domain_name(env),
            info,
        )
        demos.write(self.path)
        self.before = demos
        self.games.append(game)

    # -- the session's figures ------------------------------------------------------------------
    @property
    def samples(self) -> int:
        return sum(len(g) for g in self.games)

    @property
    def wins(self) -> int | None:
        """Games won, where the domain measures success (None elsewhere)."""
        if getattr(self.env, "metric", None) != "success_rate":
            return None
        return sum(1 for g in self.games if g.success)

    def measured_speed(self) -> float | None:
        """Steps per second over every step interval of the session's games."""
        steps = sum(len(g.step_times) - 1 for g in self.games if len(g.step_times) > 1)
        seconds = sum(g.step_times[-1] - g.step_times[0] for g in self.games if len(g) > 1)
        return steps / seconds if seconds > 0 else None
