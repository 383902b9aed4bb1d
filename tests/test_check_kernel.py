"""``check_kernel`` catches kernels that play another game than their ``Env``.

Each broken kernel is the chain's (``afd_bench.domains.chain_kernel``) with one function
replaced by a wrong one compiled to the same contract; the intact kernel passes.
"""

from __future__ import annotations

import dataclasses

import numba
import numpy as np
import pytest

from afd_bench.domains import chain_kernel as ck
from afd_bench.domains.chain import Chain
from afd_bench.domains.kernel import OBSERVE, RESET, STEP
from afd_bench.testing import ContractViolation, check_kernel


@numba.njit(OBSERVE, cache=True)
def _observe_ignoring_features(s, features, out):
    full = np.array((ck._ROW[s[ck.POS]], ck._COLUMN[s[ck.POS]], s[ck.LAP]))
    for i in range(features.size):
        out[i] = full[i]  # the i-th feature, not features[i]


@numba.njit(RESET, cache=True)
def _reset_keeping_the_clock(s, exploring):
    t = s[ck.T]
    ck.reset(s, exploring)
    s[ck.T] = t  # forgets to restart the clock: on a reused state, games end at once


@numba.njit(RESET, cache=True)
def _reset_always_exploring(s, exploring):
    ck.reset(s, True)


@numba.njit(STEP, cache=True)
def _step_paying_twice(s, a):
    return 2.0 * ck.step(s, a)


class _Broken(Chain):
    replace: dict = {}

    def kernel(self):
        return dataclasses.replace(super().kernel(), **self.replace)


def _broken(**replace):
    return type("Broken", (_Broken,), {"replace": replace})


def test_the_intact_kernel_passes():
    summary = check_kernel(Chain, seeds=range(5), starts=300)
    assert summary["episodes"] == 10 and summary["steps"] == 300


@pytest.mark.parametrize(
    "replace, message",
    [
        ({"observe": _observe_ignoring_features}, "does not write exactly their values"),
        ({"reset": _reset_keeping_the_clock}, "episode returns"),
        ({"reset": _reset_always_exploring}, "distributed unlike"),
        ({"step": _step_paying_twice}, "reward"),
        ({"state_of": lambda env: np.zeros(6)}, "int64"),
    ],
    ids=["observe", "reset-clock", "reset-exploring", "step", "state_of"],
)
def test_a_broken_kernel_fails_with_the_rule_it_breaks(replace, message):
    with pytest.raises(ContractViolation, match=message):
        check_kernel(_broken(**replace), seeds=range(5), starts=300)


def test_a_domain_without_a_kernel_fails():
    from afd_bench.testing import CorridorMDP

    with pytest.raises(ContractViolation, match="must return an afd_bench.domains.kernel.Kernel"):
        check_kernel(CorridorMDP)
