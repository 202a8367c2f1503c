"""The stick input alone (autopilot/commander/manual_input.py): MANUAL_CONTROL's scaling as PX4
reads it, out-of-range messages ignored, the sources COM_RC_IN_MODE takes, the timeout, and the
stick shaping (PX4's deadzone and expo)."""

from __future__ import annotations

import math

import pytest

from autopilot.commander.manual_input import (
    SOURCE_RC,
    ManualControl,
    ManualInput,
    deadzone,
    expo_deadzone,
    from_manual_control,
)
from autopilot.params import ParamRegistry


def test_px4_scaling_x_pitch_y_roll_z_throttle_r_yaw():
    inp = from_manual_control(500, -250, 1000, -1000, 3.0)
    assert isinstance(inp, ManualInput)
    assert (inp.pitch, inp.roll, inp.throttle, inp.yaw, inp.t) == (0.5, -0.25, 1.0, -1.0, 3.0)
    assert inp.climb == 1.0
    centre = from_manual_control(0, 0, 500, 0, 0.0)
    assert isinstance(centre, ManualInput) and centre.climb == 0.0


@pytest.mark.parametrize("axes, needle", [
    ((1001, 0, 500, 0), "x 1001"), ((0, -1001, 500, 0), "y -1001"), ((0, 0, -1, 0), "z -1"),
    ((0, 0, 1001, 0), "z 1001"), ((0, 0, 500, 32767), "r 32767"), ((math.nan, 0, 500, 0), "x nan"),
])
def test_an_axis_out_of_range_ignores_the_message(axes, needle):
    why = from_manual_control(*axes, 0.0)
    assert isinstance(why, str) and why.startswith(needle), why


def _mc(mode: int) -> ManualControl:
    reg = ParamRegistry()
    mc = ManualControl(reg)
    reg.set("COM_RC_IN_MODE", mode)
    return mc


def test_com_rc_in_mode_selects_the_source_and_com_rc_loss_t_ages_it():
    joy = ManualInput(0.0, 0.0, 0.0, 0.5, 1.0)
    rc = ManualInput(0.0, 0.0, 0.0, 0.5, 1.0, SOURCE_RC)
    mc = _mc(1)  # joystick only
    assert mc.accept(joy) is None and "joystick only" in (mc.accept(rc) or "")
    assert mc.current(1.5) is joy and mc.current(1.51) is None  # COM_RC_LOSS_T 0.5 s
    assert "RC only" in (_mc(0).accept(joy) or "")
    off = _mc(4)
    assert "disabled" in (off.accept(joy) or "") and off.current(1.0) is None
    first = _mc(3)  # PX4's default: the first source seen, kept
    assert first.accept(joy) is None and "keep first" in (first.accept(rc) or "")
    fb = _mc(2)
    assert fb.accept(rc) is None and "RC is present" in (fb.accept(joy) or "")
    assert fb.accept(ManualInput(0.0, 0.0, 0.0, 0.5, 2.0)) is None  # RC stale: the joystick takes over


def test_deadzone_and_expo_as_px4():
    assert deadzone(0.1, 0.1) == 0.0 and deadzone(-0.05, 0.1) == 0.0
    assert deadzone(1.0, 0.1) == 1.0 and deadzone(0.55, 0.1) == pytest.approx(0.5)
    assert expo_deadzone(1.0, 0.6, 0.1) == pytest.approx(1.0)
    assert expo_deadzone(-0.55, 0.6, 0.1) == pytest.approx(-(0.4 * 0.5 + 0.6 * 0.125))
