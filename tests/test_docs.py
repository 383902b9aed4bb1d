"""docs/plugins.md is a tested contract: every hook with its exact signature, every built-in.

When a hook or a built-in plugin is added, this test fails until the page documents it.
"""

from __future__ import annotations

import inspect
import re
import warnings
from pathlib import Path

import pytest

from afd_bench import hookspecs
from afd_bench.plugins import PluginLoadWarning, collect, make_plugin_manager

DOC = Path(__file__).resolve().parents[1] / "docs" / "plugins.md"
TEXT = DOC.read_text(encoding="utf-8")
SPEC_MARK = f"{hookspecs.PROJECT}_spec"
HOOKS = {
    name: fn for name, fn in vars(hookspecs).items() if callable(fn) and hasattr(fn, SPEC_MARK)
}


def _builtin_entries():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PluginLoadWarning)
        return collect(make_plugin_manager(load_entry_points=False)).entries()


def test_there_are_hooks_to_document():
    assert {
        "afd_register_domains",
        "afd_register_selectors",
        "afd_register_solvers",
        "afd_register_suites",
    } <= set(HOOKS)


@pytest.mark.parametrize("name", sorted(HOOKS))
def test_every_hook_is_documented_with_its_exact_signature(name):
    signature = f"{name}{inspect.signature(HOOKS[name])}"
    assert f"### `{signature}`" in TEXT, f"docs/plugins.md needs a section '### `{signature}`'"
    section = TEXT.split(f"### `{signature}`", 1)[1].split("\n### ", 1)[0]
    assert "```python" in section and "@hookimpl" in section, f"{name} needs an example"
    assert f"def {signature}:" in section, f"the example must implement {signature}"


def test_no_documented_hook_is_stale():
    documented = set(re.findall(r"\b(afd_[a-z_]+)\(", TEXT))
    assert documented <= set(HOOKS), f"documented but not hooks: {documented - set(HOOKS)}"


@pytest.mark.parametrize("entry", _builtin_entries(), ids=lambda e: f"{e.kind}-{e.name}")
def test_every_builtin_plugin_is_documented(entry):
    row = re.search(rf"^\| {entry.kind} \| `{re.escape(entry.name)}` \|", TEXT, re.MULTILINE)
    assert row, f"docs/plugins.md's table of built-ins lacks the {entry.kind} `{entry.name}`"


def test_the_example_plugin_is_where_the_docs_say():
    assert "examples/afd-bench-variance/" in TEXT
    root = DOC.parents[1] / "examples" / "afd-bench-variance"
    assert (root / "pyproject.toml").is_file() and (root / "afd_bench_variance").is_dir()
