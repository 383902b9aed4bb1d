"""The Solver contract: ``learn(task) -> LearnResult``.

A task carries everything a solver may use: a domain factory, the feature subset, the
demonstrations, a budget, the shared evaluation settings, a seed and a progress callback.
Evaluation and convergence detection live in ``afd_bench.evaluation`` and are shared by all
solvers, so every learning curve means the same thing.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

if TYPE_CHECKING:
    from afd_bench.demos import Demonstrations
    from afd_bench.domains.base import Domain, Teacher


def child_seed(seed: np.random.SeedSequence, stream: int) -> np.random.SeedSequence:
    """The ``stream``-th child of ``seed``, without mutating it (unlike ``spawn``)."""
    return np.random.SeedSequence(seed.entropy, spawn_key=(*seed.spawn_key, stream))


class Policy:
    """A policy over full observations: ``act(obs) -> action``.

    ``reset(rng)`` is called at the start of each evaluation episode; stateful policies (a
    teacher with reaction latency) use it, others ignore it.
    """

    def reset(self, rng: np.random.Generator) -> None:
        """Start a new episode (default: nothing to do)."""

    def act(self, obs: np.ndarray) -> int:  # pragma: no cover - interface
        raise NotImplementedError


@dataclass(frozen=True)
class Budget:
    """How much a solver may train: episodes and (optionally) environment steps."""

    episodes: int = 1000
    steps: int | None = None


@dataclass(frozen=True)
class EvalSettings:
    """Shared evaluation: every ``every`` episodes, ``episodes`` greedy games on fixed seeds.

    Convergence: where the domain has a ``max_return`` (Pong: 60), the metric must reach it
    and hold it for ``hold`` consecutive evaluations — a plateau below the optimum is not
    convergence there.  Otherwise the metric must stay within ``tol`` (absolute, in metric
    units: 0.02 is two points of success rate) of the best value seen for ``window``
    consecutive evaluations, after having improved on the first evaluation by more than
    ``tol``.  The converged point is the first evaluation of that stretch.
    """

    every: int = 10
    episodes: int = 10
    hold: int = 3
    window: int = 5
    tol: float = 0.02
    stop_on_converge: bool = True
    final_episodes: int = 100


@dataclass
class Task:
    """What a solver is asked to do; built by ``afd_bench.experiment`` for each run."""

    domain_factory: Callable[[], Domain]
    features: tuple[int, ...] | None
    feature_names: tuple[str, ...]
    demos: Demonstrations | None
    budget: Budget
    evaluation: EvalSettings
    seed: np.random.SeedSequence
    eval_seeds: tuple[int, ...]
    teachers: tuple[Teacher, ...] = ()
    progress: Callable[[dict[str, Any]], None] | None = None
    max_table_entries: int = 2_000_000
    deadline: float | None = None

    def rng(self, stream: int = 0) -> np.random.Generator:
        """A generator for random stream ``stream`` of this task (same call, same stream)."""
        return np.random.default_rng(child_seed(self.seed, stream))


@dataclass(frozen=True)
class CurvePoint:
    """One evaluation of the greedy policy during training."""

    episodes: int
    steps: int
    metric: float
    policy_size: int
    seconds: float

    def to_json(self) -> dict[str, Any]:
        return asdict(self)


@dataclass
class LearnResult:
    """What a solver returns: the greedy policy, its learning curve, convergence, timings."""

    policy: Policy
    curve: list[CurvePoint] = field(default_factory=list)
    episodes: int = 0
    steps: int = 0
    converged_episode: int | None = None
    converged_steps: int | None = None
    max_reached_episode: int | None = None
    policy_size: int = 0
    seconds: float = 0.0
    info: dict[str, Any] = field(default_factory=dict)


class Solver:
    """Base class of solvers; subclasses set ``name`` and implement ``learn``.

    ``__init__`` takes keyword-only parameters and stores them unchanged as attributes of the
    same name (``get_params`` reports them), so a run spec can always rebuild the solver.
    """

    name: ClassVar[str] = ""
    #: whether the solver learns in the selected feature subset (False: ignores it)
    uses_features: ClassVar[bool] = True
    #: whether the solver needs demonstrations
    needs_demos: ClassVar[bool] = False

    def get_params(self) -> dict[str, Any]:
        """The constructor's keyword parameters and their current values."""
        sig = inspect.signature(type(self).__init__)
        return {k: getattr(self, k) for k in sig.parameters
                if k != "self" and sig.parameters[k].kind == inspect.Parameter.KEYWORD_ONLY}

    def learn(self, task: Task) -> LearnResult:  # pragma: no cover - interface
        raise NotImplementedError
