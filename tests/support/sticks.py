"""A joystick for the in-process flights (tests/support/flight.py): MANUAL_CONTROL's x, y, z, r
(PX4's scaling) handed to the commander every 40 ms of simulated time, QGroundControl's rate."""

from __future__ import annotations

import math

STICK_PERIOD = 0.04  # [s] QGroundControl's joystick timer


class Sticks:
    """Call it every simulator step (`Flight.run`'s callback); `on = False` falls silent."""

    def __init__(self) -> None:
        self.axes = (0, 0, 500, 0)
        self.on = True
        self.last = -math.inf

    def __call__(self, f) -> None:
        if self.on and f.t - self.last >= STICK_PERIOD - 1e-9:
            self.last = f.t
            assert f.cmdr.manual_control(f.t, *self.axes).accepted
