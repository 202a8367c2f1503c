"""The `ekf` estimator in the closed loop (real simulator-link datagrams, the simulated sensor
suite): alignment before arming, flight on the estimate only, the GPS-loss failsafe
(docs/estimation.md, docs/safety.md)."""

from __future__ import annotations

import math

import pytest
from support.flight import Flight

from autopilot.commander import FlightMode

SENSORS = {"sensors": {"suite": "realistic", "gps": "rtk"}}


def test_arming_refused_until_aligned_then_flies_on_the_estimate():
    f = Flight(SENSORS, estimator="ekf")
    c = f.cmdr
    f.run(0.3)
    r = c.arm()
    assert not r.accepted and "estimator aligning" in r.reason
    f.run(1.5)
    assert c.arm().accepted, f.events[-3:]
    assert c.takeoff(1.5).accepted
    f.until(lambda: c.mode is FlightMode.HOLD, 20.0)
    f.run(3.0)
    x, y, z = f.sim.pos
    assert math.hypot(x, y) < 0.1 and abs(z - 1.5) < 0.1
    m = f.ap.measurement
    assert math.dist(m.pos, f.sim.pos) < 0.05  # what the loop flew on is the estimate


def test_nothing_of_the_truth_leaks_into_the_ekf_loop():
    """ODOMETRY (the simulator's full state) corrupted in every exchange: the same flight,
    tick for tick, as with it intact (external vision is not fused)."""
    runs = []
    for corrupt in (False, True):
        f = Flight(SENSORS, estimator="ekf", corrupt_state=corrupt)
        f.run(1.8)
        assert f.cmdr.arm().accepted and f.cmdr.takeoff(1.0).accepted
        f.run(4.0)
        runs.append([(r[0], r[1], r[2]) for r in f.rows])
    assert runs[0] == runs[1]


@pytest.mark.slow
def test_gps_lost_in_flight_dead_reckons_then_lands():
    f = Flight(SENSORS, estimator="ekf")
    c = f.cmdr
    c.params.set("COM_GPS_LOSS_T", 4.0)
    f.run(1.8)
    assert c.arm().accepted and c.takeoff(1.5).accepted
    f.until(lambda: c.mode is FlightMode.HOLD, 20.0)
    f.sim.inject_failure({"type": "gps_loss"})
    t_loss = f.t
    f.until(lambda: any(e.startswith("Failsafe: position aiding lost") for e in f.events), 3.0)
    assert c.mode is FlightMode.HOLD  # warned only: dead reckoning holds position
    f.until(lambda: c.mode is FlightMode.LAND, 8.0)
    assert f.t - t_loss >= 4.0  # not before COM_GPS_LOSS_T of dead reckoning
    assert "Position aiding lost: Land" in f.events
    f.until(lambda: not c.armed, 30.0)
    assert f.sim.landed and math.hypot(*f.sim.pos[:2]) < 1.0  # drifted little on IMU + baro


def test_ground_station_sees_the_receiver_and_the_estimator():
    """With `ekf`, GPS_RAW_INT is the simulated receiver (the `standard` profile's spread while
    landed, its eph and satellites) and ESTIMATOR_STATUS says when the position is usable."""
    import statistics

    from pymavlink.dialects.v20 import common as mavlink

    from autopilot.app import DEFAULT_HOME
    from autopilot.mavlink.adapter import CoreSnapshotSource
    from autopilot.mavlink.modes import ModeTable
    from autopilot.mavlink.streams import Builders

    f = Flight({"sensors": {"suite": "realistic", "gps": "standard"}}, estimator="ekf")
    src = CoreSnapshotSource(f.ap, f.cmdr, DEFAULT_HOME)
    b = Builders(ModeTable(), 10.0)
    f.run(0.05)
    first = b.estimator_status(src())
    assert not first.flags & mavlink.ESTIMATOR_POS_HORIZ_ABS
    lats, seen = [], set()
    for _ in range(60):
        f.run(0.1)
        g = b.gps_raw_int(src())
        if g.time_usec not in seen:
            seen.add(g.time_usec)
            lats.append(g.lat * 1e-7 * 111_195.0)  # [m] north
            assert g.fix_type == 3 and g.satellites_visible == 14 and 30 < g.eph < 150
    spread = statistics.pstdev(lats)
    assert 0.1 < spread < 1.0, spread  # white σ 0.3 m + a slow Gauss-Markov part: not a truth copy
    st = b.estimator_status(src())
    assert st.flags & mavlink.ESTIMATOR_POS_HORIZ_ABS and st.flags & mavlink.ESTIMATOR_ATTITUDE
    assert 0.0 <= st.pos_horiz_ratio < 1.0


# external vision (motion capture): the simulator's state sample at 100 Hz, 20 ms old, mm / 0.1°
MOCAP = {"sensors": {"suite": "realistic", "gps": "off",
                     "state": {"rate_hz": 100.0, "delay": 0.02,
                               "noise": {"pos": 0.001, "vel": 0.01, "euler": 0.00175, "rates": 0.0}}}}
EV_ONLY = {"EKF2_EV_CTRL": 11, "EKF2_EV_DELAY": 20.0, "EKF2_EVP_NOISE": 0.001,
           "EKF2_EVA_NOISE": 0.00175, "EKF2_GPS_DELAY": 0.0}


def test_external_vision_alone_arms_holds_and_tracks():
    """No GPS: the EKF on IMU + external vision (position, yaw) arms once aligned, takes off and
    holds within millimetres of the truth; the status says vision, not GPS, aids it."""
    from pymavlink.dialects.v20 import common as mavlink

    from autopilot.app import DEFAULT_HOME
    from autopilot.mavlink.adapter import CoreSnapshotSource
    from autopilot.mavlink.modes import ModeTable
    from autopilot.mavlink.streams import Builders

    f = Flight(MOCAP, estimator="ekf", params=EV_ONLY)
    c = f.cmdr
    f.run(1.8)
    es = f.ap.estimator.status
    assert es.ev_pos_fusing and es.ev_hgt_fusing and es.ev_yaw_fusing and not es.ev_vel_fusing
    assert not es.gps_ok and not es.gps_fusing and not es.dead_reckoning
    assert c.arm().accepted, f.events[-3:]
    assert c.takeoff(1.0).accepted
    f.until(lambda: c.mode is FlightMode.HOLD, 20.0)
    errs = []
    f.run(3.0, each=lambda fl: errs.append(math.dist(fl.ap.measurement.pos, fl.sim.pos)))
    x, y, z = f.sim.pos
    assert math.hypot(x, y) < 0.03 and abs(z - 1.0) < 0.03, f.sim.pos
    assert max(errs) < 0.01, max(errs)  # the estimate the loop flew on vs the truth
    assert es.pos_reset_count == 0 and es.yaw_reset_count == 0 and not es.diverged
    src = CoreSnapshotSource(f.ap, f.cmdr, DEFAULT_HOME)
    st = Builders(ModeTable(), 10.0).estimator_status(src())
    assert st.flags & mavlink.ESTIMATOR_POS_HORIZ_REL and not st.flags & mavlink.ESTIMATOR_POS_HORIZ_ABS
    assert src().position_valid


def test_external_vision_off_ignores_a_fresh_state_sample():
    """EKF2_EV_CTRL = 0 (the default) with the mocap-like state sample on the link: corrupting it
    changes nothing (the leak test above, with fresh samples at 100 Hz)."""
    runs = []
    for corrupt in (False, True):
        f = Flight({"sensors": {**MOCAP["sensors"], "gps": "rtk"}}, estimator="ekf", corrupt_state=corrupt)
        f.run(1.8)
        assert f.cmdr.arm().accepted and f.cmdr.takeoff(1.0).accepted
        f.run(2.0)
        runs.append([(r[0], r[1], r[2]) for r in f.rows])
    assert runs[0] == runs[1]
