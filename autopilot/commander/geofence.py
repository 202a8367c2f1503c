"""Geofence: inclusion/exclusion polygons and circles from MAVLink fence items, a maximum height
above home and a maximum horizontal distance from home.

Why here, as pure logic: the commander refuses a target outside the fence when it is GIVEN
(go-to, offboard setpoint, mission item), and the failsafe table checks the vehicle's position
against the same object every few ticks, so a breach by drift (wind) is caught in the air.

Fence items (mission_type FENCE, as the MAVLink mission protocol carries them):

- ``MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION`` / ``..._EXCLUSION``: one item per vertex,
  param1 = the polygon's vertex count (≥ 3), consecutive items form one polygon; for inclusion
  polygons param2 = the inclusion group.
- ``MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION`` / ``..._EXCLUSION``: param1 = radius [m] (> 0);
  param2 = the inclusion group for inclusion circles.
- ``MAV_CMD_NAV_FENCE_RETURN_POINT``: kept (at most one), not used for Return (home is).

x/y are latitude/longitude in degE7 for global frames (converted around the geodetic origin),
metres north/east for MAV_FRAME_LOCAL_NED; altitude is ignored (the vertical limit is the
parameter GF_MAX_VER_DIST).

Semantics (the MAVLink fence definition): the vehicle must be inside ALL inclusion zones of one
group and inside at least one group (if there are inclusion zones at all), and outside every
exclusion zone. A parameter limit of 0 is off.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from pymavlink.dialects.v20 import common as mavlink

from autopilot.geo import GeoOrigin, from_deg_e7

from .mission import GLOBAL_FRAMES, LOCAL_FRAMES, MissionItem, frame_name

M = mavlink
Vec2 = tuple[float, float]
Vec3 = tuple[float, float, float]

POLY_INCL = M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION
POLY_EXCL = M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION
CIRCLE_INCL = M.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION
CIRCLE_EXCL = M.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION
RETURN_POINT = M.MAV_CMD_NAV_FENCE_RETURN_POINT
FENCE_COMMANDS = frozenset({POLY_INCL, POLY_EXCL, CIRCLE_INCL, CIRCLE_EXCL, RETURN_POINT})
MAX_VERTICES = 100


@dataclass(frozen=True)
class Polygon:
    inclusion: bool
    group: int
    pts: tuple[Vec2, ...]  # local NWU (x north, y west) [m]
    first_seq: int

    def contains(self, x: float, y: float) -> bool:
        """Ray casting (even–odd rule); a point on an edge counts as inside either way."""
        inside = False
        pts = self.pts
        n = len(pts)
        xj, yj = pts[n - 1]
        for i in range(n):
            xi, yi = pts[i]
            if (yi > y) != (yj > y):
                xc = xi + (y - yi) * (xj - xi) / (yj - yi)
                if x < xc:
                    inside = not inside
            xj, yj = xi, yi
        return inside


@dataclass(frozen=True)
class Circle:
    inclusion: bool
    group: int
    center: Vec2  # local NWU [m]
    radius: float  # [m]
    seq: int

    def contains(self, x: float, y: float) -> bool:
        dx, dy = x - self.center[0], y - self.center[1]
        return dx * dx + dy * dy <= self.radius * self.radius


@dataclass(frozen=True)
class FenceLimits:
    """Parameter limits around home (0 = off)."""

    max_hor: float = 0.0  # GF_MAX_HOR_DIST [m]
    max_ver: float = 0.0  # GF_MAX_VER_DIST [m] above home


@dataclass
class Geofence:
    """The accepted fence: zones in the local frame plus the parameter limits."""

    items: list[MissionItem] = field(default_factory=list)
    polygons: list[Polygon] = field(default_factory=list)
    circles: list[Circle] = field(default_factory=list)
    return_point: Vec3 | None = None

    def zone_violation(self, x: float, y: float) -> str | None:
        """Why (x, y) is outside the zones, or None if it is allowed."""
        groups: dict[int, bool] = {}
        for z in (*self.polygons, *self.circles):
            if z.inclusion:
                inside = z.contains(x, y)
                groups[z.group] = groups.get(z.group, True) and inside
            elif z.contains(x, y):
                what = "polygon" if isinstance(z, Polygon) else "circle"
                seq = z.first_seq if isinstance(z, Polygon) else z.seq
                return f"inside exclusion {what} (fence item {seq})"
        if groups and not any(groups.values()):
            return "outside the inclusion fence"
        return None

    def violation(self, pos: Vec3, home: Vec3 | None, lim: FenceLimits) -> str | None:
        """Why `pos` (local NWU) breaks the fence or the limits around `home`, or None."""
        x, y, z = pos
        if home is not None:
            if lim.max_ver > 0.0 and z - home[2] > lim.max_ver:
                return f"{z - home[2]:.1f} m above home > GF_MAX_VER_DIST {lim.max_ver:g} m"
            if lim.max_hor > 0.0:
                d = math.hypot(x - home[0], y - home[1])
                if d > lim.max_hor:
                    return f"{d:.1f} m from home > GF_MAX_HOR_DIST {lim.max_hor:g} m"
        if self.polygons or self.circles:
            return self.zone_violation(x, y)
        return None


@dataclass(frozen=True)
class FenceCheck:
    """Verdict on a fence upload: MAV_MISSION_RESULT, reason, offending seq."""

    result: int
    reason: str = ""
    seq: int = -1

    @property
    def ok(self) -> bool:
        return self.result == M.MAV_MISSION_ACCEPTED


def _xy(it: MissionItem, origin: GeoOrigin | None) -> Vec2:
    if it.frame in LOCAL_FRAMES:
        return (float(it.x), -float(it.y))  # north, east → NWU x, y
    assert origin is not None
    loc = origin.to_local(from_deg_e7(it.x), from_deg_e7(it.y), origin.alt)
    return (loc[0], loc[1])


def _bad(code: int, it: MissionItem, what: str) -> FenceCheck:
    return FenceCheck(code, f"fence item {it.seq}: {what}", it.seq)


def parse_fence(items: list[MissionItem], origin: GeoOrigin | None) -> tuple[Geofence | None, FenceCheck]:
    """Validate fence items and build the Geofence (None with the reason when refused)."""
    items = list(items)
    fence = Geofence(items=items)
    ignored: list[int] = []
    i = 0
    n = len(items)
    while i < n:
        it = items[i]
        if it.seq != i:
            return None, FenceCheck(M.MAV_MISSION_INVALID_SEQUENCE, f"fence item at position {i} has seq {it.seq}", i)
        if it.command not in FENCE_COMMANDS:
            return None, _bad(M.MAV_MISSION_UNSUPPORTED, it, f"command {it.command} is not a fence item")
        if it.frame not in GLOBAL_FRAMES and it.frame not in LOCAL_FRAMES:
            return None, _bad(M.MAV_MISSION_UNSUPPORTED_FRAME, it, f"frame {frame_name(it.frame)} not supported")
        if it.frame in GLOBAL_FRAMES:
            if origin is None:
                return None, _bad(M.MAV_MISSION_DENIED, it, "global frame but no geodetic origin")
            if not (math.isfinite(it.x) and -90e7 <= it.x <= 90e7):
                return None, _bad(M.MAV_MISSION_INVALID_PARAM5_X, it, f"latitude {it.x} degE7 out of range")
            if not (math.isfinite(it.y) and -180e7 <= it.y <= 180e7):
                return None, _bad(M.MAV_MISSION_INVALID_PARAM6_Y, it, f"longitude {it.y} degE7 out of range")
        elif not (math.isfinite(it.x) and math.isfinite(it.y)):
            return None, _bad(M.MAV_MISSION_INVALID_PARAM5_X, it, f"position {it.x}, {it.y} not finite")
        group = int(it.param2) if math.isfinite(it.param2) and it.param2 >= 0 else 0
        if it.command in (POLY_INCL, POLY_EXCL):
            cnt = it.param1
            if not (math.isfinite(cnt) and cnt == int(cnt) and 3 <= cnt <= MAX_VERTICES):
                return None, _bad(M.MAV_MISSION_INVALID_PARAM1, it,
                                  f"vertex count {cnt} not an integer in [3, {MAX_VERTICES}]")
            cnt = int(cnt)
            if i + cnt > n:
                return None, _bad(M.MAV_MISSION_INVALID_PARAM1, it,
                                  f"polygon of {cnt} vertices but only {n - i} items left")
            pts = []
            for j in range(i, i + cnt):
                v = items[j]
                if v.seq != j:
                    return None, FenceCheck(M.MAV_MISSION_INVALID_SEQUENCE, f"fence item at position {j} has seq {v.seq}", j)
                if v.command != it.command or v.param1 != it.param1 or v.frame != it.frame:
                    return None, _bad(M.MAV_MISSION_INVALID_PARAM1, v,
                                      f"polygon starting at item {i} needs {cnt} vertices of the same type and frame")
                if v.frame in GLOBAL_FRAMES:
                    if not (math.isfinite(v.x) and math.isfinite(v.y) and abs(v.x) <= 90e7 and abs(v.y) <= 180e7):
                        return None, _bad(M.MAV_MISSION_INVALID_PARAM5_X, v, "vertex latitude/longitude out of range")
                elif not (math.isfinite(v.x) and math.isfinite(v.y)):
                    return None, _bad(M.MAV_MISSION_INVALID_PARAM5_X, v, "vertex position not finite")
                pts.append(_xy(v, origin))
            if _area2(pts) == 0.0:
                return None, _bad(M.MAV_MISSION_INVALID_PARAM5_X, it, "polygon has no area")
            fence.polygons.append(Polygon(it.command == POLY_INCL, group, tuple(pts), i))
            i += cnt
            continue
        if it.command in (CIRCLE_INCL, CIRCLE_EXCL):
            r = it.param1
            if r == 0.0:
                # PX4 stores a zero-radius circle and it encloses nothing: accepted, not used
                # (MAVSDK's geofence example sends one); said in the upload's event
                ignored.append(it.seq)
                i += 1
                continue
            if not (math.isfinite(r) and 0.0 < r <= 1e6):
                return None, _bad(M.MAV_MISSION_INVALID_PARAM1, it, f"radius {r} m not in (0, 1e6]")
            fence.circles.append(Circle(it.command == CIRCLE_INCL, group, _xy(it, origin), float(r), i))
        else:  # return point
            if fence.return_point is not None:
                return None, _bad(M.MAV_MISSION_INVALID, it, "more than one return point")
            x, y = _xy(it, origin)
            fence.return_point = (x, y, float(it.z) if math.isfinite(it.z) else math.nan)
        i += 1
    note = f"zero-radius circle items {', '.join(map(str, ignored))} ignored" if ignored else ""
    return fence, FenceCheck(M.MAV_MISSION_ACCEPTED, note)


def _area2(pts: list[Vec2]) -> float:
    """Twice the signed area (shoelace)."""
    s = 0.0
    n = len(pts)
    for k in range(n):
        x0, y0 = pts[k]
        x1, y1 = pts[(k + 1) % n]
        s += x0 * y1 - x1 * y0
    return s
