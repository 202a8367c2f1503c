"""Environment: ground contact, the paper's disturbance profiles (both readings), steps/ramps/sines,
wind drag and seeded gusts; the simulator's exposure of the true disturbance."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vehicle_sim.disturbances import Gust, parse_disturbances
from vehicle_sim.euler_model import c_mat, m_mat, psi_mat
from vehicle_sim.rng import NormalStream
from vehicle_sim.rotor import hover_speeds
from vehicle_sim.schema import Node
from vehicle_sim.simulator import Simulator
from vehicle_sim.vehicle import load_vehicle

VC = load_vehicle()
W1, W2 = hover_speeds(VC)
M, G = VC.body.mass, VC.body.g


# ---------------------------------------------------------------- ground contact

def test_starts_landed_and_stays_without_sinking() -> None:
    sim = Simulator()
    assert sim.landed and sim.pos == (0.0, 0.0, 0.0) and sim.rotor_speeds == (0.0, 0.0)
    for _ in range(500):
        sim.step_physical(0.0, 0.0, 0.0, 0.0, armed=False)
    assert sim.pos == (0.0, 0.0, 0.0)  # resting asleep from the start: not a bit moved
    for _ in range(500):  # armed idle and 99.5 % of hover thrust: still below the weight
        sim.step_physical(W1 * 0.995, W2 * 0.995, 0.0, 0.0, True)
    # the legs' springs relax as the thrust takes the weight: up by at most the rest compression
    delta = VC.gear.rest_deflection(M, G)
    assert sim.landed and 0.0 <= sim.pos[2] <= delta and sim.vel == (0.0, 0.0, 0.0)
    assert sim.imu.accel == pytest.approx((0.0, 0.0, G))  # resting: specific force +g up


def test_no_sliding_under_lateral_force_on_ground() -> None:
    # 1.1 N sideways < μs m g = 2.4 N, rotors idle: the stiction springs hold it within
    # F/(4 k_t) = 0.3 mm (at 90 % of hover thrust the legs carry 0.4 N and it slides:
    # tests/unit/test_ground_contact.py)
    sim = Simulator({"disturbances": [{"type": "force_step", "value": [1.0, -0.5, 0.0]}]})
    for _ in range(1000):
        sim.step_physical(60.0, 60.0, 0.1, 0.1, True)
    x0 = sim.pos
    assert sim.landed and math.hypot(x0[0], x0[1]) < 1.5e-3
    for _ in range(1000):
        sim.step_physical(60.0, 60.0, 0.1, 0.1, True)
    assert math.dist(sim.pos, x0) < 1e-6


def test_lifts_off_when_thrust_exceeds_weight() -> None:
    sim = Simulator()
    k_lift = None
    for k in range(2000):
        sim.step_physical(W1 * 1.05, W2 * 1.05, 0.0, 0.0, True)
        if k_lift is None and not sim.landed:
            k_lift = k
            w1, w2 = sim.act.h_w1, sim.act.h_w2
            # at lift-off the thrust (mid-step actuator value) just exceeds m g
            tz = VC.rotor.kappa_alpha * w1 * w1 + VC.rotor.kappa_beta * w2 * w2
            assert tz > M * G
            assert tz < M * G * 1.03
    assert k_lift is not None and not sim.landed
    assert sim.pos[2] > 0.1 and sim.vel[2] > 0.0


def test_touchdown_keeps_attitude_and_comes_to_rest() -> None:
    """A touchdown is physics now: no levelling, it settles on its legs where it came down."""
    sim = Simulator({"initial": {"pos": [1.0, 2.0, 0.2], "euler": [0.05, -0.04, 0.7], "vel": [0.5, 0, 0]}})
    assert not sim.landed
    for _ in range(3000):
        sim.step_physical(0.0, 0.0, 0.0, 0.0, armed=False)
    assert sim.landed and sim.crash == ""
    phi, th, psi = sim.euler
    # resting on four legs: level to the legs' compression differences (<< 1 mrad), yaw kept roughly
    assert abs(phi) < 2e-3 and abs(th) < 2e-3 and abs(psi - 0.7) < 0.2
    assert abs(sim.pos[2]) < 2e-3 and sim.pos[0] > 1.0  # slid forward a little
    x = sim.pos
    for _ in range(500):
        sim.step_physical(0.0, 0.0, 0.0, 0.0, armed=False)
    assert sim.pos == x


# ---------------------------------------------------------------- scheduled disturbances

def _dist(items: list[dict], mass: float = M):
    return parse_disturbances(Node.root({"disturbances": items}, "test.yaml"), mass, 0, 1e-3)


def _at(d, t: float) -> list[float]:
    acc = [0.0] * 12
    d.evaluate(t, acc)
    return acc


def test_paper_force_normalized_absolute_onsets() -> None:
    d = _dist([{"type": "paper_force"}])
    for t in (0.0, 9.999, 10.0, 20.0, 29.99, 30.0, 35.0, 39.9, 40.0, 55.0):
        f = _at(d, t)[0:3]
        expect = [M * math.sin(0.1 * t) if t >= ti else 0.0 for ti in (10.0, 30.0, 40.0)]
        assert f == pytest.approx(expect, abs=1e-15)
    # the literal Sine × Step jumps at the onsets (docs/model.md#disturbances: 0.841, 0.141, −0.757 normalized)
    assert [_at(d, t)[i] / M for i, t in enumerate((10.0, 30.0, 40.0))] == pytest.approx(
        [math.sin(1.0), math.sin(3.0), math.sin(4.0)])


def test_paper_force_physical_and_continuous_start() -> None:
    d = _dist([{"type": "paper_force", "reading": "physical", "start": "continuous", "onsets": [1, 2, 3]}])
    for t in (0.5, 1.5, 2.5, 3.5):
        f = _at(d, t)[0:3]
        expect = [math.sin(0.1 * (t - ti)) if t >= ti else 0.0 for ti in (1.0, 2.0, 3.0)]
        assert f == pytest.approx(expect, abs=1e-15)


def test_paper_moment_both_readings() -> None:
    dn = _dist([{"type": "paper_moment"}])
    dp = _dist([{"type": "paper_moment", "reading": "physical"}])
    for t in (5.0, 10.0, 25.0):
        on = t >= 10.0
        expect = [a * math.sin(0.1 * t) if on else 0.0 for a in (0.3, 0.3, 0.5)]
        assert _at(dn, t)[6:9] == pytest.approx(expect, abs=1e-15)  # Γ̄ext [rad/s²]
        assert _at(dn, t)[3:6] == [0.0, 0.0, 0.0]
        assert _at(dp, t)[3:6] == pytest.approx(expect, abs=1e-15)  # Γext [N·m]


def test_steps_ramps_sines_compose() -> None:
    d = _dist([
        {"type": "force_step", "value": [1, 0, 0], "t_start": 1.0, "t_end": 2.0},
        {"type": "force_ramp", "value": [0, 2, 0], "t_start": 1.0, "duration": 4.0},
        {"type": "torque_sine", "amplitude": [0.01, 0, 0], "offset": [0, 0, 0.002], "freq_hz": 0.25, "t_start": 1.0},
        {"type": "torque_step", "value": [0, 0.001, 0]},
    ])
    a = _at(d, 0.5)
    assert a[0:6] == pytest.approx([0, 0, 0, 0, 0.001, 0])
    a = _at(d, 2.0)  # step ended (t_end exclusive), ramp half way, sine a quarter period in
    assert a[0:6] == pytest.approx([0, 0.5, 0, 0.01, 0.001, 0.002])
    a = _at(d, 7.0)  # ramp held at its final value
    assert a[1] == pytest.approx(2.0)
    assert a[3] == pytest.approx(0.01 * math.sin(2 * math.pi * 0.25 * 6.0), abs=1e-15)


def test_simulator_exposes_true_disturbance_in_both_forms() -> None:
    sim = Simulator({"inertia_scale": 1.5, "ground": False, "initial": {"pos": [0, 0, 5], "euler": [0.1, -0.05, 0.3]},
                     "disturbances": [{"type": "paper_force", "onsets": [0.0, 0.0, 0.0]},
                                      {"type": "paper_moment", "onsets": [0.0, 0.0, 0.0]},
                                      {"type": "torque_step", "value": [1e-4, -2e-4, 5e-5]}]})
    for _ in range(100):
        sim.step_physical(W1, W2, 0.0, 0.0, True)
    td = sim.disturbance
    t = sim.t
    s = math.sin(0.1 * t)
    assert td.fbar == pytest.approx((s, s, s), rel=1e-12)
    assert td.force == pytest.approx((M * s, M * s, M * s), rel=1e-12)
    eta = np.array(sim.euler)
    j_true = np.diag(sim.J)
    assert sim.J == pytest.approx(tuple(1.5 * j for j in VC.body.inertia))
    gbar_norm = np.array([0.3, 0.3, 0.5]) * s
    phys = np.array([1e-4, -2e-4, 5e-5])
    mt = j_true @ psi_mat(eta)  # M_true(η) = J_true Ψ(η)
    assert td.torque == pytest.approx(tuple(mt @ gbar_norm + phys), rel=1e-12)
    assert td.gbar == pytest.approx(tuple(gbar_norm + np.linalg.solve(mt, phys)), rel=1e-12)


def test_applied_force_moves_the_vehicle_as_f_over_m() -> None:
    f = 0.2
    sim = Simulator({"ground": False, "initial": {"pos": [0, 0, 5]},
                     "disturbances": [{"type": "force_step", "value": [f, 0, 0]}]})
    for _ in range(1000):
        sim.step_physical(W1, W2, 0.0, 0.0, True)
    assert sim.pos[0] == pytest.approx(0.5 * f / M * 1.0 ** 2, rel=1e-9)  # x = ½ (F/m) t²


def test_normalized_moment_gives_euler_acceleration_gbar() -> None:
    """Γext = M_true(η) Γ̄ext: the plant's Euler acceleration is Γ̄ext − M_true⁻¹ C_true w (eq. 4)."""
    amp = (2.0, -1.0, 3.0)
    sim = Simulator({"inertia_scale": 1.5, "ground": False, "initial": {"pos": [0, 0, 5], "euler": [0.2, 0.1, 0.0]},
                     "disturbances": [{"type": "paper_moment", "onsets": [0, 0, 0], "omega": 0.5 * math.pi, "amplitude": list(amp)}]})
    for _ in range(999):  # to t = 0.999 s; the next step's midpoint has sin(π/2 · 0.9995) ≈ 1
        sim.step_physical(W1, W2, 0.0, 0.0, True)
    e0 = np.array(sim.euler)
    w0 = np.linalg.solve(psi_mat(e0), np.array(sim.rates))
    sim.step_physical(W1, W2, 0.0, 0.0, True)
    e1 = np.array(sim.euler)
    w1 = np.linalg.solve(psi_mat(e1), np.array(sim.rates))
    j_true = np.diag(sim.J)
    gbar_mid = np.array(amp) * math.sin(0.5 * math.pi * 0.9995)
    em_, wm = 0.5 * (e0 + e1), 0.5 * (w0 + w1)
    expect = gbar_mid - np.linalg.solve(m_mat(j_true, em_), c_mat(j_true, em_, wm) @ wm)
    assert np.linalg.norm(wm) > 0.5  # the test is not at rest: the C term matters
    assert (w1 - w0) / sim.dt == pytest.approx(expect, rel=1e-3, abs=1e-3)
    assert sim.disturbance.gbar == pytest.approx(tuple(np.array(amp) * math.sin(0.5 * math.pi * sim.t)), rel=1e-12)


def test_wind_drag_quadratic() -> None:
    c = 0.04
    sim = Simulator({"ground": False, "drag_coeff": c, "initial": {"pos": [0, 0, 5]},
                     "disturbances": [{"type": "wind", "velocity": [3.0, -4.0, 0.0]}]})
    td = sim.disturbance
    assert td.air == (3.0, -4.0, 0.0)
    assert td.drag == pytest.approx((c * 5.0 * 3.0, -c * 5.0 * 4.0, 0.0))  # −c|υ−w|(υ−w) at υ = 0
    for _ in range(5000):
        sim.step_physical(W1, W2, 0.0, 0.0, True)
    # along the wind the relative speed u obeys u̇ = −(c/m) u², u(t) = u0 / (1 + (c/m) u0 t)
    u = 5.0 / (1.0 + c / M * 5.0 * sim.t)
    assert sim.vel[0] == pytest.approx(3.0 * (1.0 - u / 5.0), rel=1e-9)
    assert sim.vel[1] == pytest.approx(-4.0 * (1.0 - u / 5.0), rel=1e-9)
    assert abs(sim.vel[2]) < 1e-12


def test_no_drag_without_air_elements() -> None:
    sim = Simulator({"ground": False, "drag_coeff": 1.0, "initial": {"pos": [0, 0, 5], "vel": [2.0, 0, 0]}})
    for _ in range(1000):
        sim.step_physical(W1, W2, 0.0, 0.0, True)
    assert sim.vel[0] == 2.0  # the paper's model has no drag


def test_gust_statistics_match_the_dryden_first_order_model() -> None:
    dt, sigma, L, V = 0.1, 1.5, 10.0, 10.0  # τ = L/V = 1 s
    g = Gust((sigma, 0.5 * sigma, 0.0), L, V, dt, NormalStream(7, "gust"))
    n = 200_000
    u = np.empty((n, 3))
    for i in range(n):
        g.advance()
        u[i] = g.u
    assert np.var(u[:, 0]) == pytest.approx(sigma ** 2, rel=0.05)
    assert np.var(u[:, 1]) == pytest.approx((0.5 * sigma) ** 2, rel=0.05)
    assert np.all(u[:, 2] == 0.0)
    lag1 = np.corrcoef(u[:-1, 0], u[1:, 0])[0, 1]
    assert lag1 == pytest.approx(math.exp(-dt * V / L), abs=0.01)
