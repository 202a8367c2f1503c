"""``MavlinkServices``: the one object the autopilot loop holds for everything ground-station.

Per control tick the loop calls ``poll(now)`` once. It reads at most ``max_rx`` datagrams per
link and parses at most a frame and byte budget of them (``links.RX_FRAME_BUDGET``,
``RX_BYTE_BUDGET``), dispatches each message to the service that handles it, then lets every
service send what is due (telemetry within ``telemetry.TX_BUDGET`` per link, parameter
streams, mission retries, STATUSTEXT), each with a bounded budget. So a flood of
ground-station traffic costs a bounded amount of time per tick and waits in the socket buffer
(or is dropped and counted) instead of delaying control (docs/safety.md, "Hostile load").

Input filtering (counted in ``stats``): messages addressed to another system or component are
ignored; our own echo (same sysid/compid) is ignored; a message without a handler is counted as
unhandled; malformed, truncated and unknown packets are counted per link (``Link.stats``).
A handler, a stream builder or a service's poll that raises is counted by name and logged once
(guard.py), never propagated into the control loop: ``errors()`` gives the counts, and
NAMED_VALUE_FLOAT ``MAV_ERR`` / ``MAV_SAT`` carry the totals of those and of the fields the
encoders had to saturate (fit.py).
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable, Collection, Sequence
from dataclasses import dataclass
from pathlib import Path

from pymavlink.dialects.v20 import development as mavlink

from autopilot.params import ParamRegistry

from .actions import ActionService
from .commands import CommandService
from .failure_inject import FailureInjectService
from .ftp import FtpService
from .ftp_files import ServedRoot
from .guard import ErrorCounter
from .identity import IdentityService
from .links import Endpoint, Link, Peer
from .logs import LogService
from .metadata import MetadataService
from .missions import MissionService, MissionStore
from .modes import ModeTable
from .offboard import OffboardService
from .outbox import Outbox
from .params import ParamService
from .signing import Auth, SigningError, SigningState, allowed_unsigned, setup_refusal_text
from .statustext import StatusTextService
from .sticks import ManualControlService
from .storage import BackgroundWriter
from .streams import Builders
from .telemetry import TelemetryService
from .vehicle import VehicleSnapshot

log = logging.getLogger(__name__)
M = mavlink

#: Default stream rates [Hz] on every link (SET_MESSAGE_INTERVAL / REQUEST_DATA_STREAM change them).
DEFAULT_RATES_HZ: dict[int, float] = {
    M.MAVLINK_MSG_ID_SYS_STATUS: 1.0,
    M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: 1.0,
    M.MAVLINK_MSG_ID_BATTERY_STATUS: 1.0,
    M.MAVLINK_MSG_ID_GPS_RAW_INT: 2.0,
    M.MAVLINK_MSG_ID_ESTIMATOR_STATUS: 1.0,  # sent only with the `ekf` estimator
    M.MAVLINK_MSG_ID_HOME_POSITION: 0.5,
    M.MAVLINK_MSG_ID_ATTITUDE: 20.0,
    M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: 10.0,
    M.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 10.0,
    M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 10.0,
    M.MAVLINK_MSG_ID_ODOMETRY: 10.0,
    M.MAVLINK_MSG_ID_VFR_HUD: 4.0,
    M.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW: 2.0,
    M.MAVLINK_MSG_ID_ACTUATOR_OUTPUT_STATUS: 5.0,
    M.MAVLINK_MSG_ID_MISSION_CURRENT: 1.0,
    M.MAVLINK_MSG_ID_DEBUG_VECT: 10.0,  # the controller's vectors (6 messages per period)
    M.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT: 1.0,  # saturation, thrust, tick statistics
    M.MAVLINK_MSG_ID_HIGHRES_IMU: 0.0,  # requestable everywhere; streamed on the API link only
}

#: the API link's name (`autopilot.mavlink.wiring`): PX4 streams its "onboard" table there
API_LINK_NAME = "autopilot API link"
#: per-link defaults that differ from DEFAULT_RATES_HZ [Hz]: HIGHRES_IMU at 50 Hz on the API link,
#: as PX4's onboard mode (the one its SITL gives UDP 14540); PX4's normal mode (the GCS link) does
#: not stream it
LINK_RATES_HZ: dict[str, dict[int, float]] = {
    API_LINK_NAME: {M.MAVLINK_MSG_ID_HIGHRES_IMU: 50.0},
}


#: a GCS whose last HEARTBEAT is at most this old (wall clock) counts as heard [s]
GCS_FRESH_WALL_S = 1.5


@dataclass(slots=True)
class ServiceStats:
    rx_dispatched: int = 0
    rx_other_target: int = 0
    rx_own_echo: int = 0
    rx_unhandled: int = 0
    handler_errors: int = 0  # handlers that raised (by message: MavlinkServices.handler_failures)
    errors_caught: int = 0  # every exception the guards caught (by where: MavlinkServices.errors())
    fields_saturated: int = 0  # fields fit.py clamped before packing (by message: Fitter.stats)


class MavlinkServices:
    """All MAVLink microservices over a set of links (see module doc)."""

    def __init__(
        self,
        registry: ParamRegistry,
        commander,
        vehicle: Callable[[], VehicleSnapshot],
        links: Sequence[Endpoint | Link],
        *,
        sysid: int = 1,
        compid: int = M.MAV_COMP_ID_AUTOPILOT1,
        param_file: Path | None = None,
        mission_file: Path | None = None,
        thrust_max: float = 8.0,
        max_rx: int = 16,
        clock: Callable[[], float] = time.monotonic,
        tap: Callable[[bytes], None] | None = None,
        restore_mission: bool = True,
        signing_file: Path | None = None,
        signing_key: bytes | None = None,
        signing_trusted: Collection[str] = (),
        ftp_roots: Sequence[ServedRoot] = (),
        metadata_dir: Path | None = None,
        log_dir: Path | str | None = None,
        sim_addr: tuple[str, int] | None = None,
    ) -> None:
        self.sysid, self.compid = sysid, compid
        self.vehicle = vehicle
        self.clock = clock
        self.max_rx = max_rx
        self.links: list[Link] = [
            ln if isinstance(ln, Link) else Link(ln, sysid, compid, tap=tap) for ln in links
        ]
        self.stats = ServiceStats()
        self.handler_failures = ErrorCounter("handler")  # by message name
        self.poll_failures = ErrorCounter("service poll")  # by service
        self.out = Outbox(self.links)
        self.text = StatusTextService(self.out)
        # MAVLink 2 signing: one key for every link (signing.py); the file is read before
        # anything is received so a stored key protects the vehicle from the first packet.
        self.signing = SigningState(signing_file, signing_key)
        if self.signing.problem:
            self.text.error(self.signing.problem)
        for said in (self.signing.repaired, self.signing.unsaved):
            if said:
                self.text.warning(said)
        for i, ln in enumerate(self.links):
            ln.signing = self.signing
            ln.link_id = i
            self.signing.apply_to(ln.encoder, i)
        self._refusal_said = -1e9
        # names of the links on which an unsigned SETUP_SIGNING is taken (signing.py)
        self.signing_trusted = frozenset(signing_trusted)
        unknown = self.signing_trusted - {ln.name for ln in self.links}
        if unknown:
            raise ValueError(f"signing_trusted names no link: {', '.join(sorted(unknown))}")
        self.modes = ModeTable()
        self.builders = Builders(self.modes, thrust_max)
        self.commands = CommandService(self.out, self.text, sysid, compid)
        self.telemetry = TelemetryService(self.out, self.commands)
        self.identity = IdentityService(
            self.out, self.telemetry, self.commands, self.builders, self.modes, sysid, registry
        )
        self.params = ParamService(registry, self.out, self.text, param_file)
        self._writer = BackgroundWriter() if mission_file is not None else None
        self.missions = MissionService(
            commander, self.out, self.text, self.commands, MissionStore(mission_file, self._writer)
        )
        self.missions.fit = self.telemetry.fit  # one count of saturated fields (fit.py)
        self.actions = ActionService(
            commander, self.commands, self.telemetry, self.builders, self.modes, self.params, self.text
        )
        self.offboard = OffboardService(commander, self.text, self.telemetry, self.builders)
        self.sticks = ManualControlService(commander, self.text, self.telemetry, sysid)
        # component metadata (parameter docs for the GCS), served over read-only FTP (ftp.py)
        self.metadata = MetadataService(registry, self.telemetry, compid, metadata_dir)
        if self.metadata.problem:  # the state directory is not writable: said once, flying on
            self.text.warning(self.metadata.problem)
        self.ftp = FtpService(self.out, [self.metadata.root, *ftp_roots])
        # log download of the flights' .ulg (logs.py)
        self.logs = LogService(log_dir, self.out, self.text, lambda: self.telemetry.snapshot.armed)
        # MAV_CMD_INJECT_FAILURE, relayed to the simulator at `sim_addr` (failure_inject.py)
        self.failures = FailureInjectService(self.commands, registry, self.text, sim_addr, sysid, clock)
        self.failures.links = self.links  # MAVLink signal OFF cuts them
        self._add_streams()
        self.handlers: dict[str, Callable[[Link, Peer, object], None]] = {}
        for svc in (
            self.commands,
            self.telemetry,
            self.identity,
            self.params,
            self.missions,
            self.actions,
            self.offboard,
            self.sticks,
            self.ftp,
            self.logs,
        ):
            for name, h in svc.handlers.items():
                if name in self.handlers:
                    raise RuntimeError(f"two services handle {name}")
                self.handlers[name] = h
        self.handlers["HEARTBEAT"] = self._on_heartbeat
        self.handlers["SETUP_SIGNING"] = self._on_setup_signing
        # Messages we hear and need not answer (other vehicles' and ground stations' traffic).
        self._ignored = {"STATUSTEXT", "SYSTEM_TIME", "RADIO_STATUS"}
        self._gcs_heartbeat = getattr(commander, "gcs_heartbeat", None)
        self._gcs_heard_wall = -math.inf  # wall time of the last GCS HEARTBEAT
        self.telemetry.snapshot = vehicle()
        if restore_mission:
            self.missions.restore()

    def _add_streams(self) -> None:
        b = self.builders
        add = self.telemetry.add
        r = DEFAULT_RATES_HZ
        table = {
            M.MAVLINK_MSG_ID_SYS_STATUS: b.sys_status,
            M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: b.extended_sys_state,
            M.MAVLINK_MSG_ID_BATTERY_STATUS: b.battery_status,
            M.MAVLINK_MSG_ID_GPS_RAW_INT: b.gps_raw_int,
            M.MAVLINK_MSG_ID_ESTIMATOR_STATUS: b.estimator_status,
            M.MAVLINK_MSG_ID_HOME_POSITION: b.home_position,
            M.MAVLINK_MSG_ID_ATTITUDE: b.attitude,
            M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: b.attitude_quaternion,
            M.MAVLINK_MSG_ID_LOCAL_POSITION_NED: b.local_position_ned,
            M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: b.global_position_int,
            M.MAVLINK_MSG_ID_ODOMETRY: b.odometry,
            M.MAVLINK_MSG_ID_VFR_HUD: b.vfr_hud,
            M.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW: b.servo_output_raw,
            M.MAVLINK_MSG_ID_ACTUATOR_OUTPUT_STATUS: b.actuator_output_status,
            M.MAVLINK_MSG_ID_MISSION_CURRENT: b.mission_current,
            M.MAVLINK_MSG_ID_DEBUG_VECT: b.controller_vectors,
            M.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT: b.controller_values,
            M.MAVLINK_MSG_ID_HIGHRES_IMU: b.highres_imu,
        }
        for msgid, fn in table.items():
            per_link = {name: rates[msgid] for name, rates in LINK_RATES_HZ.items() if msgid in rates}
            add(msgid, (lambda f: lambda s, a: f(s))(fn), r[msgid], per_link or None)

    # ------------------------------------------------------------------ the per-tick call
    def poll(self, now: float | None = None) -> None:
        """Receive (bounded), dispatch, and send what is due. Call often (the SITL: at most every
        `wiring.POLL_PERIOD_S`); events of the ticks in between come from the snapshot source."""
        if now is None:
            now = self.clock()
        snap = self.vehicle()
        self.telemetry.snapshot = snap
        if self.signing.enabled:
            self.signing.tick(time.time())
            for ln in self.links:
                self.signing.apply_to(ln.encoder, ln.link_id)
        self.offboard.now = now
        self.missions.now = now
        self.ftp.now = now
        for link in self.links:
            try:
                for peer, msg in link.receive(now, self.max_rx):
                    self._dispatch(link, peer, msg)
            except Exception:  # the handlers are guarded in _dispatch: this is the rest of it
                self.poll_failures.record(f"receive on {link.name}")
        if now - self._gcs_heard_wall <= GCS_FRESH_WALL_S and self._gcs_heartbeat is not None:
            # Ground stations beat at 1 Hz of *wall* time; the commander's loss timer runs on
            # simulated time. While the last beat is fresh on the wall clock the GCS counts as
            # heard at every tick, so a SITL at N× real time does not mistake 1 Hz for silence.
            self._gcs_heartbeat(snap.t)
        try:
            for ev in snap.events:
                self.text.event(ev.severity, ev.text)
            for seq in snap.reached:
                self.missions.item_reached(seq)
        except Exception:
            self.poll_failures.record("events")
        self._update_comm_counters()
        guarded = self._guarded
        guarded("identity", self.identity.poll)
        guarded("missions", lambda: self.missions.poll(
            now, snap.mission_seq, lambda: self.builders.mission_current(snap)))
        guarded("telemetry", lambda: self.telemetry.poll(now, self.links))
        guarded("params", self.params.poll)
        guarded("ftp", lambda: self.ftp.poll(now))
        guarded("logs", self.logs.poll)
        guarded("failures", self.failures.poll)
        guarded("statustext", self.text.poll)
        if int(now) != int(getattr(self, "_last_expire", -1.0)):
            self._last_expire = now
            for link in self.links:
                link.expire_peers(now)

    def poll_downloads(self, now: float | None = None,
                       behind: Callable[[], bool] | None = None) -> bool:
        """Between two full passes, while a log download is under way on the ground: receive
        on that one link (bounded as in `poll`, every message dispatched as there) and send its
        LOG_DATA within the log service's time budget. Why: a client that asks for the next
        chunks only once it has the last ones (MAVSDK's log_files) is served at the loop's tick
        rate instead of at the 5 ms services pass (autopilot/mavlink/logs.py). False, and
        nothing read, when no download is under way or `behind()` (asked only then) says the
        control loop is late."""
        link = self.logs.download_link()
        if link is None:
            return False
        if behind is not None and behind():
            self.logs.deferred += 1
            return False
        if now is None:
            now = self.clock()
        self.offboard.now = now
        self.missions.now = now
        self.ftp.now = now
        try:
            for peer, msg in link.receive(now, self.max_rx):
                self._dispatch(link, peer, msg)
        except Exception:
            self.poll_failures.record(f"receive on {link.name}")
        self._guarded("logs", self.logs.poll)
        return True

    def _dispatch(self, link: Link, peer: Peer, msg) -> None:
        hdr = msg.get_header()
        if hdr.srcSystem == self.sysid and hdr.srcComponent == self.compid:
            self.stats.rx_own_echo += 1
            return
        ts = getattr(msg, "target_system", 0)
        tc = getattr(msg, "target_component", 0)
        if (ts != 0 and ts != self.sysid) or (tc != 0 and tc != self.compid):
            self.stats.rx_other_target += 1
            return
        if not self.failures.hears(msg):  # the links cut by a MAVLink signal failure
            return
        name = msg.get_type()
        if self.signing.enabled:
            auth = getattr(msg, "_coax_auth", Auth.UNSIGNED)
            if auth != Auth.SIGNED and (auth != Auth.UNSIGNED or not allowed_unsigned(msg)):
                self._refuse_unsigned(link, peer, msg, auth)
                return
        h = self.handlers.get(name)
        if h is None:
            if name not in self._ignored:
                self.stats.rx_unhandled += 1
            return
        self.stats.rx_dispatched += 1
        try:
            h(link, peer, msg)
        except Exception:
            self.stats.handler_errors += 1
            self.handler_failures.record(name)
        self._guarded("requested messages", self.telemetry.flush_requested)

    def _guarded(self, name: str, fn: Callable[[], object]) -> None:
        """One service's part of the pass: an exception is counted and logged once (guard.py),
        and the pass goes on with the next service."""
        try:
            fn()
        except Exception:
            self.poll_failures.record(name)

    def errors(self) -> dict[str, int]:
        """Every exception caught in the services, by where (``handler MSG``, ``stream MSG``,
        ``command CMD``, ``service poll NAME``) → count."""
        out: dict[str, int] = {}
        for ec in (self.handler_failures, self.telemetry.errors, self.commands.errors,
                   self.poll_failures):
            for k, n in ec.counts.items():
                out[f"{ec.what} {k}"] = n
        return out

    def _update_error_counters(self) -> None:
        st, b = self.stats, self.builders
        st.errors_caught = (self.handler_failures.total + self.telemetry.errors.total
                            + self.commands.errors.total + self.poll_failures.total)
        st.fields_saturated = self.telemetry.fit.stats.fields  # missions share this Fitter
        b.service_errors, b.saturated_fields = st.errors_caught, st.fields_saturated

    def _on_heartbeat(self, link: Link, peer: Peer, msg) -> None:
        """A ground station's HEARTBEAT keeps the commander's GCS-link-loss failsafe quiet
        (with signing on, only a signed one: an unsigned sender must not hold off Return)."""
        if self.signing.enabled and getattr(msg, "_coax_auth", Auth.UNSIGNED) != Auth.SIGNED:
            return
        if msg.type == M.MAV_TYPE_GCS and self._gcs_heartbeat is not None:
            self._gcs_heard_wall = self.clock()
            self._gcs_heartbeat(self.telemetry.snapshot.t)

    # ------------------------------------------------------------------ signing
    def _on_setup_signing(self, link: Link, peer: Peer, msg) -> None:
        """SETUP_SIGNING (256): install, replace or (all-zero key) remove the key. Reaching
        here means it was signed with the current key, or signing was off (see _dispatch); with
        signing off, only a link marked trusted may set the first key."""
        if msg.target_system != self.sysid:
            self.stats.rx_other_target += 1
            return
        if not self.signing.enabled and link.name not in self.signing_trusted:
            self.signing.stats.setup_refused += 1
            self._say_refusal(setup_refusal_text(link.name, peer.sysid, peer.compid))
            return
        key = bytes(msg.secret_key)
        try:
            self.signing.set_key(key, msg.initial_timestamp)
        except (SigningError, OSError) as e:
            self.text.error(f"Signing key not stored: {e}")
            return
        for ln in self.links:
            self.signing.apply_to(ln.encoder, ln.link_id)
        if self.signing.enabled:
            self.text.info(f"MAVLink signing on (key from {peer.sysid}/{peer.compid})")
        else:
            self.text.warning(f"MAVLink signing off (by {peer.sysid}/{peer.compid})")

    def _refuse_unsigned(self, link: Link, peer: Peer, msg, auth: Auth) -> None:
        """A state-changing message without a valid signature: counted, answered with the
        protocol's "no" where it has one, said (at most every 2 s)."""
        self.signing.stats.refused += 1
        name = msg.get_type()
        why = {Auth.UNSIGNED: "unsigned", Auth.BAD_SIGNATURE: "bad signature",
               Auth.REPLAY: "replayed (old timestamp)",
               Auth.FUTURE: "timestamp over 60 s ahead of the vehicle clock"}[auth]
        if auth == Auth.UNSIGNED:  # a replay or forgery gets no answer
            if name in ("COMMAND_LONG", "COMMAND_INT"):
                self.out.reply(link, peer, M.MAVLink_command_ack_message(
                    msg.command, M.MAV_RESULT_DENIED, 0, 0, peer.sysid, peer.compid))
            elif name in ("MISSION_COUNT", "MISSION_CLEAR_ALL"):
                self.out.reply(link, peer, M.MAVLink_mission_ack_message(
                    peer.sysid, peer.compid, M.MAV_MISSION_DENIED, msg.mission_type))
            elif name == "PARAM_SET":
                self.params.echo(link, peer, msg.param_id)
        self._say_refusal(f"Refused {name} from {peer.sysid}/{peer.compid}: {why}; signing is on")

    def _say_refusal(self, text: str) -> None:
        """A refusal's STATUSTEXT, at most every 2 s (a flood of refusals is only counted)."""
        now = time.monotonic()
        if now - self._refusal_said > 2.0:
            self._refusal_said = now
            self.text.warning(text)

    def _update_comm_counters(self) -> None:
        self._update_error_counters()
        bad = sum(ln.stats.rx_bad + ln.stats.rx_truncated for ln in self.links)
        total = sum(ln.stats.rx_datagrams for ln in self.links)
        self.builders.comm_errors = bad
        self.builders.comm_drop = int(10000 * bad / total) if total else 0

    # ------------------------------------------------------------------ misc
    def statustext(self, severity: int, text: str) -> None:
        self.text.say(severity, text)

    def close(self) -> None:
        """Flush pending parameter and mission saves, close the sockets."""
        self.params.close()
        self.ftp.close()
        self.metadata.close()
        if self.signing.enabled:
            try:
                self.signing.save()  # the timestamp high-water mark, against replays after restart
            except OSError as e:
                log.warning("storing the signing timestamp failed: %s", e)
        if self._writer is not None:
            self._writer.close()
        self.logs.close()
        self.failures.close()
        for link in self.links:
            link.close()
