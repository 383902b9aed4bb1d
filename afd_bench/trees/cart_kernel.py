"""Compiled scikit-learn CART on integer codes, for cross-validated accuracies (see ``cart``).

One call grows the trees of several folds and counts their correct test predictions.  It
follows ``sklearn.tree``'s ``DepthFirstTreeBuilder`` and ``BestSplitter`` with the entropy
criterion step by step -- the node order, the xorshift generator and its draws, the
Fisher-Yates permutation of the features kept from node to node with its constant-feature
bookkeeping, and every floating-point operation that decides a split -- but finds each
node's class counts per (feature, value) by counting codes instead of sorting values.  To
save logarithms, candidate splits are first scored with an ``n log n`` table; only those
within ``DELTA`` of the best (far more than both scores can differ by rounding) are scored
the way scikit-learn scores them, and the first of the best of those wins, as there.
"""

from __future__ import annotations

import math

import numba
import numpy as np

EPSILON = float(np.finfo(np.float64).eps)  # sklearn.tree._tree's EPSILON
LN2 = math.log(2.0)  # sklearn.tree._utils.log(x) is ln(x) / ln(2.0): entropies in bits
DELTA = 1e-9  # relative margin of the table scores (rounding errors are below 1e-14)
# data: codes (features x samples), hist offsets, codes per feature, values by code,
# value offsets, classes, sparse row pointers, their features and keys, modes
# record fields of the depth-first stack
R_START, R_END, R_TSTART, R_TEND, R_DEPTH, R_NCONST, R_SLOT = range(7)


@numba.njit(cache=True)
def _rand_int(state, low, high):
    """``sklearn.tree._utils.rand_int`` with ``our_rand_r`` (32-bit xorshift)."""
    s = state[0]
    if s == 0:
        s = 1
    s ^= (s << 13) & 0xFFFFFFFF
    s ^= s >> 17
    s ^= (s << 5) & 0xFFFFFFFF
    state[0] = s
    return low + (s & 0x7FFFFFFF) % (high - low)


@numba.njit(cache=True)
def _entropy(counts, n, C):
    """``Entropy.node_impurity`` / ``children_impurity`` of class counts summing to ``n``."""
    e = 0.0
    w = np.float64(n)
    for c in range(C):
        ck = np.float64(counts[c])
        if ck > 0.0:
            ck /= w
            e -= ck * (math.log(ck) / LN2)
    return e / 1.0


@numba.njit(cache=True)
def _proxy(L, tot, NL, n, C):
    """``Criterion.proxy_impurity_improvement`` of the split with left class counts ``L``."""
    wl = np.float64(NL)
    wr = np.float64(n) - wl
    el = 0.0
    er = 0.0
    for c in range(C):
        ck = np.float64(L[c])
        if ck > 0.0:
            ck /= wl
            el -= ck * (math.log(ck) / LN2)
        ck = np.float64(tot[c] - L[c])
        if ck > 0.0:
            ck /= wr
            er -= ck * (math.log(ck) / LN2)
    return -wr * (er / 1.0) - wl * (el / 1.0)


@numba.njit(cache=True)
def _count(H, h, samples, lo, hi, y, live, k, data):
    """Class counts per (feature, code) of ``samples[lo:hi]`` into ``H[h]`` (``live`` ones)."""
    codes, off, card = data[0], data[1], data[2]
    C, spp, spf, spk, mode = data[5], data[6], data[7], data[8], data[9]
    Hh = H[h]
    n_live = 0
    for f in range(k):
        if live[f]:
            n_live += 1
            Hh[off[f] : off[f] + card[f] * C] = 0
    if spf.shape[0] < n_live * (spp.shape[0] - 1):  # few codes differ from their column's mode
        for q in range(lo, hi):
            i = samples[q]
            yi = y[i]
            for e in range(spp[i], spp[i + 1]):
                if live[spf[e]]:
                    Hh[spk[e] + yi] += 1
        tot = np.zeros(C, dtype=np.int64)
        for q in range(lo, hi):
            tot[y[samples[q]]] += 1
        for f in range(k):
            if live[f]:
                at = off[f] + mode[f] * C
                for c in range(C):
                    rest = 0
                    for v in range(card[f]):
                        if v != mode[f]:
                            rest += Hh[off[f] + v * C + c]
                    Hh[at + c] = tot[c] - rest
    else:
        for f in range(k):
            if live[f]:
                col = codes[f]
                base = off[f]
                for q in range(lo, hi):
                    i = samples[q]
                    Hh[base + col[i] * C + y[i]] += 1


@numba.njit(cache=True)
def _split(H, h, tot, n, features, constant, n_known, state, live, k, msl, data, nl, work):
    """``node_split_best``: the best split of the node with counts ``H[h]`` (``-1``: none).

    Returns (feature, code at the left of the cut, left count, new constant count) and
    writes the left class counts to ``work[0]``.  Draws features exactly as scikit-learn
    does and updates ``features`` and ``constant`` as it does.
    """
    off, card, C = data[1], data[2], data[5]
    Hh = H[h]
    Lbest = work[0]
    L = work[1]
    cand_f, cand_v, cand_a = work[2], work[3], work[4]
    order = work[5]  # features in the order they are evaluated
    n_visit = 0
    f_i = k
    n_found = 0
    n_drawn = 0
    n_total = n_known
    n_visited = 0
    while f_i > n_total and (n_visited < k or n_visited <= n_found + n_drawn):
        n_visited += 1
        f_j = _rand_int(state, n_drawn, f_i - n_found)
        if f_j < n_known:
            features[n_drawn], features[f_j] = features[f_j], features[n_drawn]
            n_drawn += 1
            continue
        f_j += n_found
        f = features[f_j]
        seen = 0
        for v in range(card[f]):
            for c in range(C):
                if Hh[off[f] + v * C + c] > 0:
                    seen += 1
                    break
            if seen == 2:
                break
        if seen < 2:  # constant at the node
            features[f_j], features[n_total] = features[n_total], features[f_j]
            n_found += 1
            n_total += 1
            continue
        f_i -= 1
        features[f_i], features[f_j] = features[f_j], features[f_i]
        order[n_visit] = f
        n_visit += 1
    for a in range(n_known):  # the known constants keep their order for the other nodes
        features[a] = constant[a]
    for a in range(n_known, n_total):
        constant[a] = features[a]
    # table scores of every cut, in the order scikit-learn evaluates them
    m = 0
    best_a = -np.inf
    for q in range(n_visit):
        f = order[q]
        L[:C] = 0
        NL = 0
        for v in range(card[f] - 1):
            here = 0
            for c in range(C):
                x = Hh[off[f] + v * C + c]
                L[c] += x
                here += x
            if here == 0:
                continue  # no sample has this code: no cut after it
            NL += here
            NR = n - NL
            if NR == 0:
                break
            if NL < msl or NR < msl:
                continue
            a = -nl[NL] - nl[NR]
            for c in range(C):
                a += nl[L[c]] + nl[tot[c] - L[c]]
            cand_f[m], cand_v[m], cand_a[m] = q, v, a
            m += 1
            if a > best_a:
                best_a = a
    if m == 0:
        return -1, -1, 0, n_total
    margin = DELTA * (abs(best_a) + n * math.log(n) + 1.0)
    best = -np.inf
    best_f, best_v, best_nl = -1, -1, 0
    for e in range(m):
        if cand_a[e] < best_a - 2.0 * margin:
            continue  # below the best by more than rounding can explain
        f, v = order[cand_f[e]], cand_v[e]
        L[:C] = 0
        NL = 0
        for t in range(v + 1):
            for c in range(C):
                x = Hh[off[f] + t * C + c]
                L[c] += x
                NL += x
        s = _proxy(L, tot, NL, n, C)
        if s > best:
            best = s
            best_f, best_v, best_nl = f, v, NL
            Lbest[:C] = L[:C]
    return best_f, best_v, best_nl, n_total


@numba.njit(cache=True)
def _cut(H, h, f, v, C, data):
    """The code of the next value present after code ``v`` of feature ``f`` at the node."""
    off, card = data[1], data[2]
    Hh = H[h]
    for t in range(v + 1, card[f]):
        for c in range(C):
            if Hh[off[f] + t * C + c] > 0:
                return t
    return card[f]


@numba.njit(cache=True)
def _slot(H, free):
    if free[0] == 0:
        return -1
    free[0] -= 1
    return free[free[0] + 1]


@numba.njit(cache=True)
def _give(free, s):
    free[0] += 1
    free[free[0]] = s


@numba.njit(cache=True)
def fit_correct(tr, te, y, k, msl, max_depth, seed, data, nl):
    """Grow scikit-learn's tree on the samples ``tr`` and count right predictions on ``te``.

    Returns -1 when the tree would need more histogram slots than were allocated (the
    caller allocates more and calls again).
    """
    off, card, C = data[1], data[2], data[5]
    n_cells = off[k - 1] + card[k - 1] * C if k else 0
    depth_cap = 2 * (tr.shape[0] + 2)
    n_slots = min(depth_cap, 96)
    while True:
        H = np.empty((n_slots, max(n_cells, 1)), dtype=np.int32)
        free = np.empty(n_slots + 1, dtype=np.int64)
        free[0] = n_slots
        free[1:] = np.arange(n_slots)
        got = _grow_tree(tr, te, y, k, msl, max_depth, seed, data, nl, H, free)
        if got >= 0:
            return got
        n_slots *= 2


@numba.njit(cache=True)
def _grow_tree(tr, te, y, k, msl, max_depth, seed, data, nl, H, free):
    codes, off, card, vals, voff, C = data[0], data[1], data[2], data[3], data[4], data[5]
    samples = tr.copy()
    tests = te.copy()
    n_all = samples.shape[0]
    mss = max(2, 2 * msl)
    state = np.array([seed], dtype=np.int64)
    features = np.arange(k)
    constant = np.zeros(k, dtype=np.int64)
    live = np.ones(k, dtype=np.bool_)
    work = (
        np.zeros(C, dtype=np.int64),
        np.zeros(C, dtype=np.int64),
        np.zeros(int(off[k - 1] // C + card[k - 1]) if k else 1, dtype=np.int64),
        np.zeros(int(off[k - 1] // C + card[k - 1]) if k else 1, dtype=np.int64),
        np.zeros(int(off[k - 1] // C + card[k - 1]) if k else 1, dtype=np.float64),
        np.zeros(k, dtype=np.int64),
    )
    # the depth-first stack: records, their class counts and impurities
    cap = 64
    rec = np.empty((cap, 7), dtype=np.int64)
    rtot = np.empty((cap, C), dtype=np.int64)
    rimp = np.empty(cap, dtype=np.float64)
    top = 0
    rec[0, R_START], rec[0, R_END], rec[0, R_TSTART], rec[0, R_TEND] = 0, n_all, 0, tests.shape[0]
    rec[0, R_DEPTH], rec[0, R_NCONST], rec[0, R_SLOT] = 0, 0, -1
    rtot[0, :] = 0
    for q in range(n_all):
        rtot[0, y[samples[q]]] += 1
    rimp[0] = _entropy(rtot[0], n_all, C)
    top = 1
    correct = 0
    tot = np.empty(C, dtype=np.int64)
    while top > 0:
        top -= 1
        start, end = rec[top, R_START], rec[top, R_END]
        tstart, tend = rec[top, R_TSTART], rec[top, R_TEND]
        depth, n_const, h = rec[top, R_DEPTH], rec[top, R_NCONST], rec[top, R_SLOT]
        tot[:] = rtot[top]
        impurity = rimp[top]
        n = end - start
        leaf = depth >= max_depth or n < mss or n < 2 * msl or impurity <= EPSILON
        f, v, n_left = -1, -1, 0
        if not leaf:
            if h < 0:  # count this node's samples
                h = _slot(H, free)
                if h < 0:
                    return -1
                for a in range(k):
                    live[a] = True
                for a in range(n_const):
                    live[constant[a]] = False
                _count(H, h, samples, start, end, y, live, k, data)
            f, v, n_left, n_total = _split(
                H, h, tot, n, features, constant, n_const, state, live, k, msl, data, nl, work
            )
            if f < 0:
                leaf = True
            else:
                Ltot = work[0]
                il = _entropy(Ltot, n_left, C)
                rtot_r = tot - Ltot
                ir = _entropy(rtot_r, n - n_left, C)
                wn, wl = np.float64(n), np.float64(n_left)
                wr = wn - wl
                share = wn / np.float64(n_all)
                improvement = share * (impurity - (wr / wn * ir) - (wl / wn * il))
                if improvement + EPSILON < 0.0:
                    leaf = True
        if leaf:
            if h >= 0:
                _give(free, h)
            best = 0
            for c in range(1, C):
                if tot[c] > tot[best]:
                    best = c
            for q in range(tstart, tend):
                if y[tests[q]] == best:
                    correct += 1
            continue
        # the cut: x <= (value of code v + value of the next code present) / 2
        w = _cut(H, h, f, v, C, data)
        twice = vals[voff[f] + v] + vals[voff[f] + w]
        col = codes[f]
        pos = start
        for q in range(start, end):
            i = samples[q]
            if col[i] <= v:
                samples[q], samples[pos] = samples[pos], i
                pos += 1
        tpos = tstart
        for q in range(tstart, tend):
            i = tests[q]
            if 2 * vals[voff[f] + col[i]] <= twice:
                tests[q], tests[tpos] = tests[tpos], i
                tpos += 1
        # children: the right one waits on the stack, the left one is next
        if top + 2 > cap:
            cap *= 2
            rec2 = np.empty((cap, 7), dtype=np.int64)
            rec2[:top] = rec[:top]
            rec = rec2
            rtot2 = np.empty((cap, C), dtype=np.int64)
            rtot2[:top] = rtot[:top]
            rtot = rtot2
            rimp2 = np.empty(cap, dtype=np.float64)
            rimp2[:top] = rimp[:top]
            rimp = rimp2
        Ltot = work[0]
        bounds = ((pos, end, tpos, tend), (start, pos, tstart, tpos))
        need = np.zeros(2, dtype=np.bool_)
        for side in range(2):
            lo, hi, tlo, thi = bounds[side]
            r = top + side
            rec[r, R_START], rec[r, R_END], rec[r, R_TSTART], rec[r, R_TEND] = lo, hi, tlo, thi
            rec[r, R_DEPTH], rec[r, R_NCONST], rec[r, R_SLOT] = depth + 1, n_total, -1
            if side == 0:
                rtot[r] = tot - Ltot
                rimp[r] = ir
            else:
                rtot[r] = Ltot
                rimp[r] = il
            m = hi - lo
            need[side] = not (
                depth + 1 >= max_depth or m < mss or m < 2 * msl or rimp[r] <= EPSILON
            )
        # histogram subtraction: count the smaller child, the other is the node minus it
        for a in range(k):
            live[a] = True
        for a in range(n_total):
            live[constant[a]] = False
        small = 0 if end - pos <= pos - start else 1
        if need[0] or need[1]:
            s = _slot(H, free)
            if s < 0:
                return -1
            lo, hi = bounds[small][0], bounds[small][1]
            _count(H, s, samples, lo, hi, y, live, k, data)
            if need[1 - small]:
                for a in range(k):
                    if live[a]:
                        for q in range(off[a], off[a] + card[a] * C):
                            H[h, q] -= H[s, q]
                rec[top + 1 - small, R_SLOT] = h
                h = -1
            if need[small]:
                rec[top + small, R_SLOT] = s
            else:
                _give(free, s)
        if h >= 0:
            _give(free, h)
        top += 2
    return correct
