"""The simulator as a MAVLink component: disturbance and failure injection (the encoding is the
contract's, `simlink.injection` and `simlink.failure_link`)."""

from __future__ import annotations

import math
import time

from gcs_tools.mavlink.connection import GCS_COMPID, GCS_SYSID
from gcs_tools.mavlink.errors import CommandError, M, enum_name, wire_text
from simlink.failure_link import SIM_COMPID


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
                        chunk = wire_text(m.text)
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
