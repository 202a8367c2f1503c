"""Actuators: lags (time constants), rate and tilt limits, rotor limits, disarm, normalization."""

from __future__ import annotations

import math

import numpy as np
import pytest

from simlink.channels import denormalize_command, normalize_command
from vehicle_sim.actuators import Actuators
from vehicle_sim.rotor import hover_speeds
from vehicle_sim.simulator import Simulator
from vehicle_sim.vehicle import load_vehicle

VC = load_vehicle()
LIM = VC.actuators


def _fit_tau(t: np.ndarray, y: np.ndarray, y0: float, yc: float) -> float:
    """Least-squares τ of y = yc + (y0 − yc) e^{−t/τ} from the log of the normalized error."""
    e = (y - yc) / (y0 - yc)
    mask = e > 0.02  # stay clear of the noise floor near the target
    slope = np.polyfit(t[mask], np.log(e[mask]), 1)[0]
    return -1.0 / slope


def _flight(cmds: list[tuple[float, float, float, float]], n: int, armed: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Fly n steps per command in the air (ground off); log time and (Ω1, Ω2, δcx, δcy)."""
    sim = Simulator({"ground": False, "initial": {"pos": [0, 0, 100], "rotor_speeds": "hover"}})
    ts, ys = [0.0], [sim.rotor_speeds + sim.swashplate]
    for c in cmds:
        for _ in range(n):
            sim.step_physical(*c, armed)
            ts.append(sim.t)
            ys.append(sim.rotor_speeds + sim.swashplate)
    return np.array(ts), np.array(ys)


def test_motor_lag_time_constant() -> None:
    w1, w2 = hover_speeds(VC)
    t, y = _flight([(w1 + 40.0, w2 - 30.0, 0.0, 0.0)], 300)
    for i, (y0, yc) in enumerate(((w1, w1 + 40.0), (w2, w2 - 30.0))):
        tau = _fit_tau(t, y[:, i], y0, yc)
        assert tau == pytest.approx(LIM.motor_tau, rel=0.02)
    # 63.2 % point as the textbook reading of a time constant (1 ms resolution)
    k = int(np.argmax((y[:, 0] - w1) / 40.0 >= 1.0 - math.exp(-1.0)))
    assert t[k] == pytest.approx(LIM.motor_tau, abs=1.5e-3)


def test_servo_lag_time_constant_small_step() -> None:
    """A step below the rate-limit band (|Δδ| < δ̇max·τs) is a pure first-order lag."""
    w1, w2 = hover_speeds(VC)
    step = 0.5 * LIM.servo_rate_max * LIM.servo_tau
    t, y = _flight([(w1, w2, step, -step)], 200)
    assert _fit_tau(t, y[:, 2], 0.0, step) == pytest.approx(LIM.servo_tau, rel=0.02)
    assert _fit_tau(t, y[:, 3], 0.0, -step) == pytest.approx(LIM.servo_tau, rel=0.02)
    assert np.max(np.abs(np.diff(y[:, 2]) / np.diff(t))) <= LIM.servo_rate_max * (1 + 1e-9)


def test_servo_rate_and_tilt_limits() -> None:
    w1, w2 = hover_speeds(VC)
    t, y = _flight([(w1, w2, 1.0, -1.0)], 400)  # command far beyond δmax
    rate = np.diff(y[:, 2]) / np.diff(t)
    assert rate[:20] == pytest.approx(np.full(20, LIM.servo_rate_max), rel=1e-9)  # rate-limited start
    assert np.max(np.abs(rate)) <= LIM.servo_rate_max * (1 + 1e-9)
    assert np.max(np.abs(y[:, 2:])) <= LIM.delta_max
    assert y[-1, 2] == pytest.approx(LIM.delta_max, abs=1e-6)
    assert y[-1, 3] == pytest.approx(-LIM.delta_max, abs=1e-6)


def test_servo_exact_solution_matches_fine_integration() -> None:
    """The closed-form rate-limit + lag solution against a 1 µs Euler integration of the ODE."""
    act = Actuators(LIM, 1e-3, (0.0, 0.0, 0.0, 0.0))
    fine_dx, dc, r, tau = 0.0, 0.2, LIM.servo_rate_max, LIM.servo_tau
    for _ in range(80):
        act.command(100.0, 100.0, dc, 0.0, True)
        act.advance()
        for _ in range(1000):
            fine_dx += 1e-6 * min(r, max(-r, (dc - fine_dx) / tau))
        assert act.dx == pytest.approx(fine_dx, abs=1e-6)


def test_rotor_speed_limits_and_disarm() -> None:
    t, y = _flight([(1000.0, 1000.0, 0.0, 0.0)], 600)
    assert np.max(y[:, :2]) <= LIM.omega_max
    assert y[-1, 0] == pytest.approx(LIM.omega_max, rel=1e-4)
    t, y = _flight([(0.0, 0.0, 0.0, 0.0)], 600)  # armed: idle at Ω_min
    assert y[-1, 0] == pytest.approx(LIM.omega_min, rel=1e-4)
    assert np.min(y[:, :2]) >= LIM.omega_min
    t, y = _flight([(300.0, 300.0, 0.2, 0.2)], 600, armed=False)  # disarmed: spin down to 0, centred
    assert y[-1, 0] < 1e-3 * LIM.omega_min and y[-1, 1] < 1e-3 * LIM.omega_min
    assert np.max(np.abs(y[:, 2:])) == 0.0


def test_normalized_commands_round_trip_and_clamp() -> None:
    phys = (170.0, 255.0, 0.13, -0.26)
    u = normalize_command(LIM, *phys)
    assert u == pytest.approx((170.0 / LIM.omega_max, 255.0 / LIM.omega_max, 0.13 / LIM.delta_max, -1.0))
    assert denormalize_command(LIM, *u) == pytest.approx(phys)
    assert denormalize_command(LIM, 1.7, -0.2, 3.0, -3.0) == (LIM.omega_max, 0.0, LIM.delta_max, -LIM.delta_max)


def test_step_normalized_equals_step_physical() -> None:
    w1, w2 = hover_speeds(VC)
    cfg = {"initial": {"pos": [0, 0, 1]}}
    a, b = Simulator(cfg), Simulator(cfg)
    cmd = (w1 * 1.01, w2 * 0.99, 0.05, -0.02)
    u = normalize_command(LIM, *cmd)
    for _ in range(200):
        a.step_physical(*cmd, True)
        b.step_normalized(*u, True)
    assert a.pos == pytest.approx(b.pos, abs=1e-12)
    assert a.rotor_speeds == pytest.approx(b.rotor_speeds, abs=1e-9)


def test_non_finite_command_rejected() -> None:
    sim = Simulator()
    with pytest.raises(ValueError, match="non-finite"):
        sim.step_physical(float("nan"), 0.0, 0.0, 0.0, True)
