"""The ``chain`` domain (the paper's Fig. 1 idea) and its Markov-break claims."""

from __future__ import annotations

import numpy as np
import pytest

from afd_bench.abstraction import Abstraction
from afd_bench.demos import record_demos
from afd_bench.domains.chain import A1, A2, NEXT, ROW, Chain, D, U
from afd_bench.evaluation import evaluate
from afd_bench.plugins import get_domain
from afd_bench.solvers.base import Budget, EvalSettings, Policy, Task
from afd_bench.solvers.monte_carlo import MonteCarlo
from afd_bench.solvers.q_learning import QLearning
from afd_bench.solvers.teacher import TeacherPolicy
from afd_bench.testing import check_domain


class ByRow(Policy):
    """Plays ``up`` in U states and ``down`` in D states."""

    def __init__(self, up: int, down: int):
        self.up, self.down = up, down

    def act(self, obs):
        return self.up if int(obs[0]) == U else self.down


def test_contract_and_registry():
    summary = check_domain(Chain)
    assert summary["truncation_checked"]
    env = get_domain("chain", gamma=0.8)
    assert isinstance(env, Chain) and env.params() == {"gamma": 0.8, "max_steps": 30}
    assert env.key_features == ("F1",) and env.metric == "return"
    with pytest.raises(ValueError, match="gamma must lie strictly between 0 and 1"):
        Chain(gamma=1.0)


def test_transitions_reward_and_returns():
    env = Chain()
    assert env.max_return == 10.0
    # the optimal loop s0 -a2-> s2 -a1,r-> s3 -a2-> s0 earns every third step: 10 in 30
    assert evaluate(env, ByRow(A1, A2), range(3)).returns == (10.0, 10.0, 10.0)
    # a1 in D: the loop s3 -> s4 -> s1 -> s2 earns every fourth step, 7 in 30
    assert evaluate(env, ByRow(A1, A1), range(3)).mean_return == 7.0
    assert evaluate(env, ByRow(A2, A2), range(3)).mean_return == 0.0
    obs, _ = env.reset(seed=0)
    assert obs.tolist() == [D, 2, 0]
    obs, r, term, trunc, info = env.step(A2)
    assert (obs.tolist(), r, term, trunc, info["state"]) == ([U, 2, 0], 0.0, False, False, "s2")
    obs, r, *_ = env.step(A1)  # the reward flips the lap parity F3
    assert (obs.tolist(), r) == ([D, 0, 1], 1.0)
    assert Chain(max_steps=31).max_return == 10.0 and Chain(max_steps=32).max_return == 11.0


def test_optimal_values_in_closed_form():
    g = 0.7
    v2 = 1 / (1 - g**3)
    expected = [g * v2, g * v2, v2, g * g * v2, g * g * v2]
    np.testing.assert_allclose(Chain(gamma=g).values()[0], expected)
    np.testing.assert_allclose(Chain(gamma=g).values()[1], expected)
    # a2 is better than a1 in both D states, a1 better than a2 in every U state
    env = Chain(gamma=g)
    v = env.values()[0]
    for s in range(5):
        q = [g * v[NEXT[s][a]] + (1.0 if (s, a) == (2, A1) else 0.0) for a in (A1, A2)]
        assert np.argmax(q) == (A2 if ROW[s] == D else A1)


def test_collapsed_state_looks_identical_to_a_bootstrapping_learner():
    """s0's two actions give the same reward and the same abstract next state (U)."""
    env = Chain()
    keep_f1 = Abstraction(env.cardinalities, (0,))
    outcomes = []
    for a in (A1, A2):
        env.reset(seed=0)
        obs, r, *_ = env.step(a)
        outcomes.append((keep_f1.key(obs), r))
    assert outcomes[0] == outcomes[1] == (keep_f1.key(np.array([U, 0, 0])), 0.0)
    v = env.values()[0]
    assert v[2] > v[1]  # ... while the real states reached differ in value


def test_exploring_starts_cover_every_state():
    env = Chain()
    seen = {tuple(env.reset(seed=s, options={"exploring_start": True})[0]) for s in range(200)}
    assert seen == {tuple(o) for o in env.states()}
    assert len(seen) == 10


def test_teachers_look_at_f1_only_and_f2_alone_cannot_predict_them():
    env = Chain()
    expert, novice = env.teachers()
    for obs in env.states():
        agent = expert.start(env, np.random.default_rng(0))
        assert agent.act(obs) == env.optimal_action(obs) == (A1 if obs[0] == U else A2)
    demos = record_demos(Chain, [expert], 2, np.random.SeedSequence(0))
    X, y = demos.X, demos.y
    assert set(zip(X[:, 0].tolist(), y.tolist(), strict=True)) == {(U, A1), (D, A2)}
    # on the expert's loop F2 = 2 in both s0 (a2) and s2 (a1): F2 does not tell the action
    assert set(y[X[:, 1] == 2].tolist()) == {A1, A2}
    assert evaluate(env, TeacherPolicy((expert,), env), range(3)).mean_return == 10.0
    assert evaluate(env, TeacherPolicy((novice,), env), range(20)).mean_return < 10.0


def test_score_policy_counts_ties_as_failures():
    env = Chain()
    best = env.score_policy(ByRow(A1, A2))
    assert best["optimal"] == best["optimal_everywhere"] == best["optimal_states"] == 1.0
    assert best["start_value"] == pytest.approx(best["optimal_start_value"])
    assert best["optimal_start_value"] == pytest.approx(0.7 / (1 - 0.7**3))
    wrong = env.score_policy(ByRow(A1, A1))  # what a tied greedy table plays in D
    assert wrong["optimal"] == 0.0 and wrong["optimal_in_D"] == 0.0
    assert wrong["optimal_in_U"] == 1.0 and wrong["optimal_states"] == 0.6
    assert wrong["start_value"] < best["start_value"]
    assert env.is_optimal(ByRow(A1, A2)) and not env.is_optimal(ByRow(A1, A1))


def _task(seed: int, features, episodes: int) -> Task:
    return Task(
        domain_factory=Chain,
        features=features,
        feature_names=(),
        demos=None,
        budget=Budget(episodes=episodes),
        evaluation=EvalSettings(),
        seed=np.random.SeedSequence(seed),
        eval_seeds=tuple(range(10)),
    )


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_markov_break_mc_learns_the_collapsed_space_q_learning_does_not(seed):
    env = Chain()
    mc = MonteCarlo().learn(_task(seed, (0,), 1000))
    assert env.score_policy(mc.policy)["optimal"] == 1.0
    assert evaluate(env, mc.policy, range(3)).mean_return == 10.0

    q = QLearning().learn(_task(seed, (0,), 1000))
    score = env.score_policy(q.policy)
    assert score["optimal"] == 0.0 and score["optimal_in_D"] == 0.0
    assert evaluate(env, q.policy, range(3)).mean_return == 7.0
    d, u = (q.policy.table.values(k) for k in (1, 0))  # abstract states: F1 = U (0), D (1)
    assert d[A1] > d[A2] and u[A1] > u[A2]

    full = QLearning().learn(_task(seed, None, 1000))
    assert env.score_policy(full.policy)["optimal"] == 1.0
    assert evaluate(env, full.policy, range(3)).mean_return == 10.0
