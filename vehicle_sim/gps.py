"""GPS receiver model (docs/model.md#sensors): rate, latency, correlated and white errors, fix.

Each fix is taken from the TRUE state at step k (its time of validity) and output `latency`
later, when the link carries it as HIL_GPS stamped with the output time. Errors, per axis in
the local NWU frame, horizontal (x, y) and vertical (z) figures apart:
position  e = g + σ_w w,  g_{k+1} = a g_k + σ_gm √(1 − a²) w',  a = exp(−Δt/τ)  (Gauss-Markov,
          stationary σ_gm, started from its stationary distribution: the slow wander of a real
          receiver's solution), w, w' ~ N(0, 1) from the receiver's own streams;
velocity  white σ_v.
eph / epv report the 1σ of the position error, √(σ_w² + σ_gm²) (scaled with a degradation).
The `field` receivers (docs/model.md#field-sensors) add, each off (0) by default so the other
profiles' fixes are unchanged bit for bit: multipath bursts (a burst starts with probability
rate·Δt per fix, lasts an exponential time of mean `multipath_duration`, and adds a constant
offset of σ `multipath_sigma` per horizontal axis, 1.5× vertically, that eph does not report),
latency jitter (each fix output latency ± U(0, jitter), never before the previous fix), and
RTK states (fixed → float at `rtk_float_rate`, fixed/float → dropout at `rtk_dropout_rate`,
each left with probability Δt/mean duration; float adds an offset of σ `rtk_float_h` and reports
fix type 5, a dropout reports NO_FIX). Those events draw from their own `random.Random` stream
(`events`, four uniforms every fix whatever the state), so they never shift another stream.
Failures (`vehicle_sim.failures`): `gps_loss` (no fix: HIL_GPS with fix type NO_FIX, or
nothing at all when `silent`) and `gps_degrade` (noise × scale, a position offset, fewer
satellites, a lower fix type).
"""

from __future__ import annotations

import math
import random
from collections import deque
from dataclasses import dataclass, replace
from typing import Any

from simlink.measurement import GpsFix
from vehicle_sim.geodesy import LocalToGlobal
from vehicle_sim.rng import NormalStream

Vec3 = tuple[float, float, float]
ZERO3: Vec3 = (0.0, 0.0, 0.0)
FIX_NONE, FIX_3D, FIX_RTK_FLOAT, FIX_RTK_FIXED = 1, 3, 5, 6  # GPS_FIX_TYPE


@dataclass(frozen=True, slots=True)
class GpsConfig:
    profile: str = "off"  # rtk, standard, ideal or off
    rate_hz: float = 10.0
    latency: float = 0.11  # [s] between the time of validity and the output
    white_h: float = 0.0  # σ_w horizontal [m]
    white_v: float = 0.0  # σ_w vertical [m]
    gm_h: float = 0.0  # σ_gm horizontal [m]
    gm_v: float = 0.0
    gm_tau: float = 60.0  # τ [s]
    vel_h: float = 0.0  # σ_v horizontal [m/s]
    vel_v: float = 0.0
    fix_type: int = FIX_3D
    sats: int = 12
    multipath_rate: float = 0.0  # bursts per second (0: none)
    multipath_sigma: float = 0.0  # σ of a burst's horizontal offset per axis [m]
    multipath_duration: float = 0.0  # mean burst length [s]
    jitter: float = 0.0  # latency jitter: ± U(0, jitter) [s]
    rtk_float_rate: float = 0.0  # RTK fixed → float transitions per second in fixed
    rtk_float_duration: float = 0.0  # mean time in float before the fix is back [s]
    rtk_float_h: float = 0.0  # σ of the float solution's offset per horizontal axis [m]
    rtk_dropout_rate: float = 0.0  # dropouts (no fix) per second
    rtk_dropout_duration: float = 0.0  # mean dropout length [s] (then float)

    @property
    def field_events(self) -> bool:
        """Multipath, jitter or RTK transitions configured (the receiver draws `events`)."""
        return (self.multipath_rate > 0.0 or self.jitter > 0.0 or self.rtk_float_rate > 0.0
                or self.rtk_dropout_rate > 0.0)

    @property
    def enabled(self) -> bool:
        return self.profile != "off"

    @property
    def eph(self) -> float:
        return math.hypot(self.white_h, self.gm_h)

    @property
    def epv(self) -> float:
        return math.hypot(self.white_v, self.gm_v)


@dataclass(frozen=True, slots=True)
class GpsDegradation:
    """What active GPS failures do to the receiver (None-free: identity is the default)."""

    lost: bool = False
    silent: bool = False  # lost and not even a NO_FIX message
    noise_scale: float = 1.0
    offset: Vec3 = ZERO3  # added to the position [m] NWU
    sats: int | None = None
    fix_type: int | None = None


NOMINAL = GpsDegradation()


class GpsReceiver:
    """Samples fixes at `every` physics steps, outputs them `delay_steps` later (`gps`, `seq`)."""

    __slots__ = ("cfg", "every", "delay_steps", "_to_global", "_rw", "_rg", "_rv", "_a", "_gm",
                 "_q", "gps", "seq", "degradation", "_ev", "_dt", "_mp_left", "_mp_off", "rtk_state",
                 "_rtk_off", "_jit_steps", "_last_out", "bursts", "transitions")

    def __init__(self, cfg: GpsConfig, every: int, delay_steps: int, home: Vec3,
                 rngs: dict[str, NormalStream], events: random.Random | None = None) -> None:
        self.cfg = cfg
        self.every = every
        self.delay_steps = delay_steps
        self._to_global = LocalToGlobal(*home)
        self._rw, self._rg, self._rv = rngs["white"], rngs["markov"], rngs["vel"]
        self._a = math.exp(-1.0 / (cfg.rate_hz * cfg.gm_tau)) if cfg.gm_tau > 0.0 else 0.0
        g0, g1, g2 = self._rg.three()  # stationary start: the error wanders from its first fix
        self._gm = (cfg.gm_h * g0, cfg.gm_h * g1, cfg.gm_v * g2)
        self._q: deque[tuple[int, GpsFix | None]] = deque()
        self.gps: GpsFix | None = None
        self.seq = 0
        self.degradation = NOMINAL
        self._ev = events if cfg.field_events else None
        self._dt = 1.0 / cfg.rate_hz  # time between fixes [s]
        self._mp_left = 0  # fixes left in the current multipath burst
        self._mp_off: Vec3 = ZERO3
        self.rtk_state = 0  # 0 fixed (or the profile's fix type), 1 float, 2 dropout
        self._rtk_off: Vec3 = ZERO3
        self._jit_steps = int(round(cfg.jitter * every * cfg.rate_hz))  # steps per second = every·rate
        self._last_out = 0
        self.bursts = 0  # multipath bursts started (a test reads it)
        self.transitions = 0  # RTK state changes

    def _events(self, ev: random.Random) -> tuple[Vec3, int]:
        """Advance the multipath and RTK states by one fix: (offset, extra output steps)."""
        c, dt = self.cfg, self._dt
        u_mp, u_rtk, u_jit, u_len = ev.random(), ev.random(), ev.random(), ev.random()
        if self._mp_left == 0 and u_mp < c.multipath_rate * dt:
            # an exponential length, as whole fixes (at least one)
            self._mp_left = max(1, int(round(-c.multipath_duration * math.log(1.0 - u_len) / dt)))
            s = c.multipath_sigma
            self._mp_off = (s * ev.gauss(0.0, 1.0), s * ev.gauss(0.0, 1.0), 1.5 * s * ev.gauss(0.0, 1.0))
            self.bursts += 1
        m = ZERO3
        if self._mp_left > 0:
            self._mp_left -= 1
            m = self._mp_off
        st = self.rtk_state
        if st == 0:
            if u_rtk < c.rtk_dropout_rate * dt:
                st = 2
            elif u_rtk < (c.rtk_dropout_rate + c.rtk_float_rate) * dt:
                st = 1
        elif st == 1:
            if u_rtk < c.rtk_dropout_rate * dt:
                st = 2
            elif c.rtk_float_duration <= 0.0 or u_rtk > 1.0 - dt / c.rtk_float_duration:
                st = 0
        elif c.rtk_dropout_duration <= 0.0 or u_rtk > 1.0 - dt / c.rtk_dropout_duration:
            st = 1  # corrections back: the solution converges through float
        if st != self.rtk_state:
            self.transitions += 1
            if st == 1:
                h = c.rtk_float_h
                self._rtk_off = (h * ev.gauss(0.0, 1.0), h * ev.gauss(0.0, 1.0), 2.0 * h * ev.gauss(0.0, 1.0))
            self.rtk_state = st
        r = self._rtk_off if self.rtk_state == 1 else ZERO3
        js = self._jit_steps
        jit = int(round((2.0 * u_jit - 1.0) * js)) if js else 0
        return (m[0] + r[0], m[1] + r[1], m[2] + r[2]), jit

    def push(self, k: int, pos: Vec3, vel: Vec3) -> None:
        """A fix of the true position / velocity at step k, output at k + delay_steps."""
        c, d = self.cfg, self.degradation
        # the streams advance at every fix, lost or not, so an outage shifts no later sample
        a = self._a
        b = math.sqrt(1.0 - a * a)
        n0, n1, n2 = self._rg.three()
        g = self._gm
        g = self._gm = (a * g[0] + b * c.gm_h * n0, a * g[1] + b * c.gm_h * n1, a * g[2] + b * c.gm_v * n2)
        w0, w1, w2 = self._rw.three()
        v0, v1, v2 = self._rv.three()
        out = k + self.delay_steps
        off = d.offset
        fix_type, eph = c.fix_type, c.eph
        ev = self._ev
        if ev is not None:
            e, jit = self._events(ev)
            out = max(out + jit, self._last_out, k)  # a receiver never reorders its fixes
            self._last_out = out
            off = (off[0] + e[0], off[1] + e[1], off[2] + e[2])
            if self.rtk_state == 1:
                fix_type, eph = min(fix_type, FIX_RTK_FLOAT), math.hypot(eph, c.rtk_float_h)
        if d.lost or self.rtk_state == 2:  # a failure (silent: nothing at all) or an RTK dropout
            self._q.append((out, None if d.lost and d.silent else GpsFix(fix=FIX_NONE, sats=min(3, c.sats))))
            return
        s = d.noise_scale
        p = (pos[0] + s * (g[0] + c.white_h * w0) + off[0],
             pos[1] + s * (g[1] + c.white_h * w1) + off[1],
             pos[2] + s * (g[2] + c.white_v * w2) + off[2])
        v = (vel[0] + s * c.vel_h * v0, vel[1] + s * c.vel_h * v1, vel[2] + s * c.vel_v * v2)
        lat, lon, alt = self._to_global(p)
        fix = GpsFix(lat_e7=int(round(lat * 1e7)), lon_e7=int(round(lon * 1e7)), alt_mm=int(round(alt * 1000.0)),
                     vel_nwu=v, eph=s * eph, epv=s * c.epv,
                     fix=fix_type if d.fix_type is None else min(d.fix_type, fix_type),
                     sats=c.sats if d.sats is None else d.sats)
        self._q.append((out, fix))

    def next_output(self) -> int:
        """The step at which the next queued fix is output (`NEVER`-like 1 << 62 if none)."""
        q = self._q
        return q[0][0] if q else 1 << 62

    def release(self, k: int) -> None:
        """Output the fixes due by step k."""
        q = self._q
        while q and q[0][0] <= k:
            fix = q.popleft()[1]
            if fix is not None:
                self.gps = fix
                self.seq += 1


def degrade(active: list[dict[str, Any]]) -> GpsDegradation:
    """Combine active GPS failures (dicts of `vehicle_sim.failures` GPS fields) into one."""
    if not active:
        return NOMINAL
    d = NOMINAL
    for f in active:
        if f["type"] == "gps_loss":
            d = replace(d, lost=True, silent=d.silent or f.get("silent", False))
        else:
            off = f.get("offset", ZERO3)
            d = replace(d, noise_scale=d.noise_scale * f.get("noise_scale", 1.0),
                        offset=(d.offset[0] + off[0], d.offset[1] + off[1], d.offset[2] + off[2]),
                        sats=f.get("sats", d.sats), fix_type=f.get("fix_type", d.fix_type))
    return d
