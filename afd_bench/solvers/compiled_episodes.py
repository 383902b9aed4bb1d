"""Whole episodes in compiled code: Monte Carlo, Q-learning, Sarsa(lambda), greedy evaluation.

Each function plays episodes of a domain's kernel (``afd_bench.domains.kernel``, passed as
first-class functions) on a ``CompiledTable`` (``solvers.compiled_table``), with the same
rules as the Python solvers it stands for -- their module docstrings are the specification
(first-visit averages, termination vs truncation, exploration, random tie-breaking; greedy
evaluation plays the lowest action on ties and in unseen states).  A training batch returns
``(episodes, steps)`` it played: it stops at its episode count, once ``steps_left`` steps are
used (checked between episodes, as the Python loop does; -1: no limit), or early when a
hashed table may need more rows than it has (the caller grows it and calls again).
Random draws come from numba's generator, seeded by the caller for each call.
"""

from __future__ import annotations

import numba
import numpy as np
from numba import types

from afd_bench.domains.kernel import OBSERVE_FN, RESET_FN, RUNNING, STATUS, STEP_FN, SUCCESS
from afd_bench.solvers.compiled_table import CAPACITY, DENSE, MAX_ENTRIES, ROWS, find_row, state_key

I64 = types.int64[::1]
F64 = types.float64[::1]
Q2 = types.float64[:, ::1]
N2 = types.int64[:, ::1]
B = types.boolean
INT = types.int64
F = types.float64
#: the arguments every function takes: the kernel, its state, and the table
_KERNEL_TABLE = (RESET_FN, STEP_FN, OBSERVE_FN, I64, I64, I64, I64, B, I64, I64, I64, Q2)


@numba.njit(cache=True, inline="always")
def _greedy(qrow):
    """The best action, ties broken uniformly at random."""
    best, count, first = qrow[0], 1, 0
    for a in range(1, qrow.size):
        if qrow[a] > best:
            best, count, first = qrow[a], 1, a
        elif qrow[a] == best:
            count += 1
    if count == 1:
        return first
    k = np.random.randint(0, count)
    for a in range(first, qrow.size):
        if qrow[a] == best:
            if k == 0:
                return a
            k -= 1
    return first


@numba.njit(cache=True, inline="always")
def _row(observe, s, feats, buf, radix, exact, meta, slots, keys, create):
    observe(s, feats, buf)
    return find_row(state_key(buf, radix, exact), meta, slots, keys, create)


@numba.njit(cache=True, inline="always")
def _must_grow(meta, room):
    return (
        meta[DENSE] == 0
        and meta[ROWS] + room > meta[CAPACITY]
        and meta[CAPACITY] < meta[MAX_ENTRIES]
    )


@numba.njit(cache=True, inline="always")
def _epsilon(eps, decay, eps_min, i):
    return max(eps_min, eps * decay**i)


@numba.njit(cache=True, inline="always")
def _prior_index(prior_rows, r):
    """Where row ``r`` is among the sorted ``prior_rows`` (-1: no prior for it)."""
    if prior_rows.size == 0 or r < 0:
        return -1
    i = np.searchsorted(prior_rows, r)
    if i < prior_rows.size and prior_rows[i] == r:
        return i
    return -1


@numba.njit(cache=True, inline="always")
def _draw(counts):
    """An action drawn with probability proportional to ``counts`` (whole numbers, not all 0)."""
    u = np.random.random() * counts.sum()
    last = 0
    for a in range(counts.size):
        if counts[a] > 0.0:
            last = a
            u -= counts[a]
            if u < 0.0:
                return a
    return last


@numba.njit(
    (*_KERNEL_TABLE, N2, N2, F, B, F, INT, INT, INT, INT, INT, I64, I64, F64, I64, Q2, Q2, F, F),
    cache=True,
)
def mc_batch(
    reset, step, observe, s, feats, buf, radix, exact, meta, slots, keys, q, n, aux,
    gamma, exploring, epsilon, start, episodes, steps_left, room, seed, rows, acts, rewards,
    prior_rows, prior_counts, prior_weights, explore, decay,
):  # fmt: skip
    """Monte Carlo control with exploring starts (``solvers.monte_carlo``); (episodes, steps).

    The demonstrations' prior of ``mc-prior`` (``solvers.demo_prior``): in the table rows
    ``prior_rows`` (sorted), an exploratory action is drawn from ``prior_counts`` with
    probability ``explore * decay**episode``, and a first-visit average counts the pair's
    ``prior_weights`` as returns already seen.  ``mc`` passes no rows: plain Monte Carlo.
    """
    np.random.seed(seed)
    n_actions = q.shape[1]
    first = np.zeros(rows.size, dtype=np.bool_)  # first visits of the episode's pairs
    done = total = 0
    while done < episodes and (steps_left < 0 or total < steps_left):
        if _must_grow(meta, room):
            break
        guide = _epsilon(explore, decay, 0.0, start + done)
        reset(s, exploring)
        t = 0
        while True:
            r = _row(observe, s, feats, buf, radix, exact, meta, slots, keys, True)
            k = _prior_index(prior_rows, r)
            if (t == 0 and exploring) or r < 0:
                a = np.random.randint(0, n_actions)
            elif k >= 0 and guide > 0.0 and np.random.random() < guide:
                a = _draw(prior_counts[k])
            elif epsilon > 0.0 and np.random.random() < epsilon:
                a = np.random.randint(0, n_actions)
            else:
                a = _greedy(q[r])
            rewards[t] = step(s, a)
            rows[t], acts[t] = r, a
            t += 1
            if s[STATUS] != RUNNING or t == rows.size:  # a kernel past max_steps: cut here
                break
        done += 1
        stamp = start + done  # marks this episode's first visits in ``aux`` (never 0)
        for i in range(t):
            r = rows[i]
            first[i] = r >= 0 and aux[r, acts[i]] != stamp
            if first[i]:
                aux[r, acts[i]] = stamp
        g = 0.0
        for i in range(t - 1, -1, -1):
            g = rewards[i] + gamma * g
            if first[i]:
                r, a = rows[i], acts[i]
                n[r, a] += 1
                k = _prior_index(prior_rows, r)
                if k >= 0:
                    q[r, a] += (g - q[r, a]) / (n[r, a] + prior_weights[k, a])
                else:
                    q[r, a] += (g - q[r, a]) / n[r, a]
        total += t
    return done, total


@numba.njit((*_KERNEL_TABLE, N2, F, F, F, F, F, F, B, INT, INT, INT, INT, INT), cache=True)
def q_batch(
    reset, step, observe, s, feats, buf, radix, exact, meta, slots, keys, q, n,
    gamma, alpha, eps, decay, eps_min, init, exploring, start, episodes, steps_left, room, seed,
):  # fmt: skip
    """One-step Q-learning (``solvers.q_learning``); returns (episodes, steps)."""
    np.random.seed(seed)
    n_actions = q.shape[1]
    done = total = 0
    while done < episodes and (steps_left < 0 or total < steps_left):
        if _must_grow(meta, room):
            break
        e = _epsilon(eps, decay, eps_min, start + done)
        reset(s, exploring)
        r = _row(observe, s, feats, buf, radix, exact, meta, slots, keys, True)
        while True:
            if r < 0 or np.random.random() < e:
                a = np.random.randint(0, n_actions)
            else:
                a = _greedy(q[r])
            reward = step(s, a)
            total += 1
            status = s[STATUS]
            r2 = -1
            if status == 1:  # terminated: the terminal state is worth nothing
                target = reward
            else:
                r2 = _row(observe, s, feats, buf, radix, exact, meta, slots, keys, status == 0)
                target = reward + gamma * (q[r2].max() if r2 >= 0 else init)
            if r >= 0:
                q[r, a] += alpha * (target - q[r, a])
                n[r, a] += 1
            if status != RUNNING:
                break
            r = r2
        done += 1
    return done, total


@numba.njit(cache=True, inline="always")
def _policy(q, r, e, n_actions):
    if r < 0 or np.random.random() < e:
        return np.random.randint(0, n_actions)
    return _greedy(q[r])


@numba.njit((*_KERNEL_TABLE, N2, F, F, F, F, F, F, F, B, F, INT, INT, INT, INT, INT), cache=True)
def sarsa_batch(
    reset, step, observe, s, feats, buf, radix, exact, meta, slots, keys, q, n,
    gamma, alpha, lam, eps, decay, eps_min, init, replacing, cutoff,
    start, episodes, steps_left, room, seed,
):  # fmt: skip
    """Sarsa(lambda) with traces above ``cutoff`` (``solvers.sarsa_lambda``); (episodes, steps)."""
    np.random.seed(seed)
    n_actions = q.shape[1]
    fade = gamma * lam
    trace_r = np.empty(room + 1, dtype=np.int64)  # at most one new pair a step
    trace_a = np.empty(room + 1, dtype=np.int64)
    trace_e = np.empty(room + 1)
    done = total = 0
    while done < episodes and (steps_left < 0 or total < steps_left):
        if _must_grow(meta, room):
            break
        e = _epsilon(eps, decay, eps_min, start + done)
        m = 0
        reset(s, False)
        r = _row(observe, s, feats, buf, radix, exact, meta, slots, keys, True)
        a = _policy(q, r, e, n_actions)
        while True:
            reward = step(s, a)
            total += 1
            status = s[STATUS]
            here = q[r, a] if r >= 0 else init
            r2 = a2 = -1
            if status == 1:
                delta = reward - here
            else:
                r2 = _row(observe, s, feats, buf, radix, exact, meta, slots, keys, True)
                a2 = _policy(q, r2, e, n_actions)
                delta = reward + gamma * (q[r2, a2] if r2 >= 0 else init) - here
            if r >= 0:
                n[r, a] += 1
                j = 0
                while j < m and not (trace_r[j] == r and trace_a[j] == a):
                    j += 1
                if j == m:
                    trace_r[m], trace_a[m], trace_e[m] = r, a, 0.0
                    m += 1
                trace_e[j] = 1.0 if replacing else trace_e[j] + 1.0
            j = 0
            while j < m:
                q[trace_r[j], trace_a[j]] += alpha * delta * trace_e[j]
                trace_e[j] *= fade
                if trace_e[j] < cutoff:  # drop a faded pair: move the last one here
                    m -= 1
                    trace_r[j], trace_a[j], trace_e[j] = trace_r[m], trace_a[m], trace_e[m]
                else:
                    j += 1
            if status != RUNNING:
                break
            r, a = r2, a2
        done += 1
    return done, total


@numba.njit((*_KERNEL_TABLE, I64, F64, I64), cache=True)
def evaluate_greedy(
    reset, step, observe, s, feats, buf, radix, exact, meta, slots, keys, q, seeds, returns,
    success,
):  # fmt: skip
    """Play the table's greedy policy once per seed (ties and unseen states: the lowest action)."""
    total = 0
    for i in range(seeds.size):
        np.random.seed(seeds[i])
        reset(s, False)
        g = 0.0
        while True:
            r = _row(observe, s, feats, buf, radix, exact, meta, slots, keys, False)
            a = 0 if r < 0 else np.argmax(q[r])
            g += step(s, a)
            total += 1
            if s[STATUS] != RUNNING:
                break
        returns[i] = g
        success[i] = s[SUCCESS]
    return total
