"""The limits every incoming value is checked against, in one place (docs/mavlink.md, "Bad input").

Why one table: a value the vehicle cannot represent or fly must be refused where it enters,
with a reason that names the field and the limit, not discovered later by an encoder that
cannot pack it (a home 10,000 km up overflowed GLOBAL_POSITION_INT.relative_alt and killed the
autopilot) or by a ground station that cannot download what was stored. Two kinds of limit:

- fixed ones (`LIMITS`): what the wire and the geodesy can hold (latitude ±90°, int32 fields)
  and hard ceilings far above anything this airframe flies (a speed of 100 m/s). Below the
  ceiling, the parameter maxima apply as the commander has them (a cruise speed above
  MPC_XY_VEL_MAX is clamped, as PX4 does);
- the vehicle's reach (`Reach`), from its parameters: a new home within MIS_DIST_MAX
  horizontally and MIS_ALT_MAX vertically of where the vehicle is now, an offboard position of
  home, so a Return is never sent 10,000 km away. (Rally points get the fixed limits only: they
  are kept and served, not flown to.)

Every check returns None (fine) or the reason as text; the handlers turn it into
MAV_RESULT_DENIED / a MISSION_ACK error plus a STATUSTEXT. NaN is "unset" in MAVLink and is not
judged here: each handler decides what unset means.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

INT32_MIN, INT32_MAX = -(2**31), 2**31 - 1


@dataclass(frozen=True, slots=True)
class Limit:
    """A closed range for one kind of field (`unit` in ASCII: it goes into STATUSTEXT)."""

    name: str
    lo: float
    hi: float
    unit: str
    why: str

    def check(self, v: float, what: str | None = None) -> str | None:
        """None if `v` is finite and within [lo, hi], else the reason naming `what` (the field)."""
        if math.isfinite(v) and self.lo <= v <= self.hi:
            return None
        return (f"{what or self.name} {v:g}{self.unit_sep} not in "
                f"[{_num(self.lo)}, {_num(self.hi)}]{self.unit_sep}")

    @property
    def unit_sep(self) -> str:
        return f" {self.unit}" if self.unit else ""


def _num(v: float) -> str:
    """A limit as text: exact for the int32 bounds, short for the rest."""
    return f"{v:.10g}"


LAT = Limit("latitude", -90.0, 90.0, "deg", "WGS84")
LON = Limit("longitude", -180.0, 180.0, "deg", "WGS84")
#: Dead Sea shore to far above any terrain; int32 mm fields hold ±2147 km
ALT_AMSL = Limit("altitude AMSL", -1000.0, 20000.0, "m", "below the lowest ground, above any flight")
SPEED = Limit("speed", 0.0, 100.0, "m/s", "hard ceiling; below it the MPC_*_VEL_MAX clamp applies")
VEL = Limit("velocity", -100.0, 100.0, "m/s", "each component; the stream retimer fits the rest")
ACC = Limit("acceleration", -100.0, 100.0, "m/s^2", "each component, about 10 g")
YAW = Limit("yaw", -2.0 * math.pi, 2.0 * math.pi, "rad", "one turn either way (−π..π or 0..2π)")
YAW_RATE = Limit("yaw rate", -20.0, 20.0, "rad/s", "far above the attitude loop's reach")
RADIUS = Limit("orbit radius", -100000.0, 100000.0, "m", "MIS_DIST_MAX's own maximum")
ANGLE = Limit("orbit angle", -2000.0 * math.pi, 2000.0 * math.pi, "rad", "1000 turns (0 = forever)")
#: MISSION_ITEM_INT carries local x/y as metres·1e4 in int32
LOCAL_XY = Limit("local x/y", INT32_MIN * 1e-4, INT32_MAX * 1e-4, "m", "MISSION_ITEM_INT x/y: m·1e4 in int32")
#: x/y of an item that is not a position (param5/6) travel as int32 in MISSION_ITEM_INT
PARAM_XY = Limit("param5/6", float(INT32_MIN), float(INT32_MAX), "", "int32 in MISSION_ITEM_INT")
#: z of any item (altitude or param7): int32 millimetres where it becomes a position
ITEM_Z = Limit("z / param7", -100000.0, 100000.0, "", "an altitude in m ends in int32 mm fields")

LIMITS: tuple[Limit, ...] = (LAT, LON, ALT_AMSL, SPEED, VEL, ACC, YAW, YAW_RATE, RADIUS, ANGLE,
                             LOCAL_XY, PARAM_XY, ITEM_Z)


@dataclass(frozen=True, slots=True)
class Reach:
    """How far from the vehicle (or home) a commanded point may be: MIS_DIST_MAX [m]
    horizontally, MIS_ALT_MAX [m] vertically."""

    dist_max: float
    alt_max: float

    @classmethod
    def of(cls, params) -> Reach:
        """From a parameter registry (`autopilot.params.ParamRegistry`)."""
        return cls(params.get_float("MIS_DIST_MAX"), params.get_float("MIS_ALT_MAX"))

    def check(self, what: str, point: Sequence[float], ref: Sequence[float], ref_name: str) -> str | None:
        """`point` and `ref` local (x, y, z) [m]: None when within reach, else the reason."""
        d = math.hypot(point[0] - ref[0], point[1] - ref[1])
        if not d <= self.dist_max:
            return f"{what} {d:.0f} m from {ref_name} > MIS_DIST_MAX {self.dist_max:g} m"
        dz = point[2] - ref[2]
        if not abs(dz) <= self.alt_max:
            return f"{what} {dz:+.0f} m from {ref_name}'s altitude, beyond MIS_ALT_MAX {self.alt_max:g} m"
        return None


def lat_lon(lat: float, lon: float, what: str) -> str | None:
    """A latitude/longitude pair in degrees."""
    return LAT.check(lat, f"{what} latitude") or LON.check(lon, f"{what} longitude")


def first(*reasons: str | None) -> str | None:
    """The first refusal of several checks (None when all pass)."""
    for r in reasons:
        if r is not None:
            return r
    return None


def optional(limit: Limit, v: float | None, what: str | None = None) -> str | None:
    """`limit.check` for a value that may be unset (None or NaN)."""
    if v is None or math.isnan(v):
        return None
    return limit.check(v, what)


def vector(limit: Limit, v: Sequence[float] | None, what: str) -> str | None:
    """Every component of a vector that may be unset (None)."""
    if v is None:
        return None
    for c, axis in zip(v, "xyz", strict=False):
        r = optional(limit, c, f"{what} {axis}")
        if r is not None:
            return r
    return None


def limits_table() -> str:
    """The fixed limits as a markdown table (docs/generate.py: docs/mavlink.md)."""
    rows = ["| field | min | max | unit | why |", "|---|---|---|---|---|"]
    for lim in LIMITS:
        rows.append(f"| {lim.name} | {_num(lim.lo)} | {_num(lim.hi)} | {lim.unit} | {lim.why} |")
    return "\n".join(rows) + "\n"
