"""c45-greedy on a Frogger-sized table, against mlxtend's backward SequentialFeatureSelector.

Builds a synthetic 17,000 x 306 table (5 values per feature; 14 teachers, ~460 episodes in
which the state drifts step by step; the action depends on 5 key features, with each teacher
slipping 5-35% of the time), then times

* c45-greedy's fast path without prefilter (the whole elimination, default parameters);
* the peer: ONE backward step of
  ``mlxtend SequentialFeatureSelector(DecisionTreeClassifier(criterion="entropy"),
  forward=False, cv=10)`` -- at ``--peer-features`` columns (the key features plus the first
  others), extrapolated to 306 columns when narrower.  Two extrapolations are printed: from
  the narrow step (fit time taken as linear in the number of columns) and from the measured
  cost of one full-width candidate (10 fits on 305 columns) times the 306 candidates;
* optionally (``--plain-features N``) our plain algorithm (``fast=False``) against the fast
  path on an N-column table, checking that both choose the same subset.

Usage: ``python benchmarks/bench_c45_greedy.py [--peer-features 40] [--plain-features 0]
[--n-jobs 2] [--no-peer] [--json PATH]``.  Every figure says whether it was measured or
extrapolated; ``--no-peer`` skips mlxtend, ``--json PATH`` writes the figures.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # run from a source checkout

from afd_bench.selectors.c45_greedy import C45Greedy  # noqa: E402

KEY = (17, 58, 121, 190, 263)


def make_table(
    n_rows=17_000, n_features=306, n_values=5, n_teachers=14, n_episodes=460, n_actions=5, seed=0
):
    """The synthetic demonstrations: X, actions, teacher and episode of each sample."""
    rng = np.random.default_rng(seed)
    lengths = rng.multinomial(n_rows - 5 * n_episodes, np.ones(n_episodes) / n_episodes) + 5
    X = np.empty((n_rows, n_features), dtype=np.int64)
    episode = np.repeat(np.arange(n_episodes), lengths)
    row = 0
    for length in lengths:  # each step redraws ~15% of the cells: states drift within episodes
        state = rng.integers(0, n_values, n_features)
        for _ in range(length):
            change = rng.random(n_features) < 0.15
            state = np.where(change, rng.integers(0, n_values, n_features), state)
            X[row] = state
            row += 1
    a, b, c, d, e = (X[:, k] for k in KEY)
    table = rng.integers(0, n_actions, size=(n_values,) * 3)
    y = np.where(d == 0, e % n_actions, table[a, b, c])
    teacher = episode * n_teachers // n_episodes
    slip = rng.random(n_rows) < np.linspace(0.05, 0.35, n_teachers)[teacher]
    y = np.where(slip, rng.integers(0, n_actions, n_rows), y)
    return X, y, teacher, episode


def narrow(X, width):
    cols = list(KEY) + [j for j in range(X.shape[1]) if j not in KEY][: max(width - len(KEY), 0)]
    return X[:, sorted(cols)], sorted(cols)


def time_ours(X, y, teacher, episode, n_jobs, fast=True):
    t0 = time.perf_counter()
    sel = C45Greedy(fast=fast, n_jobs=n_jobs).fit(X, y, groups=teacher, episodes=episode)
    return time.perf_counter() - t0, sel


def time_peer_step(X, y, n_jobs):
    from mlxtend.feature_selection import SequentialFeatureSelector
    from sklearn.tree import DecisionTreeClassifier

    sfs = SequentialFeatureSelector(
        DecisionTreeClassifier(criterion="entropy", random_state=0),
        k_features=X.shape[1] - 1,
        forward=False,
        cv=10,
        n_jobs=n_jobs,
    )
    t0 = time.perf_counter()
    sfs.fit(X, y)
    return time.perf_counter() - t0


def time_one_candidate(X, y):
    from sklearn.model_selection import cross_val_score
    from sklearn.tree import DecisionTreeClassifier

    t0 = time.perf_counter()
    cross_val_score(DecisionTreeClassifier(criterion="entropy", random_state=0), X[:, 1:], y, cv=10)
    return time.perf_counter() - t0


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--peer-features",
        type=int,
        default=40,
        help="columns for the measured mlxtend step (306: no extrapolation)",
    )
    ap.add_argument(
        "--plain-features",
        type=int,
        default=0,
        help="also compare fast=False with fast=True at this width (0: skip)",
    )
    ap.add_argument("--n-jobs", type=int, default=2)
    ap.add_argument(
        "--skip-candidate",
        action="store_true",
        help="skip the full-width one-candidate measurement (10 fits)",
    )
    ap.add_argument("--no-peer", action="store_true", help="skip mlxtend")
    ap.add_argument("--json", type=Path, default=None, help="write the figures here")
    args = ap.parse_args()
    X, y, teacher, episode = make_table()
    n, p = X.shape
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(
        f"table: {n} x {p}, 5 values, {len(np.unique(teacher))} teachers, "
        f"{len(np.unique(episode))} episodes; key features {list(KEY)}"
    )
    print(
        f"machine: {os.cpu_count()} cores, load {load:.1f}, python {platform.python_version()}"
        f", n_jobs={args.n_jobs}"
    )

    ours, sel = time_ours(X, y, teacher, episode, args.n_jobs)
    chosen = np.flatnonzero(sel.get_support()).tolist()
    evals = sum(e["evaluations"] for e in sel.trace_)
    print(
        f"\n[measured] c45-greedy fast path, no prefilter, {p} features: {ours:.1f} s "
        f"({len(sel.trace_) - 1} rounds, {evals} node histograms; first round "
        f"{sel.trace_[0]['seconds']:.1f} s)"
    )
    print(
        f"           chose {chosen} (key features: {'yes' if chosen == list(KEY) else 'NO'}); "
        f"CV accuracy {sel.scores_[-1]:.3f}, majority {sel.accuracy_majority_:.3f}"
    )

    figures: dict = {
        "table": {"rows": int(n), "features": int(p), "teachers": int(len(np.unique(teacher)))},
        "n_jobs": args.n_jobs,
        "ours": {
            "seconds": ours,
            "chosen": chosen,
            "key_found": chosen == list(KEY),
            "rounds": len(sel.trace_) - 1,
            "cv_accuracy": float(sel.scores_[-1]),
        },
    }
    if args.no_peer or importlib.util.find_spec("mlxtend") is None:
        figures["peer"] = {"status": "skipped" if args.no_peer else "not installed"}
        print(f"\nmlxtend: {figures['peer']['status']}")
        _plain(args, X, y, teacher, episode, figures)
        return _write(args.json, figures)
    width = min(args.peer_features, p)
    Xn, _ = narrow(X, width)
    step = time_peer_step(Xn, y, args.n_jobs)
    print(f"\n[measured] mlxtend backward step at {width} features: {step:.1f} s")
    peers = {}
    if width < p:
        peers["narrow step x (306/N) x (305/(N-1))"] = step * (p / width) * ((p - 1) / (width - 1))
    else:
        peers["measured"] = step
    if width < p and not args.skip_candidate:
        one = time_one_candidate(X, y)
        print(
            f"[measured] one full-width candidate (10 fits on {p - 1} columns, 1 job): {one:.1f} s"
        )
        peers[f"one candidate x {p} / {args.n_jobs} jobs"] = one * p / args.n_jobs
    for how, secs in peers.items():
        kind = "measured" if how == "measured" else "extrapolated"
        print(f"[{kind}] one mlxtend step at {p} features ({how}): {secs:.0f} s")
    print()
    for how, secs in peers.items():
        print(
            f"ratio: one mlxtend step [{how}] / our whole elimination = "
            f"{secs:.0f} s / {ours:.1f} s = {secs / ours:.0f}x"
        )
    print("  (the issue measured 924 s for one mlxtend step at 306 features on its machine)")
    figures["peer"] = {
        "status": "measured" if width == p else "extrapolated",
        "step_width": width,
        "step_seconds": step,
        "one_step_seconds": peers,
    }
    _plain(args, X, y, teacher, episode, figures)
    return _write(args.json, figures)


def _write(path, figures) -> int:
    if path is not None:
        path.write_text(json.dumps(figures, indent=2) + "\n", encoding="utf-8")
    return 0


def _plain(args, X, y, teacher, episode, figures) -> None:
    """Our plain algorithm against the fast path at ``--plain-features`` columns, if asked."""
    if args.plain_features:
        Xp, cols = narrow(X, args.plain_features)
        t_fast, s_fast = time_ours(Xp, y, teacher, episode, args.n_jobs, fast=True)
        t_plain, s_plain = time_ours(Xp, y, teacher, episode, args.n_jobs, fast=False)
        same = np.array_equal(s_fast.get_support(), s_plain.get_support())
        print(
            f"\n[measured] at {len(cols)} features: plain {t_plain:.1f} s, fast {t_fast:.1f} s "
            f"-> {t_plain / t_fast:.0f}x; same subset: {same} "
            f"({[cols[j] for j in np.flatnonzero(s_fast.get_support())]})"
        )
        figures["plain"] = {
            "features": len(cols),
            "plain_seconds": t_plain,
            "fast_seconds": t_fast,
            "same_subset": bool(same),
        }


if __name__ == "__main__":
    raise SystemExit(main())
