"""Local NWU position around the home → WGS84 latitude, longitude, altitude (for the simulated GPS).

Method: the home's local tangent plane of the WGS84 ellipsoid, through ECEF (exact, not a
flat-earth approximation; the WGS84 conversions are the contract's, `simlink.geodesy`), the same convention as the autopilot's global ↔ local conversion
(docs/frames.md: altitudes are ellipsoidal heights, "AMSL" on MAVLink), so a receiver at local
(x, y, z) reports the global point the autopilot maps back to (x, y, z) (tested both ways).
The simulator's world is the flat plane itself: the vehicle at z = 0 and 1 km from home is
7.8 cm above the ellipsoid, as the autopilot's conversion sees it too.
"""

from __future__ import annotations

import math

from simlink.geodesy import ecef_to_geodetic, geodetic_to_ecef

Vec3 = tuple[float, float, float]


class LocalToGlobal:
    """Converter for one home (lat°, lon°, alt m): NWU metres → (lat°, lon°, alt m)."""

    __slots__ = ("_o", "_r")

    def __init__(self, lat_deg: float, lon_deg: float, alt: float) -> None:
        lat, lon = math.radians(lat_deg), math.radians(lon_deg)
        sl, cl, so, co = math.sin(lat), math.cos(lat), math.sin(lon), math.cos(lon)
        self._o = geodetic_to_ecef(lat_deg, lon_deg, alt)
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
