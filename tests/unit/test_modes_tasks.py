"""Hold, Position, Take-off, Land and Return, each mode object alone on a fake host (no
`Commander`): its phase, target and trajectory, and what it hands over."""

from __future__ import annotations

from support.mode_host import FakeHost, fly, hover_ref

from autopilot.commander.flight_modes import (
    HoldMode,
    LandMode,
    PositionMode,
    ReturnMode,
    TakeoffMode,
)
from autopilot.commander.mode_base import Liftoff, ModeTick, Phase
from autopilot.commander.modes import FlightMode
from autopilot.sensors import SensorInput


def test_hold_plans_a_stop_only_when_flying():
    host = FakeHost(airborne=False)
    m = HoldMode(host)
    m.activate(0.0, hover_ref())
    assert m.phase is Phase.LOITER and m.traj is None
    host._airborne = True
    ref = hover_ref()
    ref.vel = (1.0, 0.0, 0.0)  # moving: the hold stops smoothly, ahead of where it started
    m.activate(0.0, ref)
    t, out, nxt = fly(m, host, 0.0, 5.0, ref)
    assert nxt is None and 0.05 < out.pos[0] < 2.0 and abs(out.vel[0]) < 1e-6
    assert m.liftoff_z() is None and m.lifted_off(0.0, ref, 2.0) == Liftoff.ABORT


def test_position_flies_to_the_target_and_a_new_speed_replans_it():
    host = FakeHost()
    m = PositionMode(host)
    m.goto(0.0, hover_ref(), (10.0, 0.0, 2.0), None)
    assert m.phase is Phase.GOTO and m.target == (10.0, 0.0, 2.0)
    before = m.traj
    host.speeds.xy = 1.0
    m.speed_changed(0.5, hover_ref(), True)
    assert m.traj is not before  # re-planned from the reference flown now
    t, out, _ = fly(m, host, 0.5, 40.0, hover_ref())
    assert abs(out.pos[0] - 10.0) < 1e-6 and m.traj is not None and m.traj.done(t)


def test_position_refuses_targets_beyond_the_limits_and_the_fence():
    host = FakeHost()
    m = PositionMode(host)
    g = host.params.get_float
    assert "MIS_DIST_MAX" in m.check_target((g("MIS_DIST_MAX") + 1.0, 0.0, 2.0)).reason
    assert "MIS_ALT_MAX" in m.check_target((0.0, 0.0, -1.0)).reason
    host.fence_ceiling = 5.0
    assert "geofence" in m.check_target((0.0, 0.0, 6.0)).reason
    assert m.check_target((1.0, 1.0, 2.0)) is None
    assert "not finite" in m.check_target((float("nan"), 0.0, 2.0)).reason


def test_takeoff_climbs_then_hands_over_to_hold():
    host = FakeHost()
    m = TakeoffMode(host)
    assert m.check_alt(0.1)[0] is not None and m.check_alt(1000.0)[0] is not None
    why, alt = m.check_alt(None)
    assert why is None and alt == host.params.get_float("MIS_TAKEOFF_ALT")
    m.remember(3.0)
    assert m.liftoff_z() == 3.0
    ground = hover_ref(0.0)
    assert m.lifted_off(0.0, ground, 3.0) == Liftoff.CLIMB and m.phase is Phase.CLIMB
    t, out, nxt = fly(m, host, 0.0, 30.0, ground)
    assert nxt is FlightMode.HOLD and "Take-off complete" in host.events
    assert abs(out.pos[2] - 3.0) < 1e-6


def test_land_descends_and_announces_it():
    host = FakeHost()
    m = LandMode(host, 10.0)
    m.activate(0.0, hover_ref(5.0))
    assert m.landing and host.landings == 1 and host.events == ["Landing"]
    t, out, _ = fly(m, host, 0.0, 3.0, hover_ref(5.0))
    assert out.pos[2] < 5.0 and out.vel[2] < 0.0
    m.stop()
    assert not m.landing and m.traj is None


def test_blind_descent_is_open_loop_until_it_lands():
    host = FakeHost()
    m = LandMode(host, 10.0)
    m.start_blind(0.0, SensorInput(t=0.0, pos=(0.0, 0.0, 5.0)))
    assert m.blind is not None and m.landing and m.traj is None
    m.announce_blind()
    assert host.events[-1].startswith("Blind descent at 90 % hover thrust")
    ol = m.blind_step(0.01, SensorInput(t=0.01, pressure_alt=5.0, baro_fresh=True))
    assert ol is not None and 0.0 < ol[0] <= 10.0  # a thrust below hover, open loop
    m.end_blind()
    assert m.blind is None


def test_return_climbs_cruises_waits_and_lands():
    host = FakeHost()
    host.params.set("RTL_RETURN_ALT", 6.0)
    host.params.set("RTL_LAND_DELAY", 1.0)
    m = ReturnMode(host)
    start = hover_ref(2.0)
    start.pos = (8.0, 0.0, 2.0)
    m.activate(0.0, start)
    assert m.phase is Phase.RTL_CLIMB and m.target == (8.0, 0.0, 6.0)
    phases = []
    fly(m, host, 0.0, 80.0, start, until=lambda md: phases.append(md.phase) or md.landing)
    seen = [p for i, p in enumerate(phases) if i == 0 or phases[i - 1] is not p]
    assert seen == [Phase.RTL_CLIMB, Phase.RTL_CRUISE, Phase.RTL_DELAY, Phase.LANDING]
    assert "Returning home" in host.events and "Landing" in host.events


def test_return_stays_below_the_geofence_ceiling():
    host = FakeHost()
    host.params.set("RTL_RETURN_ALT", 30.0)
    host.params.set("GF_MAX_VER_DIST", 10.0)
    m = ReturnMode(host)
    m.activate(0.0, hover_ref(2.0))
    assert m.target is not None and m.target[2] == 9.0  # 1 m below the ceiling


def test_return_without_home_lands_here():
    host = FakeHost(home=None)
    m = ReturnMode(host)
    m.activate(0.0, hover_ref(2.0))
    assert m.landing and host.events[0] == "Return without home: landing here"


def test_update_samples_the_trajectory_at_the_tick():
    host = FakeHost()
    m = PositionMode(host)
    m.goto(0.0, hover_ref(), (5.0, 0.0, 2.0), None)
    out = m.update(ModeTick(1.0, SensorInput(t=1.0), hover_ref(), False))
    assert out is not None and m.traj is not None and out.pos == m.traj.sample(1.0).pos
