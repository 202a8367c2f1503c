"""Telemetry streams: default rates per link, SET_MESSAGE_INTERVAL, REQUEST_MESSAGE,
REQUEST_DATA_STREAM.

Why per link: PX4 keeps one rate table per link, so MAVProxy asking for 4 Hz of everything on
the GCS link (its REQUEST_DATA_STREAM habit) does not change what MAVSDK gets on the API link.
Rates are in wall-clock seconds (the ``now`` passed to poll), so a ground station sees 1 Hz
heartbeats whatever the simulation speed; message timestamps are the autopilot's clock.
Each stream sends at most one message per poll, and all streams of a link together at most
TX_BUDGET messages per poll and TX_RATE_HZ a second, HEARTBEAT first: SET_MESSAGE_INTERVAL can raise one
stream to 500 Hz, but not a link's work per tick (HEARTBEAT counts too: it is first in every
poll, never starved, but cannot be raised past the budget). Due streams beyond it are deferred,
the most overdue sent first at the next poll, so every stream keeps going at a shared, lower
rate (counted in ``Link.stats.tx_deferred``; docs/safety.md, "Hostile load").
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from dataclasses import dataclass

from pymavlink.dialects.v20 import development as mavlink

from .commands import CommandArgs, CommandService
from .fit import Fitter
from .guard import ErrorCounter
from .links import Link, Peer
from .outbox import Outbox
from .vehicle import VehicleSnapshot

log = logging.getLogger(__name__)
M = mavlink

#: stream messages sent per link per poll at most; a stream is sent whole or put off (DEBUG_VECT
#: is 6 messages, NAMED_VALUE_FLOAT 11), so a poll never exceeds it unless one stream alone does:
#: the budget is kept at least the largest stream (tests/mavlink/test_hostile_load.py checks it).
#: The defaults need ≈ 1 a poll on average (≈ 170 messages/s at 200 polls/s).
TX_BUDGET = 12
#: ... and at most this many a second per link (a token bucket holding TX_BUDGET): 200 polls a
#: second of TX_BUDGET would still be 2 400 messages/s a link under SET_MESSAGE_INTERVAL overload,
#: a quarter of the control thread; the defaults need ≈ 170/s, one stream at 500 Hz fits beside
TX_RATE_HZ = 800.0

#: builder(snapshot, request_param2 or None) → message, list of messages, or None (not available)
Builder = Callable[[VehicleSnapshot, float | None], object]

#: REQUEST_DATA_STREAM groups (MAV_DATA_STREAM) → message ids, as ArduPilot/MAVProxy expect.
DATA_STREAMS: dict[int, tuple[int, ...]] = {
    M.MAV_DATA_STREAM_RAW_SENSORS: (M.MAVLINK_MSG_ID_GPS_RAW_INT,),
    M.MAV_DATA_STREAM_EXTENDED_STATUS: (
        M.MAVLINK_MSG_ID_SYS_STATUS,
        M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE,
        M.MAVLINK_MSG_ID_BATTERY_STATUS,
        M.MAVLINK_MSG_ID_MISSION_CURRENT,
    ),
    M.MAV_DATA_STREAM_RC_CHANNELS: (M.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW,),
    M.MAV_DATA_STREAM_POSITION: (
        M.MAVLINK_MSG_ID_LOCAL_POSITION_NED,
        M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT,
    ),
    M.MAV_DATA_STREAM_EXTRA1: (M.MAVLINK_MSG_ID_ATTITUDE, M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION),
    M.MAV_DATA_STREAM_EXTRA2: (M.MAVLINK_MSG_ID_VFR_HUD,),
    M.MAV_DATA_STREAM_EXTRA3: (
        M.MAVLINK_MSG_ID_ODOMETRY,
        M.MAVLINK_MSG_ID_ACTUATOR_OUTPUT_STATUS,
        M.MAVLINK_MSG_ID_DEBUG_VECT,
        M.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT,
    ),
}


@dataclass(slots=True)
class _Stream:
    interval: float  # [s]; 0 = off
    due: float = -math.inf


class TelemetryService:
    """Schedules the registered message builders on every link."""

    def __init__(self, outbox: Outbox, commands: CommandService) -> None:
        self.out = outbox
        self._builders: dict[int, Builder] = {}
        self._default: dict[int, float] = {}  # msgid → default interval [s]
        self._link_default: dict[str, dict[int, float]] = {}  # link name → msgid → interval [s]
        self._link_names: dict[int, str] = {}  # id(link) → its name
        self._streams: dict[int, dict[int, _Stream]] = {}  # id(link) → msgid → stream
        self._earliest = -math.inf
        self.snapshot = VehicleSnapshot()
        self._after_ack: list[tuple[Link, Peer, list]] = []
        self.fit = Fitter()  # every built message is clamped to its wire ranges (fit.py)
        self.errors = ErrorCounter("stream")  # builders that raised, by message name
        self.deferred = 0  # due stream messages put off by the output budget (all links)
        self._sizes: dict[int, int] = {}  # msgid → messages its builder made last time
        self._tokens: dict[int, tuple[float, float]] = {}  # id(link) → (tokens, when), TX_RATE_HZ
        commands.register(M.MAV_CMD_SET_MESSAGE_INTERVAL, self._cmd_set_interval)
        commands.register(M.MAV_CMD_GET_MESSAGE_INTERVAL, self._cmd_get_interval)
        commands.register(M.MAV_CMD_REQUEST_MESSAGE, self._cmd_request_message)
        self.handlers = {"REQUEST_DATA_STREAM": self._on_request_data_stream}

    # ------------------------------------------------------------------ registry
    def add(self, msgid: int, builder: Builder, default_hz: float = 0.0,
            link_hz: dict[str, float] | None = None) -> None:
        """Make ``msgid`` requestable, and streamed at ``default_hz`` on every link (0 = off);
        ``link_hz`` gives other defaults by link name (PX4's per-mode tables: HIGHRES_IMU on
        the API link only)."""
        self._builders[msgid] = builder
        self._default[msgid] = 1.0 / default_hz if default_hz > 0.0 else 0.0
        for name, hz in (link_hz or {}).items():
            self._link_default.setdefault(name, {})[msgid] = 1.0 / hz if hz > 0.0 else 0.0
        for lid, table in self._streams.items():
            table[msgid] = _Stream(self._default_for(self._link_names[lid], msgid))
        self._earliest = -math.inf

    def _default_for(self, link_name: str, msgid: int) -> float:
        own = self._link_default.get(link_name)
        if own is not None and msgid in own:
            return own[msgid]
        return self._default[msgid]

    def _table(self, link: Link) -> dict[int, _Stream]:
        t = self._streams.get(id(link))
        if t is None:
            name = getattr(link, "name", "")
            t = {mid: _Stream(self._default_for(name, mid)) for mid in self._default}
            self._streams[id(link)] = t
            self._link_names[id(link)] = name
        return t

    def interval(self, link: Link, msgid: int) -> float:
        s = self._table(link).get(msgid)
        return s.interval if s is not None else 0.0

    def set_interval(self, link: Link, msgid: int, interval_us: float) -> int:
        """MAV_CMD_SET_MESSAGE_INTERVAL semantics: −1 off, 0 default, > 0 interval in µs."""
        if msgid not in self._builders:
            return M.MAV_RESULT_UNSUPPORTED
        if not math.isfinite(interval_us) or interval_us < -1:
            return M.MAV_RESULT_DENIED
        s = self._table(link)[msgid]
        if interval_us == -1:
            s.interval = 0.0
        elif interval_us == 0:
            s.interval = self._default_for(getattr(link, "name", ""), msgid)
        else:
            s.interval = max(interval_us * 1e-6, 0.002)  # at most 500 Hz (the control rate)
        s.due = -math.inf
        self._earliest = -math.inf
        return M.MAV_RESULT_ACCEPTED

    # ------------------------------------------------------------------ requests
    def build(self, msgid: int, arg: float | None = None) -> list:
        """The message(s) of `msgid` now; a builder that raises is counted (guard.py) and
        gives nothing this time, and every message is fitted to its wire ranges (fit.py)."""
        b = self._builders.get(msgid)
        if b is None:
            return []
        try:
            r = b(self.snapshot, arg)
        except Exception:
            self.errors.record(_msg_name(msgid))
            return []
        if r is None:
            return []
        msgs = r if isinstance(r, list) else [r]
        fit = self.fit.fit
        for m in msgs:
            fit(m)
        return msgs

    def _cmd_request_message(self, link: Link, peer: Peer, a: CommandArgs):
        msgid = a.opt(1)
        if msgid is None or msgid != int(msgid) or int(msgid) not in self._builders:
            return M.MAV_RESULT_UNSUPPORTED
        msgs = self.build(int(msgid), a.opt(2))
        if not msgs:
            # PX4's answer (MavlinkReceiver::handle_request_message_command): DENIED in the
            # COMMAND_ACK and nothing else. No STATUSTEXT: MAVSDK asks for HOME_POSITION every
            # 2 s until home is set, and each refusal said so on the ground station's screen
            log.debug("REQUEST_MESSAGE %d: nothing to send yet", int(msgid))
            return M.MAV_RESULT_DENIED
        # The COMMAND_ACK is sent by the dispatcher right after; the message follows it.
        self.send_after_ack(link, peer, msgs)
        return M.MAV_RESULT_ACCEPTED

    def send_after_ack(self, link: Link, peer: Peer, msgs: list) -> None:
        """Queue `msgs` for `peer`, sent once the COMMAND_ACK being answered went out."""
        self._after_ack.append((link, peer, msgs))

    def flush_requested(self) -> None:
        """Send messages asked for by REQUEST_MESSAGE (after their COMMAND_ACK went out)."""
        while self._after_ack:
            link, peer, msgs = self._after_ack.pop(0)
            for m in msgs:
                self.out.reply(link, peer, m)

    def _cmd_set_interval(self, link: Link, peer: Peer, a: CommandArgs):
        msgid, iv = a.opt(1), a.opt(2)
        if msgid is None or iv is None or msgid != int(msgid):
            return M.MAV_RESULT_DENIED, "SET_MESSAGE_INTERVAL needs a message id and an interval"
        return self.set_interval(link, int(msgid), iv)

    def _cmd_get_interval(self, link: Link, peer: Peer, a: CommandArgs):
        msgid = a.opt(1)
        if msgid is None or int(msgid) not in self._builders:
            return M.MAV_RESULT_UNSUPPORTED
        iv = self.interval(link, int(msgid))
        self._after_ack.append(
            (
                link,
                peer,
                [M.MAVLink_message_interval_message(int(msgid), round(iv * 1e6) if iv else -1)],
            )
        )
        return M.MAV_RESULT_ACCEPTED

    def _on_request_data_stream(self, link: Link, peer: Peer, m) -> None:
        rate = m.req_message_rate
        groups = (
            list(DATA_STREAMS) if m.req_stream_id == M.MAV_DATA_STREAM_ALL else [m.req_stream_id]
        )
        for g in groups:
            for msgid in DATA_STREAMS.get(g, ()):
                if not m.start_stop or rate == 0:
                    self.set_interval(link, msgid, -1)
                else:
                    self.set_interval(link, msgid, 1e6 / rate)

    # ------------------------------------------------------------------ poll
    def poll(self, now: float, links: list[Link]) -> None:
        if now < self._earliest:
            return
        earliest = math.inf
        built: dict[int, list] = {}
        hb = M.MAVLINK_MSG_ID_HEARTBEAT
        for link in links:
            due: list[tuple[bool, float, int, int, _Stream]] = []
            for i, (msgid, s) in enumerate(self._table(link).items()):
                if s.interval <= 0.0:
                    continue
                if s.due == -math.inf:
                    # first time: spread the streams over their period (golden-ratio phases),
                    # so they do not all fall on the same tick every second
                    s.due = now + s.interval * ((i * 0.6180339887) % 1.0) if msgid != hb else now
                if now >= s.due:
                    due.append((msgid != hb, s.due, i, msgid, s))  # HEARTBEAT, then most overdue
                elif s.due < earliest:
                    earliest = s.due
            due.sort()
            tok, t_tok = self._tokens.get(id(link), (float(TX_BUDGET), now))
            tok = min(float(TX_BUDGET), tok + (now - t_tok) * TX_RATE_HZ)
            budget = start = int(tok)
            full = budget >= TX_BUDGET
            waiting = False
            for _, _, _, msgid, s in due:
                # a stream goes whole or waits (judged by its last size, before building: some
                # builders reset what they report); alone in a full poll it goes whatever its
                # size; once one waits, the less overdue behind it wait too (no overtaking)
                size = self._sizes.get(msgid, TX_BUDGET)  # not built yet: first in a poll
                if waiting or budget <= 0 or (size > budget and not (full and budget == start)):
                    waiting = True
                    link.stats.tx_deferred += 1
                    self.deferred += 1
                    earliest = now  # still due: first at the next poll (the most overdue)
                    continue
                msgs = built.get(msgid)
                if msgs is None:
                    msgs = self.build(msgid)
                    built[msgid] = msgs
                    self._sizes[msgid] = len(msgs)
                for m in msgs:
                    try:
                        link.send(m)
                    except Exception:  # a field fit.py does not know how to clamp
                        self.errors.record(_msg_name(msgid) + " (send)")
                budget -= len(msgs)
                # keep the phase, but never try to catch up a backlog
                s.due = s.due + s.interval if now - s.due < s.interval else now + s.interval
                if s.due < earliest:
                    earliest = s.due
            sent = start - budget
            self._tokens[id(link)] = (tok - sent, now)
            if sent > link.stats.tx_poll_streamed_max:
                link.stats.tx_poll_streamed_max = sent
        self._earliest = earliest


def _msg_name(msgid: int) -> str:
    cls = M.mavlink_map.get(msgid)
    return cls.msgname if cls is not None else f"message {msgid}"
