"""Global ↔ local NWU conversion around a geodetic origin."""

from __future__ import annotations

import math

import pytest

from autopilot.geo import GeoOrigin, deg_e7, ecef_to_geodetic, from_deg_e7, geodetic_to_ecef

ORIGIN = GeoOrigin(47.397742, 8.545594, 488.0)


def test_origin_maps_to_zero():
    assert ORIGIN.to_local(47.397742, 8.545594, 488.0) == pytest.approx((0, 0, 0), abs=1e-6)


def test_axes_north_west_up():
    n = ORIGIN.to_local(47.397742 + 1e-4, 8.545594, 488.0)
    e = ORIGIN.to_local(47.397742, 8.545594 + 1e-4, 488.0)
    u = ORIGIN.to_local(47.397742, 8.545594, 498.0)
    assert n[0] > 11.0 and abs(n[1]) < 1e-6  # north is +x
    assert e[1] < -7.0 and abs(e[0]) < 1e-4  # east is −y (NWU); meridians converge slightly
    assert u == pytest.approx((0, 0, 10.0), abs=1e-6)
    ned = ORIGIN.to_local_ned(47.397742, 8.545594 + 1e-4, 498.0)
    assert ned[1] > 7.0 and ned[2] == pytest.approx(-10.0, abs=1e-3)


def test_scale_matches_wgs84_radii():
    # arc of 1e-3° latitude at 47.4°, 488 m up: (M + h)·Δφ, M = a(1−e²)/(1−e² sin²φ)^1.5
    a, f = 6378137.0, 1 / 298.257223563
    e2 = f * (2 - f)
    s = math.sin(math.radians(47.397742))
    m_rad = a * (1 - e2) / (1 - e2 * s * s) ** 1.5
    n = ORIGIN.to_local(47.397742 + 1e-3, 8.545594, 488.0)[0]
    assert n == pytest.approx((m_rad + 488.0) * math.radians(1e-3), rel=1e-6)


@pytest.mark.parametrize("x,y,z", [(0.0, 0.0, 0.0), (100.0, -250.0, 30.0), (-5000.0, 20000.0, 500.0)])
def test_round_trip_local_global(x, y, z):
    g = ORIGIN.to_global(x, y, z)
    assert ORIGIN.to_local(*g) == pytest.approx((x, y, z), abs=1e-4)


def test_round_trip_ecef():
    for lat, lon, h in ((0.0, 0.0, 0.0), (47.4, 8.5, 488.0), (-33.9, 151.2, 50.0), (89.0, -170.0, 1e3)):
        back = ecef_to_geodetic(*geodetic_to_ecef(lat, lon, h))
        assert back[:2] == pytest.approx((lat, lon), abs=1e-9)
        assert back[2] == pytest.approx(h, abs=1e-4)


def test_flat_plane_drop_documented():
    # constant altitude 1 km away lies d²/(2R) below the tangent plane (≈ 7.8 cm)
    g = ORIGIN.to_global(1000.0, 0.0, 0.0)
    drop = g[2] - ORIGIN.alt
    assert 0.06 < drop < 0.10


def test_deg_e7_and_validation():
    assert deg_e7(47.397742) == 473977420
    assert from_deg_e7(473977420) == pytest.approx(47.397742)
    with pytest.raises(ValueError, match="lat"):
        GeoOrigin(91.0, 0.0, 0.0)
