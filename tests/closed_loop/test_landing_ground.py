"""The estimator and the commander on the ground, in process on the realistic sensors
(docs/estimation.md "On the ground", docs/safety.md): the ground constraints, the realignment
after a tumble, a non-finite IMU sample in flight, the blind descent's touchdown."""

from __future__ import annotations

import math

import pytest
from support.flight import Flight

from autopilot.commander import FlightMode
from autopilot.estimation.quat import qexp, qmul
from vehicle_sim.sensor_config import SENSOR_PROFILES

RTK = {"sensors": dict(SENSOR_PROFILES["rtk"])}
STANDARD = {"sensors": dict(SENSOR_PROFILES["standard"])}
NAN = math.nan


def in_contact(f: Flight) -> bool:
    """The gear touches the ground (the simulator's contact force; `landed` is contact at rest)."""
    fz = f.sim.contact_force[2]
    return fz > 0.0


def _landed_flight() -> Flight:
    """Take off to 2 m on the EKF (rtk), land, stay until disarmed (COM_DISARM_LAND)."""
    f = Flight(RTK, estimator="ekf")
    f.take_off(2.0, wait=2.0)
    f.run(1.0)
    assert f.cmdr.land().accepted
    f.until(lambda: not f.cmdr.armed, 30.0)
    return f


def _errors(f: Flight) -> tuple[float, float]:
    m, ts = f.ap.measurement, f.ap.truth_sample
    return math.hypot(m.pos[0] - ts.pos[0], m.pos[1] - ts.pos[1]), abs(m.pos[2] - ts.pos[2])


def test_landed_without_gps_the_estimate_stays_on_the_vehicle():
    """Landed and disarmed, the receiver loses its fix for 20 s. Without the ground constraints
    the filter dead-reckons the IMU's offsets (measured: 8.7 m off the vehicle that sits still,
    then "estimator diverged"); with the zero velocity and the held position fused it stays
    within centimetres (measured 1.1 cm), and the arming refusal says why (no GPS), not
    "diverged"."""
    f = _landed_flight()
    est = f.ap.estimator
    assert est.status.at_rest and est.status.landed
    n0 = est.ground.zv_fusions
    f.sim.inject_failure({"type": "gps_loss", "name": "test"})
    h0, v0 = _errors(f)
    worst = [0.0, 0.0]

    def each(fl: Flight) -> None:
        h, v = _errors(fl)
        worst[0], worst[1] = max(worst[0], h), max(worst[1], abs(v - v0))

    f.run(20.0, each)
    st = est.status
    assert est.ground.zv_fusions - n0 > 1900  # at every prediction (100 Hz)
    assert h0 < 0.05 and worst[0] < 0.05 and worst[1] < 0.05, (h0, worst)
    assert not st.diverged and st.dead_reckoning  # no aiding, yet held
    assert f.cmdr.arming_refusals() == ["GPS not usable (fix, satellites or accuracy)"]


@pytest.mark.parametrize("what", ["tumbled", "sunk"])
def test_arming_refused_until_realigned_on_the_ground(what: str):
    """After a tumble the roll estimate stayed at −131° on a level vehicle (only the arming
    tilt check stopped a take-off), after a termination it read 30 m below home. At rest and
    disarmed the estimator sees its tilt disagree with the accelerometer (or its height with the
    barometer), refuses arming with the reason, realigns as at start-up, and arming is accepted
    once aligned again; home is then set at the true height."""
    f = _landed_flight()
    est, c = f.ap.estimator, f.cmdr
    _h0, v0 = _errors(f)  # (the height is off by the touchdown today's IMU did not feel)
    if what == "tumbled":
        est.kf.q = qmul(qexp((math.radians(-131.0), 0.0, 0.0)), est.kf.q)
    else:
        p = est.kf.p
        est.kf.p = (p[0], p[1], p[2] - 30.0)
        est.out.shift(None, (0.0, 0.0, 0.0), (0.0, 0.0, -30.0))
    f.run(0.5)
    why = "; ".join(c.arming_refusals())
    assert "estimate inconsistent" in why, why
    r = c.arm()
    assert not r.accepted and "estimate inconsistent" in r.reason
    f.until(lambda: est.status.realign_count == 1, 3.0)
    f.until(lambda: not c.arming_refusals(), 5.0)
    h, v = _errors(f)
    assert h < 0.1 and v < v0 + 0.05, (h, v, v0)
    assert abs(f.ap.measurement.euler[0]) < 0.05
    assert c.arm().accepted
    assert abs(c.home[2] - f.ap.truth_sample.pos[2]) < v0 + 0.05


def test_one_nan_gyro_sample_in_flight_is_no_failsafe():
    """One non-finite gyro sample latched the estimator as diverged (est_fault, and the blind
    descent); now the last good sample stands in and it is counted."""
    f = Flight(RTK, estimator="ekf")
    f.take_off(2.0, wait=2.0)
    f.run(1.0)
    bad = {"left": 1}

    class Glitch:
        """The decoder, one gyro sample made NaN (a wrapper: the compiled decoder's methods
        cannot be replaced)."""

        def __init__(self, dec) -> None:
            self._dec = dec

        def decode(self, data):
            m = self._dec.decode(data)
            if bad["left"]:
                bad["left"] -= 1
                m.gyro = (NAN, 0.0, 0.0)
            return m

    f.dec = Glitch(f.dec)
    n = len(f.events)
    f.run(5.0)
    st = f.ap.estimator.status
    assert bad["left"] == 0 and st.imu_rejects == 1
    assert not st.diverged and c_mode(f) is FlightMode.HOLD and f.cmdr.airborne
    assert not any("ailsafe" in e or "iverged" in e or "lind" in e for e in f.events[n:]), f.events[n:]


def c_mode(f: Flight) -> FlightMode:
    return f.cmdr.mode


def test_blind_descent_on_standard_sensors_disarms_within_3_s_of_touchdown():
    """The blind descent's climb rate was a 500 Hz difference of the 50 Hz barometer held in
    between: on the ground it read up to 3.3 m/s, and the vehicle stayed armed for a minute and
    more, lifting off again and again (549 touchdown / lift-off toggles in 83 s measured here
    before). A diverged estimate at 3 m (its state made NaN) starts the blind descent on the
    standard sensors' IMU and barometer; it disarms within 3 s of the first contact of the gear,
    with at most 3 changes of the simulator's landed flag (at rest, woken once, at rest) after it
    (measured on three seeds: 1.1–1.4 s, none: disarmed before the gear has settled)."""
    f = Flight(STANDARD, estimator="ekf")
    c = f.cmdr
    f.take_off(3.0, wait=2.0)
    f.run(1.0)
    f.ap.estimator.kf.p = (NAN, NAN, NAN)  # the filter diverged: no estimate to fly on
    rec = {"touchdown": None, "toggles": 0, "landed": f.sim.landed, "blind": False, "contacts": 0}

    def each(fl: Flight) -> None:
        rec["blind"] = rec["blind"] or c.blind_descent
        if rec["touchdown"] is None and in_contact(fl):
            rec["touchdown"] = fl.t
        if rec["touchdown"] is not None and fl.sim.landed != rec["landed"]:
            rec["landed"] = fl.sim.landed  # at rest on the ground, or lifted off (woken)
            rec["toggles"] += 1

    t0 = f.t
    while c.armed:
        assert f.t - t0 < 30.0, f.events[-6:]
        f.run(0.1, each)
    assert rec["blind"] and "Disarmed: landed blind" in f.events
    assert rec["touchdown"] is not None and in_contact(f) and f.sim.pos[2] < 0.05
    assert f.t - rec["touchdown"] <= 3.0, f.t - rec["touchdown"]
    # at rest once (1), or woken once and at rest again (3: rest, wake, rest; with the gyro bias
    # taken out of the blind attitude the thrust steps once 24 ms after the first rest) — the
    # fault this guards against toggled 549 times
    assert rec["toggles"] <= 3, rec["toggles"]
