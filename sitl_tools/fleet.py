"""Several vehicles from one `coax-sitl` (``--count N --spacing M``): their instances and homes.

Why each vehicle gets a home of its own rather than one home and an initial offset: the
simulator starts its vehicle at its home and the autopilot's global positions are relative to
it (simlink/home.py), so a vehicle placed M metres east is a vehicle whose home is M metres east;
QGroundControl then shows them side by side, as PX4's multi-vehicle SITL does.
"""

from __future__ import annotations

from dataclasses import dataclass

from autopilot.geo import GeoOrigin
from simlink.home import Home
from simlink.ports import MAX_INSTANCE, Endpoints, check_instance, endpoints

MAX_SPACING_M = 1000.0


@dataclass(frozen=True, slots=True)
class FleetVehicle:
    """One vehicle of the set: its ports and sysid, and its home (``LAT,LON,ALT`` text)."""

    ep: Endpoints
    home: str


def fleet(first: int, count: int, spacing: float, home: Home,
          gcs_port: int | None = None, api_port: int | None = None) -> list[FleetVehicle]:
    """Instances first .. first + count − 1, vehicle k placed k · spacing metres east of `home`
    (the first one at home); ValueError with one line for a set beyond the port map."""
    check_instance(first)
    if not isinstance(count, int) or count < 1:
        raise ValueError(f"--count must be an integer ≥ 1, got {count!r}")
    if first + count - 1 > MAX_INSTANCE:
        raise ValueError(f"--count {count} from --instance {first} needs instances up to "
                         f"{first + count - 1}; PX4's port map ends at {MAX_INSTANCE}")
    if not (0.0 <= spacing <= MAX_SPACING_M):
        raise ValueError(f"--spacing must be in [0, {MAX_SPACING_M:g}] m, got {spacing}")
    origin = GeoOrigin(*home)
    out = []
    for k in range(count):
        lat, lon, _ = origin.ned_to_global(0.0, k * spacing, 0.0)
        text = ",".join(f"{v:.10g}" for v in (lat, lon, home[2]))  # same ground altitude
        out.append(FleetVehicle(endpoints(first + k, gcs_port, api_port), text))
    return out
