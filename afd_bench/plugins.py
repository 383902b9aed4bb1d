"""Plugin manager factory, guarded entry-point loading, registries and lookup by name.

Built-in plugins are modules listed in ``DEFAULT_PLUGINS``; they are registered exactly like
third-party ones, which come from the ``afd_bench`` entry-point group.  Entry points are loaded
one at a time so that a broken plugin only costs a warning.  Set ``AFD_BENCH_DISABLE_PLUGINS=1``
(or pass ``--no-plugins`` on the command line) to skip third-party plugins.
"""

from __future__ import annotations

import importlib
import importlib.metadata as md
import os
import sys
import warnings
from dataclasses import dataclass, field
from typing import Any

import pluggy

from afd_bench import hookspecs
from afd_bench.errors import DuplicatePluginError, PluginError, UnknownPluginError, did_you_mean

ENTRY_POINT_GROUP = "afd_bench"
DISABLE_ENV = "AFD_BENCH_DISABLE_PLUGINS"

DEFAULT_PLUGINS = (
    "afd_bench.domains.pong",
    "afd_bench.domains.frogger",
    "afd_bench.domains.gym",
    "afd_bench.domains.chain",
    "afd_bench.selectors.basic",
    "afd_bench.selectors.c45_greedy",
    "afd_bench.selectors.l1",
    "afd_bench.selectors.mutual_info",
    "afd_bench.selectors.mrmr",
    "afd_bench.selectors.sklearn",
    "afd_bench.selectors.cfs",
    "afd_bench.solvers.monte_carlo",
    "afd_bench.solvers.sarsa_lambda",
    "afd_bench.solvers.q_learning",
    "afd_bench.solvers.direct_lfd",
    "afd_bench.solvers.teacher",
    "afd_bench.suites",
)

KINDS = ("domain", "selector", "solver", "suite")


class PluginLoadWarning(UserWarning):
    """A plugin could not be loaded or failed while registering; the rest still works."""


@dataclass(frozen=True)
class Origin:
    """Where a registered entry came from: plugin module, distribution and its version."""

    plugin: str
    package: str
    version: str

    def __str__(self) -> str:
        return f"{self.package} {self.version} ({self.plugin})"

    def to_json(self) -> dict[str, str]:
        return {"plugin": self.plugin, "package": self.package, "version": self.version}


@dataclass(frozen=True)
class Entry:
    """One registered plugin object (a class, or a suite path) with its origin."""

    kind: str
    name: str
    obj: Any
    origin: Origin

    def to_json(self) -> dict[str, Any]:
        return {"kind": self.kind, "name": self.name, "summary": self.summary(),
                **self.origin.to_json()}

    def summary(self) -> str:
        """One line saying what the entry is: a suite's description, else the docstring's."""
        if self.kind == "suite" or isinstance(self.obj, str | os.PathLike):
            return _suite_summary(self.obj)
        doc = (getattr(self.obj, "__doc__", None) or "").strip().splitlines()
        return doc[0] if doc else ""


def _suite_summary(obj: Any) -> str:
    """The ``description`` (else ``name``) of a suite given as a TOML path or TOML text."""
    import tomllib

    try:
        if isinstance(obj, str) and "\n" in obj:
            text = obj
        else:
            with open(obj, encoding="utf-8") as fh:
                text = fh.read()
        data = tomllib.loads(text)
    except (OSError, TypeError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        return f"(unreadable suite: {type(exc).__name__}: {exc})"
    return str(data.get("description") or data.get("name") or "")


class Registry:
    """Named entries of one kind; ``add`` raises on a name two plugins claim."""

    def __init__(self, kind: str):
        self.kind = kind
        self._entries: dict[str, Entry] = {}
        self._origin: Origin | None = None

    def add(self, obj: Any, name: str | None = None) -> Any:
        """Register ``obj`` under ``name`` (default: its ``name`` attribute); returns ``obj``."""
        name = name if name is not None else getattr(obj, "name", None)
        if not isinstance(name, str) or not name:
            raise PluginError(f"a {self.kind} plugin {obj!r} has no string 'name' attribute")
        origin = self._origin or Origin(getattr(obj, "__module__", "?"), "?", "?")
        if name in self._entries:
            other = self._entries[name].origin
            raise DuplicatePluginError(
                f"two plugins register a {self.kind} named {name!r}: {other} and {origin}")
        self._entries[name] = Entry(self.kind, name, obj, origin)
        return obj

    def get(self, name: str) -> Any:
        """Return the object registered as ``name`` or raise ``UnknownPluginError``."""
        try:
            return self._entries[name].obj
        except KeyError:
            raise UnknownPluginError(self.kind, name, self._entries) from None

    def entry(self, name: str) -> Entry:
        self.get(name)
        return self._entries[name]

    def names(self) -> list[str]:
        return sorted(self._entries)

    def entries(self) -> list[Entry]:
        return [self._entries[n] for n in self.names()]

    def __contains__(self, name: object) -> bool:
        return name in self._entries

    def __len__(self) -> int:
        return len(self._entries)


@dataclass
class Plugins:
    """Everything the plugin manager registered, by kind."""

    pm: pluggy.PluginManager
    domains: Registry = field(default_factory=lambda: Registry("domain"))
    selectors: Registry = field(default_factory=lambda: Registry("selector"))
    solvers: Registry = field(default_factory=lambda: Registry("solver"))
    suites: Registry = field(default_factory=lambda: Registry("suite"))
    problems: list[str] = field(default_factory=list)

    def registry(self, kind: str) -> Registry:
        return {"domain": self.domains, "selector": self.selectors, "solver": self.solvers,
                "suite": self.suites}[kind]

    def entries(self) -> list[Entry]:
        return [e for k in KINDS for e in self.registry(k).entries()]


def _distribution_of(module_name: str, cache: dict[str, Any]) -> tuple[str, str]:
    """Guess the distribution providing a plugin module (``cache`` spans one ``collect``)."""
    top = module_name.split(".")[0]
    if top == "afd_bench":  # the running code's own version, even beside an older install
        from afd_bench import __version__

        return "afd-bench", __version__
    if "map" not in cache:  # slow (reads every installed distribution): once per collect
        cache["map"] = md.packages_distributions()
    for dist in cache["map"].get(top, []):
        try:
            return dist, md.version(dist)
        except md.PackageNotFoundError:
            continue
    return top, "unknown"


def _warn(plugins: Plugins, message: str) -> None:
    plugins.problems.append(message)
    warnings.warn(message, PluginLoadWarning, stacklevel=3)


def make_plugin_manager(load_entry_points: bool | None = None) -> pluggy.PluginManager:
    """Build a fresh plugin manager with the built-ins and (unless disabled) entry points."""
    pm = pluggy.PluginManager(hookspecs.PROJECT)
    pm.add_hookspecs(hookspecs)
    pm.afd_entry_point_problems = []  # type: ignore[attr-defined]
    for modname in DEFAULT_PLUGINS:
        try:
            module = importlib.import_module(modname)
        except Exception as exc:  # same rule as third parties: warn, keep the rest
            msg = (f"afd_bench built-in plugin {modname!r} failed to load: "
                   f"{type(exc).__name__}: {exc}")
            pm.afd_entry_point_problems.append(msg)  # type: ignore[attr-defined]
            warnings.warn(msg, PluginLoadWarning, stacklevel=2)
            continue
        pm.register(module, name=modname)
    if load_entry_points is None:
        load_entry_points = not entry_points_disabled()
    if load_entry_points:
        _load_entry_points(pm)
    check_pending(pm)
    return pm


class PluginHookError(PluginError, pluggy.PluginValidationError):
    """A plugin implements a hook that does not exist (usually a misspelled hook name)."""


def entry_points_disabled() -> bool:
    """Whether ``AFD_BENCH_DISABLE_PLUGINS`` asks to skip third-party plugins."""
    return os.environ.get(DISABLE_ENV, "").strip().lower() not in ("", "0", "false", "no")


def check_pending(pm: pluggy.PluginManager) -> None:
    """``pm.check_pending()``, failing with one sentence that names the plugin and the hook.

    Raises:
        PluginHookError: (a ``pluggy.PluginValidationError``) for a hook no spec declares.
    """
    try:
        pm.check_pending()
    except pluggy.PluginValidationError as exc:
        known = sorted(n for n in dir(hookspecs) if n.startswith("afd_"))
        bad = sorted(n for n in vars(pm.hook) if n not in known and not n.startswith("_"))
        name = next((n for n in bad if repr(n) in str(exc)), bad[0] if bad else "?")
        plugin = pm.get_name(exc.plugin) or repr(exc.plugin)
        dist = getattr(pm, "afd_distributions", {}).get(plugin)
        hint = did_you_mean(name, known) or "."
        raise PluginHookError(
            exc.plugin,
            f"afd_bench plugin {plugin!r}{f' from {dist[0]} {dist[1]}' if dist else ''} "
            f"implements the unknown hook {name!r}{hint} Known hooks: "
            f"{', '.join(known)}. Fix the plugin, or set {DISABLE_ENV}=1 to run without "
            "third-party plugins.") from exc


def _load_entry_points(pm: pluggy.PluginManager) -> None:
    seen: dict[str, str] = {}
    problems: list[str] = pm.afd_entry_point_problems  # type: ignore[attr-defined]
    dists: dict[str, tuple[str, str]] = {}
    pm.afd_distributions = dists  # type: ignore[attr-defined]
    for ep in md.entry_points(group=ENTRY_POINT_GROUP):
        dist = ep.dist.name if ep.dist is not None else "?"
        version = ep.dist.version if ep.dist is not None else "unknown"
        if ep.name in seen:
            msg = (f"afd_bench plugin entry point {ep.name!r} is declared twice "
                   f"({seen[ep.name]} and {dist}); keeping the first")
            problems.append(msg)
            warnings.warn(msg, PluginLoadWarning, stacklevel=3)
            continue
        seen[ep.name] = dist
        try:
            module = ep.load()
            pm.register(module, name=f"entrypoint:{ep.name}")
            if ep.dist is not None:  # the exact origin, better than guessing from the module
                dists[f"entrypoint:{ep.name}"] = (dist, version)
        except Exception as exc:  # a broken plugin must not stop the others
            msg = (f"afd_bench plugin {ep.name!r} from {dist} ({ep.value}) failed to load: "
                   f"{type(exc).__name__}: {exc}")
            problems.append(msg)
            warnings.warn(msg, PluginLoadWarning, stacklevel=3)


_HOOKS = {
    "domain": "afd_register_domains",
    "selector": "afd_register_selectors",
    "solver": "afd_register_solvers",
    "suite": "afd_register_suites",
}


def collect(pm: pluggy.PluginManager) -> Plugins:
    """Call every registration hook implementation, one at a time, into fresh registries.

    Each implementation is called on its own so that each entry records which plugin
    registered it, and a plugin that raises costs a warning, not the registry.
    """
    plugins = Plugins(pm=pm)
    for msg in getattr(pm, "afd_entry_point_problems", []):
        plugins.problems.append(msg)
    dists: dict[str, tuple[str, str]] = getattr(pm, "afd_distributions", {})
    cache: dict[str, Any] = {}
    for kind, hook_name in _HOOKS.items():
        registry = plugins.registry(kind)
        hook = getattr(pm.hook, hook_name)
        # get_hookimpls() is in registration order (built-ins, then entry points, then
        # extras); calling the hook would run them newest first.  Keep registration order,
        # so a duplicate is reported as the later plugin clashing with the earlier one.
        for impl in hook.get_hookimpls():
            plugin_name = impl.plugin_name
            module = getattr(impl.plugin, "__name__", plugin_name)
            package, version = dists.get(plugin_name) or _distribution_of(module, cache)
            registry._origin = Origin(module, package, version)
            before = set(registry._entries)
            try:
                impl.function(registry=registry)
            except DuplicatePluginError:
                raise
            except Exception as exc:
                for name in set(registry._entries) - before:  # all or nothing per plugin
                    del registry._entries[name]
                _warn(plugins, f"afd_bench plugin {module!r} from {package} failed while "
                               f"registering {kind}s: {type(exc).__name__}: {exc}")
            finally:
                registry._origin = None
    return plugins


_DEFAULT: Plugins | None = None
_EXTRA: tuple[Any, ...] = ()


def load_plugins(refresh: bool = False, load_entry_points: bool | None = None,
                 extra: Any = None) -> Plugins:
    """Return the process-wide plugin set, building it on first use (or when ``refresh``).

    Args:
        refresh: rebuild the registries (e.g. after installing a plugin).
        load_entry_points: load third-party entry points (default: unless disabled by
            ``AFD_BENCH_DISABLE_PLUGINS``); passing it rebuilds.
        extra: plugin modules (objects holding ``@hookimpl`` functions) to register after
            the built-ins and entry points, without packaging them; they stay registered
            across refreshes until ``reset_plugins()``.  Tests use it for test plugins; run
            executors re-import them by module name (``extra_plugins()``) in worker processes.
    """
    global _DEFAULT, _EXTRA
    if extra is not None and tuple(extra) != _EXTRA:
        _EXTRA, refresh = tuple(extra), True
    if _DEFAULT is None or refresh or load_entry_points is not None:
        pm = make_plugin_manager(load_entry_points)
        for module in _EXTRA:
            pm.register(module, name=f"extra:{getattr(module, '__name__', module)}")
        check_pending(pm)
        _DEFAULT = collect(pm)
    return _DEFAULT


def extra_plugins() -> tuple[Any, ...]:
    """The plugin modules registered with ``load_plugins(extra=...)``."""
    return _EXTRA


def reset_plugins() -> None:
    """Forget the process-wide plugin set and any extra plugins (for a fresh registry)."""
    global _DEFAULT, _EXTRA
    _DEFAULT, _EXTRA = None, ()


def split_spec(name: str) -> tuple[str, str | None]:
    """Split ``"prefix:argument"`` (e.g. ``sklearn:pkg.Class``, ``gym:CartPole-v1``)."""
    prefix, sep, argument = name.partition(":")
    return (prefix, argument) if sep and prefix and argument else (name, None)


def build(kind: str, name: str, params: dict[str, Any] | None = None) -> Any:
    """Instantiate the ``kind`` plugin ``name`` with ``params``.

    A name ``"prefix:argument"`` that is not registered as such goes to the plugin
    registered as ``prefix`` through its ``from_spec(argument, **params)`` classmethod — how
    ``sklearn:<dotted.path>`` selectors and ``gym:<env id>`` domains are spelled.
    """
    from afd_bench.errors import InputError

    params = dict(params or {})
    registry = load_plugins().registry(kind)
    prefix, argument = split_spec(name)
    if name in registry or argument is None:
        cls, factory = registry.get(name), None
    else:
        cls = registry.get(prefix)
        factory = getattr(cls, "from_spec", None)
        if factory is None:
            raise InputError(f"{kind} {prefix!r} does not take an argument after ':' "
                             f"(got {name!r})")
    try:
        return cls(**params) if factory is None else factory(argument, **params)
    except TypeError as exc:
        raise InputError(f"bad parameters for {kind} {name!r}: {exc}") from exc


def plugin_entry(kind: str, name: str) -> Entry | None:
    """The registry entry behind ``name`` (or its ``prefix:``), None if unknown."""
    registry = load_plugins().registry(kind)
    for candidate in (name, split_spec(name)[0]):
        if candidate in registry:
            return registry.entry(candidate)
    return None


def get_domain(name: str, **params: Any) -> Any:
    """Instantiate the domain registered as ``name``."""
    return build("domain", name, params)


def get_selector(name: str, **params: Any) -> Any:
    """Instantiate the selector registered as ``name`` (e.g. ``"c45-greedy"``)."""
    return build("selector", name, params)


def get_solver(name: str, **params: Any) -> Any:
    """Instantiate the solver registered as ``name`` (e.g. ``"mc"``)."""
    return build("solver", name, params)


def stdlib_collisions(names: list[str]) -> list[str]:
    """Return those of ``names`` that shadow a standard-library module."""
    return sorted(n for n in names if n in sys.stdlib_module_names)
