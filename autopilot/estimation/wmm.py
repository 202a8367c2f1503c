"""The reference magnetic field at home from the World Magnetic Model (WMM2025, NOAA/NCEI and
the British Geological Survey; coefficients as shipped by the `pygeomag` package, its
``wmm/WMM.COF``): declination, inclination and strength that the 3-axis magnetometer fusion
starts its earth-field states from and checks each sample against (docs/estimation.md,
"Heading"), as PX4's EKF2 takes them from its geo-lookup tables at the GPS position.

Not compiled: it runs once per filter start.
"""

from __future__ import annotations

import datetime as _dt
import math
from dataclasses import dataclass
from functools import lru_cache

Vec3 = tuple[float, float, float]


@dataclass(frozen=True, slots=True)
class RefField:
    """The model's field at one place and date."""

    decl_deg: float  # D, east of true north positive
    incl_deg: float  # I, down positive
    strength: float  # F [gauss]
    year: float  # the decimal year it was evaluated for

    @property
    def nwu(self) -> Vec3:
        """The field in the world NWU frame [gauss] (the estimator's world)."""
        d, i, f = math.radians(self.decl_deg), math.radians(self.incl_deg), self.strength
        return (f * math.cos(i) * math.cos(d), -f * math.cos(i) * math.sin(d), -f * math.sin(i))


def decimal_year(when: _dt.datetime | None = None) -> float:
    """The date as a decimal year (UTC now by default)."""
    w = when or _dt.datetime.now(_dt.timezone.utc)
    start = _dt.datetime(w.year, 1, 1, tzinfo=_dt.timezone.utc)
    end = _dt.datetime(w.year + 1, 1, 1, tzinfo=_dt.timezone.utc)
    w = w if w.tzinfo else w.replace(tzinfo=_dt.timezone.utc)
    return w.year + (w - start).total_seconds() / (end - start).total_seconds()


@lru_cache(maxsize=16)
def reference_field(lat_deg: float, lon_deg: float, alt_m: float, year: float | None = None) -> RefField:
    """WMM at (lat, lon, alt above the ellipsoid ≈ MSL here) for `year` (default: today, held
    inside the model's five-year life span)."""
    from pygeomag import GeoMag  # (imported here: the estimator's module loads without it)

    gm = GeoMag()
    lo, hi = gm.life_span
    y = decimal_year() if year is None else year
    y = min(max(y, lo), hi - 1e-6)
    r = gm.calculate(glat=lat_deg, glon=lon_deg, alt=alt_m * 1e-3, time=y)
    return RefField(float(r.d), float(r.i), float(r.f) * 1e-5, y)  # nT → gauss
