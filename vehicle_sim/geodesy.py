"""Local NWU position around the home → WGS84 latitude, longitude, altitude (for the simulated GPS).

Method: the home's local tangent plane of the WGS84 ellipsoid, through ECEF (exact, not a
flat-earth approximation), the same convention as the autopilot's global ↔ local conversion
(docs/frames.md: altitudes are ellipsoidal heights, "AMSL" on MAVLink), so a receiver at local
(x, y, z) reports the global point the autopilot maps back to (x, y, z) (tested both ways).
The simulator's world is the flat plane itself: the vehicle at z = 0 and 1 km from home is
7.8 cm above the ellipsoid, as the autopilot's conversion sees it too.
"""

from __future__ import annotations

import math
from typing import Final

Vec3 = tuple[float, float, float]

_A: Final = 6378137.0  # WGS84 semi-major axis [m]
_F: Final = 1.0 / 298.257223563
_E2: Final = _F * (2.0 - _F)  # first eccentricity squared


class LocalToGlobal:
    """Converter for one home (lat°, lon°, alt m): NWU metres → (lat°, lon°, alt m)."""

    __slots__ = ("_o", "_r")

    def __init__(self, lat_deg: float, lon_deg: float, alt: float) -> None:
        lat, lon = math.radians(lat_deg), math.radians(lon_deg)
        sl, cl, so, co = math.sin(lat), math.cos(lat), math.sin(lon), math.cos(lon)
        n = _A / math.sqrt(1.0 - _E2 * sl * sl)  # prime-vertical radius of curvature
        self._o = ((n + alt) * cl * co, (n + alt) * cl * so, (n * (1.0 - _E2) + alt) * sl)
        # ECEF components of the local north, east and up unit vectors
        self._r = ((-sl * co, -sl * so, cl), (-so, co, 0.0), (cl * co, cl * so, sl))

    def __call__(self, pos_nwu: Vec3) -> Vec3:
        nth, wst, up = pos_nwu
        (n0, n1, n2), (e0, e1, e2), (u0, u1, u2) = self._r
        est = -wst
        ox, oy, oz = self._o
        return ecef_to_geodetic(ox + nth * n0 + est * e0 + up * u0,
                                oy + nth * n1 + est * e1 + up * u1,
                                oz + nth * n2 + est * e2 + up * u2)


def ecef_to_geodetic(x: float, y: float, z: float) -> Vec3:
    """ECEF [m] → (lat°, lon°, ellipsoidal height m), fixed-point iteration on the latitude
    (each pass shrinks the error by ≈ e², sub-micrometre after a few passes near the surface)."""
    lon = math.atan2(y, x)
    p = math.hypot(x, y)
    lat = math.atan2(z, p * (1.0 - _E2))
    h = 0.0
    for _ in range(8):
        sl = math.sin(lat)
        n = _A / math.sqrt(1.0 - _E2 * sl * sl)
        h = p / math.cos(lat) - n
        lat = math.atan2(z, p * (1.0 - _E2 * n / (n + h)))
    return math.degrees(lat), math.degrees(lon), h
