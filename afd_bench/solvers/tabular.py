"""Pieces shared by the tabular solvers (mc, sarsa-lambda, q-learning).

``make_table`` builds the Q-table for a task's feature subset (dense array or capped hash),
``GreedyTablePolicy`` is the greedy policy read from a table, and ``choose`` /
``greedy_action`` are the epsilon-greedy / greedy choices with random tie-breaking used
during training.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from afd_bench.abstraction import Abstraction
from afd_bench.domains.base import Domain
from afd_bench.solvers.base import GYMNASIUM, LearnResult, Policy, Task
from afd_bench.solvers.evaluation import train_loop
from afd_bench.solvers.qtable import QTable


def make_table(task: Task, init: float = 0.0, env: Domain | None = None) -> QTable:
    """A Q-table over the task's abstract space (all features when ``task.features`` is None).

    ``env`` (an instance of the task's domain) saves building one just to read its shape.
    """
    env = task.domain_factory() if env is None else env
    abstraction = Abstraction(env.cardinalities, task.features)
    return QTable(abstraction, len(env.action_names), max_entries=task.max_table_entries, init=init)


def start_tabular(task: Task, init: float = 0.0) -> tuple[Domain, QTable, np.random.Generator]:
    """The training env, its Q-table and the solver's generator, seeded from the task.

    The env is reset once with a seed drawn from the generator, so every later reset (which
    solvers call without a seed) continues the same reproducible stream.
    """
    env = task.domain_factory()
    table = make_table(task, init=init, env=env)
    rng = task.rng(0)
    env.reset(seed=int(rng.integers(2**31 - 1)))
    return env, table, rng


def choose(
    q: np.ndarray | None, n_actions: int, rng: np.random.Generator, epsilon: float = 0.0
) -> int:
    """Epsilon-greedy over ``q`` with random tie-breaking; uniform when ``q`` is None."""
    if q is None or (epsilon > 0.0 and rng.random() < epsilon):
        return int(rng.integers(n_actions))
    best = np.flatnonzero(q == q.max())
    return int(best[0] if len(best) == 1 else best[rng.integers(len(best))])


def greedy_action(q: np.ndarray, rng: np.random.Generator) -> int:
    """Greedy with random tie-breaking, exactly as ``choose(q, n, rng)``, fast without ties."""
    values = q.tolist()
    best = max(values)
    if values.count(best) == 1:
        return values.index(best)
    return choose(q, len(values), rng)


class GreedyTablePolicy(Policy):
    """Greedy in a Q-table; ties and unseen states go to the lowest action index.

    Deterministic, so evaluating the same table twice gives the same games.
    """

    def __init__(self, table: QTable):
        self.table = table
        self.key = table.abstraction.key

    def act(self, obs: np.ndarray) -> int:
        q = self.table.values(self.key(obs))
        return 0 if q is None else int(np.argmax(q))


def train_table(task: Task, table: QTable, run_episode: Callable[[int], int]) -> LearnResult:
    """Run the shared training loop for a tabular solver: greedy policy and size from ``table``."""
    return train_loop(
        task,
        run_episode,
        lambda: GreedyTablePolicy(table),
        lambda: table.size,
        info={
            "table": "dense" if table.abstraction.dense else "hashed",
            "abstract_states": table.abstraction.n_states,
            "path": GYMNASIUM,
        },
    )
