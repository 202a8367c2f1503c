"""Vehicle commands (MAVSDK's "action" plugin, vehicle side): arm, take off, land, return,
modes, reposition, speed, home, mission start / pause, parameter storage.

Each handler checks its parameters (NaN = unset where MAVLink allows it, anything else
non-finite or out of range → MAV_RESULT_DENIED with a reason) and calls the commander's internal
command interface, whose CommandResult gives the MAV_RESULT and the reason for a refusal.

NAV_TAKEOFF param7 is read as follows (MAVSDK sends metres above home, QGroundControl's PX4 path
sends AMSL):
- NaN → the commander's default take-off altitude (MIS_TAKEOFF_ALT);
- COMMAND_INT: the frame decides (GLOBAL / GLOBAL_INT = AMSL, *_RELATIVE_ALT* = above home);
- COMMAND_LONG: AMSL when both the home altitude and param7 are above TKO_AMSL_MIN (100 m by
  default), otherwise metres above home. With the SITL's default home at 488 m AMSL, MAVSDK's
  2.0 and QGC's 490.0 both mean 2 m above home.
"""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import development as mavlink

from autopilot.commander.modes import FlightMode

from .commands import AMSL_FRAMES, GLOBAL_FRAMES, RELATIVE_ALT_FRAMES, CommandArgs, CommandService
from .links import Link, Peer
from .modes import ModeTable
from .params import ParamService
from .statustext import StatusTextService
from .streams import Builders
from .telemetry import TelemetryService
from .validate import ALT_AMSL, ANGLE, RADIUS, SPEED, YAW, Reach, first, lat_lon, optional

M = mavlink
FORCE_MAGIC = 21196  # COMPONENT_ARM_DISARM param2 that forces arming / disarming
TKO_AMSL_MIN = 100.0  # [m] see module doc
ORBIT_STATUS_HZ = 2.0  # ORBIT_EXECUTION_STATUS while orbiting (QGC draws the circle from it)
INT32_MAX = 2**31 - 1  # COMMAND_INT x/y "unset"


def _res(r) -> tuple[int, str]:
    """CommandResult → (MAV_RESULT, reason)."""
    return (r.mav_result, r.reason)


class ActionService:
    def __init__(
        self,
        commander,
        commands: CommandService,
        telemetry: TelemetryService,
        builders: Builders,
        modes: ModeTable,
        params: ParamService,
        text: StatusTextService,
    ) -> None:
        self.c = commander
        self.tm = telemetry
        self.b = builders
        self.modes = modes
        self.params = params
        self.text = text
        reg = commands.register
        reg(M.MAV_CMD_COMPONENT_ARM_DISARM, self.arm_disarm)
        reg(M.MAV_CMD_NAV_TAKEOFF, self.takeoff)
        reg(M.MAV_CMD_NAV_LAND, self.land)
        reg(M.MAV_CMD_NAV_RETURN_TO_LAUNCH, self.rtl)
        reg(M.MAV_CMD_DO_SET_MODE, self.set_mode)
        reg(M.MAV_CMD_DO_SET_STANDARD_MODE, self.set_standard_mode)
        reg(M.MAV_CMD_DO_REPOSITION, self.reposition)
        reg(M.MAV_CMD_DO_CHANGE_SPEED, self.change_speed)
        reg(M.MAV_CMD_DO_SET_HOME, self.set_home)
        reg(M.MAV_CMD_MISSION_START, self.mission_start)
        reg(M.MAV_CMD_DO_PAUSE_CONTINUE, self.pause_continue)
        reg(M.MAV_CMD_PREFLIGHT_STORAGE, self.storage)
        reg(M.MAV_CMD_DO_ORBIT, self.orbit)
        telemetry.add(M.MAVLINK_MSG_ID_ORBIT_EXECUTION_STATUS, lambda s, a: self.orbit_status(s),
                      ORBIT_STATUS_HZ)
        self.handlers = {"SET_MODE": self._on_set_mode_msg}

    # ------------------------------------------------------------------ arming
    def arm_disarm(self, link: Link, peer: Peer, a: CommandArgs):
        p1, p2 = a.opt(1), a.opt(2)
        force = p2 is not None and int(p2) == FORCE_MAGIC
        if p1 == 1.0:
            return _res(self.c.arm(force=force))
        if p1 == 0.0:
            return _res(self.c.disarm(force=force))
        return M.MAV_RESULT_DENIED, f"param1 must be 1 (arm) or 0 (disarm), got {a.p[0]}"

    # ------------------------------------------------------------------ take-off / land / return
    def takeoff_altitude(self, a: CommandArgs) -> float | None:
        """param7 → metres above home, or None for the default (module doc)."""
        p7 = a.opt(7)
        if p7 is None:
            return None
        if not math.isfinite(p7):
            raise ValueError(f"altitude {p7} is not finite")
        home_alt = self.b.home_alt(self.tm.snapshot)
        if a.frame is not None:
            if a.frame in RELATIVE_ALT_FRAMES:
                return p7
            if a.frame in AMSL_FRAMES:
                return p7 - home_alt
            raise ValueError(f"frame {a.frame} not supported for take-off")
        if home_alt > TKO_AMSL_MIN and p7 > TKO_AMSL_MIN:
            return p7 - home_alt
        return p7

    def takeoff(self, link: Link, peer: Peer, a: CommandArgs):
        try:
            alt = self.takeoff_altitude(a)
        except ValueError as e:
            return M.MAV_RESULT_DENIED, str(e)
        if alt is not None and alt <= 0.0:
            return M.MAV_RESULT_DENIED, f"take-off altitude {alt:.1f} m is not above home"
        return _res(self.c.takeoff(alt))

    def land(self, link: Link, peer: Peer, a: CommandArgs):
        if a.lat_lon() not in (None, (0.0, 0.0)):
            self.text.info("Land: landing at the current position (a land location is not used)")
        return _res(self.c.land())

    def rtl(self, link: Link, peer: Peer, a: CommandArgs):
        return _res(self.c.return_to_launch())

    # ------------------------------------------------------------------ modes
    def _mode(self, mode: FlightMode | None, what: str, main: float = -1.0):
        if mode is None:
            unflown = self.modes.unflown_name(main)
            if unflown is not None:  # PX4's Manual, Acro: named, and why not
                return M.MAV_RESULT_DENIED, (f"{unflown} mode not supported: fly Position, Altitude or "
                                             "Stabilized with the sticks (MANUAL_CONTROL)")
            names = ", ".join(e.name for e in self.modes.entries)
            return M.MAV_RESULT_DENIED, f"{what}: not a mode of this vehicle (modes: {names})"
        return _res(self.c.set_mode(mode))

    def set_mode(self, link: Link, peer: Peer, a: CommandArgs):
        p1 = a.opt(1)
        if p1 is not None and not int(p1) & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            return M.MAV_RESULT_DENIED, "only custom modes (base mode flag 1) are supported"
        return self._mode(self.modes.from_set_mode(a.p[1], a.p[2]), f"mode {a.p[1]:g}/{a.p[2]:g}", a.p[1])

    def _on_set_mode_msg(self, link: Link, peer: Peer, m) -> None:
        """The old SET_MODE message (no ack exists for it: refusals are said in STATUSTEXT)."""
        res, reason = self._mode(self.modes.from_set_mode(float(m.custom_mode), 0.0), f"SET_MODE {m.custom_mode}",
                                 float(m.custom_mode))
        if res != M.MAV_RESULT_ACCEPTED:
            self.text.warning(f"SET_MODE refused: {reason}")

    def set_standard_mode(self, link: Link, peer: Peer, a: CommandArgs):
        return self._mode(self.modes.from_standard(a.p[0]), f"standard mode {a.p[0]:g}")

    # ------------------------------------------------------------------ go to
    def reposition(self, link: Link, peer: Peer, a: CommandArgs):
        """DO_REPOSITION: lat/lon (unset = stay), altitude (NaN = keep), yaw param4 [rad, NED].

        Everything unset (QGC's Pause: param1 −1, param2 CHANGE_MODE, NaN yaw, lat, lon, alt)
        is Hold where the vehicle is, as PX4 does: a mission is paused, not left."""
        if a.frame is not None and a.frame not in GLOBAL_FRAMES:
            return M.MAV_RESULT_DENIED, f"frame {a.frame} not supported"
        speed = a.opt(1)
        yaw = a.opt(4)
        ll = _center(a)
        alt = a.opt(7)
        if ll is None and alt is None and yaw is None:
            return _res(self.c.hold())
        amsl = alt + self.b.home_alt(self.tm.snapshot) if alt is not None and a.frame in RELATIVE_ALT_FRAMES else alt
        # speed: negative (−1) is "default"; yaw and altitude NaN are "keep"
        why = first(optional(SPEED, speed if speed is not None and speed >= 0.0 else None, "speed (param1)"),
                    optional(YAW, yaw, "yaw (param4)"),
                    lat_lon(ll[0], ll[1], "target") if ll is not None else None,
                    optional(ALT_AMSL, amsl, "altitude (param7, AMSL)"))
        if why is not None:
            return M.MAV_RESULT_DENIED, why
        lat, lon = ll if ll is not None else (math.nan, math.nan)
        if speed is not None and speed > 0.0:
            r = self.c.set_speed(speed, 1)
            if not r.accepted:
                return _res(r)
        # param4 yaw is NED (clockwise from north); inside, ψ is about z up: ψ_nwu = −ψ_ned.
        return _res(
            self.c.goto_global(
                lat,
                lon,
                alt if alt is not None else math.nan,
                yaw=-yaw if yaw is not None else None,
                relative_alt=a.frame in RELATIVE_ALT_FRAMES,
            )
        )

    def change_speed(self, link: Link, peer: Peer, a: CommandArgs):
        kind, speed = a.opt(1), a.opt(2)
        if speed is None:
            return M.MAV_RESULT_ACCEPTED  # unset = "no change"
        if kind is not None and not (math.isfinite(kind) and kind == int(kind) and 0 <= kind <= 3):
            return M.MAV_RESULT_DENIED, f"DO_CHANGE_SPEED speed type {kind} (param1): allowed 0..3"
        if speed not in (-1.0, -2.0):  # −1 keep, −2 default
            why = SPEED.check(speed, "speed (param2)")
            if why is not None:
                return M.MAV_RESULT_DENIED, why
        return _res(self.c.set_speed(speed, int(kind) if kind is not None else 1))

    def set_home(self, link: Link, peer: Peer, a: CommandArgs):
        """DO_SET_HOME: param1 1 = here, else lat/lon/alt (AMSL; above home in a relative
        frame). A home the vehicle could not return to is refused (validate.py: latitude,
        altitude AMSL, within MIS_DIST_MAX / MIS_ALT_MAX of the vehicle, inside the geofence)."""
        p1 = a.opt(1)
        if p1 not in (None, 0.0, 1.0):
            return M.MAV_RESULT_DENIED, f"param1 {p1:g}: 1 (here) or 0 (the given position)"
        snap = self.tm.snapshot
        if p1 == 1.0:
            why = ALT_AMSL.check(self.b.global_pos(snap)[2], "current altitude") if snap.valid else None
            return (M.MAV_RESULT_DENIED, why) if why else _res(self.c.set_home())
        ll = a.lat_lon()
        alt = a.opt(7)
        if ll is None or alt is None or not math.isfinite(alt):
            return M.MAV_RESULT_DENIED, "DO_SET_HOME needs param1=1 or a latitude, longitude and altitude"
        if a.frame in RELATIVE_ALT_FRAMES:
            alt += self.b.home_alt(snap)
        why = first(lat_lon(ll[0], ll[1], "home"), ALT_AMSL.check(alt, "home altitude (param7)"))
        if why is None and snap.valid:
            local = self.b.origin(snap).to_local(ll[0], ll[1], alt)
            why = Reach.of(self.c.params).check("home", local, snap.pos, "the vehicle")
            fence = getattr(self.c, "target_violation", None)
            if why is None and fence is not None:  # a Return must not fly out of the fence
                out = fence(*local)
                why = f"home outside the geofence: {out}" if out is not None else None
        if why is not None:
            return M.MAV_RESULT_DENIED, why
        return _res(self.c.set_home(ll[0], ll[1], alt))

    # ------------------------------------------------------------------ orbit
    def orbit(self, link: Link, peer: Peer, a: CommandArgs):
        """DO_ORBIT: param1 radius [m] (> 0 clockwise), param2 tangential speed [m/s], param3
        ORBIT_YAW_BEHAVIOUR, param4 angle to sweep [rad] (0 forever), centre lat/lon/alt (AMSL
        in every global frame, as PX4; unset: the current orbit's centre or here). NaN: the
        current orbit's value or the default (docs/mavlink.md#orbit)."""
        if a.frame is not None and a.frame not in GLOBAL_FRAMES:
            return M.MAV_RESULT_DENIED, f"frame {a.frame} not supported for an orbit"
        radius, speed, yb, angle = a.opt(1), a.opt(2), a.opt(3), a.opt(4)
        if yb is not None and not (yb == int(yb) and 0 <= yb <= M.ORBIT_YAW_BEHAVIOUR_UNCHANGED):
            return M.MAV_RESULT_DENIED, f"yaw behaviour {yb:g} (param3): allowed 0..5"
        if speed is not None and speed < 0.0:
            return M.MAV_RESULT_DENIED, f"speed {speed:g} m/s (param2) must be ≥ 0 (direction: the radius' sign)"
        why = first(optional(RADIUS, radius, "radius (param1)"), optional(SPEED, speed, "speed (param2)"),
                    optional(ANGLE, angle, "angle (param4)"))
        if why is not None:
            return M.MAV_RESULT_DENIED, why
        if speed == 0.0:
            speed = None  # 0: "default", as PX4 reads it
        centre = None
        ll = _center(a)
        alt = a.opt(7)
        origin = self.c.origin
        if ll is not None:
            if origin is None:
                return M.MAV_RESULT_DENIED, "orbit centre given but no geodetic origin"
            # param7 is AMSL whatever the frame, as PX4's FlightTaskOrbit reads it: MAVSDK's
            # do_orbit sends its absolute_altitude_m in a COMMAND_INT of frame
            # GLOBAL_RELATIVE_ALT (its default frame), QGC an AMSL one in frame GLOBAL.
            why = first(lat_lon(ll[0], ll[1], "orbit centre"), optional(ALT_AMSL, alt, "orbit altitude (param7, AMSL)"))
            if why is not None:
                return M.MAV_RESULT_DENIED, why
            x, y, z = origin.to_local(ll[0], ll[1], alt if alt is not None else origin.alt)
            centre = (x, y, z if alt is not None else math.nan)
        elif alt is not None:
            return M.MAV_RESULT_DENIED, "orbit altitude without a centre: give lat/lon too"
        return _res(self.c.orbit(centre, radius, speed, None if yb is None else int(yb), angle))

    def orbit_status(self, snap):
        """ORBIT_EXECUTION_STATUS while orbiting (None otherwise, and without a commander:
        nothing is sent)."""
        if self.c is None:
            return None
        o = self.c.orbit_status()
        origin = self.c.origin
        if o is None or origin is None:
            return None
        lat, lon, alt = origin.to_global(*o.centre)
        return M.MAVLink_orbit_execution_status_message(
            int(snap.t * 1e6), o.radius, M.MAV_FRAME_GLOBAL, int(round(lat * 1e7)),
            int(round(lon * 1e7)), alt)

    # ------------------------------------------------------------------ mission
    def mission_start(self, link: Link, peer: Peer, a: CommandArgs):
        first = a.opt(1)
        if first is not None and first > 0:
            r = self.c.set_current_item(int(first))
            if not r.accepted:
                return _res(r)
        return _res(self.c.start_mission())

    def pause_continue(self, link: Link, peer: Peer, a: CommandArgs):
        p1 = a.opt(1)
        if p1 == 0.0:
            return _res(self.c.pause())
        if p1 == 1.0:
            return _res(self.c.resume())
        return M.MAV_RESULT_DENIED, f"param1 must be 0 (pause) or 1 (continue), got {a.p[0]}"

    # ------------------------------------------------------------------ storage
    def storage(self, link: Link, peer: Peer, a: CommandArgs):
        p1 = a.opt(1)
        if p1 is None or p1 < 0 or p1 != int(p1):
            return M.MAV_RESULT_DENIED, "PREFLIGHT_STORAGE param1 must be 0 (read), 1 (write) or 2 (defaults)"
        res, reason = self.params.storage(int(p1))
        if res == M.MAV_RESULT_ACCEPTED:
            self.text.info(reason)
        return res, reason


def _center(a: CommandArgs) -> tuple[float, float] | None:
    """lat/lon of a command, None when unset (NaN, or 0/0 or INT32_MAX in COMMAND_INT)."""
    if a.is_int and (a.p[4] == INT32_MAX or a.p[5] == INT32_MAX):
        return None
    return a.lat_lon()
