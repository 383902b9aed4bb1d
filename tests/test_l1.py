"""``l1`` and its solver on problems whose answer is known, against scikit-learn's saga."""

import warnings

import numpy as np
import pytest
import scipy.sparse as sp
from selection_problems import two_feature_problem
from sklearn.exceptions import ConvergenceWarning
from sklearn.linear_model import LogisticRegression
from sklearn.preprocessing import OneHotEncoder

from afd_bench.selectors.l1 import L1Selector
from afd_bench.selectors.sparse_logistic import Design, fit_l1_multinomial, objective


def softmax_problem(seed=0, n=400):
    """Three classes whose logits depend on a few one-hot columns of six 3-valued features."""
    rng = np.random.default_rng(seed)
    X = rng.integers(0, 3, (n, 6))
    logits = np.stack(
        [1.5 * (X[:, 0] == 1), 1.2 * (X[:, 1] == 2) - 0.8 * (X[:, 0] == 0), 0.5 * (X[:, 2] > 0)],
        axis=1,
    )
    prob = np.exp(logits)
    prob /= prob.sum(axis=1, keepdims=True)
    y = (rng.random(n)[:, None] > np.cumsum(prob, axis=1)).sum(axis=1)
    return OneHotEncoder().fit_transform(X).tocsr(), y


def selected(sel):
    return set(np.flatnonzero(sel.get_support()).tolist())


@pytest.mark.parametrize("seed", [0, 1])
def test_l1_finds_relevant_and_chooses_c(seed):
    X, y, ep = two_feature_problem(seed, copy=False)
    sel = L1Selector(random_state=0).fit(X, y, episodes=ep)
    assert selected(sel) == {0, 1}
    path = sel.trace_["path"]
    assert path[0]["n_kept"] <= path[-1]["n_kept"]  # weaker penalty keeps at least as many
    assert sel.C_ in [e["C"] for e in path]
    assert sel.coef_.shape == (4, 8 * 4) and sel.intercept_.shape == (4,)


@pytest.mark.parametrize("seed", [0, 1])
def test_l1_keeps_a_relevant_feature_and_its_copy_only(seed):
    # An exact copy ties with its original under the L1 penalty, so l1 may keep both; it must
    # keep x1, at least one of x0 / x5, and nothing irrelevant.
    X, y, ep = two_feature_problem(seed, copy=True)
    chosen = selected(L1Selector().fit(X, y, episodes=ep))
    assert 1 in chosen and chosen & {0, 5} and chosen <= {0, 1, 5}, chosen


def probabilities(Z, coef, intercept):
    scores = np.asarray(Z @ coef) + intercept
    e = np.exp(scores - scores.max(axis=1, keepdims=True))
    return e / e.sum(axis=1, keepdims=True)


def kept_features(coef, n_values=3):
    """Features (of ``softmax_problem``'s one-hot design) with a non-zero coefficient."""
    return set(np.flatnonzero(np.abs(coef).max(axis=1) > 0) // n_values)


@pytest.mark.parametrize("C", [0.1, 0.3, 1.0])
def test_solver_matches_sklearn_saga(C):
    # The optimum's probabilities are unique, its coefficients need not be: shifting all
    # values of a feature (or all classes of a column) changes no prediction, only the
    # penalty, which can tie.  So compare objective, probabilities and kept features.
    Z, y = softmax_problem()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        ref = LogisticRegression(
            C=C, l1_ratio=1.0, solver="saga", tol=1e-10, max_iter=20000, random_state=0
        ).fit(Z, y)
    data = Design(Z, y, 3)
    sol = fit_l1_multinomial(data, C, tol=1e-6)
    ours = objective(data, C, sol.coef, sol.intercept)
    theirs = objective(data, C, ref.coef_.T, ref.intercept_)
    assert ours == pytest.approx(theirs, rel=1e-7)
    assert 0 < np.count_nonzero(sol.coef) < sol.coef.size
    assert kept_features(sol.coef) == kept_features(ref.coef_.T)
    np.testing.assert_allclose(
        probabilities(Z, sol.coef, sol.intercept), ref.predict_proba(Z), atol=1e-4
    )


def test_solver_warm_start_and_weights_agree():
    Z, y = softmax_problem(seed=1)
    data = Design(Z, y, 3)
    cold = fit_l1_multinomial(data, 0.3, tol=1e-6)
    start = fit_l1_multinomial(data, 0.05, tol=1e-6)
    warm = fit_l1_multinomial(data, 0.3, start.coef, start.intercept, tol=1e-6)
    assert objective(data, 0.3, warm.coef, warm.intercept) == pytest.approx(
        objective(data, 0.3, cold.coef, cold.intercept), rel=1e-8
    )
    np.testing.assert_allclose(
        probabilities(Z, warm.coef, warm.intercept),
        probabilities(Z, cold.coef, cold.intercept),
        atol=1e-5,
    )
    # each row twice == each row once with weight 2 (the penalty then weighs half as much)
    twice = fit_l1_multinomial(
        Design(sp.vstack([Z, Z]).tocsr(), np.concatenate([y, y]), 3), 0.3, tol=1e-6
    )
    weighted = fit_l1_multinomial(
        Design(Z, y, 3, sample_weight=np.full(len(y), 2.0)), 0.3, tol=1e-6
    )
    np.testing.assert_allclose(
        probabilities(Z, twice.coef, twice.intercept),
        probabilities(Z, weighted.coef, weighted.intercept),
        atol=1e-5,
    )
    assert (
        np.abs(
            probabilities(Z, twice.coef, twice.intercept)
            - probabilities(Z, cold.coef, cold.intercept)
        ).max()
        > 1e-3
    )


def test_l1_is_deterministic():
    X, y, ep = two_feature_problem(3, n=1600, copy=False)
    a = L1Selector().fit(X, y, episodes=ep)
    b = L1Selector().fit(X, y, episodes=ep)
    assert a.trace_ == b.trace_
    np.testing.assert_array_equal(a.coef_, b.coef_)
    np.testing.assert_array_equal(a.intercept_, b.intercept_)


def test_one_action_keeps_one_feature():
    X, _, ep = two_feature_problem(0)
    sel = L1Selector().fit(X, np.zeros(len(X), dtype=int), episodes=ep)
    assert sel.get_support().sum() == 1
    assert "one action" in sel.trace_["reason"]


def test_action_missing_from_a_training_fold():
    # a rare action seen in one episode only: the fold that tests that episode trains without
    # it (and fits the other actions only, as scikit-learn does)
    X, y, ep = two_feature_problem(0, n=1600, copy=False)
    y = y.copy()
    y[ep == 7] = 9
    sel = L1Selector().fit(X, y, episodes=ep)
    assert {0, 1} <= selected(sel)
    assert sel.coef_.shape[0] == 5


def test_errors_name_the_parameter():
    X, y, ep = two_feature_problem(0, n=400)
    with pytest.raises(ValueError, match="solver_tol must be strictly positive"):
        L1Selector(solver_tol=0).fit(X, y, episodes=ep)
    Z, yy = softmax_problem()
    with pytest.raises(ValueError, match="C must be strictly positive"):
        fit_l1_multinomial(Design(Z, yy, 3), 0.0)
    with pytest.raises(ValueError, match="every class must occur"):
        Design(Z, yy, 4)
    with pytest.raises(ValueError, match="coef_init must have shape"):
        fit_l1_multinomial(Design(Z, yy, 3), 1.0, np.zeros((2, 3)), np.zeros(3))


def test_pong_keeps_the_ball_and_paddle_features():
    from afd_bench.experiment import RunSpec, resolve_demos
    from afd_bench.plugins import build

    env = build("domain", "pong", {})
    d = resolve_demos(
        RunSpec(
            domain="pong", selector="all", solver="teacher", demos="all", demo_episodes=23, seed=0
        ),
        env,
    )
    sel = build("selector", "l1", {}).fit(d.X, d.y, groups=d.teachers, episodes=d.episode_ids)
    kept = {d.feature_names[i] for i in np.flatnonzero(sel.get_support())}
    assert set(env.key_features) <= kept, kept
