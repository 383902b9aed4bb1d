"""The Pong domain: the paper's features, timing, rules, exploring starts and teacher."""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from sklearn.tree import DecisionTreeClassifier

from afd_bench.demos import record_demos
from afd_bench.domains import pong as P
from afd_bench.domains.pong import Pong, intercept_row
from afd_bench.evaluation import evaluate
from afd_bench.plugins import get_domain, get_selector
from afd_bench.solvers.base import Policy
from afd_bench.solvers.teacher import TeacherPolicy
from afd_bench.testing import check_domain


class Oracle(Policy):
    """Heads for the exact intercept (reads the game's internal state)."""

    def __init__(self, env: Pong):
        self.env = env

    def act(self, obs):
        e = self.env
        target = intercept_row(e._bx, e._by, e._vx, e._vy) if e._vx < 0 else P.CENTRE
        return P.UP if e._py > target else P.DOWN


class Always(Policy):
    def __init__(self, action):
        self.action = action

    def act(self, obs):
        return self.action


class TreePolicy(Policy):
    def __init__(self, tree):
        self.tree = tree

    def act(self, obs):
        return int(self.tree.predict(obs.reshape(1, -1))[0])


def play(env, policy, seed, options=None):
    obs, info = env.reset(seed=seed, options=options)
    rewards, hits_at = [], []
    while True:
        obs, r, term, trunc, info = env.step(policy.act(obs))
        rewards.append(r)
        if r > 0:
            hits_at.append(info["step"])
        if term or trunc:
            return sum(rewards), hits_at, term, trunc, info


def play_on(env, policy):
    """Play from the current state (after a reset) to the end."""
    obs, total = env._obs(), 0.0
    while True:
        obs, r, term, trunc, info = env.step(policy.act(obs))
        total += r
        if term or trunc:
            return total, term, trunc, info


def test_registered_and_described():
    env = get_domain("pong")
    assert isinstance(env, Pong)
    assert env.feature_names == ("paddle-Y", "ball-X", "ball-Y", "ball-angle", "opponent-Y")
    assert env.cardinalities == (24, 18, 24, 24, 24)
    assert env.action_names == ("Up", "Down")
    assert (env.max_return, env.metric, env.gamma, env.max_steps) == (60.0, "return", 1.0, 400)
    assert env.default_demo_episodes == 23
    assert env.key_features == ("paddle-Y", "ball-X", "ball-Y", "ball-angle")
    assert [t.name for t in env.teachers()] == ["good"]


def test_gymnasium_and_contract_checks():
    check_env(Pong(), skip_render_check=True)
    summary = check_domain(Pong)
    assert summary["truncation_checked"]
    check_env(Pong(random_serve=True), skip_render_check=True)


def test_perfect_play_returns_six_balls_and_is_truncated_at_400():
    env = Pong()
    total, hits_at, term, trunc, info = play(env, Oracle(env), seed=3)
    assert total == 60.0
    assert hits_at == [18 + 70 * k for k in range(6)]
    assert trunc and not term and info["step"] == 400


def test_a_miss_terminates():
    env = Pong()
    total, hits_at, term, trunc, info = play(env, Always(P.UP), 0)
    assert (total, hits_at, term, trunc) == (0.0, [], True, False)
    assert info["missed_by"] == "agent" and info["step"] == 18


def test_opponent_never_misses_a_ball_we_return():
    # every position and slope our paddle can send the ball from, every opponent row
    env = Pong()
    env.reset(seed=0)
    for by in range(P.BY_MAX + 1):
        for vy in (-6, -3, -1, 1, 3, 6):
            for oy in range(P.N_ROWS):
                env._bx, env._by, env._vx, env._vy, env._oy, env._t = 0, by, 1, vy, oy, 0
                for _ in range(P.BX_MAX):
                    _, missed = env._advance(P.UP)
                    assert missed is None
                assert env._bx == P.BX_MAX and env._vx == -1


def test_ball_ignores_the_opponent():
    # same actions, different seeds: only opponent-Y differs
    env = Pong()
    actions = np.random.default_rng(5).integers(2, size=400)
    runs = []
    for seed in (1, 2):
        obs, _ = env.reset(seed=seed)
        rows = [obs]
        for a in actions:
            obs, _, term, trunc, _ = env.step(int(a))
            rows.append(obs)
            if term or trunc:
                break
        runs.append(np.array(rows))
    assert np.array_equal(runs[0][:, :4], runs[1][:, :4])
    assert not np.array_equal(runs[0][:, 4], runs[1][:, 4])


def test_intercept_prediction_matches_the_game():
    env = Pong()
    for seed in range(30):
        env.reset(seed=seed, options={"exploring_start": True})
        predicted = intercept_row(env._bx, env._by, env._vx, env._vy)
        for _ in range(P.steps_to_our_column(env._bx, env._vx)):
            env._py = predicted  # keep the paddle there so the ball is returned
            env._advance(P.UP if env._py > 0 else P.DOWN)
        assert env._bx == 0 and env._by >> 2 == predicted


def test_exploring_starts_are_reachable_live_states():
    env = Pong()
    at_serve, steps, alive = 0, [], 0
    for seed in range(200):
        obs, info = env.reset(seed=seed, options={"exploring_start": True})
        assert env.observation_space.contains(obs)
        steps.append(info["step"])
        at_serve += info["step"] == 0
        _, term, _, end = play_on(env, Oracle(env))
        assert end["step"] <= env.max_steps
        alive += not term
    assert 60 <= at_serve <= 140  # half of the starts are the serve itself
    assert max(steps) > 200  # the others come from along whole games
    assert alive >= 190  # hardly any start is already lost


def test_exploring_start_keeps_the_elapsed_time():
    env = Pong()
    for seed in range(40):
        _, info = env.reset(seed=seed, options={"exploring_start": True})
        if info["step"] > 0:
            break
    start = info["step"]
    _, term, trunc, end = play_on(env, Oracle(env))
    assert trunc and end["step"] == env.max_steps and start > 0


def test_teacher_ignores_opponent_y():
    env = Pong()
    teacher = env.teachers()[0]
    obs, _ = env.reset(seed=4)
    screens = [obs]
    for a in np.random.default_rng(0).integers(2, size=60):
        obs, *_ = env.step(int(a))
        screens.append(obs)
    acts = []
    for shift in (0, 7):
        agent = teacher.start(env, np.random.default_rng(11))
        acts.append([agent.act(np.r_[s[:4], (s[4] + shift) % 24]) for s in screens])
    assert acts[0] == acts[1]


@pytest.fixture(scope="module")
def teacher_figures():
    env = Pong()
    teacher = env.teachers()[0]
    ev = evaluate(env, TeacherPolicy((teacher,), env), range(200))
    demos = record_demos(Pong, [teacher], 23, np.random.SeedSequence(0))
    return env, teacher, ev.mean_return, demos


def test_good_teacher_is_good_but_not_perfect(teacher_figures):
    _, _, mean, _ = teacher_figures
    assert 50.0 <= mean <= 59.0


def test_direct_lfd_does_clearly_worse_than_the_teacher(teacher_figures):
    env, _, mean, demos = teacher_figures
    tree = DecisionTreeClassifier(criterion="entropy", random_state=0).fit(demos.X, demos.y)
    lfd = evaluate(env, TreePolicy(tree), range(100, 120)).mean_return
    assert lfd <= mean - 10.0


def test_selector_keeps_ball_x_and_drops_opponent_y(teacher_figures):
    _, _, _, demos = teacher_figures
    sel = get_selector("c45-greedy").fit(
        demos.X, demos.y, groups=demos.teachers, episodes=demos.episode_ids
    )
    kept = set(np.asarray(Pong.feature_names)[sel.get_support()])
    assert kept == set(Pong.key_features)
