"""The orbit and offboard modes alone on a fake host (no `Commander`)."""

from __future__ import annotations

import math

from support.mode_host import FakeHost, fly, hover_ref

from autopilot.commander.flight_modes import ORBIT_RADIUS_MIN, OrbitMode
from autopilot.commander.mode_base import Liftoff, Phase
from autopilot.commander.modes import FlightMode
from autopilot.commander.offboard_mode import OffboardMode
from autopilot.guidance import OffboardTarget


def test_orbit_needs_a_radius_unless_orbiting_and_raises_a_small_one():
    host = FakeHost()
    m = OrbitMode(host)
    why, _ = m.check(hover_ref(), False, None, None, None, None, None)
    assert why is not None and "no radius" in why.reason
    why, ask = m.check(hover_ref(), False, (0.0, 0.0, math.nan), 0.5, 1.0, None, None)
    assert why is None and ask is not None and ask.radius == ORBIT_RADIUS_MIN and ask.centre[2] == 2.0
    assert any("radius raised" in e for e in host.events)


def test_orbit_refuses_a_circle_outside_the_fence():
    host = FakeHost()
    host.fence_ceiling = 3.0
    why, _ = OrbitMode(host).check(hover_ref(), False, (0.0, 0.0, 4.0), 5.0, 1.0, None, None)
    assert why is not None and "geofence" in why.reason


def test_a_finite_orbit_sweeps_its_angle_then_hands_over_to_hold():
    host = FakeHost()
    m = OrbitMode(host)
    _, ask = m.check(hover_ref(), False, (5.0, 0.0, 2.0), 5.0, 2.0, None, math.pi)
    assert ask is not None
    m.start(0.0, hover_ref(), ask)
    assert m.phase is Phase.ORBIT and m.orbit is not None
    t, ref, nxt = fly(m, host, 0.0, 60.0, hover_ref())
    assert nxt is FlightMode.HOLD and "Orbit complete" in host.events
    assert math.hypot(ref.pos[0] - 5.0, ref.pos[1]) < 5.0 + 0.05  # on the circle


def test_a_new_horizontal_speed_changes_the_orbit_speed():
    host = FakeHost()
    m = OrbitMode(host)
    _, ask = m.check(hover_ref(), False, (5.0, 0.0, 2.0), 5.0, 2.0, None, None)
    m.start(0.0, hover_ref(), ask)
    host.speeds.xy = 1.0
    m.speed_changed(0.1, hover_ref(), True)
    assert m.orbit is not None and m.orbit.speed == 1.0
    host.speeds.xy = 0.5
    m.speed_changed(0.2, hover_ref(), False)  # a climb speed: the orbit keeps its speed
    assert m.orbit.speed == 1.0


def test_offboard_needs_a_fresh_setpoint_and_flies_the_stream():
    host = FakeHost()
    m = OffboardMode(host)
    assert not m.fresh(0.0)
    m.accept(0.0, OffboardTarget((3.0, 0.0, 2.0), None, None, None, None), active=False)
    assert m.fresh(0.1) and not m.fresh(0.1 + host.params.get_float("COM_OF_LOSS_T") + 0.01)
    m.activate(0.1, hover_ref())
    assert m.traj is None and m.phase is Phase.NONE
    t, ref, _ = fly(m, host, 0.1, 10.0, hover_ref())
    assert abs(ref.pos[0] - 3.0) < 0.05  # the filter brought the reference to the setpoint


def test_offboard_lifts_off_without_a_climb_of_its_own():
    host = FakeHost()
    m = OffboardMode(host)
    assert math.isnan(m.liftoff_z())
    assert m.lifted_off(0.0, hover_ref(0.0), 2.0) == Liftoff.FLY
