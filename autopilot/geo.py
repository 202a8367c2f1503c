"""Global ↔ local NWU for the autopilot: the contract's (`simlink.geo`, `simlink.geodesy`), which
the simulator's GPS and the ground station use too (docs/frames.md); named here for the
onboard modules."""

from __future__ import annotations

from simlink.geo import GeoOrigin, nwu_to_ned
from simlink.geodesy import (
           DEG_E7,
           E2,
           A,
           B,
           F,
           deg_e7,
           ecef_to_geodetic,
           from_deg_e7,
           geodetic_to_ecef,
)

__all__ = ["A", "B", "DEG_E7", "E2", "F", "GeoOrigin", "deg_e7", "ecef_to_geodetic", "from_deg_e7",
           "geodetic_to_ecef", "nwu_to_ned"]
