"""Two small owners the modes read: home (set at arming unless commanded; its geodetic form
cached, since telemetry asks every tick) and the speed settings (DO_CHANGE_SPEED) that shape
every trajectory's limits.
"""

from __future__ import annotations

import logging
import math

from autopilot.geo import GeoOrigin
from autopilot.guidance import Limits
from autopilot.params import ParamRegistry

from . import parameters as P
from .common import SEV_INFO, SEV_WARN, Vec3, finite3
from .types import CommandResult

log = logging.getLogger(__name__)


class Home:
    """Home in the local NWU frame, and whether a command placed it (arming then keeps it)."""

    def __init__(self) -> None:
        self.pos: Vec3 | None = None
        self.by_command = False
        self._global: Vec3 | None = None
        self._global_key: tuple[Vec3, GeoOrigin] | None = None

    def set(self, pos: Vec3, by_command: bool) -> None:
        self.pos = (float(pos[0]), float(pos[1]), float(pos[2]))
        if by_command:
            self.by_command = True

    def global_pos(self, origin: GeoOrigin | None) -> Vec3 | None:
        """Home as (lat°, lon°, alt m); cached."""
        if self.pos is None or origin is None:
            return None
        key = (self.pos, origin)
        if self._global_key != key:
            self._global_key = key
            self._global = origin.to_global(*self.pos)
        return self._global

    def describe(self, origin: GeoOrigin | None) -> str:
        hg = self.global_pos(origin)
        return f"{hg[0]:.7f}, {hg[1]:.7f}, {hg[2]:.2f} m" if hg else f"{self.pos}"

    @staticmethod
    def check_global(lat: float | None, lon: float | None, alt_amsl: float | None,
                     origin: GeoOrigin | None) -> CommandResult | None:
        """Why a commanded global home is refused (None: place it)."""
        vals = [v for v in (lat, lon, alt_amsl) if v is not None and not math.isnan(v)]
        if lat is None or lon is None or alt_amsl is None or len(vals) != 3:
            return CommandResult.denied("set home needs latitude, longitude and altitude")
        if origin is None:
            return CommandResult.denied("no geodetic origin: cannot place a global home")
        if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0 and math.isfinite(alt_amsl)):
            return CommandResult.denied(f"home {lat}, {lon}, {alt_amsl} out of range")
        return None

    @staticmethod
    def check_local(pos: Vec3) -> CommandResult | None:
        return None if finite3(pos) else CommandResult.denied(f"home {pos} not finite")


class SpeedSettings:
    """The speeds set by DO_CHANGE_SPEED (None: the parameter's default)."""

    def __init__(self) -> None:
        self.xy: float | None = None
        self.up: float | None = None
        self.dn: float | None = None

    def limits(self, params: ParamRegistry, climb: float | None = None, descent: float | None = None) -> Limits:
        return P.limits_from(params, v_xy=self.xy, v_up=climb if climb is not None else self.up,
                             v_down=descent if descent is not None else self.dn)

    def change(self, params: ParamRegistry, speed: float, speed_type: int,
               events: list[tuple[str, int]]) -> CommandResult:
        """DO_CHANGE_SPEED: speed_type 0/1 horizontal, 2 climb, 3 descent; −1 keep, −2 default.
        What to announce is appended to `events`."""
        st = int(speed_type)
        if st not in (0, 1, 2, 3):
            return CommandResult.denied(f"speed type {speed_type} not 0..3")
        if speed == -1.0:
            return CommandResult.ok("speed unchanged")
        g = params.get_float
        top = {0: g("MPC_XY_VEL_MAX"), 1: g("MPC_XY_VEL_MAX"), 2: g("MPC_Z_VEL_MAX_UP"),
               3: g("MPC_Z_VEL_MAX_DN")}[st]
        default = speed == -2.0
        if not default and not (math.isfinite(speed) and speed >= 0.05):
            return CommandResult.denied(f"speed {speed} m/s below 0.05 m/s")
        if not default and speed > top:
            # PX4 clamps a cruise speed above the maximum (it does not refuse it): so do we
            events.append((f"Speed {speed:g} m/s above the maximum: {top:g} m/s", SEV_WARN))
            speed = top
        val = None if default else float(speed)
        if st in (0, 1):
            self.xy = val
        elif st == 2:
            self.up = val
        else:
            self.dn = val
        events.append((f"Speed {'default' if default else f'{speed:g} m/s'} "
                       f"({['air', 'ground', 'climb', 'descent'][st]})", SEV_INFO))
        return CommandResult.ok()
