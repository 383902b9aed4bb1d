"""Frogger's compiled kernel (``frogger.kernel``) against the Python game (``Frogger``).

Every comparison also runs on a deliberately broken kernel or state, to show it can fail.
"""

import dataclasses

import numpy as np
import pytest

from afd_bench.domains.frogger import (
    CAR_L,
    CAR_R,
    COLS,
    FEATURE_NAMES,
    GOOD,
    KEY_FEATURES,
    PERIOD,
    ROAD_ROWS,
    ROWS,
    START_ROW,
    Frogger,
    key_cell_action,
    observe,
)
from afd_bench.domains.frogger import kernel as FK
from afd_bench.domains.kernel import (
    RUNNING,
    STATUS,
    SUCCESS,
    TERMINATED,
    TRUNCATED,
    seed_kernel,
)
from afd_bench.testing.contract import ContractViolation
from afd_bench.testing.kernel import check_kernel

N_FEATURES = len(FEATURE_NAMES)
KEY = np.array([FEATURE_NAMES.index(n) for n in KEY_FEATURES], dtype=np.int64)
DENSE = {"cars_per_lane": (1, 3), "max_steps": 50}


def screens(s):
    """The kernel state's 9 phases as a (PERIOD, ROWS, COLS) array."""
    return s[FK.SCREENS :].reshape(PERIOD, ROWS, COLS)


def mirrored(s):
    """``s`` with every car driving the other way (a wrong state)."""
    s = s.copy()
    cells = s[FK.SCREENS :]
    cars_r, cars_l = cells == CAR_R, cells == CAR_L
    cells[cars_r], cells[cars_l] = CAR_L, CAR_R
    return s


def late(s):
    """``s`` one step later, the frog unmoved (a wrong state: the traffic is one phase on)."""
    s = s.copy()
    s[FK.T] += 1
    return s


def with_cars(kernel, lo, hi):
    """``kernel`` whose resets draw ``lo..hi`` cars a lane (a wrong template)."""
    state = kernel.new_state()
    state[FK.LO], state[FK.HI] = lo, hi
    return dataclasses.replace(kernel, state=state)


class Spoiled(Frogger):
    """A Frogger whose kernel is spoiled by ``spoil(kernel)``."""

    def __init__(self, spoil, **kw):
        super().__init__(**kw)
        self.spoil = spoil

    def kernel(self):
        return self.spoil(super().kernel())


# -- the contract's equivalence check ---------------------------------------------------------
@pytest.mark.parametrize("params", [{}, DENSE], ids=["default", "dense"])
def test_the_kernel_passes_check_kernel(params):
    summary = check_kernel(Frogger(**params), seeds=range(40), starts=1000)
    assert summary["episodes"] == 80


@pytest.mark.parametrize(
    "spoil",
    [
        lambda k: dataclasses.replace(k, state_of=lambda env: mirrored(k.state_of(env))),
        lambda k: dataclasses.replace(k, state_of=lambda env: late(k.state_of(env))),
        lambda k: with_cars(k, 0, 0),
    ],
    ids=["mirrored-traffic", "one-phase-late", "resets-without-cars"],
)
def test_check_kernel_rejects_a_wrong_kernel(spoil):
    with pytest.raises(ContractViolation):
        check_kernel(Spoiled(spoil), seeds=range(10), starts=300)


# -- whole games in lockstep, the whole state compared after every step -----------------------
def lockstep(env, kernel, seed, exploring, epsilon=0.1, spoil=None):
    """Play the key-cell policy (random actions with prob. ``epsilon``) in both.

    Returns the game's outcome, or a description of the first difference.
    """
    options = {"exploring_start": True} if exploring else None
    obs, _ = env.reset(seed=seed, options=options)
    s = kernel.state_of(env)
    if spoil is not None:
        s = spoil(s)
    rng = np.random.default_rng(seed)
    for t in range(env.max_steps):
        a = int(rng.integers(5)) if rng.random() < epsilon else key_cell_action(obs)
        obs, reward, terminated, truncated, info = env.step(a)
        r = kernel.step(s, a)
        if r != reward or not np.array_equal(s, kernel.state_of(env)):
            return f"seed {seed}, step {t}: the states differ"
        if not np.array_equal(kernel.observation(s, N_FEATURES), obs):
            return f"seed {seed}, step {t}: the observations differ"
        if terminated or truncated:
            assert bool(s[SUCCESS]) == info["success"]
            return info["outcome"]
    raise AssertionError("the Env did not end within max_steps")


@pytest.mark.parametrize("params", [{}, DENSE], ids=["default", "dense"])
def test_whole_games_match_step_for_step(params):
    env = Frogger(**params)
    kernel = env.kernel()
    outcomes = [lockstep(env, kernel, seed, seed % 2 == 1) for seed in range(300)]
    assert set(outcomes) <= {"goal", "car", "water", "timeout"}, outcomes
    assert {"goal", "car", "water"} <= set(outcomes)
    if params:
        assert "timeout" in outcomes  # 50 steps: the policy's loops time out


@pytest.mark.parametrize("spoil", [mirrored, late], ids=["mirrored-traffic", "one-phase-late"])
def test_lockstep_detects_a_wrong_state(spoil):
    env = Frogger()
    kernel = env.kernel()
    outcomes = [lockstep(env, kernel, seed, False, spoil=spoil) for seed in range(20)]
    assert all("differ" in o for o in outcomes)


def test_state_of_a_finished_game_says_how_it_ended():
    env = Frogger(max_steps=3)
    kernel = env.kernel()
    env.reset(seed=0, options={"frog": (START_ROW, 4), "traffic": {}})
    for _ in range(3):
        env.step(0)
    assert (kernel.state_of(env)[STATUS], kernel.state_of(env)[SUCCESS]) == (TRUNCATED, 0)
    env.reset(seed=0, options={"frog": (1, 4), "traffic": {}})
    env.step(1)
    assert (kernel.state_of(env)[STATUS], kernel.state_of(env)[SUCCESS]) == (TERMINATED, 1)
    env.reset(seed=0, options={"frog": (2, 3), "traffic": {}})
    env.step(1)  # into the water
    assert (kernel.state_of(env)[STATUS], kernel.state_of(env)[SUCCESS]) == (TERMINATED, 0)


# -- the kernel's own starts: traffic and start column distributed as the Env's ---------------
def start_stats(screen0, frog):
    """(cars per lane, lanes driving right, start column, start row) of one start."""
    lanes = screen0[list(ROAD_ROWS)]
    counts = (lanes != GOOD).sum(axis=1)
    right = [bool((lane == CAR_R).any()) for lane, n in zip(lanes, counts, strict=True) if n]
    return counts.tolist(), right, frog[1], frog[0]


def env_starts(env, n, exploring):
    options = {"exploring_start": True} if exploring else None
    env.reset(seed=50_000)  # seeded once: reseeding every game costs more than the game
    out = []
    for _ in range(n):
        env.reset(options=options)
        out.append(start_stats(env._screens[0], env.frog))
    return out


def kernel_starts(kernel, n, exploring):
    seed_kernel(7)
    states = np.array([kernel.new_state() for _ in range(n)])
    for s in states:  # a row of ``states``: a C-contiguous view, reset in place
        kernel.reset(s, exploring)
    phases = states[:, FK.SCREENS :].reshape(n, PERIOD, ROWS, COLS)
    road = phases[:, :, list(ROAD_ROWS)]  # (start, phase, lane, column)
    right = (road[:, 0] == CAR_R).any(axis=2)[:, :, None]
    for p in range(PERIOD):  # every lane's cars move one cell a step, on a ring
        moved = np.where(right, np.roll(road[:, 0], p, axis=2), np.roll(road[:, 0], -p, axis=2))
        assert np.array_equal(road[:, p], moved)
    return [
        start_stats(phase[0], (int(s[FK.ROW]), int(s[FK.COL])))
        for s, phase in zip(states, phases, strict=True)
    ]


def shares(values, size):
    return np.bincount(np.asarray(values, dtype=np.int64), minlength=size) / len(values)


def differences(ref, mine, sigmas=4.5):
    """The statistics whose shares differ by more than ``sigmas`` standard errors."""
    stats = {
        "cars per lane": ([c for x in ref for c in x[0]], [c for x in mine for c in x[0]]),
        "rightward lanes": ([r for x in ref for r in x[1]], [r for x in mine for r in x[1]]),
        "start column": ([x[2] for x in ref], [x[2] for x in mine]),
        "start row": ([x[3] for x in ref], [x[3] for x in mine]),
    }
    bad = []
    for name, (a, b) in stats.items():
        size = max(max(a), max(b)) + 1
        p, q = shares(a, size), shares(b, size)
        pooled = (p * len(a) + q * len(b)) / (len(a) + len(b))
        se = np.sqrt(pooled * (1 - pooled) * (1 / len(a) + 1 / len(b)))
        if (np.abs(p - q) > sigmas * se + 1e-12).any():
            bad.append(name)
    return bad


@pytest.mark.parametrize("exploring", [False, True], ids=["start", "exploring"])
@pytest.mark.parametrize("params", [{}, DENSE], ids=["default", "dense"])
def test_the_kernels_starts_are_distributed_like_the_envs(params, exploring):
    env = Frogger(**params)
    ref = env_starts(env, 2000, exploring)
    mine = kernel_starts(env.kernel(), 2000, exploring)
    assert differences(ref, mine) == []
    lo, hi = env.cars_per_lane
    assert {c for x in mine for c in x[0]} == set(range(lo, hi + 1))
    if not exploring:
        assert {x[3] for x in mine} == {START_ROW}
        assert {x[2] for x in mine} == set(range(COLS))


def test_the_start_comparison_detects_other_traffic():
    env = Frogger(**DENSE)
    ref = env_starts(env, 1000, False)
    assert "cars per lane" in differences(
        ref, kernel_starts(with_cars(env.kernel(), 2, 2), 1000, False)
    )


# -- the scripted policy wins as often from the kernel's starts as from the Env's -------------
def env_wins(env, n, exploring):
    options = {"exploring_start": True} if exploring else None
    env.reset(seed=70_000)
    wins = 0
    for _ in range(n):
        obs, _ = env.reset(options=options)
        while True:
            obs, _, terminated, truncated, info = env.step(key_cell_action(obs))
            if terminated or truncated:
                wins += info["success"]
                break
    return wins / n


def kernel_wins(kernel, n, exploring):
    seed_kernel(11)
    wins = 0
    for _ in range(n):
        s = kernel.new_state()
        kernel.reset(s, exploring)
        while s[STATUS] == RUNNING:
            kernel.step(s, key_cell_action(kernel.observation(s, N_FEATURES)))
        wins += int(s[SUCCESS])
    return wins / n


def same_rate(p, q, n, sigmas=4.0):
    pooled = (p + q) / 2
    return abs(p - q) <= sigmas * np.sqrt(2 * pooled * (1 - pooled) / n) + 1e-12


@pytest.mark.parametrize("exploring", [False, True], ids=["start", "exploring"])
@pytest.mark.parametrize("cars", [(2, 2), (1, 3)])
def test_the_key_cell_policy_wins_as_often_in_the_kernel(cars, exploring):
    env, n = Frogger(cars_per_lane=cars), 600
    ref, mine = env_wins(env, n, exploring), kernel_wins(env.kernel(), n, exploring)
    assert same_rate(ref, mine, n), (ref, mine)
    assert mine > (0.99 if cars == (2, 2) and not exploring else 0.9)


def test_the_win_rate_comparison_detects_denser_traffic():
    env, n = Frogger(cars_per_lane=(1, 3)), 600
    ref, mine = env_wins(env, n, False), kernel_wins(with_cars(env.kernel(), 3, 3), n, False)
    assert not same_rate(ref, mine, n), (ref, mine)


# -- determinism and partial observation ------------------------------------------------------
def random_states(kernel, n, seed):
    """``n`` live states along random games of the kernel (ordinary and exploring starts)."""
    seed_kernel(seed)
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        s = kernel.new_state()
        kernel.reset(s, len(out) % 2 == 1)
        for _ in range(int(rng.integers(6))):
            kernel.step(s, int(rng.integers(5)))
        if s[STATUS] == RUNNING:
            out.append(s)
    return out


def play(kernel, s, actions, reseed):
    """Play ``actions`` from a copy of ``s``, reseeding numba's generator before every step."""
    s = s.copy()
    rewards = []
    for i, a in enumerate(actions):
        seed_kernel(reseed + i)
        rewards.append(kernel.step(s, int(a)))
        if s[STATUS] != RUNNING:
            break
    return rewards, s


def test_stepping_is_deterministic_given_the_state():
    kernel = Frogger(**DENSE).kernel()
    rng = np.random.default_rng(3)
    differ = 0
    for s in random_states(kernel, 200, seed=5):
        actions = rng.integers(5, size=60)
        (r1, s1), (r2, s2) = play(kernel, s, actions, 0), play(kernel, s, actions, 999)
        assert r1 == r2 and np.array_equal(s1, s2)
        assert np.array_equal(s1[FK.SCREENS :], s[FK.SCREENS :])  # a step never repaints
        r3, s3 = play(kernel, late(s), actions, 0)
        differ += r3 != r1 or not np.array_equal(s3[: FK.SCREENS], s1[: FK.SCREENS])
    assert differ > 50  # the comparison sees a wrong state


def test_observing_a_subset_gives_the_same_entries_of_the_whole_observation():
    kernel = Frogger(**DENSE).kernel()
    rng = np.random.default_rng(4)
    states = random_states(kernel, 300, seed=6)
    for s in states:
        whole = kernel.observation(s, N_FEATURES)
        frog = (int(s[FK.ROW]), int(s[FK.COL]))
        assert np.array_equal(whole, observe(screens(s)[s[FK.T] % PERIOD], frog))
        for feats in (KEY, rng.integers(N_FEATURES, size=int(rng.integers(1, 20)))):
            feats = np.ascontiguousarray(feats, dtype=np.int64)
            out = np.full(feats.size + 3, -7, dtype=np.int64)
            kernel.observe(s, feats, out)
            assert np.array_equal(out[: feats.size], whole[feats])
            assert (out[feats.size :] == -7).all()  # writes only what it was asked for
    key = [kernel.observation(s, N_FEATURES)[KEY] for s in states]
    key_late = [kernel.observation(late(s), N_FEATURES)[KEY] for s in states]
    assert sum(not np.array_equal(a, b) for a, b in zip(key, key_late, strict=True)) > 30


def test_one_compiled_function_serves_every_setting():
    a, b = Frogger().kernel(), Frogger(**DENSE).kernel()
    assert (a.reset, a.step, a.observe) == (b.reset, b.step, b.observe)
    for fn in (a.reset, a.step, a.observe):
        assert len(fn.signatures) == 1
    assert (a.state[FK.MAX_STEPS], a.state[FK.LO], a.state[FK.HI]) == (200, 2, 2)
    assert (b.state[FK.MAX_STEPS], b.state[FK.LO], b.state[FK.HI]) == (50, 1, 3)
