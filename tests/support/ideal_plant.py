"""An ideal plant for the commander as pure logic: it flies the reference exactly, so mission
sequencing, modes and fences are tested without a controller or a simulator."""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import common as mavlink

from autopilot.commander import Commander, MissionItem
from autopilot.geo import GeoOrigin, deg_e7
from autopilot.params import ParamRegistry
from autopilot.sensors import SensorInput
from simlink.home import DEFAULT_HOME

M = mavlink
HOVER = 0.41 * 9.81
ORIGIN = GeoOrigin(*DEFAULT_HOME)  # 47.397742, 8.545594, 488 m
DT = 0.002


def make(origin=ORIGIN) -> Commander:
    return Commander(ParamRegistry(), HOVER, origin)


def meas(t, pos=(0.0, 0.0, 0.0), vel=(0.0, 0.0, 0.0), euler=(0.0, 0.0, 0.0)):
    """A state sample without a barometer (pressure_alt NaN: the blind descent holds thrust)."""
    return SensorInput(t=t, pos=pos, vel=vel, euler=euler, pressure_alt=math.nan, have_state=True)


class IdealPlant:
    """Tracks the reference exactly, sits on the ground at z = 0; thrust from the reference
    acceleration in the air, half the hover thrust when pressed onto the ground."""

    def __init__(self, c: Commander) -> None:
        self.c = c
        self.t = 0.0
        self.pos = (0.0, 0.0, 0.0)
        self.vel = (0.0, 0.0, 0.0)
        self.thrust = 0.0
        self.offset = (0.0, 0.0, 0.0)  # measured minus flown position (a steady tracking error)
        self.events: list[str] = []
        self.reached: list[int] = []
        self.sp = c.update(0.0, meas(0.0), True, 0.0)

    def run(self, seconds: float) -> None:
        for _ in range(int(round(seconds / DT))):
            self.t += DT
            o = self.offset
            m = meas(self.t, (self.pos[0] + o[0], self.pos[1] + o[1], self.pos[2] + o[2]), self.vel)
            sp = self.c.update(self.t, m, True, self.thrust)
            self.sp = sp
            self.events += [e.text for e in sp.events]
            self.reached += sp.reached
            r = sp.reference
            if sp.motors_on and not sp.reset_controller:
                if r.pos[2] <= 0.0:
                    self.pos, self.vel, self.thrust = (r.pos[0], r.pos[1], 0.0), (0.0, 0.0, 0.0), 0.5 * HOVER
                else:
                    self.pos, self.vel = r.pos, r.vel
                    self.thrust = HOVER * (1.0 + r.acc[2] / 9.81)
            else:
                self.thrust = HOVER * sp.spool if sp.motors_on else 0.0

    def run_until(self, cond, timeout: float) -> float:
        t0 = self.t
        while not cond():
            assert self.t - t0 < timeout, f"timeout; events {self.events[-8:]}"
            self.run(0.02)
        return self.t - t0


def rel_item(seq, north, east, alt, cmd=M.MAV_CMD_NAV_WAYPOINT, **kw):
    lat, lon, _ = ORIGIN.to_global(north, -east, 0.0)
    return MissionItem(seq, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, cmd, x=deg_e7(lat), y=deg_e7(lon), z=alt, **kw)
