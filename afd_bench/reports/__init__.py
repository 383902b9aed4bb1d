"""Reports: comparison tables, plots and the self-contained HTML page.

Statistics (:mod:`~afd_bench.reports.stats`), tables (:mod:`~afd_bench.reports.tables`),
plots (:mod:`~afd_bench.reports.plots`) and the page (:mod:`~afd_bench.reports.html`) are
separate modules; the paper's figures live in :mod:`~afd_bench.reports.paper`.  The page's
figures are drawn together by :mod:`~afd_bench.reports.figures` (in worker processes when
cores are idle).  Only the page loads matplotlib and jinja2: the Markdown, CSV and JSON
outputs start without them.

The entry points take a list of ``afd_bench.experiment.RunResult``:

- ``render(results, "html")`` — the page as a string (:func:`write_html` writes it
  atomically);
- ``render(results, "md")`` — the comparison (and feature, Markov-break and failed-run)
  tables as Markdown;
- ``render(results, "csv")`` — one row per run, the JSON fields as columns
  (``selected_features`` joined by ``;``, ``error`` reduced to its first line);
- ``render(results, "json")`` — a JSON array, one object per run (full error text).
"""

from __future__ import annotations

import csv
import io
import json
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import afd_bench.reports.tables as tables
from afd_bench.errors import InputError
from afd_bench.reports.texts import MARKOV_EXPLANATION, SYNTHETIC_NOTE

__all__ = ["FORMATS", "render", "write_html", "render_markdown", "render_csv", "render_json"]

FORMATS = ("html", "md", "csv", "json")


def render_json(results: Sequence[Any]) -> str:
    """A JSON array with one object per run (fields ``tables.RUN_FIELDS``)."""
    records = [tables.run_record(r) for r in results]
    return json.dumps(records, indent=2, ensure_ascii=False, allow_nan=False) + "\n"


def render_csv(results: Sequence[Any]) -> str:
    """One CSV row per run; one physical line each (errors cut to their first line)."""
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(tables.RUN_FIELDS), lineterminator="\n")
    writer.writeheader()
    for r in results:
        rec = tables.run_record(r)
        rec["selected_features"] = ";".join(rec["selected_features"])
        rec["error"] = tables.first_line(rec["error"]) if rec["error"] else ""
        writer.writerow({k: "" if v is None else v for k, v in rec.items()})
    return buf.getvalue()


# "_" is left alone: CommonMark never reads an underscore inside a word as emphasis.
_MD_SPECIAL = str.maketrans({c: "\\" + c for c in "\\|`*[]<>"})


def md_escape(text: Any) -> str:
    """Text for a Markdown table cell: ``|`` and markup characters escaped, one line."""
    return " ".join(str(text).split()).translate(_MD_SPECIAL)


def _md_table(df: Any) -> str:
    if df is None or df.empty:
        return ""
    head = "| " + " | ".join(md_escape(c) for c in df.columns) + " |"
    rule = "|" + "|".join("---" for _ in df.columns) + "|"
    body = [
        "| " + " | ".join(md_escape("" if v is None else v) for v in row) + " |"
        for row in df.itertuples(index=False, name=None)
    ]
    return "\n".join([head, rule, *body]) + "\n"


def render_markdown(results: Sequence[Any], title: str = "afd_bench report") -> str:
    """The report's tables as Markdown, one section per (domain, demo set)."""
    results = list(results)
    statuses = [r.status for r in results]
    out = [
        f"# {md_escape(title)}\n",
        f"{len(results)} runs: {statuses.count('ok')} ok, {statuses.count('failed')} failed, "
        f"{statuses.count('timeout')} timed out.\n",
        f"> {SYNTHETIC_NOTE}\n",
    ]
    for (domain, demos), runs in tables.groups(results).items():
        max_return = tables.domain_max_return(domain, runs)
        out.append(f"## {md_escape(domain)} — demos: {md_escape(demos)}\n")
        comp = tables.comparison_table(runs, domain, demos, max_return=max_return)
        out.append(_md_table(tables.format_comparison(comp)))
        wide = tables.feature_frequency_wide(tables.feature_frequency(runs))
        if not wide.empty:
            out.append("### Features kept (seeds)\n")
            out.append(_md_table(wide))
        if domain == tables.MARKOV_DOMAIN:
            markov = tables.markov_break_table(runs, max_return=max_return)
            if not markov.empty:
                out.append("### Markov break\n")
                out.append(_md_table(tables.format_markov(markov)))
                out.append(f"{MARKOV_EXPLANATION}\n")
        warned = tables.selector_warnings_table(runs)
        if not warned.empty:
            out.append("### Selector warnings\n")
            out.append(_md_table(warned))
    failed = tables.failed_runs_table(results)
    if not failed.empty:
        out.append("## Failed runs\n")
        out.append(_md_table(failed))
    return "\n".join(out)


def write_html(
    results: Sequence[Any], path: str | os.PathLike[str], title: str = "afd_bench report"
) -> Path:
    """Write the HTML report to ``path`` atomically (:func:`afd_bench.reports.html.write_html`)."""
    # lazy: start-up time (matplotlib and jinja2 load only when a page is written)
    from afd_bench.reports.html import write_html as write

    return write(results, path, title)


def render(results: Sequence[Any], fmt: str = "html") -> str:
    """The report of ``results`` in format ``fmt`` (``html``, ``md``, ``csv`` or ``json``)."""
    results = list(results)
    if fmt == "html":
        # lazy: start-up time (matplotlib and jinja2 load only for the page)
        from afd_bench.reports.html import render_html

        return render_html(results)
    if fmt == "md":
        return render_markdown(results)
    if fmt == "csv":
        return render_csv(results)
    if fmt == "json":
        return render_json(results)
    raise InputError(f"unknown report format {fmt!r}; choose one of {', '.join(FORMATS)}")
