"""The ``mc`` solver: Monte Carlo control with exploring starts (the paper's Algorithm 1)."""

from __future__ import annotations

import numpy as np
import pytest

from afd_bench.abstraction import Abstraction
from afd_bench.domains.base import Domain
from afd_bench.domains.pong import Pong
from afd_bench.evaluation import evaluate
from afd_bench.plugins import get_solver
from afd_bench.solvers.base import Budget, EvalSettings, Task
from afd_bench.solvers.monte_carlo import MonteCarlo
from afd_bench.solvers.tabular import GreedyTablePolicy
from afd_bench.testing import check_solver


class TwoStep(Domain):
    """A -(right: +1)-> B -(any: +2)-> end, or A -(left: 0)-> end; gamma 0.5.

    Q(A, right) = 1 + 0.5 * 2 = 2, Q(A, left) = 0, Q(B, .) = 2.
    ``extra`` adds a constant feature of that cardinality (to force hashed tables).
    """

    name = "test-two-step"
    max_return = 3.0  # the metric is the undiscounted return, 1 + 2
    action_names = ("left", "right")
    gamma = 0.5
    max_steps = 10

    def __init__(self, extra: tuple[int, ...] = ()):
        self.feature_names = ("where",) + tuple(f"x{i}" for i in range(len(extra)))
        self.cardinalities = (2,) + tuple(extra)
        self._init_spaces()
        self._s = 0

    def _obs(self):
        return np.array([self._s] + [0] * (len(self.cardinalities) - 1), dtype=np.int64)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        exploring = bool((options or {}).get("exploring_start"))
        self._s = int(self.np_random.integers(2)) if exploring else 0
        return self._obs(), {}

    def step(self, action):
        if self._s == 1:
            return self._obs(), 2.0, True, False, {}
        if int(action) == 1:
            self._s = 1
            return self._obs(), 1.0, False, False, {}
        return self._obs(), 0.0, True, False, {}


class Treadmill(Domain):
    """One state, one action, +1 per step, never terminal: cut after ``max_steps = 5``."""

    name = "test-treadmill"
    max_return = 5.0
    feature_names = ("here",)
    cardinalities = (1,)
    action_names = ("walk",)
    gamma = 1.0
    max_steps = 5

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
    solver = get_solver("mc", epsilon=0.1)
    assert isinstance(solver, MonteCarlo)
    assert solver.get_params() == {"exploring_starts": True, "epsilon": 0.1, "init": 0.0}
    with pytest.raises(TypeError):
        MonteCarlo(0.1)  # keyword-only


def test_bad_epsilon_is_a_clear_error():
    with pytest.raises(ValueError, match="epsilon must lie in"):
        MonteCarlo(epsilon=2.0).learn(make_task(TwoStep))


@pytest.mark.parametrize("extra", [(), (2**23,), (2**40, 2**40)],
                         ids=["dense", "hashed-exact", "hashed-digest"])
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
