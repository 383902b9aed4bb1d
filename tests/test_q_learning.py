"""The ``q-learning`` solver: one-step Q-learning, epsilon-greedy, any feature subset."""

from __future__ import annotations

import numpy as np
import pytest
from tabular_mdps import TwoStep, make_task, treadmill

from afd_bench.domains.chain import Chain
from afd_bench.evaluation import evaluate
from afd_bench.plugins import get_solver
from afd_bench.solvers.q_learning import QLearning
from afd_bench.testing import check_solver

Treadmill = treadmill(3, 0.5)


def test_registered_with_parameters_stored_unchanged():
    solver = get_solver("q-learning", alpha=0.5, epsilon_decay=0.99)
    assert isinstance(solver, QLearning)
    assert solver.get_params() == {
        "alpha": 0.5,
        "epsilon": 0.1,
        "epsilon_decay": 0.99,
        "epsilon_min": 0.0,
        "init": 0.0,
        "exploring_starts": False,
        "kernel": True,
    }
    with pytest.raises(TypeError):
        QLearning(0.1)  # keyword-only


@pytest.mark.parametrize(
    "params, message",
    [
        ({"alpha": 0.0}, "alpha must lie in"),
        ({"epsilon": 1.5}, "epsilon must lie in"),
        ({"epsilon_decay": -1}, "epsilon_decay must"),
    ],
)
def test_bad_parameters_are_clear_errors(params, message):
    with pytest.raises(ValueError, match=message):
        QLearning(**params).learn(make_task(TwoStep))


@pytest.mark.parametrize(
    "extra", [(), (2**23,), (2**40, 2**40)], ids=["dense", "hashed-exact", "hashed-digest"]
)
def test_termination_does_not_bootstrap(extra):
    # alpha = 1 in a deterministic MDP: every update is the exact Bellman backup
    solver = QLearning(alpha=1.0, epsilon=1.0)
    result = solver.learn(make_task(lambda: TwoStep(extra), episodes=60, stop=False))
    table = result.policy.table
    assert table.abstraction.dense == (not extra)
    a, b = (result.policy.key(np.array([s] + [0] * len(extra))) for s in (0, 1))
    assert table.values(a).tolist() == [0.0, 2.0]
    assert table.values(b).tolist() == [2.0, 2.0]
    assert result.policy_size == 4 and result.info["table"] == ("dense" if not extra else "hashed")
    assert evaluate(TwoStep(extra), result.policy, range(3)).mean_return == 3.0


def test_truncation_bootstraps_from_the_next_state():
    # Q = 1 + 0.5 Q at every step, cut or not: the fixed point is 2; zero at the cut would
    # instead make the values depend on how close the cut was (1, 1.5, 1.75 ...)
    result = QLearning(alpha=0.5).learn(make_task(Treadmill, episodes=100, stop=False))
    assert result.policy.table.q[0, 0] == pytest.approx(2.0, abs=1e-9)
    assert result.steps == 300


def test_learns_the_corridor_contract():
    result = check_solver(QLearning, alpha=0.5, epsilon=0.2)
    assert result.curve[-1].policy_size == result.policy_size > 0


def test_exploring_starts_and_epsilon_decay():
    result = check_solver(
        QLearning,
        alpha=0.5,
        epsilon=0.5,
        epsilon_decay=0.99,
        epsilon_min=0.05,
        exploring_starts=True,
    )
    assert result.max_reached_episode is not None


def test_reaches_the_optimum_of_the_chain_on_the_full_markov_state():
    env = Chain()
    for seed in range(3):
        result = QLearning().learn(make_task(Chain, episodes=1000, seed=seed, n_eval=3))
        assert result.max_reached_episode is not None
        assert evaluate(env, result.policy, range(5)).mean_return == env.max_return == 10.0
        assert env.is_optimal(result.policy)
        # a dense table over F1 x F2 x F3 (12 combinations, 10 reachable)
        assert result.info["abstract_states"] == 12 and result.policy_size <= 20
