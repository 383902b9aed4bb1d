"""Tiny MDPs with values known by hand, shared by the tabular solvers' tests."""

from __future__ import annotations

import numpy as np

from afd_bench.domains.base import Domain
from afd_bench.solvers.base import Budget, EvalSettings, Task


class TwoStep(Domain):
    """A -right-> B (+1), then B -any-> end (+2); A -left-> end (0). gamma 0.5.

    Q(A, right) = 1 + 0.5 * 2 = 2, Q(A, left) = 0, Q(B, .) = 2 (terminal targets are the
    reward alone).  ``extra`` adds constant features of those cardinalities (to force hashed
    tables).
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


def treadmill(max_steps: int, gamma: float) -> type[Domain]:
    """One state, one action, +1 per step, never terminal, cut after ``max_steps``.

    The time limit is not part of the state: its true value is 1 / (1 - gamma) when gamma < 1;
    a solver that treated the cut as terminal would settle lower.
    """

    class Treadmill(Domain):
        name = "test-treadmill"
        feature_names = ("here",)
        cardinalities = (1,)
        action_names = ("walk",)

        def __init__(self):
            self.max_steps, self.gamma = max_steps, gamma
            self.max_return = float(max_steps) if gamma == 1.0 else None
            self._init_spaces()
            self._t = 0

        def reset(self, *, seed=None, options=None):
            super().reset(seed=seed)
            self._t = 0
            return np.zeros(1, dtype=np.int64), {}

        def step(self, action):
            self._t += 1
            return np.zeros(1, dtype=np.int64), 1.0, False, self._t >= self.max_steps, {}

    return Treadmill


def make_task(factory, episodes=200, features=None, seed=0, stop=True, every=10, n_eval=4):
    """A solver task on ``factory`` with a small shared evaluation."""
    return Task(
        domain_factory=factory,
        features=features,
        feature_names=(),
        demos=None,
        budget=Budget(episodes=episodes),
        evaluation=EvalSettings(every=every, episodes=n_eval, stop_on_converge=stop),
        seed=np.random.SeedSequence(seed),
        eval_seeds=tuple(range(n_eval)),
    )
