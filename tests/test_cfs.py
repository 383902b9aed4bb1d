"""Tests of the ``cfs`` and ``cfs-voting`` selectors (WEKA's CfsSubsetEval + BestFirst)."""

from __future__ import annotations

import json
import math
from collections import Counter

import numpy as np
import pytest

from afd_bench.plugins import get_selector, reset_plugins
from afd_bench.selectors import symmetric_uncertainty as su_module
from afd_bench.selectors.cfs import CFS, CFSVoting, SymmetricUncertainty


def lcg(seed: int, count: int) -> np.ndarray:
    """A fixed pseudo-random stream (so the tables never depend on numpy's generators)."""
    out, state = [], seed
    for _ in range(count):
        state = (1103515245 * state + 12345) % 2**31
        out.append(state >> 16)
    return np.array(out, dtype=np.int64)


def entropy(values) -> float:
    counts = Counter(values)
    n = sum(counts.values())
    return -sum(c / n * math.log2(c / n) for c in counts.values())


def su_by_hand(a, b) -> float:
    ha, hb, hab = entropy(a), entropy(b), entropy(list(zip(a, b, strict=True)))
    return 2 * (ha + hb - hab) / (ha + hb)


# --- merit and symmetric uncertainty -------------------------------------------------------

TINY_X = np.array(
    [
        [0, 0, 1],
        [0, 1, 1],
        [1, 0, 0],
        [1, 1, 2],
        [0, 0, 2],
        [1, 1, 0],
        [2, 0, 1],
        [2, 1, 1],
        [0, 0, 0],
        [1, 0, 2],
    ]
)
TINY_Y = np.array([0, 0, 1, 1, 0, 1, 2, 2, 0, 1])


def test_merit_matches_hand_computation():
    su = SymmetricUncertainty(TINY_X, TINY_Y)
    cols = [list(TINY_X[:, j]) for j in range(3)]
    y = list(TINY_Y)
    rcf = [su_by_hand(c, y) for c in cols]
    np.testing.assert_allclose(su.class_corr, rcf, rtol=1e-6)
    r01, r02, r12 = (su_by_hand(cols[a], cols[b]) for a, b in ((0, 1), (0, 2), (1, 2)))
    assert min(r01, r02, r12) > 0.01  # no pair is independent (WEKA would count it as 1.0)
    assert su.column(0)[1] == pytest.approx(r01, rel=1e-6)
    assert su.column(2)[1] == pytest.approx(r12, rel=1e-6)
    # merit = k * mean(rcf) / sqrt(k + k (k - 1) mean(rff))
    k2 = 2 * ((rcf[0] + rcf[2]) / 2) / math.sqrt(2 + 2 * r02)
    assert su.merit([0, 2]) == pytest.approx(k2, rel=1e-6)
    rff = (r01 + r02 + r12) / 3
    k3 = 3 * (sum(rcf) / 3) / math.sqrt(3 + 6 * rff)
    assert su.merit([0, 1, 2]) == pytest.approx(k3, rel=1e-6)
    assert su.merit([]) == 0.0


def test_weka_conventions_for_degenerate_correlations():
    # f0 constant; f1 and f2 exactly independent (balanced design): SU 0 between features
    # counts as full redundancy (1.0) in WEKA, and as no correlation with the class.
    X = np.array([[0, a, b] for a in range(2) for b in range(2)] * 3)
    y = X[:, 1]
    su = SymmetricUncertainty(X, y)
    assert su.class_corr[0] == 0.0 and su.class_corr[2] == 0.0 and su.class_corr[1] == 1.0
    assert su.column(1)[2] == 1.0 and su.column(0)[1] == 1.0
    assert su.class_corr.dtype == np.float32


def test_bitset_and_fallback_counting_agree(monkeypatch):
    r = lcg(5, 600 * 6).reshape(600, 6)
    X = np.column_stack([r[:, :4] % 5, r[:, 4] % 70, -(r[:, 5] % 3)])  # wide and negative codes
    y = (X[:, 0] + X[:, 1]) % 4
    fast = SymmetricUncertainty(X, y)
    monkeypatch.setattr(su_module, "_BITSET_LIMIT", 0)
    slow = SymmetricUncertainty(X, y)
    assert slow._bits is None and fast._bits is not None
    np.testing.assert_array_equal(fast.class_corr, slow.class_corr)
    for e in range(X.shape[1]):
        np.testing.assert_allclose(fast.column(e), slow.column(e), rtol=1e-6)


# --- the search ------------------------------------------------------------------------------


def relevant_table(n: int = 600, seed: int = 1):
    """y depends on f0 and f1; f2 is an exact copy of f0; f3..f6 are noise."""
    r = lcg(seed, n * 7).reshape(n, 7)
    X = r % 3
    X[:, 2] = X[:, 0]
    y = 3 * X[:, 0] + X[:, 1]
    flip = r[:, 6] % 20 == 0
    y[flip] = r[flip, 5] % 9
    return X, y


@pytest.mark.parametrize("locally_predictive", [True, False])
def test_selects_relevant_features_and_not_a_copy_twice(locally_predictive):
    X, y = relevant_table()
    sel = CFS(locally_predictive=locally_predictive).fit(X, y)
    chosen = set(np.flatnonzero(sel.get_support()).tolist())
    assert 1 in chosen
    assert len(chosen & {0, 2}) == 1  # the feature or its copy, never both
    if not locally_predictive:
        assert chosen == {0, 1}  # the lower index wins the tie with its copy, as in WEKA
    assert sel.merit_ == pytest.approx(SymmetricUncertainty(X, y).merit([0, 1]))
    assert sel.trace_["expansions"][0]["expanded"] == []
    assert sel.trace_["expansions"][-1]["stale"] == 5


def test_locally_predictive_pass_adds_a_locally_relevant_feature():
    # y = f0, except that where f0 == 3 the class is split by f1; f2 is a copy of f0.
    # f1 alone is weak (SU ~ 0.17 < 0.41 * SU(f0)), so adding it does not raise the merit,
    # but it is more correlated with the class than with f0 (SU ~ 0), so the pass adds it.
    r = lcg(3, 400 * 2).reshape(400, 2)
    X = np.column_stack([r[:, 0] % 4, r[:, 1] % 2, r[:, 0] % 4])
    y = X[:, 0].copy()
    y[X[:, 0] == 3] = 3 + X[X[:, 0] == 3, 1]
    without = CFS(locally_predictive=False).fit(X, y)
    with_pass = CFS().fit(X, y)
    assert np.flatnonzero(without.get_support()).tolist() == [0]
    assert np.flatnonzero(with_pass.get_support()).tolist() == [0, 1]
    assert with_pass.trace_["locally_predictive_added"] == [1]
    assert with_pass.merit_ == without.merit_  # the search result is the same


def weka_table(seed: int, n: int = 300):
    """Ten 4-valued features: y from f0 + f1 (mod 3), from f4 where f3 == 0, 10% noise;
    f8 is an exact copy of f1, f9 a noisy copy of f0."""
    r = lcg(seed, n * 10).reshape(n, 10)
    X = r[:, :8] % 4
    X = np.column_stack([X, X[:, 1], (X[:, 0] + (r[:, 8] % 5 == 0)) % 4])
    y = (X[:, 0] + X[:, 1]) % 3
    local = X[:, 3] == 0
    y[local] = X[local, 4] % 3
    flip = r[:, 9] % 10 == 0
    y[flip] = (r[flip, 9] // 10) % 3
    return X, y


def lp_noise_table(n: int = 400, seed: int = 3):
    r = lcg(seed, n * 5).reshape(n, 5)
    X = np.column_stack([r[:, 0] % 4, r[:, 1] % 2, r[:, 2] % 3, r[:, 3] % 3])
    y = X[:, 0].copy()
    y[X[:, 0] == 3] = 3 + X[X[:, 0] == 3, 1]
    return X, y


def wide_table(seed: int = 17, n: int = 300, p: int = 70):
    """70 3-valued features, y from f5 and f20 (10% set to 0), f40 an exact copy of f5: the
    backward search starts from subsets wider than 64, summed incrementally."""
    r = lcg(seed, n * p).reshape(n, p)
    X = r % 3
    X[:, 40] = X[:, 5]
    y = 3 * X[:, 5] + X[:, 20]
    y[r[:, 0] % 7 == 0] = 0
    return X, y


# Expected subsets (0-based) are WEKA 3.6.14's output on these tables, each written as an ARFF
# file of nominal attributes f0..fN {0,...,max} with the class last, by
#   java -cp weka.jar weka.attributeSelection.CfsSubsetEval \
#        -s "weka.attributeSelection.BestFirst -D <d> -N <n>" [-L] -i table.arff
# ("Selected attributes" minus one; -L turns the locally predictive pass off).
WEKA_CASES = [
    ("weka_table", 7, "-D 1 -N 5", True, [0, 1, 3, 4, 5]),
    ("weka_table", 7, "-D 1 -N 5", False, [0, 1, 3, 4]),
    ("weka_table", 7, "-D 0 -N 5", True, [0, 3, 4, 5, 8]),
    ("weka_table", 7, "-D 2 -N 5", True, [0, 1, 3, 4, 5]),
    ("weka_table", 7, "-D 1 -N 1", True, [0, 1, 3, 4, 5]),
    ("weka_table", 11, "-D 0 -N 5", True, [3, 4, 7, 8, 9]),
    ("weka_table", 23, "-D 1 -N 5", True, [0, 1, 3, 4, 5]),
    ("weka_table", 23, "-D 1 -N 5", False, [0, 1, 4]),
    ("lp_noise_table", 3, "-D 1 -N 5", True, [0, 1, 2, 3]),
    ("lp_noise_table", 3, "-D 1 -N 5", False, [0]),
    ("wide_table", 17, "-D 0 -N 5", False, [20, 40]),
    ("wide_table", 17, "-D 1 -N 5", False, [5, 20]),
    (
        "wide_table",
        17,
        "-D 0 -N 5",
        True,
        [
            1,
            3,
            4,
            7,
            9,
            10,
            12,
            13,
            20,
            21,
            23,
            26,
            27,
            29,
            31,
            34,
            37,
            38,
            40,
            44,
            45,
            49,
            58,
            60,
            61,
            62,
            63,
            66,
            68,
            69,
        ],
    ),
]
DIRECTION = {"0": "backward", "1": "forward", "2": "bidirectional"}


@pytest.mark.parametrize(("table", "seed", "search", "lp", "expected"), WEKA_CASES)
def test_same_subset_as_weka(table, seed, search, lp, expected):
    tables = {"weka_table": weka_table, "lp_noise_table": lp_noise_table, "wide_table": wide_table}
    X, y = tables[table](seed=seed)
    params = search.split()
    sel = CFS(max_stale=int(params[3]), direction=DIRECTION[params[1]], locally_predictive=lp)
    assert np.flatnonzero(sel.fit(X, y).get_support()).tolist() == expected


def test_deterministic_and_row_order_invariant():
    X, y = weka_table(7)
    a = CFS().fit(X, y)
    b = CFS().fit(X, y)
    assert json.dumps(a.trace_) == json.dumps(b.trace_)
    perm = lcg(9, len(y)).argsort(kind="stable")
    c = CFS().fit(X[perm], y[perm])
    np.testing.assert_array_equal(a.get_support(), c.get_support())
    assert a.merit_ == c.merit_


def test_wide_subsets_summed_incrementally_agree_with_weka_order(monkeypatch):
    X, y = wide_table()
    su = SymmetricUncertainty(X, y)
    full = tuple(range(X.shape[1]))
    node = tuple(range(0, 66))
    fast = [su.child_merits(full, False)[2], su.child_merits(node, True)[2], su.merit(full)]
    monkeypatch.setattr(su_module, "_EXACT_ORDER_MAX", 10_000)
    exact = [su.child_merits(full, False)[2], su.child_merits(node, True)[2], su.merit(full)]
    for a, b in zip(fast, exact, strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-12)


def test_string_actions_give_the_same_subset():
    X, y = weka_table(7)
    names = np.array(["up", "down", "wait"])[y]
    np.testing.assert_array_equal(CFS().fit(X, names).get_support(), CFS().fit(X, y).get_support())


# --- voting ---------------------------------------------------------------------------------


def teachers_table(per_teacher: int = 300):
    """Teachers ann, bob, cy act on features 0 and 1 (y = 2 f0 + f1); dee acts on feature 2.

    f2, f3 are noisy copies of f0 (30%, 20% flipped), f4 of f1 (20%), so that they are more
    correlated with the relevant features than with the actions.
    """
    r = lcg(13, 4 * per_teacher * 6).reshape(4 * per_teacher, 6)
    X = r[:, :5] % 2
    X[:, 2] = X[:, 0] ^ (r[:, 2] % 100 < 30)
    X[:, 3] = X[:, 0] ^ (r[:, 3] % 100 < 20)
    X[:, 4] = X[:, 1] ^ (r[:, 4] % 100 < 20)
    groups = np.repeat(np.array(["ann", "bob", "cy", "dee"]), per_teacher)
    y = 2 * X[:, 0] + X[:, 1]
    dee = groups == "dee"
    y[dee] = X[dee, 2] ^ (r[dee, 5] % 100 < 5)
    return X, y, groups


def test_voting_keeps_features_most_teachers_use():
    X, y, groups = teachers_table()
    sel = CFSVoting().fit(X, y, groups=groups)
    assert np.flatnonzero(sel.get_support()).tolist() == [0, 1]
    trace = sel.trace_
    assert trace["voting"] is True and trace["n_teachers"] == 4 and trace["required_votes"] == 2
    assert [t["teacher"] for t in trace["teachers"]] == ["ann", "bob", "cy", "dee"]
    assert [t["subset"] for t in trace["teachers"][:3]] == [[0, 1]] * 3
    assert 2 in trace["teachers"][3]["subset"]
    assert trace["votes"][0] == 3 and trace["votes"][1] == 3 and trace["votes"][2] == 1
    assert sel.merit_ == pytest.approx(SymmetricUncertainty(X, y).merit([0, 1]))
    json.dumps(trace)
    # a teacher's own run is plain CFS on that teacher's samples
    dee = groups == "dee"
    assert trace["teachers"][3]["subset"] == CFS().fit(X[dee], y[dee]).trace_["subset"]


def test_voting_threshold_counts_at_least_the_fraction():
    X, y, groups = teachers_table()
    # a feature chosen by 1 of 4 teachers passes a threshold of 0.25 but not 0.26
    low = CFSVoting(threshold=0.25).fit(X, y, groups=groups)
    assert low.get_support()[2] and low.trace_["required_votes"] == 1
    assert not CFSVoting(threshold=0.26).fit(X, y, groups=groups).get_support()[2]
    assert CFSVoting(threshold=1.0).fit(X, y, groups=groups).trace_["required_votes"] == 4


@pytest.mark.parametrize("groups", [None, "one"])
def test_voting_without_teachers_is_plain_cfs(groups):
    X, y = relevant_table()
    g = None if groups is None else np.full(len(y), "solo")
    sel = CFSVoting().fit(X, y, groups=g)
    plain = CFS().fit(X, y)
    np.testing.assert_array_equal(sel.get_support(), plain.get_support())
    assert sel.trace_["voting"] is False and "plain CFS" in sel.trace_["reason"]


def test_groups_length_mismatch_is_a_clear_error():
    X, y, groups = teachers_table()
    with pytest.raises(ValueError, match="groups must have one entry per sample"):
        CFSVoting().fit(X, y, groups=groups[:-1])


# --- parameters and registry ---------------------------------------------------------------


@pytest.mark.parametrize(
    ("params", "message"),
    [
        ({"max_stale": 0}, "max_stale must be a positive integer"),
        ({"direction": "sideways"}, "direction must be one of"),
        ({"threshold": 0.0}, "threshold must be a fraction"),
        ({"threshold": 1.5}, "threshold must be a fraction"),
    ],
)
def test_bad_parameters_are_named(params, message):
    X, y, groups = teachers_table(50)
    with pytest.raises(ValueError, match=message):
        CFSVoting(**params).fit(X, y, groups=groups)


def test_registered_and_parameters_stored_unchanged():
    reset_plugins()
    sel = get_selector("cfs-voting", threshold=0.75, max_stale=3)
    assert isinstance(sel, CFSVoting)
    assert sel.get_params() == {
        "threshold": 0.75,
        "max_stale": 3,
        "locally_predictive": True,
        "direction": "forward",
    }
    assert CFS().get_params() == {
        "max_stale": 5,
        "locally_predictive": True,
        "direction": "forward",
    }
    assert isinstance(get_selector("cfs"), CFS)
