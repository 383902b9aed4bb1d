"""Report tables as pandas DataFrames, built from a list of ``RunResult``.

- :func:`runs_table` — one row per run with the fields of ``afd-bench report --format json``
  (from :mod:`afd_bench.reports.records`, re-exported here);
- :func:`groups` — runs split by (domain, demo set); runs with demo set ``none`` (methods that
  need no demonstrations) join every demo set of their domain;
- :func:`comparison_table` — per (domain, demo set): teachers, RL alone, direct LfD and AfD
  (each selector × solver), the metric's mean with a 95% Student-t CI over seeds, seeds ok and
  failed, median episodes to converge (and to reach ``max_return``), features selected,
  selection time, and the paper's figure where one matches (:mod:`afd_bench.reports.paper`);
  :func:`format_comparison` turns it into display strings;
- :func:`feature_frequency` — for each selector, in how many seeds it kept each feature;
- :func:`markov_break_table` — the ``chain`` domain (the paper's Fig. 1): abstraction ×
  solver, how often the optimal policy was learned;
- :func:`failed_runs_table` — failed and timed-out runs with their one-line errors;
- :func:`selector_warnings_table` — the warnings selectors emitted in finished runs.

Numeric tables keep numbers (NaN where undefined); formatting is a separate step.
"""

from __future__ import annotations

import math
import warnings
from collections import Counter, defaultdict
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd

import afd_bench.reports.stats as stats
from afd_bench.plugins import load_plugins
from afd_bench.reports.formatting import format_value, interval
from afd_bench.reports.markov import (
    MARKOV_DOMAIN,
    NON_RL_SOLVERS,
    format_markov,
    markov_break_table,
)
from afd_bench.reports.paper import paper_figure
from afd_bench.reports.records import (
    RUN_FIELDS,
    first_line,
    row_kind,
    run_label,
    run_record,
    runs_table,
)
from afd_bench.reports.selection import feature_frequency, feature_frequency_wide

__all__ = [
    "RUN_FIELDS",
    "run_label",
    "row_kind",
    "method_rows",
    "run_record",
    "runs_table",
    "groups",
    "domain_max_return",
    "comparison_table",
    "format_comparison",
    "feature_frequency",
    "feature_frequency_wide",
    "markov_break_table",
    "format_markov",
    "failed_runs_table",
    "format_value",
    "first_line",
    "selector_warnings_table",
    "MARKOV_DOMAIN",
    "NON_RL_SOLVERS",
]

KIND_ORDER = {"teacher": 0, "rl": 1, "lfd": 2, "afd": 3}


def groups(results: Iterable[Any]) -> dict[tuple[str, str], list[Any]]:
    """Runs by (domain, demo set), sorted by domain then demo set.

    Runs whose demo set is ``none`` join every other demo set of their domain (RL alone does
    not depend on the demonstrations); a domain with only such runs gets a ``none`` group.
    """
    by: dict[tuple[str, str], list[Any]] = defaultdict(list)
    loose: dict[str, list[Any]] = defaultdict(list)
    for r in results:
        if r.spec.demos == "none":
            loose[r.spec.domain].append(r)
        else:
            by[(r.spec.domain, r.spec.demos)].append(r)
    for domain, runs in loose.items():
        keys = [k for k in by if k[0] == domain]
        for k in keys or [(domain, "none")]:
            by[k].extend(runs)
    return {k: by[k] for k in sorted(by, key=lambda k: (k[0], _demo_order(k[1])))}


def _demo_order(demos: str) -> tuple[int, str]:
    return ({"all": 0, "best": 1}.get(demos, 2), demos)


def _domain_attr(domain: str, name: str) -> Any:
    """A class attribute of the registered domain, best effort (None if unavailable)."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            reg = load_plugins().domains
            return getattr(reg.get(domain), name, None) if domain in reg else None
    except Exception:  # the report must render without a working registry
        return None


def domain_max_return(domain: str, runs: Sequence[Any] = ()) -> float | None:
    """The domain's ``max_return``: from the runs' info/metrics, else its registered class.

    The registry lookup is best effort (an unknown or unloadable domain gives None).
    """
    for r in runs:
        for src in (r.metrics or {}, r.info or {}):
            v = src.get("max_return") if isinstance(src, Mapping) else None
            if isinstance(v, int | float) and math.isfinite(v):
                return float(v)
    v = _domain_attr(domain, "max_return")
    return float(v) if isinstance(v, int | float) and math.isfinite(v) else None


def _metric_of(runs: Sequence[Any]) -> str:
    """The group's metric: what its ok runs report, else the registered domain's."""
    names = Counter(
        str(r.metrics.get("metric"))
        for r in runs
        if r.status == "ok" and r.metrics and r.metrics.get("metric")
    )
    if names:
        return names.most_common(1)[0][0]
    metric = _domain_attr(runs[0].spec.domain, "metric") if runs else None
    return metric if isinstance(metric, str) and metric else "return"


def method_rows(runs: Sequence[Any]) -> list[tuple[str, list[Any]]]:
    """The rows of a comparison table: (method label, its runs), in table order.

    Rows are ordered teacher, RL alone, direct LfD, AfD, then by label.  When the group mixes
    runs of several experiments, each row is one (label, experiment) and the label says which.
    """
    by: dict[tuple[int, str, str], list[Any]] = defaultdict(list)
    for r in runs:
        key = (
            KIND_ORDER[row_kind(r.spec)],
            run_label(r.spec),
            str(getattr(r.spec, "experiment", "") or ""),
        )
        by[key].append(r)
    several = len({k[2] for k in by}) > 1
    return [
        (f"{label} [{exp}]" if several and exp else label, by[(o, label, exp)])
        for (o, label, exp) in sorted(by)
    ]


def _teacher_range(ok: Sequence[Any]) -> tuple[float, float, str] | None:
    """(worst, best, best name) over the per-teacher means across seeds, if reported."""
    scores: dict[str, list[float]] = defaultdict(list)
    for r in ok:
        per = (r.info or {}).get("per_teacher") or {}
        if isinstance(per, Mapping):
            for name, v in per.items():
                if isinstance(v, int | float) and math.isfinite(v):
                    scores[str(name)].append(float(v))
    if not scores:
        return None
    means = {n: float(np.mean(v)) for n, v in scores.items()}
    best = max(sorted(means), key=lambda n: means[n])
    return min(means.values()), means[best], best


def comparison_table(
    runs: Sequence[Any],
    domain: str | None = None,
    demos: str | None = None,
    max_return: float | None = None,
    confidence: float = 0.95,
) -> pd.DataFrame:
    """The comparison table of one (domain, demo set) group; one row per method.

    Columns: ``method, kind, selector, solver, experiment, metric, mean, ci_low, ci_high,
    n_ok, n_failed, episodes_to_converge, n_converged, episodes_to_max, n_max,
    steps_to_converge, features, selection_seconds, key_features_kept, teacher_low,
    teacher_high, best_teacher, n_demo_samples, paper, paper_source, has_max``.  The metric
    is in the domain's units (success rate as a fraction); medians are over the ok runs that
    have the value (a run that never converged has none; ``n_converged`` counts those that did).
    """
    if not runs:
        return pd.DataFrame()
    domain = domain or runs[0].spec.domain
    demos = demos or runs[0].spec.demos
    metric = _metric_of(runs)
    has_max = max_return is not None or any(
        (r.metrics or {}).get("episodes_to_max") is not None for r in runs
    )
    out = []
    for method, rs in method_rows(runs):
        ok = [r for r in rs if r.status == "ok"]
        spec = rs[0].spec
        experiment = str(getattr(spec, "experiment", "") or "")
        kind = row_kind(spec)
        m = [r.metrics for r in ok]
        iv = stats.mean_ci([x.get("final_mean") for x in m], confidence)
        conv = stats.finite(x.get("episodes_to_converge") for x in m)
        top = stats.finite(x.get("episodes_to_max") for x in m)
        keys = [x.get("key_features_kept") for x in m if x.get("key_features_kept") is not None]
        trange = _teacher_range(ok) if kind == "teacher" else None
        fig = paper_figure(domain, demos, kind, spec.selector, spec.solver)
        out.append(
            {
                "method": method,
                "kind": kind,
                "selector": spec.selector,
                "solver": spec.solver,
                "experiment": experiment,
                "metric": metric,
                "mean": iv.mean,
                "ci_low": iv.low,
                "ci_high": iv.high,
                "n_ok": len(ok),
                "n_failed": len(rs) - len(ok),
                "episodes_to_converge": stats.median(conv),
                "n_converged": int(conv.size),
                "episodes_to_max": stats.median(top),
                "n_max": int(top.size),
                "steps_to_converge": stats.median(x.get("steps_to_converge") for x in m),
                "features": stats.median(x.get("n_selected") for x in m),
                "selection_seconds": stats.median(x.get("selection_seconds") for x in m),
                "key_features_kept": stats.median(len(k) for k in keys) if keys else float("nan"),
                "teacher_low": trange[0] if trange else float("nan"),
                "teacher_high": trange[1] if trange else float("nan"),
                "best_teacher": trange[2] if trange else "",
                "n_demo_samples": stats.median(x.get("n_demo_samples") for x in m),
                "paper": fig.text if fig else "",
                "paper_source": fig.source if fig else "",
                "has_max": has_max,
            }
        )
    return pd.DataFrame(out)


def _count(median: float, k: int, n: int, trained: bool) -> str:
    if not trained:
        return "–"
    if k == 0:
        return f"never (0/{n})" if n else "–"
    return f"{median:.0f} ({k}/{n})"


METRIC_TITLES = {"success_rate": "Success rate", "return": "Return"}


def format_comparison(df: pd.DataFrame) -> pd.DataFrame:
    """Display strings for a :func:`comparison_table` (column names are the headings)."""
    if df.empty:
        return pd.DataFrame()
    metric = str(df["metric"].iloc[0])
    title = f"{METRIC_TITLES.get(metric, metric)} (mean ± 95% CI)"
    has_max = bool(df["has_max"].iloc[0])
    rows = []
    for r in df.to_dict("records"):
        trained = r["kind"] in ("rl", "afd")
        notes = []
        if r["kind"] == "teacher" and math.isfinite(r["teacher_low"]):
            notes.append(
                f"per teacher {format_value(r['teacher_low'], metric)}–"
                f"{format_value(r['teacher_high'], metric)} (best: {r['best_teacher']})"
            )
        if math.isfinite(r["key_features_kept"]) and r["kind"] == "afd":
            notes.append(f"key features kept: {r['key_features_kept']:.0f}")
        row = {
            "Method": r["method"],
            title: interval(r["mean"], r["ci_low"], r["ci_high"], r["n_ok"], metric),
            "Seeds ok / failed": f"{r['n_ok']} / {r['n_failed']}",
            "Episodes to converge (median)": _count(
                r["episodes_to_converge"], r["n_converged"], r["n_ok"], trained
            ),
        }
        if has_max:
            row["Episodes to max (median)"] = _count(
                r["episodes_to_max"], r["n_max"], r["n_ok"], trained
            )
        row["Features (median)"] = (
            "–" if not math.isfinite(r["features"]) else f"{r['features']:.0f}"
        )
        row["Selection time (s)"] = (
            "–"
            if r["kind"] != "afd" or not math.isfinite(r["selection_seconds"])
            else f"{r['selection_seconds']:.2f}"
        )
        row["Paper"] = f"{r['paper']} ({r['paper_source']})" if r["paper"] else ""
        row["Notes"] = "; ".join(notes)
        rows.append(row)
    return pd.DataFrame(rows)


def failed_runs_table(runs: Iterable[Any]) -> pd.DataFrame:
    """Runs that did not finish ok: ``run_id, method, domain, demos, seed, status, error``."""
    rows = [
        {
            "run_id": r.run_id,
            "method": run_label(r.spec),
            "domain": r.spec.domain,
            "demos": r.spec.demos,
            "seed": int(r.spec.seed),
            "status": r.status,
            "error": first_line(r.error) or r.status,
        }
        for r in runs
        if r.status != "ok"
    ]
    return pd.DataFrame(
        rows, columns=["run_id", "method", "domain", "demos", "seed", "status", "error"]
    )


def selector_warnings_table(runs: Iterable[Any]) -> pd.DataFrame:
    """Finished runs whose selector warned: ``method, domain, demos, seed, warning``.

    One row per warning, so that a choice made on weak evidence is not read as a sound one.
    """
    rows = [
        {
            "method": run_label(r.spec),
            "domain": r.spec.domain,
            "demos": r.spec.demos,
            "seed": int(r.spec.seed),
            "warning": str(w),
        }
        for r in runs
        if r.status == "ok"
        for w in (r.metrics or {}).get("selector_warnings") or ()
    ]
    return pd.DataFrame(rows, columns=["method", "domain", "demos", "seed", "warning"])
