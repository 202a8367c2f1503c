"""Global (WGS84 latitude, longitude, altitude) ↔ local NWU around a geodetic origin.

Method: the exact local tangent plane (ENU) of the WGS84 ellipsoid at the origin, through ECEF
(`simlink.geodesy`), then re-labelled to the project's internal NWU frame (x north, y west,
z up). It is exact, not a flat-earth approximation: a round trip global → local → global returns
the input to well below a millimetre anywhere within tens of kilometres (tested). What it means
physically: the local frame is a flat plane touching the ellipsoid at the origin, like the
simulator's flat world, so a point at constant altitude d metres away lies d²/(2R) below the
plane's z (0.8 mm at 100 m, 7.8 cm at 1 km). Altitudes are treated as WGS84 ellipsoidal heights;
no geoid model is applied, so "AMSL" on MAVLink means height above the ellipsoid in this SITL
(it is consistent in both directions).

In the contract because the autopilot and a ground station (goals in metres from home) must
convert alike. Not a hot path (telemetry and mission upload rates).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from simlink.geodesy import ecef_to_geodetic, geodetic_to_ecef

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class GeoOrigin:
    """The geodetic point where the local frame's origin (0, 0, 0) sits; altitude in metres."""

    lat: float  # [deg]
    lon: float  # [deg]
    alt: float  # [m], ellipsoidal (used as AMSL in this SITL)
    _ecef: Vec3 = field(init=False, repr=False, compare=False)
    _rot: tuple[float, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        for key, val, lo, hi in (("lat", self.lat, -90.0, 90.0), ("lon", self.lon, -180.0, 180.0)):
            if not (math.isfinite(val) and lo <= val <= hi):
                raise ValueError(f"geodetic origin {key}={val!r} out of range [{lo}, {hi}] deg")
        if not math.isfinite(self.alt):
            raise ValueError(f"geodetic origin alt={self.alt!r} is not finite")
        object.__setattr__(self, "_ecef", geodetic_to_ecef(self.lat, self.lon, self.alt))
        la, lo_ = math.radians(self.lat), math.radians(self.lon)
        sl, cl, so, co = math.sin(la), math.cos(la), math.sin(lo_), math.cos(lo_)
        # Rows: east, north, up unit vectors in ECEF.
        object.__setattr__(
            self, "_rot", (-so, co, 0.0, -sl * co, -sl * so, cl, cl * co, cl * so, sl)
        )

    # ---- global → local ---------------------------------------------------------------------
    def to_local(self, lat: float, lon: float, alt: float) -> Vec3:
        """(lat°, lon°, alt m) → local NWU (x north, y west, z up) [m]."""
        x, y, z = geodetic_to_ecef(lat, lon, alt)
        dx, dy, dz = x - self._ecef[0], y - self._ecef[1], z - self._ecef[2]
        r = self._rot
        e = r[0] * dx + r[1] * dy + r[2] * dz
        n = r[3] * dx + r[4] * dy + r[5] * dz
        u = r[6] * dx + r[7] * dy + r[8] * dz
        return (n, -e, u)

    def to_local_ned(self, lat: float, lon: float, alt: float) -> Vec3:
        n, w, u = self.to_local(lat, lon, alt)
        return (n, -w, -u)

    # ---- local → global ---------------------------------------------------------------------
    def to_global(self, x: float, y: float, z: float) -> Vec3:
        """Local NWU [m] → (lat°, lon°, alt m)."""
        e, n, u = -y, x, z
        r = self._rot
        # ECEF offset = Rᵀ (e, n, u)
        dx = r[0] * e + r[3] * n + r[6] * u
        dy = r[1] * e + r[4] * n + r[7] * u
        dz = r[2] * e + r[5] * n + r[8] * u
        return ecef_to_geodetic(self._ecef[0] + dx, self._ecef[1] + dy, self._ecef[2] + dz)

    def ned_to_global(self, north: float, east: float, down: float) -> Vec3:
        return self.to_global(north, -east, -down)


def nwu_to_ned(p: Vec3) -> Vec3:
    """Local NWU ↔ NED (the same flip both ways; see simlink.frames)."""
    return (p[0], -p[1], -p[2])
