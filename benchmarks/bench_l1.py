"""Speed and faithfulness of the ``l1`` selector against its former scikit-learn saga path.

Run from the repository root:  python benchmarks/bench_l1.py [--seed 0] [--quick] [--no-peer]
[--json PATH]

Both run on the Frogger all-teachers demonstrations of one seed, recorded through
``resolve_demos`` (about 11,000 samples x 254 cells, 5 actions, 14 teachers):

- new: ``l1`` as registered (working-set solver of ``afd_bench.selectors.sparse_logistic``);
- old: the former implementation, kept below as ``saga_path_select``: scikit-learn's
  ``LogisticRegression(solver="saga", tol=1e-3, max_iter=300)`` warm-started along the same
  path of C, same folds, same choice rule.

Printed: wall and CPU seconds, their ratio, the chosen C, the kept features and which of the
key cells are among them, each path (C, CV accuracy, kept count), and both solvers' objective
at the new solver's chosen C.  ``--quick`` uses the first 3 episodes of each teacher (about
a fifth of the samples) so that the old path finishes in well under a minute; ``--no-peer``
skips the old path; ``--json PATH`` writes the figures.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from sklearn.exceptions import ConvergenceWarning  # noqa: E402
from sklearn.linear_model import LogisticRegression  # noqa: E402
from sklearn.preprocessing import OneHotEncoder  # noqa: E402
from sklearn.svm import l1_min_c  # noqa: E402

from afd_bench.experiment import RunSpec, resolve_demos  # noqa: E402
from afd_bench.plugins import build  # noqa: E402
from afd_bench.selectors.base import cv_groups  # noqa: E402
from afd_bench.selectors.scoring import grouped_folds, majority_accuracy, within  # noqa: E402
from afd_bench.selectors.sparse_logistic import Design, objective  # noqa: E402


def saga_path_select(
    X,
    y,
    groups,
    episodes,
    *,
    tol=0.02,
    cv=5,
    n_cs=8,
    c_range=3.0,
    max_iter=300,
    patience=2,
    random_state=0,
):
    """The former ``l1._select``: saga warm-started along the path (baseline, unchanged)."""
    p = X.shape[1]
    enc = OneHotEncoder(
        categories=[np.arange(int(c) + 1) for c in X.max(axis=0)], handle_unknown="ignore"
    )
    Z = enc.fit_transform(X).tocsr()
    owner = np.repeat(np.arange(p), [len(c) for c in enc.categories_])

    def model(C):
        return LogisticRegression(
            C=C,
            l1_ratio=1.0,
            solver="saga",
            max_iter=max_iter,
            tol=1e-3,
            random_state=random_state,
            warm_start=True,
        )

    def kept_of(coef):
        mask = np.zeros(p, dtype=bool)
        mask[owner[np.abs(coef).max(axis=0) > 0]] = True
        return mask

    def plateaued(path, base):
        if len(path) <= patience:
            return False
        gains = [e["accuracy"] - base for e in path]
        earlier = max(gains[:-patience])
        return earlier > 0 and max(gains) <= earlier * (1.0 + tol)

    folds = grouped_folds(y, cv_groups(len(y), groups, episodes), cv)
    base = majority_accuracy(y, folds)
    c0 = l1_min_c(Z, y, loss="log")
    cs = c0 * np.logspace(0.1, c_range, int(n_cs))
    path = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        fold_models = [model(cs[0]) for _ in folds]
        full = model(cs[0])
        for C in cs:
            hits = 0
            for (train, test), m in zip(folds, fold_models, strict=True):
                m.set_params(C=C)
                m.fit(Z[train], y[train])
                hits += int(np.count_nonzero(m.predict(Z[test]) == y[test]))
            full.set_params(C=C)
            full.fit(Z, y)
            kept = kept_of(full.coef_)
            path.append(
                {
                    "C": float(C),
                    "accuracy": hits / len(y),
                    "n_kept": int(kept.sum()),
                    "kept": np.flatnonzero(kept).tolist(),
                    "coef": full.coef_.copy(),
                    "intercept": full.intercept_.copy(),
                }
            )
            if plateaued(path, base):
                break
    best_gain = max(e["accuracy"] for e in path) - base
    ok = [e for e in path if within(e["accuracy"] - base, best_gain, tol) and e["n_kept"] > 0]
    chosen = min(ok or path, key=lambda e: (e["n_kept"], -e["accuracy"]))
    mask = np.zeros(p, dtype=bool)
    mask[chosen["kept"]] = True
    return mask, {"majority_accuracy": base, "path": path, "chosen_C": chosen["C"], "Z": Z}


def timed(fn):
    start, start_cpu = time.perf_counter(), time.process_time()
    out = fn()
    return time.perf_counter() - start, time.process_time() - start_cpu, out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--quick", action="store_true", help="first 3 episodes of each teacher")
    ap.add_argument("--no-peer", action="store_true", help="skip the old saga path")
    ap.add_argument("--json", type=Path, default=None, help="write the figures here")
    args = ap.parse_args()
    env = build("domain", "frogger", {})
    spec = RunSpec(
        domain="frogger",
        selector="all",
        solver="teacher",
        demos="first:3" if args.quick else "all",
        seed=args.seed,
    )
    start = time.perf_counter()
    d = resolve_demos(spec, env)
    print(
        f"demos ({spec.demos}, seed {args.seed}): {d.X.shape[0]} samples x {d.X.shape[1]} "
        f"features, {len(np.unique(d.y))} actions, {len(np.unique(d.teachers))} teachers; "
        f"recorded in {time.perf_counter() - start:.1f} s"
    )
    X, y, groups, episodes = d.X, d.y, d.teachers, d.episode_ids
    names = list(d.feature_names)
    key = list(env.key_features)

    new_wall, new_cpu, sel = timed(
        lambda: build("selector", "l1", {}).fit(X, y, groups=groups, episodes=episodes)
    )
    rows = [("new", new_wall, new_cpu, sel.C_, sel.get_support())]
    if not args.no_peer:
        old_wall, old_cpu, (old_mask, old) = timed(lambda: saga_path_select(X, y, groups, episodes))
        rows.append(("old", old_wall, old_cpu, old["chosen_C"], old_mask))

    figures: dict = {
        "demos": {"spec": spec.demos, "seed": args.seed, "samples": int(X.shape[0])},
        "features": int(X.shape[1]),
    }
    print(f"\n{'':6} {'wall s':>8} {'cpu s':>8} {'chosen C':>10} {'kept':>5}  key cells kept")
    for label, wall, cpu, C, mask in rows:
        kept = [names[i] for i in np.flatnonzero(mask)]
        print(
            f"{label:6} {wall:8.1f} {cpu:8.1f} {C:10.5f} {len(kept):5d}  "
            f"{sum(k in kept for k in key)}/{len(key)} {[k for k in key if k in kept]}"
        )
        figures[label] = {
            "wall_seconds": wall,
            "cpu_seconds": cpu,
            "C": float(C),
            "kept": len(kept),
            "key_kept": sum(k in kept for k in key),
            "key": len(key),
        }
    traces = [("new", sel.trace_)]
    if not args.no_peer:
        print(f"old / new: wall {old_wall / new_wall:.1f}x, cpu {old_cpu / new_cpu:.1f}x")
        traces.append(("old", old))

    for label, trace in traces:
        print(f"\n{label} path (majority accuracy {trace['majority_accuracy']:.4f}):")
        for e in trace["path"]:
            mark = " <- chosen" if e["C"] == trace["chosen_C"] else ""
            print(f"  C={e['C']:.5f}  accuracy={e['accuracy']:.4f}  kept={e['n_kept']}{mark}")
    if args.no_peer:
        figures["old"] = {"status": "skipped"}
        return _write(args.json, figures)
    new_kept = set(np.flatnonzero(sel.get_support()))
    old_kept = set(np.flatnonzero(old_mask))
    print(
        f"\nkept by both {len(new_kept & old_kept)}, only new "
        f"{sorted(names[i] for i in new_kept - old_kept)}, only old "
        f"{sorted(names[i] for i in old_kept - new_kept)}"
    )

    # objective of both full-data fits at the new chosen C, if the old path has it too
    codes = np.unique(y, return_inverse=True)[1]
    data = Design(old["Z"], codes, len(np.unique(y)))
    entry = next((e for e in old["path"] if np.isclose(e["C"], sel.C_, rtol=1e-12)), None)
    if entry is not None:
        print(
            f"objective at C={sel.C_:.5f} (lower is better): new "
            f"{objective(data, sel.C_, sel.coef_.T, sel.intercept_):.3f}, old saga "
            f"{objective(data, sel.C_, entry['coef'].T, entry['intercept']):.3f}"
        )
    return _write(args.json, figures)


def _write(path, figures) -> int:
    if path is not None:
        path.write_text(json.dumps(figures, indent=2) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
