"""Policy evaluation, the convergence monitor and the shared training loop.

Every solver reports learning curves through ``train_loop`` so that "episodes to converge"
means the same for all of them: the greedy policy is evaluated every ``every`` training
episodes on the same fixed evaluation seeds (see ``EvalSettings`` for the rule).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from afd_bench.domains.base import Domain
from afd_bench.errors import RunTimeout
from afd_bench.solvers.base import CurvePoint, EvalSettings, LearnResult, Policy, Task


@dataclass(frozen=True)
class Evaluation:
    """Greedy-play results over a set of evaluation seeds."""

    mean_return: float
    success_rate: float | None
    returns: tuple[float, ...]
    steps: int

    def metric(self, name: str) -> float:
        """The domain's reported figure: mean return or success rate (fraction)."""
        if name == "success_rate":
            return float(self.success_rate or 0.0)
        return self.mean_return


def play_episode(env: Domain, policy: Policy, seed: int) -> tuple[float, bool, int]:
    """Play one greedy episode from ``env.reset(seed=seed)``; return (return, success, steps)."""
    obs, info = env.reset(seed=int(seed))
    policy.reset(np.random.default_rng([int(seed), 7919]))
    total, steps = 0.0, 0
    while True:
        obs, reward, terminated, truncated, info = env.step(policy.act(obs))
        total += float(reward)
        steps += 1
        if terminated or truncated:
            return total, bool(info.get("success", False)), steps


def evaluate(env: Domain, policy: Policy, seeds: Sequence[int]) -> Evaluation:
    """Play ``policy`` once from each seed and summarise."""
    results = [play_episode(env, policy, s) for s in seeds]
    returns = tuple(r for r, _, _ in results)
    success = float(np.mean([s for _, s, _ in results])) if results else None
    return Evaluation(float(np.mean(returns)) if returns else 0.0,
                      success if env.metric == "success_rate" else None,
                      returns, sum(n for _, _, n in results))


class ConvergenceMonitor:
    """Decides when a learning curve has converged (rule in ``EvalSettings``)."""

    def __init__(self, settings: EvalSettings, max_return: float | None):
        self.s = settings
        self.max_return = max_return
        self.points: list[CurvePoint] = []
        self.converged: CurvePoint | None = None
        self.max_reached: CurvePoint | None = None

    def _at_max(self, p: CurvePoint) -> bool:
        return self.max_return is not None and p.metric >= self.max_return - 1e-9

    def add(self, point: CurvePoint) -> bool:
        """Record ``point``; return True once the curve counts as converged."""
        self.points.append(point)
        pts = self.points
        hold = self.s.hold
        if self.max_reached is None and len(pts) >= hold and all(
                self._at_max(p) for p in pts[-hold:]):
            self.max_reached = pts[-hold]
        if self.converged is None:
            if self.max_reached is not None:
                self.converged = self.max_reached
            elif self.max_return is None and len(pts) > self.s.window:
                tail = pts[-self.s.window:]
                best = max(p.metric for p in pts)
                vals = [p.metric for p in tail]
                if (max(vals) - min(vals) <= self.s.tol and best - min(vals) <= self.s.tol
                        and min(vals) > pts[0].metric + self.s.tol):
                    self.converged = tail[0]
        return self.converged is not None


def train_loop(task: Task, run_episode: Callable[[int], int], greedy: Callable[[], Policy],
               policy_size: Callable[[], int], info: dict | None = None) -> LearnResult:
    """Run ``run_episode(i)`` (returns its steps) under the shared budget and evaluation.

    Evaluates ``greedy()`` every ``task.evaluation.every`` episodes (and at the end), stops at
    the episode or step budget, on convergence when ``stop_on_converge``, and raises
    ``RunTimeout`` past ``task.deadline``.
    """
    env = task.domain_factory()
    settings = task.evaluation
    monitor = ConvergenceMonitor(settings, env.max_return)
    start = time.perf_counter()
    episodes = steps = 0
    budget = task.budget

    def record() -> bool:
        ev = evaluate(env, greedy(), task.eval_seeds)
        point = CurvePoint(episodes, steps, ev.metric(env.metric), policy_size(),
                           time.perf_counter() - start)
        done = monitor.add(point)
        if task.progress is not None:
            task.progress({"episodes": episodes, "steps": steps, "metric": point.metric,
                           "budget": budget.episodes})
        return done

    record()
    while episodes < budget.episodes and (budget.steps is None or steps < budget.steps):
        steps += run_episode(episodes)
        episodes += 1
        if episodes % settings.every == 0 or episodes == budget.episodes:
            if record() and settings.stop_on_converge and _held(monitor, settings):
                break
        if task.deadline is not None and time.monotonic() > task.deadline:
            raise RunTimeout(f"run exceeded its time limit after {episodes} episodes")
    if monitor.points[-1].episodes != episodes:
        record()
    conv, top = monitor.converged, monitor.max_reached
    return LearnResult(
        policy=greedy(), curve=list(monitor.points), episodes=episodes, steps=steps,
        converged_episode=None if conv is None else conv.episodes,
        converged_steps=None if conv is None else conv.steps,
        max_reached_episode=None if top is None else top.episodes,
        policy_size=policy_size(), seconds=time.perf_counter() - start, info=dict(info or {}))


def _held(monitor: ConvergenceMonitor, s: EvalSettings) -> bool:
    """Stop only once the converged level has been confirmed by the whole window/hold."""
    conv = monitor.converged
    if conv is None:
        return False
    after = [p for p in monitor.points if p.episodes >= conv.episodes]
    need = s.hold if monitor.max_reached is conv else s.window
    return len(after) >= need
