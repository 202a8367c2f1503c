"""Failure injection in the simulator: each type's effect on the plant or the measurement,
scheduled (scenario) and at runtime (inject/clear), logged at the time injected, validated."""

from __future__ import annotations

import logging
import math
import statistics

import pytest

from vehicle_sim.rotor import hover_speeds
from vehicle_sim.sim_config import ConfigError, load_config
from vehicle_sim.simulator import Simulator

AIR = {"initial": {"pos": [0.0, 0.0, 5.0]}}


def _hover(sim: Simulator, seconds: float, dx: float = 0.0) -> None:
    w1, w2 = hover_speeds(sim.cfg.plant)
    for _ in range(int(round(seconds / sim.dt))):
        sim.step_physical(w1, w2, dx, 0.0, True)


def test_dropout_holds_the_sample_then_resumes():
    sim = Simulator({**AIR, "failures": [{"type": "meas_dropout", "t_start": 0.1, "t_end": 0.3}]})
    _hover(sim, 0.2)
    m = sim.measurement
    assert m.t == pytest.approx(0.1, abs=1.5e-3)
    _hover(sim, 0.2)
    assert sim.measurement.t == pytest.approx(sim.t)


def test_frozen_keeps_values_with_fresh_time_stamps():
    sim = Simulator({**AIR, "failures": [{"type": "meas_frozen", "t_start": 0.1}]})
    _hover(sim, 0.1, dx=0.05)  # a swashplate tilt: the vehicle moves
    a = sim.measurement
    _hover(sim, 0.2, dx=0.05)
    b = sim.measurement
    assert b.t == pytest.approx(sim.t) and b.t > a.t
    assert (b.pos, b.vel, b.euler, b.rates) == (a.pos, a.vel, a.euler, a.rates)
    assert sim.euler != a.euler  # the true state moved on


def test_bias_adds_exactly_and_noise_has_its_sigma():
    bias = [0.5, -0.25, 1.0]
    sim = Simulator({**AIR, "failures": [{"type": "meas_bias", "pos": bias}]})
    _hover(sim, 0.05)
    m = sim.measurement
    assert all(m.pos[i] == pytest.approx(sim.pos[i] + bias[i], abs=1e-12) for i in range(3))
    assert m.vel == pytest.approx(sim.vel, abs=1e-12)
    runs = []
    for _ in range(2):
        sim = Simulator({**AIR, "seed": 3, "failures": [{"type": "meas_noise", "vel": 0.2, "t_start": 0.0}]})
        err = []
        for _ in range(2000):
            _hover(sim, sim.dt)
            err.append(sim.measurement.vel[0] - sim.vel[0])
        runs.append(err)
    assert runs[0] == runs[1]  # seeded: the same flight twice
    assert statistics.pstdev(runs[0]) == pytest.approx(0.2, rel=0.1)


def test_rotor_efficiency_scales_that_rotors_thrust():
    e = 0.6
    sim = Simulator({**AIR, "failures": [{"type": "rotor_efficiency", "rotor": 2, "efficiency": e}]})
    _hover(sim, 0.01)
    rp = sim.rotor
    w1, w2 = sim.rotor_speeds
    # body z specific force = (κα Ω1² + e κβ Ω2²)/m with the swashplate centred (eqs. 2–3)
    expect = (rp.kappa_alpha * w1 * w1 + e * rp.kappa_beta * w2 * w2) / sim.mass
    assert sim.imu.accel[2] == pytest.approx(expect, rel=1e-9)
    sim.clear_failure()
    _hover(sim, 0.01)
    w1, w2 = sim.rotor_speeds
    assert sim.imu.accel[2] == pytest.approx((rp.kappa_alpha * w1 * w1 + rp.kappa_beta * w2 * w2) / sim.mass, rel=1e-9)


def test_servo_stuck_and_slow():
    sim = Simulator({**AIR, "failures": [{"type": "servo_stuck", "axis": "cx", "value": 0.1}]})
    _hover(sim, 0.2, dx=-0.2)
    assert sim.swashplate[0] == 0.1
    sim = Simulator({**AIR, "failures": [{"type": "servo_slow", "axis": "both", "rate_max": 0.5}]})
    _hover(sim, 0.1, dx=0.2)
    assert sim.swashplate[0] == pytest.approx(0.5 * 0.1, rel=1e-6)  # rate-limited ramp
    fast = Simulator(AIR)
    _hover(fast, 0.1, dx=0.2)
    assert fast.swashplate[0] > 2 * sim.swashplate[0]


def test_runtime_inject_and_clear_are_logged_at_the_time(caplog):
    sim = Simulator(AIR)
    _hover(sim, 0.25)
    with caplog.at_level(logging.WARNING, logger="vehicle_sim"):
        name = sim.inject_failure({"type": "meas_dropout", "name": "gps"})
        _hover(sim, 0.1)
        assert sim.measurement.t == pytest.approx(0.25, abs=1.5e-3)
        assert sim.clear_failure("gps") == ["gps"]
        _hover(sim, 0.01)
    assert name == "gps" and sim.measurement.t == pytest.approx(sim.t)
    text = caplog.text
    assert "failure injected at t=0.250 s: gps" in text and "failure cleared at t=0.350 s: gps" in text


def test_scheduled_failure_logged_at_its_start(caplog):
    sim = Simulator({**AIR, "failures": [{"type": "rotor_efficiency", "rotor": 1, "efficiency": 0.9,
                                         "t_start": 0.5, "duration": 0.25, "name": "prop"}]})
    with caplog.at_level(logging.WARNING, logger="vehicle_sim"):
        _hover(sim, 1.0)
    assert "failure injected at t=0.500 s: prop" in caplog.text
    assert "failure cleared at t=0.750 s: prop" in caplog.text


@pytest.mark.parametrize("entry, key", [
    ({"type": "rotor_efficiency", "efficiency": 1.5}, "failures[0].efficiency"),
    ({"type": "rotor_efficiency", "rotor": 3, "efficiency": 0.5}, "failures[0].rotor"),
    ({"type": "servo_slow"}, "failures[0].rate_max"),
    ({"type": "meas_bias"}, "failures[0]"),
    ({"type": "meas_dropout", "t_start": 2.0, "t_end": 1.0}, "failures[0].t_end"),
    ({"type": "meltdown"}, "failures[0].type"),
    ({"type": "meas_frozen", "when": 3}, "failures[0].when"),
])
def test_bad_failure_entries_name_the_key(entry, key):
    with pytest.raises(ConfigError) as e:
        load_config({"failures": [entry]}, "f.yaml")
    assert key in str(e.value) and "f.yaml" in str(e.value)


def test_no_failure_no_change():
    a, b = Simulator(AIR), Simulator({**AIR, "failures": []})
    _hover(a, 0.3, dx=0.05)
    _hover(b, 0.3, dx=0.05)
    assert a.s == b.s and math.isfinite(a.s[0])
