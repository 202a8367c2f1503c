"""Descend (autopilot/commander/descend_mode.py) and its row `pos_invalid`, without a simulator:
the supervisor alone (the row's timing), then a commander on the ideal plant (the mode switch,
the attitude target, the refusals, the hand-back to Land); the flight itself is
tests/sitl/test_descend_sitl.py's."""

from __future__ import annotations

import math

from support.failsafe_host import FakeEst, Host, make_sup, run
from support.ideal_plant import HOVER, ORIGIN, IdealPlant

from autopilot.commander import Commander
from autopilot.commander.descend_mode import LevelTrim
from autopilot.commander.failsafe import Action
from autopilot.commander.failsafe_supervisor import END_DESCEND
from autopilot.commander.modes import FlightMode, custom_mode, mode_from_custom, mode_from_name
from autopilot.estimation.params import define_estimator_params
from autopilot.mavlink.modes import ModeTable
from autopilot.params import ParamRegistry
from autopilot.ulog.topics import NAV_STATE


def test_the_row_acts_after_ekf2_noaid_tout_and_hands_back_when_aided():
    sup, host = make_sup(EKF2_NOAID_TOUT=2.0), Host()
    est = FakeEst(dead_reckoning=True, aiding_lost_s=1.9)
    sup.attach_estimator(est)
    run(sup, host, 0.0, 0.5)
    assert [a.key for a in host.actions] == [] and not sup.position_lost()
    est.aiding_lost_s = 2.1
    run(sup, host, 0.51, 1.0)
    assert [(a.key, a.action) for a in host.actions] == [("pos_invalid", int(Action.LAND))]
    assert sup.position_lost()
    est.dead_reckoning, est.aiding_lost_s = False, 0.0
    run(sup, host, 1.01, 1.02, mode=FlightMode.DESCEND)
    assert host.actions[-1].key == END_DESCEND and not sup.position_lost()


def test_descend_is_sent_as_land_and_logged_as_nav_state_12():
    assert custom_mode(FlightMode.DESCEND) == custom_mode(FlightMode.LAND) == 100925440
    assert mode_from_custom(100925440) is FlightMode.LAND  # a DO_SET_MODE to it is Land
    assert mode_from_name("descend") is None  # not selectable
    assert FlightMode.DESCEND not in [e.mode for e in ModeTable().entries]  # not offered
    assert NAV_STATE["DESCEND"] == 12


def test_level_trim_averages_the_still_attitude_only():
    tr = LevelTrim()
    for i in range(2000):  # 20 s still at (0.01, -0.02) rad
        tr.update(i * 0.01, 0.01, -0.02, 0.1, 0.0)
    for i in range(2000, 2500):  # then fast (not averaged)
        tr.update(i * 0.01, 0.2, 0.2, 3.0, 0.0)
    assert math.isclose(tr.value[0], 0.01, abs_tol=1e-9) and math.isclose(tr.value[1], -0.02, abs_tol=1e-9)


def test_commander_descends_level_refuses_position_modes_and_lands_when_aided_again():
    reg = ParamRegistry()
    define_estimator_params(reg)  # the estimator rows' parameters
    c = Commander(reg, HOVER, ORIGIN)
    est = FakeEst()
    p = IdealPlant(c)
    p.run(0.1)
    assert c.arm().accepted
    assert c.takeoff(5.0).accepted
    p.run_until(lambda: c.mode is FlightMode.HOLD and p.pos[2] > 4.9, 30.0)
    p.run(1.0)
    c.attach_estimator(est)  # (after the arming, whose checks ask more of an estimator)
    p.run(1.0)
    est.dead_reckoning, est.aiding_lost_s = True, 6.0
    p.run(0.1)
    assert c.mode is FlightMode.DESCEND, p.events[-6:]
    assert "Local position lost: Descend" in p.events
    att = p.sp.attitude
    assert att is not None and abs(att.euler[0]) < 1e-6 and abs(att.euler[1]) < 1e-6
    p.run(2.0)  # the descent speed slews to MPC_Z_VEL_MAX_DN (1.5 m/s) 3.5 m above MPC_LAND_ALT1
    assert math.isclose(p.sp.reference.vel[2], -1.5, abs_tol=1e-6), p.sp.reference.vel
    assert 0.5 * HOVER <= p.sp.attitude.thrust <= 1.1 * HOVER
    for refused in (c.hold(), c.return_to_launch(), c.set_mode(FlightMode.POSITION)):
        assert not refused.accepted and "no horizontal position (Descend)" in refused.reason
    assert not c.land().accepted  # (Land needs the position too: Descend is the Land now)
    est.dead_reckoning, est.aiding_lost_s = False, 0.0
    p.run(0.1)
    assert c.mode is FlightMode.LAND and "Local position back: Descend ends, landing" in p.events
