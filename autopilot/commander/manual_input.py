"""Manual input (sticks): MANUAL_CONTROL as PX4 reads it, the input selection of COM_RC_IN_MODE,
and the stick shaping (deadzone, expo) the manual modes use.

Why one module: the stick modes (Position, Altitude; Stabilized once the attitude path exists)
and the RC-loss failsafe row read the same typed `ManualInput`, and only `ManualControl` here
writes it (tests/unit/test_commander_ownership.py). The MAVLink service hands the raw message
fields over; the range checks are here, so a unit test covers them without a link.

PX4's scaling (mavlink_receiver, MANUAL_CONTROL): x (pitch, forward), y (roll, right) and r
(yaw, clockwise) in ±1000; z (throttle) in 0..1000 with 500 the centre for multicopters. A
message with an axis outside its range is ignored whole (nothing else changes); the service
says so in a rate-limited STATUSTEXT. docs/mavlink.md "Sticks".
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from autopilot.params import Param, ParamRegistry, param

SOURCE_RC = 0  # an RC transmitter (RC_CHANNELS_OVERRIDE would be one: not taken yet)
SOURCE_MAVLINK = 1  # MANUAL_CONTROL (a joystick through a ground station, MAVSDK)

#: COM_RC_IN_MODE values, PX4's (commander's parameter)
RC_IN_RC, RC_IN_JOYSTICK, RC_IN_FALLBACK, RC_IN_KEEP_FIRST, RC_IN_DISABLED = 0, 1, 2, 3, 4

#: NAV_RCL_ACT values, PX4's
RCL_DISABLED, RCL_HOLD, RCL_RETURN, RCL_LAND, RCL_TERMINATE = 0, 1, 2, 3, 5

MANUAL_PARAMS: tuple[Param, ...] = (
    param("COM_RC_IN_MODE", "enum", RC_IN_KEEP_FIRST, unit="",
          description="Manual control input: 0 RC only, 1 joystick (MAVLink) only, 2 either with "
                      "fallback, 3 the first seen until restart, 4 none (sticks ignored)",
          choices={RC_IN_RC: "RC only", RC_IN_JOYSTICK: "Joystick only", RC_IN_FALLBACK: "RC and joystick with fallback",
                   RC_IN_KEEP_FIRST: "RC or joystick, keep first", RC_IN_DISABLED: "Stick input disabled"}),
    param("COM_RC_LOSS_T", float, 0.5, 0.0, 35.0, "s", "Manual control lost after this long without input"),
    param("NAV_RCL_ACT", "enum", RCL_RETURN, unit="",
          description="Action on manual control loss in a mode that flies the sticks (Position, Altitude)",
          choices={RCL_DISABLED: "Disabled", RCL_HOLD: "Hold", RCL_RETURN: "Return", RCL_LAND: "Land",
                   RCL_TERMINATE: "Terminate"}),
    param("MPC_VEL_MANUAL", float, 10.0, 1.0, 20.0, "m/s", "Position mode: horizontal speed at full stick"),
    param("MPC_MAN_Y_MAX", float, 150.0, 0.0, 400.0, "deg/s", "Position/Altitude: yaw rate at full stick"),
    param("MPC_MAN_TILT_MAX", float, 35.0, 1.0, 85.0, "deg", "Altitude mode: tilt at full stick"),
    param("MPC_HOLD_DZ", float, 0.1, 0.0, 1.0, "", "Stick deadzone (inside it the axis holds)"),
    param("MPC_XY_MAN_EXPO", float, 0.6, 0.0, 1.0, "", "Horizontal stick expo (0 linear, 1 cubic)"),
    param("MPC_Z_MAN_EXPO", float, 0.6, 0.0, 1.0, "", "Throttle stick expo (0 linear, 1 cubic)"),
    param("MPC_YAW_EXPO", float, 0.6, 0.0, 1.0, "", "Yaw stick expo (0 linear, 1 cubic)"),
)


def define_manual_params(reg: ParamRegistry) -> None:
    reg.define_all(MANUAL_PARAMS)


@dataclass(frozen=True, slots=True)
class ManualInput:
    """One stick sample: roll (right +), pitch (forward +), yaw (clockwise +) in ±1, throttle in
    0..1 (0.5 centre), `t` when it arrived (commander time), `source` SOURCE_*."""

    roll: float
    pitch: float
    yaw: float
    throttle: float
    t: float
    source: int = SOURCE_MAVLINK

    @property
    def climb(self) -> float:
        """The throttle as a ±1 axis (PX4's manual_control_setpoint.throttle: 2 z − 1)."""
        return 2.0 * self.throttle - 1.0


def from_manual_control(x: float, y: float, z: float, r: float, t: float) -> ManualInput | str:
    """MANUAL_CONTROL's x, y, z, r → a `ManualInput`, or why it is ignored (an axis out of range
    or not finite; INT16_MAX, "axis not used" in MAVLink, is out of range too)."""
    for name, v, lo in (("x", x, -1000.0), ("y", y, -1000.0), ("z", z, 0.0), ("r", r, -1000.0)):
        if not (lo <= v <= 1000.0):  # NaN compares False
            return f"{name} {v:g} not in [{lo:g}, 1000]"
    return ManualInput(y / 1000.0, x / 1000.0, r / 1000.0, z / 1000.0, t, SOURCE_MAVLINK)


class ManualControl:
    """The latest accepted stick input and the source selection (COM_RC_IN_MODE)."""

    def __init__(self, params: ParamRegistry) -> None:
        define_manual_params(params)
        self.params = params
        self.latest: ManualInput | None = None
        self.first_source = -1  # COM_RC_IN_MODE 3: the first source seen (−1: none yet)

    def accept(self, inp: ManualInput) -> str | None:
        """Take a sample; why not (its source is not the one COM_RC_IN_MODE selects)."""
        mode = int(self.params.get("COM_RC_IN_MODE"))
        src = inp.source
        if mode == RC_IN_DISABLED:
            return "stick input disabled (COM_RC_IN_MODE 4)"
        if mode == RC_IN_RC and src != SOURCE_RC:
            return "joystick input ignored: COM_RC_IN_MODE 0 (RC only)"
        if mode == RC_IN_JOYSTICK and src != SOURCE_MAVLINK:
            return "RC input ignored: COM_RC_IN_MODE 1 (joystick only)"
        if mode == RC_IN_KEEP_FIRST:
            if self.first_source < 0:
                self.first_source = src
            elif src != self.first_source:
                return "second input source ignored: COM_RC_IN_MODE 3 (keep first)"
        if mode == RC_IN_FALLBACK and src == SOURCE_MAVLINK:
            last = self.latest
            if last is not None and last.source == SOURCE_RC and self.fresh_at(last, inp.t):
                return "joystick ignored while RC is present (COM_RC_IN_MODE 2)"
        self.latest = inp
        return None

    def fresh_at(self, inp: ManualInput, t: float) -> bool:
        return t - inp.t <= self.params.get_float("COM_RC_LOSS_T")

    def current(self, t: float) -> ManualInput | None:
        """The sample to fly at time t (None: none, or older than COM_RC_LOSS_T)."""
        inp = self.latest
        if inp is None or int(self.params.get("COM_RC_IN_MODE")) == RC_IN_DISABLED:
            return None
        return inp if self.fresh_at(inp, t) else None

    def last_t(self) -> float:
        """When the last sample arrived (−inf: never)."""
        inp = self.latest
        return inp.t if inp is not None else -math.inf


def deadzone(v: float, dz: float) -> float:
    """PX4's math::deadzone: 0 inside ±dz, rescaled to reach ±1 at the ends."""
    if dz >= 1.0:
        return 0.0
    a = abs(v) - dz
    if a <= 0.0:
        return 0.0
    return math.copysign(min(a / (1.0 - dz), 1.0), v)


def expo_deadzone(v: float, expo: float, dz: float) -> float:
    """PX4's math::expo_deadzone: the deadzone, then (1 − e) x + e x³."""
    x = deadzone(v, dz)
    return (1.0 - expo) * x + expo * x * x * x
