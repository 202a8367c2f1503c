"""The geodetic origin (home) that the simulator and the autopilot are both given.

Both processes take ``--home LAT,LON,ALT``; they must parse it the same way (the simulator's
barometer and the autopilot's global positions are relative to it), so the parser lives here.
"""

from __future__ import annotations

Home = tuple[float, float, float]

DEFAULT_HOME: Home = (47.397742, 8.545594, 488.0)  # lat [deg], lon [deg], alt [m AMSL]


def format_home(home: Home = DEFAULT_HOME) -> str:
    """``LAT,LON,ALT`` as the ``--home`` defaults of `coax-sim` and `coax-autopilot` write it:
    ``{:g}``, six significant digits (so the standalone processes' default home is
    47.3977, 8.54559, 488, not `DEFAULT_HOME` exactly; `coax-sitl` passes the full value)."""
    return ",".join(f"{v:g}" for v in home)


def parse_home(text: str) -> Home:
    """``LAT,LON,ALT`` in degrees and metres AMSL, range-checked."""
    parts = text.split(",")
    try:
        lat, lon, alt = (float(p) for p in parts)
    except ValueError:
        raise ValueError(f"--home {text!r}: expected LAT,LON,ALT (degrees, degrees, metres)") from None
    if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0 and -500.0 <= alt <= 10000.0):
        raise ValueError(f"--home {text!r}: lat must be in [-90, 90], lon in [-180, 180], "
                         "alt in [-500, 10000] m")
    return lat, lon, alt
