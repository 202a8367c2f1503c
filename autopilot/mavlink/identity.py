"""Identity: HEARTBEAT, AUTOPILOT_VERSION, AVAILABLE_MODES / CURRENT_MODE, PING and TIMESYNC.

Why these answers: QGroundControl creates a vehicle from a HEARTBEAT of component 1, picks its
firmware plugin from HEARTBEAT.autopilot, then asks for AUTOPILOT_VERSION (REQUEST_MESSAGE 148)
and decides from its capability bits whether to use MISSION_INT, fences and rally points; MAVSDK
reads the same bits before a mission upload. The bits below are the honest set: only what the
services implement.

The identity (parameter MAV_IDENTITY, `--identity`): `px4` says MAV_AUTOPILOT_PX4, so QGC loads
its PX4 plugin (guided actions, orbit, PX4 mode names) and pymavlink/MAVProxy use their PX4 mode
map. That plugin warns on every connect about a PX4 older than 1.4.1, so with this identity
flight_sw_version carries the PX4 release whose MAVLink dialect is spoken (PX4_DIALECT) and
middleware_sw_version our own version. `generic` is MAV_AUTOPILOT_GENERIC with our version only
(docs/mavlink.md#identity).
"""

from __future__ import annotations

from pymavlink.dialects.v20 import development as mavlink

from autopilot.commander.gcs_params import IDENTITY_PX4
from autopilot.params import ParamRegistry

from .commands import CommandArgs, CommandService
from .links import Link, Peer
from .modes import ModeTable
from .outbox import Outbox
from .streams import Builders
from .telemetry import TelemetryService

M = mavlink

CAPABILITIES = (
    M.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT  # legacy MISSION_ITEM accepted and served
    | M.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
    | M.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    | M.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
    | M.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE  # REAL32, INT32_WIRE bytewise (params.py)
    | M.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
    | M.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
    | M.MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET  # offboard.py: attitude or body rates + thrust
    | M.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    | M.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
    | M.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY
    | M.MAV_PROTOCOL_CAPABILITY_FTP  # read-only MAVLink FTP v1 (ftp.py)
)

#: flight_sw_version 0.1.0, type "official release" in the low byte (PX4's layout)
SW_VERSION = (0 << 24) | (1 << 16) | (0 << 8) | M.FIRMWARE_VERSION_TYPE_OFFICIAL
#: with the PX4 identity: the PX4 release whose dialect (modes, guided commands) is spoken, 1.15.0
PX4_DIALECT = (1 << 24) | (15 << 16) | (0 << 8) | M.FIRMWARE_VERSION_TYPE_OFFICIAL
CUSTOM_VERSION = list(b"coaxplt")[:8] + [0]  # flight_custom_version: 8 bytes QGC shows as text

AUTOPILOT_TYPES = {0: M.MAV_AUTOPILOT_GENERIC, IDENTITY_PX4: M.MAV_AUTOPILOT_PX4}


class IdentityService:
    def __init__(
        self,
        outbox: Outbox,
        telemetry: TelemetryService,
        commands: CommandService,
        builders: Builders,
        modes: ModeTable,
        sysid: int,
        registry: ParamRegistry | None = None,
    ) -> None:
        self.out = outbox
        self.tm = telemetry
        self.modes = modes
        self.sysid = sysid
        self.builders = builders
        self._last_mode: tuple[int, bool] | None = None
        self._registry = registry
        if registry is not None and "MAV_IDENTITY" in registry:
            registry.on_change("MAV_IDENTITY", lambda *_: self._apply_identity())
        self._apply_identity()
        b = builders
        telemetry.add(M.MAVLINK_MSG_ID_HEARTBEAT, lambda s, a: b.heartbeat(s), 1.0)
        telemetry.add(M.MAVLINK_MSG_ID_CURRENT_MODE, lambda s, a: b.current_mode(s), 0.5)
        telemetry.add(M.MAVLINK_MSG_ID_AUTOPILOT_VERSION, lambda s, a: self.autopilot_version())
        telemetry.add(M.MAVLINK_MSG_ID_AVAILABLE_MODES, lambda s, a: self._available(a))
        commands.register(M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, self._cmd_capabilities)
        self.handlers = {
            "PING": self._on_ping,
            "TIMESYNC": self._on_timesync,
            "AUTOPILOT_VERSION_REQUEST": self._on_version_request,
        }

    @property
    def px4(self) -> bool:
        return self.builders.autopilot_type == M.MAV_AUTOPILOT_PX4

    def _apply_identity(self) -> None:
        reg = self._registry
        ident = int(reg.get("MAV_IDENTITY")) if reg is not None and "MAV_IDENTITY" in reg else 0
        self.builders.autopilot_type = AUTOPILOT_TYPES.get(ident, M.MAV_AUTOPILOT_GENERIC)

    def autopilot_version(self):
        uid = (0x434F4158 << 8) | (self.sysid & 0xFF)  # "COAX" + sysid: stable per instance
        return M.MAVLink_autopilot_version_message(
            CAPABILITIES,
            PX4_DIALECT if self.px4 else SW_VERSION,
            SW_VERSION if self.px4 else 0,
            0,
            0,
            CUSTOM_VERSION if self.px4 else [0] * 8,
            [0] * 8,
            [0] * 8,
            0,
            0,
            uid,
            [0] * 18,
        )

    def _available(self, index: float | None):
        msgs = self.modes.available_modes()
        if index is None or index == 0:
            return msgs
        i = int(index)
        return [msgs[i - 1]] if 1 <= i <= len(msgs) else None

    def _cmd_capabilities(self, link: Link, peer: Peer, a: CommandArgs):
        self.tm.send_after_ack(link, peer, [self.autopilot_version()])
        return M.MAV_RESULT_ACCEPTED

    def _on_version_request(self, link: Link, peer: Peer, m) -> None:
        self.out.reply(link, peer, self.autopilot_version())

    def _on_ping(self, link: Link, peer: Peer, m) -> None:
        # A request has target 0/0; a reply to someone else's ping is not ours to answer.
        if m.target_system == 0 and m.target_component == 0:
            self.out.reply(
                link,
                peer,
                M.MAVLink_ping_message(m.time_usec, m.seq, peer.sysid, peer.compid),
            )

    def _on_timesync(self, link: Link, peer: Peer, m) -> None:
        if m.tc1 == 0:  # a request: answer with our clock in ns and their ts1
            now_ns = int(self.tm.snapshot.t * 1e9)
            self.out.reply(link, peer, M.MAVLink_timesync_message(now_ns, m.ts1))

    def poll(self) -> None:
        """A HEARTBEAT and CURRENT_MODE at once on a mode or arming change, not only at 1 Hz
        (MAVSDK's offboard start and QGC's arm button wait for the heartbeat to show it)."""
        snap = self.tm.snapshot
        state = (snap.custom_mode, snap.armed)
        if self._last_mode is not None and state != self._last_mode:
            for mid in (M.MAVLINK_MSG_ID_HEARTBEAT, M.MAVLINK_MSG_ID_CURRENT_MODE):
                for msg in self.tm.build(mid):
                    self.out.broadcast(msg)
        self._last_mode = state
