"""Stabilized (PX4's main mode 7) flown by the paper's controller's inner loop, one process
(tests/support/flight.py): the sticks reach the commander as MANUAL_CONTROL's axes every 40 ms
of simulated time (QGC's rate). A roll stick is a roll angle (up to MPC_MAN_TILT_MAX) and the
vehicle drifts that way with no position hold; the centred throttle is the hover thrust; a
throttle above it climbs; the joystick falling silent is NAV_RCL_ACT (docs/mavlink.md
"Sticks")."""

from __future__ import annotations

import math

from support.flight import Flight
from support.sticks import Sticks

from autopilot.commander import FlightMode
from autopilot.commander.stabilized_mode import throttle_curve


def _stabilized(alt: float) -> tuple[Flight, Sticks]:
    f = Flight()
    f.take_off(alt)
    sticks = Sticks()
    f.run(0.5, sticks)
    assert f.cmdr.set_mode(FlightMode.STABILIZED).accepted
    return f, sticks


def test_throttle_curve_is_pxs_two_pieces_on_the_hover_thrust():
    assert throttle_curve(0.0, 5.0, 1.0, 9.0) == 1.0
    assert throttle_curve(0.25, 5.0, 1.0, 9.0) == 3.0
    assert throttle_curve(0.5, 5.0, 1.0, 9.0) == 5.0
    assert throttle_curve(1.0, 5.0, 1.0, 9.0) == 9.0
    assert throttle_curve(1.7, 5.0, 1.0, 9.0) == 9.0  # clamped (the input check refuses it before)


def test_stabilized_refused_without_sticks():
    f = Flight()
    f.take_off(2.0)
    r = f.cmdr.set_mode(FlightMode.STABILIZED)
    assert not r.accepted and "No manual control input" in r.reason
    assert f.cmdr.mode is FlightMode.HOLD


def test_roll_stick_is_a_roll_angle_and_the_vehicle_drifts_without_position_hold():
    f, sticks = _stabilized(5.0)
    z0 = f.sim.pos[2]
    level = []
    f.run(2.0, lambda fl: (sticks(fl), level.append(max(abs(fl.sim.euler[0]), abs(fl.sim.euler[1])))))
    sticks.axes = (0, 300, 500, 0)  # y = roll: 0.3 right → φd = 0.3 · 35° = 10.5°
    phi_d = 0.3 * math.radians(f.cmdr.params.get_float("MPC_MAN_TILT_MAX"))
    rolls: list[float] = []
    f.run(5.0, lambda fl: (sticks(fl), rolls.append(fl.sim.euler[0])))
    tail = rolls[-500:]  # the last second (1 kHz rows of the simulator)
    err = max(abs(r - phi_d) for r in tail)
    v = f.sim.vel
    print(f"Stabilized: level within {math.degrees(max(level)):.2f}° over 2 s centred; roll stick 0.3 → "
          f"roll {math.degrees(tail[-1]):.2f}° (asked {math.degrees(phi_d):.2f}°, last second within "
          f"{math.degrees(err):.2f}°), drifting {-v[1]:.2f} m/s east after 5 s, height {f.sim.pos[2] - z0:+.2f} m")
    assert max(level) < math.radians(1.0)
    assert err < math.radians(1.5)
    assert -v[1] > 1.0 and abs(v[0]) < 0.5  # right = east (−y in NWU); no position hold
    assert all(r[5] is FlightMode.STABILIZED for r in f.rows[-100:])


def test_centred_throttle_holds_roughly_and_full_throttle_climbs():
    f, sticks = _stabilized(3.0)
    z0 = f.sim.pos[2]
    f.run(3.0, sticks)
    dz_centre = f.sim.pos[2] - z0
    sticks.axes = (0, 0, 750, 0)  # throttle 0.75: half-way from hover to MPC_THR_MAX
    f.run(1.5, sticks)
    vz_up = f.sim.vel[2]
    sticks.axes = (0, 0, 500, 0)
    f.run(1.0, sticks)
    print(f"Stabilized throttle: centred {dz_centre * 100:+.1f} cm over 3 s; 0.75 for 1.5 s → climbing "
          f"{vz_up:.2f} m/s")
    assert abs(dz_centre) < 0.3
    assert vz_up > 1.0


def test_stabilized_rc_loss_is_nav_rcl_act():
    f, sticks = _stabilized(3.0)
    f.cmdr.params.set("NAV_RCL_ACT", 3)  # PX4's 3: Land
    f.run(1.0, sticks)
    sticks.on = False
    t_off = f.t
    f.until(lambda: f.cmdr.mode is FlightMode.LAND, 2.0)
    assert "Manual control lost: Land" in f.events
    assert 0.5 <= f.t - t_off < 0.6
