"""Pong's compiled kernel (``afd_bench.domains.pong_kernel``) against the Gymnasium game."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from afd_bench.domains import pong as P
from afd_bench.domains import pong_kernel as K
from afd_bench.domains.kernel import RUNNING, STATUS, SUCCESS, seed_kernel
from afd_bench.domains.pong import Pong
from afd_bench.testing import ContractViolation
from afd_bench.testing.kernel import check_kernel


@pytest.mark.parametrize("random_serve", [False, True])
def test_kernel_plays_the_env_game(random_serve):
    summary = check_kernel(Pong(random_serve=random_serve))
    assert summary["episodes"] == 40 and summary["steps"] > 40


def test_tables_and_geometry_are_the_reference():
    assert tuple(K.SLOPES.tolist()) == P.SLOPES
    assert {o - K.HALF: int(v) for o, v in enumerate(K.BOUNCE) if o != K.HALF} == P.BOUNCE
    assert [int(K.ANGLE_OF[v + 6]) for v in P.SLOPES] == list(range(len(P.SLOPES)))
    mine = (K.N_COLS, K.N_ROWS, K.X_SUB, K.Y_SUB, K.BX_MAX, K.BY_MAX, K.HALF, K.OPP_SPEED)
    assert mine == (P.N_COLS, P.N_ROWS, P.X_SUB, P.Y_SUB, P.BX_MAX, P.BY_MAX, P.HALF, P.OPP_SPEED)
    assert (K.SERVE_BX, K.SERVE_BY, K.SERVE_VY, K.UP, K.DOWN) == (
        P.SERVE_BX,
        P.SERVE_BY,
        P.SERVE_VY,
        P.UP,
        P.DOWN,
    )


def test_intercept_row_is_the_reference():
    """The tracker of the exploring starts aims where the reference's does."""
    for bx in range(P.BX_MAX + 1):
        for by in range(P.BY_MAX + 1):
            for vx in (-1, 1):
                for vy in P.SLOPES:
                    assert K._intercept_row(bx, by, vx, vy) == P.intercept_row(bx, by, vx, vy)


def test_kernel_carries_the_parameters():
    env = Pong(random_serve=True)
    env.exploring_serve, env.tracker_epsilon = 0.3, 0.1
    s = env.kernel().state
    assert s.dtype == np.int64 and s.flags.c_contiguous
    assert s.size == K.WANDER + env.max_steps + 1
    assert (s[K.MAX_STEPS], s[K.RANDOM_SERVE]) == (400, 1)
    assert s[K.EXPLORING_SERVE : K.TRACKER_EPSILON + 1].view(np.float64).tolist() == [0.3, 0.1]
    assert Pong().kernel().state[K.RANDOM_SERVE] == 0


def test_observe_computes_the_requested_features_in_their_order():
    k = Pong(random_serve=True).kernel()
    seed_kernel(5)
    rng = np.random.default_rng(5)
    for _ in range(50):
        s = k.new_state()
        k.reset(s, True)
        whole = k.observation(s, 5)
        features = rng.permutation(5)[: rng.integers(1, 6)].astype(np.int64)
        out = np.full(features.size, -1, dtype=np.int64)
        k.observe(s, features, out)
        assert out.tolist() == whole[features].tolist()


def test_step_is_deterministic_given_the_state():
    """Two copies of a state, stepped with the generator reseeded in between, stay equal."""
    k = Pong(random_serve=True).kernel()
    rng = np.random.default_rng(0)
    seed_kernel(3)
    for exploring in (False, True):
        for _ in range(20):
            s = k.new_state()
            k.reset(s, exploring)
            twin = s.copy()
            while s[STATUS] == RUNNING:
                a = int(rng.integers(2))
                seed_kernel(int(rng.integers(2**31)))
                r = k.step(s, a)
                seed_kernel(int(rng.integers(2**31)))
                assert k.step(twin, a) == r and np.array_equal(s, twin)
            assert s[SUCCESS] == 0


def test_same_seed_same_starts():
    k = Pong(random_serve=True).kernel()
    runs = []
    for _ in range(2):
        seed_kernel(11)
        states = []
        for i in range(20):
            s = k.new_state()
            k.reset(s, i % 2 == 1)
            states.append(s)
        runs.append(np.array(states))
    assert np.array_equal(runs[0], runs[1])
    assert len({tuple(s[K.PY : K.HITS + 1]) for s in runs[0]}) > 5


# -- the checks can fail ---------------------------------------------------------------------
def _ball_down(s):
    s[K.BY] += 4 if s[K.BY] < P.BY_MAX - 4 else -4


def _ball_left(s):
    s[K.BX] -= 2 if s[K.BX] > 2 else -2


def _wander_shifted(s):
    s[K.WANDER :] = np.roll(s[K.WANDER :], 1)


def _slope_flipped(s):
    s[K.VY] = -s[K.VY]


def _perturbed(perturb):
    """A Pong whose kernel starts from a perturbed copy of the Env's state."""

    class Perturbed(Pong):
        def kernel(self):
            k = super().kernel()

            def state_of(env):
                s = k.state_of(env)
                if perturb is not None:
                    perturb(s)
                return s

            return dataclasses.replace(k, state_of=state_of)

    return Perturbed


@pytest.mark.parametrize("perturb", [_ball_down, _ball_left, _wander_shifted, _slope_flipped])
def test_lockstep_catches_a_perturbed_state(perturb):
    args = {"seeds": (0, 1, 2), "starts": 10, "alpha": 0.0}
    check_kernel(_perturbed(None), **args)  # the control passes
    with pytest.raises(ContractViolation, match="the kernel"):
        check_kernel(_perturbed(perturb), **args)


class _ServeOnly(Pong):
    """Its kernel's exploring starts are all at the serve (the Env's are half of the time)."""

    def kernel(self):
        return K.kernel(self.random_serve, self.max_steps, 1.0, self.tracker_epsilon)


def test_start_check_catches_wrong_exploring_starts():
    with pytest.raises(ContractViolation, match="exploring starts"):
        check_kernel(_ServeOnly, seeds=(), starts=500)


# -- whole episodes: kernel starts vs Env starts ---------------------------------------------
_ENV_EPISODES: dict[tuple[bool, int, bool], np.ndarray] = {}


def _env_episodes(env, n, exploring):
    """(length, return) of ``n`` games of the ball chaser (Up above the ball's row, else Down)."""
    key = (env.random_serve, n, exploring)
    if key not in _ENV_EPISODES:
        _ENV_EPISODES[key] = _play_env(env, n, exploring)
    return _ENV_EPISODES[key]


def _play_env(env, n, exploring):
    out = []
    options = {"exploring_start": True} if exploring else None
    for i in range(n):
        obs, _ = env.reset(seed=20_000 + i, options=options)
        length, ret, done = 0, 0.0, False
        while not done:
            a = P.UP if obs[0] > obs[2] else P.DOWN
            obs, r, terminated, truncated, _ = env.step(a)
            length, ret, done = length + 1, ret + r, terminated or truncated
        out.append((length, ret))
    return np.array(out)


def _kernel_episodes(k, n, exploring):
    seed_kernel(2024)
    features, obs = np.array((0, 2), dtype=np.int64), np.zeros(2, dtype=np.int64)
    out = []
    for _ in range(n):
        s = k.new_state()
        k.reset(s, exploring)
        length, ret = 0, 0.0
        while s[STATUS] == RUNNING:
            k.observe(s, features, obs)
            ret += k.step(s, P.UP if obs[0] > obs[1] else P.DOWN)
            length += 1
        out.append((length, ret))
    return np.array(out)


def _z(a, b):
    """The largest difference of means (length, return) in standard errors (inf: unequal)."""
    se = np.sqrt(a.var(axis=0, ddof=1) / len(a) + b.var(axis=0, ddof=1) / len(b))
    d = np.abs(a.mean(axis=0) - b.mean(axis=0))
    return float(
        np.max(np.where(se > 0, d / np.where(se > 0, se, 1.0), np.where(d > 0, np.inf, 0)))
    )


N_EPISODES = 250


@pytest.mark.parametrize(
    ("random_serve", "exploring"), [(False, True), (True, False), (True, True)]
)
def test_episodes_from_kernel_starts_are_like_the_envs(random_serve, exploring):
    env = Pong(random_serve=random_serve)
    ref = _env_episodes(env, N_EPISODES, exploring)
    mine = _kernel_episodes(env.kernel(), N_EPISODES, exploring)
    assert _z(ref, mine) < 4.0
    assert ref[:, 0].std() > 0 and mine[:, 0].std() > 0


def test_episodes_from_the_fixed_serve_are_the_envs():
    """The chaser ignores the opponent, so from the fixed serve every game is the same."""
    env = Pong()
    ref, mine = _env_episodes(env, 5, False), _kernel_episodes(env.kernel(), 5, False)
    assert (ref == ref[0]).all() and (mine == ref[0]).all()


@pytest.mark.parametrize("exploring_serve", [0.0, 1.0])
def test_episode_comparison_catches_wrong_exploring_starts(exploring_serve):
    """Exploring starts never, or always, at the serve (the Env's: half of the time)."""
    env = Pong(random_serve=True)
    wrong = K.kernel(True, env.max_steps, exploring_serve, env.tracker_epsilon)
    assert _z(_env_episodes(env, N_EPISODES, True), _kernel_episodes(wrong, N_EPISODES, True)) > 4
