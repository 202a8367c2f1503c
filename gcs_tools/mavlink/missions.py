"""Missions: the upload / download / clear handshakes with MISSION_INT items (1.5 s timeouts,
5 retries, the protocol defaults), for plan, fence and rally lists."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

from gcs_tools.mavlink.connection import Connection
from gcs_tools.mavlink.errors import GcsError, M, MissionError, enum_name

MISSION_TIMEOUT_S = 1.5
MISSION_RETRIES = 5
ITEM_TIMEOUT_S, ITEM_RETRIES = 0.25, 20  # download item requests (lossy links)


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


class MissionService:
    """The mission microservice over one connection."""

    def __init__(self, link: Connection) -> None:
        self.link = link

    def mission_upload(self, items: list[WireItem], mission_type: int = 0) -> None:
        """MISSION_COUNT → answer each MISSION_REQUEST(_INT) → MISSION_ACK (must be ACCEPTED)."""
        since = time.monotonic()
        tgt = self.link.target
        count = M.MAVLink_mission_count_message(tgt[0], tgt[1], len(items), mission_type)
        self.link.send(count)
        tries = 0
        last = count  # what we sent last: resent on a timeout (a lost request or a lost ACK)
        end = time.monotonic() + MISSION_TIMEOUT_S
        while True:
            if time.monotonic() > end:
                tries += 1
                if tries >= MISSION_RETRIES:
                    raise MissionError(f"mission upload: the vehicle stopped answering after "
                                       f"{MISSION_RETRIES} tries")
                self.link.send(last)
                end = time.monotonic() + MISSION_TIMEOUT_S
            for m in self.link.pump(0.05):
                t = m.get_type()
                if m.get_srcComponent() != self.link.compid:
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
                    self.link.send(last)
                    end = time.monotonic() + MISSION_TIMEOUT_S
                    tries = 0
                elif t == "MISSION_ACK" and getattr(m, "mission_type", 0) == mission_type:
                    if m.type == M.MAV_MISSION_ACCEPTED:
                        return
                    reason = self.link.reason(since)
                    rname = enum_name("MAV_MISSION_RESULT", m.type, "MAV_MISSION_")
                    raise MissionError(f"mission upload refused ({rname})"
                                       + (f": {reason}" if reason else ""))

    def mission_download(self, mission_type: int = 0) -> list[WireItem]:
        tgt = self.link.target
        req_list = M.MAVLink_mission_request_list_message(tgt[0], tgt[1], mission_type)
        m = self._request(req_list, lambda m: self.link.from_vehicle(m, "MISSION_COUNT")
                          and getattr(m, "mission_type", 0) == mission_type, "MISSION_COUNT")
        n = m.count
        items: list[WireItem] = []
        for seq in range(n):
            req = M.MAVLink_mission_request_int_message(tgt[0], tgt[1], seq, mission_type)
            # items: the protocol's item timeout (250 ms), 20 tries, as the vehicle asks for them
            it = self._request(req, lambda m, s=seq: self.link.from_vehicle(m, "MISSION_ITEM_INT")
                               and m.seq == s and getattr(m, "mission_type", 0) == mission_type,
                               f"MISSION_ITEM_INT {seq}", ITEM_TIMEOUT_S, ITEM_RETRIES)
            items.append(WireItem.from_msg(it))
        self.link.send(M.MAVLink_mission_ack_message(tgt[0], tgt[1], M.MAV_MISSION_ACCEPTED,
                                                mission_type))
        return items

    def mission_clear(self, mission_type: int = 0) -> None:
        tgt = self.link.target
        m = self._request(M.MAVLink_mission_clear_all_message(tgt[0], tgt[1], mission_type),
                          lambda m: self.link.from_vehicle(m, "MISSION_ACK"), "MISSION_ACK")
        if m.type != M.MAV_MISSION_ACCEPTED:
            raise MissionError("mission clear refused ("
                               + enum_name("MAV_MISSION_RESULT", m.type, "MAV_MISSION_") + ")")

    def _request(self, msg, pred: Callable[[object], bool], what: str,
                 timeout: float = MISSION_TIMEOUT_S, retries: int = MISSION_RETRIES):
        for _ in range(retries):
            self.link.send(msg)
            try:
                return self.link.wait(pred, timeout, what)
            except GcsError:
                continue
        raise MissionError(f"no {what} after {retries} tries of {timeout:g} s")

