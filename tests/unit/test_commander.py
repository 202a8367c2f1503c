"""Commander as pure logic: mode identities, arming refusals, spool-up and controller reset,
land detector, auto-disarm, command checks, mission sequencing on an ideal plant."""

from __future__ import annotations

import math

import pytest
from support.ideal_plant import HOVER, ORIGIN, IdealPlant, M, make, meas, rel_item

from autopilot.commander import (
    MODE_IDS,
    Commander,
    FlightMode,
    LandDetector,
    LandDetectorConfig,
    LandedState,
    MissionItem,
    custom_mode,
    define_commander_params,
    mode_from_custom,
    mode_from_name,
    mode_from_px4,
    mode_from_standard,
)
from autopilot.params import ParamRegistry


# ----------------------------------------------------------------------------------- modes
def test_px4_mode_identities():
    # the custom_mode values MAVSDK uses (docs/mavlink.md#identity-and-modes)
    expected = {
        FlightMode.POSITION: 196608, FlightMode.OFFBOARD: 393216, FlightMode.TAKEOFF: 33816576,
        FlightMode.HOLD: 50593792, FlightMode.MISSION: 67371008, FlightMode.RETURN: 84148224,
        FlightMode.LAND: 100925440,
    }
    for mode, value in expected.items():
        assert custom_mode(mode) == value
        assert mode_from_custom(value) is mode
        mid = MODE_IDS[mode]
        assert mode_from_px4(mid.main, mid.sub) is mode
    assert mode_from_px4(6, 3) is FlightMode.OFFBOARD  # sub ignored outside AUTO
    assert mode_from_px4(4, 0) is None and mode_from_px4(1, 0) is None
    assert mode_from_standard(M.MAV_STANDARD_MODE_SAFE_RECOVERY) is FlightMode.RETURN
    assert mode_from_standard(M.MAV_STANDARD_MODE_ORBIT) is None
    assert mode_from_name("return") is FlightMode.RETURN


# ----------------------------------------------------------------------------------- arming
def ready(c: Commander, **kw) -> None:
    c.update(1.0, meas(1.0, **kw), True, 0.0)


def test_arming_ok_sets_home():
    c = make()
    ready(c, pos=(1.0, 2.0, 0.0))
    assert c.arming_refusals() == []
    r = c.arm()
    assert r.accepted and r.mav_result == M.MAV_RESULT_ACCEPTED and c.armed
    assert c.home == (1.0, 2.0, 0.0)
    assert c.status().home_global is not None


@pytest.mark.parametrize(
    "setup,needle",
    [
        (lambda c: c.update(1.0, meas(1.0), False, 0.0), "simulator link not healthy"),
        (lambda c: None, "measurement stale: none received"),
        (lambda c: c.update(1.0, meas(0.5), True, 0.0), "measurement stale"),
        (lambda c: c.update(1.0, meas(1.0, pos=(0, 0, math.nan)), True, 0.0), "not finite"),
        (lambda c: c.update(1.0, meas(1.0, euler=(0.5, 0.0, 0.0)), True, 0.0), "vehicle not level"),
        (lambda c: c.update(1.0, meas(1.0, vel=(0.0, 0.0, -1.0)), True, 0.0), "not landed"),
        (lambda c: (c.set_home_local((0, 0, 0)), c.update(1.0, meas(1.0, pos=(0, 0, 3.0)), True, 0.0)), "not landed"),
    ],
)
def test_each_arming_refusal(setup, needle):
    c = make()
    setup(c)
    r = c.arm()
    assert not r.accepted and r.mav_result == M.MAV_RESULT_DENIED
    assert needle in r.reason and not c.armed
    assert any(needle in e.text for e in c.pending_events)  # told to the ground station
    assert c.arm(force=True).accepted and c.armed


def test_arming_refused_without_home():
    c = make(origin=None)
    ready(c)
    r = c.arm()
    assert not r.accepted and "no home" in r.reason
    c.set_home_local((0.0, 0.0, 0.0))
    assert c.arm().accepted


def test_disarm_in_air_refused_unless_forced():
    c = make()
    p = IdealPlant(c)
    c.arm()
    c.takeoff(2.0)
    p.run(4.0)
    assert c.airborne
    r = c.disarm()
    assert not r.accepted and "in the air" in r.reason
    assert c.disarm(force=True).accepted and not c.armed


# ------------------------------------------------------------------------ spool-up, reset
def test_spoolup_reset_and_landed_states():
    c = make()
    p = IdealPlant(c)
    assert p.sp.reset_controller and not p.sp.motors_on and p.c.status().landed_state is LandedState.ON_GROUND
    c.arm()
    p.run(0.1)
    assert p.sp.motors_on and p.sp.spool == 0.0 and p.sp.reset_controller
    c.takeoff(2.0)
    p.run(0.5)
    sp = p.sp
    assert c.status().spooling_up and 0.3 < sp.spool < 0.7 and sp.reset_controller
    assert c.status().landed_state is LandedState.TAKEOFF and sp.reference.pos[2] == 0.0
    p.run(0.6)  # COM_SPOOLUP_T = 1 s elapsed
    assert p.sp.spool == 1.0 and not p.sp.reset_controller and not p.c.status().spooling_up
    assert p.sp.reference.pos[2] > 0.0 and p.c.status().landed_state is LandedState.TAKEOFF
    p.run_until(lambda: c.mode is FlightMode.HOLD, 10.0)
    assert p.c.status().landed_state is LandedState.IN_AIR
    assert p.pos[2] == pytest.approx(2.0)
    assert "Lift-off" in p.events and "Take-off complete" in p.events


def test_preflight_auto_disarm():
    c = make()
    c.params.set("COM_DISARM_PRFLT", 3.0)
    p = IdealPlant(c)
    c.arm()
    p.run(2.9)
    assert c.armed
    p.run(0.2)
    assert not c.armed and any("no take-off" in e for e in p.events)


def test_land_then_auto_disarm_after_delay():
    c = make()
    p = IdealPlant(c)
    c.arm()
    c.takeoff(3.0)
    p.run_until(lambda: c.mode is FlightMode.HOLD, 12.0)
    c.land()
    assert p.c.status().landed_state in (LandedState.IN_AIR, LandedState.LANDING)
    p.run(0.1)
    assert p.c.status().landed_state is LandedState.LANDING
    p.run_until(lambda: "Landed" in p.events, 20.0)
    t_land = p.t
    assert p.sp.reset_controller and p.c.status().landed_state is LandedState.ON_GROUND
    p.run_until(lambda: not c.armed, 5.0)
    assert p.t - t_land == pytest.approx(c.params.get("COM_DISARM_LAND"), abs=0.05)


def test_takeoff_aborted_if_mode_changes_during_spoolup():
    c = make()
    p = IdealPlant(c)
    c.arm()
    c.takeoff()
    p.run(0.3)
    c.hold()
    p.run(2.0)
    assert "Take-off aborted" in p.events and p.pos[2] == 0.0 and p.sp.spool == 0.0


# ----------------------------------------------------------------------------------- detector
def test_land_detector_needs_all_conditions_for_trigger_time():
    d = LandDetector(LandDetectorConfig(trigger_time=0.5))
    still = dict(alt_rel=0.05, vel=(0.0, 0.0, 0.0), thrust=0.3 * HOVER, hover_thrust=HOVER)
    assert not d.update(0.0, **still)
    assert not d.update(0.4, **still)
    assert d.update(0.5, **still)
    for bad in (dict(alt_rel=2.0), dict(vel=(0, 0, -0.5)), dict(vel=(1.0, 0, 0)), dict(thrust=HOVER)):
        d.reset()
        args = {**still, **bad}
        assert not any(d.update(k * 0.1, **args) for k in range(20))
    # one bad sample restarts the timer
    d.reset()
    d.update(0.0, **still)
    d.update(0.3, **{**still, "thrust": HOVER})
    assert not d.update(0.6, **still) and d.update(1.1, **still)


# ------------------------------------------------------------------------------ commands
def test_command_checks():
    c = make()
    p = IdealPlant(c)
    assert c.goto_local(1, 1, 2).mav_result == M.MAV_RESULT_TEMPORARILY_REJECTED  # on ground
    assert not c.takeoff(0.1).accepted and not c.takeoff(1000.0).accepted
    assert not c.start_mission().accepted  # no mission
    r = c.set_mode(FlightMode.OFFBOARD)
    assert not r.accepted and "setpoints" in r.reason
    # above the maximum is clamped (with a warning), as PX4 does; below 0.05 m/s is refused
    assert c.set_speed(100.0).accepted and c.core.speeds.xy == c.params.get_float("MPC_XY_VEL_MAX")
    assert any("above the maximum" in e.text for e in c.pending_events)
    assert not c.set_speed(0.0).accepted and not c.set_speed(1.0, 7).accepted
    assert c.set_speed(-2.0).accepted  # back to the default
    assert not c.set_current_item(0).accepted
    c.arm()
    c.takeoff(2.0)
    p.run_until(lambda: c.mode is FlightMode.HOLD, 10.0)
    assert not c.goto_local(5000.0, 0.0, 2.0).accepted  # beyond MIS_DIST_MAX
    assert not c.goto_local(1.0, 0.0, -1.0).accepted  # below home
    assert not c.goto_local(math.inf, 0.0, 2.0).accepted
    assert c.goto_local(math.nan, 3.0, math.nan).accepted  # NaN keeps north and altitude
    p.run_until(lambda: abs(p.pos[1] + 3.0) < 1e-6, 15.0)
    assert p.pos[0] == pytest.approx(0.0) and p.pos[2] == pytest.approx(2.0)


def test_goto_global_and_set_home():
    c = make()
    p = IdealPlant(c)
    c.arm()
    c.takeoff(2.0)
    p.run_until(lambda: c.mode is FlightMode.HOLD, 10.0)
    lat, lon, alt = ORIGIN.to_global(4.0, -2.0, 3.0)
    assert c.goto_global(lat, lon, alt).accepted and c.mode is FlightMode.POSITION
    p.run(15.0)
    assert p.pos == pytest.approx((4.0, -2.0, 3.0), abs=1e-3)
    assert c.goto_global(lat, lon, 1.0, relative_alt=True).accepted
    p.run(10.0)
    assert p.pos[2] == pytest.approx(1.0, abs=1e-3)
    assert c.set_home().accepted and c.home == pytest.approx(p.pos)
    assert c.set_home(lat, lon, 488.0).accepted and c.home == pytest.approx((4.0, -2.0, 0.0), abs=1e-3)
    assert not c.set_home(lat, None, 1.0).accepted


def test_speed_change_applies_to_goto():
    c = make()
    p = IdealPlant(c)
    c.arm()
    c.takeoff(2.0)
    p.run_until(lambda: c.mode is FlightMode.HOLD, 10.0)
    assert c.set_speed(0.5).accepted
    c.goto_local(10.0, 0.0, 2.0)
    vmax = 0.0
    for _ in range(200):
        p.run(0.05)
        vmax = max(vmax, math.hypot(*p.vel[:2]))
    assert vmax == pytest.approx(0.5, rel=1e-3)


def test_offboard_stale_stream_falls_back_to_hold():
    c = make()
    p = IdealPlant(c)
    c.arm()
    c.takeoff(2.0)
    p.run_until(lambda: c.mode is FlightMode.HOLD, 10.0)
    # a 1 m step held to MPC_ACC_HOR = 0.8 m/s² takes ≥ 2·√(1/0.8) ≈ 2.2 s without overshoot
    for k in range(60):
        c.offboard_setpoint(p.t, pos=(1.0, 0.0, 2.5))
        if k == 0:
            assert c.set_mode(FlightMode.OFFBOARD).accepted
        p.run(0.05)
    assert c.mode is FlightMode.OFFBOARD and p.pos[0] > 0.9
    assert not c.offboard_setpoint(p.t, pos=(math.nan, 0, 0)).accepted
    p.run(c.params.get("COM_OF_LOSS_T") + 0.1)
    assert c.mode is FlightMode.HOLD and any("Offboard setpoints lost" in e for e in p.events)


# ------------------------------------------------------------------------------- missions
def square_mission():
    return [
        MissionItem(0, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, M.MAV_CMD_NAV_TAKEOFF, z=2.0),
        rel_item(1, 2, 0, 2.0, param1=1.0),
        rel_item(2, 2, 2, 2.0, param1=1.0),
        MissionItem(3, M.MAV_FRAME_MISSION, M.MAV_CMD_DO_JUMP, param1=1, param2=1),
        MissionItem(4, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, M.MAV_CMD_NAV_LAND, x=0, y=0, z=0.0),
    ]


def test_mission_rejected_at_upload_keeps_old():
    c = make()
    assert c.set_mission(square_mission()) == (M.MAV_MISSION_ACCEPTED, "")
    bad = square_mission()
    bad[2] = MissionItem(2, 2, M.MAV_CMD_NAV_VTOL_TAKEOFF)
    code, reason = c.set_mission(bad)
    assert code == M.MAV_MISSION_UNSUPPORTED and "VTOL_TAKEOFF" in reason
    assert len(c.mission) == 5


def test_mission_sequence_on_ideal_plant():
    c = make()
    p = IdealPlant(c)
    c.set_mission(square_mission())
    assert c.start_mission().accepted and c.mode is FlightMode.MISSION
    c.arm()  # arming in Mission mode starts it
    p.run_until(lambda: not c.armed, 120.0)
    assert p.reached == [0, 1, 2, 1, 2, 4]
    assert p.pos[2] == 0.0 and c.status().mission_finished


def test_mission_pause_resume_and_jump():
    c = make()
    p = IdealPlant(c)
    c.set_mission(square_mission())
    c.start_mission()
    c.arm()
    p.run_until(lambda: 1 in p.reached, 30.0)
    p.run(0.5)
    assert c.pause().accepted and c.mode is FlightMode.HOLD
    here = p.pos
    p.run(3.0)
    assert math.dist(p.pos, here) < 0.5  # stopped (braking distance only)
    assert c.resume().accepted and c.mode is FlightMode.MISSION
    p.run_until(lambda: 2 in p.reached, 30.0)
    assert c.set_current_item(4).accepted  # skip straight to landing
    p.run_until(lambda: not c.armed, 60.0)
    assert p.reached == [0, 1, 2, 4]


def test_return_from_distance_lands_home():
    c = make()
    p = IdealPlant(c)
    c.arm()
    c.takeoff(2.0)
    p.run_until(lambda: c.mode is FlightMode.HOLD, 10.0)
    c.goto_local(8.0, 6.0, 2.0)
    p.run(20.0)
    assert c.return_to_launch().accepted and c.mode is FlightMode.RETURN
    zmax = 0.0
    while c.armed:
        p.run(0.1)
        zmax = max(zmax, p.pos[2])
        assert p.t < 120.0
    assert zmax == pytest.approx(c.params.get("RTL_RETURN_ALT"), abs=1e-3)
    assert p.pos == pytest.approx((0.0, 0.0, 0.0), abs=1e-6)


def test_params_defined_and_documented():
    reg = ParamRegistry()
    define_commander_params(reg)
    define_commander_params(reg)  # idempotent
    md = reg.to_markdown()
    for name in ("MPC_XY_VEL_MAX", "MIS_ACC_RAD", "RTL_RETURN_ALT", "COM_DISARM_LAND", "COM_OF_LOSS_T", "MIS_TAKEOFF_ALT"):
        assert f"`{name}`" in md
    c = Commander(reg, HOVER, ORIGIN)
    reg.set("LND_TRIG_T", 1.5)
    assert c.land_detector_config.trigger_time == 1.5  # live
