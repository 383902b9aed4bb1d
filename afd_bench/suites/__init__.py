"""Suites: grids of runs written in TOML; the built-in ones (``paper.toml``) live here.

A suite names experiments; an experiment is one domain with its demo sets, the methods to
compare (each a selector x solver pair with a row label) and the seeds::

    name = "my-suite"
    description = "What the suite shows."

    [defaults]                      # settings every experiment starts from
    seeds = 10                      # N (seeds 0..N-1) or a list of seeds
    timeout = 1800                  # seconds per run; past it the run is stored as "timeout"
    evaluation = { every = 10, episodes = 10, final_episodes = 100 }

    [defaults.scale.quick]          # settings for one scale ("quick", "full", ...)
    seeds = 2

    [experiments.pong]              # one experiment (the table key is its name)
    title = "Table 1: Pong with good demonstrations"
    domain = "pong"
    domain_params = {}
    demos = ["all"]                 # all, best, first:K, a teacher's name or a file
    demo_episodes = 23              # episodes recorded per teacher
    budget = { episodes = 2000 }

    [experiments.pong.scale.quick]
    budget = { episodes = 200 }

    [[experiments.pong.methods]]    # one row of the comparison table
    label = "AfD C4.5-greedy"
    selector = "c45-greedy"
    selector_params = {}
    solver = "mc"
    solver_params = {}

    [[experiments.pong.methods]]
    label = "RL alone (Sarsa)"
    selector = "all"
    solver = "sarsa-lambda"
    budget = { episodes = 5000 }
    scale.quick = { budget = { episodes = 300 } }

Settings (``seeds, demos, demo_episodes, domain_params, budget, evaluation, timeout,
max_table_entries``) may appear in ``defaults``, in an experiment and in a method, and in the
``scale.<name>`` table of each.  They are applied in this order, later ones winning:
defaults, experiment, method, then defaults' scale, experiment's scale, method's scale, then
overrides (the command line).  Tables (``budget``, ``evaluation``, ``domain_params``,
``selector_params``, ``solver_params``) are merged key by key; other values are replaced.
``budget`` takes the keys of ``afd_bench.solvers.Budget`` (``episodes``, ``steps``),
``evaluation`` those of ``afd_bench.solvers.EvalSettings``.

Adding an experiment is a pure TOML edit.  ``expand(suite, scale, overrides)`` turns a suite
into the list of ``RunSpec`` to run: experiments x demo sets x methods x seeds.
"""

from __future__ import annotations

import tomllib
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, fields
from pathlib import Path
from typing import TYPE_CHECKING, Any

from afd_bench.errors import SpecError, did_you_mean
from afd_bench.hookspecs import hookimpl

if TYPE_CHECKING:
    from afd_bench.experiment import RunSpec

HERE = Path(__file__).resolve().parent

SETTINGS = ("seeds", "demos", "demo_episodes", "domain_params", "budget", "evaluation",
            "timeout", "max_table_entries")
TABLES = ("budget", "evaluation", "domain_params", "selector_params", "solver_params")
SUITE_KEYS = ("name", "description", "defaults", "experiments")
EXPERIMENT_KEYS = ("title", "description", "domain", "methods", "scale", *SETTINGS)
METHOD_KEYS = ("label", "selector", "selector_params", "solver", "solver_params", "scale",
               *SETTINGS)
OVERRIDE_KEYS = ("domain", "experiments", "selectors", "solvers", *SETTINGS)
BUILTIN_SCALES = ("quick", "full")


@hookimpl
def afd_register_suites(registry):
    for path in sorted(HERE.glob("*.toml")):
        registry.add(path, name=path.stem)


@dataclass(frozen=True)
class Suite:
    """A parsed, validated suite: its name, description and experiments (by name)."""

    name: str
    description: str
    defaults: dict[str, Any]
    experiments: dict[str, dict[str, Any]]
    source: str = ""

    def scales(self) -> list[str]:
        """Scales this suite defines settings for, plus the built-in ``quick`` and ``full``."""
        found = dict.fromkeys(BUILTIN_SCALES)
        for table in self._tables():
            found.update(dict.fromkeys(table.get("scale", {})))
        return list(found)

    def domains(self) -> list[str]:
        return list(dict.fromkeys(e["domain"] for e in self.experiments.values()))

    def _tables(self) -> Iterable[dict[str, Any]]:
        yield self.defaults
        for exp in self.experiments.values():
            yield exp
            yield from exp["methods"]


def load_suite(suite: str | Path) -> Suite:
    """Load a suite by registered name (``"paper"``) or from a TOML file path."""
    path = Path(suite)
    if isinstance(suite, Path) or path.suffix.lower() == ".toml" or path.is_file():
        return parse_suite(_read(path), str(path), default_name=path.stem)
    from afd_bench.plugins import load_plugins

    obj = load_plugins().suites.get(str(suite))
    if isinstance(obj, Path) or (isinstance(obj, str) and "\n" not in obj):
        return parse_suite(_read(Path(obj)), str(obj), default_name=str(suite))
    return parse_suite(str(obj), f"suite {suite!r}", default_name=str(suite))


def _read(path: Path) -> str:
    try:
        return path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise SpecError(f"{path}: no such suite file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise SpecError(f"{path}: cannot read the suite: {exc}") from None


def parse_suite(text: str, source: str = "<suite>", default_name: str = "suite") -> Suite:
    """Parse and validate a suite's TOML text (``source`` names it in error messages)."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SpecError(f"{source}: not valid TOML: {exc}") from None
    _check_keys(data, SUITE_KEYS, source)
    defaults = _table(data.get("defaults", {}), f"{source}: [defaults]")
    _check_keys(defaults, ("scale", *SETTINGS), f"{source}: [defaults]")
    _check_scales(defaults, SETTINGS, f"{source}: [defaults]")
    experiments = _table(data.get("experiments", {}), f"{source}: [experiments]")
    if not experiments:
        raise SpecError(f"{source}: the suite has no [experiments.NAME] table")
    checked = {}
    for name, exp in experiments.items():
        where = f"{source}: [experiments.{name}]"
        exp = dict(_table(exp, where))
        _check_keys(exp, EXPERIMENT_KEYS, where)
        _check_scales(exp, SETTINGS, where)
        if not isinstance(exp.get("domain"), str) or not exp["domain"]:
            raise SpecError(f"{where}: 'domain' (a domain name) is required")
        methods = exp.get("methods")
        if not isinstance(methods, list) or not methods:
            raise SpecError(f"{where}: needs at least one [[experiments.{name}.methods]] entry")
        exp["methods"] = [_check_method(m, f"{where} method {i + 1}")
                          for i, m in enumerate(methods)]
        labels = [m["label"] for m in exp["methods"]]
        dupes = sorted({lab for lab in labels if labels.count(lab) > 1})
        if dupes:
            raise SpecError(f"{where}: two methods share the label {dupes[0]!r}")
        checked[str(name)] = exp
    return Suite(name=str(data.get("name", default_name)),
                 description=str(data.get("description", "")), defaults=dict(defaults),
                 experiments=checked, source=source)


def _check_method(method: Any, where: str) -> dict[str, Any]:
    method = dict(_table(method, where))
    _check_keys(method, METHOD_KEYS, where)
    _check_scales(method, ("selector_params", "solver_params", *SETTINGS), where)
    for key in ("selector", "solver"):
        if not isinstance(method.get(key), str) or not method[key]:
            raise SpecError(f"{where}: {key!r} (a {key} name) is required")
    method.setdefault("label", f"{method['selector']} + {method['solver']}")
    if not isinstance(method["label"], str) or not method["label"]:
        raise SpecError(f"{where}: 'label' must be a non-empty string")
    return method


def _table(value: Any, where: str) -> Mapping[str, Any]:
    if not isinstance(value, Mapping):
        raise SpecError(f"{where}: expected a table, got {type(value).__name__} {value!r}")
    return value


def _check_keys(table: Mapping[str, Any], allowed: Iterable[str], where: str) -> None:
    allowed = list(allowed)
    for key in table:
        if key not in allowed:
            raise SpecError(f"{where}: unknown key {key!r}{did_you_mean(key, allowed)}"
                            f" Allowed: {', '.join(allowed)}.")
    for key in TABLES:
        if key in table:
            _table(table[key], f"{where} {key}")


def _check_scales(table: Mapping[str, Any], allowed: Iterable[str], where: str) -> None:
    for scale, settings in _table(table.get("scale", {}), f"{where} scale").items():
        _check_keys(_table(settings, f"{where} scale.{scale}"), allowed,
                    f"{where} scale.{scale}")


def _merge(layers: Iterable[Mapping[str, Any]], keys: Iterable[str]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for layer in layers:
        for key in keys:
            if key not in layer:
                continue
            value = layer[key]
            if key in TABLES:
                out[key] = {**out.get(key, {}), **dict(value)}
            else:
                out[key] = value
    return out


def _seeds(value: Any, where: str) -> list[int]:
    if isinstance(value, bool):
        raise SpecError(f"{where}: seeds must be a count or a list of integers, got {value!r}")
    if isinstance(value, int):
        if value < 1:
            raise SpecError(f"{where}: seeds must be at least 1, got {value}")
        return list(range(value))
    if (isinstance(value, list) and value
            and all(isinstance(s, int) and not isinstance(s, bool) for s in value)):
        return list(dict.fromkeys(value))
    raise SpecError(f"{where}: seeds must be a count or a list of integers, got {value!r}")


def _demo_sets(value: Any, where: str) -> list[str]:
    sets = [value] if isinstance(value, str) else value
    if not isinstance(sets, list) or not sets or not all(isinstance(d, str) for d in sets):
        raise SpecError(f"{where}: demos must be a demo set name or a list of them, "
                        f"got {value!r}")
    return list(dict.fromkeys(sets))


def _grid_methods(exp: dict[str, Any], selectors: list[str] | None,
                  solvers: list[str] | None) -> list[dict[str, Any]]:
    """The experiment's methods, or the selectors x solvers grid the overrides ask for.

    When only one axis is given, the other comes from the experiment's methods.  A grid cell
    that matches a method of the experiment is that method (with its label and parameters);
    otherwise it takes the selector's and the solver's settings from the first method using
    each, and the label ``"selector + solver"``.
    """
    methods = exp["methods"]
    if not selectors and not solvers:
        return methods
    sel_axis = selectors or list(dict.fromkeys(m["selector"] for m in methods))
    sol_axis = solvers or list(dict.fromkeys(m["solver"] for m in methods))
    out = []
    for sel in sel_axis:
        for sol in sol_axis:
            same = [m for m in methods if m["selector"] == sel and m["solver"] == sol]
            if same:
                out.extend(same)
                continue
            by_sel: dict[str, Any] = next((m for m in methods if m["selector"] == sel), {})
            by_sol: dict[str, Any] = next((m for m in methods if m["solver"] == sol), {})
            cell: dict[str, Any] = {k: v for k, v in by_sol.items()
                                    if k not in ("label", "selector", "selector_params", "scale")}
            cell.update(selector=sel, solver=sol, label=f"{sel} + {sol}")
            if "selector_params" in by_sel:
                cell["selector_params"] = by_sel["selector_params"]
            scales: dict[str, dict[str, Any]] = {}
            for scale, settings in by_sol.get("scale", {}).items():
                scales[scale] = {k: v for k, v in settings.items() if k != "selector_params"}
            for scale, settings in by_sel.get("scale", {}).items():
                if "selector_params" in settings:
                    scales.setdefault(scale, {})["selector_params"] = settings["selector_params"]
            cell["scale"] = scales
            out.append(cell)
    return out


def expand(suite: Suite, scale: str = "quick",
           overrides: Mapping[str, Any] | None = None) -> list[RunSpec]:
    """The runs of ``suite`` at ``scale``: experiments x demo sets x methods x seeds.

    Args:
        suite: a loaded suite (``load_suite``).
        scale: which ``scale.<name>`` settings apply (``quick`` or ``full``).
        overrides: the last layer of settings (``seeds``, ``demos``, ``timeout``, ``budget``,
            ...) plus filters: ``domain`` keeps the experiments on that domain (when there
            are none and both ``selectors`` and ``solvers`` are given, one experiment named
            after the domain is made from the defaults), ``experiments`` keeps those named,
            and ``selectors``/``solvers`` (lists of names) replace the methods by a grid
            (see ``_grid_methods``).

    Raises:
        SpecError: a bad scale, filter, setting or parameter (names where it is).
        UnknownPluginError: a domain, selector or solver name no plugin registered.
    """
    from afd_bench.experiment import RunSpec

    overrides = {k: v for k, v in dict(overrides or {}).items() if v is not None}
    _check_keys(overrides, OVERRIDE_KEYS, "overrides")
    if scale not in suite.scales():
        raise SpecError(f"unknown scale {scale!r}{did_you_mean(scale, suite.scales())}"
                        f" Suite {suite.name!r} has: {', '.join(suite.scales())}.")
    experiments = _select_experiments(suite, overrides)
    selectors, solvers = overrides.get("selectors"), overrides.get("solvers")
    specs: list[RunSpec] = []
    for name, exp in experiments.items():
        where = f"{suite.source}: [experiments.{name}]"
        for method in _grid_methods(exp, selectors, solvers):
            layers = [suite.defaults, exp, method]
            layers += [layer.get("scale", {}).get(scale, {}) for layer in layers]
            layers.append(overrides)
            settings = _merge(layers, ("selector_params", "solver_params", *SETTINGS))
            mwhere = f"{where} method {method['label']!r}"
            for demos in _demo_sets(settings.get("demos", "all"), mwhere):
                for seed in _seeds(settings.get("seeds", 1), mwhere):
                    specs.append(RunSpec(
                        domain=exp["domain"], selector=method["selector"],
                        solver=method["solver"], seed=seed, demos=demos,
                        demo_episodes=settings.get("demo_episodes"),
                        domain_params=dict(settings.get("domain_params", {})),
                        selector_params=dict(settings.get("selector_params", {})),
                        solver_params=dict(settings.get("solver_params", {})),
                        budget=dict(settings.get("budget", {})),
                        evaluation=dict(settings.get("evaluation", {})),
                        scale=scale, timeout=_timeout(settings.get("timeout"), mwhere),
                        max_table_entries=int(settings.get("max_table_entries", 2_000_000)),
                        label=method["label"], experiment=name))
    check_specs(specs)
    return list({s.run_id: s for s in specs}.values())


def _timeout(value: Any, where: str) -> float | None:
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int | float) or value <= 0:
        raise SpecError(f"{where}: timeout must be a positive number of seconds, got {value!r}")
    return float(value)


def _select_experiments(suite: Suite, overrides: Mapping[str, Any]) -> dict[str, dict]:
    experiments = dict(suite.experiments)
    names = overrides.get("experiments")
    if names:
        for n in names:
            if n not in experiments:
                raise SpecError(f"suite {suite.name!r} has no experiment {n!r}"
                                f"{did_you_mean(n, experiments)} Experiments: "
                                f"{', '.join(experiments)}.")
        experiments = {n: experiments[n] for n in names}
    domain = overrides.get("domain")
    if domain:
        from afd_bench.plugins import load_plugins

        load_plugins().domains.get(domain)  # an unknown name lists what exists
        experiments = {n: e for n, e in experiments.items() if e["domain"] == domain}
        if not experiments:
            if not (overrides.get("selectors") and overrides.get("solvers")):
                raise SpecError(f"suite {suite.name!r} has no experiment on domain {domain!r} "
                                f"(its domains: {', '.join(suite.domains())}); give both "
                                "selectors and solvers to run a grid on it")
            experiments = {domain: {"domain": domain, "methods": [], "scale": {}}}
    return experiments


def check_specs(specs: Iterable[RunSpec]) -> None:
    """Fail early, before any run starts, on unknown plugin names or bad parameters.

    Each distinct selector and solver (with its parameters) is constructed once, as are
    ``Budget`` and ``EvalSettings``; domains are looked up by name.
    """
    from afd_bench.errors import InputError, UnknownPluginError
    from afd_bench.plugins import build, load_plugins
    from afd_bench.solvers.base import Budget, EvalSettings

    plugins = load_plugins()
    seen: set[str] = set()
    for spec in specs:
        where = f"{spec.experiment or spec.domain} / {spec.label or spec.method}"
        plugins.domains.get(spec.domain)
        for kind, name, params in (("selector", spec.selector, spec.selector_params),
                                   ("solver", spec.solver, spec.solver_params)):
            key = repr((kind, name, sorted(params.items())))
            if key in seen:
                continue
            seen.add(key)
            try:  # build() also takes "prefix:argument" specs such as sklearn:<path>
                build(kind, name, params)
            except UnknownPluginError:
                raise
            except InputError as exc:
                raise SpecError(f"{where}: {exc}") from None
            except (TypeError, ValueError) as exc:
                raise SpecError(f"{where}: bad parameters for {kind} {name!r}: {exc}") from None
        for cls, values, label in ((Budget, spec.budget, "budget"),
                                   (EvalSettings, spec.evaluation, "evaluation")):
            known = [f.name for f in fields(cls)]
            for key in values:
                if key not in known:
                    raise SpecError(f"{where}: unknown {label} setting {key!r}"
                                    f"{did_you_mean(key, known)} Allowed: {', '.join(known)}.")
