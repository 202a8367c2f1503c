"""`disturb ...`: disturbances and failures injected into the running simulation (the
simulator's component on the simulator port, `gcs_tools.client.SimComponent`)."""

from __future__ import annotations

import math

from gcs_tools.cli.common import CliError
from gcs_tools.client import SimComponent


def _sim(a) -> SimComponent:
    host, _, port = a.sim.rpartition(":")
    try:
        return SimComponent(host or "127.0.0.1", int(port), a.sysid)
    except ValueError:
        raise CliError(f"--sim {a.sim!r}: expected HOST:PORT") from None


PAPER_F = (1.0, -1.0, -1.0)  # F̄ext amplitudes (docs/model.md), NWU (1, 1, 1) in NED signs
PAPER_G = (0.3, -0.3, -0.5)  # Γ̄ext amplitudes (0.3, 0.3, 0.5), FRD signs


#: `disturb failure TYPE` → the command's param1 (vehicle_sim.failure_command)
FAILURE_TYPES = {"rotor": 1, "servo-stuck": 2, "servo-slow": 3, "dropout": 4, "frozen": 5,
                 "bias": 6, "noise": 7, "gps-loss": 8, "gps-degrade": 9, "sensor": 10}
FAILURE_CHANNELS = (("pos", 1, 1.0), ("vel", 2, 1.0), ("euler", 3, math.pi / 180.0),
                    ("rates", 4, math.pi / 180.0))  # --flag, param2, CLI unit → SI (deg → rad)


def failure_sends(a) -> list[tuple]:
    """`disturb failure TYPE` / `failure-off [WHICH]` → "inject failure" param1..param7 tuples
    (one per measurement channel for bias and noise). Raises CliError on bad input."""
    nan = math.nan
    delay = a.delay if a.delay is not None else nan
    dur = a.duration if a.duration is not None else nan
    if a.kind == "failure-off":
        return [(0, *_failure_selector(a.which), nan, nan, nan, nan)]
    if a.which not in FAILURE_TYPES:
        got = f" {a.which!r}" if a.which else ""
        raise CliError(f"disturb failure needs a TYPE{got}: one of {', '.join(FAILURE_TYPES)}")
    k = FAILURE_TYPES[a.which]
    if a.which == "rotor":
        if a.efficiency is None:
            raise CliError("disturb failure rotor needs --efficiency E (0..1: thrust and drag × E)")
        rotor = {"1": 1, "2": 2, "both": 0}[a.rotor]
        return [(k, rotor, a.efficiency, nan, nan, delay, dur)]
    axis = {"cx": 1, "cy": 2, "both": 0}[a.axis]
    if a.which == "servo-stuck":
        ang = math.radians(a.angle) if a.angle is not None else nan
        return [(k, axis, ang, nan, nan, delay, dur)]
    if a.which == "servo-slow":
        if a.rate_max is None and a.tau is None:
            raise CliError("disturb failure servo-slow needs --rate-max DEG/S and/or --tau S")
        rate = math.radians(a.rate_max) if a.rate_max is not None else nan
        return [(k, axis, rate, a.tau if a.tau is not None else nan, nan, delay, dur)]
    if a.which in ("dropout", "frozen"):
        return [(k, nan, nan, nan, nan, delay, dur)]
    if a.which == "gps-loss":
        return [(k, 1.0 if a.silent else 0.0, nan, nan, nan, delay, dur)]
    if a.which == "sensor":
        from simlink.failure_link import SENSOR_MODES, SENSORS

        if a.sensor is None or a.mode is None:
            raise CliError("disturb failure sensor needs --sensor (accel, gyro, mag, baro, battery) "
                           "and --mode (off, stuck, wrong)")
        mag = a.magnitude if a.magnitude is not None else nan
        return [(k, SENSORS.index(a.sensor) + 1, SENSOR_MODES.index(a.mode) + 1, mag, nan, delay, dur)]
    if a.which == "gps-degrade":
        off = a.pos if a.pos is not None else (nan, nan, nan)
        return [(k, a.noise_scale if a.noise_scale is not None else nan, *off, delay, dur)]
    sends = []
    for flag, ch, unit in FAILURE_CHANNELS:
        v = getattr(a, flag)
        if v is not None:
            sends.append((k, ch, *(unit * x for x in v), delay, dur))
    if not sends:
        raise CliError(f"disturb failure {a.which} needs --pos, --vel, --euler and/or --rates")
    return sends


def _failure_selector(which: str | None) -> tuple[float, float]:
    """failure-off WHICH → (param2 number, param3 type): ``#N``/``N``/``TYPE#N`` one failure,
    a TYPE (CLI or simulator name) all of that type, nothing or ``all`` every failure."""
    from simlink.failure_link import TYPE_OF_KIND

    nan = math.nan
    if which is None or which == "all":
        return nan, nan
    head, _, num = which.rpartition("#")
    if num.isdigit() and (not head or head in TYPE_OF_KIND):
        return float(num), nan
    if which.isdigit():
        return float(which), nan
    if which in FAILURE_TYPES:
        return nan, float(FAILURE_TYPES[which])
    if which in TYPE_OF_KIND[1:]:
        return nan, float(TYPE_OF_KIND.index(which))
    raise CliError(f"disturb failure-off {which!r}: expected #N (the number the simulator "
                   f"gave), a TYPE ({', '.join(FAILURE_TYPES)}) or nothing for all")


def cmd_disturb(a) -> int:
    from simlink import injection as inj

    nan = math.nan
    if a.kind in ("failure", "failure-off"):
        sends = failure_sends(a)
        sim = _sim(a)
        try:
            for s in sends:
                print(sim.failure(*s) or "accepted")
        finally:
            sim.close()
        return 0
    if a.which is not None:
        raise CliError(f"disturb {a.kind} takes no TYPE argument (got {a.which!r})")
    dur = a.duration if a.duration is not None else nan
    delay = a.delay if a.delay is not None else nan
    sends: list[tuple] = []
    k = a.kind
    if k in ("force", "force-sine"):
        v = (a.north, a.east, a.down)
        sends.append((inj.FORCE_STEP if k == "force" else inj.FORCE_SINE, *v,
                      a.freq if k == "force-sine" else nan, dur, delay))
    elif k in ("torque", "torque-sine"):
        v = (a.roll, a.pitch, a.yaw)
        sends.append((inj.TORQUE_STEP if k == "torque" else inj.TORQUE_SINE, *v,
                      a.freq if k == "torque-sine" else nan, dur, delay))
    elif k == "wind":
        # meteorological: wind FROM `direction` blows towards direction + 180°
        d = math.radians(a.direction)
        v = (-a.speed * math.cos(d), -a.speed * math.sin(d), -a.up)
        sends.append((inj.WIND, *v, nan, dur, delay))
    elif k == "gust":
        sz = a.sigma_z if a.sigma_z is not None else 0.3 * a.sigma
        sends.append((inj.GUST, a.sigma, a.sigma, sz, a.length, dur, delay))
    elif k == "paper":
        if not a.moment_only:
            sends.append((inj.PAPER_FORCE, *(a.scale * x for x in PAPER_F), a.omega, dur, delay))
        if not a.force_only:
            sends.append((inj.PAPER_MOMENT, *(a.scale * x for x in PAPER_G), a.omega, dur, delay))
    elif k == "off":
        sends.append((inj.OFF, 1.0 if a.all else 0.0, 0.0, 0.0, nan, nan, nan))
    sim = _sim(a)
    try:
        for s in sends:
            text = sim.disturb(*s)
            print(text or "accepted")
    finally:
        sim.close()
    return 0
