"""The ``afd-bench`` command (also ``python -m afd_bench``).

::

    afd-bench --version
    afd-bench list [--json]
    afd-bench describe domain|selector|solver|suite NAME [--json]
    afd-bench demos DOMAIN --teachers all|best|NAME --episodes N -o FILE [--seed S]
                    [--param k=v ...]
    afd-bench select DEMOS --selector NAME [--param k=v ...] [--domain D]
                     [--keep successful|all] [--keep-idle] [--json]
    afd-bench compare [SUITE] [--domain D --demos ... --selectors a,b --solvers x,y --seeds N]
                      [--scale quick|full] [-o DIR] [--jobs N | --dask ADDRESS] [--timeout S]
                      [--keep successful|all] [--keep-idle] [--set KEY=VALUE ...]
    afd-bench report DIR [-o FILE] [--format html|md|csv|json]

Every NAME goes through one construction path (``afd_bench.plugins.build``): registered
names and ``prefix:argument`` forms (``gym:Taxi-v4``, ``sklearn:<dotted.path>``,
``features:a,b``) work in every command, in suites and from Python (``afd_bench.run_grid``).

Global options (before or after the command): ``--debug`` shows tracebacks, ``--no-plugins``
skips third-party plugins (sets ``AFD_BENCH_DISABLE_PLUGINS=1``).  Errors are one line on
stderr, ``afd-bench: error: ...``; exit codes: 0 success, 1 a run or plugin failed, 2 bad
input, 130 interrupted.  Results go to stdout, progress and warnings to stderr.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
import tomllib
import traceback
import warnings
from pathlib import Path
from typing import Any

from afd_bench.errors import AfdBenchError, InputError, PluginError, did_you_mean
from afd_bench.plugins import DISABLE_ENV, KINDS, PluginLoadWarning, build, load_plugins
from afd_bench.progress import ProgressPrinter, score_text
from afd_bench.store import Store
from afd_bench.version import __version__

DEFAULT_OUTPUT = "afd-results"
FORMATS = ("html", "md", "csv", "json")


class _UsageError(InputError):
    """A command line argparse rejects."""


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser that raises instead of printing usage and exiting."""

    def error(self, message: str):  # type: ignore[override]
        raise _UsageError(f"{message} (see '{self.prog} --help')")


def _global_options(parser: argparse.ArgumentParser, suppress: bool) -> None:
    default = argparse.SUPPRESS if suppress else False
    parser.add_argument(
        "--debug", action="store_true", default=default, help="show the traceback of an error"
    )
    parser.add_argument(
        "--no-plugins",
        action="store_true",
        default=default,
        help=f"do not load third-party plugins (sets {DISABLE_ENV}=1)",
    )


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``afd-bench`` (exposed for documentation and tests)."""
    p = _Parser(
        prog="afd-bench",
        description="Abstraction from Demonstration benchmarks: "
        "select the features teachers use, learn in the small space, compare.",
    )
    p.add_argument("--version", action="version", version=f"afd-bench {__version__}")
    _global_options(p, suppress=False)
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    c = sub.add_parser("list", help="list plugins (domains, selectors, solvers, suites)")
    c.add_argument("--json", action="store_true", help="print JSON")
    _global_options(c, suppress=True)

    c = sub.add_parser("demos", help="record demonstrations of a domain's teachers")
    c.add_argument("domain", metavar="DOMAIN")
    c.add_argument(
        "--teachers",
        default="all",
        metavar="all|best|NAME",
        help="which teachers play (default: all)",
    )
    c.add_argument(
        "--episodes",
        type=_positive_int,
        default=None,
        metavar="N",
        help="episodes per teacher (default: the domain's default)",
    )
    c.add_argument(
        "-o", "--output", required=True, metavar="FILE", help="the .csv or .parquet file to write"
    )
    c.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="K=V",
        help="a domain parameter; V is read as a TOML value (repeatable)",
    )
    c.add_argument(
        "--seed",
        type=int,
        default=0,
        metavar="S",
        help="seed (the same recording as runs of this seed; default 0)",
    )
    _global_options(c, suppress=True)

    c = sub.add_parser("select", help="run a feature selector on a demonstrations file")
    c.add_argument("demos", metavar="DEMOS", help="a .csv or .parquet demonstrations file")
    c.add_argument("--selector", required=True, metavar="NAME")
    c.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="K=V",
        help="a selector parameter; V is read as a TOML value (repeatable)",
    )
    c.add_argument(
        "--domain",
        metavar="D",
        help="the domain to check the file against (default: the one it records)",
    )
    _filter_options(c)
    c.add_argument(
        "--seed",
        type=int,
        default=0,
        metavar="S",
        help="seed for a selector's random_state (default 0)",
    )
    c.add_argument("--json", action="store_true", help="print JSON")
    _global_options(c, suppress=True)

    c = sub.add_parser("compare", help="run a suite (default: the paper suite, quick)")
    c.add_argument(
        "suite",
        nargs="?",
        default="paper",
        metavar="SUITE",
        help="a suite name or .toml file (default: paper)",
    )
    c.add_argument("--domain", metavar="D", help="only the suite's experiments on domain D")
    c.add_argument(
        "--demos", type=_names, metavar="all|best|first:K|FILE", help="demo sets, comma-separated"
    )
    c.add_argument("--selectors", type=_names, metavar="a,b", help="selectors (a grid)")
    c.add_argument("--solvers", type=_names, metavar="x,y", help="solvers (a grid)")
    c.add_argument("--seeds", type=_positive_int, metavar="N", help="seeds 0..N-1")
    c.add_argument("--scale", choices=("quick", "full"), default="quick")
    c.add_argument(
        "-o",
        "--output",
        default=DEFAULT_OUTPUT,
        metavar="DIR",
        help=f"output folder (default: ./{DEFAULT_OUTPUT}/)",
    )
    ex = c.add_mutually_exclusive_group()
    ex.add_argument(
        "--jobs",
        type=_positive_int,
        default=None,
        metavar="N",
        help="local worker processes (default: one per CPU core; 1 runs in this process)",
    )
    ex.add_argument("--dask", metavar="ADDRESS", help="a Dask scheduler, tcp://host:8786")
    c.add_argument(
        "--timeout", type=_positive_float, metavar="S", help="seconds per run (overrides the suite)"
    )
    _filter_options(c)
    c.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="K=V",
        dest="settings",
        help="override a setting: budget.episodes=5000, evaluation.every=20, "
        "selector.tol_step=0.01, solver.alpha=0.2, domain.max_steps=300, "
        "demo_episodes=10 (repeatable; V is read as TOML)",
    )
    _global_options(c, suppress=True)

    c = sub.add_parser("describe", help="show a plugin's parameters (a domain's features)")
    c.add_argument("kind", choices=KINDS, metavar="KIND", help=", ".join(KINDS))
    c.add_argument("name", metavar="NAME")
    c.add_argument("--json", action="store_true", help="print JSON")
    _global_options(c, suppress=True)

    c = sub.add_parser("report", help="write the report of an output folder")
    c.add_argument("dir", metavar="DIR")
    c.add_argument(
        "-o",
        "--output",
        metavar="FILE",
        help="where to write (default: DIR/report.html, or stdout for md/csv/json)",
    )
    c.add_argument(
        "--format",
        choices=FORMATS,
        default=None,
        help="html, md, csv or json (default: from FILE's extension, else html)",
    )
    _global_options(c, suppress=True)
    return p


def _filter_options(c: argparse.ArgumentParser) -> None:
    c.add_argument(
        "--keep",
        choices=("successful", "all"),
        default=None,
        help="which episodes of the demonstrations to keep (default: successful "
        "where the domain measures success, else all)",
    )
    c.add_argument(
        "--keep-idle",
        action="store_false",
        dest="drop_idle",
        default=None,
        help="keep redundant idle samples (default: drop them)",
    )


def _default_jobs() -> int:
    """One worker per usable core (at most 8): the grid's runs are independent."""
    try:
        cores = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        cores = os.cpu_count() or 1
    return max(1, min(8, cores))


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {value}")
    return value


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be positive, got {text}")
    return value


def _names(text: str) -> list[str]:
    names = [n.strip() for n in text.split(",") if n.strip()]
    if not names:
        raise argparse.ArgumentTypeError(f"expected comma-separated names, got {text!r}")
    return names


def main(argv: list[str] | None = None) -> int:
    """Run ``afd-bench`` with ``argv`` (default: ``sys.argv[1:]``); return the exit code."""
    debug = "--debug" in (sys.argv[1:] if argv is None else argv)
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as exc:  # --help, --version
        return int(exc.code or 0) if isinstance(exc.code, int | None) else 2
    except AfdBenchError as exc:
        return _fail(exc, exc.exit_code, debug)
    debug = bool(args.debug)
    saved_env = os.environ.get(DISABLE_ENV)
    if args.no_plugins:
        os.environ[DISABLE_ENV] = "1"
    try:
        if args.command is None:
            raise _UsageError(
                "a command is required: list, describe, demos, select, compare or "
                "report (see 'afd-bench --help')"
            )
        return COMMANDS[args.command](args)
    except AfdBenchError as exc:
        if exc.exit_code == 130:  # CompareInterrupted: the message is not an error
            print(f"afd-bench: {exc}", file=sys.stderr)
            return exc.exit_code
        return _fail(exc, exc.exit_code, debug)
    except KeyboardInterrupt:
        print("afd-bench: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:
        if debug:
            traceback.print_exc()
        first = (str(exc).strip().splitlines() or [""])[0]
        print(
            f"afd-bench: error: unexpected {type(exc).__name__}: {first} "
            "(rerun with --debug to see the traceback)",
            file=sys.stderr,
        )
        return 1
    finally:
        if args.no_plugins:
            if saved_env is None:
                os.environ.pop(DISABLE_ENV, None)
            else:
                os.environ[DISABLE_ENV] = saved_env


def _fail(exc: BaseException, code: int, debug: bool) -> int:
    if debug:
        traceback.print_exception(exc)
    message = " ".join(str(exc).split("\n")).strip()
    print(f"afd-bench: error: {message}", file=sys.stderr)
    return code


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
