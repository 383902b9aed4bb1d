"""C4.5 growing, compiled: the trees of :class:`afd_bench.trees.c45.C45Classifier`, faster.

``c45-greedy`` with ``tree="c45"`` fits a C4.5 tree per candidate subset and fold.  This
module grows the same tree as :mod:`afd_bench.trees.c45_grow` (and :mod:`.c45_prune_kernel`
prunes it as :mod:`afd_bench.trees.c45_prune` does) on integer codes, with the same
floating-point operations in the same order: the ``x log2 x`` table, class sums added row by
row (pairwise from 8 classes on, as numpy), per-attribute sums as ``np.add.reduceat`` adds
them (the first value, then the rest pairwise), the mean gain as ``np.mean``.  Compiled
recursion does not mix with caching, so the recursions of the Python code are explicit
stacks here; the order in which subtrees are grown does not matter (each depends only on its
cases and the attributes tested above it).

Nodes are rows of ``tree`` (fields below); a node's children are ``n_kids`` consecutive rows
from ``kid0``, one per code of its attribute; ``dist`` holds the class counts.
"""

from __future__ import annotations

import numba
import numpy as np

from afd_bench.trees.entropy_kernel import pairwise_sum

EPSILON = 1e-3  # C4.5's Epsilon (c45_grow.EPSILON)
# node fields: attribute (-1: leaf), first child, children, class, cases
T_FEAT, T_KID0, T_NKIDS, T_CLS, T_N = range(5)


@numba.njit(cache=True)
def _class_sums(a, C, F):
    """``c45_grow._class_sums`` of ``a`` (C x F): the sum over classes of each column."""
    out = np.empty(F, dtype=np.float64)
    if C < 8:
        for f in range(F):
            out[f] = a[0, f]
        for c in range(1, C):
            for f in range(F):
                out[f] = out[f] + a[c, f]
        return out
    col = np.empty(C, dtype=np.float64)
    for f in range(F):
        for c in range(C):
            col[c] = a[c, f]
        out[f] = pairwise_sum(col, 0, C)
    return out


@numba.njit(cache=True)
def _reduceat(a, starts, cards):
    """``np.add.reduceat(a, starts)`` for segments of ``cards`` values: first + pairwise rest."""
    out = np.empty(starts.shape[0], dtype=np.float64)
    for f in range(starts.shape[0]):
        out[f] = a[starts[f]] + pairwise_sum(a, starts[f] + 1, cards[f] - 1)
    return out


@numba.njit(cache=True)
def best_attribute(counts, dist, starts, cards, m, xlx, tested, in_average, variant):
    """``Grower._best``: the active position C4.5 splits on, or -1 (``counts``: C x values)."""
    C, F = counts.shape
    fa = starts.shape[0]
    n = pairwise_sum(dist, 0, C)
    per_value = np.zeros(F, dtype=np.int64)
    for c in range(C):
        for f in range(F):
            per_value[f] += counts[c, f]
    xlx_values = np.empty(F, dtype=np.float64)
    for f in range(F):
        xlx_values[f] = xlx[per_value[f]]
    xd = np.empty(C, dtype=np.float64)
    for c in range(C):
        xd[c] = xlx[np.int64(dist[c])]
    xn = xlx[np.int64(n)]
    base = (xn - pairwise_sum(xd, 0, C)) / n
    xc = np.empty((C, F), dtype=np.float64)
    for c in range(C):
        for f in range(F):
            xc[c, f] = xlx[counts[c, f]]
    sums = _class_sums(xc, C, F)
    diff = np.empty(F, dtype=np.float64)
    for f in range(F):
        diff[f] = xlx_values[f] - sums[f]
    info = _reduceat(diff, starts, cards)
    split_sum = _reduceat(xlx_values, starts, cards)
    gain = np.empty(fa, dtype=np.float64)
    split = np.empty(fa, dtype=np.float64)
    ratio = np.zeros(fa, dtype=np.float64)
    valid = np.zeros(fa, dtype=np.bool_)
    for a in range(fa):
        gain[a] = base - info[a] / n
        split[a] = (xn - split_sum[a]) / n
        if split[a] > 0:
            ratio[a] = gain[a] / split[a]
        big = 0
        for f in range(starts[a], starts[a] + cards[a]):
            if per_value[f] >= m:
                big += 1
        valid[a] = big >= 2 and not tested[a]
    chosen = np.empty(fa, dtype=np.float64)
    k = 0
    for a in range(fa):
        if valid[a] and in_average[a]:
            chosen[k] = gain[a]
            k += 1
    if k == 0:
        return -1
    avg = pairwise_sum(chosen, 0, k) / k
    found, top = -1, 0.0
    if variant == 1:  # Quinlan's program: the first highest ratio above -Epsilon
        best, at = -np.inf, -1
        for a in range(fa):
            ok = valid[a] and gain[a] >= avg - EPSILON and split[a] > EPSILON
            r = ratio[a] if ok else -np.inf
            if at < 0 or r > best:
                best, at = r, a
        if best > -EPSILON:
            return at
        return -1
    for a in range(fa):  # J48: a later attribute must beat the best by more than 1e-6
        if valid[a] and gain[a] >= avg - EPSILON and ratio[a] - top > 1e-6:
            found, top = a, ratio[a]
    return found


@numba.njit(cache=True)
def _counts(z, y, pool, lo, hi, C, F):
    """``Grower._counts`` of the cases ``pool[lo:hi]``: class counts per (attribute, code)."""
    out = np.zeros((C, F), dtype=np.int64)
    for q in range(lo, hi):
        i = pool[q]
        row = z[i]
        yi = y[i]
        for a in range(row.shape[0]):
            out[yi, row[a]] += 1
    return out


@numba.njit(cache=True)
def _stops(dist, n, depth, m, n_active, max_depth):
    top = dist[0]
    for c in range(1, dist.shape[0]):
        if dist[c] > top:
            top = dist[c]
    return top == n or n < 2 * m or n_active == 0 or (max_depth >= 0 and depth >= max_depth)


@numba.njit(cache=True)
def grow(codes, y, C, n_values, m, max_depth, variant, xlx):
    """``Grower.grow`` from all cases: (tree rows, class counts, training errors).

    ``xlx`` tabulates ``c45_grow._xlog2x`` of 0..n (computed by numpy, as the grower does).

    Grown nodes are numbered in creation order, children after their parent, so a pass in
    reverse order settles every subtree before its parent ("no worse off with a leaf").
    """
    n = codes.shape[0]
    active = np.flatnonzero(n_values > 1)
    fa = active.shape[0]
    cards = n_values[active].astype(np.int64)
    starts = np.zeros(fa, dtype=np.int64)
    for a in range(1, fa):
        starts[a] = starts[a - 1] + cards[a - 1]
    F = int(cards.sum())
    z = np.empty((n, fa), dtype=np.int64)
    for i in range(n):
        for a in range(fa):
            z[i, a] = codes[i, active[a]] + starts[a]
    many = np.empty(fa, dtype=np.bool_)
    for a in range(fa):
        many[a] = cards[a] >= 0.3 * n
    in_average = ~many if not many.all() else np.ones(fa, dtype=np.bool_)
    kmax = max(int(n_values.max()) if n_values.shape[0] else 1, 1)
    cap = 1 + max(n - 1, 0) * kmax
    tree = np.full((cap, 5), -1, dtype=np.int64)
    dist = np.zeros((cap, C), dtype=np.float64)
    errors = np.zeros(cap, dtype=np.float64)
    parent = np.full(cap, -1, dtype=np.int64)
    split_at = np.full(cap, -1, dtype=np.int64)  # active position the node splits on
    lo = np.zeros(cap, dtype=np.int64)
    hi = np.zeros(cap, dtype=np.int64)
    depth = np.zeros(cap, dtype=np.int64)
    pool = np.arange(n)
    scratch = np.empty(n, dtype=np.int64)
    # counts known from the parent (histogram subtraction), by node, while pending
    kslot = np.full(cap, -1, dtype=np.int64)
    kpool = np.empty((8, C, F), dtype=np.int64)
    kfree = [np.int64(u) for u in range(7, -1, -1)]
    for i in range(n):
        dist[0, y[i]] += 1.0
    tree[0, T_N], lo[0], hi[0] = n, 0, n
    n_nodes = 1
    stack = [0]
    tested = np.zeros(fa, dtype=np.bool_)
    while len(stack):
        v = stack.pop()
        nv = hi[v] - lo[v]
        cls = 0
        for c in range(1, C):
            if dist[v, c] > dist[v, cls]:
                cls = c
        tree[v, T_CLS] = cls
        errors[v] = nv - dist[v, cls] if nv else 0.0
        if kslot[v] >= 0:
            counts = kpool[kslot[v]].copy()
            kfree.append(kslot[v])
            kslot[v] = -1
        elif nv == 0 or _stops(dist[v], nv, depth[v], m, fa, max_depth):
            continue
        else:
            counts = _counts(z, y, pool, lo[v], hi[v], C, F)
        if nv == 0 or _stops(dist[v], nv, depth[v], m, fa, max_depth):
            continue
        tested[:] = False
        u = v
        while parent[u] >= 0:
            u = parent[u]
            tested[split_at[u]] = True
        pos = best_attribute(counts, dist[v], starts, cards, m, xlx, tested, in_average, variant)
        if pos < 0:
            continue
        feature = active[pos]
        k = n_values[feature]
        # the cases by code, stable (as argsort(kind="stable") orders them)
        sizes = np.zeros(k, dtype=np.int64)
        for q in range(lo[v], hi[v]):
            sizes[codes[pool[q], feature]] += 1
        at = np.zeros(k, dtype=np.int64)
        for t in range(1, k):
            at[t] = at[t - 1] + sizes[t - 1]
        base = lo[v]
        for q in range(lo[v], hi[v]):
            i = pool[q]
            t = codes[i, feature]
            scratch[base + at[t]] = i
            at[t] += 1
        pool[lo[v] : hi[v]] = scratch[lo[v] : hi[v]]
        tree[v, T_FEAT], tree[v, T_KID0], tree[v, T_NKIDS] = feature, n_nodes, k
        split_at[v] = pos
        start = base
        big, most = 0, -1
        for t in range(k):
            w = n_nodes + t
            lo[w], hi[w] = start, start + sizes[t]
            start += sizes[t]
            parent[w], depth[w], tree[w, T_N] = v, depth[v] + 1, sizes[t]
            if sizes[t] > most:
                big, most = t, sizes[t]
        for t in range(k):
            w = n_nodes + t
            if sizes[t]:
                for q in range(lo[w], hi[w]):
                    dist[w, y[pool[q]]] += 1.0
            else:
                dist[w] = dist[v]  # an empty branch: the node's counts and class
                tree[w, T_CLS] = cls
        wb = n_nodes + big
        if not _stops(dist[wb], sizes[big], depth[v] + 1, m, fa, max_depth):
            rest = np.zeros((C, F), dtype=np.int64)
            for t in range(k):
                w = n_nodes + t
                if sizes[t] == 0:
                    continue
                if len(kfree) == 0:  # more room for pending counts
                    bigger = np.empty((2 * kpool.shape[0], C, F), dtype=np.int64)
                    bigger[: kpool.shape[0]] = kpool
                    for u in range(bigger.shape[0] - 1, kpool.shape[0] - 1, -1):
                        kfree.append(np.int64(u))
                    kpool = bigger
                kslot[w] = kfree.pop()
                if t != big:
                    kpool[kslot[w]] = _counts(z, y, pool, lo[w], hi[w], C, F)
                    rest += kpool[kslot[w]]
            kpool[kslot[wb]] = counts - rest
        for t in range(k - 1, -1, -1):
            w = n_nodes + t
            if sizes[t]:
                stack.append(w)
        n_nodes += k
    # no worse off with a leaf: undo splits that make no fewer training errors
    for v in range(n_nodes - 1, -1, -1):
        if tree[v, T_FEAT] < 0:
            continue
        k0, k = tree[v, T_KID0], tree[v, T_NKIDS]
        total = errors[k0]
        for t in range(1, k):
            total = total + errors[k0 + t]
        if total < errors[v] - EPSILON:
            errors[v] = total
        else:
            tree[v, T_FEAT], tree[v, T_KID0], tree[v, T_NKIDS] = -1, -1, -1
    return tree[:n_nodes].copy(), dist[:n_nodes].copy(), errors[:n_nodes].copy()
