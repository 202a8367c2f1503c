"""The controllers' attitude path (`AttitudeTarget`, `Controller.update_attitude`): the inner
backstepping loop flown alone, closed loop on the simulator, with the rotational FTDO on it."""

from __future__ import annotations

import math
from importlib import resources

import pytest
import yaml

from autopilot.control import AirframeModel, Mixer, attitude_tick, control_tick, make_controller
from autopilot.control.types import AttitudeTarget, Reference
from vehicle_sim.simulator import Simulator


def _airframe() -> AirframeModel:
    text = resources.files("vehicle_sim").joinpath("data/glmav.yaml").read_text(encoding="utf-8")
    return AirframeModel.from_dict(yaml.safe_load(text))


def _fly(name: str, targets, hover_s: float = 1.0, scenario: dict | None = None):
    """Hover on the position path for `hover_s`, then fly `targets(t)` (an AttitudeTarget or
    None for the reference); returns [(t, euler, rates, pos)] at 500 Hz and the controller."""
    af = _airframe()
    sim = Simulator(scenario or {"seed": 1, "initial": {"pos": [0.0, 0.0, 5.0]}})
    ctl = make_controller(name, af)
    mixer = Mixer(af)
    m = sim.measurement
    ctl.reset(m.t, m)
    ref = Reference(pos=(0.0, 0.0, 5.0))
    out = []
    t_end = hover_s + 4.0
    while m.t < t_end:
        tgt = targets(m.t - hover_s) if m.t >= hover_s else None
        mix = (control_tick(ctl, mixer, m.t, m, ref) if tgt is None
               else attitude_tick(ctl, mixer, m.t, m, tgt))
        assert mix is not None, f"{name} held at t={m.t}"
        sim.step(mix.command)
        m = sim.step(mix.command)
        out.append((m.t - hover_s, m.euler, m.rates, m.pos))
    return out, ctl


@pytest.mark.parametrize("name", ["ftdo", "none", "eso", "adaptive", "pid"])
def test_attitude_target_is_tracked(name):
    af = _airframe()
    hover = af.mass * af.g
    roll, pitch, yaw = 0.25, -0.15, 0.6
    tz = hover / (math.cos(roll) * math.cos(pitch))
    tgt = AttitudeTarget.make(euler=(roll, pitch, yaw), thrust=tz)
    out, ctl = _fly(name, lambda t: tgt)
    late = [e for (t, e, _, _) in out if 2.0 <= t <= 4.0]
    err = max(max(abs(e[0] - roll), abs(e[1] - pitch), abs(e[2] - yaw)) for e in late)
    assert err < 0.01, f"{name}: attitude error {err:.4f} rad after 2 s"
    assert ctl.internals.thrust == pytest.approx(tz)


def test_ftdo_rejects_a_moment_on_the_inner_loop():
    """The paper's moment disturbance on: the FTDO keeps the attitude error small where the
    observer-less backstepping (case a) does not."""
    scen = {"seed": 1, "initial": {"pos": [0.0, 0.0, 5.0]},
            "disturbances": [{"type": "paper_moment", "onsets": [1.5, 1.5, 1.5]}]}
    af = _airframe()
    tgt = AttitudeTarget.make(euler=(0.1, 0.0, 0.0), thrust=af.mass * af.g / math.cos(0.1))
    errs = {}
    for name in ("ftdo", "none"):
        out, ctl = _fly(name, lambda t: tgt, scenario=scen)
        late = [e for (t, e, _, _) in out if 2.5 <= t <= 4.0]
        errs[name] = max(max(abs(e[0] - 0.1), abs(e[1]), abs(e[2])) for e in late)
        if name == "ftdo":
            assert max(abs(c) for c in ctl.internals.theta2) > 0.1  # ϑ2 estimates the moment
    assert errs["ftdo"] < 0.01 and errs["none"] > 2.0 * errs["ftdo"], errs


@pytest.mark.parametrize("name", ["ftdo", "pid"])
def test_body_rates_alone_are_integrated(name):
    af = _airframe()
    r = 0.5  # [rad/s] yaw rate, level
    tgt = AttitudeTarget.make(rates=(0.0, 0.0, r), thrust=af.mass * af.g)
    out, _ = _fly(name, lambda t: tgt)
    # the yaw axis is the slow one (K3, K4 z): on the integrated ψd = r t after ~3 s
    late = [(t, e, w) for (t, e, w, _) in out if 3.5 <= t <= 4.0]
    assert max(abs(w[2] - r) for _, _, w in late) < 0.02
    assert max(abs(e[2] - r * t) for t, e, _ in late) < 0.05
    assert max(abs(e[0]) + abs(e[1]) for _, e, _ in late) < 0.01


@pytest.mark.parametrize("name", ["ftdo", "pid"])
def test_entering_the_attitude_path_is_continuous(name):
    """A target equal to the hover just flown: nothing moves (no jump of ηd at the switch)."""
    af = _airframe()
    tgt = AttitudeTarget.make(euler=(0.0, 0.0, 0.0), thrust=af.mass * af.g)
    out, _ = _fly(name, lambda t: tgt)
    assert max(abs(e[0]) + abs(e[1]) + abs(e[2]) for (t, e, _, _) in out if t >= 0.0) < 2e-3


@pytest.mark.parametrize("kw", [dict(), dict(euler=(math.nan, 0, 0)), dict(rates=(0, math.inf, 0)),
                                dict(euler=(0, 0, 0), thrust=-1.0),
                                dict(euler=(0, 0, 0), thrust=math.nan)])
def test_make_refuses_bad_targets(kw):
    with pytest.raises(ValueError):
        AttitudeTarget.make(**kw)


def test_non_finite_target_holds():
    af = _airframe()
    ctl = make_controller("ftdo", af)
    sim = Simulator({"seed": 1})
    m = sim.measurement
    ctl.reset(m.t, m)
    assert ctl.update_attitude(m.t, m, AttitudeTarget((math.nan, 0.0, 0.0))) is None


@pytest.mark.parametrize("name", ["ftdo", "pid"])
def test_back_to_the_position_path_without_a_kick(name):
    """Attitude target for 1 s (a 0.1 rad roll), then the position reference where the vehicle is
    (what the commander hands over): the attitude levels out, the torque steps no more than the
    command filter's step response."""
    af = _airframe()
    sim = Simulator({"seed": 1, "initial": {"pos": [0.0, 0.0, 5.0]}})
    ctl = make_controller(name, af)
    mixer = Mixer(af)
    m = sim.measurement
    ctl.reset(m.t, m)
    tgt = AttitudeTarget.make(euler=(0.1, 0.0, 0.0), thrust=af.mass * af.g / math.cos(0.1))
    ref = None
    torques, rolls = [], []
    while m.t < 5.0:
        if m.t < 1.0:
            mix = attitude_tick(ctl, mixer, m.t, m, tgt)
        else:
            if ref is None:  # the measured state, as OffboardMode's reference
                ref = Reference(pos=m.pos, vel=m.vel, yaw=m.euler[2])
            mix = control_tick(ctl, mixer, m.t, m, ref)
        assert mix is not None
        torques.append(mix.tau_phi)
        rolls.append(m.euler[0])
        sim.step(mix.command)
        m = sim.step(mix.command)
    k = 500  # the switch (500 Hz)
    # the switch is a step of the command filter's input (the target's φd → eq. (34)'s): its η̈d
    # steps by ωn² Δφd, a torque step of Jx ωn² Δφd = 1.383e-3 · 100 · 0.1 ≈ 0.014 N·m, and no
    # more (an offset hiding it, as a gain change's, was tried: it rolled the vehicle to 0.84 rad)
    jump = max(abs(torques[i + 1] - torques[i]) for i in range(k - 5, k + 5))
    assert jump < 0.02, jump
    assert max(abs(r) for r in rolls[k:]) < 0.15 and abs(rolls[-1]) < 0.02
