"""``mc-prior``: Monte Carlo control started from the demonstrations' majority actions.

The chain (``afd_bench.domains.chain``) is the known answer: in ``F1`` alone the optimal
policy is ``a1`` up and ``a2`` down, worth 10 from the start.  The expert demonstrates it, so
the first greedy policy of ``mc-prior`` is already optimal; a teacher that always plays
``a2`` never collects a reward (0), and ``mc-prior`` must still learn its way to 10.
Every test runs on both paths: the chain's compiled kernel and the Gymnasium ``Env``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np
import pytest

from afd_bench import cli
from afd_bench.demos import record_demos
from afd_bench.domains.base import Teacher, TeacherAgent
from afd_bench.domains.chain import A1, A2, Chain
from afd_bench.domains.pong import Pong
from afd_bench.errors import AfdBenchError
from afd_bench.plugins import get_solver
from afd_bench.solvers.base import Budget, EvalSettings, Task
from afd_bench.solvers.mc_prior import MonteCarloPrior
from afd_bench.solvers.monte_carlo import MonteCarlo

PATHS = {"compiled": {}, "gymnasium": {"kernel": False}}


class _Always(TeacherAgent):
    def __init__(self, action: int):
        self.action = action

    def act(self, obs):
        return self.action


@dataclass(frozen=True)
class AlwaysTeacher(Teacher):
    """Plays ``params["action"]`` everywhere."""

    def start(self, env, rng):
        return _Always(int(self.params["action"]))


def _demos(factory, teachers, episodes=5, seed=0):
    return record_demos(factory, teachers, episodes, np.random.SeedSequence(seed))


def _task(factory, demos, episodes, features=(0,), seed=0, every=10):
    return Task(
        domain_factory=factory,
        features=features,
        feature_names=(),
        demos=demos,
        budget=Budget(episodes=episodes),
        evaluation=EvalSettings(every=every, episodes=3, stop_on_converge=False),
        seed=np.random.SeedSequence(seed),
        eval_seeds=(0, 1, 2),
    )


EXPERT = _demos(Chain, Chain().teachers()[:1])
MISLEADING = _demos(Chain, [AlwaysTeacher("stuck", params={"action": A2})])


def test_registered_needing_demonstrations_with_parameters_stored_unchanged():
    solver = get_solver("mc-prior", strength=5.0, explore=0.3)
    assert isinstance(solver, MonteCarloPrior) and solver.needs_demos
    assert solver.get_params() == {
        "bonus": None,
        "strength": 5.0,
        "explore": 0.3,
        "decay": 0.999,
        "exploring_starts": True,
        "epsilon": 0.0,
        "init": 0.0,
        "kernel": True,
    }


@pytest.mark.parametrize("path", sorted(PATHS))
def test_expert_demonstrations_make_the_first_greedy_policy_optimal(path):
    result = MonteCarloPrior(**PATHS[path]).learn(_task(Chain, EXPERT, 50))
    assert result.info["path"] == path
    assert result.curve[0].episodes == 0 and result.curve[0].metric == Chain().max_return == 10.0
    assert result.info["prior_states"] == 2  # U and D
    assert Chain().is_optimal(result.policy)
    # plain mc starts from ties broken towards a1, which climbs in D: 7, not 10
    plain = MonteCarlo(**PATHS[path]).learn(_task(Chain, EXPERT, 50))
    assert plain.curve[0].metric == 7.0


@pytest.mark.parametrize("path", sorted(PATHS))
def test_a_misleading_prior_only_delays_the_optimum(path):
    result = MonteCarloPrior(**PATHS[path]).learn(_task(Chain, MISLEADING, 1500, every=50))
    assert result.curve[0].metric == 0.0  # a2 everywhere: never collects the reward
    assert result.curve[-1].metric == 10.0
    assert Chain().is_optimal(result.policy)
    # a strong, confident wrong prior takes longer but gets there too
    strong = MonteCarloPrior(bonus=5.0, strength=100.0, **PATHS[path])
    assert Chain().is_optimal(strong.learn(_task(Chain, MISLEADING, 3000, every=100)).policy)


@pytest.mark.parametrize("path", sorted(PATHS))
def test_the_same_seed_learns_the_same_table(path):
    solver = MonteCarloPrior(explore=0.5, decay=0.99, **PATHS[path])
    novice = _demos(Chain, Chain().teachers())
    runs = [solver.learn(_task(Chain, novice, 200, features=None, seed=s)) for s in (4, 4, 5)]
    curves = [[(p.episodes, p.steps, p.metric) for p in r.curve] for r in runs]
    assert curves[0] == curves[1]
    assert np.array_equal(runs[0].policy.table.q, runs[1].policy.table.q)
    assert not np.array_equal(runs[0].policy.table.q, runs[2].policy.table.q)


@pytest.mark.parametrize("path", sorted(PATHS))
def test_without_bonus_weight_or_exploration_it_is_plain_mc(path):
    novice = _demos(Chain, Chain().teachers())
    task = _task(Chain, novice, 300, features=None, seed=2)
    prior = MonteCarloPrior(bonus=0.0, strength=0.0, explore=0.0, **PATHS[path]).learn(task)
    plain = MonteCarlo(**PATHS[path]).learn(task)
    assert [p.metric for p in prior.curve] == [p.metric for p in plain.curve]
    assert np.array_equal(prior.policy.table.q, plain.policy.table.q)


@pytest.mark.parametrize("path", sorted(PATHS))
def test_the_prior_counts_as_returns_already_seen(path):
    """After n returns G a majority pair's value is (strength * bonus + n * G) / (strength + n).

    Without exploring starts, on the full (Markov) state, the bonus makes the greedy policy
    the expert's loop from the fixed start, so every episode is the same game.
    """
    solver = MonteCarloPrior(
        bonus=3.0, strength=4.0, explore=0.0, exploring_starts=False, **PATHS[path]
    )
    result = solver.learn(_task(Chain, EXPERT, 7, features=None, every=7))
    env = Chain()
    obs, _ = env.reset(seed=0)
    start, rewards, done = obs, [], False
    while not done:
        obs, reward, _, done, _ = env.step(env.optimal_action(obs))
        rewards.append(reward)
    g = sum(r * env.gamma**t for t, r in enumerate(rewards))
    q = result.policy.table.values(result.policy.key(start))
    assert q[A2] == pytest.approx((4.0 * 3.0 + 7 * g) / (4.0 + 7))
    assert q[A1] == 0.0  # never played: the table's initial value


def test_hashed_tables_get_the_prior_on_both_paths():
    """Pong's full state is hashed: each demonstrated state's row plays the majority."""
    demos = _demos(Pong, Pong().teachers(), episodes=1)
    X, y = demos.X, demos.y
    for path in sorted(PATHS):
        result = MonteCarloPrior(**PATHS[path]).learn(_task(Pong, demos, 0, features=None))
        assert result.info["table"] == "hashed"
        states = {tuple(row) for row in X.tolist()}
        assert result.info["prior_states"] == len(states)
        votes: dict[tuple, list[int]] = {}
        for row, a in zip(X.tolist(), y.tolist(), strict=True):
            votes.setdefault(tuple(row), []).append(a)
        for state, actions in votes.items():
            counts = np.bincount(actions, minlength=2)
            if counts.max() > counts.min():
                assert result.policy.act(np.array(state)) == int(np.argmax(counts)), path


def test_needs_demonstrations_and_numbers():
    with pytest.raises(AfdBenchError, match="mc-prior needs demonstrations"):
        MonteCarloPrior().learn(_task(Chain, None, 5))
    for bad, message in (
        ({"explore": 1.5}, "explore must lie in"),
        ({"decay": -0.1}, "decay must lie in"),
        ({"strength": -1.0}, "strength must be at least 0"),
        ({"bonus": "big"}, "bonus must be a number"),
        ({"epsilon": 2.0}, "epsilon must lie in"),
    ):
        with pytest.raises(ValueError, match=message):
            MonteCarloPrior(**bad).learn(_task(Chain, EXPERT, 5))


def test_compare_converges_at_once_where_mc_needs_episodes(tmp_path, capsys):
    out = tmp_path / "results"
    code = cli.main(
        ["compare", "--domain", "chain", "--selectors", "c45-greedy", "--solvers",
         "mc,mc-prior", "--seeds", "2", "--in-process", "-o", str(out)]
    )  # fmt: skip
    assert code == 0
    capsys.readouterr()
    assert cli.main(["report", str(out), "--format", "json"]) == 0
    runs = json.loads(capsys.readouterr().out)
    assert (
        sorted((r["solver"], r["status"]) for r in runs)
        == [("mc", "ok")] * 2 + [("mc-prior", "ok")] * 2
    )
    for r in runs:
        assert r["final_mean"] == 10.0 and r["selected_features"] == ["F1"]
        if r["solver"] == "mc-prior":  # the expert and the novice agree on F1: optimal at once
            assert r["episodes_to_converge"] == 0
        else:
            assert r["episodes_to_converge"] > 0


def test_a_domain_without_teachers_or_file_is_refused(tmp_path, capsys):
    code = cli.main(
        ["compare", "--domain", "gym:Blackjack-v1", "--selectors", "all", "--solvers",
         "mc-prior", "--seeds", "1", "--in-process", "-o", str(tmp_path / "out")]
    )  # fmt: skip
    assert code == 2
    assert "has no teachers" in capsys.readouterr().err
