"""``C45Classifier``: C4.5 release 8 on nominal features."""

from __future__ import annotations

import math
import pickle

import numpy as np
import pytest
from sklearn.utils.estimator_checks import parametrize_with_checks

from afd_bench.trees import C45Classifier, add_errors, split_scores

# Quinlan's play-tennis data (C4.5, ch. 1), nominal codes in the order of VALUES
VALUES = {
    "outlook": ("sunny", "overcast", "rain"),
    "temperature": ("hot", "mild", "cool"),
    "humidity": ("high", "normal"),
    "windy": ("false", "true"),
}
TENNIS = """
sunny hot high false no / sunny hot high true no / overcast hot high false yes /
rain mild high false yes / rain cool normal false yes / rain cool normal true no /
overcast cool normal true yes / sunny mild high false no / sunny cool normal false yes /
rain mild normal false yes / sunny mild normal true yes / overcast mild high true yes /
overcast hot normal false yes / rain mild high true no
"""


def tennis():
    rows = [r.split() for r in TENNIS.replace("\n", " ").split("/")]
    X = np.array([[VALUES[f].index(r[j]) for j, f in enumerate(VALUES)] for r in rows])
    y = np.array([r[4] for r in rows])
    return X, y


def h(*counts):
    """Entropy in bits of a class distribution."""
    n = sum(counts)
    return -sum(c / n * math.log2(c / n) for c in counts if c)


def test_play_tennis_gives_quinlans_tree():
    X, y = tennis()
    tree = C45Classifier().fit(X, y)
    assert tree.export_text(list(VALUES)) == "\n".join(
        [
            "outlook = 0",
            "|   humidity = 0: no (3)",
            "|   humidity = 1: yes (2)",
            "outlook = 1: yes (4)",
            "outlook = 2",
            "|   windy = 0: yes (3)",
            "|   windy = 1: no (2)",
        ]
    )
    assert tree.feature_[0] == 0 and tree.get_depth() == 2 and tree.get_n_leaves() == 5
    assert tree.used_features().tolist() == [0, 2, 3]
    assert (tree.predict(X) == y).all()
    assert [tree.predict_one(r) for r in X] == y.tolist()


def test_gain_and_gain_ratio_by_hand():
    X, y = tennis()
    s = split_scores(X, (y == "yes").astype(int))
    base = h(9, 5)
    gain_outlook = base - (5 * h(2, 3) + 4 * h(4, 0) + 5 * h(3, 2)) / 14
    gain_humidity = base - (7 * h(3, 4) + 7 * h(6, 1)) / 14
    assert s["gain"][0] == pytest.approx(gain_outlook) and gain_outlook == pytest.approx(
        0.2467, abs=1e-4
    )
    assert s["gain"][2] == pytest.approx(gain_humidity)
    assert s["split_info"][0] == pytest.approx(h(5, 4, 5))
    assert s["split_info"][2] == pytest.approx(1.0)
    assert s["gain_ratio"][0] == pytest.approx(gain_outlook / h(5, 4, 5))
    assert s["valid"].all()


def test_quinlans_rule_needs_at_least_average_gain():
    # feature 0 isolates two cases of class 1: the higher gain ratio, but a gain below the
    # average; feature 1 (three values) has more gain and a lower ratio.  Gain ratio alone
    # would split on feature 0; C4.5 splits on feature 1.
    A = [1, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0]
    B = [0, 0, 0, 1, 1, 1, 1, 1, 2, 2, 2, 2]
    y = np.array([1, 1, 1, 0, 1, 0, 0, 1, 0, 0, 1, 1])
    X = np.column_stack([A, B])
    s = split_scores(X, y)
    assert s["gain_ratio"][0] > s["gain_ratio"][1]
    assert s["gain"][0] < s["gain"].mean() <= s["gain"][1]
    gain_a = h(7, 5) - 10 * h(5, 5) / 12
    gain_b = h(7, 5) - (3 * h(3, 0) + 5 * h(2, 3) + 4 * h(2, 2)) / 12
    assert s["gain"][1] == pytest.approx(gain_b)
    assert s["gain"][0] == pytest.approx(gain_a)
    assert s["gain_ratio"][0] == pytest.approx(gain_a / h(2, 10))
    tree = C45Classifier(confidence=None).fit(X, y)
    assert tree.feature_[0] == 1


def test_a_split_needs_two_branches_with_min_samples_leaf_cases():
    # feature 0 separates one odd case only: no branch pair of two; feature 1 is pure noise
    X = np.array([[1, 0], [0, 0], [0, 1], [0, 0], [0, 1], [0, 0]])
    y = np.array([1, 0, 0, 0, 0, 0])
    assert not split_scores(X, y)["valid"][0]
    assert C45Classifier(confidence=None).fit(X, y).get_n_leaves() == 1
    assert C45Classifier(confidence=None, min_samples_leaf=1).fit(X, y).feature_[0] == 0


@pytest.mark.parametrize("variant", ["c4.5", "j48"])
def test_add_errors_matches_quinlans_book(variant):
    # C4.5, section 4.2: U_25%(0, 6) = 0.206, U_25%(0, 9) = 0.143, U_25%(0, 1) = 0.750,
    # U_25%(1, 16) = 0.157 (as error rates; AddErrs returns the extra errors)
    for n, rate in ((6, 0.206), (9, 0.143), (1, 0.750)):
        assert add_errors(n, 0, 0.25, variant) / n == pytest.approx(rate, abs=5e-4)
    if variant == "c4.5":  # the book's interpolated deviate (0.69 for 25%)
        assert (1 + add_errors(16, 1, 0.25, variant)) / 16 == pytest.approx(0.157, abs=5e-4)
    else:  # WEKA's exact deviate, 0.674: z = 0.6745 gives 0.1547
        assert (1 + add_errors(16, 1, 0.25, variant)) / 16 == pytest.approx(0.1547, abs=5e-4)
    # within half an error of N: C4.5 0.67 (N - e), J48 N - e
    assert add_errors(10, 9.6, 0.25, variant) == pytest.approx(
        (0.67 if variant == "c4.5" else 1.0) * 0.4
    )


@pytest.mark.parametrize("variant", ["c4.5", "j48"])
def test_pruning_replaces_quinlans_example_subtree_by_a_leaf(variant):
    # the book's example: a split into 6 + 9 + 1 cases with no training error (the single
    # case is the odd class) is estimated at 3.273 errors, a leaf at 16 x 0.157 = 2.512
    X = np.array([[0]] * 6 + [[1]] * 9 + [[2]])
    y = np.array([0] * 15 + [1])
    unpruned = C45Classifier(confidence=None, variant=variant).fit(X, y)
    assert unpruned.feature_[0] == 0 and unpruned.get_n_leaves() == 3
    pruned = C45Classifier(variant=variant).fit(X, y)
    assert pruned.get_n_leaves() == 1 and (pruned.predict(X) == 0).all()
    # even at confidence 0.5 (milder estimates: leaf 1.76, subtree 1.82) the leaf wins
    assert C45Classifier(confidence=0.5, variant=variant).fit(X, y).get_n_leaves() == 1
    tree_err = sum(n * (0 + add_errors(n, 0)) / n for n in (6, 9, 1))
    assert tree_err == pytest.approx(3.273, abs=2e-3)


def test_pruning_removes_noise_splits_and_keeps_the_signal():
    rng = np.random.default_rng(0)
    X = rng.integers(0, 3, size=(300, 6))
    y = np.where(X[:, 2] == 0, 0, 1)
    flip = rng.random(300) < 0.1
    y[flip] = 1 - y[flip]
    unpruned = C45Classifier(confidence=None).fit(X, y)
    pruned = C45Classifier().fit(X, y)
    assert len(unpruned.used_features()) > 1
    assert pruned.used_features().tolist() == [2]
    assert pruned.get_n_leaves() < unpruned.get_n_leaves()


def weka_table(seed, n=800, f=10, v=4):
    rng = np.random.default_rng(seed)
    X = rng.integers(0, v, size=(n, f))
    y = (X[:, 0] * 2 + X[:, 1] + (X[:, 2] > 1)) % 4
    flip = rng.random(n) < 0.25
    y[flip] = rng.integers(4, size=int(flip.sum()))
    return X, y


@pytest.mark.parametrize(
    "seed, raising, j48, c45",
    [
        (3, True, (220, 293), (211, 281)),
        (3, False, (280, 373), (271, 361)),
        (0, True, (247, 329), None),
    ],
)
def test_tree_sizes_equal_wekas_j48(seed, raising, j48, c45):
    """(leaves, nodes) recorded from WEKA 3.6.14's ``J48 -C 0.25 -M 2`` (``-S``: no raising)."""
    X, y = weka_table(seed)
    tree = C45Classifier(subtree_raising=raising).fit(X, y)
    assert (tree.get_n_leaves(), len(tree.feature_)) == j48
    if c45 is not None:  # Quinlan's error estimate prunes a little more on this table
        other = C45Classifier(subtree_raising=raising, variant="c4.5").fit(X, y)
        assert (other.get_n_leaves(), len(other.feature_)) == c45


def test_deterministic_and_ties_go_to_the_first_feature():
    X, y = tennis()
    doubled = np.hstack([X, X])  # every feature twice: the copies tie exactly
    a = C45Classifier().fit(doubled, y)
    b = C45Classifier().fit(doubled, y)
    assert a.used_features().max() < X.shape[1]
    for attr in ("feature_", "children_", "first_child_", "value_", "class_"):
        np.testing.assert_array_equal(getattr(a, attr), getattr(b, attr))
    # a tie between classes goes to the first (sorted) label
    assert C45Classifier().fit([[0], [0]], ["b", "a"]).predict([[0]])[0] == "a"


def test_unseen_values_take_the_nodes_majority_class():
    X, y = tennis()
    tree = C45Classifier().fit(X, y)
    # outlook 7 never occurred: the root's majority ("yes", 9 of 14)
    assert tree.predict([[7, 0, 0, 0]])[0] == "yes" == tree.predict_one([7, 0, 0, 0])
    # sunny, then a humidity value never seen: the sunny node's majority ("no", 3 of 5)
    assert tree.predict([[0, 0, 5, 0]])[0] == "no" == tree.predict_one([0, 0, 5, 0])
    np.testing.assert_allclose(tree.predict_proba([[0, 0, 5, 0]]), [[3 / 5, 2 / 5]])


def test_empty_branch_predicts_the_parents_majority():
    # value 1 of feature 0 never occurs while value 2 does: the branch for 1 is empty
    X = np.array([[0, 0]] * 3 + [[2, 1]] * 3 + [[0, 1]])
    y = np.array([0, 0, 0, 1, 1, 1, 0])
    tree = C45Classifier(confidence=None).fit(X, y)
    assert tree.feature_[0] == 0 and tree.n_branches_[0] == 3
    empty = tree.children_[tree.first_child_[0] + 1]
    assert tree.n_node_samples_[empty] == 0
    assert tree.predict([[1, 0]])[0] == 0 == tree.predict_one([1, 0])


def test_arbitrary_values_are_ranked_and_predict_one_matches_predict():
    rng = np.random.default_rng(1)
    X = rng.integers(0, 4, size=(400, 5))
    y = (X[:, 0] + X[:, 3]) % 3
    Xf = X.astype(float) * 2.5 - 3  # floats, negatives: categories by rank
    t_int, t_float = C45Classifier().fit(X, y), C45Classifier().fit(Xf, y)
    np.testing.assert_array_equal(t_int.feature_, t_float.feature_)
    np.testing.assert_array_equal(t_int.predict(X), t_float.predict(Xf))
    assert [t_float.predict_one(r) for r in Xf] == t_float.predict(Xf).tolist()
    assert [t_int.predict_one(r) for r in X] == t_int.predict(X).tolist()
    assert t_int.score(X, y) > 0.9
    clone = pickle.loads(pickle.dumps(t_int))
    assert clone.predict_one(X[0]) == t_int.predict_one(X[0])


def test_max_depth_and_parameter_errors():
    X, y = tennis()
    assert C45Classifier(max_depth=0).fit(X, y).get_n_leaves() == 1
    assert C45Classifier(max_depth=1, confidence=None).fit(X, y).get_depth() == 1
    # pruned, the one-level tree (4 training errors, estimated 7.65) loses to a leaf (6.80)
    assert C45Classifier(max_depth=1).fit(X, y).get_depth() == 0
    with pytest.raises(ValueError, match="confidence must lie in"):
        C45Classifier(confidence=0.9).fit(X, y)
    with pytest.raises(ValueError, match="min_samples_leaf must be"):
        C45Classifier(min_samples_leaf=0).fit(X, y)
    with pytest.raises(ValueError, match="max_depth must be"):
        C45Classifier(max_depth=-1).fit(X, y)
    with pytest.raises(ValueError, match="variant must be one of j48, c4.5"):
        C45Classifier(variant="id3").fit(X, y)


def test_subtree_raising_is_optional_and_both_variants_fit():
    rng = np.random.default_rng(2)
    X = rng.integers(0, 3, size=(500, 8))
    y = np.where((X[:, 1] == 0) & (X[:, 4] > 0), 0, np.where(X[:, 6] == 2, 1, 2))
    flip = rng.random(500) < 0.15
    y[flip] = rng.integers(3, size=int(flip.sum()))
    raised = C45Classifier().fit(X, y)
    plain = C45Classifier(subtree_raising=False).fit(X, y)
    for tree in (raised, plain):
        assert set(tree.used_features().tolist()) >= {1, 4, 6}
        assert tree.score(X, y) > 0.8


EXPECTED_FAILED = {
    "check_classifiers_train": (
        "C4.5 here treats every feature as nominal: on the check's continuous data every "
        "distinct value is its own category, no branch reaches min_samples_leaf cases and "
        "the tree stays a leaf"
    ),
}


@parametrize_with_checks([C45Classifier()], expected_failed_checks=lambda est: EXPECTED_FAILED)
def test_sklearn_estimator_checks(estimator, check):
    check(estimator)
