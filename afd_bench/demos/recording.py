"""Recording demonstrations: a domain's teachers play, every sample is kept."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import pandas as pd

from afd_bench.demos.table import Demonstrations, domain_name
from afd_bench.seeding import child_seed


def record_demos(
    domain_factory: Callable[[], Any],
    teachers: Sequence[Any],
    episodes: int | None,
    seed: np.random.SeedSequence,
) -> Demonstrations:
    """Let each teacher play ``episodes`` games and record every sample.

    With ``episodes=None`` each teacher plays its own session, ``teacher.params["episodes"]``
    games (20 if it has none): people fit different numbers of games into the same time.
    Teacher ``i`` plays from its own child of ``seed``, so adding a teacher does not change
    the others' games.
    """
    env = domain_factory()
    rows: list[tuple] = []
    feats: list[np.ndarray] = []
    for ti, teacher in enumerate(teachers):
        rng = np.random.default_rng(child_seed(seed, ti))
        n_games = int(teacher.params.get("episodes", 20)) if episodes is None else int(episodes)
        for ep in range(n_games):
            obs, info = env.reset(seed=int(rng.integers(2**31)))
            agent = teacher.start(env, rng)
            start = len(rows)
            step = 0
            while True:
                a = int(agent.act(obs))
                nobs, r, terminated, truncated, info = env.step(a)
                rows.append((teacher.name, ep, step, a, float(r)))
                feats.append(np.asarray(obs, dtype=np.int64))
                obs, step = nobs, step + 1
                if terminated or truncated:
                    break
            succ = info.get("success") if env.metric == "success_rate" else None
            rows[start:] = [(*row, succ) for row in rows[start:]]
    table = pd.DataFrame(
        rows, columns=["teacher", "episode", "step", "action", "reward", "success"]
    )
    fx = pd.DataFrame(
        np.vstack(feats) if feats else np.zeros((0, len(env.feature_names))),
        columns=list(env.feature_names),
    ).astype(np.int64)
    table = pd.concat(
        [table[["teacher", "episode", "step"]], fx, table[["action", "reward", "success"]]], axis=1
    )
    return Demonstrations(
        table,
        tuple(env.feature_names),
        tuple(env.cardinalities),
        tuple(env.action_names),
        domain_name(env),
        {"teachers": [t.to_json() for t in teachers]},
    )
