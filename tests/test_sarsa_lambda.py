"""The ``sarsa-lambda`` solver: tabular Sarsa(lambda) with eligibility traces."""

from __future__ import annotations

import numpy as np
import pytest
from tabular_mdps import TwoStep, make_task, treadmill

from afd_bench.domains.pong import Pong
from afd_bench.evaluation import evaluate
from afd_bench.plugins import get_solver
from afd_bench.solvers.sarsa_lambda import SarsaLambda, _Traces
from afd_bench.testing import check_solver

Treadmill = treadmill(3, 0.5)


def test_registered_with_parameters_stored_unchanged():
    solver = get_solver("sarsa-lambda", alpha=0.2, traces="accumulating")
    assert isinstance(solver, SarsaLambda)
    assert solver.get_params() == {
        "alpha": 0.2,
        "lam": 0.8,
        "epsilon": 0.01,
        "epsilon_decay": 1.0,
        "epsilon_min": 0.0,
        "init": 0.0,
        "traces": "accumulating",
        "trace_cutoff": 1e-4,
        "kernel": True,
    }


@pytest.mark.parametrize(
    ("params", "message"),
    [
        ({"alpha": 0.0}, "alpha must be strictly positive"),
        ({"lam": 1.5}, "lam must lie in"),
        ({"epsilon": -0.1}, "epsilon must lie in"),
        ({"traces": "dutch"}, "traces must be one of replacing, accumulating"),
        ({"trace_cutoff": 0.0}, "trace_cutoff must be strictly positive"),
    ],
)
def test_bad_parameters_are_clear_errors(params, message):
    with pytest.raises(ValueError, match=message):
        SarsaLambda(**params).learn(make_task(TwoStep))


@pytest.mark.parametrize("traces", ["replacing", "accumulating"])
def test_terminal_targets_are_the_reward_alone(traces):
    solver = SarsaLambda(alpha=0.5, lam=0.5, epsilon=0.5, traces=traces)
    result = solver.learn(make_task(TwoStep, episodes=300, stop=False))
    q = result.policy.table.q
    np.testing.assert_allclose(q, [[0.0, 2.0], [2.0, 2.0]], atol=1e-6)
    assert evaluate(TwoStep(), result.policy, range(3)).mean_return == 3.0


@pytest.mark.parametrize("lam", [0.0, 0.8])
def test_truncation_bootstraps_from_the_next_state(lam):
    solver = SarsaLambda(alpha=0.05, lam=lam, epsilon=0.0)
    result = solver.learn(make_task(Treadmill, episodes=400, stop=False, every=100))
    assert result.policy.table.q[0, 0] == pytest.approx(2.0, abs=0.02)


@pytest.mark.parametrize("traces", ["replacing", "accumulating"])
def test_learns_the_corridor_contract(traces):
    result = check_solver(SarsaLambda, traces=traces)
    assert result.curve[-1].policy_size == result.policy_size > 0


def test_traces_replace_accumulate_and_fade():
    for replacing, expected in ((True, 1.0), (False, 2.0)):
        tr = _Traces(cutoff=0.1, capacity=2)
        tr.visit(3, replacing)
        tr.visit(3, replacing)
        assert tr.m == 1 and tr.e[0] == expected
    tr = _Traces(cutoff=0.1, capacity=2)
    q = np.zeros(10)
    for k in range(5):  # grows past its capacity
        tr.visit(k, True)
        tr.update(q, 1.0, 0.5)
    # pair k got traces 1, 0.5, 0.25, ... since its visit; pair 0's trace of 0.0625 had
    # faded below the cutoff when the arrays were compacted to make room for pair 4
    np.testing.assert_allclose(q[:5], [1.875, 1.875, 1.75, 1.5, 1.0])
    tr._compact()
    assert sorted(tr.pos) == [2, 3, 4]  # traces 0.125, 0.25, 0.5 (0.0625 and less faded)


def test_pong_in_the_key_features_reaches_60():
    result = SarsaLambda().learn(make_task(Pong, episodes=300, features=(0, 1, 2, 3), n_eval=10))
    assert result.max_reached_episode is not None
    assert evaluate(Pong(), result.policy, range(500, 520)).mean_return == 60.0


def test_pong_full_space_uses_a_hashed_table():
    result = SarsaLambda().learn(make_task(Pong, episodes=30, stop=False))
    assert result.info["table"] == "hashed"
    assert result.policy_size == result.policy.table.size > 0
