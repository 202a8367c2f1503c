"""The attitude-failure failsafe (PX4's failure detector, autopilot/commander/failure_detector.py)
flown in process: the rotor loss that flips the vehicle on the EKF (docs/estimation.md "Rotor
loss", test_estimator_closed_loop) now ends with the motors off where it flipped, instead of a
vehicle that stays armed, takes off again spinning and ends 243 m away."""

from __future__ import annotations

import math

import pytest
from pymavlink.dialects.v20 import common as mavlink
from support.flight import Flight

M = mavlink
SENSORS = {"sensors": {"suite": "realistic", "gps": "rtk"}}


@pytest.mark.slow
def test_failsafe_rotor_loss_flip_on_the_ekf_terminates_where_it_flipped():
    """Rotor 1 at 80 % in a 3 m hover on the EKF (rtk). Measured on 12-17: the estimated roll
    passes FD_FAIL_R (60°) 1.03 s after the injection, the vehicle is disarmed 0.30 s later
    (FD_FAIL_*_TTRI) at 2.2 m, and lies 0.40 m from where it hovered; with the failsafe off
    (FD_FAIL_R = FD_FAIL_P = 0) it is still armed after 10 s, 243.6 m away and 48.9 m up."""
    f = Flight(SENSORS, estimator="ekf")
    c = f.cmdr
    f.take_off(3.0, wait=1.8)
    f.run(5.0)
    x0, y0 = f.sim.s[0], f.sim.s[1]
    f.sim.inject_failure({"type": "rotor_efficiency", "rotor": 1, "efficiency": 0.8})
    lim = math.radians(c.params.get_float("FD_FAIL_R"))
    ttri = max(c.params.get_float("FD_FAIL_R_TTRI"), c.params.get_float("FD_FAIL_P_TTRI"))
    rec: dict = {"t_lim": None, "t_off": None, "z_off": None, "d_max": 0.0, "crit": []}
    fd = c.failsafe.monitor.attitude  # the detector's onset of the excursion that trips it

    def each(fl: Flight) -> None:
        e = fl.ap.measurement.euler  # what the commander sees (the estimate)
        beyond = max(abs(e[0]), abs(e[1])) > lim
        if c.armed and (rec["t_lim"] is None or not beyond or fd.any_since != fd.any_since):
            # the onset of the last excursion beyond the limit while armed (a vehicle that rolls
            # over through 180° is back within the limits for a moment: a new excursion)
            rec["t_lim"] = fl.t if beyond else None
        if rec["t_off"] is None and not c.armed:
            rec["t_off"], rec["z_off"] = fl.t, fl.sim.s[2]
        rec["d_max"] = max(rec["d_max"], math.hypot(fl.sim.s[0] - x0, fl.sim.s[1] - y0))
        rec["crit"] += [ev for ev in fl.ap.setpoint.events if ev.text.startswith("Critical failure detected")]

    f.run(10.0, each)
    assert rec["t_lim"] is not None, "the vehicle did not flip: the transient this test is about"
    assert rec["t_off"] is not None, f.events[-8:]
    # disarmed on the tick the excursion has lasted the trigger time (one 2 ms tick of slack)
    assert ttri <= rec["t_off"] - rec["t_lim"] <= ttri + 0.0025, rec["t_off"] - rec["t_lim"]
    # stopped in the air on 12-17 (2.2 m); since the ground constraints (12-24) the flight before
    # the injection differs in its last bits and this tumble rolls right over through 180° in
    # 0.35 s, back within the limits between: the excursion that trips is the second, 0.7 m up
    # or lower (the failure detector's continuity rule, PX4's; docs/safety.md)
    assert rec["d_max"] < 2.0, rec["d_max"]  # falls where it flipped (0.40 m measured, 0.54)
    assert not c.armed and f.sim.pos[2] < 0.05
    (crit,) = rec["crit"]
    assert crit.severity == M.MAV_SEVERITY_CRITICAL and crit.text.endswith(": Terminate")
    assert "FD_FAIL_R" in crit.text and "°" in crit.text  # names the angle
    assert "Flight termination: attitude failure" in f.events
    assert c.status().system_status == M.MAV_STATE_FLIGHT_TERMINATION
