"""Ground contact as physics (vehicle_sim/ground_contact.py) against hand calculations.

docs/model.md#ground-contact-ours. The packaged gear: four feet at (±0.1, ±0.1, −0.08) m,
k = 1000 N/m and c = 6 N·s/m per foot, μs = 0.6, μk = 0.4; m = 0.41 kg, g = 9.81 m/s².
"""

from __future__ import annotations

import math

import pytest

from vehicle_sim.gear import DEFAULT_GEAR
from vehicle_sim.rotor import hover_speeds
from vehicle_sim.simulator import Simulator
from vehicle_sim.vehicle import load_vehicle

VC = load_vehicle()
GEAR = VC.gear
M, G = VC.body.mass, VC.body.g
K, C, N_FEET = GEAR.stiffness, GEAR.damping, len(GEAR.feet)
DELTA = M * G / (N_FEET * K)  # rest compression per foot
H_COM = GEAR.foot_depth - DELTA  # CoM height above the ground at rest
W1, W2 = hover_speeds(VC)


def _vehicle(g: float | None = None, **gear: object) -> dict:
    """The packaged vehicle as a mapping, with another g or gear keys."""
    body = {"mass": M, "g": G if g is None else g, "inertia": list(VC.body.inertia)}
    r = VC.rotor
    a = VC.actuators
    return {
        "body": body,
        "rotor": {"d": r.d, "kappa_alpha": r.kappa_alpha, "kappa_beta": r.kappa_beta,
                  "gamma1": r.gamma1, "gamma2": r.gamma2},
        "actuators": {"omega_min": a.omega_min, "omega_max": a.omega_max, "motor_tau": a.motor_tau,
                      "delta_max": a.delta_max, "servo_tau": a.servo_tau, "servo_rate_max": a.servo_rate_max},
        "gear": gear,
    }


def _off(sim: Simulator, n: int) -> None:
    for _ in range(n):
        sim.step_physical(0.0, 0.0, 0.0, 0.0, armed=False)


def _air(z: float, **more: object) -> dict:
    return {"pos": [0.0, 0.0, z], "rotor_speeds": [0.0, 0.0], **more}


# ---------------------------------------------------------------- resting

def test_rest_force_is_the_weight_from_the_springs() -> None:
    """N_i = k δ = m g / 4 at the rest height (the springs' own equilibrium, not the sleep's
    hold), and it settles there from a drop of 1 cm with Σ N → m g, the IMU reading +g."""
    sim = Simulator()
    gc = sim._gc
    assert gc is not None
    w = gc._wrench(*sim.s)
    assert w[2] == pytest.approx(M * G, rel=1e-9)
    assert max(abs(v) for v in (w[0], w[1], w[3], w[4], w[5])) < 1e-12
    sim = Simulator({"initial": _air(0.01)})
    last_awake = None
    for _ in range(2000):
        sim.step_physical(0.0, 0.0, 0.0, 0.0, armed=False)
        if not sim.asleep:
            last_awake = sim.contact_force
    assert sim.asleep and sim.landed
    assert last_awake is not None and last_awake[2] == pytest.approx(M * G, rel=1e-2)
    assert sim.contact_force[2] == pytest.approx(M * G, rel=1e-12)
    assert sim.imu.accel == pytest.approx((0.0, 0.0, G), abs=1e-9)
    assert abs(sim.pos[2]) < 1e-4  # at the rest height (z = 0 by the world origin's definition)


def test_at_rest_for_10_s_no_drift_and_the_gyro_reads_zero() -> None:
    """After a touchdown it settles and sleeps: 10 s later it has not moved a µm, the gyro
    reads exactly zero and the accelerometer +g; armed idle rotors included."""
    sim = Simulator({"initial": _air(0.05, euler=[0.05, -0.03, 0.4])})
    _off(sim, 1500)
    for _ in range(500):
        sim.step_physical(VC.actuators.omega_min, VC.actuators.omega_min, 0.0, 0.0, True)
    p0, e0 = sim.pos, sim.euler
    gyro_max = 0.0
    for _ in range(10000):
        sim.step_physical(VC.actuators.omega_min, VC.actuators.omega_min, 0.0, 0.0, True)
        gyro_max = max(gyro_max, *(abs(v) for v in sim.imu.gyro))
    assert math.dist(sim.pos, p0) < 1e-6 and math.dist(sim.euler, e0) < 1e-6
    assert gyro_max == 0.0 and sim.landed
    assert math.sqrt(sum(a * a for a in sim.imu.accel)) == pytest.approx(G, rel=1e-6)


# ---------------------------------------------------------------- bounce

def test_oscillation_in_contact_decays_with_the_damping_ratio() -> None:
    """A 5 ms downward push (stays in contact): successive peaks of z decay by
    exp(−2πζ/√(1−ζ²)), ζ = 4c / (2√(4k m)) = c/√(k m), with the period 2π/(ω_n√(1−ζ²))."""
    sim = Simulator({"disturbances": [{"type": "force_step", "value": [0.0, 0.0, -1.0], "t_start": 0.0,
                                       "t_end": 0.005}]})
    zs = []
    for _ in range(400):
        sim.step_physical(0.0, 0.0, 0.0, 0.0, armed=False)
        zs.append(sim.pos[2])
    assert sim._gc is not None and sim._gc.touching == N_FEET  # never left the ground
    peaks = [(k, zs[k]) for k in range(10, len(zs) - 1) if zs[k - 1] < zs[k] >= zs[k + 1] and zs[k] > 0]
    assert len(peaks) >= 2
    zeta = C / math.sqrt(K * M)
    wn = math.sqrt(N_FEET * K / M)
    ratio = math.exp(-2.0 * math.pi * zeta / math.sqrt(1.0 - zeta * zeta))
    assert peaks[1][1] / peaks[0][1] == pytest.approx(ratio, rel=0.03)
    period = 2.0 * math.pi / (wn * math.sqrt(1.0 - zeta * zeta))
    assert (peaks[1][0] - peaks[0][0]) * sim.dt == pytest.approx(period, abs=2e-3)


def test_restitution_of_a_bounce_matches_the_spring_damper() -> None:
    """Without gravity (g = 1e-9, so nothing but the contact acts) a level 1 m/s touchdown leaves at
    e v: for N = max(0, k d − c ḋ) the contact ends when N = 0, at ωt = π − atan(2βω/(ω²−β²)),
    so e = exp(−(β/ω)(π − atan(2βω/(ω² − β²)))), β = ζω_n, ω = ω_n√(1 − ζ²)."""
    sim = Simulator({"vehicle": _vehicle(g=1e-9), "initial": _air(0.001, vel=[0.0, 0.0, -1.0])})
    for _ in range(300):
        sim.step_physical(0.0, 0.0, 0.0, 0.0, armed=False)
    zeta = C / math.sqrt(K * M)
    wn = math.sqrt(N_FEET * K / M)
    beta, w = zeta * wn, wn * math.sqrt(1.0 - zeta * zeta)
    e = math.exp(-(beta / w) * (math.pi - math.atan(2.0 * beta * w / (w * w - beta * beta))))
    assert sim.vel[2] == pytest.approx(e * 1.0, rel=0.01)
    assert sim._gc is not None and sim._gc.touching == 0 and sim.crash == ""


def test_touchdown_takes_tens_of_ms_and_the_imu_feels_it() -> None:
    """A 0.5 m/s level touchdown: contact to the bottom of the compression in ≈ a quarter
    period of the damped legs (tens of ms), an accelerometer spike above g, no crash."""
    sim = Simulator({"initial": _air(0.01, vel=[0.0, 0.0, -0.5])})
    t_touch = t_bottom = None
    az_max = 0.0
    for _ in range(600):
        sim.step_physical(0.0, 0.0, 0.0, 0.0, armed=False)
        gc = sim._gc
        assert gc is not None
        if t_touch is None and gc.touching:
            t_touch = sim.t
        if t_touch is not None and t_bottom is None and sim.vel[2] >= 0.0:
            t_bottom = sim.t
        az_max = max(az_max, sim.imu.accel[2])
    assert t_touch is not None and t_bottom is not None
    assert 0.01 < t_bottom - t_touch < 0.05
    assert az_max > 3.0 * G and sim.crash == "" and sim.landed


# ---------------------------------------------------------------- friction

def _push(f: float, ramp: float) -> Simulator:
    """A horizontal push f [N] at the contact plane (a force at the CoM plus its moment −h f
    about y: no tipping moment, the four feet share the load equally), rising over `ramp` s
    (0: a step). Ramped, because the anchor springs are elastic: a sudden push overshoots its
    static deflection (by ≈ exp(−πζ_t/√(1−ζ_t²)) = 37 %) and breaks away below μs m g."""
    if ramp == 0.0:
        return Simulator({"disturbances": [
            {"type": "force_step", "value": [f, 0.0, 0.0], "t_start": 0.0},
            {"type": "torque_step", "value": [0.0, -H_COM * f, 0.0], "t_start": 0.0},
        ]})
    return Simulator({"disturbances": [
        {"type": "force_ramp", "value": [f, 0.0, 0.0], "duration": ramp, "t_start": 0.0},
        {"type": "torque_ramp", "value": [0.0, -H_COM * f, 0.0], "duration": ramp, "t_start": 0.0},
    ]})


def test_friction_holds_just_below_mu_s_m_g() -> None:
    f = 0.95 * GEAR.mu_static * M * G
    sim = _push(f, 1.0)
    _off(sim, 2000)
    # held by the anchor springs: displaced f/(4 k_t) and at rest
    assert sim.pos[0] == pytest.approx(f / (N_FEET * GEAR.tangential_stiffness), rel=0.05)
    x = sim.pos[0]
    _off(sim, 2000)
    assert abs(sim.pos[0] - x) < 1e-6 and sim.landed


def test_friction_just_above_mu_s_m_g_slides_with_mu_k() -> None:
    f = 1.05 * GEAR.mu_static * M * G
    sim = _push(f, 0.0)
    _off(sim, 200)
    v0, t0 = sim.vel[0], sim.t
    _off(sim, 500)
    a = (sim.vel[0] - v0) / (sim.t - t0)
    assert v0 > 0.0 and a == pytest.approx((f - GEAR.mu_kinetic * M * G) / M, rel=0.02)


def test_low_normal_load_slides_under_a_small_push() -> None:
    """At 90 % of hover thrust the legs carry 0.1 m g: 1 N exceeds μs N and it slides."""
    sim = Simulator({"disturbances": [{"type": "force_step", "value": [1.0, 0.0, 0.0]}]})
    for _ in range(1000):
        sim.step_physical(W1 * 0.9, W2 * 0.9, 0.0, 0.0, True)
    assert sim.pos[0] > 0.3


# ---------------------------------------------------------------- tipping

def test_sideways_touchdown_slides_when_mu_below_footprint_ratio() -> None:
    """1 m/s sideways: the ground force's resultant stays inside the footprint when μk h < w
    (0.4 × 0.079 < 0.1): it slides, about v²/(2 μk g) = 0.13 m, upright, no crash."""
    w = GEAR.feet[0][1]
    assert GEAR.mu_kinetic * H_COM < w
    sim = Simulator({"initial": _air(0.002, vel=[0.0, 1.0, 0.0])})
    _off(sim, 2000)
    d = 1.0 / (2.0 * GEAR.mu_kinetic * G)
    assert sim.pos[1] == pytest.approx(d, rel=0.25)
    assert sim.crash == "" and sim.landed and max(abs(sim.euler[0]), abs(sim.euler[1])) < 0.01


def test_sideways_touchdown_tips_a_tall_narrow_vehicle() -> None:
    """Feet at ±3 cm, 15 cm below the CoM: μk h > w (0.06 > 0.03), the friction's moment tips it:
    a tip-over crash, and it lies where it fell (no levelling)."""
    feet = [[0.03, 0.03, -0.15], [0.03, -0.03, -0.15], [-0.03, 0.03, -0.15], [-0.03, -0.03, -0.15]]
    sim = Simulator({"vehicle": _vehicle(feet=feet), "initial": _air(0.002, vel=[0.0, 1.0, 0.0])})
    _off(sim, 3000)
    assert sim.crash == "tip-over" and sim.crash_t is not None
    tilt = math.acos(math.cos(sim.euler[0]) * math.cos(sim.euler[1]))
    assert tilt > 0.8  # lying on its side (on two feet and a rotor tip: ≈ 54°)
    x = sim.pos
    _off(sim, 1000)
    assert math.dist(sim.pos, x) < 1e-3  # came to rest where it fell


# ---------------------------------------------------------------- crashes, take-off

def test_drop_from_2_m_with_motors_cut_is_a_crash() -> None:
    sim = Simulator({"initial": _air(2.0)})
    _off(sim, 2000)
    t_fall = math.sqrt(2.0 * (2.0 + DELTA - DELTA) / G)  # feet meet the ground as z reaches ≈ 0
    assert sim.crash.startswith("impact at 6.") and sim.crash_t == pytest.approx(t_fall, abs=0.01)


def test_a_normal_descent_is_no_crash() -> None:
    sim = Simulator({"initial": _air(0.05, vel=[0.0, 0.0, -0.5])})
    _off(sim, 1500)
    assert sim.crash == "" and sim.crash_t is None and sim.landed


def test_crash_speed_threshold_from_the_gear() -> None:
    sim = Simulator({"vehicle": _vehicle(crash_speed=0.4), "initial": _air(0.05, vel=[0.0, 0.0, -0.5])})
    _off(sim, 500)
    assert sim.crash.startswith("impact at 1.")  # 0.5 m/s plus 5 cm of fall: 1.1 m/s


def test_the_gyro_sees_the_levelling_rotation() -> None:
    """A touchdown at 0.1 rad of roll: the legs level it, and the gyro's roll rate integrates
    to that rotation (the old model levelled it in one step the IMU never felt)."""
    sim = Simulator({"initial": _air(0.03, euler=[0.1, 0.0, 0.0])})
    phi0 = sim.euler[0]
    integral = 0.0
    for _ in range(1500):
        sim.step_physical(0.0, 0.0, 0.0, 0.0, armed=False)
        integral += sim.imu.gyro[0] * sim.dt
    assert abs(sim.euler[0]) < 2e-3
    assert integral == pytest.approx(sim.euler[0] - phi0, abs=2e-3)


def test_take_off_when_thrust_exceeds_weight_contact_force_goes_to_zero() -> None:
    sim = Simulator()
    thrust_at_liftoff = None
    for _ in range(1500):
        sim.step_physical(W1 * 1.1, W2 * 1.1, 0.0, 0.0, True)
        gc = sim._gc
        if thrust_at_liftoff is None and gc is not None and gc.touching == 0:
            thrust_at_liftoff = VC.rotor.kappa_alpha * sim.act.w1 ** 2 + VC.rotor.kappa_beta * sim.act.w2 ** 2
            assert sim.contact_force == (0.0, 0.0, 0.0) or sim.contact_force[2] == 0.0
    assert thrust_at_liftoff is not None and M * G < thrust_at_liftoff < 1.05 * M * G
    assert sim.pos[2] > 0.05 and not sim.landed


def test_airborne_step_is_bit_for_bit_the_groundless_one() -> None:
    """Far from the ground the contact is not evaluated: the same flight with `ground: false`."""
    cfg = {"initial": {"pos": [0.0, 0.0, 20.0], "euler": [0.1, -0.05, 0.3]},
           "disturbances": [{"type": "paper_force", "onsets": [0, 0, 0]}]}
    a, b = Simulator(cfg), Simulator({**cfg, "ground": False})
    for k in range(1500):
        u = (W1 * (1.0 + 0.01 * math.sin(k * 0.01)), W2, 0.02, -0.01)
        a.step_physical(*u)
        b.step_physical(*u)
    assert a.s == b.s and a.imu.accel == b.imu.accel and a.imu.gyro == b.imu.gyro


def test_gear_validation_names_the_key() -> None:
    from vehicle_sim.schema import ConfigError

    with pytest.raises(ConfigError, match="gear.feet"):
        Simulator({"vehicle": _vehicle(feet=[[0.1, 0.0, -0.1], [-0.1, 0.0, -0.05], [0.0, 0.1, -0.1]])})
    with pytest.raises(ConfigError, match="mu_kinetic"):
        Simulator({"vehicle": _vehicle(mu_static=0.3, mu_kinetic=0.5)})
    assert DEFAULT_GEAR == GEAR


def test_crash_is_told_once_on_the_simulator_link() -> None:
    """Through the link core (the bytes coax-sim sends): a STATUSTEXT from the simulator
    component, parsed by pymavlink, exactly once, with the crash's time and reason."""
    from pymavlink.dialects.v20 import common as mavlink

    from simlink.actuation import ActuatorEncoder
    from simlink.channels import SIM_COMPID
    from simlink.events import parse_crash
    from vehicle_sim.link_core import SimLinkCore

    core = SimLinkCore(Simulator({"initial": _air(2.0)}), exchange_hz=250.0, sysid=3)
    enc = ActuatorEncoder(3)
    parser = mavlink.MAVLink(None)
    parser.robust_parsing = True
    texts = []
    data = core.measurement(force_state=True)
    for _ in range(300):  # 1.2 s
        for msg in parser.parse_buffer(data) or []:
            if msg.get_type() == "STATUSTEXT":
                assert msg.get_srcComponent() == SIM_COMPID and msg.severity == mavlink.MAV_SEVERITY_CRITICAL
                texts.append(msg.text)
        data = core.exchange(enc.encode(core.time_usec, 0.0, 0.0, 0.0, 0.0, False))
        assert data is not None
    assert len(texts) == 1
    got = parse_crash(texts[0])
    assert got is not None and got[1].startswith("impact at 6.") and got[0] == pytest.approx(core.sim.crash_t, abs=1e-3)


def test_a_normalized_torque_wakes_a_resting_vehicle() -> None:
    """The paper's moment profile (normalized reading) switching on while it rests: the
    simulator wakes (it is a torque the sleep's wrench test does not see) and integrates."""
    sim = Simulator({"disturbances": [{"type": "paper_moment", "onsets": [0.5, 0.5, 0.5], "amplitude": [3.0, 3.0, 3.0]}]})
    _off(sim, 400)
    assert sim.asleep
    _off(sim, 300)
    assert not sim.asleep and sim.rates != (0.0, 0.0, 0.0)


@pytest.mark.parametrize("rate", [200.0, 100.0])
def test_slower_physics_rates_sub_step_the_contact(rate: float) -> None:
    """At 200 or 100 Hz the contact integrates in 1 ms sub-steps: a touchdown settles to the same
    rest (not an explicit-RK4 blow-up at h λ = −8 or −16 for the yaw anchor mode)."""
    sim = Simulator({"physics_rate_hz": rate, "initial": _air(0.05, vel=[0.0, 0.0, -0.5])})
    assert sim._gc is not None and sim._gc.nsub == round(1000.0 / rate)
    for _ in range(int(2.0 * rate)):
        sim.step_physical(0.0, 0.0, 0.0, 0.0, armed=False)
    assert sim.asleep and abs(sim.pos[2]) < 1e-4 and sim.crash == ""
