"""The demonstrations' actions in each abstract state: the prior ``mc-prior`` starts from.

``demo_state_actions`` projects a task's demonstrations onto its selected features and
counts the teachers' actions in each abstract state they visited.  ``DemoPrior`` holds what
Monte Carlo reads during training, by table row (so that both paths, whose tables key hashed
states differently, share it): the sorted rows of the demonstrated states, the action counts
there (exploratory draws follow them) and the pseudo-returns each pair's initial value counts
as.  ``seed_prior`` writes the prior into a table's values (the majority action's bonus)
and returns the ``DemoPrior`` for it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from afd_bench.errors import AfdBenchError
from afd_bench.solvers.base import Task


@dataclass(frozen=True)
class DemoPrior:
    """The demonstrations' prior over one table (see the module docstring).

    ``rows`` are sorted; ``counts[i]`` and ``weights[i]`` belong to ``rows[i]``.  ``explore``
    and ``decay``: the chance of an exploratory draw from ``counts`` in episode ``i`` is
    ``explore * decay**i``.
    """

    rows: np.ndarray
    counts: np.ndarray
    weights: np.ndarray
    explore: float = 0.0
    decay: float = 1.0

    @classmethod
    def empty(cls, n_actions: int) -> DemoPrior:
        """No prior anywhere: Monte Carlo exactly as ``mc`` plays it."""
        none = np.zeros((0, n_actions))
        return cls(np.zeros(0, dtype=np.int64), none, none.copy())

    def index(self) -> dict[int, int]:
        """Row -> position in ``rows`` (for the Python path's per-step look-up)."""
        return {int(r): i for i, r in enumerate(self.rows.tolist())}

    def rate(self, episode: int) -> float:
        """The chance of an exploratory draw from the demonstrations in episode ``episode``."""
        return float(self.explore) * float(self.decay) ** int(episode)


def demo_state_actions(task: Task, feature_names: tuple[str, ...], n_actions: int):
    """The demonstrated abstract states as full observations, and the actions taken in each.

    Returns ``(observations, counts)``: one row per distinct abstract state (its selected
    features set, the others 0) and an ``(states, n_actions)`` array of teacher samples.

    Raises:
        AfdBenchError: the task has no demonstrations, or they lack a selected feature.
    """
    demos = task.demos
    if demos is None or len(demos) == 0:
        raise AfdBenchError("mc-prior needs demonstrations, and the demo set is empty")
    chosen = range(len(feature_names)) if task.features is None else task.features
    missing = [feature_names[i] for i in chosen if feature_names[i] not in demos.feature_names]
    if missing:
        raise AfdBenchError(f"mc-prior: the demonstrations have no feature {missing[0]!r}")
    columns = [demos.feature_names.index(feature_names[i]) for i in chosen]
    states, inverse = np.unique(demos.X[:, columns], axis=0, return_inverse=True)
    actions = demos.y
    if actions.size and (actions.min() < 0 or actions.max() >= n_actions):
        raise AfdBenchError(f"mc-prior: a demonstrated action is not one of 0..{n_actions - 1}")
    counts = np.zeros((len(states), n_actions))
    np.add.at(counts, (inverse.ravel(), actions), 1.0)
    observations = np.zeros((len(states), len(feature_names)), dtype=np.int64)
    observations[:, list(chosen)] = states
    return observations, counts


def best_demo_return(task: Task) -> float | None:
    """The largest return of a demonstration episode: its samples' rewards summed.

    None when the demonstrations carry no rewards.
    """
    demos = task.demos
    if demos is None or "reward" not in demos.table or demos.table["reward"].isna().all():
        return None
    per_episode = demos.table.groupby(["teacher", "episode"], sort=False)["reward"].sum()
    return float(per_episode.max())


def seed_prior(
    q: Callable[[], np.ndarray],
    row_of: Callable[[np.ndarray], int],
    observations: np.ndarray,
    counts: np.ndarray,
    *,
    bonus: float,
    strength: float,
    explore: float,
    decay: float,
) -> DemoPrior:
    """Add ``bonus`` to each demonstrated state's majority action(s) and return the prior.

    ``row_of(obs)`` is the table row of a full observation (created if need be; -1 when a
    capped table refuses it, and the state then gets no prior); ``q()`` the table's values,
    read after every row is created (a hashed table grows).  Tied majority actions all get
    the bonus and the weight ``strength``; the other actions keep the table's initial value.
    """
    rows = np.array([row_of(obs) for obs in observations], dtype=np.int64)
    kept = rows >= 0
    rows, counts = rows[kept], counts[kept]
    majority = counts == counts.max(axis=1, keepdims=True)
    values = q()
    values[rows] += bonus * majority
    weights = strength * majority.astype(float)
    order = np.argsort(rows, kind="stable")
    return DemoPrior(
        rows[order],
        np.ascontiguousarray(counts[order]),
        np.ascontiguousarray(weights[order]),
        float(explore),
        float(decay),
    )
