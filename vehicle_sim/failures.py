"""Failure injection: scheduled (scenario key ``failures``, a list) or at runtime
(`Simulator.inject_failure` / `Simulator.clear_failure`; over MAVLink the simulator component's
"inject failure" command, `vehicle_sim.failure_command`, which `coax-gcs disturb failure` sends).

Why in the simulator: the autopilot's failsafes must be tested against the plant misbehaving,
not against a mocked autopilot input. Every start and end is logged (logger ``vehicle_sim``,
WARNING) with the simulated time, so a flight log shows when each failure acted.

Types (keys besides `type`, `name`, `t_start` [s, default 0 / now], `t_end` [s, default never]
or `duration` [s]):

| type | keys | effect |
|---|---|---|
| ``rotor_efficiency`` | `rotor` 1, 2 or ``both``; `efficiency` 0…1 | thrust and drag torque of that rotor × efficiency (eqs. 2–3 see Ω√e) |
| ``servo_stuck`` | `axis` ``cx``, ``cy`` or ``both``; `value` [rad] (default: where it is) | the swashplate servo stops there |
| ``servo_slow`` | `axis`; `rate_max` [rad/s]; `tau` [s] | the servo follows with this rate limit and lag |
| ``meas_dropout`` | — | no new state measurement (the last one stays; ODOMETRY stops) |
| ``meas_frozen`` | — | the state measurement keeps its values, its time stamp advances |
| ``meas_bias`` | `pos`, `vel`, `euler`, `rates` (3-vectors, default 0) | added to the state measurement |
| ``meas_noise`` | `pos`, `vel`, `euler`, `rates` (σ, scalar or 3-vector); `stream` | extra white noise (seeded) |
| ``gps_loss`` | `silent` (default false) | the receiver has no fix: HIL_GPS with fix type NO_FIX (`silent`: no HIL_GPS at all) |
| ``gps_degrade`` | `noise_scale` (default 10), `offset` [m] NWU (default 0), `sats`, `fix_type` (2–6) | errors and eph/epv × scale, a position jump, fewer satellites, a lower fix |
| ``sensor_fault`` | `sensor` ``accel``, ``gyro``, ``mag``, ``baro``, ``battery``, ``gps``; `mode` ``off``, ``stuck``, ``wrong`` (battery: off, wrong; gps: stuck); `magnitude` (default: `sensor_faults.WRONG_DEFAULT`) | that sensor's output as the autopilot receives it: absent, its last value repeated, or wrong (`vehicle_sim.sensor_faults`) |

The measurement failures act on the full-state measurement (what ODOMETRY carries), not on the
IMU or the barometer, which is what the autopilot's blind descent relies on. The GPS failures
act on the simulated receiver only (`vehicle_sim.gps`): fixes sampled while one is active are
lost or degraded, so the link shows it one receiver latency later, as a real outage would.
``sensor_fault`` acts on what the IMU, magnetometer, barometer and battery monitor send on the
link (the models keep running underneath), as a failing sensor or its wiring would.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from typing import Any

from vehicle_sim.actuators import Actuators, _servo_at
from vehicle_sim.rng import NormalStream
from vehicle_sim.schema import ConfigError, Node
from vehicle_sim.sensor_faults import WRONG_DEFAULT
from vehicle_sim.sensors import StateMeasurement

log = logging.getLogger("vehicle_sim")

Vec3 = tuple[float, float, float]
ZERO3: Vec3 = (0.0, 0.0, 0.0)
INF = math.inf
TYPES = ("rotor_efficiency", "servo_stuck", "servo_slow", "meas_dropout", "meas_frozen", "meas_bias",
         "meas_noise", "gps_loss", "gps_degrade", "sensor_fault")
SENSOR_NAMES = ("accel", "gyro", "mag", "baro", "battery", "gps")
#: the modes each sensor fault has (the GPS's off and wrong are gps_loss and gps_degrade)
SENSOR_MODES_OF = {"battery": ("off", "wrong"), "gps": ("stuck",)}
SENSOR_MODES = ("off", "stuck", "wrong")
GPS_TYPES = ("gps_loss", "gps_degrade")
MEAS_CHANNELS = ("pos", "vel", "euler", "rates")


@dataclass
class Failure:
    type: str
    name: str
    t_start: float
    t_end: float
    rotor: tuple[int, ...] = ()
    efficiency: float = 1.0
    axes: tuple[str, ...] = ()
    value: float | None = None
    rate_max: float = INF
    tau: float = 0.0
    vectors: dict[str, Vec3] = field(default_factory=dict)  # bias or σ per channel
    stream: NormalStream | None = None
    active: bool = False
    stuck_at: dict[str, float] = field(default_factory=dict)
    index: int = -1  # the failure's number in its run (scenario entries first, then injected)
    gps: dict[str, Any] = field(default_factory=dict)  # gps_loss / gps_degrade settings
    sensor: str = ""  # sensor_fault: which sensor, its mode and the wrong reading's magnitude
    mode: str = ""
    magnitude: float = math.nan

    def describe(self) -> str:
        if self.type == "rotor_efficiency":
            return f"rotor {'+'.join(map(str, self.rotor))} efficiency {self.efficiency:g}"
        if self.type == "servo_stuck":
            at = ", ".join(f"δ{a} = {v:.3f} rad" for a, v in self.stuck_at.items())
            return f"servo {'+'.join(self.axes)} stuck" + (f" at {at}" if at else "")
        if self.type == "servo_slow":
            return f"servo {'+'.join(self.axes)} slow (rate ≤ {self.rate_max:g} rad/s, τ = {self.tau:g} s)"
        if self.type == "sensor_fault":
            mag = f" {self.magnitude:g}" if self.mode == "wrong" else ""
            return f"{self.type} {self.sensor} {self.mode}{mag}"
        if self.gps:
            return self.type + " " + ", ".join(f"{k} {v}" for k, v in self.gps.items() if k != "type")
        if self.vectors:
            return self.type + " " + ", ".join(f"{k} {tuple(round(x, 4) for x in v)}" for k, v in self.vectors.items())
        return self.type


def parse_failure(n: Node, index: int, seed: int, t_now: float = 0.0) -> Failure:
    """One failure entry (errors name `failures[i].key`, the allowed values and ranges)."""
    typ = n.get_str("type", choices=TYPES)
    common = {"type", "name", "t_start", "t_end", "duration"}
    t0 = n.get_float("t_start", t_now, lo=0.0)
    if "t_end" in n and "duration" in n:
        raise n.error("duration", "give either t_end or duration, not both")
    if "duration" in n:
        t1 = t0 + n.get_float("duration", lo=0.0, lo_open=True)
    else:
        t1 = n.get_float("t_end", INF, lo=0.0)
        if t1 <= t0:
            raise n.error("t_end", f"must be after t_start = {t0:g} s, got {t1:g}")
    name = n.get_str("name", f"{typ}#{index}")
    f = Failure(typ, name, t0, t1, index=index)
    if typ == "rotor_efficiency":
        n.reject_unknown(common | {"rotor", "efficiency"})
        raw = n.raw("rotor", "both")
        if raw == "both":
            f.rotor = (1, 2)
        else:
            f.rotor = (n.get_choice_int("rotor", None, (1, 2)),)
        f.efficiency = n.get_float("efficiency", lo=0.0, hi=1.0)
    elif typ in ("servo_stuck", "servo_slow"):
        extra = {"axis", "value"} if typ == "servo_stuck" else {"axis", "rate_max", "tau"}
        n.reject_unknown(common | extra)
        axis = n.get_str("axis", "both", choices=("cx", "cy", "both"))
        f.axes = ("cx", "cy") if axis == "both" else (axis,)
        if typ == "servo_stuck":
            f.value = n.get_float("value", None, lo=-math.pi / 2, hi=math.pi / 2)
        else:
            if "rate_max" not in n and "tau" not in n:
                raise n.error("rate_max", "servo_slow needs rate_max [rad/s] and/or tau [s]")
            f.rate_max = n.get_float("rate_max", INF, lo=0.0, hi=1000.0, lo_open=True)
            f.tau = n.get_float("tau", 0.0, lo=0.0, hi=100.0)
    elif typ in ("meas_bias", "meas_noise"):
        extra = set(MEAS_CHANNELS) | ({"stream"} if typ == "meas_noise" else set())
        n.reject_unknown(common | extra)
        lo, hi = (-1e3, 1e3) if typ == "meas_bias" else (0.0, 100.0)
        for ch in MEAS_CHANNELS:
            if ch in n:
                f.vectors[ch] = n.get_vec(ch, 3, lo=lo, hi=hi, scalar_ok=True)  # type: ignore[assignment]
        if not f.vectors:
            raise n.error(None, f"{typ} needs at least one of {', '.join(MEAS_CHANNELS)}")
        if typ == "meas_noise":
            f.stream = NormalStream(seed, n.get_str("stream", f"failures[{index}]"))
    elif typ == "gps_loss":
        n.reject_unknown(common | {"silent"})
        f.gps = {"type": typ, "silent": n.get_bool("silent", False)}
    elif typ == "gps_degrade":
        n.reject_unknown(common | {"noise_scale", "offset", "sats", "fix_type"})
        f.gps = {"type": typ, "noise_scale": n.get_float("noise_scale", 10.0, lo=0.0, hi=1000.0),
                 "offset": n.get_vec("offset", 3, (0.0, 0.0, 0.0), lo=-1e4, hi=1e4)}
        if "sats" in n:
            f.gps["sats"] = n.get_int("sats", lo=0, hi=60)
        if "fix_type" in n:
            f.gps["fix_type"] = n.get_choice_int("fix_type", None, (2, 3, 4, 5, 6))
    elif typ == "sensor_fault":
        n.reject_unknown(common | {"sensor", "mode", "magnitude"})
        f.sensor = n.get_str("sensor", choices=SENSOR_NAMES)
        f.mode = n.get_str("mode", choices=SENSOR_MODES_OF.get(f.sensor, SENSOR_MODES))
        f.magnitude = n.get_float("magnitude", WRONG_DEFAULT[f.sensor], lo=-1e4, hi=1e4)
    else:
        n.reject_unknown(common)
    return f


def parse_failures(parent: Node, seed: int, key: str = "failures") -> list[Failure]:
    items = parent.get_list(key)
    return [parse_failure(parent.item(key, i, v), i, seed) for i, v in enumerate(items)]


class FailureSet:
    """The failures of one run and what they do this step (see the module docstring)."""

    def __init__(self, failures: list[Failure], seed: int) -> None:
        self.seed = seed
        self.failures = list(failures)
        self.gain1 = 1.0  # √e of rotor 1 (Ω seen by eqs. 2–3)
        self.gain2 = 1.0
        self.servo_on = False
        self.meas_on = False
        self._held: StateMeasurement | None = None
        self._last_in: StateMeasurement | None = None
        self._last_out: StateMeasurement | None = None
        self._count = len(self.failures)
        self.gps_active: list[dict[str, Any]] = []  # settings of the active GPS failures
        self.gps_changed = False  # gps_active changed since the simulator last read it
        self.sensor_active: dict[str, tuple[str, float]] = {}  # sensor → (mode, magnitude)

    # ---- schedule --------------------------------------------------------------------------
    def update(self, t: float, act: Actuators) -> None:
        """Start and end failures at time t (logged), and refresh what is in effect."""
        changed = False
        for f in self.failures:
            on = f.t_start <= t < f.t_end
            if on != f.active:
                f.active = on
                changed = True
                if on:
                    if f.type == "servo_stuck":
                        f.stuck_at = {a: (f.value if f.value is not None else (act.dx if a == "cx" else act.dy))
                                      for a in f.axes}
                    log.warning("failure injected at t=%.3f s: %s (%s)", t, f.name, f.describe())
                else:
                    log.warning("failure cleared at t=%.3f s: %s", t, f.name)
        if changed:
            self._refresh()

    def _refresh(self) -> None:
        g1 = g2 = 1.0
        servo = meas = False
        for f in self.failures:
            if not f.active:
                continue
            if f.type == "rotor_efficiency":
                s = math.sqrt(f.efficiency)
                if 1 in f.rotor:
                    g1 *= s
                if 2 in f.rotor:
                    g2 *= s
            elif f.type.startswith("servo"):
                servo = True
            elif f.type not in GPS_TYPES and f.type != "sensor_fault":
                meas = True
        gps = [f.gps for f in self.failures if f.active and f.type in GPS_TYPES]
        if gps != self.gps_active:
            self.gps_active = gps
            self.gps_changed = True
        # the last one started wins for a sensor with two faults
        self.sensor_active = {f.sensor: (f.mode, f.magnitude) for f in self.failures
                              if f.active and f.type == "sensor_fault"}
        self.gain1, self.gain2, self.servo_on = g1, g2, servo
        if meas and not self.meas_on:
            self._held = self._last_out  # None: the first sample seen after the onset
        self.meas_on = meas
        self._last_in = None  # recompute the measurement output

    def add(self, f: Failure, t: float, act: Actuators) -> None:
        if any(x.name == f.name for x in self.failures):
            raise ConfigError("<runtime failure>", "name", f"a failure named {f.name!r} exists; clear it first")
        self.failures.append(f)
        self._count += 1
        self.update(t, act)

    def clear(self, which: str | None, t: float) -> list[str]:
        """End failures now (all, or those with this name or type); returns their names."""
        hit = [f for f in self.failures if which is None or f.name == which or f.type == which]
        for f in hit:
            if f.active:
                log.warning("failure cleared at t=%.3f s: %s", t, f.name)
            f.active = False
            self.failures.remove(f)
        if hit:
            self._refresh()
        return [f.name for f in hit]

    @property
    def active(self) -> list[Failure]:
        return [f for f in self.failures if f.active]

    def next_index(self) -> int:
        return self._count

    # ---- effects ---------------------------------------------------------------------------
    def apply_servo(self, act: Actuators, dt: float) -> None:
        """After `act.advance()`: re-solve the slowed axes, hold the stuck ones."""
        for f in self.failures:
            if not f.active:
                continue
            if f.type == "servo_slow":
                tau = max(f.tau, act.lim.servo_tau)
                rate = min(f.rate_max, act.lim.servo_rate_max)
                eh, e1 = math.exp(-0.5 * dt / tau), math.exp(-dt / tau)
                if "cx" in f.axes:
                    act.h_dx = _servo_at(act.p_dx, act.c_dx, 0.5 * dt, eh, tau, rate)
                    act.dx = _servo_at(act.p_dx, act.c_dx, dt, e1, tau, rate)
                if "cy" in f.axes:
                    act.h_dy = _servo_at(act.p_dy, act.c_dy, 0.5 * dt, eh, tau, rate)
                    act.dy = _servo_at(act.p_dy, act.c_dy, dt, e1, tau, rate)
        for f in self.failures:  # stuck wins over slow
            if f.active and f.type == "servo_stuck":
                if "cx" in f.stuck_at:
                    act.dx = act.h_dx = f.stuck_at["cx"]
                if "cy" in f.stuck_at:
                    act.dy = act.h_dy = f.stuck_at["cy"]

    def measurement(self, m: StateMeasurement) -> StateMeasurement:
        """The state measurement as the failures corrupt it (cached per sensor sample)."""
        if not self.meas_on:
            self._last_out = m
            return m
        if m is self._last_in and self._last_out is not None:
            return self._last_out
        self._last_in = m
        act = self.active
        types = {f.type for f in act}
        if self._held is None:
            self._held = m  # the sample at the onset
        held = self._held
        if "meas_dropout" in types:
            out = held
        elif "meas_frozen" in types:
            out = StateMeasurement(m.t, held.pos, held.vel, held.euler, held.rates)
        else:
            ch: dict[str, Any] = {"pos": m.pos, "vel": m.vel, "euler": m.euler, "rates": m.rates}
            for f in act:
                if f.type == "meas_bias":
                    for k, b in f.vectors.items():
                        v = ch[k]
                        ch[k] = (v[0] + b[0], v[1] + b[1], v[2] + b[2])
                elif f.type == "meas_noise" and f.stream is not None:
                    for k in MEAS_CHANNELS:  # fixed order: the stream is reproducible
                        if k in f.vectors:
                            s = f.vectors[k]
                            n0, n1, n2 = f.stream.three()
                            v = ch[k]
                            ch[k] = (v[0] + s[0] * n0, v[1] + s[1] * n1, v[2] + s[2] * n2)
            e = ch["euler"]
            psi = (e[2] + math.pi) % (2.0 * math.pi) - math.pi  # ψ stays in [−π, π)
            out = StateMeasurement(m.t, ch["pos"], ch["vel"], (e[0], e[1], psi), ch["rates"])
            self._held = out
        self._last_out = out
        return out
