"""``check_kernel``: a domain's compiled kernel against its Gymnasium ``Env``.

The ``Env`` is the reference (``afd_bench.domains.kernel``).  From the states the ``Env``
reaches — ordinary starts and exploring starts, random actions — the kernel, started from
``state_of(env)`` (at the start and again a few steps in), must play the same game step for
step: the same observations (whole, and of random subsets of the features in random order),
rewards, endings and successes.  Its own starts (``reset``, drawn from numba's generator,
on a state reused from game to game as the solvers reuse it) must be valid and distributed
like the ``Env``'s: each feature's values at the start pass a chi-square test of
homogeneity, and random play from them gives returns and episode lengths that pass
Kolmogorov-Smirnov tests against the ``Env``'s.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from scipy.stats import chi2_contingency, ks_2samp

from afd_bench.domains.base import Domain
from afd_bench.domains.kernel import (
    RUNNING,
    STATUS,
    SUCCESS,
    TERMINATED,
    TRUNCATED,
    Kernel,
    seed_kernel,
)
from afd_bench.testing.contract import fail
from afd_bench.testing.domain import _instance

__all__ = ["check_kernel"]


def _lockstep(what: str, env: Domain, kernel: Kernel, seed: int, exploring: bool) -> int:
    """Play one episode in both from the ``Env``'s start; return its length."""
    n_actions = len(env.action_names)
    obs, _ = env.reset(seed=seed, options={"exploring_start": True} if exploring else None)
    s = kernel.state_of(env)
    if s.dtype != np.int64 or s.ndim != 1 or not s.flags.c_contiguous:
        fail(what, "state_of(env) must return a C-contiguous 1-d int64 array")
    if int(s[STATUS]) != RUNNING:
        fail(what, f"state_of(env) after a reset must have STATUS = RUNNING, got {s[STATUS]}")
    where = f"reset(seed={seed}{', exploring start' if exploring else ''})"
    rng = np.random.default_rng([seed, 41])
    _same_observation(what, env, kernel, s, obs, f"after {where}")
    for t in range(env.max_steps + 1):
        a = int(rng.integers(n_actions))
        obs, reward, terminated, truncated, info = env.step(a)
        r = float(kernel.step(s, a))
        status = int(s[STATUS])
        expect = TERMINATED if terminated else (TRUNCATED if truncated else RUNNING)
        if r != float(reward) or status != expect:
            fail(
                what,
                f"after {where} and {t} steps, action {a}: the kernel gives reward {r} and "
                f"status {status}, the Env reward {float(reward)} and status {expect}",
            )
        # the last observation too: a bootstrapping learner reads it after a cut
        _same_observation(what, env, kernel, s, obs, f"after {where} and {t + 1} steps")
        _same_subsets(what, env, kernel, s, rng, f"after {where} and {t + 1} steps")
        if status == RUNNING and t == 2:  # and ``state_of`` of a game under way
            s = kernel.state_of(env)
            _same_observation(what, env, kernel, s, obs, f"state_of(env) after {where}, 3 steps:")
        if status != RUNNING:
            if "success" in info and bool(s[SUCCESS]) != bool(info["success"]):
                fail(what, f"after {where}: the kernel's SUCCESS {s[SUCCESS]} is not the Env's")
            return t + 1
    fail(what, f"after {where} neither ended within max_steps = {env.max_steps} steps")


def _same_observation(
    what: str, env: Domain, kernel: Kernel, s: np.ndarray, obs: Any, where: str
) -> None:
    mine = kernel.observation(s, len(env.feature_names))
    ref = np.asarray(obs, dtype=np.int64)
    if not np.array_equal(mine, ref):
        bad = np.flatnonzero(mine != ref)[:5].tolist()
        fail(
            what,
            f"{where} the kernel observes features {[env.feature_names[i] for i in bad]} as "
            f"{mine[bad].tolist()}, the Env as {ref[bad].tolist()}",
        )


def _same_subsets(
    what: str, env: Domain, kernel: Kernel, s: np.ndarray, rng: np.random.Generator, where: str
) -> None:
    """``observe`` of a random subset, in random order, equals those entries of the whole."""
    n = len(env.feature_names)
    full = kernel.observation(s, n)
    subset = rng.permutation(n)[: int(rng.integers(1, n + 1))].astype(np.int64)
    out = np.full(n, -1, dtype=np.int64)
    kernel.observe(s, subset, out[: len(subset)])
    if not np.array_equal(out[: len(subset)], full[subset]) or (out[len(subset) :] != -1).any():
        fail(
            what,
            f"{where} observe(s, features, out) for features "
            f"{[env.feature_names[i] for i in subset[:5]]}... does not write exactly their "
            "values, in that order, into out (the solvers ask for subsets)",
        )


def _check_episodes(
    what: str, env: Domain, kernel: Kernel, n: int, alpha: float, exploring: bool
) -> None:
    """Episodes the kernel starts itself play like the ``Env``'s: returns and lengths.

    One state array is reused from game to game, as the solvers reuse it, so a ``reset``
    that forgets a slot shows here.  Random actions; two-sample Kolmogorov-Smirnov tests.
    """
    n_actions = len(env.action_names)
    options = {"exploring_start": True} if exploring else None
    rng = np.random.default_rng(7)
    ref = np.zeros((n, 2))
    for i in range(n):
        env.reset(seed=20_000 + i, options=options)
        for t in range(env.max_steps + 1):
            _, r, term, trunc, _ = env.step(int(rng.integers(n_actions)))
            ref[i] += (float(r), 0.0)
            if term or trunc:
                ref[i, 1] = t + 1
                break
    seed_kernel(54321)
    mine = np.zeros((n, 2))
    s = kernel.new_state()
    for i in range(n):
        kernel.reset(s, exploring)
        for t in range(env.max_steps + 1):
            mine[i, 0] += float(kernel.step(s, int(rng.integers(n_actions))))
            if int(s[STATUS]) != RUNNING:
                mine[i, 1] = t + 1
                break
        else:
            fail(what, f"a game the kernel started did not end within {env.max_steps} steps")
    label = "exploring starts" if exploring else "starts"
    for k, name in enumerate(("returns", "lengths")):
        p = float(ks_2samp(ref[:, k], mine[:, k]).pvalue)
        if p < alpha:
            fail(
                what,
                f"from the kernel's own {label}, random play's episode {name} are distributed "
                f"unlike the Env's (Kolmogorov-Smirnov p = {p:.2g} < {alpha:g}; means "
                f"{mine[:, k].mean():.3g} against {ref[:, k].mean():.3g})",
            )


def _check_starts(what: str, env: Domain, kernel: Kernel, n: int, alpha: float) -> None:
    """The kernel's starts are valid and distributed like the ``Env``'s (per feature).

    Each feature's values over ``n`` starts of each are compared by a chi-square test of
    homogeneity; a p-value below ``alpha`` fails.
    """
    card = np.asarray(env.cardinalities, dtype=np.int64)
    for exploring in (False, True):
        options = {"exploring_start": True} if exploring else None
        ref = np.array(
            [env.reset(seed=10_000 + i, options=options)[0] for i in range(n)], dtype=np.int64
        )
        seed_kernel(12345)
        mine = np.empty_like(ref)
        s = kernel.new_state()
        for i in range(n):
            kernel.reset(s, exploring)
            if int(s[STATUS]) != RUNNING or int(s[SUCCESS]) != 0:
                fail(what, "reset must leave STATUS = RUNNING and SUCCESS = 0")
            mine[i] = kernel.observation(s, len(card))
            kernel.step(s, i % len(env.action_names))  # a used state, as the solvers reuse it
        if (mine < 0).any() or (mine >= card).any():
            fail(what, "the kernel's reset gives observations outside the cardinalities")
        label = "exploring starts" if exploring else "starts"
        for f, c in enumerate(card.tolist()):
            counts = np.stack(
                [np.bincount(ref[:, f], minlength=c), np.bincount(mine[:, f], minlength=c)]
            )
            counts = counts[:, counts.sum(axis=0) > 0]
            if counts.shape[1] < 2:
                continue
            p = float(chi2_contingency(counts).pvalue)
            if p < alpha:
                fail(
                    what,
                    f"{label}: feature {env.feature_names[f]!r} is distributed unlike the "
                    f"Env's over {n} starts (chi-square p = {p:.2g} < {alpha:g}): "
                    f"Env {counts[0].tolist()}, kernel {counts[1].tolist()}",
                )


def check_kernel(
    domain: Any,
    seeds: Sequence[int] = tuple(range(20)),
    starts: int = 1000,
    alpha: float = 1e-6,
) -> dict[str, Any]:
    """Check ``domain``'s kernel against its ``Env``; return a summary.

    ``seeds``: the ``Env`` games played in lockstep (each from an ordinary and an exploring
    start); ``starts``: resets of each compared for the start distributions; ``alpha``: the
    p-value below which a feature's start distribution differs.

    Raises:
        ContractViolation: the domain offers no kernel, or the kernel plays another game.
    """
    env = _instance(domain)
    what = f"domain {getattr(env, 'name', type(env).__name__)!r}"
    kernel = env.kernel()
    if not isinstance(kernel, Kernel):
        fail(what, f"kernel() must return an afd_bench.domains.kernel.Kernel, got {kernel!r}")
    steps = [
        _lockstep(what, env, kernel, s, exploring) for s in seeds for exploring in (False, True)
    ]
    _check_starts(what, env, kernel, starts, alpha)
    for exploring in (False, True):
        _check_episodes(what, env, kernel, max(starts // 2, 50), alpha, exploring)
    return {"episodes": len(steps), "steps": int(sum(steps))}
