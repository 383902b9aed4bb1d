"""A tabular solver's run on a domain's kernel: training batches and evaluations compiled.

``CompiledRun`` holds what a compiled training run needs (the kernel and its state, the
``CompiledTable``, episode buffers, the solver's generator); ``train`` runs the shared training
loop (``solvers.evaluation.train_loop``) with batches of whole episodes played in compiled code
between evaluations, and evaluations played there too.  The learned policy
(``CompiledTablePolicy``) acts on full observations like ``GreedyTablePolicy`` and evaluates
itself in compiled code.  ``solvers.fast_path`` decides when this module is used (and imports
it only then: loading its compiled code takes a moment).
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from numba.core.types.function_type import WrapperAddressProtocol
from numba.experimental.function_type import _get_wrapper_address

from afd_bench.abstraction import Abstraction
from afd_bench.domains.base import Domain
from afd_bench.domains.kernel import OBSERVE, RESET, STEP, Kernel
from afd_bench.solvers.base import COMPILED, LearnResult, Task
from afd_bench.solvers.compiled_episodes import evaluate_greedy, mc_batch, q_batch, sarsa_batch
from afd_bench.solvers.compiled_table import CompiledTable, find_row
from afd_bench.solvers.demo_prior import DemoPrior
from afd_bench.solvers.evaluation import Evaluation, train_loop
from afd_bench.solvers.tabular import GreedyTablePolicy

#: ``batch(start, episodes, steps_left, seed) -> (episodes, steps)``: one call of a compiled
#: training function (``start``: episodes trained before it; ``steps_left``: -1 for no limit)
Batch = Callable[[int, int, int, int], tuple[int, int]]


class _Address(WrapperAddressProtocol):
    """A kernel function as a first-class function whose address is looked up once.

    Passing a numba dispatcher itself costs a look-up of its address on every call (a
    fraction of a millisecond, three times per batch and per evaluation); this does it once.
    """

    def __init__(self, dispatcher: Any, signature: Any):
        self._signature = signature
        self._address = _get_wrapper_address(dispatcher, signature)
        self.dispatcher = dispatcher  # keeps the compiled code alive

    def __wrapper_address__(self) -> int:
        return self._address

    def signature(self) -> Any:
        return self._signature


@functools.lru_cache(maxsize=64)
def _addresses(reset: Any, step: Any, observe: Any) -> tuple[_Address, _Address, _Address]:
    return _Address(reset, RESET), _Address(step, STEP), _Address(observe, OBSERVE)


class CompiledRun:
    """A training run on a domain's kernel (see the module docstring)."""

    def __init__(self, task: Task, env: Domain, kernel: Kernel, init: float = 0.0):
        self.task, self.env, self.kernel = task, env, kernel
        abstraction = Abstraction(env.cardinalities, task.features)
        self.table = CompiledTable(
            abstraction, len(env.action_names), task.max_table_entries, init=init
        )
        self.state = kernel.new_state()
        self.functions = _addresses(kernel.reset, kernel.step, kernel.observe)
        self.buf = np.zeros(len(self.table.features), dtype=np.int64)
        self.room = int(env.max_steps) + 1
        self.rng = task.rng(0)
        # the episode buffers of Monte Carlo: rows, actions, rewards of one episode
        self.rows = np.zeros(self.room, dtype=np.int64)
        self.acts = np.zeros(self.room, dtype=np.int64)
        self.rewards = np.zeros(self.room)

    def args(self, eval_state: np.ndarray | None = None) -> tuple:
        """The arguments every compiled function starts with (the table's current arrays)."""
        t = self.table
        s = self.state if eval_state is None else eval_state
        return (
            *self.functions, s, t.features, self.buf, t.radix, t.exact,
            t.meta, t.slots, t.slot_keys, t.q,
        )  # fmt: skip

    def train(self, batch: Batch) -> LearnResult:
        """The shared training loop, with ``batch`` playing the episodes between evaluations."""

        def run_batch(start: int, episodes: int, steps_left: int | None) -> tuple[int, int]:
            done = steps = 0
            while done < episodes and (steps_left is None or steps < steps_left):
                self.table.ensure_room(self.room)
                left = -1 if steps_left is None else steps_left - steps
                e, s = batch(start + done, episodes - done, left, self._seed())
                done, steps = done + int(e), steps + int(s)
            return done, steps

        policy = CompiledTablePolicy(self)
        table = self.table
        return train_loop(
            self.task,
            None,
            lambda: policy,
            lambda: table.size,
            info={
                "table": "dense" if table.dense else "hashed",
                "abstract_states": table.abstraction.n_states,
                "path": COMPILED,
            },
            run_batch=run_batch,
        )

    def _seed(self) -> int:
        return int(self.rng.integers(2**31 - 1))

    def row_of(self, obs: np.ndarray) -> int:
        """The table row of a full observation's abstract state, created if need be.

        -1 when a capped hashed table refuses a new state.  For seeding a table before
        training (``mc-prior``'s demonstrations); compiled code finds rows itself.
        """
        t = self.table
        t.ensure_room(1)
        return int(find_row(np.int64(t.key(obs)), t.meta, t.slots, t.slot_keys, True))

    def monte_carlo(
        self, exploring: bool, epsilon: float, prior: DemoPrior | None = None
    ) -> LearnResult:
        """``mc`` (``solvers.monte_carlo``) in compiled code; ``mc-prior`` with ``prior``."""
        gamma, t = float(self.env.gamma), self.table
        p = DemoPrior.empty(t.n_actions) if prior is None else prior
        rows = np.ascontiguousarray(p.rows, dtype=np.int64)
        counts = np.ascontiguousarray(p.counts, dtype=np.float64)
        weights = np.ascontiguousarray(p.weights, dtype=np.float64)

        def batch(start: int, episodes: int, steps_left: int, seed: int) -> tuple[int, int]:
            return mc_batch(  # type: ignore[call-arg]  # a numba dispatcher
                *self.args(), t.n, t.aux, gamma, exploring, epsilon, start, episodes,
                steps_left, self.room, seed, self.rows, self.acts, self.rewards,
                rows, counts, weights, float(p.explore), float(p.decay),
            )  # fmt: skip

        return self.train(batch)

    def q_learning(
        self, alpha: float, epsilon: tuple[float, float, float], exploring: bool
    ) -> LearnResult:
        """``q-learning`` (``solvers.q_learning``) compiled; ``epsilon``: start, decay, min."""
        gamma, t = float(self.env.gamma), self.table

        def batch(start: int, episodes: int, steps_left: int, seed: int) -> tuple[int, int]:
            return q_batch(  # type: ignore[call-arg]  # a numba dispatcher
                *self.args(), t.n, gamma, alpha, *epsilon, t.init, exploring, start, episodes,
                steps_left, self.room, seed,
            )  # fmt: skip

        return self.train(batch)

    def sarsa_lambda(
        self,
        alpha: float,
        lam: float,
        epsilon: tuple[float, float, float],
        replacing: bool,
        cutoff: float,
    ) -> LearnResult:
        """``sarsa-lambda`` (``solvers.sarsa_lambda``) in compiled code."""
        gamma, t = float(self.env.gamma), self.table

        def batch(start: int, episodes: int, steps_left: int, seed: int) -> tuple[int, int]:
            return sarsa_batch(  # type: ignore[call-arg]  # a numba dispatcher
                *self.args(), t.n, gamma, alpha, lam, *epsilon, t.init, replacing, cutoff,
                start, episodes, steps_left, self.room, seed,
            )  # fmt: skip

        return self.train(batch)


class CompiledTablePolicy(GreedyTablePolicy):
    """Greedy in a compiled run's table; ties and unseen states go to the lowest action.

    ``act`` reads full observations, as ``GreedyTablePolicy`` does; ``compiled_evaluation``
    plays the evaluation games in the kernel.
    """

    def __init__(self, run: CompiledRun):
        self.run = run
        self.table = run.table  # type: ignore[assignment]  # a CompiledTable: same reads
        self.key = run.table.key

    def act(self, obs: np.ndarray) -> int:
        q = self.run.table.values(self.run.table.key(obs))
        return 0 if q is None else int(np.argmax(q))

    def compiled_evaluation(self, seeds: Sequence[int]) -> Evaluation:
        run = self.run
        seeds_arr = np.asarray(seeds, dtype=np.int64)
        returns = np.zeros(len(seeds_arr))
        success = np.zeros(len(seeds_arr), dtype=np.int64)
        state = run.kernel.new_state()
        steps = evaluate_greedy(*run.args(state), seeds_arr, returns, success)  # type: ignore[call-arg]  # a numba dispatcher
        wins = tuple(bool(x) for x in success)
        rate = float(np.mean(wins)) if wins else None
        return Evaluation(
            float(returns.mean()) if len(returns) else 0.0,
            rate if run.env.metric == "success_rate" else None,
            tuple(float(x) for x in returns),
            int(steps),
            wins,
        )
