"""Random-policy rollouts of 1 000 agent steps (10 s at 100 Hz) in every environment × action
mode (issue 33's acceptance), resetting on termination or truncation: every observation in the
space, every reward finite, and the episodes really end (a random policy crashes or leaves)."""

from __future__ import annotations

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

import coaxbatch  # noqa: E402,F401  (registers the environments)
from coaxbatch.gym_env import ACTIONS, ENVS  # noqa: E402


@pytest.mark.slow
@pytest.mark.parametrize("action", ACTIONS)
@pytest.mark.parametrize("name", sorted(ENVS))
def test_a_random_policy_runs_1000_steps(name, action):
    env = gym.make(name, action=action)
    env.action_space.seed(7)
    obs, _ = env.reset(seed=7)
    ends = 0
    for _ in range(1000):
        obs, r, term, trunc, info = env.step(env.action_space.sample())
        assert env.observation_space.contains(obs) and np.isfinite(r)
        if term or trunc:
            ends += 1
            obs, _ = env.reset()
    if action == "rotor":  # random rotor commands do not fly: every episode ends early
        assert ends >= 2


@pytest.mark.slow
@pytest.mark.parametrize("action", ACTIONS)
@pytest.mark.parametrize("name", sorted(ENVS))
def test_a_random_policy_runs_the_vector_form_for_1000_steps(name, action):
    """The native vector form, 8 worlds × 125 agent steps = 1 000 env steps, autoreset on."""
    env = gym.make_vec(name, num_envs=8, vectorization_mode="vector_entry_point", action=action, max_steps=60)
    env.action_space.seed(7)
    obs, _ = env.reset(seed=7)
    ends = 0
    for _ in range(125):
        obs, r, term, trunc, _ = env.step(env.action_space.sample())
        assert env.observation_space.contains(obs) and np.isfinite(r).all()
        ends += int(term.sum() + trunc.sum())
    assert ends >= 8  # max_steps 60: every world ended (and was reset) at least once
