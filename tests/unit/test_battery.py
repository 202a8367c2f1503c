"""The simulator's battery: Ω³ power law, voltage sag, charge integration, scenario validation,
and BATTERY_STATUS on the simulator link (parsed by pymavlink and by the autopilot's decoder)."""

from __future__ import annotations

import math

import pytest
from pymavlink.dialects.v20 import common as mavlink

from simlink.measurement import BATTERY_PERIOD_S, MeasurementDecoder
from vehicle_sim.battery import Battery, BatteryConfig
from vehicle_sim.rotor import hover_speeds
from vehicle_sim.server import SimLinkCore
from vehicle_sim.sim_config import ConfigError, load_config
from vehicle_sim.simulator import Simulator


def test_power_is_the_rotor_drag_power_over_efficiency_and_voltage_sags():
    sim = Simulator()
    rp = sim.rotor
    w1, w2 = hover_speeds(sim.cfg.plant)
    cfg = BatteryConfig(r_int=0.05)
    b = Battery(cfg, rp.gamma1, rp.gamma2)
    p, v, i = b.load(w1, w2)
    tau1, tau2 = rp.gamma1 * w1 * w1, rp.gamma2 * w2 * w2  # drag torques of eq. (3)
    assert p == pytest.approx((tau1 * w1 + tau2 * w2) / cfg.efficiency + cfg.p_avionics, rel=1e-12)
    assert v * i == pytest.approx(p, rel=1e-12)  # I = P / V
    assert v == pytest.approx(b.ocv - i * cfg.r_int, rel=1e-12)  # V = OCV − I R
    assert v < b.ocv
    # doubling the speed multiplies the rotor power by 8 (Ω³)
    p2, _, _ = b.load(2 * w1, 2 * w2)
    assert p2 - cfg.p_avionics == pytest.approx(8 * (p - cfg.p_avionics), rel=1e-12)


def test_charge_integrates_the_current():
    b = Battery(BatteryConfig(capacity_mah=500.0), 1.4765e-6, 1.3266e-6)
    dt, n = 0.001, 20_000
    q = 0.0
    for _ in range(n):
        b.step(dt, 226.0, 238.0)
        q += b.current * dt  # [A·s]
    assert b.consumed_mah == pytest.approx(q / 3.6, rel=1e-9)
    assert b.charge == pytest.approx(1.0 - q / (500.0 * 3.6), rel=1e-9)
    assert b.voltage < b.cfg.cells * b.cfg.v_full
    for _ in range(2_000_000 // 50):  # run it flat: the charge stops at 0
        b.step(0.05, 226.0, 238.0)
    assert b.charge == 0.0 and b.depleted


@pytest.mark.parametrize("section, key", [
    ({"capacity_mah": 0}, "battery.capacity_mah"),
    ({"initial_charge": 1.5}, "battery.initial_charge"),
    ({"v_full": 3.4, "v_empty": 3.5}, "battery.v_empty"),
    ({"cells": 2.5}, "battery.cells"),
    ({"chemistry": "lipo"}, "battery.chemistry"),
])
def test_bad_battery_config_names_the_key(section, key):
    with pytest.raises(ConfigError) as e:
        load_config({"battery": section}, "scn.yaml")
    assert key in str(e.value) and "scn.yaml" in str(e.value)


def test_battery_status_on_the_sim_link():
    sim = Simulator({"battery": {"capacity_mah": 200.0, "initial_charge": 0.5}})
    core = SimLinkCore(sim)
    dec = MeasurementDecoder()
    parser = mavlink.MAVLink(None)
    w1, w2 = hover_speeds(sim.cfg.plant)
    n_bat = 0
    steps = int(round(1.0 / (sim.dt * core.steps)))  # one simulated second of exchanges
    for _ in range(steps):
        for _ in range(core.steps):
            sim.step_physical(w1, w2, 0.0, 0.0, True)
        core.time_usec = int(round(sim.t * 1e6))
        data = core.measurement()
        msgs = [m for m in parser.parse_buffer(data) or [] if m.get_type() == "BATTERY_STATUS"]
        n_bat += len(msgs)
        m = dec.decode(data)
    assert n_bat == pytest.approx(1.0 / BATTERY_PERIOD_S, abs=1)
    b = sim.battery
    data = core.measurement(force_state=True)
    msg = [x for x in parser.parse_buffer(data) if x.get_type() == "BATTERY_STATUS"][0]
    assert msg.battery_remaining == math.floor(100 * b.charge)
    assert msg.voltages[0] == int(b.voltage * 1000) and msg.current_battery == round(b.current * 100)
    m = dec.decode(data)
    assert m.battery_remaining == pytest.approx(math.floor(100 * b.charge) / 100)
    assert m.battery_voltage == pytest.approx(b.voltage, abs=1e-3)
    assert b.charge < 0.5
