"""Sensors: noise variances, update rate, delay, IMU specific force / bias, seed determinism."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vehicle_sim.rotor import hover_speeds
from vehicle_sim.sensors import PAPER_C
from vehicle_sim.simulator import Simulator
from vehicle_sim.vehicle import load_vehicle

VC = load_vehicle()
W1, W2 = hover_speeds(VC)
AIR = {"pos": [0.5, -0.5, 2.0], "euler": [0.0, 0.0, 3.1]}  # yaw near +π: tests the wrap of noisy ψ


def _hover_log(cfg: dict, n: int) -> tuple[Simulator, list]:
    sim = Simulator(cfg)
    out = []
    for _ in range(n):
        m = sim.step_physical(W1, W2, 0.0, 0.0, True)
        out.append((m, sim.t, sim.pos, sim.vel, sim.euler, sim.rates))
    return sim, out


def test_paper_case_c_noise_variances_within_5_percent() -> None:
    n = 20_000
    _, log = _hover_log({"initial": AIR, "sensors": {"state": {"noise": "paper_c"}}}, n)
    err = {k: np.empty((n, 3)) for k in ("pos", "vel", "euler", "rates")}
    for i, (m, _t, pos, vel, eul, rat) in enumerate(log):
        err["pos"][i] = np.subtract(m.pos, pos)
        err["vel"][i] = np.subtract(m.vel, vel)
        err["euler"][i] = [math.remainder(a - b, 2 * math.pi) for a, b in zip(m.euler, eul, strict=True)]
        err["rates"][i] = np.subtract(m.rates, rat)
    sig = {"pos": PAPER_C.noise_pos, "vel": PAPER_C.noise_vel, "euler": PAPER_C.noise_euler, "rates": PAPER_C.noise_rates}
    for k, e in err.items():
        var = np.var(e, axis=0)
        assert var == pytest.approx(np.square(sig[k]), rel=0.05), k
        assert np.abs(np.mean(e, axis=0)).max() < 4 * max(sig[k]) / math.sqrt(n)
        # white: no lag-1 correlation
        assert abs(np.corrcoef(e[:-1, 0], e[1:, 0])[0, 1]) < 0.03
    assert all(-math.pi <= m.euler[2] < math.pi for m, *_ in log)


def test_custom_per_channel_noise() -> None:
    n = 20_000
    cfg = {"initial": AIR, "sensors": {"state": {"noise": {"pos": [0.0, 0.2, 0.05], "rates": 0.003}}}}
    _, log = _hover_log(cfg, n)
    e = np.array([np.subtract(m.pos, p) for m, _t, p, *_ in log])
    assert np.all(e[:, 0] == 0.0)
    assert np.var(e[:, 1:], axis=0) == pytest.approx([0.04, 0.0025], rel=0.05)
    assert all(m.vel == v for m, _t, _p, v, *_ in log)  # unset channel: exact
    r = np.array([np.subtract(m.rates, rt) for m, *_x, rt in log])
    assert np.var(r, axis=0) == pytest.approx([0.003 ** 2] * 3, rel=0.05)


def test_update_rate_and_delay() -> None:
    cfg = {"initial": AIR, "sensors": {"state": {"rate_hz": 100, "delay": 0.02}},
           "disturbances": [{"type": "force_step", "value": [0.1, 0, 0]}]}  # so the state changes
    sim, log = _hover_log(cfg, 300)
    stamps = [m.t for m, *_ in log]
    assert set(np.round(np.diff(sorted(set(stamps))), 9)) == {0.01}  # a new sample every 10 ms
    truth = {round(t, 9): pos for _m, t, pos, *_ in log}
    for m, t, *_ in log[40:]:
        assert t - m.t == pytest.approx(0.02, abs=0.01 + 1e-9)  # 20 ms delay + up to one period
        assert m.pos == truth[round(m.t, 9)]  # the delayed sample is the true state at its stamp
    m, t, *_ = log[-1]
    assert t == pytest.approx(0.3) and m.t == pytest.approx(0.28)


def test_imu_specific_force_hover_free_fall_bias_noise() -> None:
    sim, _ = _hover_log({"initial": AIR}, 10)
    assert sim.imu.accel == pytest.approx((0.0, 0.0, VC.body.g), abs=1e-12)  # hover: T/m = g up
    assert sim.imu.gyro == pytest.approx((0.0, 0.0, 0.0), abs=1e-12)
    sim = Simulator({"initial": AIR, "ground": False})
    for _ in range(800):
        sim.step_physical(0.0, 0.0, 0.0, 0.0, armed=False)
    assert sim.imu.accel == pytest.approx((0.0, 0.0, 0.0), abs=1e-5)  # rotors stopped: free fall reads 0
    n = 20_000
    cfg = {"initial": AIR, "sensors": {"imu": {"accel_noise": 0.05, "gyro_noise": 0.002,
                                              "accel_bias": [0.1, -0.2, 0.3], "gyro_bias": [0.01, 0.0, -0.01]}}}
    sim = Simulator(cfg)
    a, g = np.empty((n, 3)), np.empty((n, 3))
    for i in range(n):
        sim.step_physical(W1, W2, 0.0, 0.0, True)
        a[i], g[i] = sim.imu.accel, sim.imu.gyro
    assert np.mean(a, axis=0) == pytest.approx([0.1, -0.2, 0.3 + VC.body.g], abs=4 * 0.05 / math.sqrt(n))
    assert np.mean(g, axis=0) == pytest.approx([0.01, 0.0, -0.01], abs=4 * 0.002 / math.sqrt(n))
    assert np.var(a, axis=0) == pytest.approx([0.05 ** 2] * 3, rel=0.05)
    assert np.var(g, axis=0) == pytest.approx([0.002 ** 2] * 3, rel=0.05)


def test_imu_tilted_hover_reads_thrust_direction() -> None:
    sim = Simulator({"ground": False, "initial": {"pos": [0, 0, 5], "euler": [0.3, 0.2, 1.0]}})
    sim.step_physical(W1, W2, 0.0, 0.0, True)
    # thrust is along body z whatever the attitude: f_b = (0, 0, Tz/m)
    assert sim.imu.accel == pytest.approx((0.0, 0.0, VC.body.g), abs=1e-9)


NOISY = {
    "initial": AIR,
    "sensors": {"state": {"noise": "paper_c"}, "imu": {"accel_noise": 0.1, "gyro_noise": 0.01, "gyro_bias_sigma": 0.01}},
    "disturbances": [{"type": "gust", "sigma": [1.0, 0.5, 0.2], "length_scale": 20, "airspeed": 5},
                     {"type": "paper_force", "onsets": [0.2, 0.3, 0.4]}],
}


def _trace(cfg: dict, n: int = 1000) -> list:
    sim = Simulator(cfg)
    out = []
    for k in range(n):
        m = sim.step_physical(W1 + 5 * math.sin(k / 50), W2, 0.01 * math.cos(k / 30), 0.0, True)
        out.append((m.pos, m.vel, m.euler, m.rates, sim.imu.accel, sim.imu.gyro, sim.pos, sim.quaternion, sim.rates))
    return out


def test_same_seed_is_bit_identical_and_reset_restarts() -> None:
    a = _trace({**NOISY, "seed": 42})
    b = _trace({**NOISY, "seed": 42})
    assert a == b  # exact float equality, every field, every step
    c = _trace({**NOISY, "seed": 43})
    assert a != c
    sim = Simulator({**NOISY, "seed": 42})
    for _ in range(10):
        sim.step_physical(W1, W2, 0.0, 0.0, True)
    sim.reset({**NOISY, "seed": 42})
    m = sim.step_physical(W1 + 5 * math.sin(0), W2, 0.01, 0.0, True)
    assert (m.pos, m.vel) == a[0][:2]


def test_adding_a_source_does_not_shift_another() -> None:
    base = {"initial": AIR, "seed": 5, "sensors": {"state": {"noise": {"pos": 0.1}}}}
    more = {"initial": AIR, "seed": 5, "sensors": {"state": {"noise": {"pos": 0.1, "vel": 0.1, "euler": 0.01}},
                                                      "imu": {"accel_noise": 0.1}}}
    _, la = _hover_log(base, 200)
    _, lb = _hover_log(more, 200)
    na = [np.subtract(m.pos, p) for m, _t, p, *_ in la]
    nb = [np.subtract(m.pos, p) for m, _t, p, *_ in lb]
    assert all(np.array_equal(x, y) for x, y in zip(na, nb, strict=True))
