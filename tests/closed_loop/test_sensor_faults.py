"""Every sensor unit × type of MAV_CMD_INJECT_FAILURE (autopilot.mavlink.failure_inject.TABLE)
flown in one process: the autopilot's own simulator commands (the TABLE's, packed as COMMAND_LONG
bytes) handed to the simulator's command handler, the failing sensor's output on the link
(decoded as the autopilot decodes it), the estimator's and the commander's word for it, and the
OK that restores it. One flight per sensor: take off on the EKF, then each mode in turn.

The SITL tests over real UDP (tests/sitl/test_failure_inject_sitl.py) fly a few of them through
MAVLink; here every one, quickly."""

from __future__ import annotations

import math
import time

import pytest
from pymavlink.dialects.v20 import development as M

from autopilot.app import build_autopilot
from autopilot.mavlink import failure_inject as fi
from autopilot.sensors import SensorInput
from simlink import failure_link as fl
from simlink.actuation import ActuatorEncoder
from simlink.home import DEFAULT_HOME
from simlink.measurement import MeasurementDecoder
from vehicle_sim.injection import DisturbanceInjector
from vehicle_sim.link_core import SimLinkCore
from vehicle_sim.sensor_faults import WRONG_DEFAULT
from vehicle_sim.sim_config import load_sim_config
from vehicle_sim.simulator import Simulator

pytestmark = pytest.mark.slow
OK, OFF, STUCK, WRONG = (M.FAILURE_TYPE_OK, M.FAILURE_TYPE_OFF, M.FAILURE_TYPE_STUCK,
                         M.FAILURE_TYPE_WRONG)
UNIT = {"accel": M.FAILURE_UNIT_SENSOR_ACCEL, "gyro": M.FAILURE_UNIT_SENSOR_GYRO,
        "mag": M.FAILURE_UNIT_SENSOR_MAG, "baro": M.FAILURE_UNIT_SENSOR_BARO,
        "battery": M.FAILURE_UNIT_SYSTEM_BATTERY, "gps": M.FAILURE_UNIT_SENSOR_GPS}


class Flight:
    """The simulator, its link end and command handler, and the EKF autopilot, in lockstep."""

    def __init__(self, script: str = "t=12 arm; t=12.5 takeoff 3") -> None:
        self.sim = Simulator(load_sim_config(None, None, "rtk"))
        self.core = SimLinkCore(self.sim, 500.0, 1, DEFAULT_HOME[2], DEFAULT_HOME)
        self.handler = DisturbanceInjector(self.sim, 1)
        self.parts = build_autopilot(None, "ftdo", None, 500.0, script, speed=0.0,
                                     estimator="ekf")
        self.dec = MeasurementDecoder(SensorInput)
        self.enc = ActuatorEncoder(1)
        self.data = self.core.measurement(force_state=True)
        self.m: SensorInput = self.dec.decode(self.data)
        self.events: list[str] = []
        self.fresh = {"mag": 0, "baro": 0, "gps": 0}
        self._mav = M.MAVLink(None, srcSystem=1, srcComponent=1)

    def fly(self, seconds: float, until=None) -> bool:
        """Fly on; True as soon as `until(self)` holds (checked every exchange)."""
        ap = self.parts.core
        end = self.sim.t + seconds
        while self.sim.t < end:
            m = self.m
            u = ap.on_measurement(m, time.perf_counter())
            ctl = self.enc.encode(m.time_usec, *u)
            ap.after_tick(time.perf_counter(), False)
            self.events += [e.text for e in ap.take_events()[0]]
            self.data = self.core.exchange(ctl)
            self.m = self.dec.decode(self.data)
            self.fresh["mag"] += self.m.mag_fresh
            self.fresh["baro"] += self.m.baro_fresh
            self.fresh["gps"] += self.m.gps_fresh
            if until is not None and until(self):
                return True
        return until is None

    def inject(self, unit: int, typ: int) -> list[str]:
        """The autopilot's TABLE entry, sent as it sends it; the simulator's answers' texts."""
        texts = []
        for s in fi.TABLE[(unit, typ)](0):
            msg = M.MAVLink_command_long_message(1, fl.SIM_COMPID, fl.FAILURE_COMMAND, 0, *s)
            for raw in self.handler.handle(msg.pack(self._mav)):
                for r in self._mav.parse_buffer(raw) or []:
                    if r.get_type() == "COMMAND_ACK":
                        assert r.result == M.MAV_RESULT_ACCEPTED or s[0] == fl.CLEAR, r
                    elif r.get_type() == "STATUSTEXT":
                        texts.append(r.text)
        return texts

    def said(self, needle: str, since: int) -> bool:
        return any(needle in e for e in self.events[since:])


def _nan(v) -> bool:
    return all(math.isnan(x) for x in v)


def _take_off() -> Flight:
    f = Flight()
    assert f.fly(30, lambda f: "Take-off complete" in f.events), f.events
    f.fly(2.0)
    return f


#: per sensor: (type, what the link shows while it fails, the words that must be said)
CASES = {
    "mag": [(STUCK, "held", "Mag #0 fail: STALE!"), (WRONG, "offset", "Mag heading innovation test failed"),
            (OFF, "silent", "Mag #0 fail: TIMEOUT!")],
    "baro": [(STUCK, "held", "Baro #0 fail: STALE!"), (WRONG, "offset", "Baro height innovation test failed"),
             (OFF, "silent", "Baro #0 fail: TIMEOUT!")],
    "gyro": [(WRONG, "offset", "Mag heading innovation test failed"), (STUCK, "held", "Gyro #0 fail: STALE!"),
             (OFF, "nan", "Gyro #0 fail: TIMEOUT!")],
    "accel": [(STUCK, "held", "Accel #0 fail: STALE!"), (WRONG, "offset", "GPS velocity innovation test failed"),
              (OFF, "nan", "Accel #0 fail: TIMEOUT!")],
    "battery": [(WRONG, "low", "Failsafe: battery low"), (OFF, "empty", "Failsafe: battery critical")],
    # (GPS off and wrong: gps_loss / gps_degrade, flown in tests/sitl/test_failure_inject_sitl.py)
    "gps": [(STUCK, "held", "GPS #0 fail: STALE!")],
}


def _value(f: Flight, sensor: str):
    m = f.m
    return {"accel": m.accel, "gyro": m.gyro, "mag": m.mag, "baro": m.pressure_alt,
            "battery": m.battery_remaining, "gps": (m.gps_lat_e7, m.gps_lon_e7, m.gps_alt_mm)}[sensor]


@pytest.mark.parametrize("sensor", list(CASES))
def test_each_sensor_failure_is_seen_said_and_restored(sensor):
    f = _take_off()
    unit = UNIT[sensor]
    for typ, shows, words in CASES[sensor]:
        before = _value(f, sensor)
        n = len(f.events)
        fresh0 = dict(f.fresh)
        texts = f.inject(unit, typ)
        assert any("sensor_fault" in t for t in texts), texts
        f.fly(0.05)  # the fault on the link from the next exchange on
        v = _value(f, sensor)
        if shows == "nan":
            assert _nan(v), (sensor, v)
        elif shows == "held":  # (mag / baro: new samples, all equal)
            held = v
            f.fly(0.6)
            assert _value(f, sensor) == held
            if sensor in f.fresh:
                assert f.fresh[sensor] > fresh0[sensor]
        elif shows == "silent":
            f.fly(0.3)
            fresh0 = dict(f.fresh)
            f.fly(0.3)
            assert f.fresh[sensor] == fresh0[sensor], "samples while the sensor is off"
        elif shows == "offset" and sensor == "baro":
            assert v - before == pytest.approx(20.0, abs=1.0)
        elif shows == "offset" and sensor == "mag":
            assert math.dist(v, before) == pytest.approx(0.4, abs=0.1)
        elif shows == "offset":
            assert v[2] - before[2] == pytest.approx(WRONG_DEFAULT[sensor], abs=0.5 if sensor == "accel" else 0.05)
        wait = 25.0 if sensor == "gps" else 5.0  # (100 equal fixes at 10 Hz)
        assert f.fly(wait, lambda f, w=words, n=n: f.said(w, n)), (sensor, typ, f.events[n:])
        if shows == "low":
            assert 0.0 < f.m.battery_remaining < 0.15
        if shows == "empty":
            assert f.m.battery_remaining == 0.0 and f.m.battery_voltage == 0.0
        # OK restores it: the link's sample is live again, and the sensor check says so
        n = len(f.events)
        texts = f.inject(unit, OK)
        assert any("failures cleared" in t and "sensor_fault" in t for t in texts), texts
        assert not f.sim.failures.sensor_active
        if "#0 fail" in words:
            back = f"{words.split(' fail')[0]} recovered"
            assert f.fly(3.0, lambda f, w=back, n=n: f.said(w, n)), (sensor, typ, f.events[n:])
        else:
            f.fly(0.3)
        v = _value(f, sensor)
        assert not (isinstance(v, tuple) and _nan(v)) and v == v
        if sensor == "battery":
            assert f.m.battery_remaining > 0.5
        f.fly(2.0)  # settle before the next mode


def test_table_and_effects_cover_the_same_units_and_types():
    """Every non-OK row of TABLE has its EFFECT (the docs' table), each sensor unit its OK."""
    assert {k for k in fi.TABLE if k[1] != OK} == set(fi.EFFECT)
    for unit in UNIT.values():
        assert (unit, OK) in fi.TABLE
    assert (M.FAILURE_UNIT_SYSTEM_BATTERY, STUCK) not in fi.TABLE  # a battery does not stick
    assert (M.FAILURE_UNIT_SENSOR_GPS, STUCK) in fi.TABLE


def test_arming_is_refused_while_a_sensor_has_failed():
    """As PX4's preflight checks: a failed sensor refuses arming with its name; OK: it arms."""
    f = Flight(script="")
    f.fly(6.0)
    cmdr = f.parts.commander
    f.inject(M.FAILURE_UNIT_SENSOR_MAG, OFF)
    f.fly(1.0)
    r = cmdr.arm()
    assert not r.accepted and "sensor failure: Mag #0 fail: TIMEOUT" in r.reason, r
    f.inject(M.FAILURE_UNIT_SENSOR_MAG, OK)
    f.fly(1.0)
    assert cmdr.arm().accepted


def test_gps_off_in_a_hover_descends_near_where_it_was():
    """MAVSDK-Python's failure_injection.py: GPS off in a 20 m hover. PX4 dead-reckons for
    EKF2_NOAID_TOUT, then flies Descend (level, the height estimate; docs/safety.md "Descend").
    The unaided filter's growing horizontal variance once read as 'diverged': the measurement
    unusable, a blind descent on gyro-integrated attitude that the gyro's bias tilted 22° and flew
    900 m away; then Land on the dead-reckoned estimate landed 26.6 m away here."""
    f = Flight(script="t=12 arm; t=12.5 takeoff 20")
    assert f.fly(60, lambda f: "Take-off complete" in f.events), f.events
    f.fly(3.0)
    n = len(f.events)
    x0 = f.sim.pos
    f.inject(M.FAILURE_UNIT_SENSOR_GPS, OFF)
    assert f.fly(120, lambda f: not f.parts.commander.armed), f.events[n:]
    said = f.events[n:]
    assert any("Position aiding lost" in e for e in said), said
    assert "Local position lost: Descend" in said and "Mode Descend" in said, said
    assert not any("blind descent" in e or "diverged" in e for e in said), said
    x1 = f.sim.pos
    drift = math.hypot(x1[0] - x0[0], x1[1] - x0[1])
    assert drift < 10.0, (drift, said)  # 3.4 m measured (12-24)
    assert abs(x1[2]) < 0.3  # on the ground
