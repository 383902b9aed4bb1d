"""Contract checks for plugin authors: ``check_domain``, ``check_selector``, ``check_solver``.

afd_bench runs these same checks on its built-in plugins, so a third-party domain, selector
or solver that passes them plugs into ``afd-bench compare`` like a built-in one::

    from afd_bench.testing import check_selector

    def test_my_selector():
        check_selector(MySelector)

Each check raises ``ContractViolation`` (an ``AssertionError``, so pytest reports it as a
failed assertion) whose message names the plugin and the broken rule.

The module also ships the fixtures the checks use: ``CorridorMDP``, a tiny deterministic
domain with a known optimal return, and ``synthetic_selection_data``, discrete
demonstrations whose action depends on exactly two known features.
"""

from __future__ import annotations

import json
import re
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, NoReturn

import numpy as np

from afd_bench.domains.base import Domain, Teacher, TeacherAgent
from afd_bench.solvers.base import Budget, CurvePoint, EvalSettings, LearnResult, Policy, Task

__all__ = [
    "ContractViolation",
    "CorridorMDP",
    "check_domain",
    "check_selector",
    "check_solver",
    "corridor_task",
    "synthetic_selection_data",
]

METRICS = ("return", "success_rate")
_ANSI = re.compile(r"\x1b\[[0-9;]*m")


class ContractViolation(AssertionError):
    """A plugin breaks the afd_bench contract; the message says which rule and how."""


def _fail(what: str, message: str) -> NoReturn:
    raise ContractViolation(f"{what}: {message}")


# ------------------------------------------------------------------------------------------
# a tiny deterministic domain with a known optimum
# ------------------------------------------------------------------------------------------
class _WalkerAgent(TeacherAgent):
    def __init__(self, p_left: float, rng: np.random.Generator):
        self.p_left, self.rng = p_left, rng

    def act(self, obs: np.ndarray) -> int:
        return 0 if self.p_left > 0 and self.rng.random() < self.p_left else 1


@dataclass(frozen=True)
class CorridorTeacher(Teacher):
    """Walks right, stepping left with probability ``params["p_left"]``."""

    def start(self, env: Domain, rng: np.random.Generator) -> TeacherAgent:
        return _WalkerAgent(float(self.params.get("p_left", 0.0)), rng)


class CorridorMDP(Domain):
    """Five cells in a row; walk right from cell 0 to the goal in cell 4.

    Every step costs 1 and reaching the goal pays 10 (that step included), so the optimal
    return is 7 (three steps at -1, then +10).  A ``lamp`` that toggles each step (its
    starting value is random) is irrelevant, so the key feature is ``position`` alone.
    Episodes are cut (``truncated``) after ``max_steps = 20`` steps.  Exploring starts begin
    in a random non-goal cell with a random lamp.
    """

    name = "testing-corridor"
    metric = "return"
    max_return = 7.0
    feature_names = ("position", "lamp")
    cardinalities = (5, 2)
    action_names = ("left", "right")
    key_features = ("position",)
    gamma = 1.0
    max_steps = 20
    goal = 4

    def __init__(self) -> None:
        self._init_spaces()
        self._pos, self._lamp, self._t = 0, 0, 0

    def _obs(self) -> np.ndarray:
        return np.array([self._pos, self._lamp], dtype=np.int64)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        exploring = bool((options or {}).get("exploring_start", False))
        self._pos = int(self.np_random.integers(self.goal)) if exploring else 0
        self._lamp = int(self.np_random.integers(2))
        self._t = 0
        return self._obs(), {}

    def step(self, action: Any):
        a = int(action)
        if not 0 <= a < len(self.action_names):
            raise ValueError(f"action {action!r} is not one of 0..{len(self.action_names) - 1}")
        self._pos = max(0, self._pos - 1) if a == 0 else self._pos + 1
        self._lamp ^= 1
        self._t += 1
        terminated = self._pos == self.goal
        truncated = not terminated and self._t >= self.max_steps
        info = {"success": terminated} if terminated or truncated else {}
        return self._obs(), (10.0 if terminated else -1.0), terminated, truncated, info

    def teachers(self) -> list[Teacher]:
        return [CorridorTeacher("walker", skill="optimal", style="always right"),
                CorridorTeacher("wanderer", skill="sloppy", style="steps back 30% of the time",
                                params={"p_left": 0.3})]


# ------------------------------------------------------------------------------------------
# check_domain
# ------------------------------------------------------------------------------------------
def _instance(obj: Any) -> Any:
    return obj() if isinstance(obj, type) else obj


def _valid_obs(what: str, env: Domain, obs: Any, where: str) -> np.ndarray:
    arr = np.asarray(obs)
    if not np.issubdtype(arr.dtype, np.integer):
        _fail(what, f"{where} returned an observation of dtype {arr.dtype}, not integers")
    if arr.shape != (len(env.cardinalities),):
        _fail(what, f"{where} returned an observation of shape {arr.shape}; expected "
                    f"({len(env.cardinalities)},), one value per feature")
    bad = np.flatnonzero((arr < 0) | (arr >= np.asarray(env.cardinalities)))
    if bad.size:
        j = int(bad[0])
        _fail(what, f"{where} returned {env.feature_names[j]}={int(arr[j])}, outside its range "
                    f"0..{env.cardinalities[j] - 1}")
    return arr


def _play(what: str, env: Domain, seed: int, policy: Any,
          options: dict[str, Any] | None = None) -> list[tuple]:
    """One episode from ``reset(seed=seed)``, capped at ``max_steps + 1`` steps.

    ``policy`` is a callable ``obs -> action`` or a ``Teacher`` (started after the reset, as
    ``record_demos`` starts it).  Actions and observations are validated on the way.
    """
    n_actions = len(env.action_names)
    obs, _ = env.reset(seed=seed, options=options)
    who = "the domain"
    if isinstance(policy, Teacher):
        who = f"teacher {policy.name!r}"
        policy = policy.start(env, np.random.default_rng([seed, 29])).act
    traj: list[tuple] = [(_valid_obs(what, env, obs, f"reset(seed={seed})").tolist(), None,
                          False, False, None)]
    for _ in range(env.max_steps + 1):
        a = policy(obs)
        if not isinstance(a, int | np.integer) or not 0 <= int(a) < n_actions:
            _fail(what, f"{who} played {a!r}, not an action in 0..{n_actions - 1}")
        obs, r, term, trunc, info = env.step(int(a))
        traj.append((_valid_obs(what, env, obs, f"a step after reset(seed={seed})").tolist(),
                     float(r), bool(term), bool(trunc), info.get("success")))
        if term or trunc:
            break
    return traj


def _random_actions(n_actions: int, seed: int) -> Any:
    rng = np.random.default_rng([seed, 17])
    return lambda obs: int(rng.integers(n_actions))


def _check_static(what: str, env: Domain) -> None:
    import gymnasium as gym

    if not isinstance(env, Domain):
        _fail(what, f"{type(env).__name__} is not a subclass of afd_bench.domains.Domain")
    if not isinstance(env.name, str) or not env.name:
        _fail(what, "the class must set a non-empty string `name`")
    if env.metric not in METRICS:
        _fail(what, f"metric must be one of {', '.join(METRICS)}, not {env.metric!r}")
    names, cards = tuple(env.feature_names), tuple(env.cardinalities)
    if not names:
        _fail(what, "feature_names is empty")
    if len(names) != len(cards):
        _fail(what, f"feature_names has {len(names)} names but cardinalities has {len(cards)} "
                    "values; they must match one to one")
    if len(set(names)) != len(names):
        dup = sorted({n for n in names if names.count(n) > 1})
        _fail(what, f"feature names must be unique; repeated: {', '.join(dup)}")
    if any(int(c) < 1 for c in cards):
        _fail(what, f"every cardinality must be at least 1, got {list(cards)}")
    space = env.observation_space
    if not isinstance(space, gym.spaces.MultiDiscrete):
        _fail(what, f"observation_space must be MultiDiscrete(cardinalities), not "
                    f"{type(space).__name__}")
    if space.nvec.shape != (len(cards),) or not np.array_equal(space.nvec, cards):
        _fail(what, f"observation_space.nvec {space.nvec.tolist()} does not match "
                    f"cardinalities {list(cards)}")
    if np.any(np.asarray(space.start) != 0):
        _fail(what, "observation_space must start at 0 for every feature (integer codes)")
    acts = tuple(env.action_names)
    if not isinstance(env.action_space, gym.spaces.Discrete) or env.action_space.start != 0:
        _fail(what, f"action_space must be Discrete(len(action_names)), not {env.action_space}")
    if int(env.action_space.n) != len(acts) or not acts:
        _fail(what, f"action_space has {int(env.action_space.n)} actions but action_names has "
                    f"{len(acts)} names; they must match")
    if len(set(acts)) != len(acts):
        _fail(what, "action names must be unique")
    missing = [k for k in env.key_features if k not in names]
    if missing:
        _fail(what, f"key_features {missing} are not feature names")
    if env.idle_action is not None and not 0 <= int(env.idle_action) < len(acts):
        _fail(what, f"idle_action {env.idle_action!r} is not an action index")
    for feat, labels in dict(env.value_labels or {}).items():
        if feat not in names:
            _fail(what, f"value_labels has an entry for {feat!r}, which is not a feature")
        if len(labels) != cards[names.index(feat)]:
            _fail(what, f"value_labels[{feat!r}] has {len(labels)} labels but the feature has "
                        f"{cards[names.index(feat)]} values")
    if not 0.0 < float(env.gamma) <= 1.0:
        _fail(what, f"gamma must be in (0, 1], got {env.gamma!r}")
    if int(env.max_steps) < 1:
        _fail(what, f"max_steps must be a positive number of steps, got {env.max_steps!r}")
    try:
        json.dumps(env.describe())
        json.dumps(env.params())
    except TypeError as exc:
        _fail(what, f"describe() and params() must be JSON-serialisable ({exc})")


def _check_gymnasium(what: str, env: Domain) -> None:
    from gymnasium.utils.env_checker import check_env

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            check_env(env, skip_render_check=True, skip_close_check=True)
        except Exception as exc:
            _fail(what, f"gymnasium's check_env failed: {type(exc).__name__}: {exc}")
    gym_warnings = [_ANSI.sub("", str(w.message)) for w in caught
                    if "gymnasium" in (w.filename or "") or "WARN:" in str(w.message)]
    if gym_warnings:
        _fail(what, "gymnasium's check_env warned: " + " | ".join(gym_warnings))


def _check_episode_end(what: str, env: Domain, traj: list[tuple], where: str) -> bool:
    """Check the ending of one capped trajectory; return True if it hit ``max_steps``."""
    steps = len(traj) - 1
    _, _, term, trunc, success = traj[-1]
    if not (term or trunc):
        _fail(what, f"{where}: the episode did not end within max_steps={env.max_steps} steps")
    if steps > env.max_steps:
        _fail(what, f"{where}: the episode ran {steps} steps, past max_steps={env.max_steps}")
    if steps == env.max_steps and not trunc:
        _fail(what, f"{where}: the episode reached max_steps={env.max_steps} and ended with "
                    "terminated=True, truncated=False; a time-limit cut must be reported as "
                    "truncated (it is not a terminal state)")
    if env.metric == "success_rate" and not isinstance(success, bool | np.bool_):
        _fail(what, f"{where}: metric is success_rate but the final info['success'] is "
                    f"{success!r}, not a bool")
    return steps == env.max_steps


def check_domain(domain: Any, seeds: Sequence[int] = (0, 1, 2)) -> dict[str, Any]:
    """Check a domain class (instantiated without arguments) or instance against the contract.

    Runs gymnasium's ``check_env`` (its warnings count as failures), then checks that the
    observation space is ``MultiDiscrete(cardinalities)`` with one name per feature, that
    ``metric`` is ``"return"`` or ``"success_rate"``, that exploring-start resets give valid
    and varied states, that ``reset(seed=s)`` plus the same actions replays the same
    trajectory, that an episode reaching ``max_steps`` ends as ``truncated`` (not
    ``terminated``), and that every teacher plays valid actions and never beats
    ``max_return``.

    Args:
        domain: a ``Domain`` subclass or instance.
        seeds: reset seeds for the trajectory checks.

    Returns:
        A summary: the domain's name, how many episodes were played and whether an episode
        reached ``max_steps`` (so the truncation rule was exercised).

    Raises:
        ContractViolation: naming the domain and the broken rule.
    """
    env = _instance(domain)
    what = f"domain {getattr(env, 'name', '') or type(env).__name__!r}"
    _check_static(what, env)
    _check_gymnasium(what, env)
    try:
        twin = type(env)(**env.params())
    except TypeError as exc:
        _fail(what, f"params() must return the constructor's parameters: "
                    f"{type(env).__name__}(**params()) raised {exc}")
    n_actions = len(env.action_names)
    ends: list[bool] = []

    for s in seeds:
        first = _play(what, env, s, _random_actions(n_actions, s))
        for name, other_env in (("the same instance", env), ("a fresh instance", twin)):
            other = _play(what, other_env, s, _random_actions(n_actions, s))
            if other != first:
                i = next((k for k, (a, b) in enumerate(zip(first, other, strict=False))
                          if a != b), min(len(first), len(other)))
                _fail(what, f"reset(seed={s}) and the same actions gave a different trajectory "
                            f"on {name} (first difference at step {i}); all randomness must "
                            "come from self.np_random")
        ends.append(_check_episode_end(what, env, first, f"random play from seed {s}"))
    seed0 = int(seeds[0]) if len(seeds) else 0
    for a in range(min(n_actions, 8)):  # constant play often runs into the time limit
        traj = _play(what, env, seed0, lambda obs, a=a: a)
        ends.append(_check_episode_end(what, env, traj, f"always playing action {a}"))

    starts = set()
    for s in range(20):
        traj = _play(what, env, 1000 + s, lambda obs: 0, {"exploring_start": True})
        starts.add(tuple(traj[0][0]))
    if len(starts) < 2 and int(np.prod(env.cardinalities, dtype=float)) > 1:
        _fail(what, "reset(options={'exploring_start': True}) gave the same state for 20 "
                    f"seeds ({next(iter(starts))}); exploring starts must begin from random "
                    "states")
    replay = [_play(what, env, 7, _random_actions(n_actions, 7), {"exploring_start": True})
              for _ in range(2)]
    if replay[0] != replay[1]:
        _fail(what, "exploring-start resets with the same seed gave different trajectories")

    teachers = list(env.teachers())
    names = [getattr(t, "name", None) for t in teachers]
    if len(set(names)) != len(names) or not all(isinstance(n, str) and n for n in names):
        _fail(what, f"teachers must have unique non-empty names, got {names}")
    for t in teachers:
        if not isinstance(t, Teacher):
            _fail(what, f"teacher {t!r} is not an afd_bench.domains.Teacher")
        for s in seeds:
            traj = _play(what, env, int(s), t)
            total = sum(r for _, r, *_ in traj[1:])
            ends.append(_check_episode_end(what, env, traj, f"teacher {t.name!r}, seed {s}"))
            if env.max_return is not None and total > float(env.max_return) + 1e-9:
                _fail(what, f"teacher {t.name!r} scored {total}, above "
                            f"max_return={env.max_return}")
    played = 3 * len(seeds) + min(n_actions, 8) + 22 + len(teachers) * len(seeds)
    return {"domain": env.name, "episodes": played, "truncation_checked": any(ends),
            "teachers": names}


# ------------------------------------------------------------------------------------------
# check_selector
# ------------------------------------------------------------------------------------------
def synthetic_selection_data(n_samples: int = 600, noise: float = 0.05, random_state: int = 0
                             ) -> dict[str, Any]:
    """Discrete demonstrations whose action depends on exactly two features.

    Six integer-coded features with cardinalities (4, 6, 3, 6, 2, 5); the teacher compares
    ``paddle`` (feature 1) with ``ball`` (feature 3) and plays up (0) when the paddle is
    below the ball, down (1) when above, stay (2) when level -- except that a fraction
    ``noise`` of the actions are random slips.  The other four features are independent
    uniform noise.  Three teachers play 20-sample episodes.

    Returns:
        A dict with ``X``, ``y``, ``groups`` (teacher of each sample), ``episodes`` (episode
        id of each sample), ``feature_names`` and ``relevant`` (the indices 1 and 3).
    """
    rng = np.random.default_rng(random_state)
    cards = (4, 6, 3, 6, 2, 5)
    X = np.column_stack([rng.integers(c, size=n_samples) for c in cards]).astype(np.int64)
    paddle, ball = X[:, 1], X[:, 3]
    y = np.where(paddle < ball, 0, np.where(paddle > ball, 1, 2))
    slips = rng.random(n_samples) < noise
    y[slips] = rng.integers(3, size=int(slips.sum()))
    episodes = np.arange(n_samples) // 20
    groups = np.array([f"t{e % 3}" for e in episodes])
    return {"X": X, "y": y, "groups": groups, "episodes": episodes,
            "feature_names": ["lamp", "paddle", "wind", "ball", "flag", "clock"],
            "relevant": (1, 3)}


def _make(cls_or_obj: Any, params: dict[str, Any]) -> Any:
    if isinstance(cls_or_obj, type):
        return cls_or_obj(**params)
    if params:
        return cls_or_obj.set_params(**params)
    return cls_or_obj


def _seeded(est: Any) -> Any:
    if "random_state" in est.get_params(deep=False) and est.get_params()["random_state"] is None:
        est.set_params(random_state=0)
    return est


def check_selector(selector: Any, expected_failed_checks: dict[str, str] | None = None,
                   **params: Any) -> Any:
    """Check a selector class (or instance) against the contract and return it fitted.

    Runs scikit-learn's ``check_estimator`` (every failure is reported unless listed in
    ``expected_failed_checks`` with a reason), checks ``fit(X, y, groups=..., episodes=...)``
    returns the estimator, that the support is a boolean mask that ``transform`` and
    ``get_feature_names_out`` agree with, that fitting twice gives the same features, and
    that the two features the synthetic teacher uses (``synthetic_selection_data``) are
    among those selected.

    Args:
        selector: a selector class or instance (a ``SelectorMixin`` + ``BaseEstimator``).
        expected_failed_checks: scikit-learn check names that may fail, each with its reason.
        **params: constructor parameters for the selector.

    Raises:
        ContractViolation: naming the selector and the broken rule.
    """
    from sklearn.base import BaseEstimator, clone
    from sklearn.feature_selection import SelectorMixin
    from sklearn.utils.estimator_checks import check_estimator

    est = _make(selector, params)
    what = f"selector {getattr(est, 'name', '') or type(est).__name__!r}"
    if not isinstance(est, SelectorMixin) or not isinstance(est, BaseEstimator):
        _fail(what, "a selector must subclass sklearn's SelectorMixin and BaseEstimator "
                    "(afd_bench.selectors.DemoSelector does both)")
    est = _seeded(est)
    if not isinstance(getattr(type(est), "name", None), str) or not type(est).name:
        _fail(what, "the class must set a non-empty string `name` (its registry name)")

    results = check_estimator(clone(est), expected_failed_checks=expected_failed_checks,
                              on_skip=None, on_fail=None)
    failed = [r for r in results if r["status"] == "failed"]
    if failed:
        lines = [f"{r['check_name']}: {type(r['exception']).__name__}: "
                 f"{str(r['exception']).strip().splitlines()[0] if str(r['exception']) else ''}"
                 for r in failed]
        _fail(what, f"{len(failed)} scikit-learn estimator check(s) failed (list a check in "
                    "expected_failed_checks with its reason if it cannot apply): "
                    + "; ".join(lines))

    data = synthetic_selection_data()
    X, y = data["X"], data["y"]
    fitted = clone(est).fit(X, y, groups=data["groups"], episodes=data["episodes"])
    if fitted is None:
        _fail(what, "fit(...) must return self")
    support = np.asarray(fitted.get_support())
    if support.dtype != bool or support.shape != (X.shape[1],):
        _fail(what, f"get_support() must be a boolean mask of {X.shape[1]} features, got "
                    f"dtype {support.dtype} shape {support.shape}")
    if not support.any():
        _fail(what, "selected no features on the synthetic demonstrations")
    if fitted.transform(X).shape != (len(X), int(support.sum())):
        _fail(what, "transform(X) does not keep exactly the selected columns")
    again = np.asarray(clone(est).fit(X, y, groups=data["groups"],
                                      episodes=data["episodes"]).get_support())
    if not np.array_equal(support, again):
        _fail(what, "fitting twice on the same data selected different features; seed any "
                    "randomness from a random_state parameter")
    import pandas as pd

    frame = pd.DataFrame(X, columns=data["feature_names"])
    named = clone(est).fit(frame, y, groups=data["groups"], episodes=data["episodes"])
    out = list(named.get_feature_names_out())
    expected = [n for n, keep in zip(data["feature_names"], named.get_support(), strict=True)
                if keep]
    if out != expected:
        _fail(what, f"get_feature_names_out() gave {out}, expected {expected}")
    missed = [data["feature_names"][i] for i in data["relevant"] if not support[i]]
    if missed:
        chosen = [n for n, k in zip(data["feature_names"], support, strict=True) if k]
        _fail(what, f"missed the relevant feature(s) {missed} of synthetic demonstrations "
                    f"whose actions depend only on paddle and ball (selected {chosen})")
    return fitted


# ------------------------------------------------------------------------------------------
# check_solver
# ------------------------------------------------------------------------------------------
def corridor_task(episodes: int = 1000, seed: int = 0, features: tuple[int, ...] | None = (0,),
                  progress: Any = None) -> Task:
    """A ``Task`` on ``CorridorMDP`` with demonstrations from its teachers."""
    from afd_bench.demos import record_demos

    env = CorridorMDP()
    teachers = tuple(env.teachers())
    demos = record_demos(CorridorMDP, teachers, 10, np.random.SeedSequence([seed, 1]))
    names = env.feature_names if features is None else tuple(env.feature_names[i]
                                                             for i in features)
    return Task(domain_factory=CorridorMDP, features=features, feature_names=tuple(names),
                demos=demos, budget=Budget(episodes=episodes),
                evaluation=EvalSettings(every=10, episodes=4, hold=3, window=5,
                                        final_episodes=10),
                seed=np.random.SeedSequence([seed, 2]), eval_seeds=(11, 12, 13, 14),
                teachers=teachers, progress=progress)


def _greedy_actions(policy: Policy) -> list[int]:
    out = []
    for pos in range(CorridorMDP.goal):
        for lamp in (0, 1):
            policy.reset(np.random.default_rng(0))
            out.append(int(policy.act(np.array([pos, lamp], dtype=np.int64))))
    return out


def check_solver(solver: Any, episodes: int = 1000, **params: Any) -> LearnResult:
    """Check that a learning solver learns ``CorridorMDP`` through the shared training loop.

    The solver (a class, built with ``**params``, or an instance) learns from a
    ``corridor_task`` (the ``position`` feature when it uses features, demonstrations from
    the corridor's teachers) within ``episodes`` training episodes.  The check asks for a
    ``LearnResult`` whose learning curve came through ``afd_bench.evaluation.train_loop``
    (progress reported, points in order, last point at the final episode), whose greedy
    policy reaches the optimal return 7, and that learning again from the same seed gives
    the same curve and policy.

    Returns:
        The first ``LearnResult``.

    Raises:
        ContractViolation: naming the solver and the broken rule.
    """
    from afd_bench.evaluation import evaluate

    def build() -> Any:
        return solver(**params) if isinstance(solver, type) else solver

    first = build()
    what = f"solver {getattr(first, 'name', '') or type(first).__name__!r}"
    if not isinstance(getattr(type(first), "name", None), str) or not type(first).name:
        _fail(what, "the class must set a non-empty string `name` (its registry name)")
    features = (0,) if getattr(first, "uses_features", True) else None
    reports: list[dict[str, Any]] = []
    result = first.learn(corridor_task(episodes, features=features, progress=reports.append))
    if not isinstance(result, LearnResult):
        _fail(what, f"learn(task) returned {type(result).__name__}, not a LearnResult")
    curve = list(result.curve)
    if not curve or not reports:
        _fail(what, "the result has no learning curve; report it through "
                    "afd_bench.evaluation.train_loop")
    if not all(isinstance(p, CurvePoint) for p in curve):
        _fail(what, "curve points must be afd_bench.solvers.CurvePoint")
    if any(b.episodes < a.episodes or b.steps < a.steps
           for a, b in zip(curve, curve[1:], strict=False)):
        _fail(what, "curve points must be in order of episodes and steps")
    if curve[-1].episodes != result.episodes or result.episodes > episodes:
        _fail(what, f"the curve ends at episode {curve[-1].episodes} but the result says "
                    f"{result.episodes} episodes (budget {episodes})")
    if result.policy_size < 0 or not isinstance(result.policy, Policy):
        _fail(what, "the result needs a Policy and a non-negative policy_size")
    env = CorridorMDP()
    ev = evaluate(env, result.policy, range(100, 110))
    if abs(ev.mean_return - CorridorMDP.max_return) > 1e-9:
        _fail(what, f"did not learn the corridor: the greedy policy returns {ev.mean_return} "
                    f"after {result.episodes} episodes; the optimum is {CorridorMDP.max_return}")
    replay = build().learn(corridor_task(episodes, features=features))
    key = [(p.episodes, p.steps, p.metric, p.policy_size) for p in curve]
    key2 = [(p.episodes, p.steps, p.metric, p.policy_size) for p in replay.curve]
    if key != key2 or _greedy_actions(result.policy) != _greedy_actions(replay.policy):
        _fail(what, "learning twice from the same task seed gave different results; draw all "
                    "randomness from task.rng(...)")
    return result

