"""Trajectories for ``coax-gcs traj``: circle, figure8, helix, line and a CSV table, as NED
setpoints with position, velocity and acceleration feed-forward.

The curves themselves are the scenario references of `gcs_tools.references` (C² paths along a
smooth-step phase, natural cubic splines for tables), built in the internal NWU frame and
started at the vehicle's position; this module only chooses their parameters from the CLI's
options and converts each sample to what SET_POSITION_TARGET_LOCAL_NED carries (NED position,
velocity, acceleration, yaw clockwise from north) through `simlink.frames`.

CSV files (``traj csv FILE``): a header row naming the columns ``t, x, y, z`` and optionally
``yaw``; t [s] from 0, strictly increasing; x north [m], y east [m], z altitude above home [m]
(up, as people write it); yaw [deg] clockwise from north. With ``relative`` the path is shifted so
that its first point is where the vehicle is.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from typing import Protocol

from gcs_tools.references import Curve, Phase, Table, Waypoints, Yaw, line_limits
from gcs_tools.tracking import TrackingStats, TrajectoryError
from simlink.frames import vec_flip

Vec3 = tuple[float, float, float]


class _Ref(Protocol):
    """What a reference sample gives here (the scenario references' `Reference`, NWU)."""

    pos: Vec3
    vel: Vec3
    acc: Vec3
    yaw: float


class _Sampled(Protocol):
    def sample(self, t: float) -> _Ref: ...


@dataclass(frozen=True)
class Setpoint:
    """One NED setpoint: position [m], velocity [m/s], acceleration [m/s²], yaw [rad] (NED)."""

    pos: Vec3
    vel: Vec3
    acc: Vec3
    yaw: float


@dataclass
class NedTrajectory:
    """A NWU reference sampled as NED setpoints; `duration` is the streaming time [s], the path
    starts and ends at rest, and `lead_in` [s] is its ramp from rest (tracking is measured after
    it)."""

    ref: _Sampled
    duration: float
    name: str
    lead_in: float = 0.0

    def sample(self, t: float) -> Setpoint:
        r = self.ref.sample(min(max(t, 0.0), self.duration))
        # NWU → NED: (x, y, z) → (x, −y, −z); ψ about z up → ψ_ned = −ψ
        return Setpoint(vec_flip(r.pos), vec_flip(r.vel), vec_flip(r.acc), -r.yaw)


def _positive(name: str, v: float) -> float:
    if not (math.isfinite(v) and v > 0):
        raise TrajectoryError(f"--{name} must be a positive number, got {v!r}")
    return v


@dataclass(frozen=True)
class RampedPhase:
    """s(t) with ṡ rising 0 → 1 over `ramp` (gcs_tools.references.Phase) and falling back
    1 → 0 over the last `ramp` before `end`, both smooth steps: the curve starts *and* ends at
    rest on the path, so the hand-over to Hold (or a slowed stream, which runs late) never leaves
    it. After the fall w = (t − t1)/T: ṡ = 1 − (3w² − 2w³), s̈ = −6w(1 − w)/T."""

    ramp: float
    end: float

    def eval(self, t: float) -> tuple[float, float, float]:
        T = self.ramp
        t1 = self.end - T
        if t <= t1:
            return Phase(0.0, T).eval(t)
        s1 = t1 - 0.5 * T  # s at the start of the fall (after the rise, s = t − T/2)
        w = min(t - t1, T) / T
        return (s1 + T * (w - w ** 3 + 0.5 * w ** 4), 1.0 - w * w * (3.0 - 2.0 * w),
                -6.0 * w * (1.0 - w) / T if t < self.end else 0.0)


def _ramp(period: float, duration: float) -> float:
    """Phase ramp time (in, and out again at the end): half a period (so the centripetal demand
    grows smoothly), ≤ 1/3 of the run."""
    return min(max(1.0, 0.5 * period), duration / 3.0)


def curve(kind: str, start_ned: Vec3, yaw_ned: float, radius: float, period: float,
          duration: float, climb: float = 0.0) -> NedTrajectory:
    """circle / figure8 / helix starting at the vehicle's position (NED), keeping its heading."""
    _positive("radius", radius)
    _positive("period", period)
    _positive("duration", duration)
    if not math.isfinite(climb) or abs(climb) > 5.0:
        raise TrajectoryError(f"--climb must be in [-5, 5] m/s, got {climb!r}")
    start = vec_flip(start_ned)
    omega = 2.0 * math.pi / period  # one turn (one figure-eight) per period of s
    k = {"circle": "circle", "helix": "helix", "figure8": "lemniscate"}.get(kind)
    if k is None:
        raise TrajectoryError(f"unknown curve {kind!r}")
    ramp = _ramp(period, duration)
    ref = Curve(k, start, radius, omega, climb=climb, phase=RampedPhase(ramp, duration),
                yaw=Yaw(-yaw_ned))
    return NedTrajectory(ref, duration, kind, lead_in=ramp)


def line(start_ned: Vec3, end_ned: Vec3, yaw_ned: float, speed: float,
         duration: float | None = None) -> NedTrajectory:
    """Rest-to-rest straight line (guidance's smooth trapezoid) from the vehicle to a point."""
    _positive("speed", speed)
    lim = line_limits(speed)
    wp = Waypoints.plan([vec_flip(start_ned), vec_flip(end_ned)], 0.0, lim, Yaw(-yaw_ned))
    t_end = wp.traj.t_end
    return NedTrajectory(wp, duration if duration is not None else t_end, "line")


def from_csv(path: str, start_ned: Vec3 | None = None) -> NedTrajectory:
    """A CSV table (see module doc); `start_ned` given = shift the path to start there."""
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            rows = list(csv.reader(fh))
    except OSError as e:
        raise TrajectoryError(f"{path}: cannot read: {e.strerror}") from None
    rows = [r for r in rows if r and not r[0].lstrip().startswith("#")]
    if not rows:
        raise TrajectoryError(f"{path}: empty file")
    head = [h.strip().lower() for h in rows[0]]
    for need in ("t", "x", "y", "z"):
        if need not in head:
            raise TrajectoryError(f"{path}: line 1: header must name columns t, x, y, z[, yaw]; "
                                  f"missing {need!r}")
    idx = {k: head.index(k) for k in ("t", "x", "y", "z", "yaw") if k in head}
    cols: dict[str, list[float]] = {k: [] for k in idx}
    for n, r in enumerate(rows[1:], start=2):
        try:
            vals = {k: float(r[i]) for k, i in idx.items()}
        except (ValueError, IndexError):
            raise TrajectoryError(f"{path}: line {n}: expected numbers in columns "
                                  f"{', '.join(idx)}") from None
        if not all(math.isfinite(v) for v in vals.values()):
            raise TrajectoryError(f"{path}: line {n}: non-finite value")
        if cols["t"] and vals["t"] <= cols["t"][-1]:
            raise TrajectoryError(f"{path}: line {n}: t = {vals['t']:g} is not after "
                                  f"{cols['t'][-1]:g} (t must increase)")
        for k, v in vals.items():
            cols[k].append(v)
    if len(cols["t"]) < 2:
        raise TrajectoryError(f"{path}: needs at least 2 rows of data")
    # to NWU (x north, y west, z up): y_nwu = −east; yaw_nwu = −yaw_ned
    x, y, z = cols["x"], [-v for v in cols["y"]], cols["z"]
    if start_ned is not None:
        s = vec_flip(start_ned)
        dx, dy, dz = s[0] - x[0], s[1] - y[0], s[2] - z[0]
        x, y, z = [v + dx for v in x], [v + dy for v in y], [v + dz for v in z]
    columns = [x, y, z]
    if "yaw" in cols:
        columns.append(_unwrap([-math.radians(v) for v in cols["yaw"]]))
    t0 = cols["t"][0]
    ts = [t - t0 for t in cols["t"]]
    return NedTrajectory(Table.fit(ts, columns), ts[-1], "csv")


def _unwrap(a: list[float]) -> list[float]:
    out = [a[0]]
    for v in a[1:]:
        d = (v - out[-1] + math.pi) % (2.0 * math.pi) - math.pi
        out.append(out[-1] + d)
    return out


class PathTracking:
    """The tracking figures of a `traj` flight, measured after the path's lead-in.

    On time (`along_path` False) the error is against the stream at the same time; a stream the
    vehicle slows (``--force``) runs late by design, so then the error is the distance to the
    nearest point of the path (how far off the path the vehicle is, not how late)."""

    def __init__(self, traj: NedTrajectory, along_path: bool = False, step: float = 0.01) -> None:
        self.traj = traj
        self.along_path = along_path
        self.stats = TrackingStats()
        self._pts: list[Vec3] = []
        if along_path:
            n = max(1, int(math.ceil(traj.duration / step)))
            self._pts = [traj.sample(min(k * step, traj.duration)).pos for k in range(n + 1)]

    def add(self, t: float, pos: Vec3) -> None:
        """A vehicle position (NED) at stream time t [s]."""
        if t < self.traj.lead_in:
            return
        if self.along_path:
            self.stats.add(pos, min(self._pts, key=lambda q: math.dist(q, pos)))
        elif t <= self.traj.duration:
            self.stats.add(pos, self.traj.sample(t).pos)
