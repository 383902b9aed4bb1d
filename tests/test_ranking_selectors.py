"""mutual-info, mrmr and the scikit-learn adapter on data whose answer is known (l1: test_l1)."""

import numpy as np
import pytest
from selection_problems import two_feature_problem

from afd_bench.errors import InputError
from afd_bench.selectors.information import column_entropies, mutual_information
from afd_bench.selectors.mrmr import MRMRSelector
from afd_bench.selectors.mutual_info import MutualInfoSelector
from afd_bench.selectors.scoring import resolve_lookahead, smallest_prefix
from afd_bench.selectors.sklearn import MlxtendSFS, SklearnSelector


def selected(sel):
    return set(np.flatnonzero(sel.get_support()).tolist())


def test_entropy_and_mi_by_hand():
    X = np.array([[0, 0], [0, 1], [1, 0], [1, 1]])
    y = np.array([0, 0, 1, 1])
    assert np.allclose(column_entropies(X), [1.0, 1.0])
    # x0 determines y: I = H(y) = 1 bit; x1 is independent of y: I = 0.
    assert np.allclose(mutual_information(X, y), [1.0, 0.0])


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_mrmr_keeps_relevant_once(seed):
    X, y, ep = two_feature_problem(seed)
    sel = MRMRSelector(random_state=0).fit(X, y, episodes=ep)
    chosen = selected(sel)
    assert 1 in chosen and len(chosen & {0, 5}) == 1, chosen
    assert len(chosen) == 2
    assert sel.trace_["k"] == 2


@pytest.mark.parametrize("seed", [0, 1])
def test_mutual_info_finds_relevant(seed):
    X, y, ep = two_feature_problem(seed, copy=False)
    sel = MutualInfoSelector(random_state=0).fit(X, y, episodes=ep)
    assert selected(sel) == {0, 1}
    assert list(sel.ranking_[:2]) in ([0, 1], [1, 0])


def test_auto_lookahead_grows_with_the_width():
    assert [resolve_lookahead("auto", p) for p in (1, 4, 5, 10, 254)] == [2, 2, 3, 4, 16]
    assert resolve_lookahead(7, 254) == 7
    for bad in (0, -2, 1.5, "far", True):
        with pytest.raises(ValueError, match="lookahead must be 'auto' or an integer >= 1"):
            resolve_lookahead(bad, 10)
    X, y, ep = two_feature_problem(0, copy=False)
    with pytest.raises(ValueError, match="lookahead must be 'auto'"):
        MutualInfoSelector(lookahead=0).fit(X, y, episodes=ep)
    sel = MutualInfoSelector(random_state=0).fit(X, y, episodes=ep)  # scans k + auto prefixes
    assert len(sel.trace_["prefixes"]) == sel.trace_["k"] + resolve_lookahead("auto", X.shape[1])


def test_lookahead_finds_a_relevant_feature_past_a_plateau():
    # 20 ranked features: the first two gain 0.30 over the majority, the feature ranked 6th
    # adds 0.20 more; the full set overfits (gain 0.28).  Two prefixes past the cut stop on
    # the plateau; ceil(sqrt(20)) = 5 reach the 6th.
    def score(prefix):
        return 0.3 + (0.3 if len(prefix) >= 2 else 0.1) + (0.2 if 5 in prefix else 0.0)

    order = list(range(20))
    short, trace = smallest_prefix(order, score, 0.28, 0.02, 0.3, lookahead=2)
    assert short == 2 and len(trace) == 4
    far, trace = smallest_prefix(
        order, score, 0.28, 0.02, 0.3, lookahead=resolve_lookahead("auto", 20)
    )
    assert far == 6 and len(trace) == 11


def test_mutual_info_is_not_redundancy_aware():
    # A copy of the top feature ties with it in MI, so plain MI ranking keeps both: the
    # reason mrmr exists.
    X, y, ep = two_feature_problem(0)
    chosen = selected(MutualInfoSelector(random_state=0).fit(X, y, episodes=ep))
    assert {0, 1} <= chosen


def test_constant_action_keeps_one_feature():
    X, _, ep = two_feature_problem(0)
    y = np.zeros(len(X), dtype=int)
    for cls in (MutualInfoSelector, MRMRSelector):
        assert cls().fit(X, y, episodes=ep).get_support().sum() == 1


def test_adapter_select_k_best_and_mlxtend():
    X, y, ep = two_feature_problem(0, copy=False)
    kbest = SklearnSelector.from_spec(
        "sklearn.feature_selection.SelectKBest",
        k=2,
        score_func={"function": "sklearn.feature_selection.mutual_info_classif"},
    ).fit(X, y)
    assert selected(kbest) == {0, 1}
    sfs = SklearnSelector.from_spec(
        "mlxtend.feature_selection.SequentialFeatureSelector",
        estimator={
            "class": "sklearn.tree.DecisionTreeClassifier",
            "params": {"criterion": "entropy", "random_state": 0},
        },
        k_features=2,
        forward=True,
        cv={"class": "sklearn.model_selection.GroupKFold", "params": {"n_splits": 3}},
    ).fit(X, y, episodes=ep)
    assert selected(sfs) == {0, 1}
    assert sfs.trace_[0]["n_features"] == 2


def test_ready_made_mlxtend_entry_is_backward_and_grouped():
    X, y, ep = two_feature_problem(0, n=1200, p=5, copy=False)
    sel = MlxtendSFS(cv=4, random_state=0).fit(X, y, episodes=ep)
    assert selected(sel) == {0, 1}
    sizes = [e["n_features"] for e in sel.trace_]
    assert sizes[0] == 5 and min(sizes) == 1  # backward from all features


def test_adapter_errors_are_clear():
    X, y, _ = two_feature_problem(0, n=200)
    with pytest.raises(InputError, match="cannot import"):
        SklearnSelector.from_spec("no_such_pkg.Thing").fit(X, y)
    with pytest.raises(InputError, match="no attribute"):
        SklearnSelector.from_spec("sklearn.feature_selection.NoSuch").fit(X, y)
    with pytest.raises(InputError, match="not a feature selector"):
        SklearnSelector.from_spec("sklearn.tree.DecisionTreeClassifier").fit(X, y)


def test_adapter_spec_resolves_through_registry():
    from afd_bench.plugins import build

    sel = build("selector", "sklearn:sklearn.feature_selection.SelectKBest", {"k": 3})
    assert isinstance(sel, SklearnSelector) and sel.params == {"k": 3}
    with pytest.raises(InputError, match="does not take an argument"):
        build("selector", "mrmr:x", {})
