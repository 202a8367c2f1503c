"""The command protocol: COMMAND_LONG and COMMAND_INT in, exactly one COMMAND_ACK out.

Why one dispatcher: every command gets an answer with the right MAV_RESULT, from whichever
service implements it; a command nobody implements is answered MAV_RESULT_UNSUPPORTED (never
silence, which would make QGroundControl and MAVSDK retry and then time out). A handler that
raises is answered MAV_RESULT_FAILED and counted; the vehicle keeps flying.

NaN means "unset" in a command parameter (MAVSDK sends NaN for every unused field); handlers read
parameters through ``CommandArgs.opt`` which maps NaN to None.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from dataclasses import dataclass

from pymavlink.dialects.v20 import development as mavlink

from .guard import ErrorCounter
from .links import Link, Peer
from .outbox import Outbox
from .statustext import StatusTextService

log = logging.getLogger(__name__)

#: MAV_FRAME values whose x/y are latitude/longitude.
GLOBAL_FRAMES = frozenset(
    {
        mavlink.MAV_FRAME_GLOBAL,
        mavlink.MAV_FRAME_GLOBAL_INT,
        mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT,
        mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
        mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT,
        mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT,
    }
)
RELATIVE_ALT_FRAMES = frozenset(
    {mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT}
)
AMSL_FRAMES = frozenset({mavlink.MAV_FRAME_GLOBAL, mavlink.MAV_FRAME_GLOBAL_INT})


@dataclass(slots=True)
class CommandArgs:
    """A command from COMMAND_LONG or COMMAND_INT in one shape.

    ``p`` holds param1..param7 as floats (index 0 = param1). For COMMAND_INT, p[4] and p[5] are
    the integer x, y (degE7 for global frames) as floats and ``frame`` is set; for COMMAND_LONG
    ``frame`` is None and p[4], p[5] are latitude/longitude in degrees when the command is global.
    """

    command: int
    p: tuple[float, float, float, float, float, float, float]
    frame: int | None
    confirmation: int = 0

    @property
    def is_int(self) -> bool:
        return self.frame is not None

    def opt(self, i: int) -> float | None:
        """param i (1-based), or None when NaN (unset)."""
        v = self.p[i - 1]
        return None if math.isnan(v) else v

    def lat_lon(self) -> tuple[float, float] | None:
        """(lat, lon) in degrees, or None when unset (NaN, or 0/0 in COMMAND_INT)."""
        x, y = self.p[4], self.p[5]
        if math.isnan(x) or math.isnan(y):
            return None
        if self.is_int:
            if x == 0 and y == 0:
                return None
            return x * 1e-7, y * 1e-7
        return x, y


#: A handler returns a MAV_RESULT, optionally with a reason (sent as STATUSTEXT when refused).
Result = int | tuple[int, str]
Handler = Callable[[Link, Peer, CommandArgs], Result]


class CommandService:
    """Dispatches commands to handlers registered by the other services."""

    def __init__(self, outbox: Outbox, text: StatusTextService, sysid: int, compid: int) -> None:
        self.out = outbox
        self.text = text
        self.sysid = sysid
        self.compid = compid
        self._handlers: dict[int, Handler] = {}
        self.unsupported = 0
        self.failed = 0
        self.refused = 0
        self.accepted = 0
        self.errors = ErrorCounter("command")  # handlers that raised, by command name
        self.handlers = {"COMMAND_LONG": self._on_long, "COMMAND_INT": self._on_int}

    def register(self, command: int, handler: Handler) -> None:
        if command in self._handlers:
            raise ValueError(f"command {command} registered twice")
        self._handlers[command] = handler

    def supported(self) -> list[int]:
        return sorted(self._handlers)

    def _on_long(self, link: Link, peer: Peer, m) -> None:
        args = CommandArgs(
            m.command,
            (m.param1, m.param2, m.param3, m.param4, m.param5, m.param6, m.param7),
            None,
            m.confirmation,
        )
        self.execute(link, peer, args)

    def _on_int(self, link: Link, peer: Peer, m) -> None:
        args = CommandArgs(
            m.command,
            (m.param1, m.param2, m.param3, m.param4, float(m.x), float(m.y), m.z),
            m.frame,
        )
        self.execute(link, peer, args)

    def execute(self, link: Link, peer: Peer, args: CommandArgs) -> int:
        """Run the handler and send the COMMAND_ACK to the asker; return the MAV_RESULT."""
        h = self._handlers.get(args.command)
        reason = ""
        bad = next((i + 1 for i, v in enumerate(args.p) if math.isinf(v)), None)
        if h is not None and bad is not None:
            # ±inf is never a meaningful command parameter (NaN is "unset"): refuse it here,
            # once, rather than in every handler that converts a parameter to an integer
            h = lambda link, peer, a: (  # noqa: E731
                mavlink.MAV_RESULT_DENIED, f"param{bad} is infinite")
        if h is None:
            result = mavlink.MAV_RESULT_UNSUPPORTED
            self.unsupported += 1
            name = _cmd_name(args.command)
            log.info("unsupported command %s from %d/%d", name, peer.sysid, peer.compid)
        else:
            try:
                r = h(link, peer, args)
            except Exception:
                self.errors.record(_cmd_name(args.command))  # logged once per command (guard.py)
                r = (mavlink.MAV_RESULT_FAILED, "internal error")
            result, reason = (r, "") if isinstance(r, int) else r
            if result == mavlink.MAV_RESULT_ACCEPTED:
                self.accepted += 1
            elif result == mavlink.MAV_RESULT_FAILED:
                self.failed += 1
            else:
                self.refused += 1
            if reason and result != mavlink.MAV_RESULT_ACCEPTED:
                self.text.warning(f"{_cmd_name(args.command)}: {reason}")
        self.out.reply(
            link,
            peer,
            mavlink.MAVLink_command_ack_message(
                args.command, result, 0, 0, peer.sysid, peer.compid
            ),
        )
        return result


def _cmd_name(cmd: int) -> str:
    e = mavlink.enums["MAV_CMD"].get(cmd)
    return e.name.removeprefix("MAV_CMD_") if e is not None else f"command {cmd}"


