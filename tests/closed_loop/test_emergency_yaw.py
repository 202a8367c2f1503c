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
from test_sensor_faults import Flight

from autopilot.estimation.quat import euler_of
from vehicle_sim.link_core import SimLinkCore
from vehicle_sim.sim_config import load_sim_config
from vehicle_sim.simulator import Simulator
from simlink.home import DEFAULT_HOME
from vehicle_sim.injection import DisturbanceInjector

pytestmark = pytest.mark.slow
LEGS = "t=12 arm; t=12.5 takeoff 3; t=20 goto 6 0 3; t=25 goto 6 6 3; t=30 goto 0 6 3; t=35 goto 0 0 3"
LEGS_START = 20.0  # [s] of the script: the first leg


class YawFlight(Flight):
    """`Flight` with the magnetometer's samples turned by `mag_rot_deg` about the body z axis
    (the autopilot's input, as a mis-set rotation would give it), on simulator seed `seed`."""

    def __init__(self, mag_rot_deg: float = 0.0, seed: int | None = None, mag_type: int = 1) -> None:
        super().__init__(LEGS)
        cfg = load_sim_config(None, None, "rtk")
        if seed is not None:
            from dataclasses import replace
            cfg = replace(cfg, seed=seed)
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
