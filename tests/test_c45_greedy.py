"""The c45-greedy selector: the paper's greedy backward elimination (Sec. 3.1)."""

from __future__ import annotations

import warnings

import numpy as np
import pandas as pd
import pytest
from sklearn.tree import DecisionTreeClassifier

from afd_bench.errors import SelectionWarning
from afd_bench.selectors.base import DemoSelector
from afd_bench.selectors.c45_greedy import C45Greedy
from afd_bench.trees import entropy as et


def two_feature_data(n=1600, p=10, relevant=(2, 7), noise=0.1, seed=0):
    """y = (x_a + x_b) mod 3 with a fraction ``noise`` of random actions; 20-step episodes."""
    rng = np.random.default_rng(seed)
    X = rng.integers(0, 4, size=(n, p))
    a, b = relevant
    y = (X[:, a] + X[:, b]) % 3
    slip = rng.random(n) < noise
    y[slip] = rng.integers(0, 3, size=int(slip.sum()))
    episodes = np.arange(n) // 20
    teachers = episodes % 4
    return X, y, teachers, episodes


def random_data(n, p, key, seed, n_values=4, n_actions=3, noise=0.25):
    """Actions from a random lookup table over the ``key`` features, plus slips."""
    rng = np.random.default_rng(seed)
    X = rng.integers(0, n_values, size=(n, p))
    table = rng.integers(0, n_actions, size=(n_values,) * len(key))
    y = table[tuple(X[:, k] for k in key)]
    slip = rng.random(n) < noise
    y[slip] = rng.integers(0, n_actions, size=int(slip.sum()))
    return X, y, np.arange(n) // 25


def without_time(trace):
    return [{k: v for k, v in e.items() if k != "seconds"} for e in trace]


def test_keeps_exactly_the_two_relevant_features():
    X, y, teachers, episodes = two_feature_data()
    sel = C45Greedy().fit(X, y, groups=teachers, episodes=episodes)
    assert np.flatnonzero(sel.get_support()).tolist() == [2, 7]
    assert sel.transform(X).shape == (len(X), 2)


def test_stop_rule_nothing_dropped_when_every_drop_costs_too_much():
    rng = np.random.default_rng(1)
    X = rng.integers(0, 2, size=(800, 3))
    y = (X.sum(axis=1) >= 2).astype(int)  # majority vote of three bits: each one matters
    episodes = np.arange(800) // 10
    sel = C45Greedy().fit(X, y, episodes=episodes)
    assert sel.get_support().all()
    assert len(sel.trace_) == 2 and not sel.trace_[-1]["accepted"]
    refused = sel.trace_[-1]
    assert refused["cost_step"] > 0.02 and refused["cost_total"] > 0.10
    # a generous step tolerance alone does not help: the total rule still refuses
    loose = C45Greedy(tol_step=1.0).fit(X, y, episodes=episodes)
    assert loose.get_support().all()


def test_total_rule_alone_when_the_step_rule_is_loose():
    X, y, _, episodes = two_feature_data(noise=0.0, p=5, relevant=(0, 2))
    strict = C45Greedy(tol_step=1.0, tol_total=0.0).fit(X, y, episodes=episodes)
    assert np.flatnonzero(strict.get_support()).tolist() == [0, 2]
    assert strict.trace_[-1]["cost_total"] > 0 and not strict.trace_[-1]["accepted"]
    loose = C45Greedy(tol_step=1.0, tol_total=1.0).fit(X, y, episodes=episodes)
    assert loose.get_support().sum() == 1  # the last feature is never dropped
    assert all(e["accepted"] for e in loose.trace_)


def test_nothing_learnable_keeps_every_feature():
    rng = np.random.default_rng(2)
    X = rng.integers(0, 3, size=(400, 5))
    y = rng.integers(0, 2, size=400)  # actions independent of the state
    # one split: the pre-pruned trees stay stumps and score exactly the majority's accuracy
    with pytest.warns(SelectionWarning, match="no better than the most frequent action"):
        sel = C45Greedy(repeats=1).fit(X, y, episodes=np.arange(400) // 20)
    assert sel.get_support().all()
    assert "majority" in sel.trace_[0]["note"]


def test_trace_scores_and_subsets():
    X, y, teachers, episodes = two_feature_data(p=6, relevant=(2, 4))
    names = [f"f{j}" for j in range(6)]
    seen = []
    sel = C45Greedy(callback=seen.append).fit(
        pd.DataFrame(X, columns=names), y, groups=teachers, episodes=episodes
    )
    trace = sel.trace_
    assert seen == trace
    assert list(sel.feature_names_in_) == names
    assert list(sel.get_feature_names_out()) == ["f2", "f4"]
    assert trace[0]["round"] == 0 and trace[0]["dropped"] is None
    assert trace[0]["n_remaining"] == 6
    accepted = [e for e in trace[1:] if e["accepted"]]
    assert len(accepted) == 6 - sel.get_support().sum()
    maj, full = sel.accuracy_majority_, trace[0]["accuracy"]
    prev = full
    for i, e in enumerate(trace[1:], start=1):
        assert e["round"] == i
        assert e["dropped_name"] == names[e["dropped"]]
        assert e["cost_step"] == pytest.approx((prev - e["accuracy"]) / (prev - maj))
        assert e["cost_total"] == pytest.approx((full - e["accuracy"]) / (full - maj))
        if e["accepted"]:
            assert e["dropped_name"] not in e["remaining"]
            assert e["n_remaining"] == 6 - i
            prev = e["accuracy"]
        else:
            assert e is trace[-1] and e["dropped_name"] in e["remaining"]
    assert list(sel.get_feature_names_out()) == trace[-1]["remaining"]
    assert sel.scores_[0] == full and len(sel.scores_) == 1 + len(accepted)
    sizes = sorted(sel.subsets_, reverse=True)
    assert sizes == list(range(6, 6 - len(accepted) - 1, -1))
    last = sel.subsets_[sizes[-1]]
    assert last["feature_names"] == tuple(trace[-1]["remaining"])
    assert sel.repeats_ == 4  # "auto": ceil(5000 / 1600) splits of 10 folds
    assert len(last["cv_scores"]) == 40 and last["avg_score"] == sel.scores_[-1]


def test_folds_group_by_episode_then_by_teacher():
    n = 300
    episodes = np.repeat(np.arange(30), 10)
    teachers = np.repeat(np.arange(3), 100)
    sel = C45Greedy(cv=10, repeats=1)
    folds = sel._folds(n, teachers, episodes)
    assert len(folds) == 10
    seen = np.zeros(n, dtype=int)
    for tr, te in folds:
        seen[te] += 1
        assert not set(episodes[tr]) & set(episodes[te])  # no episode on both sides
    assert (seen == 1).all()
    by_teacher = sel._folds(n, teachers, None)  # without episodes: teachers are the groups
    assert len(by_teacher) == 3
    for tr, te in by_teacher:
        assert len(set(teachers[te])) == 1 and not set(teachers[tr]) & set(teachers[te])
    with pytest.raises(ValueError, match="at least 2 episodes"):
        sel._folds(n, None, np.zeros(n))


def test_repeated_folds_each_partition_the_samples():
    n = 300
    episodes = np.repeat(np.arange(30), 10)
    once = C45Greedy(repeats=1)._folds(n, None, episodes)
    sel = C45Greedy()  # "auto": ceil(5000 / 300) = 17 splits, capped at 5
    folds = sel._folds(n, None, episodes)
    assert sel.repeats_ == 5 and len(folds) == 50
    assert all(np.array_equal(u[1], v[1]) for u, v in zip(once, folds[:10], strict=True))
    tests = []
    for r in range(5):
        seen = np.zeros(n, dtype=int)
        split = folds[10 * r : 10 * (r + 1)]
        for tr, te in split:
            seen[te] += 1
            assert not set(episodes[tr]) & set(episodes[te])
        assert (seen == 1).all()
        tests.append(sorted(tuple(sorted(set(episodes[te]))) for _, te in split))
    assert len(set(map(tuple, tests))) == 5  # five different assignments of episodes to folds
    assert len(C45Greedy(repeats=3)._folds(n, None, episodes)) == 30
    big = C45Greedy()
    big._folds(6000, None, np.arange(6000) // 20)
    assert big.repeats_ == 1
    one_a_fold = C45Greedy()  # 4 teachers, no episodes: 4 folds of one group, nothing to shuffle
    assert len(one_a_fold._folds(n, np.arange(n) % 4, None)) == 4 and one_a_fold.repeats_ == 1
    for bad in (0, -1, 1.5, "many"):
        with pytest.raises(ValueError, match="repeats must be 'auto' or an integer >= 1"):
            C45Greedy(repeats=bad).fit(
                np.zeros((40, 2), dtype=int), np.arange(40) % 2, episodes=np.arange(40) // 4
            )


def test_deterministic_and_random_state_shuffles_folds():
    X, y, teachers, episodes = two_feature_data(n=800, p=6, relevant=(1, 4), seed=3)
    a = C45Greedy().fit(X, y, groups=teachers, episodes=episodes)
    b = C45Greedy().fit(X, y, groups=teachers, episodes=episodes)
    assert without_time(a.trace_) == without_time(b.trace_)
    f1 = C45Greedy(random_state=1)._folds(len(y), None, episodes)
    f2 = C45Greedy(random_state=1)._folds(len(y), None, episodes)
    f3 = C45Greedy(random_state=2)._folds(len(y), None, episodes)
    assert all(np.array_equal(u[1], v[1]) for u, v in zip(f1, f2, strict=True))
    assert not all(np.array_equal(u[1], v[1]) for u, v in zip(f1, f3, strict=True))


@pytest.mark.parametrize(
    "params",
    [
        {},
        {"split_alpha": 0.9},
        {"split_alpha": None, "min_samples_leaf": 4},
        {"split_alpha": None, "max_depth": 4},
    ],
)
@pytest.mark.parametrize(
    "seed", [0, pytest.param(1, marks=pytest.mark.slow), pytest.param(2, marks=pytest.mark.slow)]
)
def test_fast_path_equals_plain_algorithm(params, seed):
    X, y, episodes = random_data(n=400, p=8, key=(1, 4, 6), seed=seed)
    with warnings.catch_warnings(record=True) as fast_warned:
        warnings.simplefilter("always")
        fast = C45Greedy(cv=5, fast=True, **params).fit(X, y, episodes=episodes)
    with warnings.catch_warnings(record=True) as plain_warned:
        warnings.simplefilter("always")
        plain = C45Greedy(cv=5, fast=False, **params).fit(X, y, episodes=episodes)
    # some of these problems give no gain (all kept, with a warning): both paths must agree
    assert [str(w.message) for w in fast_warned] == [str(w.message) for w in plain_warned]
    assert np.array_equal(fast.get_support(), plain.get_support())
    drop = ("seconds", "evaluations")
    assert [{k: v for k, v in e.items() if k not in drop} for e in fast.trace_] == [
        {k: v for k, v in e.items() if k not in drop} for e in plain.trace_
    ]
    assert sum(e["evaluations"] for e in fast.trace_) <= sum(e["evaluations"] for e in plain.trace_)


def test_memo_rerank_when_remembered_features_are_gone(monkeypatch):
    """With one feature remembered per node the memo must re-rank; results stay exact."""
    monkeypatch.setattr(et, "_TOP", 1)
    X, y, episodes = random_data(n=400, p=8, key=(0, 5), seed=4, noise=0.4)
    params = {"cv": 4, "split_alpha": None, "min_samples_leaf": 3}
    fast = C45Greedy(fast=True, **params).fit(X, y, episodes=episodes)
    plain = C45Greedy(fast=False, **params).fit(X, y, episodes=episodes)
    assert without_time(fast.trace_)[-1]["remaining"] == without_time(plain.trace_)[-1]["remaining"]
    assert [e["accuracy"] for e in fast.trace_] == [e["accuracy"] for e in plain.trace_]


def test_unused_column_does_not_change_the_tree():
    """The invariance the fast path rests on (and which scikit-learn's trees lack)."""
    X, y, episodes = random_data(n=900, p=30, key=(2, 3), seed=5, noise=0.3)
    X = X.astype(np.int32)
    d = et.TreeData(X, y, 3, 8, None, None)
    allowed = np.ones(30, dtype=bool)
    d.compact(allowed)
    tr, te = np.arange(600), np.arange(600, 900)
    correct, used = et.grow(d, tr, te, allowed)
    unused = np.flatnonzero(~np.isin(np.arange(30), used))
    assert len(unused) and len(used) > 2
    for u in unused:
        fewer = allowed.copy()
        fewer[u] = False
        again = et.grow(d, tr, te, fewer)
        assert again[0] == correct and np.array_equal(again[1], used)


def test_tree_matches_scikit_learn_without_ties():
    rng = np.random.default_rng(6)
    n = 4000
    X = rng.integers(0, 5, size=(n, 4))
    logits = X[:, 0] * 0.9 - X[:, 1] * 0.5 + X[:, 2] * 0.2
    y = (logits + rng.normal(0, 1.5, n) > 1.0).astype(int)
    tr, te = np.arange(3000), np.arange(3000, n)
    for depth, leaf in ((3, 1), (4, 25)):
        d = et.TreeData(X.astype(np.int32), y, 2, leaf, depth, None)
        allowed = np.ones(4, dtype=bool)
        d.compact(allowed)
        ours = et.grow(d, tr, te, allowed)[0]
        skl = DecisionTreeClassifier(
            criterion="entropy", max_depth=depth, min_samples_leaf=leaf, random_state=0
        ).fit(X[tr], y[tr])
        assert ours == int(np.count_nonzero(skl.predict(X[te]) == y[te]))


def test_parallel_gives_the_same_result():
    X, y, episodes = random_data(n=500, p=8, key=(1, 4), seed=7)
    one = C45Greedy(cv=4, fast=False).fit(X, y, episodes=episodes)
    two = C45Greedy(cv=4, fast=False, n_jobs=2).fit(X, y, episodes=episodes)
    assert [e["accuracy"] for e in one.trace_] == [e["accuracy"] for e in two.trace_]
    assert np.array_equal(one.get_support(), two.get_support())


class FirstColumns(DemoSelector):
    """Keeps the first ``k`` columns."""

    name = "test-first-columns"

    def __init__(self, k=3):
        self.k = k

    def _select(self, X, y, groups, episodes):
        return np.arange(X.shape[1]) < self.k


def test_prefilter():
    X, y, teachers, episodes = two_feature_data(p=8)
    sel = C45Greedy(prefilter=FirstColumns(k=4)).fit(X, y, episodes=episodes)
    assert sel.prefilter_support_.tolist() == [True] * 4 + [False] * 4
    assert np.flatnonzero(sel.get_support()).tolist() == [2]  # 7 was filtered out
    assert sel.trace_[0]["n_remaining"] == 4
    by_name = C45Greedy(prefilter="all").fit(X, y, episodes=episodes)
    plain = C45Greedy().fit(X, y, episodes=episodes)
    assert np.array_equal(by_name.get_support(), plain.get_support())


def test_c45_tree_option():
    X, y, teachers, episodes = two_feature_data(n=600, p=4, relevant=(2, 3))
    sel = C45Greedy(tree="c45", cv=3).fit(X, y, episodes=episodes)
    assert {2} <= set(np.flatnonzero(sel.get_support()))


@pytest.mark.parametrize(
    "params, match",
    [
        ({"tol_step": -0.1}, "tol_step"),
        ({"tol_total": "x"}, "tol_total"),
        ({"cv": 1}, "cv"),
        ({"tree": "id3"}, "tree must be"),
        ({"min_samples_leaf": 0}, "min_samples_leaf"),
        ({"max_depth": 0}, "max_depth"),
        ({"split_alpha": 0.0}, "split_alpha"),
    ],
)
def test_bad_parameters_are_named(params, match):
    X, y, _, episodes = two_feature_data(n=200, p=3, relevant=(0, 1))
    with pytest.raises(ValueError, match=match):
        C45Greedy(**params).fit(X, y, episodes=episodes)
