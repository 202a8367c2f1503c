"""The stick modes alone, on a fake host (tests/support/mode_host.py; no `Commander`): Position
flies the sticks as PX4's POSCTL (velocity, climb rate, yaw rate; centred, brake then hold),
Altitude as ALTCTL (tilt, no position hold), the reference C² from the one flown (no jump)."""

from __future__ import annotations

import math

from support.mode_host import FakeHost, hover_ref

from autopilot.commander.flight_modes import PositionMode
from autopilot.commander.manual_input import ManualInput
from autopilot.commander.manual_modes import GRAVITY, AltitudeMode
from autopilot.commander.mode_base import ModeTick
from autopilot.sensors import SensorInput

DT = 0.002  # the control tick


def _sticks(roll=0.0, pitch=0.0, throttle=0.5, yaw=0.0) -> ManualInput:
    return ManualInput(roll, pitch, yaw, throttle, 0.0)


def _fly(mode, host: FakeHost, t0: float, t1: float, ref, trace: list):
    t = t0
    while t < t1 - 1e-9:
        t = round(t + DT, 9)
        host.meas_now = SensorInput(t=t, pos=ref.pos, vel=ref.vel)
        out = mode.update(ModeTick(t, host.meas_now, ref, False))
        if out is not None:
            ref = out
        trace.append((t, ref))
    return t, ref


def _max_jerk(trace) -> float:
    """Largest |Δa|/dt over the trace (a finite jerk everywhere: the acceleration never jumps)."""
    out = 0.0
    for (_, a), (_, b) in zip(trace, trace[1:], strict=False):
        out = max(out, max(abs(b.acc[i] - a.acc[i]) for i in range(3)) / DT)
    return out


def test_position_entered_with_centred_sticks_holds_without_a_jump():
    host = FakeHost()
    host.stick_input = _sticks()
    mode = PositionMode(host)
    ref = hover_ref(2.0)
    mode.activate(0.0, ref)
    assert mode.piloted
    trace: list = []
    _, ref = _fly(mode, host, 0.0, 2.0, ref, trace)
    assert max(math.dist(r.pos, (0.0, 0.0, 2.0)) for _, r in trace) < 1e-9


def test_position_forward_stick_is_a_velocity_then_centred_it_brakes_and_holds():
    host = FakeHost()
    g = host.params.get_float
    host.stick_input = _sticks()
    mode = PositionMode(host)
    ref = hover_ref(2.0)
    mode.activate(0.0, ref)
    trace: list = []
    host.stick_input = _sticks(pitch=1.0)  # full forward, heading north (yaw 0)
    t, ref = _fly(mode, host, 0.0, 3.0, ref, trace)
    v3 = ref.vel[0]
    # the carrot's speed slews at MPC_ACC_HOR: 3 s → 2.4 m/s (the filter lags it a little)
    assert 0.8 * 3.0 * g("MPC_ACC_HOR") < v3 <= 1.01 * 3.0 * g("MPC_ACC_HOR")
    assert abs(ref.vel[1]) < 1e-9 and abs(ref.pos[2] - 2.0) < 1e-9
    host.stick_input = _sticks()
    t, ref = _fly(mode, host, t, 15.0, ref, trace)
    x_stop = ref.pos[0]
    assert math.hypot(*ref.vel) < 1e-3  # braked
    t, ref = _fly(mode, host, t, 20.0, ref, trace)
    assert abs(ref.pos[0] - x_stop) < 1e-3 and math.hypot(*ref.vel) < 1e-4  # and holds there
    # braking at MPC_ACC_HOR from v3 takes v3²/(2a) beyond where the stick was released
    x_release = next(r.pos[0] for tt, r in trace if tt >= 3.0)
    assert x_stop - x_release < 1.5 * v3 * v3 / (2.0 * g("MPC_ACC_HOR")) + 0.5
    assert max(r.pos[0] for _, r in trace) - x_stop < 0.02  # no overshoot back
    assert _max_jerk(trace) <= 2.05 * g("MPC_JERK_MAX")  # C²: a bounded jerk (carrot + correction)


def test_position_throttle_climbs_and_yaw_stick_turns_clockwise():
    host = FakeHost()
    g = host.params.get_float
    host.stick_input = _sticks()
    mode = PositionMode(host)
    ref = hover_ref(2.0)
    mode.activate(0.0, ref)
    trace: list = []
    host.stick_input = _sticks(throttle=1.0, yaw=1.0)
    t, ref = _fly(mode, host, 0.0, 6.0, ref, trace)
    assert abs(ref.vel[2] - g("MPC_Z_VEL_MAX_UP")) < 0.05  # full throttle: MPC_Z_VEL_MAX_UP
    assert abs(ref.yaw_rate + math.radians(g("MPC_MAN_Y_MAX"))) < 0.05  # clockwise: ψ̇ < 0 in NWU
    host.stick_input = _sticks(throttle=0.0)
    t, ref = _fly(mode, host, t, 14.0, ref, trace)
    assert abs(ref.vel[2] + g("MPC_Z_VEL_MAX_DN")) < 0.05  # zero throttle: MPC_Z_VEL_MAX_DN down
    host.stick_input = _sticks(throttle=0.5 + 0.5 * 0.09)  # inside MPC_HOLD_DZ (0.1 of the ±1 axis)
    t, ref = _fly(mode, host, t, 22.0, ref, trace)
    assert abs(ref.vel[2]) < 1e-3 and abs(ref.yaw_rate) < 1e-3


def test_position_without_sticks_holds_and_a_stick_takes_over_a_goto():
    host = FakeHost()
    mode = PositionMode(host)
    ref = hover_ref(2.0)
    mode.activate(0.0, ref)
    assert not mode.piloted
    mode.goto(0.0, ref, (10.0, 0.0, 2.0), None)
    trace: list = []
    t, ref = _fly(mode, host, 0.0, 2.0, ref, trace)
    host.stick_input = _sticks(roll=0.05)  # inside the deadzone: the go-to flies on
    t, ref = _fly(mode, host, t, 3.0, ref, trace)
    assert not mode.piloted
    host.stick_input = _sticks(roll=0.5)  # out of it: the pilot takes over
    t, ref = _fly(mode, host, t, 3.5, ref, trace)
    assert mode.piloted and "Position: sticks take over" in host.events
    assert _max_jerk(trace) <= 2.05 * host.params.get_float("MPC_JERK_MAX")


def test_altitude_stick_is_a_tilt_and_centred_it_coasts_with_no_position_hold():
    host = FakeHost()
    g = host.params.get_float
    host.stick_input = _sticks()
    mode = AltitudeMode(host)
    ref = hover_ref(2.0)
    mode.activate(0.0, ref)
    trace: list = []
    host.stick_input = _sticks(roll=1.0)  # full right: heading north, so towards −y (west is +y)
    t, ref = _fly(mode, host, 0.0, 0.3, ref, trace)
    a_max = GRAVITY * math.tan(math.radians(g("MPC_MAN_TILT_MAX")))
    t, ref = _fly(mode, host, t, 3.0, ref, trace)
    assert ref.vel[1] < -1.0 and abs(ref.vel[0]) < 1e-6
    peak_acc = min(r.acc[1] for _, r in trace)
    assert -1.05 * a_max < peak_acc < -0.5 * a_max
    host.stick_input = _sticks()
    v_rel = ref.vel[1]
    t, ref = _fly(mode, host, t, 4.0, ref, trace)
    tau = min(g("MPC_VEL_MANUAL"), g("MPC_XY_VEL_MAX")) / a_max
    assert abs(ref.vel[1]) > 0.3 * abs(v_rel) * math.exp(-1.0 / tau)  # slowed by the drag only
    y4 = ref.pos[1]
    t, ref = _fly(mode, host, t, 12.0, ref, trace)
    assert ref.pos[1] < y4 - 0.5  # it coasted on: no brake back to where the stick was let go
    assert abs(ref.pos[2] - 2.0) < 1e-6  # the altitude is held
    # the tilt's acceleration turns at MPC_JERK_MAX, passed as the filter's feed-forward jerk
    # beside its own correction (each at most MPC_JERK_MAX)
    assert _max_jerk(trace) <= 2.05 * g("MPC_JERK_MAX")
