"""A domain's compiled kernel: its dynamics on a flat integer state, for the fast path.

The Gymnasium ``Env`` is the reference and the path every solver can take.  A domain may also
offer a ``Kernel`` (``Domain.kernel()``): the same game as numba-compiled functions over one
``int64`` array, so that the tabular solvers (``mc``, ``sarsa-lambda``, ``q-learning``) and their
evaluation play whole episodes inside compiled code, computing only the features the abstract
state reads.  The contract, for plugin authors:

- ``state``: a template array (``int64``, C-contiguous) holding everything the game needs,
  including the domain's parameters; solvers copy it.  Slot ``STATUS`` (0) holds the episode
  status (``RUNNING``, ``TERMINATED`` or ``TRUNCATED``), slot ``SUCCESS`` (1) whether the
  episode ended in a success (0/1); the layout of the rest is the domain's own.
- ``reset(s, exploring)``: start a game in ``s`` (an exploring start when ``exploring``), with
  ``STATUS = RUNNING`` and ``SUCCESS = 0``.  Random choices use numba's ``np.random`` (seeded
  by the solver from the run's seed), so the same seed gives the same games.
- ``step(s, action) -> reward``: one step, exactly as ``Env.step``; it sets ``STATUS`` and
  ``SUCCESS``.  Given the state, it is deterministic: every draw a step needs is in the state.
- ``observe(s, features, out)``: write the values of the observation's ``features`` (indices
  into ``feature_names``) into ``out``, computing no others.
- ``state_of(env)``: the kernel state of an ``Env`` mid-game (Python).  The equivalence test
  (``afd_bench.testing.check_kernel``) steps both from the same states with the same actions
  and compares rewards, endings and observations.

The three compiled functions must be numba dispatchers compiled with the signatures below
(``numba.njit(RESET, cache=True)`` and so on): the solvers take them as first-class
functions, so the solvers' compiled code is cached on disk once for every domain.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numba
import numpy as np
from numba import types

STATUS, SUCCESS = 0, 1
RUNNING, TERMINATED, TRUNCATED = 0, 1, 2

STATE = types.int64[::1]
#: ``reset(s, exploring) -> None``
RESET = types.void(STATE, types.boolean)
#: ``step(s, action) -> reward``
STEP = types.float64(STATE, types.int64)
#: ``observe(s, features, out) -> None``
OBSERVE = types.void(STATE, types.int64[::1], types.int64[::1])
RESET_FN = types.FunctionType(RESET)
STEP_FN = types.FunctionType(STEP)
OBSERVE_FN = types.FunctionType(OBSERVE)


@numba.njit(types.void(types.int64), cache=True)
def seed_kernel(seed):
    """Seed numba's ``np.random`` (the generator every kernel's ``reset`` draws from)."""
    np.random.seed(seed)


@dataclass(frozen=True)
class Kernel:
    """A domain's compiled dynamics (see the module docstring for the contract)."""

    state: np.ndarray
    reset: Any
    step: Any
    observe: Any
    state_of: Callable[[Any], np.ndarray]

    def new_state(self) -> np.ndarray:
        """A fresh copy of the template state."""
        return np.array(self.state, dtype=np.int64, copy=True)

    def observation(self, s: np.ndarray, n_features: int) -> np.ndarray:
        """The whole observation of state ``s`` (all ``n_features`` features)."""
        out = np.zeros(n_features, dtype=np.int64)
        self.observe(s, np.arange(n_features, dtype=np.int64), out)
        return out
