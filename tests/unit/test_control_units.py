"""Unit tests of the control core that need no simulator (docs/controller.md, issue 3)."""

from __future__ import annotations

import ast
import logging
import math
import random
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from autopilot.control import (
    CONTROLLER_NAMES,
    AirframeModel,
    ConfigError,
    Mixer,
    control_tick,
    make_controller,
)
from autopilot.control.attitude_map import thrust_and_attitude
from autopilot.control.ftdo import FTDO_GAINS
from autopilot.control.gains import load_gains
from autopilot.control.kinematics import body_rates, euler_rates, minv_coriolis, thrust_axis
from autopilot.control.observers import FTDO
from autopilot.control.types import Measurement, Reference

ROOT = Path(__file__).resolve().parents[2]
GLMAV = ROOT / "vehicle_sim" / "data" / "glmav.yaml"


@pytest.fixture(scope="module")
def airframe() -> AirframeModel:
    return AirframeModel.from_dict(yaml.safe_load(GLMAV.read_text()), str(GLMAV))


def table2() -> dict:
    return load_gains("ftdo", FTDO_GAINS)


# --------------------------------------------------------------------------- FTDO alone
def run_scalar_ftdo(sigma1: float, dt: float, t_end: float, d_of_t, lam_a: float, lam_b: float):
    """Plant ẋ = u + d (u = −x + sin t, known), FTDO axis 0; returns (t, ϑ, d, x̃) samples."""
    obs = FTDO((lam_a,) * 3, (lam_b,) * 3, sigma1)
    x = 0.0
    obs.reset((x, 0.0, 0.0))
    out = []
    n = int(round(t_end / dt))
    for k in range(n):
        t = k * dt
        u = -x + math.sin(t)
        th = obs.estimate((x, 0.0, 0.0))[0]
        d = d_of_t(t)
        out.append((t, th, d, x - obs.xh[0]))
        obs.integrate(dt, (u, 0.0, 0.0), (0.0, 0.0, 0.0))
        # exact plant step for the held u + d (linear in x): ẋ = −x + sin(t) + d, ZOH in sin
        c = u + x + d  # the constant part over the step
        x = c + (x - c) * math.exp(-dt) if False else x + dt * (u + d)
    return out


def super_twisting_time_bound(lam0: float, lam1: float, z2_0: float) -> float:
    """T ≤ 2√V(0)/γ for σ1 = ½ (Moreno–Osorio; P1, Q1 of docs/controller.md#the-two-ftdos with
    σ1 = ½, z1(0) = 0)."""
    s1 = 0.5
    P = (1.0 / (2.0 * s1)) * np.array([[2.0 * lam1 + s1 * lam0**2, -s1 * lam0], [-s1 * lam0, 2.0 * s1]])
    Q = lam0 * np.array([[lam1 + s1 * lam0**2, -s1 * lam0], [-s1 * lam0, s1]])
    pe = np.linalg.eigvalsh(P)
    qe = np.linalg.eigvalsh(Q)
    gamma = qe.min() * math.sqrt(pe.min()) / pe.max()
    zeta0 = np.array([0.0, z2_0])
    V0 = float(zeta0 @ P @ zeta0)
    return 2.0 * math.sqrt(V0) / gamma


def test_ftdo_half_is_exact_in_finite_time():
    """σ1 = ½ (super-twisting): after the Lyapunov bound T the error is at the discretisation
    floor, and that floor shrinks ∝ dt (→ exact in continuous time), unlike an asymptotic one."""
    g = table2()
    lam0, lam1 = g["lambda0"][0], g["lambda1"][0]
    onset, step = 1.0, 1.0
    T = super_twisting_time_bound(lam0, lam1, step)
    assert 1.0 < T < 60.0

    def d_of_t(t):
        return step if t >= onset else 0.0

    floors = []
    for dt in (1e-3, 1e-4):
        out = run_scalar_ftdo(0.5, dt, onset + T + 2.0, d_of_t, lam0, lam1)
        after = [abs(th - d) for t, th, d, _ in out if t >= onset + T]
        floors.append(max(after))
        before_bound = [abs(th - d) for t, th, d, _ in out if onset <= t < onset + 0.1]
        assert max(before_bound) > 0.5 * step  # the step was really there
    # error after T is O(dt): at most a few λ1·dt (the sign-integral increment per step)
    assert floors[0] <= 10.0 * lam1 * 1e-3
    assert floors[1] <= 10.0 * lam1 * 1e-4
    assert floors[0] / floors[1] > 5.0  # ∝ dt: the continuous-time limit is exact


def test_ftdo_06_enters_and_stays_in_neighbourhood():
    """σ1 = 0.6 with a ramp d = 1 + ρt: x̃ settles at (ρ/λ1)^{1/σ2} (İ = ρ/λ1), ϑ stays near d."""
    g = table2()
    lam0, lam1, s1 = g["lambda0"][0], g["lambda1"][0], g["sigma1"]
    s2 = 2.0 * s1 - 1.0
    rho = 0.05

    def d_of_t(t):
        return 1.0 + rho * t if t >= 1.0 else 0.0

    out = run_scalar_ftdo(s1, 1e-3, 60.0, d_of_t, lam0, lam1)
    eps = 0.02  # neighbourhood: 2 % of the step
    err = [(t, abs(th - d)) for t, th, d, _ in out if t >= 1.0]
    t_in = next(t for t, e in err if e <= eps)
    assert t_in < 30.0
    assert all(e <= eps for t, e in err if t >= t_in + 5.0)  # enters and stays
    xt_end = out[-1][3]
    predicted = (rho / lam1) ** (1.0 / s2)
    assert xt_end == pytest.approx(predicted, rel=0.05)


def test_ftdo_freeze_stops_integral():
    obs = FTDO((1.0,) * 3, (0.6,) * 3, 0.6)
    obs.reset((0.0, 0.0, 0.0))
    for _ in range(100):
        obs.estimate((1.0, 1.0, 1.0))
        obs.integrate(0.002, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (True, False, True))
    assert obs.I[0] == 0.0 and obs.I[2] == 0.0 and obs.I[1] > 0.0


def tick(c, t, m, r):
    """One control tick through the mixer, as the loop runs it: the actuator command (or None)."""
    mix = control_tick(c, Mixer(c.airframe, c.mixer_settings.exact,
                                c.mixer_settings.combined_tilt), t, m, r)
    return None if mix is None else mix.command


# --------------------------------------------------------------------------- mixer
def test_hover_command_every_controller(airframe):
    """Spec §10.2: at hover Ω1 ≈ 225.8, Ω2 ≈ 238.3 rad/s, δ = 0, Γa = 0, Tz = m g."""
    m = Measurement(0.0, (1.0, -2.0, 3.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.3), (0.0, 0.0, 0.0))
    r = Reference(pos=(1.0, -2.0, 3.0), yaw=0.3)
    for name in CONTROLLER_NAMES:
        c = make_controller(name, airframe)
        c.reset(0.0, m)
        for k in range(5):
            cmd = tick(c, 0.002 * k, m, r)
        assert cmd.omega1 == pytest.approx(225.8, abs=0.05), name
        assert cmd.omega2 == pytest.approx(238.3, abs=0.05), name
        assert cmd.delta_cx == pytest.approx(0.0, abs=1e-12)
        assert cmd.delta_cy == pytest.approx(0.0, abs=1e-12)
        assert c.internals.thrust == pytest.approx(airframe.weight, rel=1e-12)
        assert max(abs(x) for x in c.internals.torque) < 1e-12
        assert not c.internals.saturation.any()


@pytest.mark.parametrize("exact", [False, True])
def test_inverse_map_round_trips(airframe, exact):
    """Mixer then exact eqs. (2)–(3) returns (Tz, Γa): exactly with the asin form, to the
    small-angle error (O(δ²) relative) with Remark 1."""
    mix = Mixer(airframe, exact=exact)
    rng = random.Random(3)
    w = airframe.weight
    for _ in range(200):
        tz = w * rng.uniform(0.7, 1.4)
        tq = (rng.uniform(-0.02, 0.02), rng.uniform(-0.02, 0.02), rng.uniform(-0.03, 0.03))
        out = mix.mix(tz, tq)
        assert not out.saturation.any()
        tz2, tq2 = mix.forward(out.command)
        assert tz2 == pytest.approx(out.thrust_achieved, rel=1e-12)
        assert tq2 == pytest.approx(out.torque_achieved, rel=1e-9, abs=1e-15)
        dmax = max(abs(out.command.delta_cx), abs(out.command.delta_cy))
        c = out.command
        # Remark 1 ignores cos δcx cos δcy: the lower rotor loses κβ Ω2² (δcx² + δcy²)/2
        lost = airframe.kappa_beta * c.omega2**2 * (c.delta_cx**2 + c.delta_cy**2) / 2
        tol_t = 1e-9 * tz if exact else 1.01 * lost
        assert abs(tz2 - tz) <= tol_t
        for a, b in zip(tq, tq2, strict=True):
            # sin δ vs δ (δ²/6) and the cos δcx factor of τθ (δ²/2): relative ≤ ⅔ δ²
            tol_q = 1e-9 * abs(a) if exact else 0.7 * dmax**2 * abs(a)
            assert abs(a - b) <= tol_q + 1e-15


def test_remark1_corrected_sign(airframe):
    """With δ = 0 the Remark 1 inverse (corrected Ω1² = (γ2Tz + κβτψ)/D) inverts (2)–(3) exactly;
    a positive τψ raises Ω1 and lowers Ω2."""
    mix = Mixer(airframe)
    tz, tpsi = 4.0, 0.01
    out = mix.mix(tz, (0.0, 0.0, tpsi))
    assert out.thrust_achieved == pytest.approx(tz, rel=1e-12)
    assert out.torque_achieved[2] == pytest.approx(tpsi, rel=1e-10)
    hover = mix.mix(tz, (0.0, 0.0, 0.0)).command
    assert out.command.omega1 > hover.omega1 and out.command.omega2 < hover.omega2


def test_mixer_saturation_flags_and_achieved(airframe):
    mix = Mixer(airframe)
    a = airframe
    out = mix.mix(100.0, (0.0, 0.0, 0.0))
    assert out.saturation.thrust_upper and not out.saturation.thrust_lower
    assert out.command.omega1 == pytest.approx(a.omega_max) and out.command.omega2 == pytest.approx(a.omega_max)
    assert out.thrust_achieved < 100.0
    out = mix.mix(a.weight, (0.3, -0.3, 0.0))  # the physical moment: needs sin δ > 1
    assert out.saturation.roll and out.saturation.pitch
    assert abs(out.command.delta_cx) == pytest.approx(a.delta_max)
    assert abs(out.command.delta_cy) == pytest.approx(a.delta_max)
    assert abs(out.torque_achieved[0]) < 0.3 and abs(out.torque_achieved[1]) < 0.3
    tz2, tq2 = mix.forward(out.command)
    assert tz2 == pytest.approx(out.thrust_achieved) and tq2 == pytest.approx(out.torque_achieved)
    out = mix.mix(a.weight, (0.0, 0.0, 0.5))
    assert out.saturation.yaw
    assert a.omega_min - 1e-9 <= out.command.omega1 <= a.omega_max + 1e-9
    assert a.omega_min - 1e-9 <= out.command.omega2 <= a.omega_max + 1e-9
    assert out.torque_achieved[2] < 0.5
    comb = Mixer(airframe, combined_tilt=True).mix(a.weight, (0.3, -0.3, 0.0))
    assert math.hypot(comb.command.delta_cx, comb.command.delta_cy) == pytest.approx(a.delta_max)


# --------------------------------------------------------------------------- eq. (34), kinematics
def test_eq34_reproduces_mu_plus_g(airframe):
    rng = random.Random(7)
    m, g = airframe.mass, airframe.g
    for _ in range(500):
        mu = (rng.uniform(-4, 4), rng.uniform(-4, 4), rng.uniform(-6, 6))
        psi_d = rng.uniform(-math.pi, math.pi)
        tz, phid, thd, limited = thrust_and_attitude(*mu, psi_d, m, g, tilt_max=0.0)
        assert not limited
        b = thrust_axis((phid, thd, psi_d))
        for i, target in enumerate((mu[0], mu[1], mu[2] + g)):
            assert tz / m * b[i] == pytest.approx(target, abs=1e-12)


def test_tilt_guard_limits_and_keeps_vertical(airframe):
    m, g = airframe.mass, airframe.g
    tz, phid, thd, limited = thrust_and_attitude(30.0, -30.0, 0.0, 0.0, m, g, tilt_max=0.5)
    assert limited and abs(phid) <= 0.5 and abs(thd) <= 0.5
    assert tz * math.cos(phid) * math.cos(thd) == pytest.approx(m * g)
    tz, _, _, limited = thrust_and_attitude(0.0, 0.0, -50.0, 0.0, m, g, min_vert_acc=0.5)
    assert limited and tz == pytest.approx(m * 0.5)


def test_coriolis_matches_euler_equations(airframe):
    """Spec §10.1: M ẇ = Γ − C w agrees with J Ω̇ + Ω × JΩ = Γ (finite difference of Ω = Ψ w)."""
    J = airframe.J
    rng = random.Random(11)
    for _ in range(50):
        eta = (rng.uniform(-0.6, 0.6), rng.uniform(-0.6, 0.6), rng.uniform(-3, 3))
        w = (rng.uniform(-2, 2), rng.uniform(-2, 2), rng.uniform(-2, 2))
        gam = (rng.uniform(-0.01, 0.01), rng.uniform(-0.01, 0.01), rng.uniform(-0.01, 0.01))
        om = body_rates(eta, w)
        # ẇ from the Euler-rate model: ẇ = M^{-1}Γ − M^{-1}Cw = Ψ^{-1}J^{-1}Γ − M^{-1}Cw
        u = euler_rates(eta, (gam[0] / J[0], gam[1] / J[1], gam[2] / J[2]))
        mcw = minv_coriolis(eta, w, J)
        wdot = tuple(u[i] - mcw[i] for i in range(3))
        h = 1e-6
        eta2 = tuple(eta[i] + h * w[i] for i in range(3))
        w2 = tuple(w[i] + h * wdot[i] for i in range(3))
        om2 = body_rates(eta2, w2)
        omdot = [(om2[i] - om[i]) / h for i in range(3)]
        jom = (J[0] * om[0], J[1] * om[1], J[2] * om[2])
        cross = (om[1] * jom[2] - om[2] * jom[1], om[2] * jom[0] - om[0] * jom[2],
                 om[0] * jom[1] - om[1] * jom[0])
        for i in range(3):
            assert J[i] * omdot[i] + cross[i] == pytest.approx(gam[i], abs=1e-7)


# --------------------------------------------------------------------------- error dynamics §2.10
def _plant_deriv(s, tz, gam, m, g, J):
    x, y, z, vx, vy, vz, phi, th, psi, p, q, r = s
    b = thrust_axis((phi, th, psi))
    w = euler_rates((phi, th, psi), (p, q, r))
    jx, jy, jz = J
    return (vx, vy, vz, tz / m * b[0], tz / m * b[1], tz / m * b[2] - g, w[0], w[1], w[2],
            (gam[0] - (jz - jy) * q * r) / jx, (gam[1] - (jx - jz) * r * p) / jy,
            (gam[2] - (jy - jx) * p * q) / jz)


def _rk4(s, h, tz, gam, m, g, J):
    k1 = _plant_deriv(s, tz, gam, m, g, J)
    k2 = _plant_deriv([a + 0.5 * h * b for a, b in zip(s, k1, strict=True)], tz, gam, m, g, J)
    k3 = _plant_deriv([a + 0.5 * h * b for a, b in zip(s, k2, strict=True)], tz, gam, m, g, J)
    k4 = _plant_deriv([a + h * b for a, b in zip(s, k3, strict=True)], tz, gam, m, g, J)
    return [a + h / 6.0 * (b + 2 * c + 2 * d + e) for a, b, c, d, e in zip(s, k1, k2, k3, k4, strict=True)]


def test_error_dynamics_match_section_2_10(airframe):
    """Exact model (J_true = J), no disturbance, observers off (`none`), Tz and Γa applied as
    commanded: the finite differences of δ1…δ4 follow the error dynamics of docs/controller.md#one-control-tick with δε from the states."""
    m, g, J = airframe.mass, airframe.g, airframe.J
    h = 2e-4
    c = make_controller("none", airframe, {"dt_nominal": h})
    K = {k: c.gains[k] for k in ("K1", "K2", "K3", "K4")}
    s = [0.0, 0.0, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.3, 0.0, 0.0, 0.0]
    ref = Reference(pos=(1.0, 1.0, 1.0), yaw=0.0)

    def meas(t, s):
        return Measurement(t, tuple(s[0:3]), tuple(s[3:6]), tuple(s[6:9]), tuple(s[9:12]))

    c.reset(0.0, meas(0.0, s))
    prev = None
    worst = [0.0] * 4
    scale = [0.0] * 4
    n = int(3.0 / h)
    for k in range(n):
        t = k * h
        tick(c, t, meas(t, s), ref)
        it = c.internals
        d = (it.delta1, it.delta2, it.delta3, it.delta4)
        rhs = None
        if prev is not None:
            pd, prhs = prev
            for j in range(4):
                for i in range(3):
                    fd = (d[j][i] - pd[j][i]) / h
                    worst[j] = max(worst[j], abs(fd - prhs[j][i]))
                    scale[j] = max(scale[j], abs(prhs[j][i]))
        # predicted derivatives at this tick (docs/controller.md#one-control-tick, "Error dynamics"). Sign: from δ̇2 = (Tz/m)R_η e3 − g e3 − Ψ1
        # and μξ = Ψ1 − δ1 − K2δ2, δ̇2 = −δ1 − K2δ2 + δε with δε = (Tz/m) R_η e3 − g e3 − μξ
        # = (Tz/m)(R_η − R_ηd) e3 (the spec prints the opposite sign; its register #15)
        b = thrust_axis(tuple(s[6:9]))
        de = tuple(it.thrust / m * b[i] - (g if i == 2 else 0.0) - it.mu[i] for i in range(3))
        K1, K2, K3, K4 = K["K1"], K["K2"], K["K3"], K["K4"]
        rhs = (tuple(-K1[i] * d[0][i] + d[1][i] for i in range(3)),
               tuple(-d[0][i] - K2[i] * d[1][i] + de[i] for i in range(3)),
               tuple(-K3[i] * d[2][i] + d[3][i] for i in range(3)),
               tuple(-d[2][i] - K4[i] * d[3][i] for i in range(3)))
        prev = (d, rhs)
        s = _rk4(s, h, it.thrust, it.torque, m, g, J)
    for j in range(4):
        assert scale[j] > 0.05, j  # the terms are not trivially zero
        assert worst[j] <= 0.01 * scale[j], (j, worst[j], scale[j])  # O(h) mismatch only
    # and the loop converges (no observer needed without disturbance)
    assert max(abs(x) for x in c.internals.delta1) < 0.2


# --------------------------------------------------------------------------- robustness of the API
def test_nonfinite_input_holds_last_command(airframe, caplog):
    c = make_controller("ftdo", airframe)
    m = Measurement(0.0, (0.0, 0.0, 0.5), (0.0, 0.0, 0.0), (0.0, 0.0, 0.3), (0.0, 0.0, 0.0))
    r = Reference(pos=(1.0, 1.0, 1.0))
    c.reset(0.0, m)
    for k in range(10):
        good = tick(c, 0.002 * k, m, r)
    state = (c.obs_t.xh, c.obs_t.I, c.obs_r.xh, c.obs_r.I)
    bad_m = Measurement(0.02, (math.nan, 0.0, 0.5), (0.0, 0.0, 0.0), (0.0, 0.0, 0.3), (0.0, 0.0, 0.0))
    bad_r = Reference(pos=(1.0, math.inf, 1.0))
    with caplog.at_level(logging.WARNING, logger="autopilot.control.base"):
        c1 = c.update(0.020, bad_m, r)
        c2 = c.update(0.022, m, bad_r)
        c3 = c.update(0.024, bad_m, r)
    assert (c1, c2, c3) == (None, None, None)  # no wrench: the loop holds its last command
    assert good is not None
    assert c.internals.held_last_command
    assert sum("holding the last safe command" in rec.message for rec in caplog.records) == 1
    assert (c.obs_t.xh, c.obs_t.I, c.obs_r.xh, c.obs_r.I) == state  # no state polluted
    ok = tick(c, 0.026, m, r)
    assert not c.internals.held_last_command
    assert all(math.isfinite(v) for v in (ok.omega1, ok.omega2, ok.delta_cx, ok.delta_cy))


def test_set_gains_is_bumpless(airframe):
    m = Measurement(0.0, (0.2, -0.1, 0.8), (0.1, 0.0, -0.1), (0.02, -0.01, 0.3), (0.0, 0.1, 0.0))
    r = Reference(pos=(1.0, 1.0, 1.0))
    change = {"K1": [2.0, 2.0, 2.0], "K4": [3.0, 3.0, 3.0], "lambda1": [1.2, 1.2, 1.2]}
    jumps = {}
    for bumpless in (False, True):
        c = make_controller("ftdo", airframe)
        c.reset(0.0, m)
        for k in range(200):
            tick(c, 0.002 * k, m, r)
        before = (c.internals.thrust, *c.internals.torque)
        th_before = c.obs_t.theta
        c.set_gains(change, bumpless=bumpless)
        tick(c, 0.4, m, r)
        after = (c.internals.thrust, *c.internals.torque)
        jumps[bumpless] = max(abs(a - b) / (1.0 if i == 0 else 0.01)
                              for i, (a, b) in enumerate(zip(before, after, strict=True)))
        assert c.gains["K1"] == (2.0, 2.0, 2.0)
        # ϑ continuous across the λ1 change (I rescaled)
        assert max(abs(a - b) for a, b in zip(th_before, c.obs_t.theta, strict=True)) < 0.01
    assert jumps[False] > 0.05  # the new gains really change the law
    assert jumps[True] < 0.05 * jumps[False]


def test_frozen_integral_of_saturated_axis(airframe):
    """A roll error that saturates the swashplate: I2 of roll must not wind up; yaw (free) does."""
    c = make_controller("ftdo", airframe)
    m = Measurement(0.0, (0.0, 0.0, 1.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    r = Reference(pos=(0.0, 0.0, 1.0), yaw=0.05)
    c.reset(0.0, m)
    for k in range(1, 100):
        # the vehicle keeps rolling away (as under a moment beyond authority)
        mk = Measurement(0.002 * k, m.pos, m.vel, (0.05 + 0.04 * k, 0.0, 0.0), (20.0, 0.0, 0.0))
        tick(c, 0.002 * k, mk, r)
        assert c.internals.saturation.roll
        assert c.obs_r.I[0] == 0.0
    assert abs(c.obs_r.I[2]) > 0.0


def test_config_errors_name_key_and_range(airframe, tmp_path):
    d = yaml.safe_load(GLMAV.read_text())
    d["actuators"]["delta_max"] = 2.0
    with pytest.raises(ConfigError, match=r"glmav.yaml.*actuators\.delta_max.*\(0, 1\.5708\]"):
        AirframeModel.from_dict(d, "glmav.yaml")
    d = yaml.safe_load(GLMAV.read_text())
    del d["rotor"]["kappa_beta"]
    with pytest.raises(ConfigError, match=r"rotor\.kappa_beta"):
        AirframeModel.from_dict(d)
    with pytest.raises(ConfigError, match=r"<gains dict>.*'sigma1' = 0\.3.*\[0\.5, 1\]"):
        make_controller("ftdo", airframe, {"sigma1": 0.3})
    with pytest.raises(ConfigError, match=r"unknown gain key.*'K5'"):
        make_controller("ftdo", airframe, {"K5": 1.0})
    p = tmp_path / "g.yaml"
    p.write_text("K1: [1, -1, 1]\n")
    with pytest.raises(ConfigError, match=r"g\.yaml: 'K1\[1\]' = -1"):
        make_controller("ftdo", airframe, str(p))
    with pytest.raises(ValueError, match="unknown controller"):
        make_controller("lqr", airframe)
    good = make_controller("ftdo", airframe, {"K1": 2.0})  # scalar → every axis
    assert good.gains["K1"] == (2.0, 2.0, 2.0)


def test_control_core_never_imports_vehicle_sim():
    for f in (ROOT / "autopilot" / "control").glob("*.py"):
        tree = ast.parse(f.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                names = [node.module or ""]
            else:
                continue
            assert not any(n.split(".")[0] == "vehicle_sim" for n in names), f
    code = ("import sys, autopilot.control, autopilot.control.registry; "
            "sys.exit(any(m.split('.')[0] == 'vehicle_sim' for m in sys.modules))")
    assert subprocess.run([sys.executable, "-c", code], cwd=ROOT).returncode == 0


def test_update_does_not_use_numpy():
    """Hot path: no numpy in the control modules (the YAML helper is the only I/O)."""
    for f in (ROOT / "autopilot" / "control").glob("*.py"):
        assert "import numpy" not in f.read_text(), f


def test_reset_restarts_identically_and_a_twin_runs_identically(airframe):
    """reset() restores the whole initial state, and the same ticks give the same commands on a
    second controller (no hidden global state). A twin rather than `copy.deepcopy`: the compiled
    build's classes do not copy (docs/benchmarks.md, "Compiled build")."""
    c = make_controller("ftdo", airframe)
    m = Measurement(0.0, (0.0, 0.0, 0.5), (0.0, 0.0, 0.0), (0.0, 0.0, 0.3), (0.0, 0.0, 0.0))
    r = Reference(pos=(1.0, 1.0, 1.0))
    c.reset(0.0, m)
    first = [tick(c, 0.002 * k, m, r) for k in range(20)]
    twin = make_controller("ftdo", airframe)
    twin.reset(0.0, m)
    assert [tick(twin, 0.002 * k, m, r) for k in range(20)] == first
    c.reset(0.0, m)
    again = [tick(c, 0.002 * k, m, r) for k in range(20)]
    assert first == again
    assert tick(twin, 0.04, m, r) == tick(c, 0.04, m, r)
