"""Each failsafe row of the supervisor, alone: a parameter registry, a snapshot and a recording
host, no `Commander` (autopilot/commander/failsafe_supervisor.py)."""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import common as M
from support.failsafe_host import FakeEst, Host, make_sup, run, snap

from autopilot.commander import MissionItem
from autopilot.commander.arming import failsafe_refusals
from autopilot.commander.failsafe import Action
from autopilot.commander.failsafe_supervisor import (
    END_BLIND,
    FailsafeAction,
    FailsafeSupervisor,
    FailsafeTick,
)
from autopilot.commander.modes import FlightMode
from autopilot.sensors import SensorInput


def _keys(host: Host) -> list[tuple[str, int]]:
    return [(a.key, a.action) for a in host.actions]


def test_quiet_hover_asks_for_nothing():
    sup, host = make_sup(), Host()
    run(sup, host, 0.0, 2.0)
    assert host.actions == [] and sup.monitor.active() == ()


def test_meas_loss_link_down_in_the_air_asks_for_the_blind_descent_once():
    sup, host = make_sup(), Host()
    run(sup, host, 0.0, 0.5)
    run(sup, host, 0.51, 1.0, link_ok=False)
    assert _keys(host) == [("meas_loss", int(Action.LAND))]
    assert sup.last_good is not None and sup.last_good.t == 0.5  # the last good measurement


def test_meas_loss_recovered_ends_the_blind_descent_after_com_meas_rec_t():
    sup, host = make_sup(COM_MEAS_REC_T=0.3), Host()
    run(sup, host, 0.0, 0.1, link_ok=False)
    assert _keys(host) == [("meas_loss", int(Action.LAND))]
    run(sup, host, 0.11, 0.3, blind=True)  # good again, but not for long enough
    assert [a.key for a in host.actions] == ["meas_loss"]
    run(sup, host, 0.31, 0.5, blind=True)
    assert host.actions[-1].key == END_BLIND


def test_frozen_measurement_while_the_imu_moves_is_lost():
    sup, host = make_sup(COM_MEAS_FRZ_T=0.2), Host()
    frozen = SensorInput(t=0.0, pos=(0.0, 0.0, 2.0))
    for i in range(40):  # same state sample values, new sample times, the gyro changing
        t = 0.01 * i
        m = SensorInput(t=t, pos=frozen.pos, gyro=(0.01 * i, 0.0, 0.0))
        s = snap(t, meas=m)
        host.snap = s
        sup.tick(s, host)
    assert _keys(host) == [("meas_loss", int(Action.LAND))]
    assert "frozen" in host.actions[0].detail


def test_gcs_loss_only_once_a_gcs_was_seen_and_only_when_enabled():
    sup, host = make_sup(COM_DL_LOSS_T=1.0), Host()
    run(sup, host, 0.0, 3.0)
    assert host.actions == []  # no GCS ever seen
    sup.gcs_heartbeat(3.0)
    run(sup, host, 3.0, 5.0)
    assert host.actions == []  # NAV_DLL_ACT = 0: disabled
    sup.params.set("NAV_DLL_ACT", int(Action.RETURN))
    run(sup, host, 5.0, 5.1)
    assert _keys(host) == [("gcs_loss", int(Action.RETURN))]


def test_offboard_loss_holds_then_returns_after_com_obl_rtl_t():
    sup = make_sup(COM_OF_LOSS_T=0.5, COM_OBL_RTL_T=1.0)
    mode = {"m": FlightMode.OFFBOARD}

    def after(a: FailsafeAction) -> FailsafeTick:
        mode["m"] = FlightMode.HOLD if a.action == Action.HOLD else FlightMode.RETURN
        return snap(host.snap.t, mode=mode["m"], ofb_t=0.0)

    host = Host(after)
    for i in range(300):
        t = 0.01 * i
        s = snap(t, mode=mode["m"], ofb_t=0.0)
        host.snap = s
        sup.tick(s, host)
    assert _keys(host) == [("offboard_loss", int(Action.HOLD)), ("offboard_loss", int(Action.RETURN))]
    assert host.actions[1].force and host.actions[0].legacy == "Offboard setpoints lost"


def test_geofence_breach_returns_and_above_the_ceiling_lands():
    sup, host = make_sup(GF_MAX_HOR_DIST=5.0), Host()
    far = SensorInput(t=0.0, pos=(6.0, 0.0, 2.0))
    s = snap(0.0, meas=far)
    host.snap = s
    sup.tick(s, host)
    assert _keys(host) == [("geofence", int(Action.RETURN))]
    sup2, host2 = make_sup(GF_MAX_VER_DIST=3.0), Host()
    s = snap(0.0, meas=SensorInput(t=0.0, pos=(0.0, 0.0, 4.0)))
    host2.snap = s
    sup2.tick(s, host2)
    assert _keys(host2) == [("geofence", int(Action.LAND))]  # a Return would climb


def test_target_violation_and_fence_items():
    sup, host = make_sup(GF_MAX_VER_DIST=10.0), Host()
    assert sup.target_violation(0.0, 0.0, 11.0, (0.0, 0.0, 0.0)) is not None
    assert sup.target_violation(0.0, 0.0, 9.0, (0.0, 0.0, 0.0)) is None
    fence = [MissionItem(0, M.MAV_FRAME_LOCAL_NED, M.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION, param1=5.0,
                         mission_type=M.MAV_MISSION_TYPE_FENCE)]
    assert sup.set_fence(fence, None, host)[0] == M.MAV_MISSION_ACCEPTED
    assert sup.target_violation(20.0, 0.0, 2.0, (0.0, 0.0, 0.0)) is not None
    assert any("Geofence accepted" in e[0] for e in host.events)


def test_battery_low_warns_then_acts_after_com_bat_act_t_and_latches_while_armed():
    sup, host = make_sup(COM_BAT_ACT_T=1.0), Host()
    run(sup, host, 0.0, 0.9, battery=0.1)
    assert host.actions == [] and "battery_low" in sup.monitor.active()
    run(sup, host, 0.91, 1.1, battery=0.1)
    assert _keys(host) == [("battery_low", int(Action.RETURN))]
    run(sup, host, 1.11, 1.5, battery=0.5)  # the charge reads higher: still latched
    assert "battery_low" in sup.monitor.active()
    run(sup, host, 1.51, 1.6, battery=0.5, armed=False, flying=False)
    assert "battery_low" not in sup.monitor.active()


def test_authority_after_com_sat_t_of_saturation():
    sup, host = make_sup(COM_SAT_T=0.5, COM_SAT_ACT=int(Action.LAND)), Host()
    run(sup, host, 0.0, 0.45, saturated=True)
    assert host.actions == []
    run(sup, host, 0.46, 0.6, saturated=True)
    assert _keys(host) == [("authority", int(Action.LAND))]


def test_attitude_failure_terminates_and_latches_the_refusal():
    sup, host = make_sup(), Host()
    for i in range(100):  # rolled 86° for a second (disarmed by the Terminate the host applies)
        t = 0.01 * i
        armed = not host.actions
        s = snap(t, meas=SensorInput(t=t, pos=(0.0, 0.0, 2.0), euler=(1.5, 0.0, 0.0)), armed=armed,
                  flying=armed)
        host.snap = s
        sup.tick(s, host)
    assert _keys(host) == [("attitude", int(Action.TERMINATE))]
    assert sup.monitor.terminated and sup.terminated_by.startswith("attitude failure")
    why = failsafe_refusals(sup, 1.0, math.nan, None, None)
    assert why and why[0].startswith("flight terminated")


def test_estimator_rows_and_sensor_fault_announcements():
    sup, host = make_sup(COM_GPS_LOSS_T=0.5), Host()
    est = FakeEst()
    sup.attach_estimator(est)
    est.sensor_faults = ("GPS #0 fail: no fix",)
    est.dead_reckoning = True
    run(sup, host, 0.0, 0.6)
    assert ("GPS #0 fail: no fix!", M.MAV_SEVERITY_CRITICAL) in host.events
    assert host.actions[0].key == "gps_loss"
    est.sensor_faults = ()
    est.diverged = True
    run(sup, host, 0.61, 0.62)
    assert ("GPS #0 recovered", M.MAV_SEVERITY_INFO) in host.events
    assert host.actions[-1].key == "est_fault"
    # an emergency yaw reset is said once, with the estimator's text (a warning, as PX4's)
    est.gsf_reset_count, est.gsf_reset_text = 1, "GPS emergency yaw reset"
    run(sup, host, 0.63, 0.7)
    assert host.events.count(("GPS emergency yaw reset", M.MAV_SEVERITY_WARNING)) == 1


def test_arming_refusals_of_the_failsafe_rows():
    sup = make_sup(NAV_DLL_ACT=int(Action.RETURN), COM_DL_LOSS_T=1.0)
    assert failsafe_refusals(sup, 0.0, math.nan, None, None) == []
    assert failsafe_refusals(sup, 0.0, 0.1, None, None)[0].startswith("battery low")
    sup.gcs_heartbeat(0.0)
    assert failsafe_refusals(sup, 2.0, math.nan, None, None)[0].startswith("GCS link lost")


def _rc_run(sup: FailsafeSupervisor, host: Host, t0: float, t1: float, rc_t: float, sticks: bool,
            mode: FlightMode = FlightMode.POSITION, dt: float = 0.01) -> None:
    n = int(round((t1 - t0) / dt))
    for i in range(n + 1):
        t = t0 + i * dt
        m = SensorInput(t=t, pos=(0.0, 0.0, 2.0))
        s = FailsafeTick(t, m, None, True, True, True, mode, (0.0, 0.0, 0.0), math.nan, False, False, -math.inf,
                         t if rc_t is None else rc_t, sticks)
        host.snap = s
        sup.tick(s, host)


def test_rc_loss_acts_nav_rcl_act_after_com_rc_loss_t_only_in_a_stick_mode():
    """PX4's values: NAV_RCL_ACT 2 = Return, 3 = Land; 0 disables the row; a mode that does not
    fly the sticks (Hold) never triggers it."""
    sup, host = make_sup(COM_RC_LOSS_T=0.5), Host()
    _rc_run(sup, host, 0.0, 1.0, None, True)  # sticks streaming (rc_t = t)
    _rc_run(sup, host, 1.01, 1.5, 1.0, True)  # stopped at 1.0: not yet COM_RC_LOSS_T
    assert host.actions == []
    _rc_run(sup, host, 1.51, 2.0, 1.0, True)
    assert _keys(host) == [("rc_loss", int(Action.RETURN))]
    assert any(t.startswith("Failsafe: manual control lost") for t, _ in sup.monitor.drain())
    # back: regained (said), cleared; the action is not undone
    _rc_run(sup, host, 2.01, 2.1, None, False, mode=FlightMode.RETURN)
    assert any(t.startswith("Manual control regained after") for t, _ in host.events)
    assert sup.monitor.active() == () and len(host.actions) == 1
    for act, want in ((3, Action.LAND), (1, Action.HOLD)):
        sup, host = make_sup(COM_RC_LOSS_T=0.5, NAV_RCL_ACT=act), Host()
        _rc_run(sup, host, 0.0, 2.0, 0.0, True, mode=FlightMode.ALTITUDE)
        assert _keys(host) == [("rc_loss", int(want))]
    sup, host = make_sup(NAV_RCL_ACT=0), Host()
    _rc_run(sup, host, 0.0, 2.0, 0.0, True)
    assert host.actions == [] and sup.monitor.active() == ()
    sup, host = make_sup(), Host()
    _rc_run(sup, host, 0.0, 2.0, 0.0, False, mode=FlightMode.HOLD)
    assert host.actions == [] and sup.monitor.active() == ()
