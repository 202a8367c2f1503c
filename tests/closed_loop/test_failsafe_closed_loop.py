"""Failsafes flown to completion, closed loop in one process (simulator core at 1 kHz + the
autopilot core at 500 Hz exchanging the real simulator-link datagrams, as
test_commander_closed_loop does): GCS loss, battery depletion, measurement loss (dropout and
frozen), offboard loss, loss of control authority."""

from __future__ import annotations

import math

import pytest
from pymavlink.dialects.v20 import common as mavlink
from support.flight import Flight

from autopilot.commander import FlightMode
from autopilot.commander.failsafe import BIT_AUTHORITY, BIT_MEAS

M = mavlink


def _heartbeats(f: Flight, on: dict) -> None:
    if on["on"]:
        f.cmdr.gcs_heartbeat()


def _fly_out(f: Flight, north: float, each=None, alt: float = 2.0) -> None:
    c = f.cmdr
    f.run(0.2, each)
    assert c.arm().accepted
    assert c.takeoff(alt).accepted
    f.until(lambda: c.mode is FlightMode.HOLD, 20.0) if each is None else _until(f, lambda: c.mode is FlightMode.HOLD, 20.0, each)
    assert c.goto_local(north, 0.0, alt).accepted
    _until(f, lambda: math.hypot(f.sim.pos[0] - north, f.sim.pos[1]) < 0.2, 30.0, each)


def _until(f: Flight, cond, timeout: float, each=None) -> None:
    t0 = f.t
    while not cond():
        assert f.t - t0 < timeout, f"timeout; last events {f.events[-8:]}"
        f.run(0.1, each)


@pytest.mark.slow
def test_gcs_heartbeats_stop_in_flight_return_land_disarm_at_home():
    f = Flight()
    c = f.cmdr
    c.params.set("COM_DL_LOSS_T", 3.0)
    hb = {"on": True}

    def each(fl):
        _heartbeats(fl, hb)

    _fly_out(f, 6.0, each)
    assert not c.status().failsafes
    hb["on"] = False
    t_stop = f.t
    _until(f, lambda: c.mode is FlightMode.RETURN, 5.0, each)
    assert f.t - t_stop >= 3.0 - 0.01  # not before COM_DL_LOSS_T
    assert any(e.startswith("Failsafe: GCS link lost") for e in f.events)
    assert "GCS link lost: Return" in f.events
    assert c.status().system_status == M.MAV_STATE_CRITICAL
    _until(f, lambda: not c.armed, 60.0, each)
    x, y, z = f.sim.pos
    assert math.hypot(x, y) < 0.3 and z < 0.05 and f.sim.landed
    assert f.events.index("Returning home") < f.events.index("Landed")


@pytest.mark.slow
def test_battery_depleted_returns_then_lands():
    # 125 mAh at 25 %: ≈ 1 %/s at hover (P_el ≈ 51 W, 4.5 A), so low (15 %) comes on the way
    # out and critical (7 %) during the Return
    f = Flight({"battery": {"capacity_mah": 125.0, "initial_charge": 0.25}})
    c = f.cmdr
    c.params.set("COM_BAT_ACT_T", 1.0)
    f.run(0.2)
    assert c.arm().accepted and c.takeoff(2.0).accepted
    f.until(lambda: c.mode is FlightMode.HOLD, 20.0)
    assert c.goto_local(12.0, 0.0, 2.0).accepted
    _until(f, lambda: c.mode is FlightMode.RETURN, 30.0)
    low_t = f.t
    assert "Battery low: Return" in f.events
    rem = c.status().battery_remaining
    assert rem < c.params.get_float("BAT_LOW_THR")
    _until(f, lambda: c.mode is FlightMode.LAND, 30.0)
    assert "Battery critical: Land" in f.events and f.t > low_t
    assert c.status().battery_remaining < c.params.get_float("BAT_CRIT_THR")
    _until(f, lambda: not c.armed, 40.0)
    assert f.sim.landed
    x = f.sim.pos[0]
    assert 0.5 < x  # landed where the critical level was reached, not at home
    # arming is refused while the battery failsafe condition holds
    f.run(0.5)
    assert any("battery low" in r for r in c.arming_refusals())
    assert not c.arm().accepted


def _blind_case(kind: str, refused_on_ground: bool) -> None:
    f = Flight()
    c = f.cmdr
    f.run(0.2)
    assert c.arm().accepted and c.takeoff(3.0).accepted
    f.until(lambda: c.mode is FlightMode.HOLD, 20.0)
    f.sim.inject_failure({"type": kind, "name": "test"})
    tilt = vz_min = 0.0
    t0 = f.t
    while c.armed:
        assert f.t - t0 < 30.0, f.events[-8:]
        f.run(0.1)
        phi, theta, _ = f.sim.euler
        tilt = max(tilt, abs(phi), abs(theta))
        vz_min = min(vz_min, f.sim.vel[2])
        if c.blind_descent:
            st = c.status()
            assert st.system_status == M.MAV_STATE_EMERGENCY and st.unhealthy_bits & BIT_MEAS
    assert any(e.startswith("Failsafe: measurement lost") for e in f.events)
    assert any(e.startswith("Blind descent at") for e in f.events)
    assert "Disarmed: landed blind" in f.events
    assert f.sim.landed and abs(f.sim.pos[2]) < 2e-3  # on its legs (z = 0 ± their compression)
    # controlled: level, and never faster than a little above FS_BLIND_VZ
    assert tilt < 0.1 and vz_min > -1.5 * c.params.get_float("FS_BLIND_VZ")
    # a stale measurement also refuses arming; a frozen one on the ground is indistinguishable
    # from resting (the IMU is still too), so only the stale case can be refused
    assert any("measurement" in r for r in c.arming_refusals()) == refused_on_ground


def test_measurement_dropout_blind_descent_then_disarm_on_ground():
    _blind_case("meas_dropout", True)


def test_frozen_measurement_blind_descent_then_disarm_on_ground():
    _blind_case("meas_frozen", False)


def test_measurement_back_ends_blind_descent_in_a_normal_landing():
    f = Flight()
    c = f.cmdr
    f.run(0.2)
    assert c.arm().accepted and c.takeoff(3.0).accepted
    f.until(lambda: c.mode is FlightMode.HOLD, 20.0)
    f.sim.inject_failure({"type": "meas_dropout", "duration": 0.6})
    f.until(lambda: c.blind_descent, 1.0)
    f.until(lambda: not c.blind_descent, 5.0)
    assert "Measurement back: blind descent ends, landing" in f.events and c.mode is FlightMode.LAND
    assert c.armed and c.airborne
    f.until(lambda: not c.armed, 30.0)
    assert f.sim.landed and "Landed" in f.events


@pytest.mark.slow
def test_offboard_loss_hold_then_return():
    f = Flight()
    c = f.cmdr
    c.params.set("COM_OBL_RTL_T", 2.0)
    f.run(0.2)
    assert c.arm().accepted and c.takeoff(2.0).accepted
    f.until(lambda: c.mode is FlightMode.HOLD, 20.0)
    stream = {"on": True}

    def each(fl):
        if stream["on"]:
            c.offboard_setpoint(fl.t, pos=(2.0, 0.0, 2.0))

    f.run(0.1, each)
    assert c.set_mode(FlightMode.OFFBOARD).accepted
    f.run(4.0, each)
    stream["on"] = False
    _until(f, lambda: c.mode is FlightMode.HOLD, 2.0)
    assert "Offboard setpoints lost: Hold" in f.events
    t_hold = f.t
    _until(f, lambda: c.mode is FlightMode.RETURN, 4.0)
    assert f.t - t_hold >= 2.0 - 0.15
    assert "Offboard setpoints still lost: Return" in f.events
    _until(f, lambda: not c.armed, 60.0)
    assert math.hypot(*f.sim.pos[:2]) < 0.3


def test_rotor_efficiency_loss_reported_as_loss_of_control_authority():
    # both rotors at 45 %: the largest thrust (κα + κβ)·0.45·Ω_max² is below the weight, so the
    # mixer saturates for as long as the vehicle sinks
    f = Flight()
    c = f.cmdr
    c.params.set("COM_SAT_T", 0.5)
    f.run(0.2)
    assert c.arm().accepted and c.takeoff(5.0).accepted
    f.until(lambda: c.mode is FlightMode.HOLD, 20.0)
    assert "authority" not in c.status().failsafes
    f.sim.inject_failure({"type": "rotor_efficiency", "rotor": "both", "efficiency": 0.45})
    f.until(lambda: "authority" in c.status().failsafes, 5.0)
    st = c.status()
    assert f.sim.pos[2] > 0.5  # reported in the air
    assert any(e.startswith("Failsafe: loss of control authority") for e in f.events)
    assert st.system_status == M.MAV_STATE_EMERGENCY and st.unhealthy_bits & BIT_AUTHORITY
