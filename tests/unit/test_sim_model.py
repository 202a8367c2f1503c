"""Vehicle model: the identities of docs/model.md, hover trim, conservation, accuracy vs solve_ivp."""

from __future__ import annotations

import math
import random

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from simlink.frames import euler_to_quat, quat_to_euler, rotate_to_world
from vehicle_sim import euler_model as em
from vehicle_sim.rigid_body import RigidBody
from vehicle_sim.rotor import hover_speeds, rotor_wrench
from vehicle_sim.simulator import Simulator
from vehicle_sim.vehicle import load_vehicle

VC = load_vehicle()
J = np.diag(VC.body.inertia)
ZERO = (0.0, 0.0, 0.0)


def _random_attitude(rng: random.Random) -> tuple[np.ndarray, np.ndarray]:
    eta = np.array([rng.uniform(-1.2, 1.2), rng.uniform(-1.2, 1.2), rng.uniform(-3.0, 3.0)])
    w = np.array([rng.uniform(-3, 3) for _ in range(3)])
    return eta, w


def test_euler_form_matches_body_rate_equations() -> None:
    """M η̈ = Γ − C η̇ (corrected C) reproduces J Ω̇ + Ω × JΩ = Γ with Ω = Ψ η̇."""
    rng = random.Random(1)
    for _ in range(50):
        eta, w = _random_attitude(rng)
        gam = np.array([rng.uniform(-0.05, 0.05) for _ in range(3)])
        ps = em.psi_mat(eta)
        om = ps @ w
        om_dot = np.linalg.solve(J, gam - np.cross(om, J @ om))
        # Ω̇ = Ψ η̈ + Ψ̇ η̇  ⇒  η̈ = Ψ⁻¹ (Ω̇ − Ψ̇ η̇)
        eta_dd = np.linalg.solve(ps, om_dot - em.psi_dot(eta, w) @ w)
        lhs = em.m_mat(J, eta) @ eta_dd
        rhs = gam - em.c_mat(J, eta, w) @ w
        assert np.max(np.abs(lhs - rhs)) < 1e-12 * max(1.0, np.max(np.abs(gam)))


def test_printed_coriolis_sign_is_wrong() -> None:
    """The literal text's −sk(Ψη̇)Mη̇ leaves a clear residual (why the spec fixes it)."""
    eta, w = np.array([0.3, -0.2, 0.5]), np.array([1.0, -2.0, 3.0])
    ps = em.psi_mat(eta)
    om = ps @ w
    om_dot = np.linalg.solve(J, -np.cross(om, J @ om))
    eta_dd = np.linalg.solve(ps, om_dot - em.psi_dot(eta, w) @ w)
    c_printed = J @ em.psi_dot(eta, w) - em.sk(ps @ w) @ J @ ps
    resid = em.m_mat(J, eta) @ eta_dd + c_printed @ w
    assert np.max(np.abs(resid)) > 1e-4


def test_quaternion_plant_derivative_matches_euler_oracle() -> None:
    """The simulator's ṡ, mapped to (υ̇, η̈), equals the paper's Euler form at random states."""
    rng = random.Random(2)
    rb = RigidBody(VC.body.mass, VC.body.g, VC.body.inertia)
    for _ in range(30):
        eta, w = _random_attitude(rng)
        wr = rotor_wrench(VC.rotor, rng.uniform(150, 300), rng.uniform(150, 300), rng.uniform(-0.26, 0.26), rng.uniform(-0.26, 0.26))
        f_ext = tuple(rng.uniform(-1, 1) for _ in range(3))
        g_ext = tuple(rng.uniform(-0.01, 0.01) for _ in range(3))
        om = em.psi_mat(eta) @ w
        s = [0.0, 0.0, 1.0, 0.1, -0.2, 0.3, *euler_to_quat(*eta), *om]
        d = rb.derivative(s, wr, f_ext, g_ext, ZERO, 0.0)
        rhs = em.euler_rhs(VC.body.mass, VC.body.g, J, lambda t, wr=wr: np.array(wr),
                           lambda t, f=f_ext: np.array(f), lambda t, g=g_ext: np.array(g))
        y = np.concatenate([s[:6], eta, w])
        ydot = rhs(0.0, y)
        assert np.allclose(d[3:6], ydot[3:6], rtol=0, atol=1e-12)
        eta_dd = np.linalg.solve(em.psi_mat(eta), np.array(d[10:13]) - em.psi_dot(eta, w) @ w)
        assert np.allclose(eta_dd, ydot[9:12], rtol=1e-10, atol=1e-9)


def test_sigma_gamma_equals_lateral_rotor_force() -> None:
    """ΣΓa = (Tx, Ty, 0) exactly for any angle, both Σ signs
    (docs/model.md#rotor-force-and-torque-eqs-23)."""
    rng = random.Random(3)
    for sign in (1, -1):
        rp = VC.rotor.__class__(**{**{f: getattr(VC.rotor, f) for f in VC.rotor.__slots__}, "sigma_sign": sign})
        for _ in range(50):
            wr = rotor_wrench(rp, rng.uniform(0, 340), rng.uniform(0, 340), rng.uniform(-1.5, 1.5), rng.uniform(-1.5, 1.5))
            sg = em.sigma_mat(rp.d, sign) @ np.array(wr[3:])
            assert sg[0] == pytest.approx(wr[0], rel=1e-12, abs=1e-15)
            assert sg[1] == pytest.approx(wr[1], rel=1e-12, abs=1e-15)
            assert sg[2] == 0.0


def test_hover_trim_values_and_yaw_balance() -> None:
    w1, w2 = hover_speeds(VC)
    assert w1 == pytest.approx(225.8, abs=0.05)  # docs/model.md#parameters-table-1-of-the-paper
    assert w2 == pytest.approx(238.3, abs=0.05)
    tx, ty, tz, tp, tt, tpsi = rotor_wrench(VC.rotor, w1, w2, 0.0, 0.0)
    assert tz == pytest.approx(VC.body.mass * VC.body.g, rel=1e-14)
    assert abs(tpsi) < 1e-15 and tx == ty == tp == tt == 0.0


@pytest.mark.parametrize("scale", [1.0, 1.5])
def test_hover_holds_position_for_10_s(scale: float) -> None:
    sim = Simulator({"initial": {"pos": [0.3, -0.2, 0.5], "euler": [0.0, 0.0, 0.3]}, "inertia_scale": scale})
    w1, w2 = hover_speeds(sim.cfg.plant)
    p0, e0 = sim.pos, sim.euler
    for _ in range(10_000):
        sim.step_physical(w1, w2, 0.0, 0.0, True)
    assert sim.t == pytest.approx(10.0, abs=1e-12)
    drift = math.dist(sim.pos, p0)
    assert drift < 1e-6
    assert max(abs(a - b) for a, b in zip(sim.euler, e0, strict=True)) < 1e-9
    assert max(abs(r) for r in sim.rates) < 1e-9  # yaw torque balanced: no spin-up
    assert not sim.landed


def _spin_sim(rates: tuple[float, float, float], euler: tuple[float, float, float] = (0.2, -0.1, 0.4)) -> Simulator:
    vehicle = {
        "name": "asym",
        "body": {"mass": 0.41, "g": 9.81, "inertia": [1.383e-3, 2.1e-3, 2.72e-4]},
        "rotor": {f: getattr(VC.rotor, f) for f in VC.rotor.__slots__},
        "actuators": {f: getattr(VC.actuators, f) for f in VC.actuators.__slots__},
    }
    return Simulator({"vehicle": vehicle, "ground": False,
                      "initial": {"pos": [0, 0, 10], "euler": list(euler), "rates": list(rates), "rotor_speeds": [0, 0]}})


def test_torque_free_spin_conserves_momentum_and_energy() -> None:
    sim = _spin_sim((1.0, 0.6, 4.0))  # asymmetric body: tumbling, not a trivial precession
    jx, jy, jz = sim.J

    def invariants() -> tuple[tuple[float, float, float], float]:
        p, q, r = sim.rates
        lw = rotate_to_world(*sim.quaternion, jx * p, jy * q, jz * r)  # world angular momentum
        return lw, 0.5 * (jx * p * p + jy * q * q + jz * r * r)

    l0, e0 = invariants()
    for _ in range(10_000):
        sim.step_physical(0.0, 0.0, 0.0, 0.0, armed=False)
    l1, e1 = invariants()
    assert math.dist(l0, l1) / math.hypot(*l0) < 1e-6
    assert abs(e1 - e0) / e0 < 1e-6
    # the body really tumbled (the test would be trivial otherwise)
    assert abs(sim.rates[0] - 1.0) > 0.1


# ---------------------------------------------------------------- accuracy vs solve_ivp (DOP853)

SCRIPT = [  # (t_start, Ω1, Ω2, δcx, δcy) — a scripted sequence exercising every actuator
    (0.0, 232.0, 244.0, 0.0, 0.0),
    (0.5, 226.5, 238.0, 0.05, 0.0),
    (1.0, 225.0, 238.5, 0.0, -0.2),  # large tilt step: servo rate-limited at first
    (1.7, 240.0, 252.0, 0.02, 0.03),
    (2.5, 220.0, 233.0, -0.26, 0.0),
    (3.3, 226.0, 238.0, 0.0, 0.0),
    (4.1, 228.0, 239.0, 0.01, -0.01),
]
SINE = {"type": "force_sine", "amplitude": [0.1, -0.05, 0.08], "freq_hz": 0.5, "phase": 0.3, "t_start": 0.0}


def _reference(T: float) -> np.ndarray:
    """Continuous model: Euler-form eq. (4) + actuator ODEs, integrated piecewise with DOP853."""
    lim, rp = VC.actuators, VC.rotor
    m, g = VC.body.mass, VC.body.g
    w1h, w2h = hover_speeds(VC)
    amp = np.array(SINE["amplitude"])

    def make_rhs(cmd):
        c1, c2, cx, cy = cmd

        def rhs(t, y):
            w1, w2, dx, dy = y[12:16]
            wr = np.array(rotor_wrench(rp, w1, w2, dx, dy))
            fe = amp * math.sin(2 * math.pi * SINE["freq_hz"] * t + SINE["phase"])
            eta, w = y[6:9], y[9:12]
            acc = (em.rot(eta) @ wr[:3] + fe) / m - np.array([0, 0, g])
            wdot = np.linalg.solve(em.m_mat(J, eta), wr[3:] - em.c_mat(J, eta, w) @ w)
            r = lim.servo_rate_max
            act = [(c1 - w1) / lim.motor_tau, (c2 - w2) / lim.motor_tau,
                   min(r, max(-r, (cx - dx) / lim.servo_tau)), min(r, max(-r, (cy - dy) / lim.servo_tau))]
            return np.concatenate([y[3:6], acc, w, wdot, act])

        return rhs

    y = np.array([0, 0, 10, 0, 0, 0, 0, 0, 0.2, 0, 0, 0, w1h, w2h, 0, 0], dtype=float)
    times = [p[0] for p in SCRIPT] + [T]
    for i, p in enumerate(SCRIPT):
        sol = solve_ivp(make_rhs(p[1:]), (times[i], times[i + 1]), y, method="DOP853", rtol=1e-10, atol=1e-12)
        y = sol.y[:, -1]
    return y


def test_accuracy_against_solve_ivp() -> None:
    T = 5.0
    sim = Simulator({"ground": False, "disturbances": [SINE],
                     "initial": {"pos": [0, 0, 10], "euler": [0, 0, 0.2], "rotor_speeds": "hover"}})
    j = 0
    n = round(T / sim.dt)
    for k in range(n):
        t = k * sim.dt
        while j + 1 < len(SCRIPT) and t >= SCRIPT[j + 1][0] - 1e-12:
            j += 1
        sim.step_physical(*SCRIPT[j][1:], True)
    ref = _reference(T)
    err = math.dist(sim.pos, ref[:3])
    print(f"position error vs DOP853 after {T} s: {err:.3g} m")
    assert err < 1e-5, err
    # the flight was not trivial: it moved and turned
    assert math.dist(sim.pos, (0, 0, 10)) > 0.5
    d_eta = [math.remainder(a - b, 2 * math.pi) for a, b in zip(sim.euler, ref[6:9], strict=True)]
    assert max(abs(x) for x in d_eta) < 1e-6
    assert max(abs(a - b) for a, b in zip(sim.rotor_speeds + sim.swashplate, ref[12:16], strict=True)) < 1e-6


def test_euler_and_quaternion_integration_agree() -> None:
    """Both forms integrated with the same RK4 step, same wrench, agree tightly away from θ = ±π/2."""
    rb = RigidBody(VC.body.mass, VC.body.g, VC.body.inertia)
    w1, w2 = hover_speeds(VC)
    wr = rotor_wrench(VC.rotor, w1 * 1.01, w2 * 1.005, 0.002, -0.001)
    eta0, w0 = np.array([0.1, -0.2, 0.3]), np.array([0.3, -0.2, 0.8])
    s = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, *euler_to_quat(*eta0), *(em.psi_mat(eta0) @ w0)]
    rhs = em.euler_rhs(VC.body.mass, VC.body.g, J, lambda t: np.array(wr))
    y = np.concatenate([np.zeros(6), eta0, w0])
    h = 1e-3
    for _ in range(1000):
        rb.rk4_step(s, h, wr, wr, wr, ZERO, ZERO, ZERO, 0.0)
        k1 = rhs(0, y)
        k2 = rhs(0, y + h / 2 * k1)
        k3 = rhs(0, y + h / 2 * k2)
        k4 = rhs(0, y + h * k3)
        y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    # Both are 4th order with different truncation errors: they agree far below 1e-6, and the
    # same holds against a DOP853 solution of the Euler form.
    truth = solve_ivp(rhs, (0.0, 1.0), np.concatenate([np.zeros(6), eta0, w0]), method="DOP853", rtol=1e-11, atol=1e-12).y[:, -1]
    eta_q = np.array(quat_to_euler(*s[6:10]))
    assert np.max(np.abs(y[6:8])) < 1.0  # stayed clear of θ = ±π/2
    assert np.max(np.abs(np.array(s[:3]) - y[:3])) < 1e-6
    assert np.max(np.abs(eta_q - y[6:9])) < 1e-6
    assert np.max(np.abs(np.array(s[:3]) - truth[:3])) < 1e-6
    assert np.max(np.abs(eta_q - truth[6:9])) < 1e-6
    assert abs(y[8] - 0.3) > 0.1  # it turned


def test_quaternion_plant_flies_through_pitch_90_degrees() -> None:
    """No Euler singularity inside: a pitch flip through θ = ±π/2 keeps |q| = 1 and the invariants."""
    sim = _spin_sim((0.05, 6.0, 0.1), euler=(0.0, 0.0, 0.0))
    jx, jy, jz = sim.J
    e0 = 0.5 * (jx * 0.05 ** 2 + jy * 36.0 + jz * 0.01)
    max_pitch = 0.0
    for _ in range(2000):
        sim.step_physical(0.0, 0.0, 0.0, 0.0, armed=False)
        max_pitch = max(max_pitch, abs(sim.euler[1]))
        assert abs(math.hypot(*sim.quaternion) - 1.0) < 1e-12
    p, q, r = sim.rates
    assert abs(0.5 * (jx * p * p + jy * q * q + jz * r * r) - e0) / e0 < 1e-9
    assert max_pitch > 1.55  # it went through the gimbal-lock attitude
    sim.disturbance  # noqa: B018  (must not raise at any attitude)


@pytest.mark.parametrize("scenario", [
    {"initial": {"pos": [0.0, 0.0, 1.0]}},  # ideal sensors: the first step's samples are skipped
    {"initial": {"pos": [0.0, 0.0, 1.0]}, "seed": 4, "sensors": {"state": {"noise": "paper_c"}},
     "disturbances": [{"type": "paper_force"}, {"type": "paper_moment"}]},
])
def test_step_held_is_n_step_normalized(scenario):
    """One exchange's `step_held(…, n)` = n `step_normalized` calls: state, samples, battery."""
    a, b = Simulator(scenario), Simulator(scenario)
    cmds = [(0.62 + 0.01 * (k % 7), 0.64, 0.3 * math.sin(k / 9), -0.2, k > 3) for k in range(400)]
    for u in cmds:
        ma = a.step_held(*u, 2)
        b.step_normalized(*u)
        mb = b.step_normalized(*u)
        assert ma == mb and a.imu == b.imu and a.s == b.s
    assert a.battery.charge == b.battery.charge and a.t == b.t
