"""What the selectors chose: for each selector, in how many seeds it kept each feature."""

from __future__ import annotations

import json
from collections import Counter, defaultdict
from collections.abc import Sequence
from typing import Any

import pandas as pd

from afd_bench.reports.records import row_kind, run_label


def _method_signature(spec: Any) -> str:
    return json.dumps(
        [spec.selector, spec.selector_params, spec.solver, spec.solver_params],
        sort_keys=True,
        default=str,
    )


def _selection_by_seed(runs: Sequence[Any]) -> dict[str, dict[int, list[str]]]:
    """For each method: its feature selection per seed (AfD runs only, first ok run).

    Methods are named by their suite label, or by the selector when unlabelled.  Unlabelled
    methods (runs made through the Python API) that share a selector but differ in solver or
    parameters are named by ``run_label`` instead, with their parameters if that is not
    enough, so they stay apart rather than one hiding the others.
    """
    ok = [r for r in runs if r.status == "ok" and row_kind(r.spec) == "afd"]
    by_selector: dict[str, set[str]] = defaultdict(set)
    by_label: dict[str, set[str]] = defaultdict(set)
    for r in ok:
        if not getattr(r.spec, "label", None):
            sig = _method_signature(r.spec)
            by_selector[r.spec.selector].add(sig)
            by_label[run_label(r.spec)].add(sig)

    def name(spec: Any) -> str:
        if getattr(spec, "label", None):
            return str(spec.label)
        if len(by_selector[spec.selector]) == 1:
            return str(spec.selector)
        method = run_label(spec)
        if len(by_label[method]) > 1:
            params = {**spec.selector_params, **spec.solver_params}
            method += f" {json.dumps(params, sort_keys=True, default=str)}"
        return method

    out: dict[str, dict[int, list[str]]] = defaultdict(dict)
    for r in ok:
        method = name(r.spec)
        out[method].setdefault(int(r.spec.seed), list(r.selected_features or []))
    return {k: out[k] for k in sorted(out)}


def feature_frequency(runs: Sequence[Any]) -> pd.DataFrame:
    """How often each selector kept each feature across seeds (long format).

    Columns ``selector, feature, count, n_seeds, fraction, key``; ``key`` marks features that
    some run reported among the domain's key features.  Sorted by selector, then most
    frequent first, then name.
    """
    key: set[str] = set()
    for r in runs:
        kept = (r.metrics or {}).get("key_features_kept")
        if r.status == "ok" and kept:
            key.update(str(k) for k in kept)
    rows = []
    for selector, seeds in _selection_by_seed(runs).items():
        counts = Counter(f for feats in seeds.values() for f in set(feats))
        n = len(seeds)
        for feat, c in sorted(counts.items(), key=lambda kv: (-kv[1], kv[0])):
            rows.append(
                {
                    "selector": selector,
                    "feature": feat,
                    "count": c,
                    "n_seeds": n,
                    "fraction": c / n,
                    "key": feat in key,
                }
            )
    return pd.DataFrame(
        rows, columns=["selector", "feature", "count", "n_seeds", "fraction", "key"]
    )


def feature_frequency_wide(freq: pd.DataFrame) -> pd.DataFrame:
    """Features × selectors with ``count/n_seeds`` strings (most often chosen first).

    Built from the rows as plain Python (one pass), not a DataFrame filter per feature: with
    a hundred features per selector that loop was most of a report's table time.
    """
    if freq.empty:
        return pd.DataFrame()
    counts: dict[tuple[str, str], int] = {}
    totals: dict[str, int] = defaultdict(int)
    n_by: dict[str, int] = {}
    key: set[str] = set()
    columns = ("selector", "feature", "count", "n_seeds", "key")
    for sel, feat, count, n_seeds, is_key in zip(*(freq[c] for c in columns), strict=True):
        counts[(feat, sel)] = int(count)
        totals[feat] += int(count)
        n_by.setdefault(sel, int(n_seeds))
        if is_key:
            key.add(feat)
    selectors = sorted(n_by)
    rows = []
    for f in sorted(totals, key=lambda f: (-totals[f], f)):
        row = {"Feature": f + (" (key)" if f in key else "")}
        for s in selectors:
            row[s] = f"{counts.get((f, s), 0)}/{n_by[s]}"
        rows.append(row)
    return pd.DataFrame(rows)
