"""What a run's numbers depend on: its identity, and the provenance stored with its result.

A run's id (``RunSpec.run_id``) hashes what the user asked for.  Its *identity* hashes
everything the numbers depend on beyond that: the resolved parameters of its domain,
selector and solver (defaults filled in, so a changed default is a changed run), the
content of a demonstrations file (not only its path), the demo set's resolved filters, the
versions of afd_bench and of the distribution of each plugin the run uses, and the
domain's ``data_version`` (bumped when a built-in domain's dynamics or teachers change).
``compare`` reuses a stored result only when both match; a result made under another
identity is *stale*: it is recomputed, and the store keeps the old row (``superseded``).
"""

from __future__ import annotations

import functools
import hashlib
import importlib.metadata as md
import json
import os
import subprocess
from pathlib import Path
from typing import Any

from afd_bench.demos import default_keep
from afd_bench.demos.minari_io import dataset_digest, is_minari
from afd_bench.plugins import plugin_entry, resolve, resolved_params
from afd_bench.records import RunSpec
from afd_bench.version import __version__

FILE_SUFFIXES = (".csv", ".parquet")


def looks_like_file(demos: str) -> bool:
    """Whether a demo set names a file or dataset (``.csv``/``.parquet``, a path, ``minari:``)."""
    return (
        is_minari(demos) or demos.lower().endswith(FILE_SUFFIXES) or "/" in demos or os.sep in demos
    )


def file_digest(path: str | Path) -> str:
    """The SHA-256 of a file's bytes (cached while its size and modification time hold)."""
    p = Path(path)
    try:
        st = p.stat()
        return _digest(str(p.resolve()), st.st_size, st.st_mtime_ns)
    except OSError as exc:
        return f"unreadable ({type(exc).__name__})"


@functools.lru_cache(maxsize=256)
def _digest(path: str, size: int, mtime_ns: int) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _canonical(obj: Any) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), default=str)


class Identities:
    """Computes run identities, building each distinct plugin configuration once."""

    def __init__(self) -> None:
        self._params: dict[str, Any] = {}

    def _resolved(self, kind: str, name: str, params: dict[str, Any]) -> Any:
        key = _canonical([kind, name, params])
        if key not in self._params:
            try:
                self._params[key] = resolved_params(kind, name, params)
            except Exception as exc:  # a bad spec fails its run; its identity says why
                self._params[key] = {"error": f"{type(exc).__name__}: {exc}"}
        return self._params[key]

    def plugin(self, kind: str, name: str, params: dict[str, Any]) -> dict[str, Any]:
        """What one plugin contributes to an identity: its resolved parameters and origin."""
        entry = plugin_entry(kind, name)
        return {
            "name": name,
            "params": self._resolved(kind, name, params),
            "package": None if entry is None else entry.origin.package,
            "version": None if entry is None else entry.origin.version,
        }

    def domain(self, name: str, params: dict[str, Any]) -> dict[str, Any]:
        """The domain's part (``plugin``'s, and its ``data_version``)."""
        return {**self.plugin("domain", name, params), "data_version": data_version(name)}

    def components(self, spec: RunSpec) -> dict[str, Any]:
        """Everything ``spec``'s numbers depend on, as JSON."""
        plugins = {
            "domain": self.domain(spec.domain, spec.domain_params),
            "selector": self.plugin("selector", spec.selector, spec.selector_params),
            "solver": self.plugin("solver", spec.solver, spec.solver_params),
        }
        domain_cls = _domain_class(spec.domain)
        demos: dict[str, Any] = {
            "set": spec.demos,
            "episodes": spec.demo_episodes,
            "keep": spec.keep or default_keep(domain_cls),
            "drop_idle": True if spec.drop_idle is None else spec.drop_idle,
        }
        if is_minari(spec.demos):
            demos["sha256"] = dataset_digest(spec.demos)
        elif looks_like_file(spec.demos):
            demos["sha256"] = file_digest(spec.demos)
        spec_json = json.loads(spec.canonical())
        return {"spec": spec_json, "plugins": plugins, "demos": demos, "afd_bench": __version__}

    def of(self, spec: RunSpec) -> str:
        """The identity hash of ``spec``."""
        return _hash(self.components(spec))


def _domain_class(name: str) -> Any:
    try:
        return resolve("domain", name)[0]
    except Exception:
        return None


def data_version(domain: str) -> Any:
    """The ``data_version`` of a domain's class (None when it has none or does not resolve)."""
    return getattr(_domain_class(domain), "data_version", None)


def _hash(components: dict[str, Any]) -> str:
    return hashlib.sha256(_canonical(components).encode()).hexdigest()[:16]


def identity(spec: RunSpec) -> str:
    """The identity hash of one run (see the module docstring)."""
    return Identities().of(spec)


@functools.lru_cache(maxsize=1)
def library_versions() -> dict[str, str]:
    """Versions of afd_bench and the libraries its numbers rest on."""
    out = {}
    for lib in (
        "afd-bench",
        "numpy",
        "scipy",
        "pandas",
        "scikit-learn",
        "mlxtend",
        "gymnasium",
        "pluggy",
    ):
        try:
            out[lib] = md.version(lib)
        except md.PackageNotFoundError:
            out[lib] = "not installed"
    out["afd_bench"] = __version__
    return out


@functools.lru_cache(maxsize=1)
def git_commit() -> str | None:
    """The git commit of the running afd_bench, when it runs from a checkout."""
    here = Path(__file__).resolve().parent
    try:
        out = subprocess.run(
            ["git", "-C", str(here), "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            timeout=5,
            check=False,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() or None if out.returncode == 0 else None


def provenance(spec: RunSpec, identities: Identities | None = None) -> dict[str, Any]:
    """What produced a result: the spec, its identity, plugin origins, versions, commit."""
    ids = identities or Identities()
    components = ids.components(spec)
    origins = {}
    for kind, name in (
        ("domain", spec.domain),
        ("selector", spec.selector),
        ("solver", spec.solver),
    ):
        entry = plugin_entry(kind, name)
        origins[kind] = None if entry is None else entry.origin.to_json()
    return {
        "spec": spec.to_json(),
        "run_id": spec.run_id,
        "identity": _hash(components),
        "identity_components": components,
        "plugins": origins,
        "versions": library_versions(),
        "git_commit": git_commit(),
    }
