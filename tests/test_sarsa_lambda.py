"""The ``sarsa-lambda`` solver: tabular Sarsa(lambda) with eligibility traces."""

from __future__ import annotations

import numpy as np
import pytest

from afd_bench.domains.base import Domain
from afd_bench.domains.pong import Pong
from afd_bench.evaluation import evaluate
from afd_bench.plugins import get_solver
from afd_bench.solvers.base import Budget, EvalSettings, Task
from afd_bench.solvers.sarsa_lambda import SarsaLambda, _Traces
from afd_bench.testing import check_solver


class TwoStep(Domain):
    """A -(right: +1)-> B -(any: +2)-> end, or A -(left: 0)-> end; gamma 0.5.

    Q(A, right) = 2, Q(A, left) = 0, Q(B, .) = 2 (terminal targets are the reward alone).
    """

    name = "test-two-step"
    max_return = 3.0  # the metric is the undiscounted return, 1 + 2
    feature_names = ("where",)
    cardinalities = (2,)
    action_names = ("left", "right")
    gamma = 0.5
    max_steps = 10

    def __init__(self):
        self._init_spaces()
        self._s = 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self._s = 0
        return np.array([0], dtype=np.int64), {}

    def step(self, action):
        if self._s == 1:
            return np.array([1], dtype=np.int64), 2.0, True, False, {}
        if int(action) == 1:
            self._s = 1
            return np.array([1], dtype=np.int64), 1.0, False, False, {}
        return np.array([0], dtype=np.int64), 0.0, True, False, {}


class Treadmill(Domain):
    """One state, one action, +1 per step, gamma 0.5, never terminal, cut after 3 steps.

    The time limit is not part of the state, so the state's value is 1 / (1 - 0.5) = 2; a
    solver that treated the cut as terminal would settle at 1.5 instead.
    """

    name = "test-treadmill"
    max_return = None
    feature_names = ("here",)
    cardinalities = (1,)
    action_names = ("walk",)
    gamma = 0.5
    max_steps = 3

    def __init__(self):
        self._init_spaces()
        self._t = 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self._t = 0
        return np.zeros(1, dtype=np.int64), {}

    def step(self, action):
        self._t += 1
        return np.zeros(1, dtype=np.int64), 1.0, False, self._t >= self.max_steps, {}


def make_task(factory, episodes=200, features=None, seed=0, stop=True, every=10, n_eval=4):
    return Task(domain_factory=factory, features=features, feature_names=(), demos=None,
                budget=Budget(episodes=episodes),
                evaluation=EvalSettings(every=every, episodes=n_eval, stop_on_converge=stop),
                seed=np.random.SeedSequence(seed), eval_seeds=tuple(range(n_eval)))


def test_registered_with_parameters_stored_unchanged():
    solver = get_solver("sarsa-lambda", alpha=0.2, traces="accumulating")
    assert isinstance(solver, SarsaLambda)
    assert solver.get_params() == {
        "alpha": 0.2, "lam": 0.8, "epsilon": 0.01, "epsilon_decay": 1.0, "epsilon_min": 0.0,
        "init": 0.0, "traces": "accumulating", "trace_cutoff": 1e-4}


@pytest.mark.parametrize(("params", "message"), [
    ({"alpha": 0.0}, "alpha must be strictly positive"),
    ({"lam": 1.5}, "lam must lie in"),
    ({"epsilon": -0.1}, "epsilon must lie in"),
    ({"traces": "dutch"}, "traces must be one of replacing, accumulating"),
    ({"trace_cutoff": 0.0}, "trace_cutoff must be strictly positive"),
])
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
    result = SarsaLambda().learn(make_task(Pong, episodes=300, features=(0, 1, 2, 3),
                                           n_eval=10))
    assert result.max_reached_episode is not None
    assert evaluate(Pong(), result.policy, range(500, 520)).mean_return == 60.0


def test_pong_full_space_uses_a_hashed_table():
    result = SarsaLambda().learn(make_task(Pong, episodes=30, stop=False))
    assert result.info["table"] == "hashed"
    assert result.policy_size == result.policy.table.size > 0
