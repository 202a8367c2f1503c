"""The native vector form of Hover-v0 (coaxbatch.gym_vec, docs/gym.md#vector) and the splice it
autoresets with (coaxbatch.splice): world k with seed s is the scalar HoverEnv with seed s, step
for step, until the batch terminates it; the next step is its next episode's first observation
(reward 0), and from then on world k is the scalar env's second episode."""

from __future__ import annotations

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

import coaxbatch  # noqa: E402,F401  (registers the environments)
from coaxbatch import BatchPlant  # noqa: E402
from coaxbatch.flight import world_configs  # noqa: E402
from coaxbatch.gym_env import HoverEnv, TrackEnv, WaypointsEnv  # noqa: E402
from coaxbatch.gym_vec import HoverVecEnv, TrackVecEnv, WaypointsVecEnv  # noqa: E402
from coaxbatch.splice import splice  # noqa: E402
from vehicle_sim.simulator import Simulator  # noqa: E402


def test_a_spliced_world_flies_as_its_scalar_simulator_and_the_others_fly_on():
    """World 2 replaced after 0.6 s (its gust block of 1 024 steps part drawn); 0.6 s on, past
    the next block, every state equal."""
    cfgs = world_configs(5)
    plant = BatchPlant(cfgs[:4])
    rng = np.random.default_rng(1)
    w, d = rng.uniform(380.0, 420.0, (2, 4)), rng.uniform(-0.05, 0.05, (2, 4))
    ref0 = Simulator(cfgs[0])
    for _ in range(600):
        plant.step(w[0], w[1], d[0], d[1])
        ref0.step_physical(*(float(v) for v in (*w[:, 0], *d[:, 0])))
    splice(plant, 2, cfgs[4])
    new = Simulator(cfgs[4])
    for i in range(600):
        plant.step(w[0], w[1], d[0], d[1])
        new.step_physical(*(float(v) for v in (*w[:, 2], *d[:, 2])))
        ref0.step_physical(*(float(v) for v in (*w[:, 0], *d[:, 0])))
        assert np.array_equal(plant.x[:, 2], np.array(new.s)), i
        assert np.array_equal(plant.x[:, 0], np.array(ref0.s)), i
    assert plant.k0 is not None and plant.k0.tolist() == [0, 0, 600, 0]


def _actions(rng: np.random.Generator, n: int) -> np.ndarray:
    a = rng.uniform(-0.2, 0.6, (n, 4))  # not enough to hover: every world falls within seconds
    a[:, 2:] *= 0.1
    return a


@pytest.mark.parametrize("action", ["rotor", "position", "attitude"])
def test_the_vector_env_is_the_scalar_env_world_by_world_with_next_step_autoreset(action):
    """The first episodes equal bit for bit; the second (the world and, for the controlled
    modes, its FTDO restarted inside the running batch) equal to 1e-9 (rotor: bit for bit)."""
    n = 3
    kw = {} if action == "rotor" else {"max_steps": 40}  # the FTDO does not crash: truncated
    env = gym.make_vec("coaxpilot/Hover-v0", num_envs=n, vectorization_mode="vector_entry_point",
                       action=action, **kw)
    assert isinstance(env, HoverVecEnv)
    obs, _ = env.reset(seed=10)
    singles = [HoverEnv(action, **kw) for _ in range(n)]
    assert np.array_equal(obs, np.array([s.reset(seed=10 + k)[0] for k, s in enumerate(singles)]))
    rng = np.random.default_rng(0)
    phase = [0] * n  # 0: first episode, 1: ended (await the autoreset), 2: second episode
    steps = 0
    while min(phase) < 2 or steps < 120:
        a = _actions(rng, n) if action == "rotor" else rng.uniform(-0.3, 0.3, (n, env.single_action_space.shape[0]))
        obs, r, term, trunc, _ = env.step(a)
        assert env.observation_space.contains(obs)
        steps += 1
        for k, s in enumerate(singles):
            if phase[k] == 1:  # the step after the end: the new episode's first observation
                o, _ = s.reset()
                assert np.array_equal(obs[k], o) and r[k] == 0.0 and not term[k] and not trunc[k]
                phase[k] = 2
                continue
            o, rs, ts, us, _ = s.step(a[k])
            assert term[k] == ts, (steps, k)  # the same touch of the ground ends both (ground contact)
            if term[k]:
                assert phase[k] == 0 and action == "rotor"
                assert np.array_equal(obs[k], o) and r[k] == rs, (steps, k)
                phase[k] = 1
                continue
            if phase[k] == 0 or action == "rotor":
                assert np.array_equal(obs[k], o) and r[k] == rs, (steps, k)
            else:
                assert np.allclose(obs[k], o, rtol=1e-9, atol=1e-9) and r[k] == pytest.approx(rs, rel=1e-9)
            assert trunc[k] == us
            if trunc[k]:
                phase[k] = 1
        assert steps < 1000
    assert phase == [2, 2, 2]


def test_the_vector_env_refuses_what_it_does_not_fly():
    with pytest.raises(ValueError, match="action must be one of"):
        HoverVecEnv(2, action="thrust")
    env = HoverVecEnv(2)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros((2, 4)))
    env.reset(seed=0)
    with pytest.raises(ValueError, match="finite values"):
        env.step(np.full((2, 4), np.nan))
    with pytest.raises(ValueError, match="finite values"):
        env.step(np.zeros((3, 4)))


@pytest.mark.parametrize("action", ["rotor", "position"])
def test_the_vector_track_env_and_its_ftdo_baselines_are_the_scalar_track_env(action):
    """2N worlds: the agents' and the FTDO baselines'; world k's observation, reward, tracking
    and FTDO errors are the scalar TrackEnv's of seed s + k (first episode bit for bit, then
    after the autoreset at the time limit within 1e-9)."""
    n, steps = 2, 30
    env = gym.make_vec("coaxpilot/Track-v0", num_envs=n, vectorization_mode="vector_entry_point",
                       action=action, max_steps=steps)
    assert isinstance(env, TrackVecEnv) and env.unwrapped.plant is None
    obs, info = env.reset(seed=3)
    singles = [TrackEnv(action, max_steps=steps) for _ in range(n)]
    assert np.array_equal(obs, np.array([s.reset(seed=3 + k)[0] for k, s in enumerate(singles)]))
    assert info["ftdo_error"].tolist() == [0.0, 0.0]
    rng = np.random.default_rng(2)
    for i in range(2 * steps + 1):
        a = rng.uniform(-0.2, 0.2, (n, env.single_action_space.shape[0]))
        if action == "rotor":
            a[:, :2] += 0.35  # about hover
        obs, r, term, trunc, info = env.step(a)
        for k, s in enumerate(singles):
            if i == steps:  # the autoreset step
                o, _ = s.reset()
                assert np.array_equal(obs[k], o) and r[k] == 0.0
                continue
            o, rs, ts, us, si = s.step(a[k])
            assert not ts and trunc[k] == us
            exact = i < steps
            for got, want in ((obs[k], o), (r[k], rs), (info["ftdo_error"][k], si["ftdo_error"]),
                              (info["tracking_error"][k], si["tracking_error"])):
                assert np.array_equal(got, want) if exact else np.allclose(got, want, rtol=1e-9, atol=1e-9), (i, k)


def test_the_vector_waypoints_env_is_the_scalar_waypoints_env():
    """Position actions about zero: the FTDO flies to the waypoints; world k's observations,
    rewards (bonuses included) and waypoint index are the scalar env's of seed s + k."""
    n = 2
    env = gym.make_vec("coaxpilot/Waypoints-v0", num_envs=n, vectorization_mode="vector_entry_point",
                       action="position")
    assert isinstance(env, WaypointsVecEnv)
    obs, _ = env.reset(seed=0)
    singles = [WaypointsEnv("position") for _ in range(n)]
    assert np.array_equal(obs, np.array([s.reset(seed=k)[0] for k, s in enumerate(singles)]))
    rng = np.random.default_rng(4)
    bonuses = 0
    for i in range(250):
        a = rng.uniform(-0.05, 0.05, (n, 3))
        obs, r, term, trunc, info = env.step(a)
        for k, s in enumerate(singles):
            o, rs, ts, us, si = s.step(a[k])
            assert np.array_equal(obs[k], o) and r[k] == rs and term[k] == ts, (i, k)
            assert info["waypoint"][k] == si["waypoint"] and info["bonus"][k] == si.get("bonus", 0.0)
            bonuses += int("bonus" in si)
    assert bonuses >= 1  # a waypoint reached (and the target moved on) inside the compared flight
