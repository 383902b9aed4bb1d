"""C45Classifier against scikit-learn's CART (entropy) and WEKA's J48 on a Frogger-sized table.

The table has 17,000 samples x 306 features with 5 values each (the size of the paper's
Frogger demonstrations).  The label (one of 5 actions) depends on 5 of the features through
a fixed rule, and 15% of the labels are replaced by random ones.  Printed:

- fit times (best of ``--repeats``) and their ratio to ``DecisionTreeClassifier(criterion=
  "entropy")`` on the same integer codes (goal: at most 5x);
- 5-fold cross-validated accuracies and their difference (goal: within 1 point);
- the time of one ``predict_one(row)`` against one single-row ``predict``;
- where Java and WEKA are installed (``$WEKA_JAR``, else Debian's ``weka`` package): WEKA's
  ``J48 -C 0.25 -M 2`` (and ``-S``) trained on the first 70% of the rows, its tree size and
  build time, and the share of the remaining rows on which its predictions equal ours.

Run: ``python benchmarks/bench_c45_tree.py [--samples N] [--features F] [--repeats R]
[--no-weka] [--json PATH]``; ``--json PATH`` writes the figures.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np
from sklearn.model_selection import StratifiedKFold, cross_val_score
from sklearn.tree import DecisionTreeClassifier

from afd_bench.trees import C45Classifier

KEY = (137, 138, 154, 120, 155)  # the "cells" the rule looks at
DEBIAN_WEKA_JAR = "/usr/share/java/weka.jar"


def make_data(n: int, f: int, noise: float = 0.15, seed: int = 0):
    rng = np.random.default_rng(seed)
    X = rng.choice(5, size=(n, f), p=[0.6, 0.1, 0.1, 0.1, 0.1]).astype(np.int64)
    up, left, right, down, ahead = (X[:, k % f] for k in KEY)
    y = np.where(
        up == 0,
        0,
        np.where(left == 0, 1, np.where(right == 0, 2, np.where((down == 0) & (ahead > 2), 3, 4))),
    )
    slips = rng.random(n) < noise
    y[slips] = rng.integers(5, size=int(slips.sum()))
    return X, y


def best_of(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


# -- WEKA -------------------------------------------------------------------------------------
def weka_jar() -> str | None:
    if shutil.which("java") is None:
        return None
    jar = os.environ.get("WEKA_JAR") or DEBIAN_WEKA_JAR
    return jar if Path(jar).exists() else None


def write_arff(
    path: Path, X: np.ndarray, y: np.ndarray, n_values: np.ndarray, n_classes: int
) -> Path:
    lines = ["@relation bench"]
    lines += [
        f"@attribute f{j} {{{','.join(str(v) for v in range(n_values[j]))}}}"
        for j in range(X.shape[1])
    ]
    lines += ["@attribute class {" + ",".join(str(c) for c in range(n_classes)) + "}", "@data"]
    lines += [",".join(row) for row in np.column_stack([X, y]).astype(str)]
    path.write_text("\n".join(lines) + "\n")
    return path


def run_j48(jar: str, train: Path, test: Path, options: list[str]):
    """J48's predictions on ``test``, its (leaves, size) and its reported build time."""
    base = ["java", "-Xmx3g", "-cp", jar, "weka.classifiers.trees.J48", *options, "-t", str(train)]
    out = subprocess.run(
        [*base, "-T", str(test), "-p", "0"], capture_output=True, text=True, check=True
    ).stdout
    preds = [int(m.group(1)) for m in re.finditer(r"^\s*\d+\s+\d+:\S+\s+\d+:(\d+)", out, re.M)]
    info = subprocess.run([*base, "-no-cv"], capture_output=True, text=True, check=True).stdout
    leaves = int(re.search(r"Number of Leaves\s*:\s*(\d+)", info).group(1))
    size = int(re.search(r"Size of the tree\s*:\s*(\d+)", info).group(1))
    built = float(re.search(r"Time taken to build model:\s*([\d.]+)", info).group(1))
    return np.array(preds), (leaves, size), built


def weka_section(X: np.ndarray, y: np.ndarray) -> dict:
    """Print the J48 comparison; return its figures (``{"status": "not installed"}`` if absent)."""
    jar = weka_jar()
    if jar is None:
        print("WEKA: not installed (set WEKA_JAR to weka.jar); comparison skipped")
        return {"status": "not installed"}
    cut = int(0.7 * len(y))
    figures: dict = {"status": "measured", "held_out_rows": len(y) - cut}
    n_values, n_classes = X.max(axis=0) + 1, int(y.max()) + 1
    with tempfile.TemporaryDirectory() as tmp:
        train = write_arff(Path(tmp) / "train.arff", X[:cut], y[:cut], n_values, n_classes)
        test = write_arff(
            Path(tmp) / "test.arff", X[cut:], np.zeros(len(y) - cut, int), n_values, n_classes
        )
        for label, options, raising in (
            ("J48 -C 0.25 -M 2", [], True),
            ("J48 -C 0.25 -M 2 -S", ["-S"], False),
        ):
            preds, size, built = run_j48(jar, train, test, ["-C", "0.25", "-M", "2", *options])
            t0 = time.perf_counter()
            ours = C45Classifier(subtree_raising=raising).fit(X[:cut], y[:cut])
            fit = time.perf_counter() - t0
            agree = float(np.mean(preds == ours.predict(X[cut:])))
            mine = (ours.get_n_leaves(), len(ours.feature_))
            print(
                f"WEKA {label:22s} leaves/size {size}, built in {built:.2f} s | ours "
                f"{mine} in {fit:.2f} s | same size: {size == mine}, held-out predictions "
                f"equal on {100 * agree:.2f}% of {len(y) - cut} rows"
            )
            figures[label] = {
                "weka_seconds": built,
                "ours_seconds": fit,
                "same_size": bool(size == mine),
                "agreement": float(agree),
            }
    return figures


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=17_000)
    ap.add_argument("--features", type=int, default=306)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--no-weka", action="store_true", help="skip the J48 comparison")
    ap.add_argument("--json", type=Path, default=None, help="write the figures here")
    args = ap.parse_args()
    X, y = make_data(args.samples, args.features)
    ref = "DecisionTreeClassifier(entropy)"
    models = {
        "C45Classifier()": C45Classifier(),
        "C45Classifier(subtree_raising=False)": C45Classifier(subtree_raising=False),
        'C45Classifier(variant="c4.5")': C45Classifier(variant="c4.5"),
        ref: DecisionTreeClassifier(criterion="entropy", random_state=0),
    }
    print(
        f"{args.samples} samples x {args.features} features, 5 values, 5 classes, "
        f"15% label noise; fit time best of {args.repeats}"
    )
    fit, one = {}, {}
    rows = X[:2000]
    for name, model in models.items():
        fit[name] = best_of(lambda m=model: m.fit(X, y), args.repeats)
        if hasattr(model, "predict_one"):
            one[name] = best_of(lambda m=model: [m.predict_one(r) for r in rows], 1) / len(rows)
        else:
            one[name] = (
                best_of(lambda m=model: [m.predict(r[None, :]) for r in rows[:200]], 1) / 200
            )
        print(
            f"{name:38s} fit {fit[name]:6.2f} s  leaves {model.get_n_leaves():5d}  depth "
            f"{model.get_depth():3d}  one-row predict {one[name] * 1e6:7.1f} us"
        )
    cv = StratifiedKFold(5, shuffle=True, random_state=0)
    acc = {
        name: float(cross_val_score(models[name], X, y, cv=cv).mean())
        for name in ("C45Classifier()", ref)
    }
    for name in models:
        if name != ref:
            print(
                f"{name}: fit time ratio {fit[name] / fit[ref]:.2f} (goal <= 5), one-row "
                f"predict ratio {one[name] / one[ref]:.3f}"
            )
    print(
        f"5-fold accuracy: C45Classifier() {acc['C45Classifier()']:.4f}, CART {acc[ref]:.4f}, "
        f"difference {100 * (acc['C45Classifier()'] - acc[ref]):+.2f} points (goal >= -1)"
    )
    weka = {"status": "skipped"} if args.no_weka else weka_section(X, y)
    if args.json is not None:
        figures = {
            "samples": args.samples,
            "features": args.features,
            "reference": ref,
            "fit_seconds": fit,
            "predict_one_seconds": one,
            "cv_accuracy": acc,
            "goals": {"fit_ratio_max": 5.0, "accuracy_points_min": -1.0},
            "weka": weka,
        }
        args.json.write_text(json.dumps(figures, indent=2) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
