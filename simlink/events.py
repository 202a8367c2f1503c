"""Simulator events on the link: a crash, told once as a STATUSTEXT from the simulator component.

Why on the link and why a STATUSTEXT: the simulator is the only one who knows the vehicle hit
the ground too hard or tipped over (docs/model.md#ground-contact-ours); the autopilot may log
what it is told, but its control never uses it (a real vehicle is told no such thing). The
message rides in the measurement datagram of the exchange after the crash; the autopilot's
measurement decoder skips message ids it does not know, so nothing else changes.
Text: ``SIM CRASH t=<s>: <why>`` (ASCII, ≤ 50 characters).
"""

from __future__ import annotations

from pymavlink.dialects.v20 import common as mavlink

from simlink.channels import SIM_COMPID

CRASH_PREFIX = "SIM CRASH"


def crash_statustext(sysid: int, t: float, why: str) -> bytes:
    """The STATUSTEXT frame (severity CRITICAL, from the simulator component) for a crash."""
    text = f"{CRASH_PREFIX} t={t:.3f}: {why}".encode("ascii", "replace")[:50]
    mav = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=SIM_COMPID)
    return mavlink.MAVLink_statustext_message(mavlink.MAV_SEVERITY_CRITICAL, text).pack(mav)


def parse_crash(text: str) -> tuple[float, str] | None:
    """(t, why) of a crash STATUSTEXT's text, None if it is not one."""
    if not text.startswith(CRASH_PREFIX + " t="):
        return None
    head, _, why = text[len(CRASH_PREFIX) + 3:].partition(": ")
    try:
        return float(head), why
    except ValueError:
        return None
