"""The mission protocol for plan, fence and rally lists (MAVLink mission microservice).

Upload (ground → vehicle): MISSION_COUNT → the vehicle asks for each item with
MISSION_REQUEST_INT (or legacy MISSION_REQUEST) → MISSION_ITEM_INT / MISSION_ITEM → MISSION_ACK
with the result. The vehicle drives an upload, so the timeout and retries are ours, with PX4's
values (mavlink_mission.h): an unanswered request is repeated every 250 ms (the protocol's item
timeout), at most RETRIES = 19 times, i.e. the upload is cancelled (MISSION_ACK
OPERATION_CANCELLED, old list kept) after 5 s without an answer (PX4's protocol timeout). Why
not 1.5 s × 5: at 20 % loss each way a round trip fails 36 % of the time, and six tries per item
would lose one 30-item upload in fifteen.

The upload lock (one upload at a time, another ground station's MISSION_COUNT DENIED) is held
only while the upload progresses: its 5 s run from its last item (or its start), and a
MISSION_COUNT from the holder, repeated or with another count, does not restart them; an upload
with no item for STALL_S = 1.5 s (the protocol's default timeout) is taken over by another
ground station's MISSION_COUNT (the holder gets OPERATION_CANCELLED). So a ground station that
only repeats MISSION_COUNT cannot keep everyone else out.

A peer not yet heard speaking the INT protocol that leaves four INT requests unanswered is asked
alternately with the legacy MISSION_REQUEST (MAVSDK refuses legacy requests, so an INT speaker
is never asked that way).

Lost final ACK: the ground station then resends its last item; if that item closes an upload
finished in the last ACK_REPEAT_S, the same MISSION_ACK is sent again (as PX4 does).

Download: MISSION_REQUEST_LIST → MISSION_COUNT; the ground station asks item by item and the
answer has the type it asked for (MISSION_ITEM_INT for MISSION_REQUEST_INT, MISSION_ITEM for
MISSION_REQUEST).

Units: items are kept as the commander's ``MissionItem`` (x/y degE7 for global frames, metres
for local ones). MISSION_ITEM_INT carries local x/y as metres·1e4 and MISSION_ITEM carries
degrees or metres as floats; the conversion is here, at the wire.

A plan is accepted only if the commander accepts it (its validation gives the MAV_MISSION_RESULT
and the reason, sent as STATUSTEXT); fence and rally lists are checked for their item types and
handed to the commander when it takes them (``set_fence`` / ``set_rally``: its verdict decides),
otherwise only kept and served back. Every accepted list is saved atomically and
loaded at the next start.

Saved before it is taken: a finished upload (or a clear) is first written to the mission file
(on the writer thread: no fsync in a control tick), then handed to the commander, and only then
answered. A write that fails (a full disk) is answered MISSION_ACK MAV_MISSION_ERROR with a
STATUSTEXT, and nothing changes: the commander keeps its plan, fence and rally points, the file
its old lists (docs/safety.md#crash-safety). A list the commander refuses after the write is
answered with its verdict and the file is written again with the lists in force. One save runs
at a time; an upload finished meanwhile waits for it (at most MAX_WAITING, else DENIED).
"""

from __future__ import annotations

import logging
import math
from collections import deque
from dataclasses import dataclass, field

from pymavlink.dialects.v20 import development as mavlink

from autopilot.commander.mission import MissionItem

from .commands import GLOBAL_FRAMES, CommandArgs, CommandService
from .fit import Fitter
from .links import Link, Peer
from .mission_store import FENCE, MAX_ITEMS, PLAN, RALLY, MissionStore, PendingSave
from .outbox import Outbox
from .statustext import StatusTextService
from .validate import ITEM_Z, LAT, LOCAL_XY, LON, PARAM_XY, optional

log = logging.getLogger(__name__)
M = mavlink

TIMEOUT_S = 0.25  # request retransmission period [s]
RETRIES = 19  # retransmissions before the upload is cancelled (0.25 s × 20 = 5 s)
LEGACY_AFTER = 4  # unanswered INT requests before a peer not known to speak INT is asked legacy
#: a finished upload's ACK is re-sent for a duplicate last item this long [s] (a ground station
#: resends its last item at most 5 times, 1.5 s apart)
ACK_REPEAT_S = 10.0
#: an upload with no item for TIMEOUT_S × (RETRIES + 1) = 5 s is given up; with none for STALL_S
#: [s] (the mission protocol's default timeout) another peer's MISSION_COUNT may take it over
STALL_S = 1.5
#: finished uploads or clears waiting for the save in progress
MAX_WAITING = 4
TYPE_NAMES = {PLAN: "mission", FENCE: "fence", RALLY: "rally"}
FENCE_COMMANDS = frozenset(
    {
        M.MAV_CMD_NAV_FENCE_RETURN_POINT,
        M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION,
        M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION,
        M.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION,
        M.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION,
    }
)
RALLY_COMMANDS = frozenset({M.MAV_CMD_NAV_RALLY_POINT})
#: frames whose MISSION_ITEM_INT x/y are a local position in metres·1e4
LOCAL_SCALED_FRAMES = frozenset(
    {
        M.MAV_FRAME_LOCAL_NED,
        M.MAV_FRAME_LOCAL_ENU,
        M.MAV_FRAME_LOCAL_OFFSET_NED,
        M.MAV_FRAME_BODY_NED,
        M.MAV_FRAME_BODY_OFFSET_NED,
        M.MAV_FRAME_BODY_FRD,
        M.MAV_FRAME_LOCAL_FRD,
        M.MAV_FRAME_LOCAL_FLU,
    }
)
_INVALID_PARAM = (
    M.MAV_MISSION_INVALID_PARAM1,
    M.MAV_MISSION_INVALID_PARAM2,
    M.MAV_MISSION_INVALID_PARAM3,
    M.MAV_MISSION_INVALID_PARAM4,
)


# ---------------------------------------------------------------------- wire ↔ MissionItem
def item_from_wire(m, mission_type: int) -> MissionItem:
    """MISSION_ITEM_INT or MISSION_ITEM → MissionItem (commander units)."""
    is_int = m.get_type() == "MISSION_ITEM_INT"
    x, y = m.x, m.y
    if m.frame in GLOBAL_FRAMES:
        if not is_int:
            x = round(x * 1e7) if math.isfinite(x) else x
            y = round(y * 1e7) if math.isfinite(y) else y
    elif m.frame in LOCAL_SCALED_FRAMES and is_int:
        x, y = x * 1e-4, y * 1e-4
    return MissionItem(
        seq=m.seq,
        frame=m.frame,
        command=m.command,
        current=m.current,
        autocontinue=m.autocontinue,
        param1=m.param1,
        param2=m.param2,
        param3=m.param3,
        param4=m.param4,
        x=x,
        y=y,
        z=m.z,
        mission_type=mission_type,
    )


def item_to_wire(it: MissionItem, as_int: bool, target: tuple[int, int], current: bool):
    x, y = it.x, it.y
    if as_int:
        if it.frame in LOCAL_SCALED_FRAMES:
            x, y = round(x * 1e4), round(y * 1e4)
        x = int(x) if math.isfinite(x) else 0
        y = int(y) if math.isfinite(y) else 0
        cls = M.MAVLink_mission_item_int_message
    else:
        if it.frame in GLOBAL_FRAMES:
            x, y = x * 1e-7, y * 1e-7
        x, y = float(x), float(y)
        cls = M.MAVLink_mission_item_message
    return cls(
        target[0],
        target[1],
        it.seq,
        it.frame,
        it.command,
        1 if current else 0,
        it.autocontinue,
        it.param1,
        it.param2,
        it.param3,
        it.param4,
        x,
        y,
        it.z,
        it.mission_type,
    )


def check_finite(m) -> int | None:
    """A MAV_MISSION_RESULT for ±inf fields (NaN is allowed: it means "unset")."""
    for i, v in enumerate((m.param1, m.param2, m.param3, m.param4)):
        if math.isinf(v):
            return _INVALID_PARAM[i]
    if isinstance(m.x, float) and math.isinf(m.x):
        return M.MAV_MISSION_INVALID_PARAM5_X
    if isinstance(m.y, float) and math.isinf(m.y):
        return M.MAV_MISSION_INVALID_PARAM6_Y
    if math.isinf(m.z):
        return M.MAV_MISSION_INVALID_PARAM7
    return None


def check_values(m) -> tuple[int, str] | None:
    """(MAV_MISSION_RESULT, reason) for a field the item cannot carry on either wire form
    (MISSION_ITEM_INT and MISSION_ITEM) or that no vehicle could fly (validate.py), else None.

    Why here: an item is stored and served back as it came, so a legacy MISSION_ITEM x = 1e30
    in an item without a position was saved and then could not be packed as MISSION_ITEM_INT,
    and the plan could not be downloaded any more. The commander judges plans further (its
    MIS_DIST_MAX, MIS_ALT_MAX); fences and rally points get at least these checks."""
    code = check_finite(m)
    if code is not None:
        return code, "an infinite field"
    is_int = m.get_type() == "MISSION_ITEM_INT"
    x, y = float(m.x), float(m.y)
    if m.frame in GLOBAL_FRAMES:
        if is_int:
            x, y = x * 1e-7, y * 1e-7
        why_x, why_y = optional(LAT, x, "x (latitude)"), optional(LON, y, "y (longitude)")
    elif m.frame in LOCAL_SCALED_FRAMES:
        if is_int:
            x, y = x * 1e-4, y * 1e-4
        why_x, why_y = optional(LOCAL_XY, x, "x"), optional(LOCAL_XY, y, "y")
    else:
        why_x, why_y = optional(PARAM_XY, x, "x (param5)"), optional(PARAM_XY, y, "y (param6)")
    if why_x is not None:
        return M.MAV_MISSION_INVALID_PARAM5_X, why_x
    if why_y is not None:
        return M.MAV_MISSION_INVALID_PARAM6_Y, why_y
    why_z = optional(ITEM_Z, m.z, "z (param7)")
    if why_z is not None:
        return M.MAV_MISSION_INVALID_PARAM7, why_z
    return None


def check_stored(it: MissionItem) -> str | None:
    """Why an item loaded from the file could not be served (``check_values`` on its
    MISSION_ITEM_INT form: an item saved before the values were checked), or None."""
    try:
        got = check_values(item_to_wire(it, True, (0, 0), False))
    except (TypeError, ValueError, OverflowError) as e:
        return f"unreadable ({e})"
    return got[1] if got is not None else None


# ---------------------------------------------------------------------- state
@dataclass(slots=True)
class _Upload:
    link: Link
    peer: Peer
    mission_type: int
    count: int
    items: list[MissionItem] = field(default_factory=list)
    last_tx: float = 0.0
    retries: int = 0
    legacy: bool = False
    progress_t: float = 0.0  # when it started or last received an item (the lock's clock)

    @property
    def next_seq(self) -> int:
        return len(self.items)


class MissionService:
    """Serves the mission protocol for the commander."""

    def __init__(
        self,
        commander,
        outbox: Outbox,
        text: StatusTextService,
        commands: CommandService,
        store: MissionStore,
    ) -> None:
        self.commander = commander
        self.out = outbox
        self.text = text
        self.store = store
        self.now = 0.0
        self.upload: _Upload | None = None
        self.uploads_done = 0
        self.uploads_cancelled = 0
        self.refused = 0
        self._mission_seq = -1
        # recently finished uploads: (peer address, mission_type) → (count, result, wall time)
        self._finished: dict[tuple, tuple[int, int, float]] = {}
        self.acks_resent = 0
        self.fit = Fitter()  # served items are clamped to their wire ranges (fit.py)
        self.save_failures = 0
        self._saving: PendingSave | None = None
        self._waiting: deque[PendingSave] = deque()
        self.handlers = {
            "MISSION_COUNT": self._on_count,
            "MISSION_ITEM_INT": self._on_item,
            "MISSION_ITEM": self._on_item,
            "MISSION_REQUEST_LIST": self._on_request_list,
            "MISSION_REQUEST_INT": self._on_request,
            "MISSION_REQUEST": self._on_request,
            "MISSION_ACK": self._on_ack,
            "MISSION_CLEAR_ALL": self._on_clear,
            "MISSION_SET_CURRENT": self._on_set_current,
        }
        commands.register(M.MAV_CMD_DO_SET_MISSION_CURRENT, self._cmd_set_current)

    # ------------------------------------------------------------------ start-up
    def restore(self) -> None:
        """Load the saved lists; hand the plan to the commander (refused → dropped, said why).
        A list with an item whose values no wire form can carry is dropped too (check_stored)."""
        lists = self.store.load()
        if self.store.problem:
            self.text.error(self.store.problem)
        for mt, items in lists.items():
            if not items:
                continue
            bad = next(((it.seq, why) for it in items if (why := check_stored(it)) is not None), None)
            if bad is not None:
                self.text.warning(f"Saved {TYPE_NAMES[mt]} not restored: item {bad[0]}: {bad[1]}")
                lists[mt] = []
                continue
            code, reason = self._hand_over(mt, items)
            if code != M.MAV_MISSION_ACCEPTED:
                self.text.warning(f"Saved {TYPE_NAMES[mt]} not restored: {reason}")
                lists[mt] = []
            else:
                log.info("restored %d %s items from %s", len(items), TYPE_NAMES[mt], self.store.path)

    # ------------------------------------------------------------------ helpers
    def _ack(self, link: Link, peer: Peer, code: int, mission_type: int) -> None:
        self.out.reply(
            link, peer, M.MAVLink_mission_ack_message(peer.sysid, peer.compid, code, mission_type)
        )

    def _request(self, up: _Upload) -> None:
        cls = M.MAVLink_mission_request_message if up.legacy else M.MAVLink_mission_request_int_message
        self.out.reply(
            up.link,
            up.peer,
            cls(up.peer.sysid, up.peer.compid, up.next_seq, up.mission_type),
        )
        up.last_tx = self.now

    # ------------------------------------------------------------------ upload
    def _on_count(self, link: Link, peer: Peer, m) -> None:
        mt = m.mission_type
        if mt not in TYPE_NAMES:
            self.refused += 1
            self._ack(link, peer, M.MAV_MISSION_UNSUPPORTED, mt)
            return
        up = self.upload
        if up is not None and up.peer is not peer:
            if self.now - up.progress_t <= STALL_S:
                self.refused += 1
                self.text.refusal("mission busy",
                                  "Mission upload refused: another upload is in progress")
                self._ack(link, peer, M.MAV_MISSION_DENIED, mt)
                return
            self._cancel(up, "taken over by another ground station (no item for "
                         f"{self.now - up.progress_t:.1f} s)")
            up = None
        if m.count > MAX_ITEMS:
            self.refused += 1
            self.text.warning(f"Mission upload refused: {m.count} items, at most {MAX_ITEMS}")
            self._ack(link, peer, M.MAV_MISSION_NO_SPACE, mt)
            return
        if up is not None and up.mission_type == mt and up.count == m.count and not up.items:
            self._request(up)  # a repeated (or duplicated) MISSION_COUNT: ask again, same upload
            return
        if m.count == 0:
            self.upload = None
            self._finish(link, peer, mt, [])
            return
        # the holder starting over keeps the lock's clock: MISSION_COUNTs alone never extend it
        started = up.progress_t if up is not None else self.now
        self.upload = _Upload(link, peer, mt, m.count, progress_t=started)
        self._request(self.upload)

    def _on_item(self, link: Link, peer: Peer, m) -> None:
        if m.get_type() == "MISSION_ITEM_INT":
            peer.speaks_int = True
        up = self.upload
        if up is None or up.peer is not peer or m.mission_type != up.mission_type:
            # a stray or duplicate item; the last one of a finished upload means our ACK was lost
            done = self._finished.get((peer.addr, m.mission_type))
            if done is not None and m.seq == done[0] - 1 and self.now - done[2] < ACK_REPEAT_S:
                self.acks_resent += 1
                self._ack(link, peer, done[1], m.mission_type)
            return
        if m.seq != up.next_seq:
            if m.seq > up.next_seq:
                self._request(up)  # ask again for the one we need
            return
        checked = check_values(m)
        if checked is None and up.mission_type == FENCE and m.command not in FENCE_COMMANDS:
            checked = M.MAV_MISSION_UNSUPPORTED, f"command {m.command} is not a fence item"
        if checked is None and up.mission_type == RALLY and m.command not in RALLY_COMMANDS:
            checked = M.MAV_MISSION_UNSUPPORTED, f"command {m.command} is not a rally point"
        if checked is not None:
            bad, why = checked
            self.refused += 1
            self.upload = None
            self.text.warning(
                f"{TYPE_NAMES[up.mission_type].capitalize()} item {m.seq} refused: {why} "
                f"({M.enums['MAV_MISSION_RESULT'][bad].name})"
            )
            self._ack(link, peer, bad, up.mission_type)
            return
        up.legacy = m.get_type() == "MISSION_ITEM"  # keep asking in the protocol it answers in
        up.items.append(item_from_wire(m, up.mission_type))
        up.retries = 0
        up.progress_t = self.now
        if up.next_seq < up.count:
            self._request(up)
        else:
            self.upload = None
            self._finish(link, peer, up.mission_type, up.items)

    def _hand_over(self, mt: int, items: list[MissionItem]) -> tuple[int, str]:
        """Give a list to the commander: plans always; fences and rally points when the
        commander takes them (``set_fence`` / ``set_rally``), else they are only kept here."""
        if mt == PLAN:
            return self.commander.set_mission(list(items))
        setter = getattr(self.commander, "set_fence" if mt == FENCE else "set_rally", None)
        if setter is None:
            return M.MAV_MISSION_ACCEPTED, ""
        return setter(list(items))

    def _finish(self, link: Link, peer: Peer, mt: int, items: list[MissionItem]) -> None:
        if self.store.persistent:  # saved first, taken after (module doc)
            self._save_then(PendingSave(link, peer, mt, [mt], list(items)))
            return
        self._take(link, peer, mt, items)

    def _save_then(self, s: PendingSave) -> None:
        """Start writing the lists `s` would leave in force, or queue `s` behind the save in
        progress (one at a time: each write holds every list)."""
        if self._saving is not None:
            if len(self._waiting) >= MAX_WAITING:
                self.refused += 1
                self.text.warning("Mission refused: too many saves waiting")
                self._ack(s.link, s.peer, M.MAV_MISSION_DENIED, s.mission_type)
                return
            self._waiting.append(s)
            return
        lists = dict(self.store.lists)
        for t in s.types:
            lists[t] = list(s.items) if s.items is not None else []
        self._saving = s
        self.store.save(lists, s.finished)

    def _saved(self, s: PendingSave) -> None:
        """A save is done: failed → MISSION_ACK ERROR, nothing changed; stored → take it."""
        if s.error is not None:
            self.refused += 1
            self.save_failures += 1
            what = "Mission clear" if s.items is None else TYPE_NAMES[s.mission_type].capitalize()
            self.text.error(f"{what} not saved ({s.error}); nothing changed")
            if s.items:
                self._remember(s.peer, s.mission_type, len(s.items), M.MAV_MISSION_ERROR)
            self._ack(s.link, s.peer, M.MAV_MISSION_ERROR, s.mission_type)
            return
        if s.items is None:
            self._clear(s.link, s.peer, s.mission_type, s.types)
        else:
            self._take(s.link, s.peer, s.mission_type, s.items)

    def _take(self, link: Link, peer: Peer, mt: int, items: list[MissionItem]) -> None:
        code, reason = self._hand_over(mt, items)
        if items:
            self._remember(peer, mt, len(items), code)
        if code != M.MAV_MISSION_ACCEPTED:
            self.refused += 1
            self.text.warning(f"{TYPE_NAMES[mt].capitalize()} refused: {reason}")
            self.store.save()  # the file may hold the refused list: back to the lists in force
            self._ack(link, peer, code, mt)
            return
        self.store.lists[mt] = list(items)
        self.uploads_done += 1
        if mt != PLAN:  # the commander announces plans itself
            what = TYPE_NAMES[mt].capitalize()
            self.text.info(f"{what} accepted: {len(items)} items" if items else f"{what} cleared")
        self._ack(link, peer, M.MAV_MISSION_ACCEPTED, mt)

    def _remember(self, peer: Peer, mt: int, count: int, code: int) -> None:
        """Keep a finished upload's result a while (bounded: stale entries dropped first)."""
        now = self.now
        for k in [k for k, v in self._finished.items() if now - v[2] >= ACK_REPEAT_S]:
            del self._finished[k]
        if len(self._finished) >= 16:
            self._finished.pop(next(iter(self._finished)))
        self._finished[(peer.addr, mt)] = (count, code, now)

    # ------------------------------------------------------------------ download
    def _on_request_list(self, link: Link, peer: Peer, m) -> None:
        mt = m.mission_type
        if mt not in TYPE_NAMES:
            self._ack(link, peer, M.MAV_MISSION_UNSUPPORTED, mt)
            return
        n = len(self.store.lists[mt])
        self.out.reply(link, peer, M.MAVLink_mission_count_message(peer.sysid, peer.compid, n, mt))

    def _on_request(self, link: Link, peer: Peer, m) -> None:
        if m.get_type() == "MISSION_REQUEST_INT":
            peer.speaks_int = True
        mt = m.mission_type
        items = self.store.lists.get(mt)
        if items is None:
            self._ack(link, peer, M.MAV_MISSION_UNSUPPORTED, mt)
            return
        if not 0 <= m.seq < len(items):
            self.refused += 1
            self._ack(link, peer, M.MAV_MISSION_INVALID_SEQUENCE, mt)
            return
        cur = mt == PLAN and m.seq == self._mission_seq
        msg = item_to_wire(
            items[m.seq], m.get_type() == "MISSION_REQUEST_INT", (peer.sysid, peer.compid), cur
        )
        self.fit.fit(msg)  # an item stored before its values were checked still goes out
        self.out.reply(link, peer, msg)

    def _on_ack(self, link: Link, peer: Peer, m) -> None:
        # End of a download (or a ground station aborting our upload).
        up = self.upload
        if up is not None and up.peer is peer and m.type != M.MAV_MISSION_ACCEPTED:
            self.upload = None
            self.uploads_cancelled += 1
            self.text.warning("Mission upload cancelled by the ground station")

    # ------------------------------------------------------------------ clear / current
    def _on_clear(self, link: Link, peer: Peer, m) -> None:
        types = list(TYPE_NAMES) if m.mission_type == M.MAV_MISSION_TYPE_ALL else [m.mission_type]
        if any(t not in TYPE_NAMES for t in types):
            self._ack(link, peer, M.MAV_MISSION_UNSUPPORTED, m.mission_type)
            return
        if self.store.persistent:  # saved first, taken after (module doc)
            self._save_then(PendingSave(link, peer, m.mission_type, types, None))
            return
        self._clear(link, peer, m.mission_type, types)

    def _clear(self, link: Link, peer: Peer, mission_type: int, types: list[int]) -> None:
        for t in types:
            code, reason = self._hand_over(t, [])
            if code != M.MAV_MISSION_ACCEPTED:
                self.text.warning(f"{TYPE_NAMES[t].capitalize()} clear refused: {reason}")
                self.store.save()  # the file may hold the cleared lists: back to those in force
                self._ack(link, peer, code, mission_type)
                return
            self.store.lists[t] = []
        self.text.info("Mission cleared" if len(types) == 1 else "All missions cleared")
        self._ack(link, peer, M.MAV_MISSION_ACCEPTED, mission_type)

    def _set_current(self, seq: int):
        return self.commander.set_current_item(seq)

    def _on_set_current(self, link: Link, peer: Peer, m) -> None:
        r = self._set_current(m.seq)
        if not r.accepted:
            self.refused += 1
            self.text.warning(f"Set current item {m.seq} refused: {r.reason}")
        self._mission_seq = -1  # force a MISSION_CURRENT on the next poll

    def _cmd_set_current(self, link: Link, peer: Peer, a: CommandArgs):
        seq = a.opt(1)
        if seq is None or not math.isfinite(seq) or seq < 0 or seq != int(seq):
            return M.MAV_RESULT_DENIED, "DO_SET_MISSION_CURRENT needs a sequence number"
        r = self._set_current(int(seq))
        self._mission_seq = -1
        return (r.mav_result, r.reason)

    # ------------------------------------------------------------------ poll
    def poll(self, now: float, mission_seq: int, build_current) -> None:
        self.now = now
        s = self._saving
        if s is not None and s.done:
            self._saving = None
            self._saved(s)
            while self._waiting and self._saving is None:
                self._save_then(self._waiting.popleft())
        up = self.upload
        if up is not None and now - up.progress_t > TIMEOUT_S * (RETRIES + 1):
            # however often its holder repeats MISSION_COUNT (each one re-asks at once)
            self._cancel(up, f"timed out at item {up.next_seq} of {up.count}")
        elif up is not None and now - up.last_tx > TIMEOUT_S:
            if up.retries >= RETRIES:
                self._cancel(up, f"timed out at item {up.next_seq} of {up.count}")
            else:
                up.retries += 1
                if up.retries >= LEGACY_AFTER and not up.items and not up.peer.speaks_int:
                    up.legacy = not up.legacy  # no item yet: try the other request type
                self._request(up)
        if mission_seq != self._mission_seq:
            self._mission_seq = mission_seq
            self.out.broadcast(build_current())

    def _cancel(self, up: _Upload, why: str) -> None:
        """Give an upload up: the holder gets OPERATION_CANCELLED, the old list is kept."""
        self.upload = None
        self.uploads_cancelled += 1
        self.text.warning(f"{TYPE_NAMES[up.mission_type].capitalize()} upload {why}")
        self._ack(up.link, up.peer, M.MAV_MISSION_OPERATION_CANCELLED, up.mission_type)

    def item_reached(self, seq: int) -> None:
        self.out.broadcast(M.MAVLink_mission_item_reached_message(seq))
