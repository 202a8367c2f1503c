"""`coaxpilot/Hover-v0` (coaxbatch.gym_env): a Gymnasium environment on the scalar core."""

from __future__ import annotations

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")
from gymnasium.utils.env_checker import check_env  # noqa: E402

import coaxbatch  # noqa: E402,F401  (registers the environment)
from coaxbatch.gym_env import HoverEnv  # noqa: E402


@pytest.mark.parametrize("mode", ["rotor", "position"])
def test_the_environment_passes_gymnasiums_checker(mode):
    env = gym.make("coaxpilot/Hover-v0", action_mode=mode, max_steps=50)
    check_env(env.unwrapped, skip_render_check=True)


def test_a_seed_replays_the_episode_and_another_seed_does_not():
    def run(seed: int) -> np.ndarray:
        env = HoverEnv("rotor", max_steps=30)
        obs, _ = env.reset(seed=seed)
        out = [obs]
        for _ in range(30):
            obs, *_ = env.step(np.array([0.1, 0.1, 0.0, 0.0]))
            out.append(obs)
        return np.array(out)
    assert np.array_equal(run(3), run(3))
    assert not np.array_equal(run(3), run(4))


def test_the_position_mode_holds_the_hover_point_and_the_rotor_mode_at_zero_falls():
    env = HoverEnv("position", max_steps=300)
    obs, _ = env.reset(seed=1)
    for _ in range(300):
        obs, r, term, trunc, _ = env.step(np.zeros(3))
        assert not term
    assert trunc and np.linalg.norm(obs[0:3]) < 0.3  # within 30 cm after 3 s, gusts on
    env = HoverEnv("rotor", max_steps=300)
    env.reset(seed=1)
    term = False
    for _ in range(300):
        _, _, term, _, _ = env.step(np.array([-1.0, -1.0, 0.0, 0.0]))  # rotors at idle
        if term:
            break
    assert term
    with pytest.raises(ValueError, match="action_mode"):
        HoverEnv("attitude")
    with pytest.raises(ValueError, match="non-finite action"):
        env.step(np.array([np.nan, 0.0, 0.0, 0.0]))
