"""C4.5 pruning and prediction, compiled: :mod:`afd_bench.trees.c45_prune` on the grown arrays.

``prune`` runs ``Pruner._prune`` (subtree replacement and raising, raised branches pruned
again on their new cases) and ``_what_if`` as an explicit stack of frames, each with the
state the recursive Python code keeps in its locals, so that every estimate is added in the
same order; ``add_errors`` is ``c45_prune.add_errors`` line for line (``math`` functions are
the C library's in both).  The tree layout is :mod:`afd_bench.trees.c45_kernel`'s.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from afd_bench.trees.c45_kernel import T_CLS, T_FEAT, T_KID0, T_N, T_NKIDS

PRUNE, WHAT_IF = 0, 1
# frame fields: kind, node, cases (pool range), again, phase, next child, order (pool start),
# largest branch, its size, cases seen, pool top on entry, class; and the float fields
F_KIND, F_NODE, F_LO, F_HI, F_AGAIN, F_PHASE, F_V = range(7)
F_ORD, F_LARGE, F_MOST, F_BEGIN, F_TOP, F_CLS = range(7, 13)
G_TREE, G_LEAF, G_BRANCH = range(3)


@numba.njit(cache=True)
def _add_errors_at_least_one(n, e, cf, z, variant, coeff):
    """``add_errors`` for ``e >= 0.9999``."""
    if variant == 0:
        if e + 0.5 >= n:
            return max(n - e, 0.0)
        f = (e + 0.5) / n
        r = (f + z * z / (2 * n) + z * math.sqrt(f / n - f * f / n + z * z / (4 * n * n))) / (
            1 + z * z / n
        )
        return r * n - e
    if e + 0.5 >= n:
        return 0.67 * (n - e)
    pr = (
        e + 0.5 + coeff / 2 + math.sqrt(coeff * ((e + 0.5) * (1 - (e + 0.5) / n) + coeff / 4))
    ) / (n + coeff)
    return n * pr - e


@numba.njit(cache=True)
def add_errors(n, e, cf, z, variant, coeff):
    """``c45_prune.add_errors`` (``z``: J48's deviate, ``coeff``: C4.5's squared one)."""
    if n <= 0:
        return 0.0
    if e < 1e-6:
        return n * (1.0 - math.exp(math.log(cf) / n))
    if e < 0.9999:
        base = n * (1.0 - math.exp(math.log(cf) / n))
        return base + e * (_add_errors_at_least_one(n, 1.0, cf, z, variant, coeff) - base)
    return _add_errors_at_least_one(n, e, cf, z, variant, coeff)


@numba.njit(cache=True)
def _leaf(counts, n, cls, cf, z, variant, coeff):
    """``Pruner._leaf``: a leaf's class and pessimistic errors on ``n`` cases."""
    top = counts[0]
    for c in range(1, counts.shape[0]):
        if counts[c] > top:
            top = counts[c]
    if not (variant == 1 and counts[cls] >= top):
        for c in range(counts.shape[0]):
            if counts[c] == top:
                cls = c
                break
    e = float(n - counts[cls])
    return cls, e + add_errors(n, e, cf, z, variant, coeff)


@numba.njit(cache=True)
def _by_branch(codes, y, pool, lo, hi, feature, k, C, out_order):
    """Class counts per branch of the cases ``pool[lo:hi]``, and the cases sorted by branch."""
    rows = np.zeros((k, C), dtype=np.int64)
    sizes = np.zeros(k, dtype=np.int64)
    for q in range(lo, hi):
        i = pool[q]
        t = codes[i, feature]
        rows[t, y[i]] += 1
        sizes[t] += 1
    at = np.zeros(k, dtype=np.int64)
    for t in range(1, k):
        at[t] = at[t - 1] + sizes[t - 1]
    for q in range(lo, hi):
        i = pool[q]
        t = codes[i, feature]
        out_order[at[t]] = i
        at[t] += 1
    return rows, sizes


@numba.njit(cache=True)
def _split_frame(codes, y, pool, top, lo, hi, tree, node, nidx, C, f, fr, fsizes, frows):
    """Sort frame ``f``'s cases ``pool[lo:hi]`` by ``node``'s branch into ``pool[top:]``.

    The frame keeps where they start (``F_ORD``) and each branch's size and class counts;
    ``pool`` grows when full.  Returns the pool and its new top.
    """
    k = tree[node, T_NKIDS]
    if top + nidx > pool.shape[0]:
        bigger = np.empty(2 * pool.shape[0] + nidx, dtype=np.int64)
        bigger[:top] = pool[:top]
        pool = bigger
    rows, sizes = _by_branch(
        codes, y, pool, lo, hi, tree[node, T_FEAT], k, C, pool[top : top + nidx]
    )
    fr[f, F_ORD] = top
    for t in range(k):
        fsizes[f, t] = sizes[t]
        for c in range(C):
            frows[f, t, c] = rows[t, c]
    return pool, top + nidx


@numba.njit(cache=True)
def prune(tree, dist, errors, codes, y, C, cf, z, variant, coeff, raising):
    """``Pruner.prune(root, all cases)`` on the grown arrays, in place."""
    n = codes.shape[0]
    kmax = max(1, int(tree[:, T_NKIDS].max()))
    pool = np.empty(4 * n + 16, dtype=np.int64)
    pool[:n] = np.arange(n)
    top = n
    cap = 64
    fr = np.zeros((cap, 13), dtype=np.int64)
    fg = np.zeros((cap, 3), dtype=np.float64)
    fdist = np.zeros((cap, C), dtype=np.float64)
    frows = np.zeros((cap, kmax, C), dtype=np.float64)
    fsizes = np.zeros((cap, kmax), dtype=np.int64)
    fr[0, F_KIND], fr[0, F_NODE], fr[0, F_LO], fr[0, F_HI] = PRUNE, 0, 0, n
    for i in range(n):
        fdist[0, y[i]] += 1.0
    nf = 1
    rv = 0.0
    returned = False
    while nf > 0:
        f = nf - 1
        node = fr[f, F_NODE]
        lo, hi = fr[f, F_LO], fr[f, F_HI]
        nidx = hi - lo
        if fr[f, F_KIND] == PRUNE:
            phase = fr[f, F_PHASE]
            if phase == 0:
                fr[f, F_TOP] = top
                if nidx == 0:
                    rv, returned, nf = 0.0, True, nf - 1
                    continue
                if fr[f, F_AGAIN] and nidx == tree[node, T_N]:
                    rv, returned, nf = errors[node], True, nf - 1
                    continue
                cls, leaf = _leaf(fdist[f], nidx, tree[node, T_CLS], cf, z, variant, coeff)
                dist[node] = fdist[f]
                tree[node, T_CLS], tree[node, T_N] = cls, nidx
                fr[f, F_CLS] = cls
                fg[f, G_LEAF] = leaf
                if tree[node, T_FEAT] < 0:
                    errors[node] = leaf
                    rv, returned, nf = leaf, True, nf - 1
                    continue
                pool, top = _split_frame(
                    codes, y, pool, top, lo, hi, tree, node, nidx, C, f, fr, fsizes, frows
                )
                fg[f, G_TREE] = 0.0
                fr[f, F_LARGE], fr[f, F_MOST], fr[f, F_BEGIN], fr[f, F_V] = 0, -1, 0, 0
                fr[f, F_PHASE] = 1
                returned = False
                continue
            if phase == 1:  # the children, in order
                if returned:
                    fg[f, G_TREE] += rv
                    returned = False
                k = tree[node, T_NKIDS]
                pushed = False
                while fr[f, F_V] < k:
                    v = fr[f, F_V]
                    start = fr[f, F_BEGIN]
                    fr[f, F_BEGIN] += fsizes[f, v]
                    fr[f, F_V] += 1
                    child = tree[node, T_KID0] + v
                    if fsizes[f, v]:
                        if fsizes[f, v] >= fr[f, F_MOST]:  # the last of equally large ones
                            fr[f, F_LARGE], fr[f, F_MOST] = v, fsizes[f, v]
                        fr, fg, fdist, frows, fsizes = _frames(fr, fg, fdist, frows, fsizes, nf)
                        nf = _push(fr, fg, fdist, frows, fsizes, nf, PRUNE, child,
                                   fr[f, F_ORD] + start, fr[f, F_ORD] + fr[f, F_BEGIN],
                                   fr[f, F_AGAIN], frows[f, v])  # fmt: skip
                        pushed = True
                        break
                    if variant == 0:  # J48: an empty leaf follows its parent
                        dist[child] = fdist[f]
                        tree[child, T_CLS] = fr[f, F_CLS]
                if pushed:
                    continue
                fg[f, G_BRANCH] = np.inf
                fr[f, F_PHASE] = 3
                if raising:
                    large = fr[f, F_LARGE]
                    big = tree[node, T_KID0] + large
                    start = 0
                    for t in range(large):
                        start += fsizes[f, t]
                    if tree[big, T_FEAT] < 0:  # a leaf: it would hold the node's counts
                        fg[f, G_BRANCH] = _leaf(
                            fdist[f], nidx, tree[big, T_CLS], cf, z, variant, coeff
                        )[1]
                    else:
                        o = fr[f, F_ORD]
                        end = start + fr[f, F_MOST]
                        m = nidx - (end - start)
                        if top + m > pool.shape[0]:
                            bigger = np.empty(2 * pool.shape[0] + m, dtype=np.int64)
                            bigger[:top] = pool[:top]
                            pool = bigger
                        pool[top : top + start] = pool[o : o + start]
                        pool[top + start : top + m] = pool[o + end : o + nidx]
                        fr[f, F_PHASE] = 2
                        fr, fg, fdist, frows, fsizes = _frames(fr, fg, fdist, frows, fsizes, nf)
                        nf = _push(fr, fg, fdist, frows, fsizes, nf, WHAT_IF, big, top,
                                   top + m, 0, fdist[f])  # fmt: skip
                        top += m
                        continue
                returned = False
                continue
            if phase == 2:  # the raised branch's estimate came back
                fg[f, G_BRANCH] = rv
                returned = False
                fr[f, F_PHASE] = 3
                continue
            if phase == 3:  # decide
                leaf, tree_e, branch = fg[f, G_LEAF], fg[f, G_TREE], fg[f, G_BRANCH]
                if leaf <= branch + 0.1 and leaf <= tree_e + 0.1:
                    tree[node, T_FEAT], tree[node, T_KID0], tree[node, T_NKIDS] = -1, -1, -1
                    errors[node] = leaf
                    top = fr[f, F_TOP]
                    rv, returned, nf = leaf, True, nf - 1
                    continue
                if branch <= tree_e + 0.1:
                    raised = tree[node, T_KID0] + fr[f, F_LARGE]
                    fr[f, F_PHASE] = 4
                    fr, fg, fdist, frows, fsizes = _frames(fr, fg, fdist, frows, fsizes, nf)
                    nf = _push(fr, fg, fdist, frows, fsizes, nf, PRUNE, raised, lo, hi, 1,
                               fdist[f])  # fmt: skip
                    continue
                errors[node] = tree_e
                top = fr[f, F_TOP]
                rv, returned, nf = tree_e, True, nf - 1
                continue
            # phase 4: the raised branch, pruned again on all the node's cases, replaces it
            raised = tree[node, T_KID0] + fr[f, F_LARGE]
            tree[node, T_FEAT] = tree[raised, T_FEAT]
            tree[node, T_KID0] = tree[raised, T_KID0]
            tree[node, T_NKIDS] = tree[raised, T_NKIDS]
            dist[node] = dist[raised]
            tree[node, T_CLS], tree[node, T_N] = tree[raised, T_CLS], tree[raised, T_N]
            errors[node] = errors[raised]
            top = fr[f, F_TOP]
            rv, returned, nf = errors[node], True, nf - 1
            continue
        # WHAT_IF: estimated errors of the pruned subtree on its cases plus pool[lo:hi]
        phase = fr[f, F_PHASE]
        if phase == 0:
            fr[f, F_TOP] = top
            if nidx == 0:
                rv, returned, nf = errors[node], True, nf - 1
                continue
            if tree[node, T_FEAT] < 0:
                extra = np.zeros(C, dtype=np.int64)
                for q in range(lo, hi):
                    extra[y[pool[q]]] += 1
                rv = _leaf_plus(tree, dist, node, extra, C, cf, z, variant, coeff)
                returned, nf = True, nf - 1
                continue
            pool, top = _split_frame(
                codes, y, pool, top, lo, hi, tree, node, nidx, C, f, fr, fsizes, frows
            )
            fg[f, G_TREE] = 0.0
            fr[f, F_BEGIN], fr[f, F_V], fr[f, F_PHASE] = 0, 0, 1
            returned = False
            continue
        if returned:
            fg[f, G_TREE] += rv
            returned = False
        k = tree[node, T_NKIDS]
        pushed = False
        while fr[f, F_V] < k:
            v = fr[f, F_V]
            start = fr[f, F_BEGIN]
            fr[f, F_BEGIN] += fsizes[f, v]
            fr[f, F_V] += 1
            child = tree[node, T_KID0] + v
            if fsizes[f, v] == 0:
                if tree[child, T_N]:
                    fg[f, G_TREE] += errors[child]
            elif tree[child, T_FEAT] < 0:
                extra = np.empty(C, dtype=np.int64)
                for c in range(C):
                    extra[c] = np.int64(frows[f, v, c])
                fg[f, G_TREE] += _leaf_plus(tree, dist, child, extra, C, cf, z, variant, coeff)
            else:
                o = fr[f, F_ORD]
                fr, fg, fdist, frows, fsizes = _frames(fr, fg, fdist, frows, fsizes, nf)
                nf = _push(fr, fg, fdist, frows, fsizes, nf, WHAT_IF, child, o + start,
                           o + fr[f, F_BEGIN], 0, fdist[f])  # fmt: skip
                pushed = True
                break
        if pushed:
            continue
        top = fr[f, F_TOP]
        rv, returned, nf = fg[f, G_TREE], True, nf - 1


@numba.njit(cache=True)
def _leaf_plus(tree, dist, leaf, extra, C, cf, z, variant, coeff):
    """``Pruner._leaf_plus``: errors of ``leaf`` on its cases plus cases of counts ``extra``."""
    counts = np.empty(C, dtype=np.float64)
    more = 0
    for c in range(C):
        own = dist[leaf, c] if tree[leaf, T_N] else 0.0
        counts[c] = own + extra[c]
        more += extra[c]
    return _leaf(counts, tree[leaf, T_N] + more, tree[leaf, T_CLS], cf, z, variant, coeff)[1]


@numba.njit(cache=True)
def _push(fr, fg, fdist, frows, fsizes, nf, kind, node, lo, hi, again, d):
    """Fill frame ``nf`` (``_frames`` made room for it) and count it."""
    fr[nf, :] = 0
    fr[nf, F_KIND], fr[nf, F_NODE], fr[nf, F_LO], fr[nf, F_HI] = kind, node, lo, hi
    fr[nf, F_AGAIN] = again
    fdist[nf] = d
    return nf + 1


@numba.njit(cache=True)
def _frames(fr, fg, fdist, frows, fsizes, nf):
    """The frame arrays, with room for frame ``nf``."""
    if nf < fr.shape[0]:
        return fr, fg, fdist, frows, fsizes
    cap = 2 * fr.shape[0]
    fr2 = np.zeros((cap, fr.shape[1]), dtype=np.int64)
    fr2[:nf] = fr[:nf]
    fg2 = np.zeros((cap, fg.shape[1]), dtype=np.float64)
    fg2[:nf] = fg[:nf]
    fd2 = np.zeros((cap, fdist.shape[1]), dtype=np.float64)
    fd2[:nf] = fdist[:nf]
    frw2 = np.zeros((cap, frows.shape[1], frows.shape[2]), dtype=np.float64)
    frw2[:nf] = frows[:nf]
    fs2 = np.zeros((cap, fsizes.shape[1]), dtype=np.int64)
    fs2[:nf] = fsizes[:nf]
    return fr2, fg2, fd2, frw2, fs2


@numba.njit(cache=True)
def predict_correct(tree, codes, n_values, y):
    """Test cases ``codes`` (-1: a value not seen in training) the tree predicts as ``y``."""
    correct = 0
    for i in range(codes.shape[0]):
        v = 0
        while tree[v, T_FEAT] >= 0:
            c = codes[i, tree[v, T_FEAT]]
            if c < 0 or c >= tree[v, T_NKIDS]:
                break
            v = tree[v, T_KID0] + c
        if tree[v, T_CLS] == y[i]:
            correct += 1
    return correct
