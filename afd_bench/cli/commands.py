"""The ``afd-bench`` commands: ``cmd_<name>(args) -> exit code``, and ``COMMANDS``."""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
import tomllib
import warnings
from pathlib import Path
from typing import Any

from afd_bench.cli.arguments import FORMATS
from afd_bench.errors import AfdBenchError, InputError, PluginError, did_you_mean
from afd_bench.plugins import KINDS, PluginLoadWarning, build, load_plugins
from afd_bench.progress import ProgressPrinter, score_text
from afd_bench.store import Store


def _default_jobs() -> int:
    """One worker per usable core (at most 8): the grid's runs are independent."""
    try:
        cores = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        cores = os.cpu_count() or 1
    return max(1, min(8, cores))


def _plugins(show_problems: bool = True) -> Any:
    """Build a fresh plugin set; report loading problems as one warning line each."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PluginLoadWarning)
        plugins = load_plugins(refresh=True)
    if show_problems:
        for problem in plugins.problems:
            print(f"afd-bench: warning: {problem}", file=sys.stderr)
    return plugins


# -- list -------------------------------------------------------------------------------------
def cmd_list(args: argparse.Namespace) -> int:
    plugins = _plugins(show_problems=False)
    rows = [entry.to_json() for entry in plugins.entries()]
    if args.json:
        print(json.dumps({"plugins": rows, "problems": list(plugins.problems)}, indent=2))
        return 0
    width = max([len(r["name"]) for r in rows] + [4])
    for kind in KINDS:
        kind_rows = [r for r in rows if r["kind"] == kind]
        print(f"{kind}s:")
        if not kind_rows:
            print("  (none)")
        for r in kind_rows:
            origin = f"{r['package']} {r['version']}"
            summary = f"  {r['summary']}" if r["summary"] else ""
            print(f"  {r['name']:<{width}}  {origin}{summary}")
    if plugins.problems:
        print("problems:")
        for problem in plugins.problems:
            print(f"  {problem}")
    return 0


# -- demos ------------------------------------------------------------------------------------
def cmd_demos(args: argparse.Namespace) -> int:
    # lazy: start-up time (`afd-bench --version` should not load the stack)
    from afd_bench.experiment import best_teacher, recorded_demos

    _plugins()
    out = Path(args.output)
    if out.suffix.lower() not in (".csv", ".parquet"):
        raise InputError(f"{out}: unknown file type; use .csv or .parquet")
    params = _parse_params(args.param)
    env = build("domain", args.domain, params)
    names = [t.name for t in env.teachers()]
    if not names:
        raise InputError(f"domain {args.domain!r} has no teachers to record")
    if args.teachers not in ("all", "best", *names):
        raise InputError(
            f"unknown teacher {args.teachers!r}{did_you_mean(args.teachers, names)}"
            f" Use all, best or one of: {', '.join(names)}."
        )
    # Same default and recording as the runs of this seed (None: each teacher's own count).
    episodes = args.episodes or env.default_demo_episodes
    demos = recorded_demos(
        args.domain,
        json.dumps(params, sort_keys=True),
        None if episodes is None else int(episodes),
        int(args.seed),
    )
    scores = demos.teacher_scores(env.metric)
    if args.teachers == "best":
        keep = [best_teacher(demos, names, env.metric)]
    elif args.teachers == "all":
        keep = names
    else:
        keep = [args.teachers]
    if keep != names:
        demos = demos.select_teachers(keep)
    demos.write(out)
    shown = ", ".join(f"{n} {score_text(scores[n], env.metric)}" for n in keep)
    print(
        f"wrote {out}: {len(demos)} samples, {demos.n_episodes} episodes, {len(keep)} "
        f"teacher{'s' if len(keep) != 1 else ''} ({shown})"
    )
    return 0


# -- select -----------------------------------------------------------------------------------
def _parse_params(items: list[str]) -> dict[str, Any]:
    params: dict[str, Any] = {}
    for item in items:
        key, sep, text = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise InputError(f"--param {item!r}: expected KEY=VALUE")
        try:
            params[key] = tomllib.loads(f"v = {text}")["v"]
        except tomllib.TOMLDecodeError:
            params[key] = text
    return params


def cmd_select(args: argparse.Namespace) -> int:
    # lazy: start-up time (`afd-bench --version` should not load the stack)
    import numpy as np
    from sklearn.utils._param_validation import InvalidParameterError

    from afd_bench.demos import read_demos
    from afd_bench.experiment import describe_filters, fit_selector, jsonable, seed_selector

    _plugins()
    params = _parse_params(args.param)
    selector = build("selector", args.selector, params)
    env = build("domain", args.domain) if args.domain else None
    demos = read_demos(args.demos, env)
    if env is None and demos.domain:
        try:
            env = build("domain", demos.domain)
        except AfdBenchError as exc:
            print(
                f"afd-bench: warning: {args.demos} records domain {demos.domain!r}, which "
                f"cannot be built here ({exc}); its features are not checked against it",
                file=sys.stderr,
            )
        else:
            demos = demos.bind(env, str(args.demos))
    demos = demos.filtered_for(env, args.keep, args.drop_idle)
    if len(demos) == 0:
        raise InputError(
            f"{args.demos}: no samples left after its filters "
            f"({describe_filters(demos)}); --keep all keeps every episode"
        )
    selector = seed_selector(selector, np.random.SeedSequence(args.seed))
    t0 = time.perf_counter()
    try:
        warned = fit_selector(selector, demos)
    except Exception as exc:
        kind = InputError if isinstance(exc, InvalidParameterError) else PluginError
        raise kind(f"selector {args.selector!r} failed: {type(exc).__name__}: {exc}") from exc
    seconds = time.perf_counter() - t0
    mask = np.asarray(selector.get_support(), dtype=bool)
    chosen = [n for n, keep in zip(demos.feature_names, mask, strict=True) if keep]
    filters = demos.info["filters"]
    if args.json:
        print(
            json.dumps(
                {
                    "selector": args.selector,
                    "params": jsonable(params),
                    "demos": str(args.demos),
                    "domain": demos.domain,
                    "n_samples": len(demos),
                    "n_features": len(demos.feature_names),
                    "filters": filters,
                    "selected_features": chosen,
                    "n_selected": len(chosen),
                    "seconds": seconds,
                    "trace": jsonable(getattr(selector, "trace_", None)),
                    "warnings": warned,
                },
                indent=2,
            )
        )
    else:
        for name in chosen:
            print(name)
        print(f"demonstrations: {describe_filters(demos)}", file=sys.stderr)
        print(
            f"{args.selector} chose {len(chosen)} of {len(demos.feature_names)} features "
            f"from {len(demos)} samples in {seconds:.2f} s",
            file=sys.stderr,
        )
    for line in warned:
        print(f"afd-bench: warning: {line}", file=sys.stderr)
    return 0


# -- compare ----------------------------------------------------------------------------------
def cmd_compare(args: argparse.Namespace) -> int:
    # lazy: start-up time (`afd-bench --version` should not load the stack)
    from afd_bench.api import run_grid

    _plugins()
    printer = ProgressPrinter(sys.stderr)

    def progress(event: dict[str, Any]) -> None:
        if event["event"] == "grid":
            print(
                f"afd-bench: suite {event['suite']!r} at scale {event['scale']} into "
                f"{event['output']}",
                file=sys.stderr,
            )
        else:
            printer(event)

    with printer:
        summary = run_grid(
            args.suite,
            scale=args.scale,
            output=args.output,
            domain=args.domain,
            demos=args.demos,
            selectors=args.selectors,
            solvers=args.solvers,
            seeds=args.seeds,
            timeout=args.timeout,
            keep=args.keep,
            drop_idle=args.drop_idle,
            settings=args.settings,
            jobs=args.jobs or _default_jobs(),
            dask=args.dask,
            progress=progress,
        )
    for line in summary.lines():
        print(line)
    print(f"results: {summary.store_path}")
    print(f"report: {summary.report_path}")
    return summary.exit_code


# -- describe ---------------------------------------------------------------------------------
def cmd_describe(args: argparse.Namespace) -> int:
    # lazy: start-up time (`afd-bench --version` should not load the stack)
    from afd_bench.describe import describe, format_description

    _plugins()
    info = describe(args.kind, args.name)
    if args.json:
        print(json.dumps(info, indent=2))
    else:
        sys.stdout.write(format_description(info))
    return 0


# -- report -----------------------------------------------------------------------------------
def cmd_report(args: argparse.Namespace) -> int:
    # lazy: start-up time (`afd-bench --version` should not load the stack)
    import afd_bench.reports as reports

    _plugins()
    folder = Path(args.dir)
    fmt = args.format
    if fmt is None:
        suffix = Path(args.output).suffix.lower().lstrip(".") if args.output else "html"
        fmt = {"htm": "html", "markdown": "md"}.get(suffix, suffix)
        if fmt not in FORMATS:
            raise InputError(
                f"cannot tell the format of {args.output!r}; give --format ({', '.join(FORMATS)})"
            )
    with Store(folder, create=False) as store:
        results = store.results()
        title = store.meta().get("last_compare", {}).get("title", f"afd-bench: {folder}")
    if fmt == "html":
        path = Path(args.output) if args.output else folder / "report.html"
        reports.write_html(results, path, title=title)
        print(f"wrote {path} ({len(results)} runs)")
        return 0
    text = reports.render(results, fmt)
    if args.output:
        Path(args.output).write_text(text, encoding="utf-8")
        print(f"wrote {args.output} ({len(results)} runs)", file=sys.stderr)
    else:
        sys.stdout.write(text if text.endswith("\n") else text + "\n")
    return 0


COMMANDS = {
    "list": cmd_list,
    "demos": cmd_demos,
    "select": cmd_select,
    "compare": cmd_compare,
    "describe": cmd_describe,
    "report": cmd_report,
}
