"""The per-tick shortcuts of the commander and the controller change nothing a flight shows.

The commander's status is pulled by the services when they ask (and must say what they report);
the commander checks the measurement's finiteness once per tick and skips inactive failsafe
rows; the controller inlines sig^σ in the FTDO and rewrites the saturation flags only when the mixer's mask changes. Each is
checked here against the plain computation it replaces, bit for bit (repr of the floats).
"""

from __future__ import annotations

import math
import random
from importlib import resources

import yaml
from support.flight import Flight

from autopilot.app import DEFAULT_HOME, build_autopilot
from autopilot.commander import FlightMode
from autopilot.commander.common import finite3 as _finite3
from autopilot.commander.common import meas_finite as _meas_finite
from autopilot.commander.modes import custom_mode
from autopilot.control import AirframeModel, Mixer, control_tick, make_controller
from autopilot.control.observers import FTDO, sig
from autopilot.control.types import Measurement, Reference
from autopilot.loop import ROW_COLUMNS, WALL_COLUMNS
from autopilot.mavlink.adapter import CoreSnapshotSource
from sitl_tools.inprocess import run_inprocess


def _airframe() -> AirframeModel:
    text = resources.files("vehicle_sim").joinpath("data/glmav.yaml").read_text(encoding="utf-8")
    return AirframeModel.from_dict(yaml.safe_load(text))


def test_status_pulled_at_any_tick_is_what_the_services_report_through_failsafe_episodes():
    """The status is built when asked: at every tick the services' snapshot says what
    `Commander.status()` says, and every tick's events reach the services exactly once."""
    f = Flight()
    c = f.cmdr
    c.params.set("COM_DL_LOSS_T", 2.0)
    c.params.set("NAV_DLL_ACT", 3)  # Return (the default, as PX4, is 0: disabled)
    src = CoreSnapshotSource(f.ap, c, DEFAULT_HOME)
    stats = {"ticks": 0, "distinct": set(), "events": [], "served": []}
    hb = {"on": True}

    def each(fl: Flight) -> None:
        if hb["on"]:
            c.gcs_heartbeat()
        sp = fl.ap.setpoint
        stats["events"] += sp.events
        snap = src()
        stats["served"] += snap.events
        st = c.status()
        assert st.mode is sp.mode and st.armed is sp.armed
        got = (snap.armed, snap.custom_mode, snap.landed_state, snap.failsafe, snap.system_status,
               snap.unhealthy_bits, snap.mission_total, snap.mission_seq)
        want = (st.armed, custom_mode(st.mode), st.landed_state.value, bool(st.failsafes),
                st.system_status, st.unhealthy_bits, st.mission_count, st.mission_current)
        assert got == want, f"t={fl.t}: {got} != {want}"
        assert repr(st) == repr(c.status()), "asking twice changes nothing"
        stats["ticks"] += 1
        stats["distinct"].add((st.mode, st.landed_state, st.failsafes, st.blind_descent))

    f.run(0.2, each)
    assert c.arm().accepted and c.takeoff(2.5).accepted
    while c.mode is not FlightMode.HOLD:
        f.run(0.1, each)
    f.run(1.0, each)
    c.set_home_local(c.home)  # an equal home, a new tuple
    c.params.set("COM_DL_LOSS_T", 1.0)  # a per-tick parameter changed in flight
    f.sim.inject_failure({"type": "meas_dropout", "duration": 0.6})  # blind descent, recovered
    f.run(3.0, each)
    hb["on"] = False  # GCS loss → Return (or the landing already in effect stays)
    f.run(3.0, each)
    while c.armed and f.t < 60.0:
        f.run(0.2, each)
    assert not c.armed
    assert "Measurement back: blind descent ends, landing" in f.events
    assert any(e.startswith("Failsafe: GCS link lost") for e in f.events)
    assert len(stats["distinct"]) >= 6
    # the first snapshot starts the hand-over; from then on every tick's event is served once
    ev, served = stats["events"], stats["served"]
    assert len(served) > 10 and served == ev[len(ev) - len(served):]


def _rows() -> list[tuple]:
    parts = build_autopilot(None, "ftdo", None, 500.0, "t=0 arm; t=0.2 takeoff 1.5; t=5 land",
                            speed=0.0, home=DEFAULT_HOME)
    res = run_inprocess(8.0, scenario={"disturbances": [{"type": "paper_force"},
                                                        {"type": "paper_moment"}]},
                        parts=parts)
    keep = [i for i, n in enumerate(ROW_COLUMNS) if n not in WALL_COLUMNS]
    return [tuple(r[i] for i in keep) for r in res.rows]


def test_flight_rows_repeat_bit_for_bit_and_log_the_modes():
    a, b = _rows(), _rows()
    assert len(a) == len(b) > 3000
    assert repr(a) == repr(b)
    i = [n for n in ROW_COLUMNS if n not in WALL_COLUMNS].index("mode")
    assert {r[i] for r in a} >= {"HOLD", "TAKEOFF", "LAND"}  # modes read from the setpoints


def test_one_finite_check_equals_four():
    big = 1e308  # finite values whose sum overflows: the exact fallback must answer
    vals = [0.0, -0.0, 1.5, -2.0, big, -big, math.inf, -math.inf, math.nan]
    rng = random.Random(7)
    for _ in range(4000):
        v = [rng.choice(vals) for _ in range(12)]
        m = Measurement(0.0, tuple(v[0:3]), tuple(v[3:6]), tuple(v[6:9]), tuple(v[9:12]))
        want = _finite3(m.pos) and _finite3(m.vel) and _finite3(m.euler) and _finite3(m.rates)
        assert _meas_finite(m) == want, v


def test_ftdo_with_sig_inlined_equals_the_equations_with_sig():
    rng = random.Random(3)
    specials = [0.0, -0.0, 1e-300, -1e-300, 3.0, -3.0, math.nan]
    for sigma1 in (0.5, 0.7, 1.0):
        la, lb = (1.3, 2.1, 0.7), (4.0, 0.9, 2.5)
        o = FTDO(la, lb, sigma1)
        o.reset((0.1, -0.2, 0.3))
        for k in range(300):
            x = tuple(rng.choice(specials) if k % 7 == 0 else rng.uniform(-2, 2) for _ in range(3))
            xh, I = o.xh, o.I
            e = tuple(x[i] - xh[i] for i in range(3))
            want_th = tuple(la[i] * sig(e[i], sigma1) + lb[i] * I[i] for i in range(3))
            th = o.estimate(x)
            assert repr(th) == repr(want_th)
            f = (rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1))
            frz = (k % 5 == 0, False, k % 3 == 0)
            s2 = 2.0 * sigma1 - 1.0
            want_I = tuple(I[i] if frz[i] else I[i] + 0.002 * sig(e[i], s2) for i in range(3))
            o.integrate(0.002, f, (0.0, 0.0, 0.0), frz)
            assert repr(o.I) == repr(want_I)
            if any(v != v for v in o.I + o.xh):  # a NaN sample poisons the state: start again
                o.reset((0.1, -0.2, 0.3))


def test_saturation_flags_follow_the_mask_every_tick():
    ctl = make_controller("ftdo", _airframe())
    mixer = Mixer(ctl.airframe)
    m = Measurement(0.0, (0.0, 0.0, 1.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    ctl.reset(0.0, m)
    rng = random.Random(5)
    seen = set()
    for k in range(1, 1500):
        if k % 400 == 0:
            ctl.reset(k * 0.002, m)  # new internals object: flags must be filled again
        far = k % 50 < 10  # jumps of the reference saturate the mixer for a while
        ref = Reference(pos=(rng.uniform(-30, 30), rng.uniform(-30, 30), rng.uniform(-30, 30))
                        if far else (0.0, 0.0, 1.0), yaw=rng.uniform(-3, 3) if far else 0.0)
        control_tick(ctl, mixer, k * 0.002, m, ref)
        it = ctl.internals
        want = mixer.mix(it.thrust, it.torque).saturation  # flags_from_mask of this tick
        assert it.saturation == want, k
        seen.add(want.any())
    assert seen == {True, False}
