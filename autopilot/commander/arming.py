"""Pre-arm checks, arming and disarming, and home (set at arming unless commanded).

Arming is refused with every reason at once (the ground station shows them all), and while a
failsafe condition holds; a forced arming in the air flies on from where the vehicle is.
"""

from __future__ import annotations

import logging
import math

from .common import SEV_CRIT, SEV_WARN, Vec3, finite3
from .modes import FlightMode
from .state import Ground, Phase
from .tasks import FlightTasks
from .types import CommandResult

log = logging.getLogger(__name__)


class Arming(FlightTasks):
    """Arming, disarming and home (a part of the commander's chain: state.py)."""

    @property
    def home(self) -> Vec3 | None:
        return self._home

    def arming_refusals(self) -> list[str]:
        """Reasons arming would be refused now (empty: ready to arm)."""
        out: list[str] = []
        g = self.params.get_float
        if not self._link_ok:
            out.append("simulator link not healthy")
        m = self._meas
        if m is None or not self._ticked:
            out.append("measurement stale: none received")
        elif not (finite3(m.pos) and finite3(m.vel) and finite3(m.euler)):
            out.append("measurement stale: not finite")
        elif self._t - m.t > g("COM_MEAS_TMO"):
            out.append(f"measurement stale: {self._t - m.t:.3f} s old > COM_MEAS_TMO {g('COM_MEAS_TMO'):g} s")
        if m is not None and finite3(m.euler):
            tilt = max(abs(m.euler[0]), abs(m.euler[1]))
            if tilt > g("COM_ARM_TILT"):
                out.append(f"vehicle not level: tilt {tilt:.2f} rad > COM_ARM_TILT {g('COM_ARM_TILT'):g} rad")
        if m is not None and finite3(m.vel) and finite3(m.pos):
            c = self._detector.cfg
            moving = abs(m.vel[2]) >= c.vz_max or math.hypot(m.vel[0], m.vel[1]) >= c.vxy_max
            high = self._home is not None and self._height() >= c.alt_max
            if moving or high:
                out.append("not landed: vehicle moving or above the ground")
        es = self._supervisor.est_status
        if es is not None:
            why = es.not_ready_reason()
            if why:
                out.append(why)
        if self._home is None and self.origin is None:
            out.append("no home: no geodetic origin to place home")
        out.extend(self._failsafe_refusals())
        return out

    def _failsafe_refusals(self) -> list[str]:
        """Arming is refused while a failsafe condition holds (failsafe_supervisor.py)."""
        return self._supervisor.refusals(self._t, self._battery, self._meas, self._home)

    def _termination_refusal(self) -> str:
        return self._supervisor.termination_refusal()

    def arm(self, force: bool = False) -> CommandResult:
        """Arm the motors (idle). Refused with the reasons unless `force`."""
        if self._armed:
            return CommandResult.ok("already armed")
        if self._supervisor.terminated_by:  # latched: not even a forced arming (PX4 needs a reboot too)
            text = "Arming denied: " + self._termination_refusal()
            self._event(text, SEV_CRIT)
            return CommandResult.denied(text)
        reasons = self.arming_refusals()
        if reasons and not force:
            text = "Arming denied: " + "; ".join(reasons)
            self._event(text, SEV_CRIT)
            return CommandResult.denied(text)
        if reasons:
            self._event("Arming forced despite: " + "; ".join(reasons), SEV_WARN)
        self._armed = True
        self._flown = False
        self._ground_since = self._t
        if self._meas is not None and finite3(self._meas.pos) and not self._home_by_command:
            self._set_home_local(self._meas.pos, announce=True)
        self._event("Armed")
        c = self._detector.cfg
        m = self._meas
        in_air = (
            force and m is not None and finite3(m.pos) and finite3(m.vel)
            and (abs(m.vel[2]) >= c.vz_max or (self._home is not None and self._height() >= c.alt_max))
        )
        if in_air:
            # forced arming in the air: fly from here, holding position
            self._ground = Ground.AIRBORNE
            self._spool = 1.0
            self._ref = self._ref_at_measurement(keep_motion=True)
            self._flown = True
            self._start_hold(self._mode if self._mode in (FlightMode.HOLD, FlightMode.POSITION) else FlightMode.HOLD)
            return CommandResult.ok("armed in the air (forced)")
        self._ground = Ground.IDLE
        self._spool = 0.0
        self._on_ground_armed()
        return CommandResult.ok()

    def disarm(self, force: bool = False) -> CommandResult:
        """Disarm; refused in the air unless `force` (which stops the motors: the vehicle falls)."""
        if not self._armed:
            return CommandResult.ok("already disarmed")
        if self._ground == Ground.AIRBORNE and not force:
            return CommandResult.denied("Disarm denied: in the air (land first, or force)")
        self._disarm("Disarmed" + (" (forced)" if force else ""))
        return CommandResult.ok()

    def _disarm(self, text: str) -> None:
        self._blind = None
        self._open_loop = None
        self._fs_rank = 0.0
        self._fs_mode = None
        self._armed = False
        self._ground = Ground.IDLE
        self._spool = 0.0
        self._climbing = False
        self._traj = None
        self._phase = Phase.NONE
        self._event(text)

    def _set_home_local(self, pos: Vec3, announce: bool = True) -> None:
        self._home = (float(pos[0]), float(pos[1]), float(pos[2]))
        if announce:
            hg = self.home_global()
            where = f"{hg[0]:.7f}, {hg[1]:.7f}, {hg[2]:.2f} m" if hg else f"{self._home}"
            self._event(f"Home set: {where}")

    def set_home(self, lat: float | None = None, lon: float | None = None,
                 alt_amsl: float | None = None) -> CommandResult:
        """Set home: at the current position (no arguments, or all NaN) or at lat/lon/alt."""
        vals = [v for v in (lat, lon, alt_amsl) if v is not None and not math.isnan(v)]
        if not vals:
            if self._meas is None or not finite3(self._meas.pos):
                return CommandResult.rejected("no position to set home at")
            self._set_home_local(self._meas.pos)
            self._home_by_command = True
            return CommandResult.ok()
        if lat is None or lon is None or alt_amsl is None or len(vals) != 3:
            return CommandResult.denied("set home needs latitude, longitude and altitude")
        if self.origin is None:
            return CommandResult.denied("no geodetic origin: cannot place a global home")
        if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0 and math.isfinite(alt_amsl)):
            return CommandResult.denied(f"home {lat}, {lon}, {alt_amsl} out of range")
        self._set_home_local(self.origin.to_local(lat, lon, alt_amsl))
        self._home_by_command = True
        return CommandResult.ok()

    def set_home_local(self, pos: Vec3) -> CommandResult:
        if not finite3(pos):
            return CommandResult.denied(f"home {pos} not finite")
        self._set_home_local(pos)
        self._home_by_command = True
        return CommandResult.ok()
