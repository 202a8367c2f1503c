"""Commands: COMMAND_LONG / COMMAND_INT, waiting for the COMMAND_ACK of that command, retried;
a refusal raises `CommandError` with the MAV_RESULT name and the vehicle's STATUSTEXT reason.
Mode changes use PX4's main/sub mode numbers (the contract's, `simlink.modes`), as MAVSDK."""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable

from gcs_tools.mavlink.connection import Connection
from gcs_tools.mavlink.errors import CommandError, GcsError, M, cmd_name, enum_name
from gcs_tools.mavlink.telemetry import Telemetry
from simlink.geo import GeoOrigin
from simlink.modes import MODE_IDS, SELECTABLE, FlightMode, mode_from_name

log = logging.getLogger(__name__)

#: command tries and the wait for each one's COMMAND_ACK [s] (`VehicleClient.command` says why)
COMMAND_TRIES = 10
COMMAND_ACK_TIMEOUT_S = 0.7

MODE_NAMES = [m.value for m in SELECTABLE]


def mode_id(name: str) -> FlightMode:
    """A mode name (case-insensitive) → FlightMode, or GcsError listing the modes."""
    mode = mode_from_name(name)
    if mode is None:
        raise GcsError(f"unknown mode {name!r}; modes: {', '.join(MODE_NAMES)}")
    return mode


class CommandService:
    """The command microservice over one connection."""

    def __init__(self, link: Connection) -> None:
        self.link = link

    def command(self, cmd: int, *params: float, use_int: bool = False, frame: int = 0,
                x: int = 0, y: int = 0, target: tuple[int, int] | None = None,
                retries: int = COMMAND_TRIES, ack_timeout: float = COMMAND_ACK_TIMEOUT_S,
                check: bool = True, done: Callable[[Telemetry], bool] | None = None) -> int:
        """Send a command, wait for its COMMAND_ACK (retrying), return the MAV_RESULT.

        Retries (COMMAND_TRIES × COMMAND_ACK_TIMEOUT_S): at 20 % loss each way a try fails 36 %
        of the time, so 3 tries lost 1 command in 21; 10 lose about 4 in 100 000. An ACK counts
        only if it answers this command from our target (sysid filtered in `pump`, component
        and command id here). `done`: the command's effect as telemetry shows it (armed, the
        mode); checked before every resend, on a HEARTBEAT received after the first send only
        (the one before may predate the previous command's effect: an arm's ACK, then a
        disarm whose ACK is lost, would find the old "disarmed"), so a command whose ACK was
        lost but which acted is not sent again (a second take-off or arm never reaches the
        vehicle once it shows the first). With `check`, anything but ACCEPTED raises CommandError with the result and
        the reason."""
        ts, tc = target if target is not None else self.link.target
        p = [float(v) for v in params] + [0.0] * (7 - len(params))
        since = time.monotonic()
        name = cmd_name(cmd)
        result = None

        def shows_done() -> bool:
            return done is not None and self.link.tm.heartbeat_t > since and done(self.link.tm)

        for attempt in range(retries):
            if attempt and shows_done():
                log.info("%s: no ACK, but the vehicle shows it done; not sent again", name)
                result = M.MAV_RESULT_ACCEPTED
                break
            if use_int:
                msg = M.MAVLink_command_int_message(ts, tc, frame, cmd, 0, 0, p[0], p[1], p[2],
                                                    p[3], x, y, p[6])
            else:
                msg = M.MAVLink_command_long_message(ts, tc, cmd, min(attempt, 255), *p)
            self.link.send(msg)
            end = time.monotonic() + ack_timeout
            while time.monotonic() < end:
                for m in self.link.pump(min(0.05, max(end - time.monotonic(), 0.0))):
                    if (m.get_type() == "COMMAND_ACK" and m.command == cmd
                            and m.get_srcComponent() == tc):
                        if m.result == M.MAV_RESULT_IN_PROGRESS:
                            end = time.monotonic() + ack_timeout
                            continue
                        result = m.result
                        break
                if result is not None:
                    break
            if result is not None:
                break
        if result is None:
            if shows_done():
                result = M.MAV_RESULT_ACCEPTED
            else:
                raise CommandError(f"{name}: no COMMAND_ACK after {retries} tries", None)
        if check and result != M.MAV_RESULT_ACCEPTED:
            reason = self.link.reason(since, name.split("_")[-1])
            rname = enum_name("MAV_RESULT", result, "MAV_RESULT_")
            raise CommandError(f"{name} refused ({rname})" + (f": {reason}" if reason else ""),
                               result)
        return result

    def arm(self, force: bool = False) -> None:
        self.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1, 21196 if force else 0,
                     done=lambda tm: tm.armed)

    def disarm(self, force: bool = False) -> None:
        self.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 21196 if force else 0,
                     done=lambda tm: not tm.armed)

    def takeoff(self, alt_rel: float | None = None) -> None:
        """NAV_TAKEOFF as COMMAND_INT in GLOBAL_RELATIVE_ALT_INT: altitude above home, unambiguous.
        Not resent once the vehicle shows Takeoff mode (when it did not already before)."""
        nan = math.nan
        before = self.link.tm.mode
        self.command(M.MAV_CMD_NAV_TAKEOFF, nan, nan, nan, nan, nan, nan,
                     nan if alt_rel is None else alt_rel, use_int=True,
                     frame=M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                     done=lambda tm: before != "Takeoff" and tm.mode == "Takeoff")

    def land(self) -> None:
        nan = math.nan
        before = self.link.tm.mode
        self.command(M.MAV_CMD_NAV_LAND, nan, nan, nan, nan, nan, nan, nan,
                     done=lambda tm: before != "Land" and tm.mode == "Land")

    def rtl(self) -> None:
        before = self.link.tm.mode
        self.command(M.MAV_CMD_NAV_RETURN_TO_LAUNCH,
                     done=lambda tm: before != "Return" and tm.mode == "Return")

    def set_mode(self, mode: FlightMode | str) -> None:
        """DO_SET_MODE with PX4's main/sub mode numbers (as MAVSDK)."""
        if isinstance(mode, str):
            mode = mode_id(mode)
        mid = MODE_IDS[mode]
        want = mode.value
        self.command(M.MAV_CMD_DO_SET_MODE, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, mid.main, mid.sub,
                     done=lambda tm: tm.mode == want)

    def hold(self) -> None:
        self.set_mode(FlightMode.HOLD)

    def goto_global(self, lat: float, lon: float, alt_rel: float | None,
                    yaw_ned: float | None = None) -> None:
        """DO_REPOSITION (COMMAND_INT, GLOBAL_RELATIVE_ALT_INT): alt above home, yaw [rad] NED."""
        nan = math.nan
        self.command(M.MAV_CMD_DO_REPOSITION, -1.0, M.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE, nan,
                     nan if yaw_ned is None else yaw_ned, 0, 0, nan if alt_rel is None else alt_rel,
                     use_int=True, frame=M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                     x=int(round(lat * 1e7)), y=int(round(lon * 1e7)))

    def home_or_fail(self, timeout: float = 5.0) -> tuple[float, float, float]:
        if self.link.tm.home is None:
            self.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_HOME_POSITION, check=False)
            self.link.wait_until(lambda tm: tm.home is not None, timeout, "HOME_POSITION")
        assert self.link.tm.home is not None
        return self.link.tm.home

    def local_to_global(self, north: float, east: float) -> tuple[float, float]:
        """Metres north/east of home → (lat, lon), through the WGS84 tangent plane at home."""
        lat, lon, alt = self.home_or_fail()
        g = GeoOrigin(lat, lon, alt).ned_to_global(north, east, 0.0)
        return g[0], g[1]

    def goto_local(self, north: float, east: float, alt_rel: float,
                   yaw_ned: float | None = None) -> None:
        lat, lon = self.local_to_global(north, east)
        self.goto_global(lat, lon, alt_rel, yaw_ned)

    def mission_start(self) -> None:
        before = self.link.tm.mode
        self.command(M.MAV_CMD_MISSION_START, 0, 0,
                     done=lambda tm: before != "Mission" and tm.mode == "Mission")

