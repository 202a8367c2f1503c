"""The simulator component's "inject failure" command: COMMAND_LONG ``MAV_CMD_USER_2`` (31011)
turned into `Simulator.inject_failure` / `Simulator.clear_failure` calls (`vehicle_sim.failures`).

Why a second command beside "inject disturbance" (``MAV_CMD_USER_1``, `vehicle_sim.injection`):
a disturbance is an external force on a healthy vehicle, a failure breaks the vehicle itself (a
rotor, a servo, the state measurement), and the autopilot's failsafes must meet both while it
flies. Vectors are in MAVLink frames (NED world for position and velocity, FRD body for rates,
NED/FRD Euler angles) and converted to the simulator's NWU/FLU here.

=======  ==================================================================================
param1   type: 0 clear, 1 rotor efficiency, 2 servo stuck, 3 servo slow, 4 measurement
         dropout, 5 frozen measurement, 6 measurement bias, 7 measurement noise burst,
         8 GPS loss, 9 GPS degradation, 10 sensor fault
param2   clear: the failure number N (``#N`` in the replies; NaN = any); rotor efficiency:
         rotor 1 (upper), 2 (lower), 0/NaN both; servo: axis 1 = δcx, 2 = δcy, 0/NaN both;
         bias / noise: channel 1 pos [m], 2 vel [m/s], 3 euler [rad], 4 rates [rad/s];
         GPS loss: 1 = silent (no HIL_GPS), 0/NaN = NO_FIX messages; GPS degradation:
         noise scale (NaN = 10); sensor fault: 1 accel, 2 gyro, 3 mag, 4 baro, 5 battery, 6 GPS
param3   clear: the type 1..7 to clear (NaN = any; with param2 NaN too: every failure, the
         scenario's included); rotor efficiency: e in [0, 1] (thrust and drag torque × e);
         servo stuck: the angle [rad] in [−π/2, π/2] (NaN = where the servo is);
         servo slow: rate limit [rad/s] in (0, 1000] (NaN = the servo's own);
         bias / noise: x component (bias in [−1e3, 1e3]; σ in [0, 100]);
         GPS degradation: position jump north [m] (param4 east, param5 down; NaN = 0);
         sensor fault: 1 off, 2 stuck, 3 wrong (battery: 1 or 3; GPS: 2)
param4   servo slow: lag τ [s] in [0, 100] (NaN = the servo's own); bias / noise: y;
         sensor fault: the wrong reading's magnitude (NaN = `sensor_faults.WRONG_DEFAULT`);
         clear of type 10: the sensor 1..6 (NaN = every sensor fault)
param5   bias / noise: z
param6   start delay [s] after the simulated time the command arrives (NaN = 0)
param7   duration [s] (NaN or 0 = until cleared)
=======  ==================================================================================

Types 4 and 5 take no values (param2..param5 are ignored). Noise σ are per axis and sign-free
(the NED ↔ NWU flip does not change them). The reply is a COMMAND_ACK (ACCEPTED, or DENIED with
a STATUSTEXT saying which parameter is wrong and its allowed range) and a STATUSTEXT naming the
failure, its number and the simulated time it starts; the simulator's log says
``failure injected at t=… s`` when it acts and ``failure cleared at t=… s`` when it ends.
"""

from __future__ import annotations

import logging
import math

# the type numbers are the link's contract (simlink.failure_link): the autopilot sends them too
from simlink.failure_link import (
    CLEAR,
    GPS_DEGRADE,
    GPS_LOSS,
    MEAS_BIAS,
    MEAS_DROPOUT,  # noqa: F401  (re-exported: the tests name them here)
    MEAS_FROZEN,  # noqa: F401
    MEAS_NOISE,
    ROTOR_EFFICIENCY,
    SENSOR_FAULT,
    SENSOR_MODES,
    SENSORS,
    SERVO_SLOW,
    SERVO_STUCK,
    TYPE_OF_KIND,
)
from simlink.frames import vec_flip
from vehicle_sim.schema import ConfigError

log = logging.getLogger(__name__)

CHANNELS = ("pos", "vel", "euler", "rates")  # param2 = 1..4 for bias / noise
AXES = ("both", "cx", "cy")  # param2 = 0 (or NaN), 1, 2 for the servo failures
BIAS_LIMIT = 1e3
NOISE_LIMIT = 100.0


class FailureRefused(ValueError):
    """A failure command with a bad value (the reply says DENIED and this text)."""


def _given(v: float) -> bool:
    return not math.isnan(v)


def _int_choice(v: float, what: str, choices: tuple[int, ...], nan_ok: bool) -> int | None:
    if math.isnan(v):
        if nan_ok:
            return None
        raise FailureRefused(f"{what} is required ({', '.join(map(str, choices))})")
    if not (math.isfinite(v) and v == int(v) and int(v) in choices):
        raise FailureRefused(f"{what} {v:g} is not one of {', '.join(map(str, choices))}")
    return int(v)


def _in(v: float, what: str, lo: float, hi: float, lo_open: bool = False) -> float:
    ok = math.isfinite(v) and (v > lo if lo_open else v >= lo) and v <= hi
    if not ok:
        raise FailureRefused(f"{what} {v:g} must be in {'(' if lo_open else '['}{lo:g}, {hi:g}]")
    return v


class FailureCommand:
    """Turns "inject failure" commands into failures of a `Simulator` (see the module doc)."""

    def __init__(self, sim) -> None:
        self.sim = sim

    def spec(self, kind: int, p: tuple[float, ...]) -> dict:
        """The `failures` list entry for type `kind` from param2..param7 (raises FailureRefused)."""
        if not 0 < kind < len(TYPE_OF_KIND):
            raise FailureRefused(f"type {kind} is not one of 0..{len(TYPE_OF_KIND) - 1} ({', '.join(TYPE_OF_KIND)})")
        typ = TYPE_OF_KIND[kind]
        delay = 0.0 if math.isnan(p[4]) else _in(p[4], "param6 delay [s]", 0.0, 1e6)
        dur = 0.0 if math.isnan(p[5]) else _in(p[5], "param7 duration [s]", 0.0, 1e6)
        spec: dict = {"type": typ, "t_start": self.sim.t + delay}
        if dur > 0:
            spec["duration"] = dur
        if kind == ROTOR_EFFICIENCY:
            r = _int_choice(p[0], "param2 rotor", (0, 1, 2), nan_ok=True)
            spec["rotor"] = "both" if not r else r
            if not _given(p[1]):
                raise FailureRefused("param3 efficiency is required, in [0, 1]")
            spec["efficiency"] = _in(p[1], "param3 efficiency", 0.0, 1.0)
        elif kind in (SERVO_STUCK, SERVO_SLOW):
            a = _int_choice(p[0], "param2 axis (1 = cx, 2 = cy, 0 = both)", (0, 1, 2), nan_ok=True)
            spec["axis"] = AXES[a or 0]
            if kind == SERVO_STUCK:
                if _given(p[1]):
                    spec["value"] = _in(p[1], "param3 angle [rad]", -math.pi / 2, math.pi / 2)
            else:
                if not (_given(p[1]) or _given(p[2])):
                    raise FailureRefused("servo slow needs param3 rate limit [rad/s] and/or "
                                         "param4 lag [s]")
                if _given(p[1]):
                    spec["rate_max"] = _in(p[1], "param3 rate limit [rad/s]", 0.0, 1000.0, lo_open=True)
                if _given(p[2]):
                    spec["tau"] = _in(p[2], "param4 lag [s]", 0.0, 100.0)
        elif kind in (MEAS_BIAS, MEAS_NOISE):
            c = _int_choice(p[0], "param2 channel (1 pos, 2 vel, 3 euler, 4 rates)", (1, 2, 3, 4),
                            nan_ok=False)
            vec = tuple(0.0 if math.isnan(v) else v for v in p[1:4])
            if kind == MEAS_BIAS:
                for i, v in enumerate(vec):
                    _in(v, f"param{3 + i} bias", -BIAS_LIMIT, BIAS_LIMIT)
                # NED world (pos, vel) / FRD body (rates) / NED Euler → NWU/FLU: (x, −y, −z)
                spec[CHANNELS[c - 1]] = list(vec_flip(vec))  # type: ignore[arg-type]
            else:
                for i, v in enumerate(vec):
                    _in(v, f"param{3 + i} noise sigma", 0.0, NOISE_LIMIT)
                spec[CHANNELS[c - 1]] = list(vec)  # σ per axis: sign-free
                spec["stream"] = f"inject failure {self.sim.failures.next_index()}"
        elif kind == GPS_LOSS:
            spec["silent"] = _int_choice(p[0], "param2 silent (1: no HIL_GPS, 0: NO_FIX)", (0, 1), nan_ok=True) == 1
        elif kind == GPS_DEGRADE:
            if _given(p[0]):
                spec["noise_scale"] = _in(p[0], "param2 noise scale", 0.0, 1000.0)
            off = tuple(0.0 if math.isnan(v) else v for v in p[1:4])
            for i, v in enumerate(off):
                _in(v, f"param{3 + i} offset [m]", -1e4, 1e4)
            spec["offset"] = list(vec_flip(off))  # type: ignore[arg-type]  # NED → NWU
        elif kind == SENSOR_FAULT:
            sensor = _int_choice(p[0], "param2 sensor (1 accel, 2 gyro, 3 mag, 4 baro, 5 battery, 6 gps)",
                                 tuple(range(1, len(SENSORS) + 1)), nan_ok=False)
            modes = {"battery": (1, 3), "gps": (2,)}.get(SENSORS[sensor - 1], (1, 2, 3))  # type: ignore[index]
            mode = _int_choice(p[1], "param3 mode (1 off, 2 stuck, 3 wrong)", modes, nan_ok=False)
            spec["sensor"] = SENSORS[sensor - 1]  # type: ignore[index]
            spec["mode"] = SENSOR_MODES[mode - 1]  # type: ignore[index]
            if _given(p[2]):
                spec["magnitude"] = _in(p[2], "param4 magnitude", -1e4, 1e4)
        return spec

    def apply(self, kind: int, p: tuple[float, ...]) -> str:
        """Inject (kind 1..7) or clear (kind 0); returns what was done (for the STATUSTEXT)."""
        sim = self.sim
        if kind == CLEAR:
            return self._clear(p)
        spec = self.spec(kind, p)
        try:
            name = sim.inject_failure(spec)
        except ConfigError as e:  # the schema's own checks (e.g. an unknown combination)
            raise FailureRefused(str(e).replace("<runtime failure>: ", "")) from None
        f = next(x for x in sim.failures.failures if x.name == name)
        end = f" for {f.t_end - f.t_start:g} s" if math.isfinite(f.t_end) else ""
        d = f.describe()
        d = d[len(f.type):].lstrip() if d.startswith(f.type) else d
        what = f"failure #{f.index} {f.type}" + (f": {d}" if d else "") + f" from t={f.t_start:.3f} s{end}"
        log.info("%s (command at t=%.3f s)", what, sim.t)
        return what

    def _clear(self, p: tuple[float, ...]) -> str:
        sim = self.sim
        fs = sim.failures
        number: int | None = None
        if _given(p[0]):
            if not (math.isfinite(p[0]) and p[0] == int(p[0]) and p[0] >= 0):
                raise FailureRefused(f"param2 failure number {p[0]:g} must be an integer >= 0")
            number = int(p[0])
        kind = _int_choice(p[1], "param3 type", tuple(range(1, len(TYPE_OF_KIND))), nan_ok=True)
        sensor = None
        if kind == SENSOR_FAULT:  # param4: which sensor's fault (NaN: all)
            s = _int_choice(p[2], "param4 sensor", tuple(range(1, len(SENSORS) + 1)), nan_ok=True)
            sensor = None if s is None else SENSORS[s - 1]
        hit = [f for f in fs.failures
               if (number is None or f.index == number) and (kind is None or f.type == TYPE_OF_KIND[kind])
               and (sensor is None or f.sensor == sensor)]
        if not hit:
            if number is None and kind is None:
                return "no failures to clear"
            have = ", ".join(f"#{f.index} {f.name}" for f in fs.failures) or "none"
            sel = f"#{number}" if number is not None else TYPE_OF_KIND[kind or 0] + (f" {sensor}" if sensor else "")
            raise FailureRefused(f"no failure {sel} (failures: {have})")
        names: list[str] = []
        for f in hit:
            names += sim.clear_failure(f.name)
        what = f"failures cleared at t={sim.t:.3f} s: " + ", ".join(names)
        log.info("%s", what)
        return what
