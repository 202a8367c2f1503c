"""The stick modes flown by the paper's controller, one process (tests/support/flight.py): the
sticks reach the commander as MANUAL_CONTROL's axes every 40 ms of simulated time (QGC's rate),
the vehicle starting on the ground. Altitude (ALTCTL): a right stick tilts and accelerates the
vehicle east, centred it coasts on (no position hold) at the held altitude; Position (POSCTL):
the sticks stop, and NAV_RCL_ACT (Land here) lands and disarms (docs/mavlink.md "Sticks")."""

from __future__ import annotations

import math

import pytest
from support.flight import Flight
from support.sticks import Sticks

from autopilot.commander import FlightMode


def test_altitude_tilts_with_the_stick_and_coasts_when_centred():
    f = Flight()
    f.take_off(2.0)
    sticks = Sticks()
    f.run(0.5, sticks)
    assert f.cmdr.set_mode(FlightMode.ALTITUDE).accepted
    i0 = len(f.rows)
    sticks.axes = (0, 500, 500, 0)  # y = roll: half right; heading north, so east (−y in NWU)
    rolls: list[float] = []
    f.run(2.0, lambda fl: (sticks(fl), rolls.append(fl.sim.euler[0])))
    v_release = f.sim.vel
    y_release = f.sim.pos[1]
    i1 = len(f.rows)
    sticks.axes = (0, 0, 500, 0)
    f.run(4.0, sticks)
    seg = f.rows[i0:]
    err = max(math.dist(r[1], r[2]) for r in seg)
    z_dev = max(abs(r[1][2] - 2.0) for r in seg)
    coast = y_release - f.sim.pos[1]
    print(f"Altitude: east {-v_release[1]:.2f} m/s after 2 s of half stick; coasted {coast:.2f} m in 4 s "
          f"centred (now {-f.sim.vel[1]:.2f} m/s); tracking max {err * 100:.1f} cm, height within "
          f"{z_dev * 100:.1f} cm; roll up to {math.degrees(max(rolls)):.1f}° (right side down)")
    assert v_release[1] < -0.5 and abs(v_release[0]) < 0.1 and max(rolls) > math.radians(2.0)
    assert coast > 1.0  # no brake back: it flies on, slowed by the drag only
    assert all(r[5] is FlightMode.ALTITUDE for r in f.rows[i1:])
    assert err < 0.3 and z_dev < 0.1


@pytest.mark.slow
def test_position_rc_loss_lands_with_nav_rcl_act_land():
    f = Flight()
    f.cmdr.params.set("NAV_RCL_ACT", 3)  # PX4's 3: Land
    f.take_off(2.0)
    sticks = Sticks()
    f.run(0.5, sticks)
    assert f.cmdr.set_mode(FlightMode.POSITION).accepted
    sticks.axes = (300, 0, 500, 0)
    f.run(2.0, sticks)
    sticks.on = False  # the joystick falls silent
    t_off = f.t
    f.until(lambda: f.cmdr.mode is FlightMode.LAND, 2.0)
    t_land = f.t
    assert "Manual control lost: Land" in f.events
    assert any(e.startswith("Failsafe: manual control lost") for e in f.events)
    f.until(lambda: not f.cmdr.armed, 30.0)
    print(f"RC loss: Land {t_land - t_off:.2f} s after the last stick message, disarmed at "
          f"{f.t - t_off:.1f} s, {math.hypot(f.sim.pos[0], f.sim.pos[1]):.2f} m from home")
    assert 0.5 <= t_land - t_off < 0.6 and abs(f.sim.pos[2]) < 0.05


@pytest.mark.slow
def test_position_takes_off_on_the_throttle_holds_and_lands_on_it():
    """As PX4's stick modes: armed in Position on the ground (refused without sticks), the
    throttle above the centre lifts off and climbs, centred it holds, down it descends, lands and
    disarms (COM_DISARM_LAND)."""
    f = Flight()
    f.run(0.5)
    sticks = Sticks()
    f.run(0.3, sticks)
    assert f.cmdr.set_mode(FlightMode.POSITION).accepted
    sticks.on = False
    f.run(1.0)  # the sticks gone (older than COM_RC_LOSS_T): Position does not arm without them
    r = f.cmdr.arm()
    assert not r.accepted and "No manual control input" in r.reason
    sticks.on = True
    f.run(0.2, sticks)
    assert f.cmdr.arm().accepted
    f.run(1.0, sticks)
    assert f.sim.pos[2] < 0.01  # centred throttle on the ground: no lift-off
    sticks.axes = (0, 0, 800, 0)
    f.run(5.0, sticks)
    z_climb = f.sim.pos[2]
    assert "Lift-off" in f.events and z_climb > 1.0
    sticks.axes = (0, 0, 500, 0)
    f.run(4.0, sticks)
    z_hold = f.sim.pos[2]
    f.run(2.0, sticks)
    hold_dev = abs(f.sim.pos[2] - z_hold)
    assert hold_dev < 0.03
    sticks.axes = (0, 0, 0, 0)
    f.until(lambda: not f.cmdr.armed, 30.0)
    print(f"Position on the throttle: lifted to {z_climb:.2f} m in 5 s, held at {z_hold:.2f} m "
          f"({hold_dev * 100:.1f} cm in 2 s), landed and disarmed at t={f.t:.1f} s")
    assert "Landed" in f.events and f.sim.pos[2] < 0.05
