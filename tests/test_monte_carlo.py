"""The ``mc`` solver: Monte Carlo control with exploring starts (the paper's Algorithm 1)."""

from __future__ import annotations

import numpy as np
import pytest
from tabular_mdps import TwoStep, make_task, treadmill

from afd_bench.abstraction import Abstraction
from afd_bench.domains.pong import Pong
from afd_bench.evaluation import evaluate
from afd_bench.plugins import get_solver
from afd_bench.solvers.monte_carlo import MonteCarlo
from afd_bench.solvers.tabular import GreedyTablePolicy
from afd_bench.testing import check_solver

Treadmill = treadmill(5, 1.0)


def test_registered_with_parameters_stored_unchanged():
    solver = get_solver("mc", epsilon=0.1)
    assert isinstance(solver, MonteCarlo)
    assert solver.get_params() == {
        "exploring_starts": True,
        "epsilon": 0.1,
        "init": 0.0,
        "kernel": True,
    }
    with pytest.raises(TypeError):
        MonteCarlo(0.1)  # keyword-only


def test_bad_epsilon_is_a_clear_error():
    with pytest.raises(ValueError, match="epsilon must lie in"):
        MonteCarlo(epsilon=2.0).learn(make_task(TwoStep))


@pytest.mark.parametrize(
    "extra", [(), (2**23,), (2**40, 2**40)], ids=["dense", "hashed-exact", "hashed-digest"]
)
def test_values_are_first_visit_discounted_averages(extra):
    result = MonteCarlo().learn(make_task(lambda: TwoStep(extra), episodes=100, stop=False))
    table = result.policy.table
    assert table.abstraction.dense == (not extra)
    key = result.policy.key
    a, b = (key(np.array([s] + [0] * len(extra))) for s in (0, 1))
    assert table.values(a).tolist() == [0.0, 2.0]
    assert table.values(b).tolist() == [2.0, 2.0]
    assert result.info["table"] == ("dense" if not extra else "hashed")
    assert evaluate(TwoStep(extra), result.policy, range(3)).mean_return == 3.0


def test_truncated_episodes_average_their_returns_so_far_first_visit_only():
    result = MonteCarlo().learn(make_task(Treadmill, episodes=7, stop=False, every=7))
    table = result.policy.table
    # every-visit would average 5, 4, 3, 2, 1 = 3; the first visit's return is all 5 steps
    assert table.q[0, 0] == 5.0 and table.n[0, 0] == 7
    assert result.steps == 35


def test_learns_the_corridor_contract():
    result = check_solver(MonteCarlo)
    assert result.curve[-1].policy_size == result.policy_size > 0


def test_without_exploring_starts_too():
    result = check_solver(MonteCarlo, exploring_starts=False, epsilon=0.2)
    assert result.max_reached_episode is not None


def test_keys_are_exact_indices_even_for_hashed_tables():
    rng = np.random.default_rng(0)
    for features in (None, (0, 1, 2, 3), (4, 1)):
        ab = Abstraction(Pong.cardinalities, features)
        obs = rng.integers(0, np.asarray(Pong.cardinalities), size=(50, 5))
        keys = [ab.key(o) for o in obs]
        assert keys == ab.keys(obs).tolist()  # the vectorised path agrees
        cols = list(range(5)) if features is None else list(features)
        assert len(set(keys)) == len({tuple(o[cols]) for o in obs})
        assert all(0 <= k < ab.n_states for k in keys)
    assert not Abstraction(Pong.cardinalities).dense  # 6M states: a hashed table, exact keys


def test_pong_in_the_key_features_reaches_60():
    task = make_task(Pong, episodes=500, features=(0, 1, 2, 3), n_eval=10)
    result = MonteCarlo().learn(task)
    assert result.max_reached_episode is not None and result.max_reached_episode <= 300
    assert isinstance(result.policy, GreedyTablePolicy)
    assert evaluate(Pong(), result.policy, range(500, 520)).mean_return == 60.0
    sizes = [p.policy_size for p in result.curve]
    assert sizes == sorted(sizes) and sizes[-1] == result.policy.table.size
