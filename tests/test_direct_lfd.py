"""The direct-lfd solver: an entropy decision tree on all demonstrated features, played as is."""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.tree import DecisionTreeClassifier

from afd_bench.errors import AfdBenchError
from afd_bench.plugins import load_plugins
from afd_bench.solvers.direct_lfd import DirectLfD, TreePolicy
from afd_bench.testing import CorridorMDP, corridor_task


def test_registered_with_its_contract_flags():
    cls = load_plugins().solvers.get("direct-lfd")
    assert cls is DirectLfD
    assert cls.uses_features is False and cls.needs_demos is True


def test_imitates_the_teachers_and_learns_nothing_from_reward():
    task = corridor_task(features=None)
    result = DirectLfD().learn(task)
    assert result.episodes == 0 and result.steps == 0
    assert len(result.curve) == 1
    point = result.curve[0]
    assert point.episodes == 0 and point.steps == 0
    # both teachers mostly walk right, so the tree walks right everywhere: the optimum
    assert point.metric == CorridorMDP.max_return
    assert result.policy_size == point.policy_size >= 1
    assert 0.5 < result.info["train_accuracy"] <= 1.0
    assert result.converged_episode is None


def test_fast_act_agrees_with_predict():
    rng = np.random.default_rng(0)
    X = rng.integers(0, 5, size=(3000, 8))
    y = (X[:, 1] * 3 + X[:, 4] + rng.integers(0, 3, 3000)) % 4
    model = DecisionTreeClassifier(criterion="entropy", random_state=0).fit(X, y)
    policy = TreePolicy(model, np.arange(8))
    probe = rng.integers(0, 6, size=(500, 8))  # includes a value never seen in training
    assert [policy.act(o) for o in probe] == model.predict(probe).tolist()
    assert policy.n_leaves == model.get_n_leaves()


def test_columns_follow_feature_names():
    """Demonstration columns in another order than the observation still map correctly."""
    rng = np.random.default_rng(1)
    X = rng.integers(0, 3, size=(400, 2))
    y = X[:, 0]
    model = DecisionTreeClassifier(criterion="entropy").fit(X, y)
    swapped = TreePolicy(model, np.array([1, 0]))  # tree column 0 is observation column 1
    assert swapped.act(np.array([0, 2])) == 2 and swapped.act(np.array([2, 1])) == 1


def test_seeded_from_the_task_and_reproducible():
    a = DirectLfD().learn(corridor_task(features=None, seed=3))
    b = DirectLfD().learn(corridor_task(features=None, seed=3))
    assert a.info["random_state"] == b.info["random_state"]
    assert DirectLfD(random_state=5).learn(corridor_task(features=None)).info["random_state"] == 5
    assert a.curve[0].metric == b.curve[0].metric


def test_parameters_reach_the_tree():
    shallow = DirectLfD(max_depth=1, min_samples_leaf=5).learn(corridor_task(features=None))
    assert shallow.policy_size <= 2
    assert DirectLfD(max_depth=1).get_params() == {
        "tree": "cart",
        "min_samples_leaf": None,
        "max_depth": 1,
        "random_state": None,
    }
    c45 = DirectLfD(tree="c45", max_depth=1).learn(corridor_task(features=None))
    assert c45.policy_size <= 5 and c45.info["tree"] == "c45"


def test_needs_demonstrations():
    task = corridor_task(features=None)
    task.demos = None
    with pytest.raises(AfdBenchError, match="needs demonstrations"):
        DirectLfD().learn(task)


def test_bad_tree():
    with pytest.raises(AfdBenchError, match="tree must be"):
        DirectLfD(tree="id3").learn(corridor_task(features=None))
