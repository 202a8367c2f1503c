"""WGS84 geodesy, once for every side: geodetic ↔ ECEF and the MAVLink degE7 integers.

Why in the contract: the simulator's GPS turns local positions into latitude and longitude
(`vehicle_sim.geodesy`), the autopilot turns them back (`autopilot.geo`) and a ground station
converts goals for both; one implementation keeps the round trip exact. Compiled (setup.py
COMPILED): the simulator's receiver calls `ecef_to_geodetic` at every fix.
"""

from __future__ import annotations

import math
from typing import Final

Vec3 = tuple[float, float, float]

# WGS84
A: Final = 6378137.0  # semi-major axis [m]
F: Final = 1.0 / 298.257223563
E2: Final = F * (2.0 - F)  # first eccentricity squared
B: Final = A * (1.0 - F)

DEG_E7: Final = 1e7


def deg_e7(deg: float) -> int:
    """Degrees → MAVLink integer degE7."""
    return int(round(deg * DEG_E7))


def from_deg_e7(value: int | float) -> float:
    return float(value) / DEG_E7


def geodetic_to_ecef(lat_deg: float, lon_deg: float, h: float) -> Vec3:
    lat = math.radians(lat_deg)
    lon = math.radians(lon_deg)
    sl, cl = math.sin(lat), math.cos(lat)
    n = A / math.sqrt(1.0 - E2 * sl * sl)  # prime-vertical radius of curvature
    return ((n + h) * cl * math.cos(lon), (n + h) * cl * math.sin(lon), (n * (1.0 - E2) + h) * sl)


def ecef_to_geodetic(x: float, y: float, z: float) -> Vec3:
    """ECEF → (lat°, lon°, h) by the classic fixed-point iteration on latitude.

    Each pass shrinks the error by about e² ≈ 0.0067, so near the surface it reaches 1e-13 rad
    (sub-micrometre) within 6 passes; at most 10, and the height from |z| where cos(lat) ≈ 0
    (on the polar axis p / cos(lat) is 0 / 0).
    """
    lon = math.atan2(y, x)
    p = math.hypot(x, y)
    lat = math.atan2(z, p * (1.0 - E2))
    h = 0.0
    for _ in range(10):
        sl = math.sin(lat)
        n = A / math.sqrt(1.0 - E2 * sl * sl)
        cl = math.cos(lat)
        h = p / cl - n if abs(cl) > 1e-9 else abs(z) - B
        lat_new = math.atan2(z, p * (1.0 - E2 * n / (n + h)))
        done = abs(lat_new - lat) < 1e-14
        lat = lat_new
        if done:
            break
    return (math.degrees(lat), math.degrees(lon), h)
