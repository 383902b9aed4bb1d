"""Compiled kernels of the entropy trees' fast path (:mod:`afd_bench.trees.entropy`).

The memo of one fold lives in plain arrays (``Memo`` in :mod:`afd_bench.trees.entropy`):
a row of ``node`` per node (fields below), the class counts ``ntot``, a linked list of
children per node in ``kids`` (one entry per feature split on), and pools for the nodes'
training and test samples, their remembered rankings and their histograms.  A kernel that
runs out of room returns the code of the full pool before it changes anything it cannot
undo; the caller enlarges that pool and calls again (walking the memo is idempotent).

The arithmetic is the numpy code's of :class:`afd_bench.trees.entropy.TreeData`, operation
for operation (element-wise IEEE 754, the ``n log n`` table, sums over classes in numpy's
pairwise order), so the scores, rankings and trees are the same bit for bit.
"""

from __future__ import annotations

import numba
import numpy as np

# node fields
TR_OFF, TR_LEN, TE_OFF, TE_LEN, DEPTH, CORRECT, LEAF, RK_OFF, RK_LEN, MORE, KIDS, HSLOT = range(12)
N_FIELDS = 12
# kid entry fields: feature, left child, right child, next entry of the same node
K_FEAT, K_LEFT, K_RIGHT, K_NEXT = range(4)
# counters
M_NODES, M_KIDS, M_TR, M_TE, M_RK, M_HIST, M_CLOCK = range(7)
N_COUNTERS = 7
# status codes: done, or which pool is full
OK, FULL_NODES, FULL_KIDS, FULL_TR, FULL_TE, FULL_RK, FULL_SLOTS = range(7)
# params: code count V, classes C, min_samples_leaf, max_depth (-1: none), remembered features,
# smallest node whose histogram is kept between walks
P_V, P_C, P_MSL, P_DEPTH, P_TOP, P_KEEP = range(6)
# histogram slot fields: owner node, state, last use
S_NODE, S_STATE, S_TIME = range(3)
FREE, WALK, KEPT, PINNED = range(4)


@numba.njit(cache=True)
def _block_sum(a, lo, n):
    """The sum of at most 128 numbers as numpy adds them: in order, or in 8 interleaved sums."""
    if n < 8:
        r = -0.0
        for i in range(lo, lo + n):
            r += a[i]
        return r
    r = a[lo : lo + 8].copy()
    i = 8
    m = n - n % 8
    while i < m:
        for k in range(8):
            r[k] += a[lo + i + k]
        i += 8
    res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]))
    while i < n:
        res += a[lo + i]
        i += 1
    return res


@numba.njit(cache=True)
def pairwise_sum(a, lo, n):
    """``a[lo:lo + n].sum()`` exactly as numpy adds it: halves (multiples of 8) added pairwise.

    numpy recurses; this keeps its own stack (compiled recursion and caching do not mix).
    """
    if n <= 128:
        return _block_sum(a, lo, n)
    los = np.empty(64, dtype=np.int64)
    ns = np.empty(64, dtype=np.int64)
    stage = np.empty(64, dtype=np.int64)
    vals = np.empty(64, dtype=np.float64)
    top, nv = 0, 0
    los[0], ns[0], stage[0] = lo, n, 0
    while top >= 0:
        at, m = los[top], ns[top]
        if m <= 128:
            vals[nv] = _block_sum(a, at, m)
            nv += 1
            top -= 1
            continue
        half = m // 2
        half -= half % 8
        if stage[top] == 0:  # the first half
            stage[top] = 1
            top += 1
            los[top], ns[top], stage[top] = at, half, 0
        elif stage[top] == 1:  # then the second
            stage[top] = 2
            top += 1
            los[top], ns[top], stage[top] = at + half, m - half, 0
        else:  # then their sum
            vals[nv - 2] = vals[nv - 2] + vals[nv - 1]
            nv -= 1
            top -= 1
    return vals[0]


@numba.njit(cache=True)
def _nl_sum(nl, tot, scratch):
    """``float(nl[tot].sum())``."""
    C = tot.shape[0]
    for c in range(C):
        scratch[c] = nl[tot[c]]
    return pairwise_sum(scratch, 0, C)


@numba.njit(cache=True)
def static_leaf(tot, n, depth, params, nl, gcrit, scratch):
    """``TreeData.static_leaf``: a node no feature set can split."""
    k = 0
    for c in range(tot.shape[0]):
        if tot[c] != 0:
            k += 1
    if k <= 1 or n < 2 * params[P_MSL] or (params[P_DEPTH] >= 0 and depth >= params[P_DEPTH]):
        return True
    info = nl[n] - _nl_sum(nl, tot, scratch)
    return 2.0 * info < gcrit[k] - 1e-6


@numba.njit(cache=True)
def ranking(
    H, ACT, NACT, h, tot, n, allowed, cols, params, nl, gcrit, scratch, out_j, out_t, out_s
):
    """``TreeData.ranking`` of the histogram in slot ``h``: how many features, best first.

    Writes the features (original ids) and thresholds to ``out_j`` and ``out_t``.  Only the
    slot's columns with two codes or more at the node are scored (no other can split), and
    only thresholds where a code is present (elsewhere the score repeats the previous one,
    which the first maximum already holds).
    """
    V, C, msl = params[P_V], params[P_C], params[P_MSL]
    parent = _nl_sum(nl, tot, scratch) - nl[n]
    k = 0
    for c in range(C):
        if tot[c] != 0:
            k += 1
    crit = gcrit[k]
    Hh = H[h]
    L = np.empty(C, dtype=np.int64)
    m = 0
    for a in range(NACT[h]):
        r = ACT[h, a]
        if not allowed[cols[r]]:
            continue
        base = r * V * C
        L[:] = 0
        NL = np.int64(0)
        best = -np.inf
        best_t = 0
        for t in range(V - 1):
            here = np.int64(0)
            for c in range(C):
                x = np.int64(Hh[base + t * C + c])
                L[c] += x
                here += x
            if here == 0:
                continue  # the same split as the previous threshold
            NL += here
            NR = n - NL
            if NL < msl or NR < msl:
                continue  # -inf: never above the best
            s = -(nl[NL] + nl[NR])
            for c in range(C):
                s = s + (nl[L[c]] + nl[tot[c] - L[c]])
            if s > best:
                best = s
                best_t = t
        if not np.isfinite(best) or not 2.0 * (best - parent) >= crit:
            continue
        lo, hi = -1, V
        for t in range(best_t, -1, -1):
            if _present(Hh, base + t * C, C):
                lo = t
                break
        for t in range(best_t + 1, V):
            if _present(Hh, base + t * C, C):
                hi = t
                break
        out_j[m] = cols[r]
        out_t[m] = (lo + hi) // 2
        out_s[m] = -best
        m += 1
    order = np.argsort(out_s[:m], kind="mergesort")  # best first; ties: lowest column
    js = out_j[:m].copy()
    ts = out_t[:m].copy()
    for i in range(m):
        out_j[i] = js[order[i]]
        out_t[i] = ts[order[i]]
    return m


@numba.njit(cache=True)
def _present(Hh, at, C):
    for c in range(C):
        if Hh[at + c] > 0:
            return True
    return False


@numba.njit(cache=True)
def active(H, ACT, NACT, h, pos, npos, params):
    """Slot ``h``'s columns among ``pos[:npos]`` with two codes or more (the others: constant)."""
    V, C = params[P_V], params[P_C]
    Hh = H[h]
    k = 0
    for a in range(npos):
        r = pos[a]
        base = r * V * C
        seen = 0
        for t in range(V):
            if _present(Hh, base + t * C, C):
                seen += 1
                if seen == 2:
                    break
        if seen == 2:
            ACT[h, k] = r
            k += 1
    NACT[h] = k


@numba.njit(cache=True)
def hist(H, ACT, NACT, h, XK, SPP, SPK, MODES, y, pool, off, length, pos, npos, tot, params):
    """Class counts per (column, code) of the samples ``pool[off:off + length]`` into slot ``h``.

    The columns ``pos[:npos]`` are counted (no other is read afterwards); the slot's columns
    are then the ones of them that are not constant.  When the samples' codes other than
    their column's most frequent one (``SPP``/``SPK``, by row) are fewer than the columns to
    count, only those are counted and each column's most frequent code gets the rest of the
    node's class counts ``tot`` (integers: exact).
    """
    V, C = params[P_V], params[P_C]
    width = V * C
    Hh = H[h]
    if SPK.shape[0] < npos * (SPP.shape[0] - 1):
        Hh[:] = 0
        for q in range(off, off + length):
            i = pool[q]
            yi = y[i]
            for e in range(SPP[i], SPP[i + 1]):
                Hh[SPK[e] + yi] += 1
        for a in range(npos):
            r = pos[a]
            at = r * width + MODES[r] * C
            for c in range(C):
                rest = np.int64(0)
                for t in range(V):
                    if t != MODES[r]:
                        rest += np.int64(Hh[r * width + t * C + c])
                Hh[at + c] = tot[c] - rest
    else:
        for a in range(npos):
            r = pos[a]
            Hh[r * width : (r + 1) * width] = 0
        if npos == XK.shape[1]:
            for q in range(off, off + length):
                i = pool[q]
                yi = y[i]
                row = XK[i]
                for a in range(npos):
                    Hh[row[a] + yi] += 1
        else:
            for q in range(off, off + length):
                i = pool[q]
                yi = y[i]
                row = XK[i]
                for a in range(npos):
                    Hh[row[pos[a]] + yi] += 1
    active(H, ACT, NACT, h, pos, npos, params)


@numba.njit(cache=True)
def init_node(v, node, ntot, trpool, tepool, y, depth, params, nl, gcrit, scratch):
    """Fill node ``v``'s class counts, leaf score and static-leaf flag from its samples."""
    C = params[P_C]
    for c in range(C):
        ntot[v, c] = 0
    off, n = node[v, TR_OFF], node[v, TR_LEN]
    for q in range(off, off + n):
        ntot[v, y[trpool[q]]] += 1
    top = 0
    for c in range(1, C):
        if ntot[v, c] > ntot[v, top]:
            top = c
    correct = 0
    for q in range(node[v, TE_OFF], node[v, TE_OFF] + node[v, TE_LEN]):
        if y[tepool[q]] == top:
            correct += 1
    node[v, DEPTH] = depth
    node[v, CORRECT] = correct
    node[v, LEAF] = 1 if static_leaf(ntot[v], n, depth, params, nl, gcrit, scratch) else 0
    node[v, RK_OFF] = -1
    node[v, RK_LEN] = 0
    node[v, MORE] = 0
    node[v, KIDS] = -1
    node[v, HSLOT] = -1
