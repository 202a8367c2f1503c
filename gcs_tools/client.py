"""A reusable pymavlink ground-station client: what `coax-gcs` and `coax-sitl demo` fly with.

One `VehicleClient` holds one MAVLink connection (``udpin:HOST:PORT`` listens, as QGroundControl
does on 14550; ``udpout:HOST:PORT`` / ``udp:HOST:PORT`` sends first) and speaks the MAVLink
microservices the way QGroundControl and MAVSDK do:

- connect: wait for a HEARTBEAT of the vehicle's autopilot component (sysid, compid 1);
- commands: COMMAND_LONG / COMMAND_INT, waiting for the COMMAND_ACK of that command, retried
  (3 tries, as QGC and MAVSDK); a refusal raises `CommandError` with the MAV_RESULT name and the
  vehicle's STATUSTEXT reason;
- parameters: PARAM_REQUEST_LIST (missing indices re-requested by index), PARAM_REQUEST_READ,
  PARAM_SET (the echoed PARAM_VALUE tells whether it was accepted);
- missions: the upload / download / clear handshakes with MISSION_INT items (1.5 s timeouts,
  5 retries, the protocol defaults), for plan, fence and rally lists;
- offboard: SET_POSITION_TARGET_LOCAL_NED with position, velocity and acceleration feed-forward;
- telemetry: every received message updates one `Telemetry` snapshot (mode, armed, landed state,
  position, velocity, attitude, the controller's DEBUG_VECT / NAMED_VALUE_FLOAT, link counters).

Frames: everything here is as on the wire, NED/FRD (MAVLink); the CLI converts user input.
Timeouts are wall-clock seconds (a ground station's clock), whatever the SITL speed.
"""

from __future__ import annotations

import logging
import math
import os
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field

os.environ.setdefault("MAVLINK20", "1")

from pymavlink import mavutil  # noqa: E402
from pymavlink.dialects.v20 import development as mavlink  # noqa: E402

from simlink.geo import GeoOrigin  # noqa: E402
from simlink.modes import MODE_IDS, FlightMode, mode_from_custom, mode_from_name  # noqa: E402

log = logging.getLogger(__name__)
M = mavlink

DEFAULT_CONNECT = "udpin:0.0.0.0:14550"
#: command tries and the wait for each one's COMMAND_ACK [s] (`VehicleClient.command` says why)
COMMAND_TRIES = 10
COMMAND_ACK_TIMEOUT_S = 0.7
GCS_SYSID, GCS_COMPID = 255, 190  # what QGroundControl uses
SIM_COMPID = M.MAV_COMP_ID_ONBOARD_COMPUTER  # 191: the simulator (see gcs_tools.cli.disturb)
MISSION_TIMEOUT_S = 1.5
#: what a complete snapshot has heard at least once (the slowest stream is 1 Hz)
SNAPSHOT_TYPES = frozenset({"HEARTBEAT", "LOCAL_POSITION_NED", "ATTITUDE", "GLOBAL_POSITION_INT",
                            "EXTENDED_SYS_STATE", "SYS_STATUS", "MISSION_CURRENT", "DEBUG_VECT",
                            "NAMED_VALUE_FLOAT"})
MISSION_RETRIES = 5
ITEM_TIMEOUT_S, ITEM_RETRIES = 0.25, 20  # download item requests (lossy links)
Vec3 = tuple[float, float, float]


class GcsError(RuntimeError):
    """A ground-station operation failed; str() is the one line the CLI prints."""


class NoVehicle(GcsError):
    pass


class CommandError(GcsError):
    def __init__(self, text: str, result: int | None = None) -> None:
        super().__init__(text)
        self.result = result


class ParamError(GcsError):
    pass


class MissionError(GcsError):
    pass


def enum_name(enum: str, value: int, prefix: str = "") -> str:
    e = M.enums.get(enum, {}).get(value)
    return e.name.removeprefix(prefix) if e is not None else f"{enum} {value}"


def cmd_name(cmd: int) -> str:
    return enum_name("MAV_CMD", cmd, "MAV_CMD_")


def _param_id(raw: object) -> str:
    if isinstance(raw, bytes):
        raw = raw.decode("ascii", "replace")
    return str(raw).split("\x00", 1)[0]


def _text(raw: object) -> str:
    if isinstance(raw, bytes):
        raw = raw.decode("utf-8", "replace")
    return str(raw).split("\x00", 1)[0]


@dataclass
class Telemetry:
    """The latest of everything the vehicle reports (NED/FRD, SI units, as on the wire)."""

    heartbeat_t: float = math.nan  # wall time of the last HEARTBEAT
    custom_mode: int = 0
    mode: str = "?"
    armed: bool = False
    system_status: int = 0
    landed_state: int = 0
    time_boot_s: float = math.nan  # vehicle (simulated) time of the last LOCAL_POSITION_NED
    pos_ned: Vec3 = (math.nan, math.nan, math.nan)
    vel_ned: Vec3 = (math.nan, math.nan, math.nan)
    attitude: Vec3 = (math.nan, math.nan, math.nan)  # roll, pitch, yaw [rad] (NED)
    rates: Vec3 = (math.nan, math.nan, math.nan)
    lat: float = math.nan
    lon: float = math.nan
    alt_amsl: float = math.nan
    alt_rel: float = math.nan
    home: tuple[float, float, float] | None = None  # lat, lon, alt AMSL
    home_local_ned: Vec3 | None = None
    vectors: dict[str, Vec3] = field(default_factory=dict)  # DEBUG_VECT by name (NED/FRD)
    values: dict[str, float] = field(default_factory=dict)  # NAMED_VALUE_FLOAT by name
    actuators: tuple[float, ...] = ()  # ACTUATOR_OUTPUT_STATUS: Ω1, Ω2 [rad/s], δcx, δcy [rad]
    mission_seq: int = 0
    mission_total: int = 0
    mission_state: int = 0
    reached: list[int] = field(default_factory=list)
    battery_pct: int = -1
    drop_rate_pct: float = 0.0  # SYS_STATUS drop_rate_comm (vehicle side)
    # SYS_STATUS MAV_SYS_STATUS_PREARM_CHECK: None until a SYS_STATUS that reports the bit
    prearm_ok: bool | None = None
    rx_messages: int = 0
    rx_lost: int = 0  # sequence gaps seen on our side
    seen: set[str] = field(default_factory=set)  # message types received from the vehicle

    @property
    def ref_pos_ned(self) -> Vec3 | None:
        """ξd = ξ − δ1 (ERR_POS is δ1 = ξ − ξd, NED)."""
        e = self.vectors.get("ERR_POS")
        if e is None or any(math.isnan(v) for v in self.pos_ned):
            return None
        return (self.pos_ned[0] - e[0], self.pos_ned[1] - e[1], self.pos_ned[2] - e[2])

    @property
    def link_quality(self) -> float:
        """Fraction of the vehicle's packets we received (from sequence numbers), 0..1."""
        n = self.rx_messages + self.rx_lost
        return self.rx_messages / n if n else math.nan

    def as_dict(self) -> dict:
        err = self.vectors.get("ERR_POS")
        return {
            "mode": self.mode,
            "armed": self.armed,
            "landed_state": enum_name("MAV_LANDED_STATE", self.landed_state, "MAV_LANDED_STATE_"),
            "system_status": enum_name("MAV_STATE", self.system_status, "MAV_STATE_"),
            "time_s": self.time_boot_s,
            "position_ned_m": list(self.pos_ned),
            "velocity_ned_mps": list(self.vel_ned),
            "attitude_rad": list(self.attitude),
            "global": {"lat": self.lat, "lon": self.lon, "alt_amsl": self.alt_amsl,
                       "alt_rel": self.alt_rel},
            "home": list(self.home) if self.home else None,
            "reference_ned_m": list(self.ref_pos_ned) if self.ref_pos_ned else None,
            "tracking_error_ned_m": list(err) if err else None,
            "ftdo_theta1_mps2": list(self.vectors["FTDO_TH1"]) if "FTDO_TH1" in self.vectors else None,
            "ftdo_theta2_radps2": list(self.vectors["FTDO_TH2"]) if "FTDO_TH2" in self.vectors else None,
            "saturation_bits": int(self.values["CTL_SAT"]) if "CTL_SAT" in self.values else None,
            "tick_cpu_ms": self.values.get("TICK_CPU"),
            # the largest lateness of the last report window (TICK_LATMX; NaN → None unpaced)
            "tick_late_max_ms": self.values.get("TICK_LATMX"),
            "ticks_missed": self.values.get("TICK_MISS"),
            "actuators": list(self.actuators),
            "mission": {"seq": self.mission_seq, "total": self.mission_total,
                        "state": enum_name("MISSION_STATE", self.mission_state, "MISSION_STATE_")},
            "battery_pct": self.battery_pct,
            "link_quality": self.link_quality,
        }


@dataclass
class WireItem:
    """One mission item as MISSION_ITEM_INT carries it, but x/y in degrees (global frames) or
    metres (local frames) as floats; `to_msg` scales to the wire."""

    frame: int
    command: int
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    x: float = 0.0
    y: float = 0.0
    z: float = 0.0
    autocontinue: int = 1
    current: int = 0
    mission_type: int = 0

    @property
    def is_global(self) -> bool:
        return self.frame in GLOBAL_FRAMES

    def to_msg(self, seq: int, target: tuple[int, int]):
        k = 1e7 if self.is_global else 1e4  # degE7, or local metres·1e4 (MISSION_ITEM_INT)
        return M.MAVLink_mission_item_int_message(
            target[0], target[1], seq, self.frame, self.command, self.current, self.autocontinue,
            self.param1, self.param2, self.param3, self.param4,
            int(round(self.x * k)), int(round(self.y * k)), self.z, self.mission_type)

    @classmethod
    def from_msg(cls, m) -> WireItem:
        g = m.frame in GLOBAL_FRAMES
        if m.get_type() == "MISSION_ITEM_INT":
            k = 1e-7 if g else 1e-4
            x, y = m.x * k, m.y * k
        else:
            x, y = m.x, m.y
        return cls(m.frame, m.command, m.param1, m.param2, m.param3, m.param4, x, y, m.z,
                   m.autocontinue, m.current, getattr(m, "mission_type", 0))


GLOBAL_FRAMES = frozenset({
    M.MAV_FRAME_GLOBAL, M.MAV_FRAME_GLOBAL_INT, M.MAV_FRAME_GLOBAL_RELATIVE_ALT,
    M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, M.MAV_FRAME_GLOBAL_TERRAIN_ALT,
    M.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT,
})

MODE_NAMES = [m.value for m in FlightMode]


def mode_id(name: str) -> FlightMode:
    """A mode name (case-insensitive) → FlightMode, or GcsError listing the modes."""
    mode = mode_from_name(name)
    if mode is None:
        raise GcsError(f"unknown mode {name!r}; modes: {', '.join(MODE_NAMES)}")
    return mode


class VehicleClient:
    """One vehicle over one MAVLink connection (see module doc)."""

    def __init__(self, connect: str = DEFAULT_CONNECT, sysid: int = 1, compid: int = 1,
                 timeout: float = 10.0, source_system: int = GCS_SYSID,
                 source_component: int = GCS_COMPID) -> None:
        self.url = connect
        self.sysid = sysid
        self.compid = compid
        self.timeout = timeout
        try:
            self.conn = mavutil.mavlink_connection(
                connect, source_system=source_system, source_component=source_component,
                dialect="development", autoreconnect=False)
        except OSError as e:
            raise GcsError(f"cannot open {connect}: {e.strerror or e}") from None
        except Exception as e:  # mavutil raises bare exceptions for a bad device string
            raise GcsError(f"cannot open {connect}: {e}") from None
        self.mav = self.conn.mav
        self.tm = Telemetry()
        self.texts: deque[tuple[float, int, str]] = deque(maxlen=200)  # (wall, severity, text)
        self.listeners: list[Callable[[object], None]] = []
        # called at every pump iteration (≥ every 50 ms, also while a command waits for its
        # ack): what must keep flowing, e.g. an offboard setpoint stream
        self.tickers: list[Callable[[], None]] = []
        self._text_parts: dict[int, list[str]] = {}
        self._last_seq: dict[int, int] = {}
        self._next_hb = 0.0
        # Our HEARTBEAT period [wall s]. 0.2 s, not QGC's 1 s: the vehicle's GCS-loss failsafe
        # (COM_DL_LOSS_T = 10 s) counts simulated time, and the SITL may run 10× real time or more.
        self.heartbeat_s = 0.2
        self.ticker_s = 0.005  # longest blocking read while tickers are registered
        self._waiting: deque = deque(maxlen=2000)  # messages not yet consumed by a wait

    # ------------------------------------------------------------------ plumbing
    def close(self) -> None:
        try:
            self.conn.close()
        except OSError:
            pass

    def __enter__(self) -> VehicleClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def target(self) -> tuple[int, int]:
        return (self.sysid, self.compid)

    def send(self, msg) -> None:
        self.conn.mav.send(msg)

    def _heartbeat_due(self) -> None:
        now = time.monotonic()
        if now >= self._next_hb:
            self._next_hb = now + self.heartbeat_s
            self.send(M.MAVLink_heartbeat_message(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0,
                                                  M.MAV_STATE_ACTIVE, 3))

    def pump(self, timeout: float = 0.0) -> list:
        """Receive what arrives within `timeout` s (at least one read); update the telemetry.

        Returns the messages of our vehicle (any component), in order."""
        out = []
        end = time.monotonic() + timeout
        while True:
            self._heartbeat_due()
            for fn in self.tickers:
                fn()
            left = end - time.monotonic()
            if self.tickers:
                left = min(left, self.ticker_s)
            try:
                m = self.conn.recv_match(blocking=left > 0, timeout=max(left, 0.0))
            except OSError:  # ICMP port unreachable surfaces as ECONNREFUSED on udpout
                m = None
            if m is None:
                if time.monotonic() >= end:
                    return out
                continue
            if m.get_type() == "BAD_DATA" or m.get_srcSystem() != self.sysid:
                continue
            self._ingest(m)
            out.append(m)
            if time.monotonic() >= end and not out:
                return out

    def drain(self, max_s: float = 2.0) -> int:
        """Process everything already waiting in the socket (a backlog after a pause), so the
        telemetry is current; returns how many messages that was."""
        import select

        n = 0
        end = time.monotonic() + max_s
        sock = getattr(self.conn, "port", None)
        while time.monotonic() < end:
            try:
                m = self.conn.recv_match(blocking=False)
            except OSError:
                break
            if m is None:
                # a datagram without a whole message for us: stop only when the socket is empty
                if sock is None or not select.select([sock], [], [], 0)[0]:
                    break
                continue
            if m.get_type() != "BAD_DATA" and m.get_srcSystem() == self.sysid:
                self._ingest(m)
                n += 1
        return n

    def _ingest(self, m) -> None:
        tm = self.tm
        t = m.get_type()
        src_c = m.get_srcComponent()
        key = src_c
        seq = m.get_seq()
        last = self._last_seq.get(key)
        if last is not None:
            gap = (seq - last - 1) & 0xFF
            if gap < 128:  # a reordered or repeated packet is not a loss
                tm.rx_lost += gap
        self._last_seq[key] = seq
        tm.rx_messages += 1
        for fn in self.listeners:
            fn(m)
        if src_c != self.compid:
            return
        tm.seen.add(t)
        if t == "HEARTBEAT":
            tm.heartbeat_t = time.monotonic()
            tm.custom_mode = m.custom_mode
            mode = mode_from_custom(m.custom_mode)
            tm.mode = mode.value if mode is not None else f"custom {m.custom_mode}"
            tm.armed = bool(m.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED)
            tm.system_status = m.system_status
        elif t == "LOCAL_POSITION_NED":
            tm.pos_ned = (m.x, m.y, m.z)
            tm.vel_ned = (m.vx, m.vy, m.vz)
            tm.time_boot_s = m.time_boot_ms * 1e-3
        elif t == "ATTITUDE":
            tm.attitude = (m.roll, m.pitch, m.yaw)
            tm.rates = (m.rollspeed, m.pitchspeed, m.yawspeed)
        elif t == "GLOBAL_POSITION_INT":
            tm.lat, tm.lon = m.lat * 1e-7, m.lon * 1e-7
            tm.alt_amsl, tm.alt_rel = m.alt * 1e-3, m.relative_alt * 1e-3
        elif t == "EXTENDED_SYS_STATE":
            tm.landed_state = m.landed_state
        elif t == "HOME_POSITION":
            tm.home = (m.latitude * 1e-7, m.longitude * 1e-7, m.altitude * 1e-3)
            tm.home_local_ned = (m.x, m.y, m.z)
        elif t == "DEBUG_VECT":
            tm.vectors[_text(m.name)] = (m.x, m.y, m.z)
        elif t == "NAMED_VALUE_FLOAT":
            tm.values[_text(m.name)] = m.value
        elif t == "ACTUATOR_OUTPUT_STATUS":
            tm.actuators = tuple(m.actuator[: m.active])
        elif t == "MISSION_CURRENT":
            tm.mission_seq, tm.mission_total = m.seq, m.total
            tm.mission_state = m.mission_state
        elif t == "MISSION_ITEM_REACHED":
            tm.reached.append(m.seq)
        elif t == "SYS_STATUS":
            tm.battery_pct = m.battery_remaining
            tm.drop_rate_pct = m.drop_rate_comm / 100.0
            if m.onboard_control_sensors_present & M.MAV_SYS_STATUS_PREARM_CHECK:
                tm.prearm_ok = bool(m.onboard_control_sensors_health & M.MAV_SYS_STATUS_PREARM_CHECK)
        elif t == "STATUSTEXT":
            self._on_statustext(m)

    def _on_statustext(self, m) -> None:
        text = _text(m.text)
        mid = getattr(m, "id", 0)
        if mid:
            parts = self._text_parts.setdefault(mid, [])
            parts.append(text)
            if len(text) == 50:  # more chunks follow
                return
            text = "".join(self._text_parts.pop(mid))
        self.texts.append((time.monotonic(), m.severity, text))
        log.info("vehicle: %s", text)

    def wait(self, pred: Callable[[object], bool], timeout: float, what: str):
        """The first message satisfying `pred` within `timeout` s, or GcsError naming `what`."""
        end = time.monotonic() + timeout
        while True:
            left = end - time.monotonic()
            if left <= 0:
                raise GcsError(f"no {what} within {timeout:g} s")
            for m in self.pump(min(left, 0.1)):
                if pred(m):
                    return m

    def wait_until(self, cond: Callable[[Telemetry], bool], timeout: float, what: str) -> None:
        end = time.monotonic() + timeout
        while not cond(self.tm):
            if time.monotonic() > end:
                raise GcsError(f"timed out after {timeout:g} s waiting for {what}")
            self.pump(0.05)

    def wait_ready_to_arm(self, timeout: float, on_wait: Callable[[], None] | None = None) -> bool:
        """Wait (up to `timeout` s) until the vehicle's SYS_STATUS says its pre-arm checks pass
        (MAV_SYS_STATUS_PREARM_CHECK healthy), as QGroundControl's "Ready To Fly" and MAVSDK's
        `health().is_armable`; on the EKF that is once the estimator is aligned and fuses GPS.
        True at once when armed or when the vehicle does not report the bit (then the arming
        command itself says yes or no); `on_wait` is called once if it has to wait. False on
        timeout (the caller sends its command anyway: the refusal names the reason)."""
        if self.tm.prearm_ok is None and not self.tm.armed:
            self.pump(1.2)  # SYS_STATUS is a 1 Hz stream
        end = time.monotonic() + timeout
        told = False
        while not self.tm.armed and self.tm.prearm_ok is False:
            if time.monotonic() > end:
                return False
            if not told and on_wait is not None:
                on_wait()
                told = True
            self.pump(0.1)
        return True

    def _from_vehicle(self, m, type_: str | tuple[str, ...]) -> bool:
        types = (type_,) if isinstance(type_, str) else type_
        return m.get_type() in types and m.get_srcComponent() == self.compid

    # ------------------------------------------------------------------ connect
    def connect(self, timeout: float | None = None):
        """Wait for the vehicle's HEARTBEAT; then ask for a little telemetry to be safe."""
        timeout = self.timeout if timeout is None else timeout
        try:
            hb = self.wait(lambda m: self._from_vehicle(m, "HEARTBEAT"), timeout, "heartbeat")
        except GcsError:
            raise NoVehicle(f"no vehicle (system {self.sysid}) heard on {self.url} within "
                            f"{timeout:g} s; is coax-sitl running?") from None
        # udpin learns the vehicle's address from its first packet; send our heartbeat at once
        self._next_hb = 0.0
        self._heartbeat_due()
        return hb

    def recent_text(self, since: float, min_severity: int = M.MAV_SEVERITY_INFO) -> list[str]:
        return [t for w, s, t in self.texts if w >= since and s <= min_severity]

    def _reason(self, since: float, keyword: str = "", wait_s: float = 0.3) -> str:
        """The vehicle's STATUSTEXT explaining a refusal (arrives just after the ack)."""
        end = time.monotonic() + wait_s
        while True:
            lines = [t for t in self.recent_text(since, M.MAV_SEVERITY_WARNING)]
            if keyword:
                hit = [t for t in lines if keyword.lower() in t.lower()]
                lines = hit or lines
            if lines:
                return lines[-1]
            if time.monotonic() >= end:
                return ""
            self.pump(0.05)

    # ------------------------------------------------------------------ commands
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
        ts, tc = target if target is not None else self.target
        p = [float(v) for v in params] + [0.0] * (7 - len(params))
        since = time.monotonic()
        name = cmd_name(cmd)
        result = None

        def shows_done() -> bool:
            return done is not None and self.tm.heartbeat_t > since and done(self.tm)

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
            self.send(msg)
            end = time.monotonic() + ack_timeout
            while time.monotonic() < end:
                for m in self.pump(min(0.05, max(end - time.monotonic(), 0.0))):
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
            reason = self._reason(since, name.split("_")[-1])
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
        before = self.tm.mode
        self.command(M.MAV_CMD_NAV_TAKEOFF, nan, nan, nan, nan, nan, nan,
                     nan if alt_rel is None else alt_rel, use_int=True,
                     frame=M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                     done=lambda tm: before != "Takeoff" and tm.mode == "Takeoff")

    def land(self) -> None:
        nan = math.nan
        before = self.tm.mode
        self.command(M.MAV_CMD_NAV_LAND, nan, nan, nan, nan, nan, nan, nan,
                     done=lambda tm: before != "Land" and tm.mode == "Land")

    def rtl(self) -> None:
        before = self.tm.mode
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
        if self.tm.home is None:
            self.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_HOME_POSITION, check=False)
            self.wait_until(lambda tm: tm.home is not None, timeout, "HOME_POSITION")
        assert self.tm.home is not None
        return self.tm.home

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
        before = self.tm.mode
        self.command(M.MAV_CMD_MISSION_START, 0, 0,
                     done=lambda tm: before != "Mission" and tm.mode == "Mission")

    # ------------------------------------------------------------------ parameters
    def param_list(self, timeout: float | None = None) -> dict[str, float]:
        """Every parameter (name → value); missing indices re-requested by index."""
        timeout = self.timeout if timeout is None else timeout
        self.send(M.MAVLink_param_request_list_message(*self.target))
        values: dict[int, tuple[str, float]] = {}
        count: int | None = None
        end = time.monotonic() + timeout
        quiet_since = time.monotonic()
        while count is None or len(values) < count:
            now = time.monotonic()
            if now > end:
                got = "no PARAM_VALUE" if count is None else f"{len(values)} of {count}"
                raise ParamError(f"parameter list incomplete after {timeout:g} s ({got})")
            msgs = self.pump(0.05)
            for m in msgs:
                if self._from_vehicle(m, "PARAM_VALUE"):
                    count = m.param_count
                    if 0 <= m.param_index < count:
                        values[m.param_index] = (_param_id(m.param_id), float(m.param_value))
                    quiet_since = time.monotonic()
            if count is not None and time.monotonic() - quiet_since > 0.5:
                for i in [i for i in range(count) if i not in values][:20]:
                    self.send(M.MAVLink_param_request_read_message(*self.target, b"", i))
                quiet_since = time.monotonic()
            elif count is None and time.monotonic() - quiet_since > 2.0:
                self.send(M.MAVLink_param_request_list_message(*self.target))
                quiet_since = time.monotonic()
        return dict(v for _, v in sorted(values.items()))

    def param_get(self, name: str, timeout: float = 3.0) -> float:
        nid = name.upper()
        self.drain()  # a PARAM_VALUE still in the socket from before is not the answer
        for _ in range(3):
            self.send(M.MAVLink_param_request_read_message(*self.target, nid.encode(), -1))
            try:
                m = self.wait(lambda m: self._from_vehicle(m, "PARAM_VALUE")
                              and _param_id(m.param_id) == nid, timeout / 3, "PARAM_VALUE")
                return float(m.param_value)
            except GcsError:
                continue
        raise ParamError(f"parameter {nid}: no answer (unknown parameter?)")

    def param_set(self, name: str, value: float, timeout: float = 3.0) -> float:
        """Set and confirm; ParamError with the vehicle's reason if the echo is the old value."""
        nid = name.upper()
        if len(nid) > 16:
            raise ParamError(f"parameter name {nid!r} is longer than 16 characters")
        since = time.monotonic()
        f32 = float(_f32(value))
        for _ in range(3):
            self.send(M.MAVLink_param_set_message(*self.target, nid.encode(), value,
                                                  M.MAV_PARAM_TYPE_REAL32))
            try:
                m = self.wait(lambda m: self._from_vehicle(m, "PARAM_VALUE")
                              and _param_id(m.param_id) == nid, timeout / 3, "PARAM_VALUE")
            except GcsError:
                continue
            got = float(m.param_value)
            if got == f32 or abs(got - value) <= 1e-6 * max(1.0, abs(value)):
                return got
            reason = self._reason(since, nid)
            raise ParamError(f"{nid} = {value:g} refused (still {got:g})"
                             + (f": {reason}" if reason else ""))
        raise ParamError(f"parameter {nid}: no answer to PARAM_SET (unknown parameter?)")

    # ------------------------------------------------------------------ missions
    def mission_upload(self, items: list[WireItem], mission_type: int = 0) -> None:
        """MISSION_COUNT → answer each MISSION_REQUEST(_INT) → MISSION_ACK (must be ACCEPTED)."""
        since = time.monotonic()
        tgt = self.target
        count = M.MAVLink_mission_count_message(tgt[0], tgt[1], len(items), mission_type)
        self.send(count)
        tries = 0
        last = count  # what we sent last: resent on a timeout (a lost request or a lost ACK)
        end = time.monotonic() + MISSION_TIMEOUT_S
        while True:
            if time.monotonic() > end:
                tries += 1
                if tries >= MISSION_RETRIES:
                    raise MissionError(f"mission upload: the vehicle stopped answering after "
                                       f"{MISSION_RETRIES} tries")
                self.send(last)
                end = time.monotonic() + MISSION_TIMEOUT_S
            for m in self.pump(0.05):
                t = m.get_type()
                if m.get_srcComponent() != self.compid:
                    continue
                if t in ("MISSION_REQUEST_INT", "MISSION_REQUEST") and \
                        getattr(m, "mission_type", 0) == mission_type:
                    if not 0 <= m.seq < len(items):
                        raise MissionError(f"mission upload: vehicle asked for item {m.seq} of "
                                           f"{len(items)}")
                    # always MISSION_ITEM_INT, also to a legacy MISSION_REQUEST (a vehicle may
                    # try one after lost INT requests): what the deprecation of the float items
                    # asks of a ground station (mavlink/mavlink#1389), and no float32 rounding
                    last = items[m.seq].to_msg(m.seq, tgt)
                    self.send(last)
                    end = time.monotonic() + MISSION_TIMEOUT_S
                    tries = 0
                elif t == "MISSION_ACK" and getattr(m, "mission_type", 0) == mission_type:
                    if m.type == M.MAV_MISSION_ACCEPTED:
                        return
                    reason = self._reason(since)
                    rname = enum_name("MAV_MISSION_RESULT", m.type, "MAV_MISSION_")
                    raise MissionError(f"mission upload refused ({rname})"
                                       + (f": {reason}" if reason else ""))

    def mission_download(self, mission_type: int = 0) -> list[WireItem]:
        tgt = self.target
        req_list = M.MAVLink_mission_request_list_message(tgt[0], tgt[1], mission_type)
        m = self._request(req_list, lambda m: self._from_vehicle(m, "MISSION_COUNT")
                          and getattr(m, "mission_type", 0) == mission_type, "MISSION_COUNT")
        n = m.count
        items: list[WireItem] = []
        for seq in range(n):
            req = M.MAVLink_mission_request_int_message(tgt[0], tgt[1], seq, mission_type)
            # items: the protocol's item timeout (250 ms), 20 tries, as the vehicle asks for them
            it = self._request(req, lambda m, s=seq: self._from_vehicle(m, "MISSION_ITEM_INT")
                               and m.seq == s and getattr(m, "mission_type", 0) == mission_type,
                               f"MISSION_ITEM_INT {seq}", ITEM_TIMEOUT_S, ITEM_RETRIES)
            items.append(WireItem.from_msg(it))
        self.send(M.MAVLink_mission_ack_message(tgt[0], tgt[1], M.MAV_MISSION_ACCEPTED,
                                                mission_type))
        return items

    def mission_clear(self, mission_type: int = 0) -> None:
        tgt = self.target
        m = self._request(M.MAVLink_mission_clear_all_message(tgt[0], tgt[1], mission_type),
                          lambda m: self._from_vehicle(m, "MISSION_ACK"), "MISSION_ACK")
        if m.type != M.MAV_MISSION_ACCEPTED:
            raise MissionError("mission clear refused ("
                               + enum_name("MAV_MISSION_RESULT", m.type, "MAV_MISSION_") + ")")

    def _request(self, msg, pred: Callable[[object], bool], what: str,
                 timeout: float = MISSION_TIMEOUT_S, retries: int = MISSION_RETRIES):
        for _ in range(retries):
            self.send(msg)
            try:
                return self.wait(pred, timeout, what)
            except GcsError:
                continue
        raise MissionError(f"no {what} after {retries} tries of {timeout:g} s")

    # ------------------------------------------------------------------ offboard
    def send_setpoint(self, pos: Vec3 | None, vel: Vec3 | None = None, acc: Vec3 | None = None,
                      yaw: float | None = None) -> None:
        """SET_POSITION_TARGET_LOCAL_NED (MAV_FRAME_LOCAL_NED); None groups are ignored."""
        mask = M.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE
        z3 = (0.0, 0.0, 0.0)
        if pos is None:
            mask |= 7
        if vel is None:
            mask |= 7 << 3
        if acc is None:
            mask |= 7 << 6
        if yaw is None:
            mask |= M.POSITION_TARGET_TYPEMASK_YAW_IGNORE
        p, v, a = pos or z3, vel or z3, acc or z3
        ms = int(time.monotonic() * 1000) & 0xFFFFFFFF
        self.send(M.MAVLink_set_position_target_local_ned_message(
            ms, self.sysid, self.compid, M.MAV_FRAME_LOCAL_NED, mask, p[0], p[1], p[2],
            v[0], v[1], v[2], a[0], a[1], a[2], yaw if yaw is not None else 0.0, 0.0))

    # ------------------------------------------------------------------ telemetry helpers
    def snapshot(self, wait_s: float = 1.5) -> Telemetry:
        """Pump for up to `wait_s` until position, attitude and the landed state have arrived."""
        end = time.monotonic() + wait_s
        if self.tm.home is None:  # HOME_POSITION streams slowly: ask for it (as MAVSDK does)
            self.send(M.MAVLink_command_long_message(
                *self.target, M.MAV_CMD_REQUEST_MESSAGE, 0, M.MAVLINK_MSG_ID_HOME_POSITION,
                0, 0, 0, 0, 0, 0))
        while time.monotonic() < end:
            if SNAPSHOT_TYPES <= self.tm.seen and self.tm.home is not None:
                break
            self.pump(0.05)
        return self.tm

    def wait_landed(self, timeout: float) -> None:
        self.wait_until(lambda tm: tm.landed_state == M.MAV_LANDED_STATE_ON_GROUND
                        and not tm.armed, timeout, "landed and disarmed")


def _f32(x: float) -> float:
    import struct

    return struct.unpack("<f", struct.pack("<f", x))[0]


class SimComponent:
    """The simulator as a MAVLink component (system N + 1, component 191) on its link port
    (UDP 4560 + N): disturbance injection with COMMAND_LONG MAV_CMD_USER_1 (`disturb`, see
    `vehicle_sim.injection`) and failure injection with MAV_CMD_USER_2 (`failure`, see
    `vehicle_sim.failure_command`). Sends no HEARTBEAT (the simulator follows whichever autopilot sent
    the last one)."""

    def __init__(self, host: str = "127.0.0.1", port: int = 4560, sysid: int = 1) -> None:
        import socket

        self.addr = (host, port)
        self.sysid = sysid
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("0.0.0.0", 0))
        self.sock.settimeout(0.05)
        self.mav = M.MAVLink(None, srcSystem=GCS_SYSID, srcComponent=GCS_COMPID)
        self.parser = M.MAVLink(None)
        self.parser.robust_parsing = True

    def close(self) -> None:
        self.sock.close()

    def disturb(self, kind: int, p2: float = 0.0, p3: float = 0.0, p4: float = 0.0,
                p5: float = math.nan, p6: float = math.nan, p7: float = math.nan,
                retries: int = 3, ack_timeout: float = 1.0) -> str:
        """Send one "inject disturbance" command; return the simulator's STATUSTEXT (what it did).

        Raises CommandError if refused or unanswered."""
        return self.command(M.MAV_CMD_USER_1, "disturbance", (float(kind), p2, p3, p4, p5, p6, p7),
                            retries, ack_timeout)

    def failure(self, kind: int, p2: float = math.nan, p3: float = math.nan, p4: float = math.nan,
                p5: float = math.nan, p6: float = math.nan, p7: float = math.nan,
                retries: int = 3, ack_timeout: float = 1.0) -> str:
        """Send one "inject failure" command (MAV_CMD_USER_2, `vehicle_sim.failure_command`;
        kind 0 clears); return the simulator's STATUSTEXT. Raises CommandError if refused."""
        return self.command(M.MAV_CMD_USER_2, "failure", (float(kind), p2, p3, p4, p5, p6, p7),
                            retries, ack_timeout)

    def command(self, cmd: int, what: str, params: tuple[float, ...], retries: int = 3,
                ack_timeout: float = 1.0) -> str:
        """COMMAND_LONG `cmd` to the simulator component until acknowledged; the STATUSTEXT that
        follows the ACK is the simulator's account of what it did (or why it refused)."""
        msg = M.MAVLink_command_long_message(self.sysid, SIM_COMPID, cmd, 0, *params)
        buf = msg.pack(self.mav)
        self.mav.seq = (self.mav.seq + 1) & 0xFF
        for _ in range(retries):
            try:
                self.sock.sendto(buf, self.addr)
            except OSError as e:
                raise CommandError(f"cannot reach the simulator at udp {self.addr[0]}:"
                                   f"{self.addr[1]}: {e.strerror}") from None
            end = time.monotonic() + ack_timeout
            result, text = None, ""
            while time.monotonic() < end:
                try:
                    data, _ = self.sock.recvfrom(65535)
                except (TimeoutError, BlockingIOError):
                    continue
                except ConnectionRefusedError:
                    continue
                for m in self.parser.parse_buffer(data) or []:
                    if m.get_type() == "COMMAND_ACK" and m.command == cmd:
                        result = m.result
                        end = min(end, time.monotonic() + 0.2)  # its STATUSTEXT follows
                    elif m.get_type() == "STATUSTEXT":
                        chunk = _text(m.text)
                        text = (text + chunk) if m.id else chunk
                        # (chunks of one text share an id; all arrive within the 0.2 s)
            if result is not None:
                if result != M.MAV_RESULT_ACCEPTED:
                    rname = enum_name("MAV_RESULT", result, "MAV_RESULT_")
                    raise CommandError(f"simulator refused the {what} ({rname})"
                                       + (f": {text}" if text else ""), result)
                return text
        raise CommandError(f"no answer from the simulator at udp {self.addr[0]}:{self.addr[1]} "
                           f"after {retries} tries; is coax-sitl running (--instance)?")
