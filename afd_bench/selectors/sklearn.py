"""Adapters that run any scikit-learn-compatible selector inside afd_bench.

A selector spec ``sklearn:<dotted.path.Class>`` (e.g.
``sklearn:sklearn.feature_selection.SelectKBest`` or
``sklearn:mlxtend.feature_selection.SequentialFeatureSelector``) builds that class with the
run's selector parameters.  Parameter values may name objects to build, so suites written in
TOML can configure nested estimators:

- ``{"class": "sklearn.tree.DecisionTreeClassifier", "params": {"criterion": "entropy"}}``
  builds an instance;
- ``{"function": "sklearn.feature_selection.mutual_info_classif"}`` passes the callable.

The wrapped estimator's ``fit`` receives the *episode* ids as ``groups`` when it accepts a
``groups`` argument (so grouped CV splitters such as ``GroupKFold`` keep episodes whole).  The
chosen features come from ``get_support()`` or, for mlxtend, ``k_feature_idx_``.

``mlxtend-sfs`` is a ready-made entry: mlxtend's SequentialFeatureSelector, backward, with an
entropy decision tree, 10 episode-grouped folds and the ``"parsimonious"`` size rule (the
smallest subset within one standard error of the best score).
"""

from __future__ import annotations

import importlib
import inspect
from typing import Any

import numpy as np
from mlxtend.feature_selection import SequentialFeatureSelector
from sklearn.base import clone
from sklearn.model_selection import GroupKFold
from sklearn.tree import DecisionTreeClassifier

from afd_bench.errors import InputError
from afd_bench.hookspecs import hookimpl
from afd_bench.plugins import parameters
from afd_bench.selectors.base import DemoSelector, cv_groups


def import_object(path: str) -> Any:
    """Import ``package.module.Name`` and return ``Name``, with a clear error if it fails."""
    module_name, _, attr = str(path).rpartition(".")
    if not module_name:
        raise InputError(f"{path!r} is not a dotted path like 'package.module.Name'")
    try:
        module = importlib.import_module(module_name)
    except ImportError as exc:
        raise InputError(f"cannot import {module_name!r} for {path!r}: {exc}") from None
    try:
        return getattr(module, attr)
    except AttributeError:
        raise InputError(f"module {module_name!r} has no attribute {attr!r}") from None


def build_value(value: Any) -> Any:
    """Build objects described by ``{"class": ..., "params": ...}`` / ``{"function": ...}``."""
    if isinstance(value, dict) and "class" in value:
        cls = import_object(value["class"])
        params = {k: build_value(v) for k, v in dict(value.get("params", {})).items()}
        return cls(**params)
    if isinstance(value, dict) and "function" in value:
        return import_object(value["function"])
    if isinstance(value, list):
        return [build_value(v) for v in value]
    return value


class SklearnSelector(DemoSelector):
    """Run a third-party scikit-learn selector given by dotted path (``estimator``).

    Args:
        estimator: Dotted path of the selector class to build, which must offer
            ``get_support()`` or mlxtend's ``k_feature_idx_`` (what ``sklearn:<path>``
            spells; default scikit-learn's ``SelectKBest`` with its own defaults).
        params: Keyword arguments for that class's constructor (None: its defaults).  Values
            written ``{"class": ..., "params": ...}`` or ``{"function": ...}`` are built
            into objects first; spelled ``sklearn:<path>``, the run's selector parameters
            become these.
    """

    name = "sklearn"

    def __init__(
        self,
        *,
        estimator: str = "sklearn.feature_selection.SelectKBest",
        params: dict | None = None,
    ):
        self.estimator = estimator
        self.params = params

    @classmethod
    def from_spec(cls, argument: str, **params: Any) -> SklearnSelector:
        """Build from ``sklearn:<argument>``: the rest of the spec is the dotted class path."""
        return cls(estimator=argument, params=params)

    @classmethod
    def spec_parameters(cls, argument: str) -> dict[str, inspect.Parameter] | None:
        """``sklearn:<path>`` takes the parameters of the class at ``path``."""
        return parameters(import_object(argument))

    def _build(self) -> Any:
        target = import_object(self.estimator)
        params = {k: build_value(v) for k, v in (self.params or {}).items()}
        try:
            return target(**params)
        except TypeError as exc:
            raise InputError(f"bad parameters for {self.estimator}: {exc}") from None

    def _select(self, X, y, groups, episodes):
        self.estimator_ = self._build()
        mask, self.trace_ = fit_wrapped(self.estimator_, X, y, cv_groups(len(y), groups, episodes))
        return mask


def fit_wrapped(
    est: Any, X: np.ndarray, y: np.ndarray, groups: np.ndarray
) -> tuple[np.ndarray, Any]:
    """Fit a third-party selector (with ``groups`` if it takes them); return mask and trace."""
    if "groups" in inspect.signature(est.fit).parameters:
        est.fit(X, y, groups=groups)
    else:
        est.fit(X, y)
    if hasattr(est, "k_feature_idx_"):
        mask = np.zeros(X.shape[1], dtype=bool)
        mask[list(est.k_feature_idx_)] = True
        return mask, _mlxtend_trace(est)
    if hasattr(est, "get_support"):
        return np.asarray(est.get_support(), dtype=bool), None
    raise InputError(
        f"{type(est).__name__} has neither get_support() nor k_feature_idx_; it "
        "is not a feature selector"
    )


def _mlxtend_trace(est: Any) -> list[dict]:
    out = []
    for size, entry in sorted(getattr(est, "subsets_", {}).items(), reverse=True):
        out.append(
            {
                "n_features": int(size),
                "features": [int(i) for i in entry["feature_idx"]],
                "avg_score": float(entry["avg_score"]),
            }
        )
    return out


class MlxtendSFS(DemoSelector):
    """mlxtend's backward SequentialFeatureSelector with an entropy tree (ready-made entry).

    Args:
        cv: Number of ``GroupKFold`` folds, grouped by episode (else by teacher, else 20
            contiguous blocks); unlike the other selectors' ``cv`` it is not capped, so it
            must not exceed the number of episodes (or groups).
        k_features: mlxtend's size rule: ``"parsimonious"`` (the smallest subset within one
            standard error of the best CV accuracy), ``"best"`` (the best CV accuracy), an
            int (eliminate down to that many features) or a ``(min, max)`` pair (the best
            size in that range).
        floating: Use sequential backward floating selection, which after each removal
            re-adds removed features while that beats the best subset of the resulting size.
        min_samples_leaf: Fewest training samples in a leaf of the entropy tree that scores
            the subsets.
        random_state: Seed of that tree (scikit-learn breaks ties between equally good
            splits at random); None: a run draws one from its seed.
        n_jobs: Number of CPUs mlxtend evaluates candidate subsets on in parallel (-1: all).
    """

    name = "mlxtend-sfs"

    def __init__(
        self,
        *,
        cv: int = 10,
        k_features: Any = "parsimonious",
        floating: bool = False,
        min_samples_leaf: int = 1,
        random_state: int | None = None,
        n_jobs: int = 1,
    ):
        self.cv = cv
        self.k_features = k_features
        self.floating = floating
        self.min_samples_leaf = min_samples_leaf
        self.random_state = random_state
        self.n_jobs = n_jobs

    def _build(self) -> Any:
        tree = DecisionTreeClassifier(
            criterion="entropy",
            random_state=self.random_state,
            min_samples_leaf=self.min_samples_leaf,
        )
        return SequentialFeatureSelector(
            clone(tree),
            k_features=self.k_features,
            forward=False,
            floating=self.floating,
            scoring="accuracy",
            cv=GroupKFold(n_splits=self.cv),
            n_jobs=self.n_jobs,
        )

    def _select(self, X, y, groups, episodes):
        self.estimator_ = self._build()
        mask, self.trace_ = fit_wrapped(self.estimator_, X, y, cv_groups(len(y), groups, episodes))
        return mask


@hookimpl
def afd_register_selectors(registry):
    registry.add(SklearnSelector)
    registry.add(MlxtendSFS)
