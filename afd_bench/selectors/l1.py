"""``l1``: L1-regularised multinomial logistic regression on one-hot features.

Each discrete feature is one-hot encoded; a feature is kept when any of its one-hot
coefficients (for any action) is non-zero.  The regularisation strength is chosen
automatically along a path of ``n_cs`` values of C, from ``l1_min_c`` (every coefficient
zero) up by ``c_range`` decades: each C is scored by grouped cross-validation, and the chosen
C is the one with the fewest kept features whose relative accuracy (gain over the majority
classifier) is within ``tol`` of the best C's.  The path stops early once the best gain has
not grown by more than ``tol`` over ``patience`` successive values of C (weaker penalties then
only add features).  Nothing is tuned per domain.
"""

from __future__ import annotations

import warnings

import numpy as np
from sklearn.exceptions import ConvergenceWarning
from sklearn.linear_model import LogisticRegression
from sklearn.preprocessing import OneHotEncoder
from sklearn.svm import l1_min_c

from afd_bench.hookspecs import hookimpl
from afd_bench.selectors.base import DemoSelector, cv_groups
from afd_bench.selectors.scoring import grouped_folds, majority_accuracy, within


class L1Selector(DemoSelector):
    """Sparse multinomial logistic regression; C picked by the sparsest-within-tolerance rule."""

    name = "l1"

    def __init__(self, *, tol: float = 0.02, cv: int = 5, n_cs: int = 8, c_range: float = 3.0,
                 max_iter: int = 300, patience: int = 2, random_state: int | None = None):
        self.tol = tol
        self.cv = cv
        self.n_cs = n_cs
        self.c_range = c_range
        self.max_iter = max_iter
        self.patience = patience
        self.random_state = random_state

    def _model(self, C: float) -> LogisticRegression:
        return LogisticRegression(C=C, l1_ratio=1.0, solver="saga", max_iter=self.max_iter,
                                  tol=1e-3, random_state=self.random_state, warm_start=True)

    def _plateaued(self, path: list[dict], base: float) -> bool:
        """Whether the best gain has not grown beyond ``tol`` over the last ``patience`` C's.

        Weaker penalties only add features once accuracy stops rising.
        """
        if len(path) <= self.patience:
            return False
        gains = [e["accuracy"] - base for e in path]
        earlier = max(gains[: -self.patience])
        return earlier > 0 and max(gains) <= earlier * (1.0 + self.tol)

    @staticmethod
    def _kept(coef: np.ndarray, owner: np.ndarray, p: int) -> np.ndarray:
        used = np.abs(coef).max(axis=0) > 0
        mask = np.zeros(p, dtype=bool)
        mask[owner[used]] = True
        return mask

    def _select(self, X, y, groups, episodes):
        p = X.shape[1]
        enc = OneHotEncoder(categories=[np.arange(int(c) + 1) for c in X.max(axis=0)],
                            handle_unknown="ignore")
        Z = enc.fit_transform(X).tocsr()
        owner = np.repeat(np.arange(p), [len(c) for c in enc.categories_])
        if len(np.unique(y)) < 2:
            self.trace_ = {"reason": "one action: no feature predicts anything"}
            return np.arange(p) == 0
        folds = grouped_folds(y, cv_groups(len(y), groups, episodes), self.cv)
        base = majority_accuracy(y, folds)
        c0 = l1_min_c(Z, y, loss="log")
        cs = c0 * np.logspace(0.1, self.c_range, int(self.n_cs))
        path = []
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ConvergenceWarning)
            # warm starts along the path: each C starts from the previous C's solution
            fold_models = [self._model(cs[0]) for _ in folds]
            full = self._model(cs[0])
            for C in cs:
                hits = 0
                for (train, test), model in zip(folds, fold_models, strict=True):
                    model.set_params(C=C)
                    model.fit(Z[train], y[train])
                    hits += int(np.count_nonzero(model.predict(Z[test]) == y[test]))
                acc = hits / len(y)
                full.set_params(C=C)
                full.fit(Z, y)
                kept = self._kept(full.coef_, owner, p)
                path.append({"C": float(C), "accuracy": acc, "n_kept": int(kept.sum()),
                             "kept": np.flatnonzero(kept).tolist(),
                             "n_iter": int(np.max(full.n_iter_))})
                if self._plateaued(path, base):
                    break
        best_gain = max(e["accuracy"] for e in path) - base
        ok = [e for e in path if within(e["accuracy"] - base, best_gain, self.tol)
              and e["n_kept"] > 0]
        chosen = min(ok or path, key=lambda e: (e["n_kept"], -e["accuracy"]))
        self.C_ = chosen["C"]
        self.n_iter_ = chosen["n_iter"]
        self.trace_ = {"majority_accuracy": base, "path": path, "chosen_C": chosen["C"]}
        mask = np.zeros(p, dtype=bool)
        mask[chosen["kept"]] = True
        if not mask.any():  # even the weakest penalty kept nothing: keep the strongest column
            mask[owner[int(np.argmax(np.abs(full.coef_).sum(axis=0)))]] = True
        return mask


@hookimpl
def afd_register_selectors(registry):
    registry.add(L1Selector)
