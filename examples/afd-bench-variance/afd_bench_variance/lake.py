"""Teachers for Gymnasium's FrozenLake, which afd_bench plays as ``gym:FrozenLake-v1``.

afd_bench reads any Gymnasium env with a discrete observation as a domain, but such an env
brings no teachers, so it could only learn from a demonstrations file.  This plugin adds two
to every ``gym:FrozenLake*`` domain through the ``afd_register_teachers`` hook, and afd_bench
then records their demonstrations like a built-in domain's (``compare --domain
gym:FrozenLake-v1`` with no ``--demos``).

Both teachers plan with the lake's own transition model (``env.unwrapped.P``): value
iteration with discount 0.99 gives, in each cell, the move most likely to reach the goal
soon -- on the non-slippery lake (``is_slippery=False``) a shortest way, on the slippery one
the moves that keep away from the holes; ties go to the lowest action.  ``skater`` always
plays its plan; ``stumbler`` plays a uniformly random move a tenth of the time.  Their
random draws come from the generator afd_bench gives each game, so a recording is a
function of the run's seed.

A lake whose observation is not the plain cell index (one feature with one value per cell)
gets no teachers from here.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from afd_bench.domains.base import Domain, Teacher, TeacherAgent

GAMMA = 0.99


def lake_model(env: Domain):
    """The wrapped lake's ``P`` when ``env`` observes the cell index (else None)."""
    inner = getattr(getattr(env, "env", None), "unwrapped", None)
    model = getattr(inner, "P", None)
    if not isinstance(model, dict) or tuple(env.cardinalities) != (len(model),):
        return None
    return model


@functools.lru_cache(maxsize=16)
def _plan(transitions: tuple) -> tuple[int, ...]:
    """Value iteration on ``transitions[s][a] = ((p, next, reward, done), ...)``."""
    n_states, n_actions = len(transitions), len(transitions[0])
    going = np.zeros((n_states, n_actions, n_states))  # chance of going on into each cell
    reward = np.zeros((n_states, n_actions))  # expected reward of each move
    for s, moves in enumerate(transitions):
        for a, outcomes in enumerate(moves):
            for p, s2, r, done in outcomes:
                reward[s, a] += p * r
                if not done:
                    going[s, a, s2] += p
    value = np.zeros(n_states)
    for _ in range(100_000):
        q = reward + GAMMA * going @ value
        new = q.max(axis=1)
        if np.max(np.abs(new - value)) < 1e-12:
            break
        value = new
    return tuple(int(a) for a in np.argmax(q, axis=1))


def plan(env: Domain) -> tuple[int, ...]:
    """The planned move in each cell of ``env``'s lake (see the module docstring)."""
    model = lake_model(env)
    if model is None:
        raise ValueError(f"{env.spec_name()} does not observe a FrozenLake's cell index")
    transitions = tuple(
        tuple(tuple(tuple(o) for o in model[s][a]) for a in sorted(model[s]))
        for s in range(len(model))
    )
    return _plan(transitions)


class _SkaterAgent(TeacherAgent):
    def __init__(self, moves: tuple[int, ...], slip: float, rng: np.random.Generator):
        self.moves, self.slip, self.rng = moves, slip, rng

    def act(self, obs: np.ndarray) -> int:
        if self.slip > 0.0 and self.rng.random() < self.slip:
            return int(self.rng.integers(4))
        return self.moves[int(obs[0])]


@dataclass(frozen=True)
class LakeTeacher(Teacher):
    """Plays the lake's planned moves; ``params["slip"]``: share of random moves."""

    def start(self, env: Domain, rng: np.random.Generator) -> TeacherAgent:
        return _SkaterAgent(plan(env), float(self.params.get("slip", 0.0)), rng)


def lake_teachers(env: Domain) -> list[Teacher]:
    """``skater`` and ``stumbler`` for a lake observed by its cell index (else none)."""
    if lake_model(env) is None:
        return []
    return [
        LakeTeacher("skater", skill="expert", style="plays the planned move", params={}),
        LakeTeacher(
            "stumbler",
            skill="good",
            style="plays the planned move, a random one a tenth of the time",
            params={"slip": 0.1},
        ),
    ]
