"""gridwalk meets afd_bench's Domain contract, its kernel plays its game, and mc learns it."""

import afd_bench
import numpy as np
import pytest
from afd_bench.solvers import Budget, EvalSettings, Task
from afd_bench.testing import check_domain
from afd_bench.testing.kernel import check_kernel

from afd_bench_variance import GridWalk, plugin

GRIDS = [GridWalk(), GridWalk(size=4, max_steps=10)]


@pytest.mark.parametrize("env", GRIDS, ids=["default", "4x4"])
def test_contract(env):
    assert check_domain(env)["truncation_checked"]


@pytest.mark.parametrize("env", GRIDS, ids=["default", "4x4"])
def test_kernel_plays_the_env_game(env):
    assert check_kernel(env)["episodes"] == 40


class _Registry(list):
    add = list.append


def test_plugin_registers_the_domain():
    registry = _Registry()
    plugin.afd_register_domains(registry)
    assert registry == [GridWalk]


def test_guide_walks_a_shortest_way():
    env = GridWalk()
    assert env.max_return == 7.0
    agent = env.teachers()[0].start(env, np.random.default_rng(0))
    assert _play(env, agent.act, seed=0) == env.max_return


def _play(env, act, seed):
    """The return of one game of ``act`` from the ordinary start."""
    obs, _ = env.reset(seed=seed)
    total, done = 0.0, False
    while not done:
        obs, reward, terminated, truncated, _ = env.step(act(obs))
        total, done = total + reward, terminated or truncated
    return total


def _task(seed):
    """Monte Carlo's task on the key features x and y."""
    return Task(
        domain_factory=GridWalk,
        features=(0, 1),
        feature_names=("x", "y"),
        demos=None,
        budget=Budget(episodes=1000),
        evaluation=EvalSettings(every=10, episodes=5, final_episodes=10),
        seed=np.random.SeedSequence([seed, 2]),
        eval_seeds=tuple(range(100, 105)),
    )


@pytest.mark.parametrize("kernel, path", [(True, "compiled"), (False, "gymnasium")])
def test_mc_learns_the_optimal_return_on_the_key_features(kernel, path):
    result = afd_bench.get_solver("mc", kernel=kernel).learn(_task(seed=0))
    assert result.info["path"] == path
    assert result.max_reached_episode is not None and result.curve[-1].metric == 7.0
    # the learned policy, played through the Env itself, walks a shortest way
    env = GridWalk()
    assert [_play(env, result.policy.act, seed) for seed in range(5)] == [7.0] * 5
