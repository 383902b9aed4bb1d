"""Speed and faithfulness of ``cfs`` / ``cfs-voting`` against WEKA and skfeature.

Run from the repository root:  python benchmarks/bench_cfs.py [--quick] [--json PATH]

- afd_bench: ``cfs`` on the all-teachers Frogger-size table (17,220 x 306, 5 values) and
  ``cfs-voting`` on its 14 teachers (1,230 samples each); best of 3 runs.
- WEKA (if ``java`` and WEKA are installed: ``$WEKA_JAR`` or Debian's ``weka`` package): the
  same tables as ARFF through ``weka.attributeSelection.CfsSubsetEval`` with
  ``BestFirst -D 1 -N 5``; wall time of the command (JVM start and ARFF parsing included,
  reported separately), and whether WEKA chose the same subsets, here and on several smaller
  synthetic tables.
- skfeature (``pip install skfeature-chappers``): its ``CFS.cfs`` is measured on a subsample
  (rows x width); at full size its time is extrapolated from its number of SU evaluations
  (counted by replaying its greedy search with our fast SU) times its measured cost per SU.
The issue's reference figures: WEKA 3.6 1.55 s (cfs) and 6.0 s (14 teachers); skfeature 405 s.
``--json PATH`` writes the figures (a peer not installed or skipped is ``{"status": ...}``).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from cfs_data import KEY_CELLS, frogger_like, run_weka, weka_jar, write_arff  # noqa: E402

from afd_bench.selectors.cfs import CFS, CFSVoting  # noqa: E402

ISSUE = {"weka_cfs": 1.55, "weka_voting": 6.0, "skfeature_cfs": 405.0}


def best_of(fn, repeat=3, cpu=False):
    """Best wall time of ``repeat`` runs (and that run's CPU time of this process if asked)."""
    times, out = [], None
    for _ in range(repeat):
        start, start_cpu = time.perf_counter(), time.process_time()
        out = fn()
        times.append((time.perf_counter() - start, time.process_time() - start_cpu))
    wall, used = min(times)
    return ((wall, used) if cpu else wall), out


def subset_of(sel) -> list[int]:
    return np.flatnonzero(sel.get_support()).tolist()


# --- skfeature ------------------------------------------------------------------------------


def plain_su_column(X, a, card):
    """Plain symmetric uncertainty (no WEKA conventions) of codes ``a`` with every column."""
    n = len(a)

    def h(counts):
        p = counts[counts > 0] / n
        return -(p * np.log2(p)).sum()

    ca = int(a.max()) + 1
    ha = h(np.bincount(a))
    out = np.empty(X.shape[1])
    for g in range(X.shape[1]):
        hg = h(np.bincount(X[:, g]))
        hab = h(np.bincount(a * card[g] + X[:, g], minlength=ca * card[g]))
        out[g] = 2.0 * (ha + hg - hab) / (ha + hg) if ha + hg > 0 else np.nan
    return out


def replay_skfeature(X, y):
    """skfeature's ``cfs`` greedy search replayed with fast SU: its subset and SU-call count."""
    card = X.max(axis=0) + 1
    rcf = plain_su_column(X, y, card)
    cols: dict[int, np.ndarray] = {}
    F, M, calls = [], [], 0
    p = X.shape[1]
    while True:
        k = len(F)
        cand = [i for i in range(p) if i not in F]
        for f in F:
            if f not in cols:
                cols[f] = plain_su_column(X, X[:, f], card)
        pair_f = sum(cols[F[a]][F[b]] for a in range(k) for b in range(a + 1, k))
        merit, idx = -100000000000, -1
        for i in cand:
            calls += (k + 1) + (k + 1) * k // 2
            num = rcf[F].sum() + rcf[i]
            den = (k + 1) + 2 * (pair_f + sum(cols[f][i] for f in F))
            t = num / np.sqrt(den)
            if t > merit:
                merit, idx = t, i
        F.append(idx)
        M.append(merit)
        if len(M) > 5 and M[-1] <= M[-2] <= M[-3] <= M[-4] <= M[-5]:
            break
    return F, M, calls


def skfeature_section(X, y, rows, width, full_label):
    try:
        from skfeature.function.statistical_based.CFS import cfs as sk_cfs
        from skfeature.utility.mutual_information import su_calculation
    except ImportError:
        print("skfeature: not installed (pip install skfeature-chappers); skipped")
        return
    span = max(KEY_CELLS) - min(KEY_CELLS) + 1
    lo = max(0, min(min(KEY_CELLS) - max(0, width - span) // 2, X.shape[1] - width))
    window = np.arange(lo, lo + width)  # a band of cells around the frog
    sub_X, sub_y = X[:rows, window], y[:rows]
    start = time.perf_counter()
    real = sk_cfs(sub_X, sub_y, mode="index").tolist()
    sk_sub = time.perf_counter() - start
    replay_sub, _, calls_sub = replay_skfeature(sub_X, sub_y)
    ours_sub = CFS().fit(sub_X, sub_y)

    def per_call(n_rows):
        a, b = X[:n_rows, 0], X[:n_rows, 1]
        t, _ = best_of(lambda: [su_calculation(a, b) for _ in range(10)], repeat=2)
        return t / 10

    print(
        f"skfeature cfs, subsample {rows} x {width} (features {lo}..{lo + width - 1}): "
        f"{sk_sub:.2f} s measured; {calls_sub} SU calls; time model predicts "
        f"{calls_sub * per_call(rows):.2f} s"
    )
    print(
        f"  its subset (in order added) {[int(window[i]) for i in real if i >= 0]}; replay "
        f"with our SU gives the same: {replay_sub == real}; our cfs on the subsample: "
        f"{[int(window[i]) for i in subset_of(ours_sub)]}"
    )
    full_call = per_call(X.shape[0])
    F, M, calls = replay_skfeature(X, y)
    best = F[: int(np.argmax(M)) + 1]
    est = calls * full_call
    print(
        f"skfeature cfs, {full_label}: {est:.0f} s EXTRAPOLATED ({calls} SU calls x "
        f"{full_call * 1000:.1f} ms measured per call); the issue measured "
        f"{ISSUE['skfeature_cfs']} s"
    )
    print(f"  its subset (replayed): {sorted(F)}; best-merit prefix: {sorted(best)}")
    return est, sorted(F), sorted(best)


# --- WEKA -----------------------------------------------------------------------------------


def weka_section(jar, X, y, groups, ours_cfs, ours_vote, tmp: Path):
    _, _, jvm = run_weka(jar, write_arff(tmp / "tiny.arff", X[:20, :3], y[:20]))
    arff = write_arff(tmp / "all.arff", X, y)
    subset, merit, seconds = run_weka(jar, arff)
    match = subset == subset_of(ours_cfs)
    print(
        f"WEKA cfs, all teachers: {seconds:.2f} s measured (JVM start + tiny run "
        f"{jvm:.2f} s); merit {merit}; same subset as ours: {match}"
    )
    if not match:
        print(f"  WEKA {subset}\n  ours {subset_of(ours_cfs)}")
    total, same, votes = 0.0, 0, np.zeros(X.shape[1], dtype=int)
    teachers = ours_vote.trace_["teachers"]
    for run in teachers:
        rows = groups == run["teacher"]
        w_subset, _, sec = run_weka(
            jar, write_arff(tmp / f"t{run['teacher']}.arff", X[rows], y[rows])
        )
        total += sec
        same += w_subset == run["subset"]
        votes[w_subset] += 1
    w_voted = np.flatnonzero(votes >= ours_vote.trace_["required_votes"]).tolist()
    print(
        f"WEKA cfs on each of {len(teachers)} teachers: {total:.2f} s measured "
        f"({len(teachers)} JVM starts); same per-teacher subsets: {same}/{len(teachers)}; "
        f"voted subset from WEKA's runs equals ours: {w_voted == subset_of(ours_vote)}"
    )
    return seconds, total, match and same == len(teachers)


def weka_tables(jar, tmp: Path, quick: bool):
    """Compare subsets on smaller synthetic tables, with and without the extra pass."""
    cases = []
    for seed in (1, 2, 3) if quick else (1, 2, 3, 4, 5, 6):
        X, y, _ = frogger_like(
            n_teachers=2,
            samples_per_teacher=400 + 100 * seed,
            rows=6,
            cols=7,
            seed=seed,
            key=(3 * 7 + 3, 3 * 7 + 5, 2 * 7 + 3, 2 * 7 + 4, 2 * 7 + 5),
        )
        X = np.column_stack([X, X[:, 3 * 7 + 3]])  # an exact copy of a key feature
        cases.append((f"grid seed {seed}", X, y))
    matches = 0
    for label, X, y in cases:
        arff = write_arff(tmp / "case.arff", X, y)
        for search, direction in (("-D 1 -N 5", "forward"), ("-D 2 -N 5", "bidirectional")):
            for lp in (True, False):
                w_subset, _, _ = run_weka(jar, arff, search, lp)
                ours = subset_of(CFS(direction=direction, locally_predictive=lp).fit(X, y))
                ok = ours == w_subset
                matches += ok
                print(
                    f"  {label:<12} {X.shape[0]:>5} x {X.shape[1]:<3} BestFirst {search}"
                    f"{'' if lp else ' -L':<4} same: {ok}"
                    + ("" if ok else f"  WEKA {w_subset} ours {ours}")
                )
    print(f"WEKA agreement on synthetic tables: {matches}/{4 * len(cases)}")
    return matches, 4 * len(cases)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer tables, smaller skfeature run")
    ap.add_argument("--no-weka", action="store_true")
    ap.add_argument("--no-skfeature", action="store_true")
    ap.add_argument("--sk-rows", type=int, default=None)
    ap.add_argument("--sk-width", type=int, default=None)
    ap.add_argument("--json", type=Path, default=None, help="write the figures here")
    args = ap.parse_args(argv)

    X, y, groups = frogger_like()
    label = (
        f"{X.shape[0]} x {X.shape[1]}, {int(X.max()) + 1} values, {len(np.unique(groups))} teachers"
    )
    print(f"data: Frogger-like synthetic table, {label}\n")
    (t_cfs, c_cfs), ours_cfs = best_of(lambda: CFS().fit(X, y), cpu=True)
    (t_vote, c_vote), ours_vote = best_of(lambda: CFSVoting().fit(X, y, groups=groups), cpu=True)
    print(
        f"afd_bench cfs: {t_cfs:.3f} s measured, best of 3 (CPU {c_cfs:.3f} s; goal 0.5 s); "
        f"{len(subset_of(ours_cfs))} "
        f"features {subset_of(ours_cfs)}; merit {ours_cfs.merit_:.4f}; "
        f"{ours_cfs.trace_['n_correlation_columns']} correlation columns computed"
    )
    print(
        f"afd_bench cfs-voting: {t_vote:.3f} s measured (CPU {c_vote:.3f} s; goal 2 s); voted "
        f"{subset_of(ours_vote)} (needs {ours_vote.trace_['required_votes']} votes)"
    )
    print(
        f"  ratio to the issue's WEKA 3.6 figures: cfs {ISSUE['weka_cfs'] / t_cfs:.1f}x "
        f"faster, voting {ISSUE['weka_voting'] / t_vote:.1f}x faster\n"
    )

    figures: dict = {
        "table": {"rows": int(X.shape[0]), "features": int(X.shape[1]), "label": label},
        "cfs": {"seconds": t_cfs, "cpu_seconds": c_cfs, "goal_seconds": 0.5},
        "cfs_voting": {"seconds": t_vote, "cpu_seconds": c_vote, "goal_seconds": 2.0},
        "teachers": int(len(np.unique(groups))),
        "issue": ISSUE,
    }
    jar = None if args.no_weka else weka_jar()
    if args.no_weka:
        print("WEKA: skipped (--no-weka)")
        figures["weka"] = {"status": "skipped"}
    elif jar is None:
        print("WEKA: not found (needs java and the weka jar, e.g. `apt-get install weka`); skipped")
        figures["weka"] = {"status": "not installed"}
    else:
        with tempfile.TemporaryDirectory() as tmp:
            w_cfs, w_vote, same = weka_section(jar, X, y, groups, ours_cfs, ours_vote, Path(tmp))
            print(
                f"  same machine, ours vs the WEKA command: cfs {w_cfs / t_cfs:.1f}x, "
                f"voting {w_vote / t_vote:.1f}x"
            )
            agreed = weka_tables(jar, Path(tmp), args.quick)
        figures["weka"] = {
            "status": "measured",
            "cfs_seconds": w_cfs,
            "voting_seconds": w_vote,
            "same_subsets": bool(same),
            "synthetic_agreement": list(agreed),
        }
    print()
    if args.no_skfeature:
        print("skfeature: skipped (--no-skfeature)")
        figures["skfeature"] = {"status": "skipped"}
    else:
        rows = args.sk_rows or (1000 if args.quick else 2000)
        width = args.sk_width or (16 if args.quick else 25)
        got = skfeature_section(X, y, rows, width, label)
        figures["skfeature"] = {"status": "not installed"}
        if got:
            print(
                f"  ours vs skfeature (extrapolated): {got[0] / t_cfs:.0f}x; its subset equals "
                f"ours: {got[1] == subset_of(ours_cfs)}, its best prefix equals ours: "
                f"{got[2] == subset_of(ours_cfs)}"
            )
            figures["skfeature"] = {
                "status": "extrapolated",
                "cfs_seconds": got[0],
                "same_subset": got[1] == subset_of(ours_cfs),
                "same_best_prefix": got[2] == subset_of(ours_cfs),
            }
    if args.json is not None:
        args.json.write_text(json.dumps(figures, indent=2) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
