"""One run: RunSpec -> RunResult (selector x solver x domain x demo set x seed).

All randomness derives from ``spec.seed`` through ``numpy.random.SeedSequence`` streams
(0: demonstrations, 1: selector, 2: solver, 3: evaluation seeds during training, 4: final
evaluation seeds), so a run's numbers do not depend on the order, process or machine it ran
on.  Demonstrations depend only on the domain, the demo set and the seed, so every method of
one seed sees the same demonstrations.
"""

from __future__ import annotations

import functools
import hashlib
import json
import time
import traceback
import warnings
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from afd_bench.demos import Demonstrations, read_demos, record_demos
from afd_bench.errors import AfdBenchError, RunTimeout, SpecError
from afd_bench.evaluation import evaluate
from afd_bench.plugins import build, plugin_entry
from afd_bench.solvers.base import Budget, EvalSettings, LearnResult, Task, child_seed

STREAM_DEMOS, STREAM_SELECTOR, STREAM_SOLVER, STREAM_EVAL, STREAM_FINAL = range(5)


@dataclass(frozen=True)
class RunSpec:
    """Everything that determines one run; its ``run_id`` hashes the canonical JSON.

    ``experiment`` and ``label`` say where the run belongs in a suite (the experiment's name
    and the method's row label, e.g. ``"AfD C4.5-greedy"``); they are part of the id when set
    and left out of the canonical JSON when empty.  ``timeout`` is a wall-clock limit, not
    part of what is computed, so it is left out of the id: rerunning with a longer limit
    keeps the finished runs.
    """

    domain: str
    selector: str
    solver: str
    seed: int = 0
    demos: str = "all"
    demo_episodes: int | None = None
    domain_params: dict[str, Any] = field(default_factory=dict)
    selector_params: dict[str, Any] = field(default_factory=dict)
    solver_params: dict[str, Any] = field(default_factory=dict)
    budget: dict[str, Any] = field(default_factory=dict)
    evaluation: dict[str, Any] = field(default_factory=dict)
    scale: str = "quick"
    timeout: float | None = None
    max_table_entries: int = 2_000_000
    label: str = ""
    experiment: str = ""

    def to_json(self) -> dict[str, Any]:
        return asdict(self)

    def canonical(self) -> str:
        data = self.to_json()
        del data["timeout"]
        for key in ("label", "experiment"):
            if not data[key]:
                del data[key]
        return json.dumps(data, sort_keys=True, separators=(",", ":"), default=str)

    @property
    def run_id(self) -> str:
        return hashlib.sha256(self.canonical().encode()).hexdigest()[:16]

    @property
    def method(self) -> str:
        """A short label: ``selector + solver``."""
        return f"{self.selector} + {self.solver}"

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> RunSpec:
        return cls(**data)


@dataclass
class RunResult:
    """A finished (or failed) run, as the store keeps it."""

    spec: RunSpec
    status: str
    error: str | None = None
    metrics: dict[str, Any] = field(default_factory=dict)
    selected_features: list[str] = field(default_factory=list)
    selector_trace: Any = None
    curve: list[dict[str, Any]] = field(default_factory=list)
    info: dict[str, Any] = field(default_factory=dict)
    provenance: dict[str, Any] = field(default_factory=dict)

    @property
    def run_id(self) -> str:
        return self.spec.run_id


def _make_factory(spec: RunSpec) -> Callable[[], Any]:
    name, params = spec.domain, dict(spec.domain_params)

    def factory() -> Any:
        return build("domain", name, params)

    factory()  # fail early, with a clear message, on a bad name or bad parameters
    return factory


def _looks_like_file(demos: str) -> bool:
    return demos.endswith((".csv", ".parquet")) or "/" in demos


@functools.lru_cache(maxsize=16)
def _recorded(domain: str, params_json: str, episodes: int | None, seed: int
              ) -> Demonstrations:
    spec = RunSpec(domain=domain, selector="all", solver="teacher",
                   domain_params=json.loads(params_json))
    factory = _make_factory(spec)
    env = factory()
    teachers = env.teachers()
    if not teachers:
        raise SpecError(f"domain {domain!r} has no teachers; pass a demonstrations file")
    ss = child_seed(np.random.SeedSequence(seed), STREAM_DEMOS)
    return record_demos(factory, teachers, episodes, ss)


def resolve_demos(spec: RunSpec, env: Any) -> Demonstrations | None:
    """The demonstrations of a run, filtered as in the paper (see ``DEMO_SETS``).

    ``all``: every teacher; ``best``: the teacher with the best measured figure; ``first:K``:
    the first K episodes of each teacher; a teacher's name: that teacher; a path: a file.
    Then only successful episodes are kept (when the domain measures success) and redundant
    idle samples are dropped.
    """
    demos_spec = spec.demos
    if demos_spec == "none":
        return None
    if _looks_like_file(demos_spec):
        demos = read_demos(Path(demos_spec), env)
    else:
        episodes = spec.demo_episodes or getattr(env, "default_demo_episodes", 20)
        pooled = _recorded(spec.domain, json.dumps(spec.domain_params, sort_keys=True),
                           None if episodes is None else int(episodes), int(spec.seed))
        names = [t.name for t in env.teachers()]
        if demos_spec == "all":
            demos = pooled
        elif demos_spec == "best":
            scores = pooled.teacher_scores(env.metric)
            best = max(names, key=lambda n: scores.get(n, float("-inf")))
            demos = pooled.select_teachers([best])
            demos.info["best_teacher"] = best
        elif demos_spec.startswith("first:"):
            try:
                k = int(demos_spec.split(":", 1)[1])
            except ValueError:
                raise SpecError(f"demo set {demos_spec!r}: K in first:K must be an "
                                "integer") from None
            demos = pooled.first_episodes(k)
        elif demos_spec in names:
            demos = pooled.select_teachers([demos_spec])
        else:
            from afd_bench.errors import did_you_mean

            raise SpecError(f"unknown demo set {demos_spec!r}{did_you_mean(demos_spec, names)}"
                            f" Use all, best, first:K, a teacher name ({', '.join(names)}) "
                            "or a .csv/.parquet file.")
    demos = demos.filtered_for(env)
    if len(demos) == 0:
        raise SpecError(f"demo set {demos_spec!r} of {spec.domain!r} has no samples left "
                        "after keeping successful episodes")
    return demos


def _seeds(ss: np.random.SeedSequence, stream: int, n: int) -> tuple[int, ...]:
    rng = np.random.default_rng(child_seed(ss, stream))
    return tuple(int(s) for s in rng.integers(0, 2**31 - 1, size=n))


def seed_selector(selector: Any, ss: np.random.SeedSequence) -> Any:
    """Give ``selector`` a ``random_state`` drawn from the run's seed, unless one was set.

    Selectors with random choices (shuffled CV folds) then repeat run for run, and the
    command line's ``select`` picks what ``compare`` picks for the same seed.
    """
    params = selector.get_params(deep=False) if hasattr(selector, "get_params") else {}
    if "random_state" in params and params["random_state"] is None:
        rs = int(np.random.default_rng(child_seed(ss, STREAM_SELECTOR)).integers(2**31 - 1))
        selector.set_params(random_state=rs)
    return selector


def execute(spec: RunSpec, progress: Callable[[dict[str, Any]], None] | None = None
            ) -> RunResult:
    """Run ``spec``; raises on failure (``run`` turns failures into stored results)."""
    t0 = time.perf_counter()
    factory = _make_factory(spec)
    env = factory()
    ss = np.random.SeedSequence(spec.seed)
    deadline = None if spec.timeout is None else time.monotonic() + float(spec.timeout)
    solver = build("solver", spec.solver, spec.solver_params)
    selector = build("selector", spec.selector, spec.selector_params)
    demos = resolve_demos(spec, env)

    names = list(env.feature_names)
    t_sel = time.perf_counter()
    trace = None
    selector_warnings: list[str] = []
    if solver.uses_features and demos is not None:
        selector = seed_selector(selector, ss)
        selector_warnings = fit_selector(selector, demos)
        mask = np.asarray(selector.get_support(), dtype=bool)
        features: tuple[int, ...] | None = tuple(int(i) for i in np.flatnonzero(mask))
        trace = getattr(selector, "trace_", None)
    else:
        features = None
    selection_seconds = time.perf_counter() - t_sel
    if features is not None and len(features) == len(names):
        features = None
    if features is not None and len(features) == 0:
        raise AfdBenchError(f"selector {spec.selector!r} selected no features")

    ev = EvalSettings(**spec.evaluation)
    budget = Budget(**spec.budget)
    task = Task(domain_factory=factory, features=features,
                feature_names=tuple(names if features is None else [names[i] for i in features]),
                demos=demos, budget=budget, evaluation=ev,
                seed=child_seed(ss, STREAM_SOLVER), eval_seeds=_seeds(ss, STREAM_EVAL, ev.episodes),
                teachers=tuple(_teachers_of(env, demos)), progress=progress,
                max_table_entries=spec.max_table_entries, deadline=deadline)
    learned: LearnResult = solver.learn(task)
    final = evaluate(env, learned.policy, _seeds(ss, STREAM_FINAL, ev.final_episodes))
    policy_score = jsonable(env.score_policy(learned.policy)) or {}
    selected = list(task.feature_names) if solver.uses_features else names
    key = set(getattr(env, "key_features", ()) or ())
    metrics = {
        "metric": env.metric,
        "final_mean": final.metric(env.metric),
        "final_return": final.mean_return,
        "final_success": final.success_rate,
        "episodes": learned.episodes,
        "episodes_to_converge": learned.converged_episode,
        "steps_to_converge": learned.converged_steps,
        "episodes_to_max": learned.max_reached_episode,
        "steps": learned.steps,
        "policy_size": learned.policy_size,
        "n_selected": len(selected),
        "selection_seconds": selection_seconds if solver.uses_features else 0.0,
        "solver_seconds": learned.seconds,
        "wall_seconds": time.perf_counter() - t0,
        "n_demo_samples": 0 if demos is None else len(demos),
        "n_demo_episodes": 0 if demos is None else demos.n_episodes,
        "key_features_kept": (sorted(key & set(selected)) if key else None),
        "selector_warnings": selector_warnings,
        "policy_score": policy_score,
    }
    return RunResult(spec=spec, status="ok", metrics=metrics, selected_features=selected,
                     selector_trace=jsonable(trace),
                     curve=[p.to_json() for p in learned.curve],
                     info=jsonable({**learned.info, **policy_score,
                                    **({"best_teacher": demos.info["best_teacher"]}
                                       if demos is not None and "best_teacher" in demos.info
                                       else {})}),
                     provenance=provenance(spec))


#: library deprecation notices are for developers, not for the reader of a run
_QUIET_WARNINGS = (DeprecationWarning, PendingDeprecationWarning, FutureWarning)
MAX_WARNINGS = 10


def fit_selector(selector: Any, demos: Demonstrations) -> list[str]:
    """Fit ``selector`` on ``demos``; return the warnings it emitted (see ``_warning_lines``)."""
    with warnings.catch_warnings(record=True) as caught:
        # "default": once per place in the code, so a warning raised in a loop costs one record
        warnings.simplefilter("default")
        selector.fit(demos.features_frame, demos.y, groups=demos.teachers,
                     episodes=demos.episode_ids)
    return _warning_lines(caught)


def _warning_lines(caught: list[warnings.WarningMessage]) -> list[str]:
    """The distinct warnings a selector emitted, one line each (``Category: message``)."""
    lines: list[str] = []
    for w in caught:
        if issubclass(w.category, _QUIET_WARNINGS):
            continue
        text = (str(w.message).strip().splitlines() or [""])[0]
        line = f"{w.category.__name__}: {text}"
        if line not in lines:
            lines.append(line)
    if len(lines) > MAX_WARNINGS:
        lines = [*lines[:MAX_WARNINGS], f"(and {len(lines) - MAX_WARNINGS} more)"]
    return lines


def _teachers_of(env: Any, demos: Demonstrations | None) -> list[Any]:
    teachers = env.teachers()
    if demos is None:
        return teachers
    present = set(demos.teachers.tolist())
    return [t for t in teachers if t.name in present]


def run(spec: RunSpec, progress: Callable[[dict[str, Any]], None] | None = None) -> RunResult:
    """Run ``spec`` and never raise for a failure inside it: failures become results."""
    try:
        return execute(spec, progress)
    except RunTimeout as exc:
        return RunResult(spec=spec, status="timeout", error=str(exc),
                         provenance=provenance(spec))
    except KeyboardInterrupt:
        raise
    except Exception as exc:
        return RunResult(spec=spec, status="failed",
                         error=f"{type(exc).__name__}: {exc}\n\n{traceback.format_exc()}",
                         provenance=provenance(spec))


def jsonable(obj: Any) -> Any:
    """Convert numpy scalars/arrays inside ``obj`` to plain JSON types."""
    return json.loads(json.dumps(obj, default=_default)) if obj is not None else None


def _default(o: Any) -> Any:
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if hasattr(o, "to_json"):
        return o.to_json()
    return str(o)


@functools.lru_cache(maxsize=1)
def _library_versions() -> dict[str, str]:
    import importlib.metadata as md

    out = {}
    for lib in ("afd-bench", "numpy", "scipy", "pandas", "scikit-learn", "mlxtend",
                "gymnasium", "pluggy"):
        try:
            out[lib] = md.version(lib)
        except md.PackageNotFoundError:
            out[lib] = "not installed"
    from afd_bench import __version__

    out["afd_bench"] = __version__
    return out


@functools.lru_cache(maxsize=1)
def _git_commit() -> str | None:
    import subprocess

    here = Path(__file__).resolve().parent
    try:
        out = subprocess.run(["git", "-C", str(here), "rev-parse", "HEAD"], capture_output=True,
                             text=True, timeout=5, check=False)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() or None if out.returncode == 0 else None


def provenance(spec: RunSpec) -> dict[str, Any]:
    """What produced a result: the resolved spec, plugin origins, library versions, commit."""
    origins = {}
    for kind, name in (("domain", spec.domain), ("selector", spec.selector),
                       ("solver", spec.solver)):
        entry = plugin_entry(kind, name)
        origins[kind] = None if entry is None else entry.origin.to_json()
    return {"spec": spec.to_json(), "run_id": spec.run_id, "plugins": origins,
            "versions": _library_versions(), "git_commit": _git_commit()}


def with_seed(spec: RunSpec, seed: int) -> RunSpec:
    return replace(spec, seed=seed)
