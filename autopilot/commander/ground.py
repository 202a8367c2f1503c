"""Ground phases: armed or not, idle on the ground, spool-up, lift-off, touchdown, spool-down,
auto-disarm, and the land detector.

Why: the paper's controller must not run against the ground, and motors should spin up visibly
before lift-off:

    disarmed ──arm──▶ IDLE (spool 0, controller held in reset)
    IDLE ──take-off / mission / offboard──▶ SPOOLUP (spool 0→1 over COM_SPOOLUP_T, still reset)
    SPOOLUP ──▶ AIRBORNE (modes fly; landed state TAKEOFF until the lift-off climb is done)
    AIRBORNE ──land detector──▶ SPOOLDOWN (spool 1→0, reset) ──▶ IDLE ──COM_DISARM_LAND──▶ disarmed

`GroundPhases` owns these fields; the commander calls its methods and applies what `step`
returns (a disarm, a lift-off).
"""

from __future__ import annotations

import logging
import math
from enum import Enum, IntEnum

from autopilot.params import ParamRegistry
from autopilot.sensors import SensorInput

from .common import Vec3, finite3
from .land_detector import LandDetector, LandDetectorConfig

log = logging.getLogger(__name__)

_TICK_PARAMS = ("COM_SPOOLUP_T", "COM_DISARM_LAND", "COM_DISARM_PRFLT")


class Ground(Enum):
    IDLE = "idle"
    SPOOLUP = "spool-up"
    AIRBORNE = "airborne"
    SPOOLDOWN = "spool-down"


class GroundStep(IntEnum):
    """What one ground tick asks of the commander."""

    ON_GROUND = 0  # idle, spooling: nothing to fly
    DISARM = 1  # the auto-disarm timer ran out (`disarm_reason`)
    LIFTOFF = 2  # the spool-up ended: the mode takes over


class GroundPhases:
    """See the module docstring."""

    def __init__(self, params: ParamRegistry) -> None:
        self.params = params
        self.armed = False
        self.state = Ground.IDLE
        self.spool = 0.0
        self._spool_t0 = 0.0
        self.liftoff_z = 0.0  # the lift-off climb's height (NaN: none, the mode flies at once)
        self.climbing = False  # lift-off climb in progress (landed state TAKEOFF)
        self.flown = False  # took off since arming (for the auto-disarm timers)
        self._since = 0.0  # on the ground since (auto-disarm)
        self.disarm_reason = ""
        self.detector = LandDetector()
        self._p: dict[str, float] = {}
        self._refresh()
        params.on_change(None, lambda *_: self._refresh())

    def _refresh(self) -> None:
        g = self.params.get_float
        self.detector.configure(LandDetectorConfig(
            g("LND_VZ_MAX"), g("LND_VXY_MAX"), g("LND_THR_FRAC"), g("LND_ALT_MAX"), g("LND_TRIG_T")
        ))
        self._p = {n: g(n) for n in _TICK_PARAMS}

    @property
    def airborne(self) -> bool:
        return self.armed and self.state == Ground.AIRBORNE

    # ---- transitions the commander asks for ------------------------------------------------
    def arm(self, t: float, in_air: bool) -> None:
        """Armed: idle on the ground, or (a forced arming in the air) flying from here."""
        self.armed = True
        self._since = t
        self.flown = in_air
        self.state = Ground.AIRBORNE if in_air else Ground.IDLE
        self.spool = 1.0 if in_air else 0.0

    def disarm(self) -> None:
        self.armed = False
        self.state = Ground.IDLE
        self.spool = 0.0
        self.climbing = False

    def begin_liftoff(self, t: float, z_target: float | None) -> None:
        """Spool up, then climb to z_target (None: no climb, the mode takes over)."""
        self.state = Ground.SPOOLUP
        self._spool_t0 = t
        self.liftoff_z = math.nan if z_target is None else z_target
        self.climbing = True

    def set_climbing(self, climbing: bool) -> None:
        self.climbing = climbing

    def abort_liftoff(self, t: float) -> None:
        """The mode changed during the spool-up (Hold, Land, ...): do not take off."""
        self.climbing = False
        self.state = Ground.SPOOLDOWN
        self._spool_t0 = t

    def landed_here(self, t: float) -> None:
        """Land asked for on the ground: "landed", COM_DISARM_LAND applies from now."""
        self.flown = True
        self._since = t

    def touchdown(self, t: float) -> None:
        self.state = Ground.SPOOLDOWN
        self._spool_t0 = t
        self.detector.reset()

    def full_spool(self) -> None:
        self.spool = 1.0

    # ---- the tick -------------------------------------------------------------------------
    def step(self, t: float) -> GroundStep:
        """One tick on the ground (not AIRBORNE): the spool ramps and the auto-disarm timer."""
        p = self._p
        T_spool = p["COM_SPOOLUP_T"]
        if self.state == Ground.IDLE:
            self.spool = 0.0
            limit = p["COM_DISARM_LAND"] if self.flown else p["COM_DISARM_PRFLT"]
            if limit >= 0.0 and t - self._since >= limit:
                self.disarm_reason = "Disarmed: " + ("landed" if self.flown else "no take-off") + f" for {limit:g} s"
                return GroundStep.DISARM
            return GroundStep.ON_GROUND
        if self.state == Ground.SPOOLUP:
            self.spool = min(1.0, (t - self._spool_t0) / T_spool)
            if self.spool >= 1.0:
                self.state = Ground.AIRBORNE
                self.flown = True
                return GroundStep.LIFTOFF
            return GroundStep.ON_GROUND
        if self.state == Ground.SPOOLDOWN:
            self.spool = max(0.0, 1.0 - (t - self._spool_t0) / T_spool)
            if self.spool <= 0.0:
                self.state = Ground.IDLE
                self._since = self._spool_t0
        return GroundStep.ON_GROUND

    def touchdown_check(self, t: float, m: SensorInput | None, tick_fin: bool | None, home: Vec3 | None,
                        thrust: float, hover_thrust: float, ref_vz: float, vxy_valid: bool = True) -> bool:
        """The land detector, airborne: True on the tick it decides the vehicle landed
        (`vxy_valid` False: the estimator dead-reckons, the horizontal test is left out)."""
        if m is None or not (tick_fin or (finite3(m.pos) and finite3(m.vel))):
            return False
        if self.climbing:
            self.detector.reset()
            return False
        alt_rel = m.pos[2] - (home[2] if home is not None else 0.0)
        return self.detector.update(t, alt_rel, m.vel, thrust, hover_thrust, m.rates, ref_vz, vxy_valid)
