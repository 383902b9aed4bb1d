"""Steps per second of Monte Carlo control: compiled kernel, Gymnasium path, plain-Python loop.

Run from the repository root:  python benchmarks/bench_kernels.py [--quick] [--json PATH]

For each built-in domain, ``mc`` learns in the paper's abstract space (Frogger: the five key
cells; Pong: the four key features; chain: F1) on both paths in the same run -- the domain's
compiled kernel (``kernel=True``, the default) and the Gymnasium ``Env`` (``kernel=False``)
-- and the figure is training steps over the solver's seconds (evaluation included, as in a
run).  The third column is a plain-Python loop over the same dynamics: the kernel's own
functions run uncompiled (``py_func``) with random actions, no Gymnasium and no solver, the
floor a hand-written Python game loop would reach.  The compiled path is warmed up first
(its cache loaded), so compilation is not timed.

The growth table: compiled Monte Carlo on Frogger with more and more features (the five key
cells, then more cells around the frog, up to the raw 254), steps per second against the
table's size -- dense tables first, hashed beyond 4 million abstract states.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from afd_bench.domains.chain import Chain
from afd_bench.domains.frogger import Frogger
from afd_bench.domains.frogger.board import FEATURE_NAMES, KEY_FEATURES, OFFSETS
from afd_bench.domains.kernel import RUNNING, STATUS
from afd_bench.domains.pong import Pong
from afd_bench.solvers.base import Budget, EvalSettings, Task
from afd_bench.solvers.monte_carlo import MonteCarlo

DOMAINS = {
    "frogger": (Frogger, tuple(FEATURE_NAMES.index(n) for n in KEY_FEATURES)),
    "pong": (Pong, (0, 1, 2, 3)),
    "chain": (Chain, (0,)),
}


def _task(factory, features, episodes: int, every: int) -> Task:
    return Task(
        domain_factory=factory,
        features=features,
        feature_names=(),
        demos=None,
        budget=Budget(episodes=episodes),
        evaluation=EvalSettings(every=every, episodes=5, stop_on_converge=False),
        seed=np.random.SeedSequence(0),
        eval_seeds=tuple(range(5)),
    )


def mc_rate(factory, features, episodes: int, kernel: bool) -> dict:
    """Monte Carlo's training steps per solver second on one path."""
    every = max(episodes // 10, 1)
    result = MonteCarlo(kernel=kernel).learn(_task(factory, features, episodes, every))
    return {
        "path": result.info["path"],
        "steps": result.steps,
        "seconds": result.seconds,
        "steps_per_second": result.steps / result.seconds,
        "policy_size": result.policy_size,
        "table": result.info["table"],
    }


def plain_python_rate(factory, features, steps: int) -> float:
    """Random-action steps a second of the kernel's dynamics run as plain Python."""
    env = factory()
    k = env.kernel()
    reset, step, observe = k.reset.py_func, k.step.py_func, k.observe.py_func
    feats = np.asarray(features, dtype=np.int64)
    out = np.zeros(len(feats), dtype=np.int64)
    n_actions = len(env.action_names)
    rng = np.random.default_rng(0)
    actions = rng.integers(n_actions, size=steps).tolist()
    s = k.new_state()
    np.random.seed(0)
    reset(s, False)
    t0 = time.perf_counter()
    for a in actions:
        observe(s, feats, out)
        step(s, a)
        if s[STATUS] != RUNNING:
            reset(s, False)
    return steps / (time.perf_counter() - t0)


def frogger_growth(episodes: int) -> list[dict]:
    """Compiled MC on Frogger with wider and wider windows of cells around the frog."""
    by_distance = sorted(range(len(OFFSETS)), key=lambda i: (max(map(abs, OFFSETS[i])), i))
    key = list(DOMAINS["frogger"][1])
    rows = []
    for width in (5, 8, 12, 24, 48, 254):
        feats = key + [i for i in by_distance if i not in key][: width - len(key)]
        r = mc_rate(Frogger, tuple(sorted(feats[:width])), episodes, True)
        rows.append({"features": width, **r})
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer episodes (a rough figure)")
    ap.add_argument("--json", type=Path, default=None, help="write the figures here")
    args = ap.parse_args(argv)
    scale = 0.2 if args.quick else 1.0
    episodes = {"frogger": 20_000, "pong": 2_000, "chain": 20_000}
    slow_episodes = {"frogger": 2_000, "pong": 200, "chain": 2_000}
    out: dict = {"domains": {}, "growth": []}
    for name, (factory, features) in DOMAINS.items():
        mc_rate(factory, features, 20, True)  # load the compiled code
        fast = mc_rate(factory, features, int(episodes[name] * scale), True)
        slow = mc_rate(factory, features, int(slow_episodes[name] * scale), False)
        plain = plain_python_rate(factory, features, int(200_000 * scale))
        out["domains"][name] = {
            "compiled": fast,
            "gymnasium": slow,
            "plain_python_steps_per_second": plain,
            "ratio_to_gymnasium": fast["steps_per_second"] / slow["steps_per_second"],
            "ratio_to_plain_python": fast["steps_per_second"] / plain,
        }
    out["growth"] = frogger_growth(int(5_000 * scale))
    print("Monte Carlo in the abstract space: training steps per second")
    head = ("domain", "compiled", "gymnasium", "plain Py", "x gym", "x py")
    print(f"{head[0]:<8} {head[1]:>12} {head[2]:>11} {head[3]:>10} {head[4]:>7} {head[5]:>6}")
    for name, d in out["domains"].items():
        print(
            f"{name:<8} {d['compiled']['steps_per_second']:>12,.0f} "
            f"{d['gymnasium']['steps_per_second']:>11,.0f} "
            f"{d['plain_python_steps_per_second']:>10,.0f} "
            f"{d['ratio_to_gymnasium']:>7.0f} {d['ratio_to_plain_python']:>6.1f}"
        )
    print("\nCompiled Monte Carlo on Frogger: steps per second against the table")
    print(f"{'features':>8} {'table':>7} {'policy size':>12} {'steps/s':>12}")
    for g in out["growth"]:
        print(
            f"{g['features']:>8} {g['table']:>7} {g['policy_size']:>12,} "
            f"{g['steps_per_second']:>12,.0f}"
        )
    if args.json is not None:
        args.json.write_text(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
