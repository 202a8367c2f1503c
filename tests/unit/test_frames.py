"""The one NWU/FLU ↔ NED/FRD conversion: a climb is −z in NED, a nose-right yaw is positive in NED."""

import math
import random

import pytest

from simlink import frames


def _rot_zyx(phi: float, theta: float, psi: float) -> list[list[float]]:
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    return [
        [ct * cp, sf * st * cp - cf * sp, cf * st * cp + sf * sp],
        [ct * sp, sf * st * sp + cf * cp, cf * st * sp - sf * cp],
        [-st, sf * ct, cf * ct],
    ]


def _quat_to_rot(q):
    w, x, y, z = q
    return [
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ]


def _euler_to_quat(phi, theta, psi):
    cr, sr = math.cos(phi / 2), math.sin(phi / 2)
    cp, sp = math.cos(theta / 2), math.sin(theta / 2)
    cy, sy = math.cos(psi / 2), math.sin(psi / 2)
    return (
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    )


def test_climb_is_negative_down():
    up_velocity_nwu = (0.0, 0.0, 1.5)
    assert frames.nwu_to_ned(up_velocity_nwu)[2] == -1.5
    altitude_2m_nwu = (3.0, -4.0, 2.0)  # 3 m north, 4 m east, 2 m up
    assert frames.nwu_to_ned(altitude_2m_nwu) == (3.0, 4.0, -2.0)


def test_nose_right_yaw_is_positive_in_ned():
    # Turning nose-right (clockwise seen from above) is a negative rotation about z-up ...
    yaw_rate_flu = (0.0, 0.0, -0.4)
    # ... and a positive rotation about z-down (FRD), as MAVLink reports it.
    assert frames.flu_to_frd(yaw_rate_flu)[2] == 0.4
    heading_east_nwu = (0.0, 0.0, -math.pi / 2)
    assert math.isclose(frames.euler_flip(heading_east_nwu)[2], math.pi / 2)


def test_flip_is_an_involution():
    rng = random.Random(1)
    for _ in range(100):
        v = (rng.uniform(-5, 5), rng.uniform(-5, 5), rng.uniform(-5, 5))
        assert frames.vec_flip(frames.vec_flip(v)) == v
        eta = (rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-3, 3))
        back = frames.euler_flip(frames.euler_flip(eta))
        assert all(math.isclose(a, b, abs_tol=1e-12) for a, b in zip(back, eta, strict=True))


def test_euler_and_quaternion_flips_describe_the_same_rotation():
    """R_ned = T R_nwu T with T = diag(1, −1, −1): check both formulas against the matrix."""
    rng = random.Random(2)
    t = (1.0, -1.0, -1.0)
    for _ in range(50):
        eta = (rng.uniform(-1, 1), rng.uniform(-1.2, 1.2), rng.uniform(-3, 3))
        r = _rot_zyx(*eta)
        expected = [[t[i] * r[i][j] * t[j] for j in range(3)] for i in range(3)]
        from_euler = _rot_zyx(*frames.euler_flip(eta))
        from_quat = _quat_to_rot(frames.quat_flip(_euler_to_quat(*eta)))
        for i in range(3):
            for j in range(3):
                assert math.isclose(from_euler[i][j], expected[i][j], abs_tol=1e-12)
                assert math.isclose(from_quat[i][j], expected[i][j], abs_tol=1e-12)


def test_wrap_pi_range():
    for a in (-10.0, -math.pi, 0.0, math.pi, 7.0):
        w = frames.wrap_pi(a)
        assert -math.pi <= w < math.pi
        assert math.isclose(math.sin(w), math.sin(a), abs_tol=1e-12)


def test_the_rotation_forms_agree_and_the_plants_inline_form_is_the_matrix_one():
    """Matrix, cross-product and Euler forms are one rotation (to rounding); RigidBody._f's
    inlined R(q) T is bit for bit `rotate_to_world`."""
    from vehicle_sim.rigid_body import RigidBody

    rnd = random.Random(3)
    body = RigidBody(1.0, 0.0, (1.0, 1.0, 1.0))
    for _ in range(200):
        eta = (rnd.uniform(-1.5, 1.5), rnd.uniform(-1.5, 1.5), rnd.uniform(-3.1, 3.1))
        q = frames.euler_to_quat(*eta)
        v = (rnd.uniform(-5, 5), rnd.uniform(-5, 5), rnd.uniform(-5, 5))
        w = frames.rotate_to_world(*q, *v)
        assert frames.quat_rotate(q, v) == pytest.approx(w, abs=1e-12)
        assert frames.rotate_to_body(*q, *w) == pytest.approx(v, abs=1e-12)
        assert frames.quat_rotate_inverse(q, w) == pytest.approx(v, abs=1e-12)
        assert frames.euler_world_to_body(eta, w) == pytest.approx(v, abs=1e-12)
        d = body.derivative([0.0] * 3 + [0.0] * 3 + list(q) + [0.0] * 3, (*v, 0.0, 0.0, 0.0),
                            (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.0)
        assert d[3:6] == w  # m = 1, g = 0: υ̇ = R(q) T exactly
