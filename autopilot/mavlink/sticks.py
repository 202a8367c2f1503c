"""MANUAL_CONTROL (sticks from a joystick through QGroundControl, MAVSDK's manual_control, or
`coax-gcs sticks`) → the commander's manual input (autopilot/commander/manual_input.py).

As PX4's mavlink_receiver: a message whose `target` is not this system is ignored; the axes are
PX4's scaling (x, y, r in ±1000, z in 0..1000, 500 the centre). An axis out of range ignores the
message whole (nothing changes), said in a STATUSTEXT at most every REFUSAL_EVERY_S. The time
stamped on the input is the autopilot's clock (the snapshot's simulation time), which the RC-loss
failsafe (COM_RC_LOSS_T) counts on. RC_CHANNELS_OVERRIDE (PX4 takes it as an RC source, through
its RC channel mapping and calibration) is not handled. docs/mavlink.md "Sticks".
"""

from __future__ import annotations

from .links import Link, Peer
from .statustext import StatusTextService
from .telemetry import TelemetryService


class ManualControlService:
    def __init__(self, commander, text: StatusTextService, telemetry: TelemetryService, sysid: int) -> None:
        self.commander = commander
        self.text = text
        self.tm = telemetry
        self.sysid = sysid
        self.accepted = 0
        self.refused = 0
        self.other_target = 0
        self.handlers = {"MANUAL_CONTROL": self._on_manual_control} if commander is not None else {}

    def _on_manual_control(self, link: Link, peer: Peer, m) -> None:
        if m.target != self.sysid:
            self.other_target += 1
            return
        r = self.commander.manual_control(self.tm.snapshot.t, float(m.x), float(m.y), float(m.z), float(m.r))
        if r.accepted:
            self.accepted += 1
            return
        self.refused += 1
        self.text.refusal("manual control", r.reason)
