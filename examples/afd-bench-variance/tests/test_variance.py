"""The variance selector passes afd_bench's selector contract and does what it says."""

import numpy as np
import pytest
from afd_bench.testing import check_selector

from afd_bench_variance import SpreadSelector, VarianceSelector, normalised_entropy


def test_contract():
    check_selector(VarianceSelector)


def test_spread_meets_the_contract_with_scikit_learns_plain_fit():
    check_selector(SpreadSelector)


def test_normalised_entropy_known_values():
    X = np.array([[0, 0, 0], [0, 1, 1], [0, 2, 0], [0, 3, 0]])
    # constant; four equally frequent values; a 3:1 split, H = 0.811 bits
    assert normalised_entropy(X) == pytest.approx([0.0, 1.0, 0.8112781], abs=1e-6)


def test_keeps_varying_features_and_ignores_actions():
    rng = np.random.default_rng(0)
    n = 1000
    rare = (rng.random(n) < 0.01).astype(int)  # rarer value in 1% of samples: H ~ 0.08
    common = (rng.random(n) < 0.2).astype(int)  # 20%: H ~ 0.72
    X = np.column_stack([np.zeros(n, int), rng.integers(5, size=n), rare, common])
    y1, y2 = rng.integers(2, size=n), np.zeros(n, int)
    sel = VarianceSelector().fit(X, y1)
    assert sel.get_support().tolist() == [False, True, False, True]
    assert VarianceSelector().fit(X, y2).get_support().tolist() == sel.get_support().tolist()
    assert sel.trace_["kept"] == [1, 3]
    assert VarianceSelector(threshold=0.05).fit(X, y1).get_support().tolist() == [
        False,
        True,
        True,
        True,
    ]


def test_keeps_the_most_variable_feature_when_none_pass():
    X = np.array([[0, 0]] * 99 + [[0, 1]])
    assert VarianceSelector().fit(X, np.zeros(100)).get_support().tolist() == [False, True]


@pytest.mark.parametrize("bad", [-0.1, 1.0, "high", True])
def test_bad_threshold_is_a_clear_error(bad):
    with pytest.raises(ValueError, match="threshold must be a number in"):
        VarianceSelector(threshold=bad).fit(np.array([[0], [1]]), np.array([0, 1]))


def test_spread_keeps_features_with_enough_distinct_values():
    X = np.array([[0, 1, 2], [0, 2, 2], [0, 3, 5], [0, 1, 5]])
    y = np.array([0, 1, 0, 1])
    assert SpreadSelector().fit(X, y).get_support().tolist() == [False, True, True]
    assert SpreadSelector(min_values=3).fit(X, y).get_support().tolist() == [False, True, False]
    with pytest.raises(ValueError, match="min_values must be an integer >= 1"):
        SpreadSelector(min_values=0).fit(X, y)
