"""The attitude failure (PX4's failure detector, autopilot/commander/failure_detector.py) as pure
logic: the limit, the trigger time, a brief spike, each axis on its own; and the `attitude` row of
the failsafe table on the ideal plant: terminate in flight, nothing on the ground or disarmed,
CBRK_FLIGHTTERM and COM_LKDOWN_TKO, MAV_STATE_FLIGHT_TERMINATION until armed again."""

from __future__ import annotations

import math

import pytest
from support.ideal_plant import DT, HOVER, IdealPlant, M, make, meas

from autopilot.commander import Commander, FlightMode
from autopilot.commander.failsafe import BIT_ATTITUDE
from autopilot.commander.failure_detector import FLIGHTTERM_DISABLED, AttitudeDetector
from autopilot.params import ParamRegistry

R = math.radians


def _feed(d: AttitudeDetector, t0: float, seconds: float, phi: float, theta: float = 0.0,
          active: bool = True) -> tuple[float, float | None]:
    """Ticks at 500 Hz from t0; returns (end time, first time the flag was set or None)."""
    t = t0
    first = None
    for _ in range(int(round(seconds / DT))):
        t += DT
        if d.update(t, phi, theta, active) and first is None:
            first = t
    return t, first


# ------------------------------------------------------------------------------- detector
def test_limit_and_trigger_time():
    d = AttitudeDetector(ParamRegistry())
    t, first = _feed(d, 0.0, 2.0, R(59.5))  # below FD_FAIL_R = 60°: never
    assert first is None
    onset = t + DT  # the first tick beyond
    t, first = _feed(d, t, 1.0, R(61.0))
    assert first is not None and 0.3 <= first - onset <= 0.3 + DT + 1e-9  # FD_FAIL_R_TTRI
    assert "roll 61° > FD_FAIL_R 60° for 0.30 s" in d.detail(first)
    _t, first = _feed(d, t, 0.01, R(10.0))
    assert first is None and not d.roll  # clears at once


def test_brief_spike_does_not_trigger_and_restarts_the_count():
    d = AttitudeDetector(ParamRegistry())
    t = 1.0
    for _ in range(5):  # 0.25 s beyond, 0.05 s back: the count restarts every time
        t, first = _feed(d, t, 0.25, R(120.0))
        assert first is None
        t, first = _feed(d, t, 0.05, R(5.0))
        assert first is None
    # upside down (roll ±180° in ZYX) counts, negative angles too
    _t, first = _feed(d, t, 0.4, R(-179.0))
    assert first is not None


def test_each_axis_its_own_limit_and_time_and_zero_disables():
    reg = ParamRegistry()
    d = AttitudeDetector(reg)
    reg.set("FD_FAIL_P", 30)
    reg.set("FD_FAIL_P_TTRI", 1.0)
    t, first = _feed(d, 0.0, 0.9, 0.0, R(35.0))
    assert first is None  # pitch beyond 30° but not yet 1 s
    t, first = _feed(d, t, 0.2, 0.0, R(35.0))
    assert first is not None and d.pitch and not d.roll
    assert "pitch 35° > FD_FAIL_P 30°" in d.detail(first)
    reg.set("FD_FAIL_R", 0)  # roll not checked
    _t, first = _feed(d, t, 1.0, R(170.0), 0.0)
    assert first is None


def test_an_excursion_moving_from_roll_to_pitch_counts_as_one():
    # spinning in yaw, a tumbling vehicle trades roll for pitch every quarter turn: neither axis
    # stays beyond for 0.3 s, the two together do (ours; PX4's flags are per axis)
    d = AttitudeDetector(ParamRegistry())
    t, first = 0.0, None
    for k in range(6):
        phi, theta = (R(70.0), R(20.0)) if k % 2 == 0 else (R(30.0), R(-70.0))
        t, f = _feed(d, t, 0.08, phi, theta)
        first = first or f
    assert first is not None and 0.3 <= first <= 0.3 + DT + 1e-9
    assert d.either and not d.roll and not d.pitch
    assert "beyond FD_FAIL_R / FD_FAIL_P for 0.30 s" in d.detail(first)
    # the longer of the two trigger times
    reg = ParamRegistry()
    d = AttitudeDetector(reg)
    reg.set("FD_FAIL_P_TTRI", 0.5)
    t, first = 0.0, None
    for k in range(10):
        t, f = _feed(d, t, 0.08, *((R(70.0), 0.0) if k % 2 == 0 else (0.0, R(70.0))))
        first = first or f
    assert first is not None and 0.5 <= first <= 0.5 + DT + 1e-9


def test_not_checked_while_not_flying():
    d = AttitudeDetector(ParamRegistry())
    t, first = _feed(d, 0.0, 1.0, R(90.0), active=False)
    assert first is None and not d.active
    # the count starts when flying starts, not before
    t, first = _feed(d, t, 0.29, R(90.0))
    assert first is None
    _t, first = _feed(d, t, 0.02, R(90.0))
    assert first is not None


# --------------------------------------------------------------------- the row on the plant
def _airborne(c: Commander, hold: float = 4.0) -> IdealPlant:
    p = IdealPlant(c)
    c.params.set("COM_LKDOWN_TKO", 1.0)  # the window is tested on its own below
    assert c.arm().accepted and c.takeoff(2.0).accepted
    p.run_until(lambda: c.mode is FlightMode.HOLD, 20.0)
    p.run(hold)
    assert c.airborne
    return p


def _tilted(p: IdealPlant, seconds: float, phi: float, theta: float = 0.0) -> tuple[list, float | None]:
    """Step the commander with the plant held where it is but tilted; returns the events and
    the time of the first tick disarmed (None: still armed)."""
    c = p.c
    events = []
    t_off = None
    for _ in range(int(round(seconds / DT))):
        p.t += DT
        sp = c.update(p.t, meas(p.t, p.pos, p.vel, (phi, theta, 0.0)), True, HOVER)
        events += sp.events
        if not c.armed and t_off is None:
            t_off = p.t
    return events, t_off


def test_flipped_in_flight_terminates_within_the_trigger_time():
    c = make()
    p = _airborne(c)
    onset = p.t + DT
    ev, t_off = _tilted(p, 0.5, R(75.0))
    assert not c.armed and t_off is not None
    assert 0.3 <= t_off - onset <= 0.3 + DT + 1e-9  # disarmed on the tick the flag is set
    texts = [e.text for e in ev]
    onset = next(e for e in ev if e.text.startswith("Failsafe: attitude failure"))
    assert onset.severity == M.MAV_SEVERITY_CRITICAL and "roll 75° > FD_FAIL_R 60°" in onset.text
    crit = next(e for e in ev if e.text.startswith("Critical failure detected"))
    assert crit.severity == M.MAV_SEVERITY_CRITICAL and crit.text.endswith(": Terminate")
    assert "roll 75°" in crit.text
    assert "Flight termination: attitude failure" in texts
    assert c.status().system_status == M.MAV_STATE_FLIGHT_TERMINATION
    # on the ground, level: a termination is latched as on PX4, arming (even forced) is refused
    # until the autopilot restarts, and the state stays MAV_STATE_FLIGHT_TERMINATION
    p.pos = (p.pos[0], p.pos[1], 0.0)  # it fell (the ideal plant does not)
    p.run(0.1)
    assert c.status().system_status == M.MAV_STATE_FLIGHT_TERMINATION
    for force in (False, True):
        r = c.arm(force=force)
        assert not r.accepted and r.mav_result == M.MAV_RESULT_DENIED
        assert "flight terminated (attitude failure" in r.reason and "restart the autopilot" in r.reason
    assert any("restart the autopilot" in why for why in c.arming_refusals())
    p.run(0.1)
    assert not c.armed and c.status().system_status == M.MAV_STATE_FLIGHT_TERMINATION


def test_brief_spike_in_flight_keeps_flying():
    c = make()
    p = _airborne(c)
    ev, _ = _tilted(p, 0.25, R(100.0))
    assert c.armed and c.airborne
    assert not any("attitude" in e.text for e in ev)
    p.run(1.0)
    assert c.armed and c.mode is FlightMode.HOLD


@pytest.mark.parametrize("armed", [False, True])
def test_not_on_the_ground_or_disarmed(armed: bool):
    c = make()
    p = IdealPlant(c)
    if armed:
        assert c.arm().accepted  # armed, on the ground (idle), no take-off
    ev, _ = _tilted(p, 1.0, R(90.0), R(90.0))
    assert c.armed == armed
    assert not any("attitude" in e.text or "Critical" in e.text for e in ev)
    assert "attitude" not in c.status().failsafes


def test_termination_disabled_warns_in_flight():
    c = make()
    c.params.set("CBRK_FLIGHTTERM", FLIGHTTERM_DISABLED)
    p = _airborne(c)
    ev, _ = _tilted(p, 1.0, R(80.0))
    assert c.armed  # only a warning, as PX4 with its default circuit breaker
    assert any(e.text.startswith("Failsafe: attitude failure") for e in ev)
    assert not any(e.text.startswith("Critical failure detected") for e in ev)
    st = c.status()
    assert "attitude" in st.failsafes and st.system_status == M.MAV_STATE_EMERGENCY
    assert st.unhealthy_bits & BIT_ATTITUDE
    _tilted(p, 0.01, 0.0)
    assert "attitude" not in c.status().failsafes  # cleared at once


def test_termination_disabled_still_disarms_right_after_lift_off():
    c = make()
    c.params.set("CBRK_FLIGHTTERM", FLIGHTTERM_DISABLED)
    c.params.set("COM_LKDOWN_TKO", 3.0)
    p = IdealPlant(c)
    assert c.arm().accepted and c.takeoff(2.0).accepted
    p.run_until(lambda: c.airborne, 5.0)
    p.run(1.0)  # 1 s after lift-off, within COM_LKDOWN_TKO
    ev, _ = _tilted(p, 0.5, 0.0, R(-70.0))
    assert not c.armed
    assert any(e.text.startswith("Critical failure detected (pitch -70°") for e in ev)
