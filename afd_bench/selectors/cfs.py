"""Correlation-based feature selection (Hall 1999) and the paper's Cfs+voting.

``cfs`` reproduces WEKA's ``CfsSubsetEval`` with its default ``BestFirst`` search on nominal
data; ``cfs-voting`` runs it on each teacher's demonstrations and keeps the features that at
least half of the teachers' runs chose (the paper's Sec. 3.1).

Correlation is the symmetric uncertainty SU(a, b) = 2 (H(a) + H(b) - H(a, b)) / (H(a) + H(b)),
and the merit of a subset of k features is k r_cf / sqrt(k + k (k - 1) r_ff) with the mean
feature-class (r_cf) and feature-feature (r_ff) correlations.  WEKA's particular choices are
kept because they decide which subset wins:

- SU values are stored as 32-bit floats; an SU below 1e-6 counts as 0 between a feature and the
  class but as 1.0 (fully redundant) between two features; a constant feature has SU 0.
- Merits are summed in WEKA's order (features ascending, each with its lower-indexed partners),
  so equal-merit subsets are ordered the way WEKA orders them.
- Best-first keeps an open list of ``max_stale`` nodes sorted by merit (an equal merit goes
  behind the ones already there), expands the head, and counts an expansion as stale when no
  child beat the best merit by more than 1e-5 (forward); children are visited in index order.
- Integer codes have no missing values, so WEKA's redistribution of missing counts never applies.

Feature-feature correlations are computed lazily, one feature against all others at a time,
only when the search needs them, from bit-packed value indicators (joint counts are popcounts
of ANDed bit sets) and cached.  WEKA also caches evaluated subsets; here a whole expansion is
evaluated in one vectorised step, so only the correlations are cached.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from afd_bench.hookspecs import hookimpl
from afd_bench.selectors.base import DemoSelector
from afd_bench.validation import is_integer, is_number, rank_codes

_SMALL = 1e-6  # weka.core.Utils.SMALL: tolerance of Utils.eq
_IMPROVE = 1e-5  # BestFirst: a forward step must beat the best merit by more than this
_BITSET_LIMIT = 256 * 2**20  # (values x samples) above which joint counts use bincount instead
_CHUNK_BYTES = 32 * 2**20  # scratch memory of one AND/popcount block
_EXACT_ORDER_MAX = 64  # subsets up to this size are summed in WEKA's order (else algebraically)
DIRECTIONS = ("forward", "backward", "bidirectional")


def _nlogn(counts: np.ndarray) -> np.ndarray:
    """WEKA's ``lnFunc``: n ln n, and 0 for n <= 0."""
    c = np.asarray(counts, dtype=np.float64)
    out = np.zeros_like(c)
    pos = c > 0
    out[pos] = c[pos] * np.log(c[pos])
    return out


def _dense_codes(X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Non-negative codes and per-column cardinalities; sparse or negative codes are remapped."""
    X = np.asarray(X, dtype=np.int64)
    if X.shape[0] == 0:
        return X, np.ones(X.shape[1], dtype=np.int64)
    lo, hi = X.min(axis=0), X.max(axis=0)
    bad = np.flatnonzero((lo < 0) | (hi >= 64))
    if bad.size:
        X = X.copy()
        X[:, bad] = rank_codes(X[:, bad])
        hi = X.max(axis=0)
    return X, hi + 1


class SymmetricUncertainty:
    """Symmetric uncertainty between discrete columns and a class, as WEKA's CfsSubsetEval.

    ``class_corr`` holds SU(feature, class) for every feature; ``column(e)`` gives
    SU(e, every feature), computed on first use and cached.  Both are float32 like WEKA's
    correlation matrix.  Shared by ``cfs`` and ``cfs-voting`` (one instance per teacher).
    """

    def __init__(self, X: np.ndarray, y: np.ndarray, card: np.ndarray | None = None):
        if card is None:
            X, card = _dense_codes(X)
        self.X = np.asarray(X, dtype=np.int64)
        self.card = np.asarray(card, dtype=np.int64)
        self.n, self.p = self.X.shape
        self.offsets = np.concatenate(([0], np.cumsum(self.card)))
        self.y = np.unique(np.asarray(y), return_inverse=True)[1].reshape(-1).astype(np.int64)
        self.y_card = int(self.y.max()) + 1 if self.n else 1
        self._words = -(-self.n // 64)
        self._bits = None
        if int(self.offsets[-1]) * self.n <= _BITSET_LIMIT:  # bounds the one-hot scratch too
            self._bits = self._bitsets(self.X, self.card)
            value_counts = np.bitwise_count(self._bits).sum(axis=1, dtype=np.int64)
        else:
            value_counts = np.concatenate(
                [np.bincount(self.X[:, g], minlength=c) for g, c in enumerate(self.card)]
            )
        self._marg = (
            np.add.reduceat(_nlogn(value_counts), self.offsets[:-1]) if self.p else np.zeros(0)
        )
        self._nlnn = float(_nlogn(self.n))
        self._cols: dict[int, np.ndarray] = {}
        y_marg = float(_nlogn(np.bincount(self.y, minlength=self.y_card)).sum())
        fast_y = self._bits_pay(self.y_card) and self.y_card * self.n <= _BITSET_LIMIT
        joint = self._joint(
            self.y, self.y_card, self._bitsets(self.y[:, None], [self.y_card]) if fast_y else None
        )
        # WEKA correlates (feature, class): the feature is the row attribute.
        su = self._su(self._marg, np.full(self.p, y_marg), joint)
        self.class_corr = np.where(np.abs(su) < _SMALL, 0.0, su).astype(np.float32)

    def _bitsets(self, codes: np.ndarray, card: Any) -> np.ndarray:
        """One row of packed bits per (column, value): bit r says sample r has that value."""
        card = np.asarray(card, dtype=np.int64)
        offsets = np.concatenate(([0], np.cumsum(card)))
        rows = np.zeros((int(offsets[-1]), self._words * 8), dtype=np.uint8)
        small = codes.astype(np.uint16 if card.max(initial=1) <= 2**16 else np.int64)
        for c in np.unique(card):  # columns of one cardinality at a time, in bounded blocks
            same = np.flatnonzero(card == c)
            step = max(1, _CHUNK_BYTES // max(1, int(c) * self.n))
            for lo in range(0, same.size, step):
                cols = same[lo : lo + step]
                onehot = small[:, cols].T[:, None, :] == np.arange(c, dtype=small.dtype)[:, None]
                packed = np.packbits(onehot.reshape(cols.size * int(c), self.n), axis=1)
                at = (offsets[cols][:, None] + np.arange(c)).ravel()
                rows[at, : packed.shape[1]] = packed
        return rows.view(np.uint64)

    def _bits_pay(self, ca: int) -> bool:
        """Whether AND/popcount beats counting codes for a ``ca``-valued column (word ops)."""
        return (
            self._bits is not None
            and ca * self._bits.shape[0] * self._words <= 4 * self.p * self.n + 4096
        )

    def _joint(self, a: np.ndarray, ca: int, bits_a: np.ndarray | None) -> np.ndarray:
        """Sum of n ln n over the joint counts of codes ``a`` with each feature."""
        bits = self._bits
        if bits is not None and bits_a is not None and self._bits_pay(ca):
            total = bits.shape[0]
            step = max(1, _CHUNK_BYTES // max(1, total * self._words * 8))
            cells = np.empty((ca, total), dtype=np.float64)
            for lo in range(0, ca, step):
                block = bits_a[lo : lo + step, None, :] & bits[None, :, :]
                cells[lo : lo + step] = _nlogn(np.bitwise_count(block).sum(axis=2, dtype=np.int64))
            return np.add.reduceat(cells.sum(axis=0), self.offsets[:-1])
        out = np.empty(self.p)
        for g, cg in enumerate(self.card):
            codes = a * int(cg) + self.X[:, g]
            if ca * int(cg) <= 4 * self.n + 64:
                counts = np.bincount(codes, minlength=ca * int(cg))
            else:
                counts = np.unique(codes, return_counts=True)[1]
            out[g] = _nlogn(counts).sum()
        return out

    def _su(self, rows: np.ndarray, cols: np.ndarray, joint: np.ndarray) -> np.ndarray:
        """``ContingencyTables.symmetricalUncertainty`` from the n ln n sums of a table."""
        col_e = cols - self._nlnn
        row_e = rows - self._nlnn
        info_gain = col_e - (joint - rows)
        degenerate = (np.abs(col_e) < _SMALL) | (np.abs(row_e) < _SMALL)
        with np.errstate(divide="ignore", invalid="ignore"):
            su = 2.0 * (info_gain / (col_e + row_e))
        return np.where(degenerate, 0.0, su)

    def column(self, e: int) -> np.ndarray:
        """SU between feature ``e`` and every feature (float32; WEKA's 0 -> 1.0 rule applied)."""
        col = self._cols.get(e)
        if col is None:
            bits_e = None
            if self._bits is not None:
                bits_e = self._bits[self.offsets[e] : self.offsets[e + 1]]
            joint = self._joint(self.X[:, e], int(self.card[e]), bits_e)
            # WEKA's row attribute of a pair is the one with the larger index.
            larger = np.arange(self.p) > e
            rows = np.where(larger, self._marg, self._marg[e])
            cols = np.where(larger, self._marg[e], self._marg)
            su = self._su(rows, cols, joint)
            col = np.where(np.abs(su) < _SMALL, 1.0, su).astype(np.float32)
            col[e] = 1.0
            self._cols[e] = col
        return col

    @property
    def n_columns(self) -> int:
        """How many feature-vs-all correlation columns have been computed."""
        return len(self._cols)

    def _table(self, anchors: Any) -> np.ndarray:
        """Correlation columns of ``anchors`` as float64 rows (computed if needed)."""
        if len(anchors) == 0:
            return np.zeros((0, self.p))
        return np.stack([self.column(int(f)) for f in anchors]).astype(np.float64)

    def _ordered_merits(self, subsets: np.ndarray, anchors: Any) -> np.ndarray:
        """Merits summed in ``CfsSubsetEval.evaluateSubset``'s order of additions.

        ``subsets`` holds sorted feature indexes, one subset per row; every pair in a row must
        include one of ``anchors`` (the expanded node), whose correlation columns are used.
        """
        n_sub, m = subsets.shape
        rcf = self.class_corr.astype(np.float64)
        anchor = np.full(self.p, -1, dtype=np.int64)
        anchor[np.asarray(anchors, dtype=np.int64)] = np.arange(len(anchors))
        table = self._table(anchors)
        num = np.zeros(n_sub)
        den = np.zeros(n_sub)
        for t in range(m):
            num += rcf[subsets[:, t]]
        for t in range(m):
            den += 1.0
            a = subsets[:, t]
            for u in range(t):
                b = subsets[:, u]
                ia, ib = anchor[a], anchor[b]
                den += 2.0 * np.where(ib >= 0, table[ib, a], table[ia, b])
        return _finish(num, den)

    def merit(self, subset: Any) -> float:
        """CFS merit of one subset of feature indexes."""
        subset = sorted(int(f) for f in subset)
        if len(subset) <= _EXACT_ORDER_MAX:
            return float(
                self._ordered_merits(
                    np.asarray([subset], dtype=np.int64).reshape(1, len(subset)), subset
                )[0]
            )
        block = self._table(subset)[:, subset]
        num = self.class_corr[subset].astype(np.float64).sum()
        den = len(subset) + (block.sum() - np.trace(block))
        return float(_finish(np.asarray([num]), np.asarray([den]))[0])

    def child_merits(self, node: tuple, forward: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Each one-feature addition (or deletion) of ``node``: changed feature, members, merit.

        Children of up to 64 features are summed in WEKA's order; larger ones (backward search
        on wide data) incrementally from the parent's sums, equal up to rounding.
        """
        changed, members = _children(node, self.p, forward)
        if changed.size == 0:
            return changed, members, np.zeros(0)
        if members.shape[1] <= _EXACT_ORDER_MAX:
            return changed, members, self._ordered_merits(members, node)
        parent = np.asarray(node, dtype=np.int64)
        rcf = self.class_corr.astype(np.float64)
        table = self._table(parent)
        block = table[:, parent]
        num_p = rcf[parent].sum()
        den_p = parent.size + (block.sum() - np.trace(block))
        if forward:
            num = num_p + rcf[changed]
            den = den_p + 1.0 + 2.0 * table[:, changed].sum(axis=0)
        else:
            num = num_p - rcf[parent]
            den = den_p - 1.0 - 2.0 * (block.sum(axis=1) - np.diag(block))
        return changed, members, _finish(num, den)


def _finish(num: np.ndarray, den: np.ndarray) -> np.ndarray:
    """Merit num / sqrt(den) with WEKA's guards (absolute values; 0 for an empty subset)."""
    den = np.abs(den)
    with np.errstate(divide="ignore", invalid="ignore"):
        merit = np.where(den == 0.0, 0.0, num / np.sqrt(den))
    return np.abs(merit)


def _add_to_list(open_list: list, merit: float, node: tuple, max_size: int) -> None:
    """``BestFirst.LinkedList2.addToList``: keep at most ``max_size`` nodes, best first."""
    if not open_list:
        open_list.append((merit, node))
        return
    if merit > open_list[0][0]:
        if len(open_list) == max_size:
            open_list.pop()
        open_list.insert(0, (merit, node))
        return
    if len(open_list) == max_size and merit <= open_list[-1][0]:
        return
    for i, (other, _) in enumerate(open_list):
        if merit > other:
            if len(open_list) == max_size:
                open_list.pop()
            open_list.insert(i, (merit, node))
            return
    open_list.append((merit, node))


def _children(node: tuple, p: int, forward: bool) -> tuple[np.ndarray, np.ndarray]:
    """Changed feature and sorted member matrix of each one-step neighbour, in index order."""
    parent = np.asarray(node, dtype=np.int64)
    if forward:
        changed = np.setdiff1d(np.arange(p), parent)
        members = np.sort(
            np.column_stack([np.broadcast_to(parent, (changed.size, parent.size)), changed]), axis=1
        )
    else:
        changed = parent
        keep = ~np.eye(parent.size, dtype=bool)
        members = np.broadcast_to(parent, (parent.size, parent.size))[keep]
        members = members.reshape(parent.size, parent.size - 1)
    return changed, members


def best_first(
    su: SymmetricUncertainty, max_stale: int = 5, direction: str = "forward"
) -> tuple[tuple, float, list[dict[str, Any]]]:
    """WEKA's ``BestFirst`` search over feature subsets, guided by CFS merit.

    Returns the best subset (sorted feature indexes), its merit and one trace entry per
    expanded node.
    """
    p = su.p
    if direction == "backward":
        start: tuple = tuple(range(p))
    else:
        start = ()
    best_node, best_size = start, len(start)
    best_merit = su.merit(start)
    open_list: list = [(best_merit, start)]
    phases = {"forward": (True,), "backward": (False,), "bidirectional": (True, False)}[direction]
    stale, trace = 0, []
    while stale < max_stale and open_list:
        merit_node, node = open_list.pop(0)
        added = False
        for forward in phases:
            if not forward and not node:
                continue
            _, members, merits = su.child_merits(node, forward)
            for row, merit in enumerate(merits.tolist()):
                if len(open_list) == max_stale and merit <= open_list[-1][0] and forward:
                    continue  # cannot enter the list, so cannot beat the best either
                child = tuple(members[row].tolist())
                _add_to_list(open_list, merit, child, max_stale)
                if forward:
                    better = merit - best_merit > _IMPROVE
                elif merit == best_merit:
                    better = len(child) < best_size
                else:
                    better = merit > best_merit
                if better:
                    added, stale = True, 0
                    best_merit, best_node, best_size = merit, child, len(child)
        if not added:
            stale += 1
        trace.append(
            {
                "expanded": list(node),
                "merit": merit_node,
                "best": list(best_node),
                "best_merit": best_merit,
                "stale": stale,
            }
        )
    return best_node, best_merit, trace


def add_locally_predictive(su: SymmetricUncertainty, subset: tuple) -> list[int]:
    """``CfsSubsetEval.addLocallyPredictive``: the features it appends to ``subset``.

    Every other feature is visited once, in decreasing order of its correlation with the class
    (ties: lower index first); it joins the subset when no feature already in the subset
    (including ones added by this pass) is more correlated with it than the class is.
    """
    rcf = su.class_corr
    chosen = list(subset)
    worst = np.full(su.p, -np.inf, dtype=np.float64)
    for f in chosen:
        worst = np.maximum(worst, su.column(f))
    in_subset = np.zeros(su.p, dtype=bool)
    in_subset[chosen] = True
    order = np.argsort(-rcf.astype(np.float64), kind="stable")
    added = []
    for j in order.tolist():
        if in_subset[j]:
            continue
        if worst[j] <= rcf[j]:
            added.append(j)
            worst = np.maximum(worst, su.column(j))
    return added


def _check_params(est: Any) -> None:
    if not is_integer(est.max_stale) or est.max_stale < 1:
        raise ValueError(f"max_stale must be a positive integer (WEKA's -N): got {est.max_stale!r}")
    if est.direction not in DIRECTIONS:
        raise ValueError(f"direction must be one of {', '.join(DIRECTIONS)}: got {est.direction!r}")


def run_cfs(
    su: SymmetricUncertainty, max_stale: int, direction: str, locally_predictive: bool
) -> dict[str, Any]:
    """One CFS run: best-first search, then (optionally) the locally predictive pass."""
    subset, merit, search = best_first(su, max_stale, direction)
    extra = add_locally_predictive(su, subset) if locally_predictive else []
    final = sorted([*subset, *extra])
    return {
        "subset": final,
        "merit": merit,
        "search_subset": list(subset),
        "locally_predictive_added": extra,
        "expansions": search,
        "n_correlation_columns": su.n_columns,
    }


class CFS(DemoSelector):
    """Hall's Correlation-based Feature Selection, as WEKA's CfsSubsetEval + BestFirst.

    Args:
        max_stale: consecutive non-improving expansions before the search stops (WEKA's
            BestFirst ``-N``, default 5); also the size of the open list, as in WEKA.
        locally_predictive: after the search, add features more correlated with the class
            than with any already-selected feature.  Default True, because that is WEKA's
            default (``-L`` turns it off) and the paper ran WEKA without saying it changed
            anything; it also keeps features that matter only in part of the state space.
            The price: weak features whose chance correlation with the class exceeds their
            chance correlation with the chosen ones get in too (more so on small samples);
            voting across teachers filters most of them out.
        direction: ``"forward"`` (WEKA's default, from the empty set), ``"backward"`` (from
            all features) or ``"bidirectional"``.

    Attributes:
        merit_: merit of the best subset the search found (WEKA's "Merit of best subset
            found"; the locally predictive additions are not part of it).
        trace_: the search history (each expanded node, its merit, the best so far, the stale
            count), the subset before and after the locally predictive pass.
    """

    name = "cfs"

    def __init__(
        self, *, max_stale: int = 5, locally_predictive: bool = True, direction: str = "forward"
    ):
        self.max_stale = max_stale
        self.locally_predictive = locally_predictive
        self.direction = direction

    def _select(self, X, y, groups, episodes):
        _check_params(self)
        result = run_cfs(
            SymmetricUncertainty(X, y),
            int(self.max_stale),
            self.direction,
            bool(self.locally_predictive),
        )
        self.merit_ = result["merit"]
        self.trace_ = result
        mask = np.zeros(X.shape[1], dtype=bool)
        mask[result["subset"]] = True
        return mask


class CFSVoting(CFS):
    """Cfs+voting (the paper's Sec. 3.1): CFS per teacher, keep what enough teachers chose.

    CFS runs separately on each teacher's samples (``groups`` passed to ``fit``); a feature is
    kept when at least ``threshold`` of the teachers chose it, i.e. when its vote count is at
    least ceil(threshold x teachers) -- with the default 0.5, "included by at least half of
    the individuals": 7 of 14 teachers, 2 of 4, 2 of 3.  With no groups or a single teacher
    there is nobody to vote, so it is plain CFS on all samples and the trace says so.

    Args:
        threshold: fraction of teachers that must choose a feature, in (0, 1].
        max_stale, locally_predictive, direction: as for ``cfs``, used in each teacher's run.

    Attributes:
        merit_: CFS merit of the voted subset on all samples together.
        trace_: each teacher's subset, merit and sample count; vote counts per feature; the
            number of votes required.
    """

    name = "cfs-voting"

    def __init__(
        self,
        *,
        threshold: float = 0.5,
        max_stale: int = 5,
        locally_predictive: bool = True,
        direction: str = "forward",
    ):
        self.threshold = threshold
        self.max_stale = max_stale
        self.locally_predictive = locally_predictive
        self.direction = direction

    def _select(self, X, y, groups, episodes):
        _check_params(self)
        t = self.threshold
        if not is_number(t) or not 0.0 < t <= 1.0:
            raise ValueError(f"threshold must be a fraction of teachers in (0, 1]: got {t!r}")
        teachers: Any = [] if groups is None else np.unique(groups)
        if len(teachers) <= 1:
            mask = super()._select(X, y, groups, episodes)
            self.trace_ = {
                "voting": False,
                "reason": "one teacher or no groups: plain CFS on all samples",
                **self.trace_,
            }
            return mask
        codes, card = _dense_codes(X)
        runs, votes = [], np.zeros(X.shape[1], dtype=np.int64)
        for teacher in teachers:
            rows = groups == teacher
            su = SymmetricUncertainty(codes[rows], y[rows], card)
            result = run_cfs(su, int(self.max_stale), self.direction, bool(self.locally_predictive))
            votes[result["subset"]] += 1
            runs.append(
                {
                    "teacher": teacher.item() if hasattr(teacher, "item") else teacher,
                    "n_samples": int(rows.sum()),
                    "subset": result["subset"],
                    "merit": result["merit"],
                }
            )
        required = max(1, math.ceil(t * len(teachers) - 1e-9))
        mask = votes >= required
        chosen = np.flatnonzero(mask)
        pooled = SymmetricUncertainty(codes, y, card)
        self.merit_ = pooled.merit(chosen.tolist())
        self.trace_ = {
            "voting": True,
            "n_teachers": len(teachers),
            "required_votes": required,
            "teachers": runs,
            "votes": {int(f): int(votes[f]) for f in np.flatnonzero(votes)},
            "subset": chosen.tolist(),
        }
        return mask


@hookimpl
def afd_register_selectors(registry):
    registry.add(CFS)
    registry.add(CFSVoting)
