"""C4.5 against scikit-learn's CART on the real Frogger all-teachers demonstrations.

Usage: ``python benchmarks/bench_c45_frogger.py [--seeds 0,1] [--repeats 3]`` -- 10-fold
cross-validation grouped by episode on each seed's demo set; prints both accuracies and the
fit-time ratio (goal: C4.5 within 1 point of CART or better, fit time at most 5x CART's; each
fold's fastest of ``--repeats`` fits counts).
"""

from __future__ import annotations

import argparse
import time
import warnings

from sklearn.model_selection import GroupKFold
from sklearn.tree import DecisionTreeClassifier

from afd_bench.experiment import RunSpec, _make_factory, resolve_demos
from afd_bench.trees import C45Classifier

MODELS = {
    "cart": lambda: DecisionTreeClassifier(criterion="entropy", random_state=0),
    "c45": C45Classifier,
}


def cross_validate(make, X, y, groups, repeats: int = 3) -> tuple[float, float]:
    """Pooled accuracy and total fit seconds over 10 episode-grouped folds.

    Each fold's fit is timed ``repeats`` times and the fastest counts (shared machines are
    noisy; the fastest run is the one least disturbed).
    """
    hits, fit = 0, 0.0
    for train, test in GroupKFold(10).split(X, y, groups):
        times = []
        for _ in range(repeats):
            model = make()
            t = time.perf_counter()
            model.fit(X[train], y[train])
            times.append(time.perf_counter() - t)
        fit += min(times)
        hits += int((model.predict(X[test]) == y[test]).sum())
    return hits / len(y), fit


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="0,1")
    ap.add_argument("--repeats", type=int, default=3, help="timed fits per fold (fastest counts)")
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    for seed in (int(s) for s in args.seeds.split(",")):
        spec = RunSpec(domain="frogger", selector="all", solver="mc", seed=seed)
        demos = resolve_demos(spec, _make_factory(spec)())
        X, y, groups = demos.X, demos.y, demos.episode_ids
        (acc_cart, fit_cart), (acc_c45, fit_c45) = (
            cross_validate(MODELS[name], X, y, groups, args.repeats) for name in ("cart", "c45")
        )
        print(
            f"seed {seed}: {len(y)} samples; CV accuracy CART {acc_cart:.4f}, "
            f"C4.5 {acc_c45:.4f} ({100 * (acc_c45 - acc_cart):+.2f} points); "
            f"fit time C4.5 / CART = {fit_c45 / fit_cart:.2f}"
        )


if __name__ == "__main__":
    main()
