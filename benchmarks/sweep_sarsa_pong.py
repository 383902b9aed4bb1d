"""The parameter sweep behind "RL alone (Sarsa)" on Pong: the baseline made as good as we could.

Run from the repository root:  python benchmarks/sweep_sarsa_pong.py [--episodes N] [--json PATH]

Sarsa(lambda) learns on Pong's full state (all five features, a hashed table) on sweep seeds
1000 and up -- never the seeds the paper suite reports -- for each setting of a small grid
(step size, trace decay, exploration, initial values), with the suite's evaluation (10 games
every 100 episodes).  Printed per setting: the median episode at which the greedy policy
first held 60 for three evaluations (``episodes_to_max``; "-" where a seed never did), the
number of seeds that got there, and the median final evaluation.  Settings are ranked by
seeds at 60, then median episodes to 60, then final return; the suite uses the winner.
"""

from __future__ import annotations

import argparse
import itertools
import json
from pathlib import Path

import numpy as np

from afd_bench.domains.pong import Pong
from afd_bench.solvers.base import Budget, EvalSettings, Task
from afd_bench.solvers.sarsa_lambda import SarsaLambda

GRID = {
    "alpha": (0.1, 0.3, 0.5),
    "lam": (0.8, 0.95),
    "epsilon": (0.0, 0.01),
    "init": (0.0, 10.0),
}


def run(params: dict, seed: int, episodes: int) -> dict:
    task = Task(
        domain_factory=Pong,
        features=None,
        feature_names=(),
        demos=None,
        budget=Budget(episodes=episodes),
        evaluation=EvalSettings(every=100, episodes=10),
        seed=np.random.SeedSequence(seed),
        eval_seeds=tuple(int(s) for s in np.random.default_rng(seed).integers(2**31 - 1, size=10)),
    )
    result = SarsaLambda(**params).learn(task)
    return {
        "episodes_to_max": result.max_reached_episode,
        "final": result.curve[-1].metric,
        "episodes": result.episodes,
        "seconds": result.seconds,
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=20_000)
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args(argv)
    rows = []
    for values in itertools.product(*GRID.values()):
        params = dict(zip(GRID, values, strict=True))
        runs = [run(params, 1000 + k, args.episodes) for k in range(args.seeds)]
        reached = [r["episodes_to_max"] for r in runs if r["episodes_to_max"] is not None]
        row = {
            "params": params,
            "at_60": len(reached),
            "median_to_60": float(np.median(reached)) if reached else None,
            "median_final": float(np.median([r["final"] for r in runs])),
            "seconds": sum(r["seconds"] for r in runs),
            "runs": runs,
        }
        rows.append(row)
        print(
            f"{params}  at 60: {row['at_60']}/{args.seeds}  median to 60: "
            f"{row['median_to_60'] if reached else '-'}  median final: {row['median_final']:.1f}"
            f"  ({row['seconds']:.0f} s)",
            flush=True,
        )
    rows.sort(key=lambda r: (-r["at_60"], r["median_to_60"] or 1e18, -r["median_final"]))
    print("best:", rows[0]["params"])
    if args.json is not None:
        args.json.write_text(json.dumps(rows, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
