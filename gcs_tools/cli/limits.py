"""Vehicle limits the CLI checks before it commands: read from the connected vehicle's own
parameters, so the ground station never disagrees with the vehicle it flies."""

from __future__ import annotations

import math

from gcs_tools.cli.common import CliError
from gcs_tools.client import GcsError, VehicleClient

#: The vehicle's altitude limits above home, in the order they are tried: the mission altitude
#: limit (items above it are refused at upload) and the geofence ceiling (0 = off).
ALTITUDE_PARAMS = ("MIS_ALT_MAX", "GF_MAX_VER_DIST")


def altitude_limit(c: VehicleClient) -> tuple[float, str] | None:
    """(the lowest altitude limit above home [m] set on the vehicle, its parameter), or None if
    the vehicle has none of `ALTITUDE_PARAMS` (another autopilot: its own checks decide)."""
    best: tuple[float, str] | None = None
    for name in ALTITUDE_PARAMS:
        try:
            v = c.param_get(name)
        except GcsError:
            continue
        if math.isfinite(v) and v > 0 and (best is None or v < best[0]):
            best = (v, name)
    return best


def check_altitude(c: VehicleClient, alt: float, what: str) -> None:
    """CliError unless 0 < `alt` ≤ the vehicle's altitude limit (metres above home)."""
    lim = altitude_limit(c)
    if lim is not None and not alt <= lim[0]:
        raise CliError(f"{what} must be in (0, {lim[0]:g}] m above home (the vehicle's "
                       f"{lim[1]}), got {alt}")
