"""The self-contained HTML report (jinja2 templates shipped inside the package).

One page, no network and no JavaScript: inline CSS and inline SVG figures.  The template is
rendered with ``autoescape=True``, and every user-provided string (feature, teacher, selector
and solver names, labels, errors) reaches it as plain text, so it is escaped; the only markup
passed through unescaped is the SVG that :func:`afd_bench.reports.plots.render_svg` produced
(matplotlib escapes the text inside it).  The page holds no date or random id: the same
results give byte-identical HTML.
"""

from __future__ import annotations

import math
import os
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from jinja2 import Environment, PackageLoader
from markupsafe import Markup

import afd_bench.reports.figures as figures
import afd_bench.reports.plots as plots
import afd_bench.reports.tables as tables
from afd_bench.reports.texts import MARKOV_EXPLANATION, SYNTHETIC_NOTE

__all__ = ["SYNTHETIC_NOTE", "MARKOV_EXPLANATION", "build_context", "render_html", "write_html"]


def _environment() -> Environment:
    return Environment(
        loader=PackageLoader("afd_bench.reports"),
        autoescape=True,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
    )


def _table(df: Any) -> dict[str, Any]:
    """A DataFrame of display values as ``{"headers": [...], "rows": [[...], ...]}`` (str)."""
    if df is None or df.empty:
        return {"headers": [], "rows": []}
    return {
        "headers": [str(c) for c in df.columns],
        "rows": [
            ["" if v is None else str(v) for v in row]
            for row in df.itertuples(index=False, name=None)
        ],
    }


def _versions(results: Sequence[Any]) -> list[tuple[str, str]]:
    """Library versions from the runs' provenance (several values joined when they differ)."""
    seen: dict[str, set[str]] = {}
    commits: set[str] = set()
    for r in results:
        prov = r.provenance or {}
        for lib, v in (prov.get("versions") or {}).items():
            seen.setdefault(str(lib), set()).add(str(v))
        if prov.get("git_commit"):
            commits.add(str(prov["git_commit"]))
    out = [(lib, ", ".join(sorted(vs))) for lib, vs in sorted(seen.items())]
    if commits:
        out.append(("git commit", ", ".join(sorted(c[:12] for c in commits))))
    return out


def _curves(rows: Sequence[tuple[str, list[Any]]]) -> tuple[dict[str, list[Any]], dict[str, float]]:
    """Learning curves per trained method, and reference levels of untrained ones."""
    curves: dict[str, list[Any]] = {}
    refs: dict[str, float] = {}
    for method, runs in rows:
        ok = [r for r in runs if r.status == "ok"]
        cs = [r.curve for r in ok if r.curve and len(r.curve) >= 2]
        if cs:
            curves[method] = cs
            continue
        vals = [
            float(r.metrics["final_mean"]) for r in ok if r.metrics.get("final_mean") is not None
        ]
        if vals and tables.row_kind(runs[0].spec) in ("teacher", "lfd"):
            refs[method] = float(np.mean(vals))
    return curves, refs


def _wants_log(curves: Mapping[str, list[Any]]) -> bool:
    sizes = [p.get("policy_size") for cs in curves.values() for c in cs for p in c]
    pos = [float(s) for s in sizes if s is not None and float(s) > 0]
    return bool(pos) and max(pos) / min(pos) > 100.0


#: features table rows shown at once; the rest (chosen less often) fold into ``<details>``
FEATURE_ROWS = 20


def _split_features(wide: Any, limit: int = FEATURE_ROWS) -> tuple[Any, Any]:
    """The first ``limit`` rows of the features table and every key feature, then the rest.

    A selector that keeps a hundred features (``l1`` on Frogger) would otherwise push the
    plots a page down; the folded rows stay in the page, one click away.
    """
    if wide.empty:
        return wide, wide
    shown = (np.arange(len(wide)) < limit) | wide["Feature"].str.endswith(" (key)").to_numpy()
    return wide[shown], wide[~shown]


def _cell_maps(freq: Any, runs: Sequence[Any], key: str, figs: _Figures) -> list[dict[str, Any]]:
    """Frogger-style maps, one per selector, when every chosen feature names a cell."""
    if freq.empty or not all(plots.parse_cell(f) for f in freq["feature"]):
        return []
    chosen = {f for r in runs if r.status == "ok" for f in (r.selected_features or ())}
    names = sorted(f for f in chosen if plots.parse_cell(f))
    maps = []
    for i, sel in enumerate(sorted(freq["selector"].unique())):
        sub = freq[freq["selector"] == sel]
        fractions = dict(zip(sub["feature"], sub["fraction"], strict=True))
        number = figs.add(
            plots.plot_cell_map,
            f"{key}-map-{i}",
            size=(3.6, 3.4),
            fractions=fractions,
            names=names,
            title=str(sel),
        )
        maps.append({"selector": str(sel), "svg": number})
    return maps


def _demo_filters(runs: Sequence[Any]) -> str:
    """The demo set's filter steps as one line, medians over ``runs`` (empty if unrecorded).

    For example ``recorded 1,327 samples (40 episodes) → successful episodes 562 samples (20
    episodes) → without redundant idle samples 540 samples (20 episodes)``.
    """
    by_step: dict[str, list[tuple[int, int]]] = {}
    for r in runs:
        for step in ((r.metrics or {}).get("demo_filters") or {}).get("steps") or []:
            by_step.setdefault(str(step["step"]), []).append((step["samples"], step["episodes"]))
    return " → ".join(
        f"{name} {int(np.median([s for s, _ in v])):,} samples "
        f"({int(np.median([e for _, e in v])):,} episodes)"
        for name, v in by_step.items()
    )


class _Figures:
    """The page's figures, collected while its sections are built, then drawn together.

    :meth:`add` returns the figure's number, which stands in the section until :meth:`draw`
    draws every figure (in worker processes when there are many: :mod:`.figures`) and puts
    each SVG in its place.
    """

    def __init__(self) -> None:
        self.jobs: list[figures.FigureJob] = []

    def add(
        self, plot: Any, key: str, size: tuple[float, float] = (6.0, 3.6), **kwargs: Any
    ) -> int:
        self.jobs.append(figures.FigureJob(plot, key, size, kwargs))
        return len(self.jobs) - 1

    def draw(self, sections: Sequence[dict[str, Any]]) -> None:
        svgs = [Markup(svg) for svg in figures.draw_all(self.jobs)]
        for s in sections:
            for item in (*s["figures"], *s["maps"]):
                item["svg"] = svgs[item["svg"]]
            if s["feature_bars"] is not None:
                s["feature_bars"] = svgs[s["feature_bars"]]


def _section(
    index: int, domain: str, demos: str, runs: Sequence[Any], figs: _Figures
) -> dict[str, Any]:
    key = f"s{index}"
    max_return = tables.domain_max_return(domain, runs)
    comp = tables.comparison_table(runs, domain, demos, max_return=max_return)
    metric = str(comp["metric"].iloc[0]) if not comp.empty else "return"
    rows = tables.method_rows(runs)
    curves, refs = _curves(rows)
    shown: list[dict[str, Any]] = []
    if curves:
        for x in ("episodes", "steps"):
            number = figs.add(
                plots.plot_learning_curves,
                f"{key}-curve-{x}",
                curves=curves,
                x=x,
                metric=metric,
                references=refs,
            )
            shown.append(
                {
                    "title": f"Learning curves: {metric.replace('_', ' ')} vs {x} "
                    "(mean with 95% CI band over seeds)",
                    "svg": number,
                }
            )
        log_y = _wants_log(curves)
        number = figs.add(plots.plot_policy_size, f"{key}-size", curves=curves, log_y=log_y)
        shown.append(
            {"title": "Policy size vs steps" + (" (log scale)" if log_y else ""), "svg": number}
        )
    freq = tables.feature_frequency(runs)
    bars = None
    if not freq.empty:
        n_feats = min(20, freq["feature"].nunique())
        height = 1.0 + 0.22 * n_feats * max(1, freq["selector"].nunique())
        bars = figs.add(plots.plot_feature_frequency, f"{key}-freq", size=(6.0, height), freq=freq)
    features, more_features = _split_features(tables.feature_frequency_wide(freq))
    markov = (
        tables.markov_break_table(runs, max_return=max_return)
        if domain == tables.MARKOV_DOMAIN
        else None
    )
    ok = [r for r in runs if r.status == "ok"]
    samples = [r.metrics.get("n_demo_samples") for r in ok if r.metrics.get("n_demo_samples")]
    episodes = [r.metrics.get("n_demo_episodes") for r in ok if r.metrics.get("n_demo_episodes")]
    return {
        "anchor": f"section-{index}",
        "domain": domain,
        "demos": demos,
        "n_runs": len(runs),
        "n_ok": len(ok),
        "demo_samples": int(np.median(samples)) if samples else None,
        "demo_episodes": int(np.median(episodes)) if episodes else None,
        "demo_filters": _demo_filters(ok),
        "max_return": None
        if max_return is None or not math.isfinite(max_return)
        else tables.format_value(max_return),
        "comparison": _table(tables.format_comparison(comp)),
        "features": _table(features),
        "more_features": _table(more_features),
        "feature_bars": bars,
        "maps": _cell_maps(freq, runs, key, figs),
        "figures": shown,
        "markov": None if markov is None or markov.empty else _table(tables.format_markov(markov)),
        "failed": _table(tables.failed_runs_table(runs)),
        "warnings": _table(tables.selector_warnings_table(runs)),
    }


def build_context(results: Sequence[Any], title: str = "afd_bench report") -> dict[str, Any]:
    """Everything the template shows, as plain strings, numbers and SVG markup."""
    results = list(results)
    statuses = [r.status for r in results]
    figs = _Figures()
    sections = [
        _section(i, domain, demos, runs, figs)
        for i, ((domain, demos), runs) in enumerate(tables.groups(results).items())
    ]
    figs.draw(sections)
    return {
        "title": title,
        "n_runs": len(results),
        "n_ok": statuses.count("ok"),
        "n_failed": statuses.count("failed"),
        "n_timeout": statuses.count("timeout"),
        "n_other": sum(s not in ("ok", "failed", "timeout") for s in statuses),
        "versions": _versions(results),
        "note": SYNTHETIC_NOTE,
        "markov_explanation": MARKOV_EXPLANATION,
        "sections": sections,
        "failed": _table(tables.failed_runs_table(results)),
    }


def render_html(results: Sequence[Any], title: str = "afd_bench report") -> str:
    """The report page as a string (deterministic for the same results)."""
    return _environment().get_template("report.html.j2").render(**build_context(results, title))


def write_html(
    results: Sequence[Any], path: str | os.PathLike[str], title: str = "afd_bench report"
) -> Path:
    """Write the report to ``path`` atomically (a temporary file, then a rename).

    A reader never sees a half-written page, and a failure while rendering leaves any
    previous report in place.
    """
    target = Path(path)
    text = render_html(results, title)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o644)  # mkstemp's 0600 would make the shared report private
        os.replace(tmp, target)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    return target
