"""Parameters: PARAM_REQUEST_LIST (missing indices re-requested by index), PARAM_REQUEST_READ,
PARAM_SET (the echoed PARAM_VALUE tells whether it was accepted)."""

from __future__ import annotations

import struct
import time

from gcs_tools.mavlink.connection import Connection
from gcs_tools.mavlink.errors import GcsError, M, ParamError, param_id


def _f32(x: float) -> float:
    return float(struct.unpack("<f", struct.pack("<f", x))[0])


class ParamService:
    """The parameter microservice over one connection."""

    def __init__(self, link: Connection) -> None:
        self.link = link

    def param_list(self, timeout: float | None = None) -> dict[str, float]:
        """Every parameter (name → value); missing indices re-requested by index."""
        timeout = self.link.timeout if timeout is None else timeout
        self.link.send(M.MAVLink_param_request_list_message(*self.link.target))
        values: dict[int, tuple[str, float]] = {}
        count: int | None = None
        end = time.monotonic() + timeout
        quiet_since = time.monotonic()
        while count is None or len(values) < count:
            now = time.monotonic()
            if now > end:
                got = "no PARAM_VALUE" if count is None else f"{len(values)} of {count}"
                raise ParamError(f"parameter list incomplete after {timeout:g} s ({got})")
            msgs = self.link.pump(0.05)
            for m in msgs:
                if self.link.from_vehicle(m, "PARAM_VALUE"):
                    count = m.param_count
                    if 0 <= m.param_index < count:
                        values[m.param_index] = (param_id(m.param_id), float(m.param_value))
                    quiet_since = time.monotonic()
            if count is not None and time.monotonic() - quiet_since > 0.5:
                for i in [i for i in range(count) if i not in values][:20]:
                    self.link.send(M.MAVLink_param_request_read_message(*self.link.target, b"", i))
                quiet_since = time.monotonic()
            elif count is None and time.monotonic() - quiet_since > 2.0:
                self.link.send(M.MAVLink_param_request_list_message(*self.link.target))
                quiet_since = time.monotonic()
        return dict(v for _, v in sorted(values.items()))

    def param_get(self, name: str, timeout: float = 3.0) -> float:
        nid = name.upper()
        self.link.drain()  # a PARAM_VALUE still in the socket from before is not the answer
        for _ in range(3):
            self.link.send(M.MAVLink_param_request_read_message(*self.link.target, nid.encode(), -1))
            try:
                m = self.link.wait(lambda m: self.link.from_vehicle(m, "PARAM_VALUE")
                              and param_id(m.param_id) == nid, timeout / 3, "PARAM_VALUE")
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
            self.link.send(M.MAVLink_param_set_message(*self.link.target, nid.encode(), value,
                                                  M.MAV_PARAM_TYPE_REAL32))
            try:
                m = self.link.wait(lambda m: self.link.from_vehicle(m, "PARAM_VALUE")
                              and param_id(m.param_id) == nid, timeout / 3, "PARAM_VALUE")
            except GcsError:
                continue
            got = float(m.param_value)
            if got == f32 or abs(got - value) <= 1e-6 * max(1.0, abs(value)):
                return got
            reason = self.link.reason(since, nid)
            raise ParamError(f"{nid} = {value:g} refused (still {got:g})"
                             + (f": {reason}" if reason else ""))
        raise ParamError(f"parameter {nid}: no answer to PARAM_SET (unknown parameter?)")

