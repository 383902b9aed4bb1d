"""Cross-validated accuracy and *relative accuracy*, shared by the selectors that size themselves.

Relative accuracy is the accuracy gained over the majority-class classifier (the paper's
C4.5-greedy stopping rule uses it): ``gain(S) = acc(S) - acc_majority``, both measured with
the same grouped folds (samples of one episode never straddle a training and a test fold).
A subset is *within tolerance* of a reference when it keeps at least ``1 - tol`` of the
reference's gain: ``gain(S) >= (1 - tol) * gain(ref)``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from sklearn.model_selection import GroupKFold
from sklearn.tree import DecisionTreeClassifier

from afd_bench.validation import is_integer


def grouped_folds(
    y: np.ndarray, groups: np.ndarray, cv: int
) -> list[tuple[np.ndarray, np.ndarray]]:
    """``cv`` train/test splits that keep each group whole (fewer when there are fewer groups)."""
    n_groups = len(np.unique(groups))
    k = max(2, min(int(cv), n_groups))
    if n_groups < 2:
        raise ValueError("cross-validation needs samples from at least two episodes or groups")
    return list(GroupKFold(n_splits=k).split(np.zeros(len(y)), y, groups))


def majority_accuracy(y: np.ndarray, folds: Sequence[tuple[np.ndarray, np.ndarray]]) -> float:
    """Accuracy of predicting each training fold's most frequent action on its test fold."""
    hits = 0
    total = 0
    for train, test in folds:
        values, counts = np.unique(y[train], return_counts=True)
        hits += int(np.count_nonzero(y[test] == values[np.argmax(counts)]))
        total += len(test)
    return hits / max(total, 1)


def default_tree(random_state: int | None = 0, **params) -> DecisionTreeClassifier:
    """The entropy-split CART tree used to score subsets (scikit-learn's, not C4.5)."""
    return DecisionTreeClassifier(criterion="entropy", random_state=random_state, **params)


def cv_accuracy(
    X: np.ndarray,
    y: np.ndarray,
    features: Sequence[int],
    folds: Sequence[tuple[np.ndarray, np.ndarray]],
    make_model: Callable[[], Any],
) -> float:
    """Pooled test accuracy of ``make_model()`` on columns ``features`` over ``folds``."""
    cols = np.asarray(list(features), dtype=np.int64)
    if cols.size == 0:
        return majority_accuracy(y, folds)
    Xs = X[:, cols]
    hits = 0
    total = 0
    for train, test in folds:
        model = make_model()
        model.fit(Xs[train], y[train])
        hits += int(np.count_nonzero(model.predict(Xs[test]) == y[test]))
        total += len(test)
    return hits / max(total, 1)


def within(gain: float, reference: float, tol: float) -> bool:
    """Whether ``gain`` keeps at least ``1 - tol`` of ``reference`` (always true if ref <= 0)."""
    return reference <= 0 or gain >= (1.0 - tol) * reference


def resolve_lookahead(lookahead: int | str, n_features: int) -> int:
    """``lookahead`` as a count: ``"auto"`` is ``ceil(sqrt(n_features))``, at least 2.

    A ranking can hold a relevant feature a few places behind features of another kind (on
    Frogger, mutual information puts the cells that tell the frog's row between the key
    cells, and mRMR's redundancy term pushes a lane's second car cell well down), so the
    accuracy of the prefixes has plateaus.  Looking further on wider tables finds what lies
    past a plateau at the price of a few more short prefixes, which fit fast.
    """
    if lookahead == "auto":
        return max(2, math.isqrt(max(n_features - 1, 0)) + 1)
    if not is_integer(lookahead) or int(lookahead) < 1:
        raise ValueError(f"lookahead must be 'auto' or an integer >= 1, got {lookahead!r}")
    return int(lookahead)


def smallest_prefix(
    order: Sequence[int],
    score: Callable[[Sequence[int]], float],
    target: float,
    tol: float,
    base: float,
    max_features: int | None = None,
    lookahead: int = 2,
) -> tuple[int, list[dict]]:
    """The smallest k whose first-k features of ``order`` are within ``tol`` of the best.

    ``score(features)`` returns a CV accuracy; gains are measured above ``base`` (the
    majority accuracy).  The reference is the larger of ``target`` (all features' gain) and
    the best prefix gain seen: irrelevant features can make the full set score *below* a
    prefix, and a cut measured against that weaker reference would stop too early.  After a
    candidate k qualifies, ``lookahead`` more prefixes are scored; if one of them raises the
    reference so that k no longer qualifies, the scan goes on.  Returns k and the trace of
    scored prefixes; falls back to all of ``order`` when no prefix qualifies.
    """
    trace: list[dict] = []
    limit = len(order) if max_features is None else min(len(order), max_features)
    gains: list[float] = []
    chosen: int | None = None
    k = 0
    while k < limit:
        k += 1
        acc = score(order[:k])
        gains.append(acc - base)
        trace.append(
            {
                "k": k,
                "added": int(order[k - 1]),
                "accuracy": acc,
                "relative_gain": gains[-1] / target if target > 0 else None,
            }
        )
        reference = max(target, max(gains))
        if chosen is not None and not within(gains[chosen - 1], reference, tol):
            chosen = None  # a longer prefix did clearly better: keep scanning
        if chosen is None:
            chosen = next((i + 1 for i, g in enumerate(gains) if within(g, reference, tol)), None)
        if chosen is not None and k >= chosen + lookahead:
            break
    return (chosen if chosen is not None else len(order)), trace
