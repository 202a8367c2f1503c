"""The Gymnasium environments (coaxbatch.gym_env, docs/gym.md): Gymnasium's checker for every
env × action mode, determinism, what each action mode flies, the FTDO baseline of Track-v0."""

from __future__ import annotations

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")
from gymnasium.utils.env_checker import check_env  # noqa: E402

import coaxbatch  # noqa: E402,F401  (registers the environments)
from coaxbatch.gym_env import ACTIONS, ENVS, HoverEnv, TrackEnv, WaypointsEnv  # noqa: E402


@pytest.mark.parametrize("action", ACTIONS)
@pytest.mark.parametrize("name", sorted(ENVS))
def test_every_environment_and_action_mode_passes_gymnasiums_checker(name, action):
    env = gym.make(name, action=action, max_steps=50)
    check_env(env.unwrapped, skip_render_check=True)


def test_a_seed_replays_the_episode_and_another_seed_does_not():
    def run(seed: int) -> np.ndarray:
        env = HoverEnv("attitude", max_steps=30)
        obs, _ = env.reset(seed=seed)
        out = [obs]
        for _ in range(30):
            obs, *_ = env.step(np.array([0.05, 0.1, 0.0, 0.0]))
            out.append(obs)
        return np.array(out)
    assert np.array_equal(run(3), run(3))
    assert not np.array_equal(run(3), run(4))


def test_the_attitude_mode_flies_the_commanded_roll_and_the_rotor_mode_at_idle_crashes():
    env = HoverEnv("attitude", max_steps=200)
    env.reset(seed=2)
    for _ in range(100):  # 1 s level at T = m g
        obs, _, term, _, _ = env.step(np.zeros(4))
        assert not term
    assert abs(obs[6]) < 0.05 and abs(obs[7]) < 0.05 and abs(obs[5]) < 0.5  # level, no big climb or fall
    for _ in range(50):  # φd = 0.5·ATT_MAX = 0.3 rad for 0.5 s
        obs, _, term, _, _ = env.step(np.array([0.0, 0.5, 0.0, 0.0]))
    assert abs(obs[6] - 0.3) < 0.05 and abs(obs[7]) < 0.05
    env = HoverEnv("rotor", max_steps=500)
    env.reset(seed=1)
    for _ in range(500):
        _, _, term, trunc, info = env.step(np.array([-1.0, -1.0, 0.0, 0.0]))  # rotors at idle
        if term:
            break
    assert term and not trunc and info["crash"].startswith("impact")  # from 5 m


def test_track_in_position_mode_at_zero_offset_is_the_ftdo_baseline_itself():
    """Zero residual: the agent's world is flown by the same FTDO as the baseline world, so the
    two tracking errors are the same floats; a nonzero residual is not."""
    env = TrackEnv("position", max_steps=150)
    _, info = env.reset(seed=5)
    assert info["ftdo_error"] == 0.0
    for _ in range(150):
        _, r, term, trunc, info = env.step(np.zeros(3))
        assert not term and info["tracking_error"] == info["ftdo_error"] and r == -info["error"]
    assert trunc and 0.0 < info["ftdo_error"] < 1.0  # 1.5 s into the helix started at full speed
    env = TrackEnv("position", max_steps=150)
    env.reset(seed=5)
    for _ in range(150):  # a residual of +0.6 m in x: the FTDO flies ξd + (0.6, 0, 0)
        obs, _, _, _, info = env.step(np.array([0.3, 0.0, 0.0]))
    assert info["tracking_error"] != info["ftdo_error"] and obs[0] > 0.3


def test_waypoints_are_reached_in_turn_with_a_bonus():
    env = WaypointsEnv("position")
    env.reset(seed=0)
    reached, total = [], 0.0
    for _ in range(env.max_steps):
        _, r, term, trunc, info = env.step(np.zeros(3))
        if "bonus" in info:
            reached.append(info["waypoint"])
            total += info["bonus"]
        if term or trunc:
            break
    assert reached == [0, 1, 2, 3] and term and not trunc and total == 4 * WaypointsEnv.BONUS
    assert info["crash"] == "" and not info["out_of_dome"]


def test_bad_arguments_and_actions_are_refused():
    with pytest.raises(ValueError, match="action must be one of"):
        HoverEnv("thrust")
    with pytest.raises(ValueError, match="agent_hz must divide"):
        HoverEnv("rotor", agent_hz=300.0)
    env = HoverEnv("rotor", agent_hz=50.0)
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.zeros(4))
    assert info["t"] == pytest.approx(0.02)
    with pytest.raises(ValueError, match="finite values"):
        env.step(np.array([np.nan, 0.0, 0.0, 0.0]))
    with pytest.raises(ValueError, match="finite values"):
        env.step(np.zeros(3))
    with pytest.raises(RuntimeError, match="reset"):
        HoverEnv("rotor").step(np.zeros(4))
