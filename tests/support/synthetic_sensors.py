"""Sensor samples made from a known trajectory, for the estimator's unit tests (no simulator).

Why exact: the IMU sample is built so that the estimator's own strapdown integration of it
reproduces the trajectory (the body rate and specific force over each tick are the increments
between consecutive true states), so with the noise off any error is the filter's, not the
test's. GPS: fixes at `gps_hz`, output `gps_delay` after their time of validity (as the contract
in docs/estimation.md says the simulated receiver does); baro at 50 Hz; mag at 100 Hz.
"""

from __future__ import annotations

import math
import random
from collections.abc import Callable, Iterator
from dataclasses import dataclass

from autopilot.estimation.quat import qmul, qrot, qrot_inv, quat_of_euler, rotvec_between
from autopilot.geo import GeoOrigin
from autopilot.sensors import SensorInput

G = 9.80665
Vec3 = tuple[float, float, float]


def circle_trajectory(t: float) -> tuple[Vec3, Vec3]:
    """Position and ZYX Euler angles of a gentle circle with a climb and a yaw swing."""
    w = 0.4
    pos = (1.5 * math.sin(w * t), 1.5 * (1.0 - math.cos(w * t)), 1.0 + 0.3 * math.sin(0.3 * t))
    eul = (0.08 * math.sin(0.7 * t), 0.06 * math.cos(0.5 * t), 0.3 + 0.4 * math.sin(0.2 * t))
    return pos, eul


def hover_trajectory(t: float) -> tuple[Vec3, Vec3]:
    return (0.0, 0.0, 0.0), (0.0, 0.0, 0.3)


@dataclass
class SyntheticSensors:
    origin: GeoOrigin
    trajectory: Callable[[float], tuple[Vec3, Vec3]] = circle_trajectory
    rate_hz: float = 500.0
    gps_hz: float = 10.0
    gps_delay: float = 0.11
    gps_sigma: float = 0.01
    gps_vel_sigma: float = 0.02
    baro_sigma: float = 0.05
    baro_offset: float = 0.4
    gyro_sigma: float = 0.002
    accel_sigma: float = 0.02
    gyro_bias: Vec3 = (0.003, -0.002, 0.001)
    accel_bias: Vec3 = (0.05, -0.03, 0.02)
    mag_sigma: float = 0.003
    declination_deg: float = 3.0
    seed: int = 1
    gps_off: tuple[float, float] | None = None  # outage [t0, t1] (fix times of validity)
    gps_jump: tuple[float, Vec3] | None = None  # from time t, the fixes offset by a vector

    def _state(self, t: float) -> tuple[Vec3, tuple, Vec3]:
        p, e = self.trajectory(t)
        h = 1e-4
        p1, _ = self.trajectory(t + h)
        p0, _ = self.trajectory(t - h)
        v = tuple((a - b) / (2 * h) for a, b in zip(p1, p0, strict=True))
        return p, quat_of_euler(*e), v  # type: ignore[return-value]

    def truth(self, t: float) -> tuple[Vec3, Vec3, Vec3]:
        """True (pos, vel, euler) at t."""
        p, _q, v = self._state(t)
        return p, v, self.trajectory(t)[1]

    def samples(self, duration: float) -> Iterator[SensorInput]:
        rnd = random.Random(self.seed)
        g = rnd.gauss
        dt = 1.0 / self.rate_hz
        n = int(round(duration * self.rate_hz))
        D = math.radians(self.declination_deg)
        inc = math.radians(63.0)
        bh, bv = 0.48 * math.cos(inc), 0.48 * math.sin(inc)
        mag_w = (bh * math.cos(D), -bh * math.sin(D), -bv)  # NED (Bh cos D, Bh sin D, Bv) → NWU
        gps_period = int(round(self.rate_hz / self.gps_hz))
        baro_period = int(round(self.rate_hz / 50.0))
        mag_period = int(round(self.rate_hz / 100.0))
        prev = self._state(-dt)
        for k in range(n):
            t = k * dt
            p, q, v = self._state(t)
            _p0, q0, v0 = prev
            prev = (p, q, v)
            qb = qrot_inv(q0, rotvec_between(q, q0))  # body-frame rotation over the tick
            qm = q0 if k == 0 else _mid(q0, q)
            dvw = (v[0] - v0[0], v[1] - v0[1], v[2] - v0[2] + G * dt)
            dvb = qrot_inv(qm, dvw)
            m = SensorInput(time_usec=int(round(t * 1e6)))
            bgx, bgy, bgz = self.gyro_bias
            bax, bay, baz = self.accel_bias
            s, sa = self.gyro_sigma, self.accel_sigma
            m.gyro = (qb[0] / dt + bgx + g(0, s), qb[1] / dt + bgy + g(0, s), qb[2] / dt + bgz + g(0, s))
            m.accel = (dvb[0] / dt + bax + g(0, sa), dvb[1] / dt + bay + g(0, sa),
                       dvb[2] / dt + baz + g(0, sa))
            m.pressure_alt = self.origin.alt + p[2] + self.baro_offset + g(0, self.baro_sigma)
            m.baro_fresh = k % baro_period == 0
            mb = qrot_inv(q, mag_w)
            m.mag = (mb[0] + g(0, self.mag_sigma), mb[1] + g(0, self.mag_sigma), mb[2] + g(0, self.mag_sigma))
            m.mag_fresh = k % mag_period == 0
            if k % gps_period == 0 and t >= self.gps_delay:
                tv = t - self.gps_delay
                off = self.gps_off
                if off is None or not (off[0] <= tv < off[1]):
                    pv, _qv, vv = self._state(tv)
                    jump = self.gps_jump
                    if jump is not None and tv >= jump[0]:
                        pv = (pv[0] + jump[1][0], pv[1] + jump[1][1], pv[2] + jump[1][2])
                    sg = self.gps_sigma
                    lat, lon, alt = self.origin.to_global(pv[0] + g(0, sg), pv[1] + g(0, sg), pv[2] + g(0, 2 * sg))
                    m.gps_fresh = True
                    m.gps_time_usec = m.time_usec
                    m.gps_lat_e7, m.gps_lon_e7 = int(round(lat * 1e7)), int(round(lon * 1e7))
                    m.gps_alt_mm = int(round(alt * 1e3))
                    sv = self.gps_vel_sigma
                    m.gps_vel_nwu = (vv[0] + g(0, sv), vv[1] + g(0, sv), vv[2] + g(0, sv))
                    m.gps_eph, m.gps_epv = max(sg, 0.01), max(2 * sg, 0.01)
                    m.gps_fix, m.gps_sats = 6, 14
            yield m


def _mid(a: tuple, b: tuple) -> tuple:
    s = tuple(x + y for x, y in zip(a, b, strict=True))
    n = math.sqrt(sum(x * x for x in s))
    return tuple(x / n for x in s)


__all__ = ["SyntheticSensors", "circle_trajectory", "hover_trajectory", "qmul", "qrot"]
