"""The controller's gains and the controller choice as live parameters (CTL_*, PID_*, CTL_TYPE)."""

import pytest

from autopilot.app import build_autopilot
from autopilot.control import CONTROLLER_NAMES
from autopilot.loop import ROW_COLUMNS
from autopilot.params import ParamError
from sitl_tools.inprocess import run_inprocess

SCRIPT = "t=0 arm; t=0.1 takeoff 2"
# a steady lateral push from 4 s: the FTDO carries it as ϑ1, a fresh PID has no integral yet,
# so the two laws' raw commands differ at the switch
PUSH = {"disturbances": [{"type": "force_step", "value": [0.2, -0.15, 0.0], "t_start": 4.0}]}
T_SWITCH = 9.0
I_T = ROW_COLUMNS.index("t")
I_CMD = [ROW_COLUMNS.index(c) for c in ("thrust", "torque_x", "torque_y", "torque_z")]
I_Z = ROW_COLUMNS.index("pos_z")


def test_every_gain_is_a_parameter_with_its_table2_default():
    parts = build_autopilot()
    reg = parts.registry
    assert CONTROLLER_NAMES[reg.get("CTL_TYPE")] == "ftdo"
    assert [reg.get(f"CTL_LAM1_{a}") for a in "XYZ"] == [0.6, 0.6, 0.6]  # Table 2
    assert reg.get("CTL_SIGMA1") == 0.6
    assert all(len(n) <= 16 for n in reg.names())


def test_gain_set_reaches_the_controller_and_bad_values_change_nothing():
    parts = build_autopilot()
    reg = parts.registry
    reg.set("CTL_K2_Z", 2.5)
    assert parts.controller.gains["K2"] == (1.0, 1.0, 2.5)
    with pytest.raises(ParamError):
        reg.set("CTL_SIGMA1", 1.5)  # σ1 ∈ [0.5, 1]
    assert parts.controller.gains["sigma1"] == 0.6
    reg.set("PID_VEL_P_X", 3.0)  # a gain of a controller not flying now: kept for later
    assert "vel_p" not in parts.controller.gains


def _fly_with_switches(switches: dict[float, str], duration: float = 14.0):
    parts = build_autopilot(script=SCRIPT)
    pending = sorted(switches.items())

    def on_row(row):
        while pending and row[I_T] >= pending[0][0]:
            _t, name = pending.pop(0)
            parts.registry.set("CTL_TYPE", CONTROLLER_NAMES.index(name))

    res = run_inprocess(duration, scenario=PUSH, parts=parts, on_row=on_row)
    return parts, res


def _largest_step(res, t0, t1):
    rows = [r for r in res.rows if t0 <= r[I_T] <= t1]
    return max(max(abs(b[i] - a[i]) for i in I_CMD[1:]) for a, b in zip(rows, rows[1:], strict=False)), max(
        abs(b[I_CMD[0]] - a[I_CMD[0]]) for a, b in zip(rows, rows[1:], strict=False))


def test_switching_controller_in_flight_is_bumpless():
    parts, res = _fly_with_switches({T_SWITCH: "pid", T_SWITCH + 2.0: "ftdo"})
    assert parts.controller.name == "ftdo"
    torque_step, thrust_step = _largest_step(res, T_SWITCH - 0.1, T_SWITCH + 2.5)
    # steady hover before the switch: the per-tick change of the wrench is tiny; the switch
    # must not add a jump (the unblended difference between the two laws is checked below)
    assert thrust_step < 0.005 and torque_step < 1e-3
    z = [r[I_Z] for r in res.rows if r[I_T] > T_SWITCH]
    assert max(abs(v - 2.0) for v in z) < 0.1


def test_without_the_handover_the_switch_would_jump():
    """The check above can fail: the raw commands of the two laws differ at the switch."""
    parts, _res = _fly_with_switches({}, duration=T_SWITCH)
    core = parts.core
    old = core.controller
    from autopilot.control import make_controller

    new = make_controller("pid", parts.airframe)
    new.reset(core.t, core.measurement)
    new.update(core.t, core.measurement, core.setpoint.reference)
    torque_jump = max(abs(a - b) for a, b in zip(new.internals.torque, old.internals.torque, strict=True))
    assert torque_jump > 2e-3 and abs(new.internals.thrust - old.internals.thrust) > 0.005
