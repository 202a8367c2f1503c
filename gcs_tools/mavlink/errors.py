"""What every ground-station service raises and how it names MAVLink values: one line each,
the line the CLI prints."""

from __future__ import annotations

from pymavlink.dialects.v20 import development as mavlink  # MAVLink 2: the package's __init__

M = mavlink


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


def param_id(raw: object) -> str:
    """PARAM_VALUE.param_id as text (NUL-padded bytes on the wire)."""
    if isinstance(raw, bytes):
        raw = raw.decode("ascii", "replace")
    return str(raw).split("\x00", 1)[0]


def wire_text(raw: object) -> str:
    """A NUL-padded MAVLink char array (STATUSTEXT, DEBUG_VECT names) as text."""
    if isinstance(raw, bytes):
        raw = raw.decode("utf-8", "replace")
    return str(raw).split("\x00", 1)[0]
