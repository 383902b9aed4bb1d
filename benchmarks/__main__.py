"""Run every benchmark against its peer and print one table of ratios.

Run from the repository root::

    python -m benchmarks [--quick] [--only NAME[,NAME]] [--full-suite] [--skip-peers]
                         [--out DIR] [--verbose] [--list]

Each script of this folder runs in its own subprocess (so one measurement's threads, caches
and memory do not disturb the next) with ``--json`` into a temporary file; the figures go
through ``measurements.build_table``, which checks the goals.  Written to ``--out`` (default:
the current directory): ``benchmarks-results.json`` (rows with their numbers, and each
script's figures), ``benchmarks-results.md`` (the table) and ``benchmarks-growth.png`` (cost
against work).  ``--quick`` passes each script its quick mode and leaves out the paper-suite
timings unless ``--only`` names them; ``--full-suite`` adds the full suite (about 20 minutes).
The exit status is 1 when a script failed (its error line is in the table), else 0.
"""

from __future__ import annotations

import argparse
import difflib
import json
import os
import platform
import re
import signal
import subprocess
import sys
import tempfile
import time
from datetime import UTC, datetime
from pathlib import Path

from .growth import plot
from .measurements import MEASUREMENTS, Measurement, build_table

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
EXCEPTION_LINE = re.compile(
    r"^(?:[A-Za-z_][\w.]*(?:Error|Exception|Interrupt)\b|Fatal Python error)"
)


def choose(only: str | None, quick: bool, full_suite: bool) -> tuple[list[Measurement], list[str]]:
    """The measurements to run, and notes on those left out (and how to ask for them)."""
    if only:
        names = [n.strip().removeprefix("bench_").removesuffix(".py") for n in only.split(",")]
        unknown = [n for n in names if n.replace("_", "-") not in MEASUREMENTS]
        if unknown:
            said = []
            for n in unknown:
                close = difflib.get_close_matches(n, list(MEASUREMENTS), 1)
                said.append(f"{n} (did you mean {close[0]}?)" if close else n)
            known = ", ".join(MEASUREMENTS)
            raise SystemExit(f"unknown measurement: {', '.join(said)}; known: {known}")
        wanted = {n.replace("_", "-") for n in names}
        return [m for m in MEASUREMENTS.values() if m.name in wanted], []
    chosen, notes = [], []
    for m in MEASUREMENTS.values():
        if m.name == "suite-full" and not full_suite:
            notes.append("Not run: suite-full (about 20 minutes; add --full-suite).")
        elif m.suite and quick and m.name != "suite-full":
            notes.append(f"Not run: {m.name} (--quick; ask with --only {m.name}).")
        else:
            chosen.append(m)
    return chosen, notes


def run_script(
    script: Path, args: list[str], json_path: Path, verbose: bool = False
) -> tuple[dict | None, str | None, int, float]:
    """Run one script with ``--json``: (figures, error line, exit status, seconds).

    The figures count when the script wrote them, whatever its exit status (several scripts
    exit 1 when a goal is missed); without them the error line is from ``error_line``.
    """
    if not script.exists():
        return None, f"{script.name} not found in benchmarks/", -1, 0.0
    if "--json" not in script.read_text(encoding="utf-8"):
        return None, f"{script.name} has no --json option", -1, 0.0
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(ROOT), env.get("PYTHONPATH")) if p)
    env.setdefault("PYTHONFAULTHANDLER", "1")  # a crash in compiled code still says where
    cmd = [sys.executable, str(script), *args, "--json", str(json_path)]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, check=False)
    took = time.perf_counter() - t0
    if verbose:
        print(proc.stdout, end="", flush=True)
        print(proc.stderr, end="", file=sys.stderr, flush=True)
    elif proc.returncode != 0 and proc.stderr.strip():
        print("\n".join(proc.stderr.rstrip().splitlines()[-15:]), file=sys.stderr, flush=True)
    figures, problem = None, None
    if json_path.exists():
        try:
            figures = json.loads(json_path.read_text(encoding="utf-8"))
        except ValueError as exc:
            problem = f"unreadable --json output ({exc})"
    if figures is None:
        problem = problem or error_line(proc.stderr, proc.returncode)
    return figures, problem, proc.returncode, took


def error_line(stderr: str, returncode: int) -> str:
    """The line that says why a script failed: its last exception line, else its last line."""
    lines = [ln.strip() for ln in stderr.splitlines() if ln.strip()]
    found = [ln for ln in lines if EXCEPTION_LINE.match(ln)]
    line = (found or lines or [""])[-1]
    if returncode < 0:
        try:
            name = signal.Signals(-returncode).name
        except ValueError:
            name = f"signal {-returncode}"
        return f"killed by {name}" + (f" ({line})" if line else "")
    return line or f"exit status {returncode} and no figures"


def machine() -> dict:
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
    return {
        "cpus": os.cpu_count(),
        "load_1min": load,
        "python": platform.python_version(),
        "system": platform.system(),
        "machine": platform.machine(),
    }


def parse(argv) -> argparse.Namespace:
    ap = argparse.ArgumentParser(prog="python -m benchmarks", description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="each script's quick mode; no suites")
    ap.add_argument("--only", metavar="NAME[,NAME]", help="only these measurements (see --list)")
    ap.add_argument("--full-suite", action="store_true", help="also time the full paper suite")
    ap.add_argument("--skip-peers", action="store_true", help="skip slow or optional peers")
    ap.add_argument("--out", type=Path, default=Path("."), help="folder for the results")
    ap.add_argument("--verbose", "-v", action="store_true", help="show each script's output")
    ap.add_argument("--list", action="store_true", help="list the measurements and exit")
    return ap.parse_args(argv)


def main(argv=None) -> int:
    args = parse(argv)
    if args.list:
        for m in MEASUREMENTS.values():
            print(f"{m.name:<12} {m.script:<24} {m.title}")
        return 0
    chosen, notes = choose(args.only, args.quick, args.full_suite)
    load_before = machine()["load_1min"]
    results: dict[str, dict] = {}
    errors: dict[str, str] = {}
    scripts: dict[str, dict] = {}
    interrupted = False
    with tempfile.TemporaryDirectory(prefix="afd-benchmarks-") as tmp:
        for i, m in enumerate(chosen, 1):
            script = HERE / m.script
            source = script.read_text(encoding="utf-8") if script.exists() else ""
            argv_m = m.arguments(source, args.quick, args.skip_peers)
            shown = " ".join([m.script, *argv_m])
            print(f"[{i}/{len(chosen)}] {m.name}: {shown}", flush=True)
            try:
                figures, problem, code, took = run_script(
                    script, argv_m, Path(tmp) / f"{m.name}.json", args.verbose
                )
            except KeyboardInterrupt:
                errors[m.name] = "interrupted (Ctrl-C)"
                notes.append("Interrupted: the measurements after this one were not run.")
                interrupted = True
                break
            if figures is not None:
                results[m.name] = figures
            else:
                errors[m.name] = problem or "failed"
            verdict = "figures written" if figures is not None else f"FAILED: {problem}"
            print(f"      {took:.0f} s, exit {code}, {verdict}", flush=True)
            scripts[m.name] = {
                "script": m.script,
                "args": argv_m,
                "exit_status": code,
                "seconds": took,
                "error": errors.get(m.name),
                "figures": figures,
            }
    args.out.mkdir(parents=True, exist_ok=True)
    try:
        png = plot(
            results.get("kernels"), results.get("selection"), args.out / "benchmarks-growth.png"
        )
    except Exception as exc:  # the table matters more than the picture
        png = None
        notes.append(f"No plot: {type(exc).__name__}: {exc}")
    table = build_table(results, errors, notes)
    host = dict(machine(), load_1min_before=load_before)
    header = (
        f"# Benchmarks ({'quick' if args.quick else 'normal'} mode)\n\n"
        f"{datetime.now(UTC):%Y-%m-%d %H:%M} UTC; {host['cpus']} CPUs, load "
        f"{load_before or 0:.1f} before and {host['load_1min'] or 0:.1f} after (a shared "
        f"machine's figures move with it); peers {'skipped' if args.skip_peers else 'run'}.\n\n"
    )
    plot_line = f"\n![cost against work]({png.name})\n" if png else ""
    (args.out / "benchmarks-results.md").write_text(
        header + table.markdown() + plot_line, encoding="utf-8"
    )
    payload = {
        "created": datetime.now(UTC).isoformat(timespec="seconds"),
        "machine": host,
        "options": {k: getattr(args, k) for k in ("quick", "only", "full_suite", "skip_peers")},
        "exit_status": table.exit_status,
        "rows": [r.to_json() for r in table.rows],
        "notes": table.notes,
        "scripts": scripts,
    }
    (args.out / "benchmarks-results.json").write_text(
        json.dumps(payload, indent=2, ensure_ascii=False) + "\n", encoding="utf-8"
    )
    print()
    print(table.markdown(), end="")
    written = ["benchmarks-results.json", "benchmarks-results.md"] + ([png.name] if png else [])
    print(f"\nwritten to {args.out}: {', '.join(written)}")
    return 130 if interrupted else table.exit_status


if __name__ == "__main__":
    raise SystemExit(main())
