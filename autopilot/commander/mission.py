"""Mission items: the data (mirroring MISSION_ITEM_INT), validation at upload, and sequencing.

Validation happens when the mission is set, so an item the vehicle cannot fly is refused with a
MAV_MISSION_RESULT code and a reason on the ground, not discovered mid-air. Sequencing
(`MissionPlan`) knows the current item, DO_JUMP repeat counters and DO_CHANGE_SPEED; the
commander flies the navigation items.

Coordinates: for global frames x/y are latitude/longitude in degE7 integers (as MISSION_ITEM_INT);
for MAV_FRAME_LOCAL_NED they are metres north/east (the MAVLink layer scales MISSION_ITEM_INT's
local x/y, sent as m·1e4, back to metres), z metres down. z is metres: above home for the
*_RELATIVE_ALT frames, AMSL (WGS84 height in this SITL) for GLOBAL(_INT).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from pymavlink.dialects.v20 import common as mavlink

from autopilot.geo import GeoOrigin, from_deg_e7

Vec3 = tuple[float, float, float]

NAV_COMMANDS = frozenset(
    {
        mavlink.MAV_CMD_NAV_WAYPOINT,
        mavlink.MAV_CMD_NAV_TAKEOFF,
        mavlink.MAV_CMD_NAV_LAND,
        mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH,
        mavlink.MAV_CMD_NAV_LOITER_TIME,
        mavlink.MAV_CMD_NAV_LOITER_UNLIM,
    }
)
DO_COMMANDS = frozenset({mavlink.MAV_CMD_DO_CHANGE_SPEED, mavlink.MAV_CMD_DO_JUMP})
SUPPORTED_COMMANDS = NAV_COMMANDS | DO_COMMANDS

GLOBAL_REL_FRAMES = frozenset(
    {mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT}
)
GLOBAL_AMSL_FRAMES = frozenset({mavlink.MAV_FRAME_GLOBAL, mavlink.MAV_FRAME_GLOBAL_INT})
GLOBAL_FRAMES = GLOBAL_REL_FRAMES | GLOBAL_AMSL_FRAMES
LOCAL_FRAMES = frozenset({mavlink.MAV_FRAME_LOCAL_NED})
NAV_FRAMES = GLOBAL_FRAMES | LOCAL_FRAMES
# Commands without a position: any frame is fine (QGC sends MAV_FRAME_MISSION = 2).
POSITIONLESS = frozenset(
    {mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH, mavlink.MAV_CMD_DO_CHANGE_SPEED, mavlink.MAV_CMD_DO_JUMP}
)
MAX_ITEMS = 500

#: a waypoint this far below home still counts as at home's height [m]: on the EKF the home is
#: the estimate where the vehicle stood (the barometer's decimetres), so a plan's home row at the
#: nominal altitude (QGC WPL item 0) may be a few centimetres "below" it
HOME_ALT_TOL_M = 0.5


def command_name(cmd: int) -> str:
    e = mavlink.enums["MAV_CMD"].get(cmd)
    return e.name.removeprefix("MAV_CMD_") if e is not None else f"command {cmd}"


def frame_name(frame: int) -> str:
    e = mavlink.enums["MAV_FRAME"].get(frame)
    return e.name.removeprefix("MAV_FRAME_") if e is not None else f"frame {frame}"


@dataclass
class MissionItem:
    """One mission item, field for field as MISSION_ITEM_INT (see module doc for units)."""

    seq: int
    frame: int
    command: int
    current: int = 0
    autocontinue: int = 1
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    x: float = 0  # degE7 (global) or m north (local)
    y: float = 0  # degE7 (global) or m east (local)
    z: float = 0.0  # m
    mission_type: int = 0

    @property
    def is_nav(self) -> bool:
        return self.command in NAV_COMMANDS


@dataclass(frozen=True)
class MissionCheck:
    """The verdict on a whole mission: MAV_MISSION_RESULT code, reason, offending seq (or -1)."""

    result: int
    reason: str = ""
    seq: int = -1

    @property
    def ok(self) -> bool:
        return self.result == mavlink.MAV_MISSION_ACCEPTED


@dataclass(frozen=True)
class FrameContext:
    """What converting positions needs: the geodetic origin and home (local NWU + AMSL)."""

    origin: GeoOrigin | None
    home: Vec3  # local NWU
    home_amsl: float  # [m]


def item_target(item: MissionItem, ctx: FrameContext) -> Vec3:
    """The item's position in local NWU; a NaN component means "keep the current one".

    Global lat = lon = 0 (or NaN) and local NaN x/y also mean "here" (as PX4 does for
    take-off and land items).
    """
    nan = math.nan
    z = float(item.z)
    if item.frame in LOCAL_FRAMES:
        n = float(item.x)
        e = float(item.y)
        return (n, -e if math.isfinite(e) else nan, -z if math.isfinite(z) else nan)
    if item.frame not in GLOBAL_FRAMES:
        raise ValueError(f"item {item.seq}: frame {frame_name(item.frame)} has no position")
    if ctx.origin is None:
        raise ValueError(f"item {item.seq}: global frame but no geodetic origin is set")
    lat = from_deg_e7(item.x) if math.isfinite(item.x) else nan
    lon = from_deg_e7(item.y) if math.isfinite(item.y) else nan
    horiz_here = not (math.isfinite(lat) and math.isfinite(lon)) or (item.x == 0 and item.y == 0)
    if math.isfinite(z):
        alt = ctx.home_amsl + z if item.frame in GLOBAL_REL_FRAMES else z
    else:
        alt = nan
    if horiz_here:
        if not math.isfinite(alt):
            return (nan, nan, nan)
        # altitude only: the local z of that altitude straight above home
        hlat, hlon, _ = ctx.origin.to_global(*ctx.home)
        return (nan, nan, ctx.origin.to_local(hlat, hlon, alt)[2])
    loc = ctx.origin.to_local(lat, lon, alt if math.isfinite(alt) else ctx.home_amsl)
    return (loc[0], loc[1], loc[2] if math.isfinite(alt) else nan)


@dataclass(frozen=True)
class MissionLimits:
    """Upload-time bounds (from parameters MIS_DIST_MAX, MIS_ALT_MAX, MPC_XY_VEL_MAX, ...)."""

    dist_max: float = 1000.0  # [m] horizontal from home
    alt_max: float = 120.0  # [m] above home
    speed_max: float = 5.0  # [m/s] horizontal (DO_CHANGE_SPEED)
    climb_max: float = 3.0  # [m/s]
    descent_max: float = 3.0  # [m/s]
    loiter_max: float = 3600.0  # [s] hold / loiter time


def validate_mission(
    items: list[MissionItem], ctx: FrameContext, lim: MissionLimits
) -> MissionCheck:
    """Check every item can be flown; the first problem decides the result code."""
    M = mavlink
    if len(items) > MAX_ITEMS:
        return MissionCheck(M.MAV_MISSION_NO_SPACE, f"{len(items)} items, at most {MAX_ITEMS}")
    for i, it in enumerate(items):
        if it.seq != i:
            return MissionCheck(
                M.MAV_MISSION_INVALID_SEQUENCE, f"item at position {i} has seq {it.seq}", i
            )
        if it.mission_type != M.MAV_MISSION_TYPE_MISSION:
            return MissionCheck(
                M.MAV_MISSION_UNSUPPORTED, f"item {i}: mission_type {it.mission_type} is not a plan", i
            )
        if it.command not in SUPPORTED_COMMANDS:
            return MissionCheck(
                M.MAV_MISSION_UNSUPPORTED,
                f"item {i}: {command_name(it.command)} not supported", i,
            )
        chk = _check_params(it, items, lim)
        if chk is not None:
            return chk
        if it.command in POSITIONLESS:
            continue
        if it.frame not in NAV_FRAMES:
            return MissionCheck(
                M.MAV_MISSION_UNSUPPORTED_FRAME,
                f"item {i}: frame {frame_name(it.frame)} not supported for {command_name(it.command)}",
                i,
            )
        chk = _check_position(it, ctx, lim)
        if chk is not None:
            return chk
    return MissionCheck(M.MAV_MISSION_ACCEPTED)


def _bad(code: int, it: MissionItem, what: str) -> MissionCheck:
    return MissionCheck(code, f"item {it.seq} ({command_name(it.command)}): {what}", it.seq)


def _check_params(it: MissionItem, items: list[MissionItem], lim: MissionLimits) -> MissionCheck | None:
    M = mavlink
    p1, p2, p4 = it.param1, it.param2, it.param4
    if it.command in (M.MAV_CMD_NAV_WAYPOINT, M.MAV_CMD_NAV_LOITER_TIME):
        what = "hold time" if it.command == M.MAV_CMD_NAV_WAYPOINT else "loiter time"
        if not (math.isfinite(p1) and 0.0 <= p1 <= lim.loiter_max):
            return _bad(M.MAV_MISSION_INVALID_PARAM1, it, f"{what} {p1} s not in [0, {lim.loiter_max:g}]")
    if it.command == M.MAV_CMD_NAV_WAYPOINT:
        if not (math.isfinite(p2) and 0.0 <= p2 <= 1000.0):
            return _bad(M.MAV_MISSION_INVALID_PARAM2, it, f"acceptance radius {p2} m not in [0, 1000]")
    if it.command in (M.MAV_CMD_NAV_WAYPOINT, M.MAV_CMD_NAV_LOITER_TIME, M.MAV_CMD_NAV_TAKEOFF,
                      M.MAV_CMD_NAV_LAND, M.MAV_CMD_NAV_LOITER_UNLIM):
        if not (math.isnan(p4) or math.isfinite(p4)):
            return _bad(M.MAV_MISSION_INVALID_PARAM4, it, f"yaw {p4} is not finite or NaN")
    if it.command == M.MAV_CMD_DO_JUMP:
        if not (math.isfinite(p1) and p1 == int(p1) and 0 <= p1 < len(items)):
            return _bad(M.MAV_MISSION_INVALID_PARAM1, it, f"jump target {p1} not an item in [0, {len(items) - 1}]")
        if int(p1) == it.seq:
            return _bad(M.MAV_MISSION_INVALID_PARAM1, it, "jump to itself")
        if not (math.isfinite(p2) and p2 == int(p2) and p2 >= -1):
            return _bad(M.MAV_MISSION_INVALID_PARAM2, it, f"repeat count {p2} must be an integer ≥ -1")
    if it.command == M.MAV_CMD_DO_CHANGE_SPEED:
        if not (math.isfinite(p1) and int(p1) in (0, 1, 2, 3) and p1 == int(p1)):
            return _bad(M.MAV_MISSION_INVALID_PARAM1, it, f"speed type {p1} not 0..3")
        # above the maximum is accepted (PX4 does: it flies at most the maximum, and so does
        # Commander.set_speed, with a warning when the item is reached)
        if not (math.isfinite(p2) and (p2 in (-1.0, -2.0) or p2 >= 0.05)):
            return _bad(M.MAV_MISSION_INVALID_PARAM2, it, f"speed {p2} m/s below 0.05 (or -1, -2)")
    return None


def _check_position(it: MissionItem, ctx: FrameContext, lim: MissionLimits) -> MissionCheck | None:
    M = mavlink
    here_ok = it.command in (M.MAV_CMD_NAV_TAKEOFF, M.MAV_CMD_NAV_LAND, M.MAV_CMD_NAV_LOITER_TIME,
                             M.MAV_CMD_NAV_LOITER_UNLIM)
    if it.frame in GLOBAL_FRAMES:
        if ctx.origin is None:
            return _bad(M.MAV_MISSION_DENIED, it, "global frame but no geodetic origin/home is set")
        for val, code, lo, hi, name in ((it.x, M.MAV_MISSION_INVALID_PARAM5_X, -90e7, 90e7, "latitude"),
                                        (it.y, M.MAV_MISSION_INVALID_PARAM6_Y, -180e7, 180e7, "longitude")):
            if math.isnan(val) and here_ok:
                continue
            if not (math.isfinite(val) and lo <= val <= hi):
                return _bad(code, it, f"{name} {val} degE7 out of range")
        if (it.x == 0 and it.y == 0) and not here_ok:
            return _bad(M.MAV_MISSION_INVALID_PARAM5_X, it, "lat/lon 0/0 is not a waypoint")
    else:
        for val, code, name in ((it.x, M.MAV_MISSION_INVALID_PARAM5_X, "x"),
                                (it.y, M.MAV_MISSION_INVALID_PARAM6_Y, "y")):
            if not (math.isfinite(val) or (math.isnan(val) and here_ok)):
                return _bad(code, it, f"{name} {val} is not finite")
    z = it.z
    if not math.isfinite(z) and not (math.isnan(z) and it.command == M.MAV_CMD_NAV_LAND):
        return _bad(M.MAV_MISSION_INVALID_PARAM7, it, f"altitude {z} is not finite")
    try:
        tgt = item_target(it, ctx)
    except ValueError as e:
        return _bad(M.MAV_MISSION_DENIED, it, str(e))
    if math.isfinite(tgt[0]) and math.isfinite(tgt[1]):
        d = math.hypot(tgt[0] - ctx.home[0], tgt[1] - ctx.home[1])
        if d > lim.dist_max:
            return _bad(M.MAV_MISSION_DENIED, it, f"{d:.0f} m from home, more than MIS_DIST_MAX {lim.dist_max:g} m")
    if math.isfinite(tgt[2]) and it.command != M.MAV_CMD_NAV_LAND:
        rel = tgt[2] - ctx.home[2]
        if rel < -HOME_ALT_TOL_M:
            return _bad(M.MAV_MISSION_INVALID_PARAM7, it, f"altitude {rel:.2f} m below home (ground)")
        if rel > lim.alt_max:
            return _bad(M.MAV_MISSION_INVALID_PARAM7, it, f"altitude {rel:.1f} m above home exceeds MIS_ALT_MAX {lim.alt_max:g} m")
    return None


# ------------------------------------------------------------------------------------------------
@dataclass
class MissionPlan:
    """The accepted mission and where we are in it (current item, DO_JUMP counters, speed)."""

    items: list[MissionItem] = field(default_factory=list)
    current: int = 0
    jumps_done: dict[int, int] = field(default_factory=dict)  # DO_JUMP seq → jumps taken
    finished: bool = False

    def __len__(self) -> int:
        return len(self.items)

    def reset(self, start: int = 0) -> None:
        self.current = start
        self.jumps_done.clear()
        self.finished = False

    def resolve(self) -> tuple[int | None, list[MissionItem]]:
        """From `current`, run DO items until a NAV item; return (its index or None if the
        mission ran out, the DO_CHANGE_SPEED items passed on the way).

        A DO_JUMP with repeat r jumps back r times (−1: forever), then falls through.
        """
        speeds: list[MissionItem] = []
        guard = 0
        while self.current < len(self.items):
            guard += 1
            if guard > 10_000:  # only reachable by jumps without nav items in between
                self.finished = True
                return None, speeds
            it = self.items[self.current]
            if it.command == mavlink.MAV_CMD_DO_JUMP:
                done = self.jumps_done.get(it.seq, 0)
                repeat = int(it.param2)
                if repeat < 0 or done < repeat:
                    self.jumps_done[it.seq] = done + 1
                    self.current = int(it.param1)
                else:
                    self.current += 1
                continue
            if it.command == mavlink.MAV_CMD_DO_CHANGE_SPEED:
                speeds.append(it)
                self.current += 1
                continue
            return self.current, speeds
        self.finished = True
        return None, speeds
