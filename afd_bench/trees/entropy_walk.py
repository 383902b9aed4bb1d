"""Walking one fold's memo of entropy-tree nodes, compiled (the fast path's inner loop).

``walk`` grows a tree from a memo node on a feature set, creating the nodes it has not met
(their samples, class counts, remembered ranking and, while needed, histogram); ``without``
re-grows a tree's subtrees under its topmost splits on one feature, as
``FoldTrees._without`` in :mod:`afd_bench.trees.entropy` describes.  The layout of the memo
and the growth protocol (a full pool is reported, enlarged, and the call repeated) are in
:mod:`afd_bench.trees.entropy_kernel`.
"""

from __future__ import annotations

import numba
import numpy as np

from afd_bench.trees.entropy_kernel import (
    CORRECT,
    DEPTH,
    FREE,
    FULL_KIDS,
    FULL_NODES,
    FULL_RK,
    FULL_SLOTS,
    FULL_TE,
    FULL_TR,
    HSLOT,
    K_FEAT,
    K_LEFT,
    K_NEXT,
    K_RIGHT,
    KEPT,
    KIDS,
    LEAF,
    M_CLOCK,
    M_HIST,
    M_KIDS,
    M_NODES,
    M_RK,
    M_TE,
    M_TR,
    MORE,
    OK,
    P_C,
    P_KEEP,
    P_TOP,
    P_V,
    PINNED,
    RK_LEN,
    RK_OFF,
    S_NODE,
    S_STATE,
    S_TIME,
    TE_LEN,
    TE_OFF,
    TR_LEN,
    TR_OFF,
    WALK,
    active,
    hist,
    init_node,
    ranking,
)


@numba.njit(cache=True)
def _subtract(H, ACT, NACT, into, small, params):
    """Slot ``into`` minus slot ``small`` over ``into``'s columns; then its columns anew."""
    width = params[P_V] * params[P_C]
    n = NACT[into]
    pos = ACT[into, :n].copy()
    Hi, Hs = H[into], H[small]
    for a in range(n):
        for q in range(pos[a] * width, (pos[a] + 1) * width):
            Hi[q] -= Hs[q]
    active(H, ACT, NACT, into, pos, n, params)


@numba.njit(cache=True)
def _basis(cols, basis):
    """Positions in ``cols`` of the features of ``basis``."""
    pos = np.empty(cols.shape[0], dtype=np.int64)
    n = 0
    for r in range(cols.shape[0]):
        if basis[cols[r]]:
            pos[n] = r
            n += 1
    return pos, n


@numba.njit(cache=True)
def _free(SL, hfree, s):
    SL[s, S_STATE] = FREE
    hfree[0] += 1
    hfree[hfree[0]] = s


@numba.njit(cache=True)
def _own(SL, meta, s, v, state):
    SL[s, S_NODE], SL[s, S_STATE], SL[s, S_TIME] = v, state, meta[M_CLOCK]
    meta[M_CLOCK] += 1


@numba.njit(cache=True)
def _release(node, v, SL, hfree, meta, params):
    """Node ``v`` is done with its histogram: keep it if the node is large, else free it."""
    s = node[v, HSLOT]
    if s < 0:
        return
    if SL[s, S_STATE] == KEPT or node[v, TR_LEN] >= params[P_KEEP]:
        _own(SL, meta, s, v, KEPT)
    else:
        _free(SL, hfree, s)
        node[v, HSLOT] = -1


@numba.njit(cache=True)
def _available(SL, hfree):
    """Slots a walk can take: free ones, and kept ones (the least recently used goes first)."""
    n = hfree[0]
    for s in range(SL.shape[0]):
        if SL[s, S_STATE] == KEPT:
            n += 1
    return n


@numba.njit(cache=True)
def _take(node, SL, hfree):
    """A free slot, else the least recently used kept one (its node forgets it); -1: none."""
    if hfree[0] > 0:
        s = hfree[hfree[0]]
        hfree[0] -= 1
        return s
    oldest, best = -1, np.iinfo(np.int64).max
    for s in range(SL.shape[0]):
        if SL[s, S_STATE] == KEPT and SL[s, S_TIME] < best:
            oldest, best = s, SL[s, S_TIME]
    if oldest >= 0:
        node[SL[oldest, S_NODE], HSLOT] = -1
        SL[oldest, S_STATE] = FREE
    return oldest


@numba.njit(cache=True)
def _rank(v, basis, memo, data, work):
    """``FoldTrees._rank``: remember the best features of node ``v`` over ``basis``."""
    node, ntot, kids, trpool, tepool, rkj, rkt, H, hfree, meta, ACT, NACT, SL = memo
    XT, XK, y, cols, params, nl, gcrit, SPP, SPK, MODES = data
    scratch, out_j, out_t, out_s = work
    if node[v, HSLOT] < 0:
        s = _take(node, SL, hfree)
        if s < 0:
            return FULL_SLOTS
        _own(SL, meta, s, v, WALK)
        pos, npos = _basis(cols, basis)
        hist(H, ACT, NACT, s, XK, SPP, SPK, MODES, y, trpool, node[v, TR_OFF], node[v, TR_LEN],
             pos, npos, ntot[v], params)  # fmt: skip
        meta[M_HIST] += 1
        node[v, HSLOT] = s
    if meta[M_RK] + params[P_TOP] > rkj.shape[0]:
        return FULL_RK
    m = ranking(
        H, ACT, NACT, node[v, HSLOT], ntot[v], node[v, TR_LEN], basis, cols, params, nl, gcrit,
        scratch, out_j, out_t, out_s,
    )  # fmt: skip
    k = min(m, params[P_TOP])
    at = meta[M_RK]
    for i in range(k):
        rkj[at + i] = out_j[i]
        rkt[at + i] = out_t[i]
    meta[M_RK] += k
    node[v, RK_OFF] = at
    node[v, RK_LEN] = k
    node[v, MORE] = 1 if m > k else 0
    return OK


@numba.njit(cache=True)
def _best(v, allowed, S, memo, data, work):
    """``FoldTrees._best``: (status, feature, threshold) of node ``v`` on ``allowed``."""
    node, rkj, rkt, H = memo[0], memo[5], memo[6], memo[7]
    ntot, ACT, NACT = memo[1], memo[10], memo[11]
    cols, params, nl, gcrit = data[3], data[4], data[5], data[6]
    scratch, out_j, out_t, out_s = work
    if node[v, RK_OFF] < 0:
        st = _rank(v, S, memo, data, work)
        if st != OK:
            return st, -1, -1
    for attempt in range(2):
        for e in range(node[v, RK_OFF], node[v, RK_OFF] + node[v, RK_LEN]):
            if allowed[rkj[e]]:
                return OK, np.int64(rkj[e]), np.int64(rkt[e])
        if node[v, MORE] == 0:
            return OK, -1, -1
        if attempt == 0:  # the remembered features are gone: re-rank over the current set
            st = _rank(v, S, memo, data, work)
            if st != OK:
                return st, -1, -1
    m = ranking(
        H, ACT, NACT, node[v, HSLOT], ntot[v], node[v, TR_LEN], allowed, cols, params, nl, gcrit,
        scratch, out_j, out_t, out_s,
    )  # fmt: skip
    if m == 0:
        return OK, -1, -1
    return OK, np.int64(out_j[0]), np.int64(out_t[0])


@numba.njit(cache=True)
def _kids(v, j, t, S, memo, data, work):
    """``FoldTrees._kids``: (status, left, right) of node ``v`` split on ``x_j <= t``."""
    node, ntot, kids, trpool, tepool, rkj, rkt, H, hfree, meta, ACT, NACT, SL = memo
    XT, XK, y, cols, params, nl, gcrit, SPP, SPK, MODES = data
    scratch = work[0]
    e = node[v, KIDS]
    while e >= 0:
        if kids[e, K_FEAT] == j:
            _release(node, v, SL, hfree, meta, params)
            return OK, kids[e, K_LEFT], kids[e, K_RIGHT]
        e = kids[e, K_NEXT]
    if meta[M_NODES] + 2 > node.shape[0]:
        return FULL_NODES, -1, -1
    if meta[M_KIDS] + 1 > kids.shape[0]:
        return FULL_KIDS, -1, -1
    if meta[M_TR] + node[v, TR_LEN] > trpool.shape[0]:
        return FULL_TR, -1, -1
    if meta[M_TE] + node[v, TE_LEN] > tepool.shape[0]:
        return FULL_TE, -1, -1
    sp = node[v, HSLOT]
    keep = sp >= 0 and (SL[sp, S_STATE] == KEPT or node[v, TR_LEN] >= params[P_KEEP])
    if sp >= 0 and _available(SL, hfree) - (1 if SL[sp, S_STATE] == KEPT else 0) < 1 + keep:
        return FULL_SLOTS, -1, -1
    a = meta[M_NODES]
    b = a + 1
    col = XT[j]
    for pool, OFF, LEN, M in ((trpool, TR_OFF, TR_LEN, M_TR), (tepool, TE_OFF, TE_LEN, M_TE)):
        off, n = node[v, OFF], node[v, LEN]
        n_left = 0
        for q in range(off, off + n):
            if col[pool[q]] <= t:
                n_left += 1
        at, bt = meta[M], meta[M] + n_left
        node[a, OFF], node[a, LEN] = at, n_left
        node[b, OFF], node[b, LEN] = bt, n - n_left
        for q in range(off, off + n):
            i = pool[q]
            if col[i] <= t:
                pool[at] = i
                at += 1
            else:
                pool[bt] = i
                bt += 1
        meta[M] += n
    depth = node[v, DEPTH] + 1
    init_node(a, node, ntot, trpool, tepool, y, depth, params, nl, gcrit, scratch)
    init_node(b, node, ntot, trpool, tepool, y, depth, params, nl, gcrit, scratch)
    meta[M_NODES] += 2
    k = meta[M_KIDS]
    kids[k, K_FEAT], kids[k, K_LEFT], kids[k, K_RIGHT] = j, a, b
    kids[k, K_NEXT] = node[v, KIDS]
    node[v, KIDS] = k
    meta[M_KIDS] += 1
    if sp >= 0:  # histogram subtraction: count the smaller child only, and only if needed
        small, large = (a, b) if node[a, TR_LEN] <= node[b, TR_LEN] else (b, a)
        n_pos = NACT[sp]
        pos = ACT[sp, :n_pos].copy()  # a column constant at the node is constant below it
        s_off, s_len = node[small, TR_OFF], node[small, TR_LEN]
        need_small, need_large = node[small, LEAF] == 0, node[large, LEAF] == 0
        if keep:  # the node keeps its histogram for later splits: the children get copies
            SL[sp, S_STATE] = PINNED
            if need_large:
                s2 = _take(node, SL, hfree)
                _own(SL, meta, s2, large, WALK)
                H[s2] = H[sp]
                ACT[s2, :n_pos] = ACT[sp, :n_pos]
                NACT[s2] = n_pos
                node[large, HSLOT] = s2
            if need_small or need_large:
                s1 = _take(node, SL, hfree)
                _own(SL, meta, s1, small, WALK)
                hist(H, ACT, NACT, s1, XK, SPP, SPK, MODES, y, trpool, s_off, s_len, pos,
                     n_pos, ntot[small], params)  # fmt: skip
                meta[M_HIST] += 1
                if need_large:
                    _subtract(H, ACT, NACT, node[large, HSLOT], s1, params)
                if need_small:
                    node[small, HSLOT] = s1
                else:
                    _free(SL, hfree, s1)
            _own(SL, meta, sp, v, KEPT)
        else:
            node[v, HSLOT] = -1
            if need_large:
                s = _take(node, SL, hfree)
                hist(H, ACT, NACT, s, XK, SPP, SPK, MODES, y, trpool, s_off, s_len, pos, n_pos,
                     ntot[small], params)  # fmt: skip
                meta[M_HIST] += 1
                _subtract(H, ACT, NACT, sp, s, params)
                node[large, HSLOT] = sp
                _own(SL, meta, sp, large, WALK)
                if need_small:
                    node[small, HSLOT] = s
                    _own(SL, meta, s, small, WALK)
                else:
                    _free(SL, hfree, s)
            elif need_small:
                hist(H, ACT, NACT, sp, XK, SPP, SPK, MODES, y, trpool, s_off, s_len, pos, n_pos,
                     ntot[small], params)  # fmt: skip
                meta[M_HIST] += 1
                node[small, HSLOT] = sp
                _own(SL, meta, sp, small, WALK)
            else:
                _free(SL, hfree, sp)
    return OK, a, b


@numba.njit(cache=True)
def _room(out, n, extra):
    """``out`` (rows: node, feature, leaf score) with room for ``extra`` more after ``n``."""
    if n + extra <= out.shape[0]:
        return out
    bigger = np.empty((max(2 * out.shape[0], n + extra), 3), dtype=np.int64)
    bigger[:n] = out[:n]
    return bigger


@numba.njit(cache=True)
def walk(start, allowed, S, memo, data, work, out, n):
    """``FoldTrees._walk``: the preorder of the subtree grown from ``start``, after ``out[:n]``.

    Returns the status, the (possibly enlarged) buffer and its new length.
    """
    node, hfree, meta, SL = memo[0], memo[8], memo[9], memo[12]
    params = data[4]
    stack = [start]
    while len(stack):
        v = stack.pop()
        j, t = -1, -1
        if node[v, LEAF] == 0:
            st, j, t = _best(v, allowed, S, memo, data, work)
            if st != OK:
                return st, out, n
        out = _room(out, n, 1)
        out[n, 0] = v
        if j < 0:
            _release(node, v, SL, hfree, meta, params)
            out[n, 1] = -1
            out[n, 2] = node[v, CORRECT]
            n += 1
            continue
        out[n, 1] = j
        out[n, 2] = 0
        n += 1
        st, left, right = _kids(v, j, t, S, memo, data, work)
        if st != OK:
            return st, out, n
        stack.append(right)
        stack.append(left)
    return OK, out, n


@numba.njit(cache=True)
def _view(out, n, p):
    """A preorder as a view: its rows, subtree ends, uses per feature and test score."""
    rows = out[:n]
    end = np.empty(n, dtype=np.int64)
    for i in range(n - 1, -1, -1):  # left child at i+1, right child at end[i+1]
        end[i] = i + 1 if rows[i, 1] < 0 else end[end[i + 1]]
    counts = np.zeros(p, dtype=np.int64)
    correct = 0
    for i in range(n):
        if rows[i, 1] >= 0:
            counts[rows[i, 1]] += 1
        correct += rows[i, 2]
    return rows, end, counts, correct


@numba.njit(cache=True)
def grow_view(root, S, memo, data, work):
    """The tree grown from ``root`` on ``S``: (status, view arrays)."""
    st, out, n = walk(root, S, S, memo, data, work, np.empty((256, 3), dtype=np.int64), 0)
    return st, _view(out, n if st == OK else 0, S.shape[0])


@numba.njit(cache=True)
def without(rows, end, f, g, S, memo, data, work):
    """``FoldTrees._without``: a view re-grown under its topmost ``f`` splits on ``S - g``."""
    allowed = S.copy()
    allowed[g] = False
    out = np.empty((rows.shape[0] + 256, 3), dtype=np.int64)
    n = 0
    last = 0
    for i in range(rows.shape[0]):
        if rows[i, 1] != f or i < last:
            continue  # not a split on f, or inside a subtree already re-grown
        out = _room(out, n, i - last)
        out[n : n + i - last] = rows[last:i]
        n += i - last
        st, out, n = walk(rows[i, 0], allowed, S, memo, data, work, out, n)
        if st != OK:
            return st, _view(out, 0, S.shape[0])  # the caller makes room and calls again
        last = end[i]
    out = _room(out, n, rows.shape[0] - last)
    out[n : n + rows.shape[0] - last] = rows[last:]
    n += rows.shape[0] - last
    return OK, _view(out, n, S.shape[0])


@numba.njit(cache=True)
def prune(node, kids, meta, S):
    """Unlink the memo's children on features no longer in ``S`` (they can never recur)."""
    for v in range(meta[M_NODES]):
        prev = -1
        e = node[v, KIDS]
        while e >= 0:
            nxt = kids[e, K_NEXT]
            if not S[kids[e, K_FEAT]]:
                if prev < 0:
                    node[v, KIDS] = nxt
                else:
                    kids[prev, K_NEXT] = nxt
            else:
                prev = e
            e = nxt
