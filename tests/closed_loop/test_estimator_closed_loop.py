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
    # Land at COM_GPS_LOSS_T; Descend once dead reckoning passes EKF2_NOAID_TOUT (5 s, the same
    # tick or the next: PX4's fallback of a Land without a horizontal position)
    f.until(lambda: c.mode in (FlightMode.LAND, FlightMode.DESCEND), 8.0)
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


# rotor loss in flight (docs/estimation.md, "Rotor loss"): the yaw torque of a rotor at 90 % spins
# the vehicle up (≈ 10 rad/s) while the mixer saturates; the tilt then oscillates and grows until
# it flips. The estimate follows all of it; what it adds is the hover's tilt error (the
# accelerometer offset, see Observability), an attitude offset the spinning vehicle's controller
# does not survive: the full state with the same offset falls too, without it holds.
ROTOR = {"type": "rotor_efficiency", "rotor": 1}


def _rotor_loss_flight(scenario: dict | None, estimator: str, efficiency: float, seconds: float,
                       params: dict | None = None):
    """Hover at 3 m, rotor 1 at `efficiency`; per tick (true position, estimate position, true
    ZYX Euler angles, estimated) for `seconds` after the injection."""
    from simlink.frames import quat_to_euler

    f = Flight(scenario, estimator=estimator, params=params)
    f.take_off(3.0, wait=1.8)
    f.run(5.0)
    f.sim.inject_failure({**ROTOR, "efficiency": efficiency})
    rows = []
    f.run(seconds, each=lambda fl: rows.append((tuple(fl.sim.s[0:3]), fl.ap.measurement.pos,
                                                quat_to_euler(*fl.sim.s[6:10]), fl.ap.measurement.euler)))
    return rows


def _angle(a: float, b: float) -> float:
    return abs((a - b + math.pi) % (2.0 * math.pi) - math.pi)


@pytest.mark.slow
def test_rotor_loss_the_estimate_follows_the_transient():
    """Rotor 1 at 90 % on the EKF (rtk): the vehicle flips within 2.5 s (the control loop, not the
    estimator: the test below), and all the while the estimate stays within 5 cm and 3° of the
    truth (measured on 12-17: 2.9 cm; roll 0.9°, pitch 0.7°, yaw 1.8°; the true tilt reached
    165°): no rejected GPS, no runaway before the vehicle hits the ground. With the RTK tuning
    (RTK_TUNING; on PX4's standard-receiver floors 5.1 cm on 12-24)."""
    from autopilot.estimation.params import RTK_TUNING

    rows = _rotor_loss_flight(SENSORS, "ekf", 0.9, 2.5, dict(RTK_TUNING))
    tilt = max(max(abs(e[0]), abs(e[1])) for _p, _q, e, _f in rows)
    assert tilt > math.radians(30.0), math.degrees(tilt)  # the transient this test is about
    pos_err = max(math.dist(p, q) for p, q, _e, _f in rows)
    att_err = max(max(_angle(a, b) for a, b in zip(e, f, strict=True)) for _p, _q, e, f in rows)
    assert pos_err < 0.05, pos_err
    assert att_err < math.radians(3.0), math.degrees(att_err)


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason=(
    "control, not estimation: with the yaw spinning (mixer saturated) an attitude offset of 0.7° "
    "between the state flown on and the truth tumbles the vehicle (docs/estimation.md, Rotor loss)"))
def test_rotor_loss_on_the_full_state_with_the_ekfs_tilt_offset_holds():
    """The full state (1 mm / 0.5 mrad of noise) with a constant roll offset of 0.012 rad, the
    EKF's hover tilt error here; rotor 1 at 95 %: holds within 0.3 m (without the offset: 1 cm).
    Fails today (13.4 m on 12-17); strict, so it says so when the controller copes."""
    noisy = {"sensors": {"state": {"noise": {"pos": 0.001, "vel": 0.001, "euler": 0.0005, "rates": 0.001}}},
             "failures": [{"type": "meas_bias", "euler": [0.012, 0.0, 0.0]}]}
    rows = _rotor_loss_flight(noisy, "truth", 0.95, 6.0)
    assert max(math.dist(p, (0.0, 0.0, 3.0)) for p, _q, _e, _f in rows) < 0.3
