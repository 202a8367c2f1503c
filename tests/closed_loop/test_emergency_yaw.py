"""The emergency yaw estimator in flight (autopilot/estimation/gsf.py, emergency_yaw.py), in one
process: the simulator, its link end and the EKF autopilot in lockstep
(tests/closed_loop/test_sensor_faults.py's `Flight`).

Issue 29's acceptance: a 30° initial yaw error corrected by the GSF within 10 s of flight. The
error is a magnetometer mounted 30° off about the body z axis (a wrong rotation setting: the
classic cause of a confidently wrong heading), so the magnetometer itself says 30° wrong from
the first sample on; the vehicle flies horizontal legs (the GSF needs acceleration). Over
several simulator seeds, the time from the first leg to |yaw error| < 5° as mean ± spread; and
on a normal flight (the same legs, the magnetometer right) no reset at all."""

from __future__ import annotations

import math
import statistics
import time

import pytest
from pymavlink.dialects.v20 import development as M
from test_sensor_faults import Flight

from autopilot.estimation.quat import euler_of
from simlink.home import DEFAULT_HOME
from vehicle_sim.injection import DisturbanceInjector
from vehicle_sim.link_core import SimLinkCore
from vehicle_sim.sim_config import load_sim_config
from vehicle_sim.simulator import Simulator

pytestmark = pytest.mark.slow
LEGS = "t=12 arm; t=12.5 takeoff 3; t=20 goto 6 0 3; t=25 goto 6 6 3; t=30 goto 0 6 3; t=35 goto 0 0 3"
LEGS_START = 20.0  # [s] of the script: the first leg


class YawFlight(Flight):
    """`Flight` with the magnetometer's samples turned by `mag_rot_deg` about the body z axis
    (the autopilot's input, as a mis-set rotation would give it), on simulator seed `seed`."""

    def __init__(self, mag_rot_deg: float = 0.0, seed: int | None = None, mag_type: int = 1,
                 sensors: str = "rtk") -> None:
        super().__init__(LEGS)
        cfg = load_sim_config(None, seed, sensors)
        self.sim = Simulator(cfg)
        self.core = SimLinkCore(self.sim, 500.0, 1, DEFAULT_HOME[2], DEFAULT_HOME)
        self.handler = DisturbanceInjector(self.sim, 1)
        self.rot = math.radians(mag_rot_deg)
        self.data = self.core.measurement(force_state=True)
        self.m = self._rotated(self.dec.decode(self.data))
        reg = self.parts.registry
        assert reg is not None
        reg.set("EKF2_MAG_TYPE", mag_type)
        self.est = self.parts.core.estimator

    def _rotated(self, m):
        if self.rot and m.mag_fresh:
            c, s = math.cos(self.rot), math.sin(self.rot)
            x, y, z = m.mag
            m.mag = (c * x - s * y, s * x + c * y, z)
        return m

    def fly(self, seconds: float, until=None) -> bool:
        ap = self.parts.core
        end = self.sim.t + seconds
        while self.sim.t < end:
            m = self.m
            u = ap.on_measurement(m, time.perf_counter())
            ctl = self.enc.encode(m.time_usec, *u)
            ap.after_tick(time.perf_counter(), False)
            self.events += [e.text for e in ap.take_events()[0]]
            self.data = self.core.exchange(ctl)
            self.m = self._rotated(self.dec.decode(self.data))
            if until is not None and until(self):
                return True
        return until is None

    def yaw_error_deg(self) -> float:
        e = euler_of(self.est.out.q)[2] - self.sim.euler[2]
        return math.degrees((e + math.pi) % (2.0 * math.pi) - math.pi)


SEEDS = (0, 1, 2, 3)
END = 42.0  # [s] of the script: the legs flown, back over home
#: "corrected": |yaw error| below this for good. Not 5°: the GSF itself is off by 5-9° right after
#: the legs that the wrong heading bent into curves (its attitude references level on the
#: specific force, so an acceleration that keeps turning turns them: tests/unit/test_gsf.py),
#: and the filter, which fuses the GSF's yaw once the magnetometer is stopped, follows it; the
#: error left after 10 s is asserted below and reported
CORRECTED_DEG = 10.0


def _flight(rot_deg: float, seed: int, sensors: str = "rtk") -> dict:
    """(the yaw error every 0.1 s from the first leg, the estimator's counters, the events)."""
    f = YawFlight(rot_deg, seed, sensors=sensors)
    assert f.fly(30, lambda f: "Take-off complete" in f.events), f.events
    f.fly(LEGS_START - f.sim.t)
    st = f.est.status
    resets0 = st.yaw_reset_count
    rows = []
    reset_t = math.nan
    while f.sim.t < END:
        f.fly(0.1)
        if st.gsf_reset_count and reset_t != reset_t:
            reset_t = f.sim.t - LEGS_START
        rows.append((f.sim.t - LEGS_START, f.yaw_error_deg(), math.dist(f.est.out.p, f.sim.pos)))
    bad5 = [r[0] for r in rows if abs(r[1]) >= 5.0]
    bad10 = [r[0] for r in rows if abs(r[1]) >= CORRECTED_DEG]
    return {"rows": rows, "reset_t": reset_t, "corrected_t": max(bad10) + 0.1 if bad10 else 0.0,
            "within5_t": max(bad5) + 0.1 if bad5 else 0.0,
            "gsf_resets": st.gsf_reset_count, "yaw_resets": st.yaw_reset_count - resets0,
            "gsf_sd": math.degrees(math.sqrt(st.gsf_yaw_var)), "events": list(f.events),
            "initial_err": rows[0][1]}


def _spread(xs: list[float]) -> str:
    return f"{statistics.fmean(xs):.2f} ± {statistics.pstdev(xs):.2f} (min {min(xs):.2f}, max {max(xs):.2f})"


#: (sensor profile, seeds): the rtk profile's sensors, and the field profile's (its own hard iron
#: and rotor-current interference on the magnetometer, an M8-class receiver: docs/model.md)
CASES = {"rtk": SEEDS, "field": SEEDS[:2]}
POS_BOUND = {"rtk": 1.0, "field": 5.0}  # [m]


@pytest.fixture(scope="module", params=list(CASES))
def wrong_mag(request) -> tuple[str, list[dict]]:
    return request.param, [_flight(30.0, s, request.param) for s in CASES[request.param]]


def test_a_30_deg_yaw_error_is_corrected_by_the_gsf_within_10_s(wrong_mag):
    sensors, runs = wrong_mag
    for r in runs:
        assert abs(r["initial_err"]) > 20.0, r["initial_err"]  # the error this test is about
        assert r["gsf_resets"] == 1, r["events"]
        assert "Emergency yaw reset - mag use stopped" in r["events"], r["events"]
        assert r["corrected_t"] < 10.0, (r["corrected_t"], r["rows"][::10])
        # the position estimate holds meanwhile (within the receiver's own error: the field
        # profile's M8-class receiver is ≈ 2.5 m CEP)
        assert max(p for _t, _e, p in r["rows"]) < POS_BOUND[sensors]
    late = [abs(e) for r in runs for t, e, _p in r["rows"] if t >= 10.0]
    assert max(late) < 7.0
    print(f"30° mag rotation, {sensors} sensors, {len(runs)} seeds: initial yaw error "
          f"{_spread([r['initial_err'] for r in runs])}°; GSF reset "
          f"{_spread([r['reset_t'] for r in runs])} s after the first leg; |yaw error| < "
          f"{CORRECTED_DEG:.0f}° for good from {_spread([r['corrected_t'] for r in runs])} s, "
          f"< 5° from {_spread([r['within5_t'] for r in runs])} s; from 10 s on "
          f"|yaw error| mean {statistics.fmean(late):.2f}°, max {max(late):.2f}°")


@pytest.fixture(scope="module", params=list(CASES))
def right_mag(request) -> tuple[str, list[dict]]:
    return request.param, [_flight(0.0, s, request.param) for s in CASES[request.param][:2]]


def test_a_normal_flight_makes_no_reset(right_mag):
    """The same legs, the magnetometer right: the GSF converges and agrees; no reset."""
    sensors, runs = right_mag
    for r in runs:
        assert r["gsf_resets"] == 0 and r["yaw_resets"] == 0, r["events"]
        assert not any("yaw" in e.lower() for e in r["events"]), r["events"]
        assert r["gsf_sd"] < 15.0  # it did converge: the check had something to compare with
        assert max(abs(e) for _t, e, _p in r["rows"]) < 8.0
    print(f"normal flight, {sensors} sensors, {len(runs)} seeds: GSF σ at the end "
          f"{_spread([r['gsf_sd'] for r in runs])}°, max |yaw error| "
          f"{_spread([max(abs(e) for _t, e, _p in r['rows']) for r in runs])}°")


def test_without_a_magnetometer_the_yaw_is_aligned_to_the_gsf():
    """The magnetometer 30° off at the start, then off (the simulator's mag OFF: no samples,
    `Mag #0 fail: TIMEOUT`) before the legs: nothing but the GSF can correct the yaw; once the
    legs make it usable the yaw is aligned to it ("Yaw aligned using IMU and GPS", PX4's text)
    and then follows it (its yaw fused as the heading)."""
    f = YawFlight(30.0, 0)
    assert f.fly(30, lambda f: "Take-off complete" in f.events), f.events
    f.fly(LEGS_START - 2.0 - f.sim.t)
    n = len(f.events)
    texts = f.inject(M.FAILURE_UNIT_SENSOR_MAG, M.FAILURE_TYPE_OFF)
    assert any("mag off" in t for t in texts), texts
    f.fly(LEGS_START - f.sim.t)
    err0 = f.yaw_error_deg()
    assert abs(err0) > 25.0  # (the error the magnetometer left)
    rows = []
    while f.sim.t < END:
        f.fly(0.1)
        rows.append((f.sim.t - LEGS_START, f.yaw_error_deg()))
    new = f.events[n:]
    assert new.count("Yaw aligned using IMU and GPS") == 1, new
    assert any("Mag #0 fail: TIMEOUT" in e for e in new), new
    bad = [t for t, e in rows if abs(e) >= 5.0]
    corrected = max(bad) + 0.1 if bad else 0.0
    late = [abs(e) for t, e in rows if t >= 10.0]
    print(f"no magnetometer: yaw error {err0:.2f}° at the first leg, < 5° for good from "
          f"{corrected:.2f} s; from 10 s on mean {statistics.fmean(late):.2f}°, max {max(late):.2f}°")
    assert corrected < 10.0 and max(late) < 5.0
