"""The emergency yaw estimator (autopilot/estimation/gsf.py) on exact kinematics: a vehicle at
an unknown yaw whose thrust tilts to accelerate it; the GSF, fed only the IMU's delta angles /
velocities and the GPS velocity, finds the yaw (whatever it is), and does not claim to know it
while the vehicle only hovers (the hypotheses are then all equally good)."""

from __future__ import annotations

import math

import pytest

from autopilot.estimation.gsf import N_MODELS, YawGsf
from autopilot.estimation.quat import qmul, qrot_inv, quat_of_euler, rotvec_between

G = 9.80665
DT = 0.01  # the EKF's prediction period


def _attitude(acc: tuple[float, float], yaw: float):
    """Body z along the specific force a + g e_z (a multicopter's thrust), heading `yaw`."""
    ax, ay = acc
    # the tilt in the yaw frame: pitch forward for +x, roll for +y (FLU, ZYX Euler)
    c, s = math.cos(yaw), math.sin(yaw)
    fx, fy = c * ax + s * ay, -s * ax + c * ay
    theta = math.atan2(fx, G)
    phi = math.atan2(-fy, math.hypot(fx, G))
    return quat_of_euler(phi, theta, yaw)


def _fly(yaw: float, seconds: float, amp: float, gsf: YawGsf | None = None,
         turning: bool = False, period: float = 4.0, hover: float = 0.0) -> YawGsf:
    """Back and forth along a line 30° from north, acceleration amplitude `amp` [m/s²], period
    `period` [s] (or, `turning`, the acceleration turning in a circle), after `hover` seconds
    of hover; GPS velocity at 10 Hz."""
    gsf = gsf or YawGsf()
    v = [0.0, 0.0]
    q0 = _attitude((0.0, 0.0), yaw)
    n = int(seconds / DT)
    for k in range(n):
        t = k * DT - hover
        w = 2.0 * math.pi / period
        a = (0.0, 0.0) if t < 0.0 else ((amp * math.cos(w * t), amp * math.sin(w * t)) if turning else
             (amp * math.cos(w * t) * math.cos(0.5236), amp * math.cos(w * t) * math.sin(0.5236)))
        q1 = _attitude(a, yaw)
        # delta angle: the body-frame rotation from q0 to q1 (q1 = q0 ⊗ exp(Δθ))
        dq = qmul((q0[0], -q0[1], -q0[2], -q0[3]), q1)
        dang = rotvec_between(dq, (1.0, 0.0, 0.0, 0.0))
        f_world = (a[0], a[1], G)
        fb = qrot_inv(q1, f_world)
        gsf.predict(dang, (fb[0] * DT, fb[1] * DT, fb[2] * DT), DT, True)
        v[0] += a[0] * DT
        v[1] += a[1] * DT
        if k % 10 == 9:
            gsf.fuse_velocity(k * DT, v[0], v[1], 0.3, True)
        q0 = q1
    return gsf


@pytest.mark.parametrize("yaw_deg", [-150.0, -30.0, 0.0, 45.0, 100.0, 179.0])
def test_the_yaw_is_found_from_the_velocity_alone(yaw_deg):
    g = _fly(math.radians(yaw_deg), 15.0, 2.0)
    err = math.degrees(math.atan2(math.sin(g.yaw - math.radians(yaw_deg)), math.cos(g.yaw - math.radians(yaw_deg))))
    print(f"true {yaw_deg}°: GSF {math.degrees(g.yaw):.1f}° (error {err:.2f}°), σ {math.degrees(math.sqrt(g.yaw_var)):.2f}°, weights {[round(w, 3) for w in g.weights]}")
    assert abs(err) < 3.0
    assert math.sqrt(g.yaw_var) < 0.262  # PX4's convergence threshold (15°)
    assert abs(sum(g.weights) - 1.0) < 1e-9 and len(g.weights) == N_MODELS


def test_hovering_tells_nothing_of_the_yaw():
    g = _fly(math.radians(60.0), 15.0, 0.0)
    assert g.active  # (in the air: the EKFs run)
    assert math.sqrt(g.yaw_var) > 0.5, math.degrees(math.sqrt(g.yaw_var))


def test_not_started_without_velocity_and_reset():
    g = YawGsf()
    assert math.isinf(g.yaw_var) and not g.active
    g = _fly(0.3, 10.0, 2.0)
    g.reset()
    assert not g.active and math.isinf(g.yaw_var)


@pytest.mark.parametrize("period", [4.0, 16.0])
def test_a_turning_acceleration_does_not_turn_it(period):
    """An acceleration that keeps turning one way (a circle at 2 m/s²): each model's attitude
    reference levels on the specific force with the tilt gain's 5 s time constant, and with
    PX4's design (the specific force taken as gravity) that turned the composite yaw by 9.6°
    (period 4 s) and 30° (16 s): the phase lead of the levelling at the circle's frequency.
    With the GPS-measured acceleration taken out of the specific force first (ours): 0.0° and
    0.5° (after a hover, where a real vehicle aligns)."""
    g = _fly(0.0, 25.0, 2.0, turning=True, period=period, hover=5.0)
    err = math.degrees(g.yaw)
    print(f"circling, period {period:.0f} s: GSF yaw error {err:.2f}°")
    assert abs(err) < 1.5
