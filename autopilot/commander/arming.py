"""Arming: the pre-arm checks (a list of small checks, each saying why arming would be refused
now), arming and disarming, and home (set at arming unless commanded).

Arming is refused with every reason at once (the ground station shows them all), in the list's
order, and while a failsafe condition holds (the last check asks the failsafe supervisor). A
new check is a new class added to `ARMING_CHECKS`.
"""

from __future__ import annotations

import logging
import math
from typing import Any

from autopilot.geo import GeoOrigin
from autopilot.params import ParamRegistry
from autopilot.sensors import SensorInput

from .common import SEV_CRIT, SEV_WARN, Vec3, finite3
from .core import CommanderCore
from .failsafe_supervisor import FailsafeSupervisor
from .ground import Ground
from .land_detector import LandDetectorConfig
from .modes import FlightMode
from .settings import Home
from .types import CommandResult

log = logging.getLogger(__name__)


class ArmingState:
    """What the checks read, taken when arming is asked for (or the refusals are polled)."""

    __slots__ = ("t", "params", "link_ok", "meas", "ticked", "landing_cfg", "home", "origin",
                 "battery", "supervisor", "sticks_missing")

    def __init__(self, t: float, params: ParamRegistry, link_ok: bool, meas: SensorInput | None,
                 ticked: bool, landing_cfg: LandDetectorConfig, home: Vec3 | None, origin: GeoOrigin | None,
                 battery: float, supervisor: FailsafeSupervisor, sticks_missing: bool = False) -> None:
        self.t = t
        self.params = params
        self.link_ok = link_ok
        self.meas = meas
        self.ticked = ticked
        self.landing_cfg = landing_cfg
        self.home = home
        self.origin = origin
        self.battery = battery
        self.supervisor = supervisor
        self.sticks_missing = sticks_missing  # the mode flies the sticks and there are none

    def height(self) -> float:
        """Height above home (or above the first measured position when there is no home)."""
        m = self.meas
        if m is None:
            return 0.0
        return m.pos[2] - (self.home[2] if self.home is not None else 0.0)


class ArmingCheck:
    """One pre-arm check: `reasons` says why it fails (empty: it passes)."""

    def reasons(self, s: ArmingState, out: list[str]) -> None:
        """Append why arming is refused (the checks before it appended theirs)."""


class LinkHealthy(ArmingCheck):
    def reasons(self, s: ArmingState, out: list[str]) -> None:
        if not s.link_ok:
            out.append("simulator link not healthy")


class MeasurementFresh(ArmingCheck):
    def reasons(self, s: ArmingState, out: list[str]) -> None:
        m = s.meas
        g = s.params.get_float
        if m is None or not s.ticked:
            out.append("measurement stale: none received")
        elif not (finite3(m.pos) and finite3(m.vel) and finite3(m.euler)):
            out.append("measurement stale: not finite")
        elif s.t - m.t > g("COM_MEAS_TMO"):
            out.append(f"measurement stale: {s.t - m.t:.3f} s old > COM_MEAS_TMO {g('COM_MEAS_TMO'):g} s")


class Level(ArmingCheck):
    def reasons(self, s: ArmingState, out: list[str]) -> None:
        m = s.meas
        g = s.params.get_float
        if m is not None and finite3(m.euler):
            tilt = max(abs(m.euler[0]), abs(m.euler[1]))
            if tilt > g("COM_ARM_TILT"):
                out.append(f"vehicle not level: tilt {tilt:.2f} rad > COM_ARM_TILT {g('COM_ARM_TILT'):g} rad")


class Landed(ArmingCheck):
    def reasons(self, s: ArmingState, out: list[str]) -> None:
        m = s.meas
        if m is not None and finite3(m.vel) and finite3(m.pos):
            c = s.landing_cfg
            moving = abs(m.vel[2]) >= c.vz_max or math.hypot(m.vel[0], m.vel[1]) >= c.vxy_max
            high = s.home is not None and s.height() >= c.alt_max
            if moving or high:
                out.append("not landed: vehicle moving or above the ground")


class EstimatorReady(ArmingCheck):
    def reasons(self, s: ArmingState, out: list[str]) -> None:
        es: Any = s.supervisor.est_status
        if es is not None:
            why = es.not_ready_reason()
            if why:
                out.append(why)


class HomePossible(ArmingCheck):
    def reasons(self, s: ArmingState, out: list[str]) -> None:
        if s.home is None and s.origin is None:
            out.append("no home: no geodetic origin to place home")


class ManualControlPresent(ArmingCheck):
    """PX4's mode check: a mode that flies the sticks does not arm without them."""

    def reasons(self, s: ArmingState, out: list[str]) -> None:
        if s.sticks_missing:
            out.append("No manual control input")


class FailsafeClear(ArmingCheck):
    def reasons(self, s: ArmingState, out: list[str]) -> None:
        out.extend(failsafe_refusals(s.supervisor, s.t, s.battery, s.meas, s.home))


def failsafe_refusals(sup: FailsafeSupervisor, t: float, battery: float, meas: SensorInput | None,
                      home: Vec3 | None) -> list[str]:
    """Arming is refused while a failsafe condition holds (the check `FailsafeClear`)."""
    out: list[str] = []
    if sup.terminated_by:
        out.append(sup.termination_refusal())
    g = sup.params.get_float
    b = battery
    if math.isfinite(b) and b < g("BAT_LOW_THR"):
        out.append(f"battery low: {100 * b:.0f} % < BAT_LOW_THR {100 * g('BAT_LOW_THR'):g} %")
    if (sup.gcs_seen and t - sup.gcs_t > g("COM_DL_LOSS_T")
            and int(sup.params.get("NAV_DLL_ACT")) != 0):  # 0: the GCS-loss check is off
        out.append(f"GCS link lost: no GCS heartbeat for {t - sup.gcs_t:.1f} s")
    if meas is not None and finite3(meas.pos):
        why = sup.fence.violation(meas.pos, sup.fence_home(home, meas), sup.fence_limits())
        if why is not None:
            out.append(f"outside the geofence: {why}")
    if sup.monitor.state["meas_loss"].active and not any(r.startswith("measurement") for r in out):
        out.append("measurement lost")
    return out


ARMING_CHECKS: tuple[ArmingCheck, ...] = (LinkHealthy(), MeasurementFresh(), Level(), Landed(),
                                          EstimatorReady(), HomePossible(), ManualControlPresent(),
                                          FailsafeClear())


def arming_refusals(s: ArmingState, checks: tuple[ArmingCheck, ...] = ARMING_CHECKS) -> list[str]:
    """Every reason arming would be refused now, check by check (empty: ready to arm)."""
    out: list[str] = []
    for c in checks:
        c.reasons(s, out)
    return out


# ---- the commands (Commander's arm, disarm, set_home call these) ------------------------------
def refusals(c: CommanderCore) -> list[str]:
    """Reasons arming would be refused now (empty: ready to arm): arming.ARMING_CHECKS."""
    return arming_refusals(ArmingState(c.t, c.params, c.link_ok, c.meas, c.ticked, c.ground.detector.cfg,
                                       c.home_state.pos, c.origin, c.battery, c.supervisor,
                                       c.flies_sticks() and c.manual.current(c.t) is None))


def arm(c: CommanderCore, force: bool = False) -> CommandResult:
    """Arm the motors (idle). Refused with the reasons unless `force`; a forced arming in
    the air flies on from where the vehicle is."""
    if c.ground.armed:
        return CommandResult.ok("already armed")
    if c.supervisor.terminated_by:  # latched: not even a forced arming (PX4 needs a reboot too)
        text = "Arming denied: " + c.supervisor.termination_refusal()
        c.event(text, SEV_CRIT)
        return CommandResult.denied(text)
    reasons = refusals(c)
    if reasons and not force:
        text = "Arming denied: " + "; ".join(reasons)
        c.event(text, SEV_CRIT)
        return CommandResult.denied(text)
    if reasons:
        c.event("Arming forced despite: " + "; ".join(reasons), SEV_WARN)
    m = c.meas
    if m is not None and finite3(m.pos) and not c.home_state.by_command:
        c.set_home(m.pos, False)
    c.event("Armed")
    cfg = c.ground.detector.cfg
    in_air = (force and m is not None and finite3(m.pos) and finite3(m.vel)
              and (abs(m.vel[2]) >= cfg.vz_max or (c.home_state.pos is not None and c.height() >= cfg.alt_max)))
    c.ground.arm(c.t, in_air)
    if in_air:  # forced arming in the air: fly from here, holding position
        c.restart_reference(keep_motion=True)
        c.start_hold(c.mode if c.mode in (FlightMode.HOLD, FlightMode.POSITION) else FlightMode.HOLD)
        return CommandResult.ok("armed in the air (forced)")
    c.on_ground_armed()
    return CommandResult.ok()


def disarm(c: CommanderCore, force: bool = False) -> CommandResult:
    """Disarm; refused in the air unless `force` (which stops the motors: the vehicle falls)."""
    if not c.ground.armed:
        return CommandResult.ok("already disarmed")
    if c.ground.state == Ground.AIRBORNE and not force:
        return CommandResult.denied("Disarm denied: in the air (land first, or force)")
    c.disarm("Disarmed" + (" (forced)" if force else ""))
    return CommandResult.ok()


def set_home(c: CommanderCore, lat: float | None = None, lon: float | None = None,
             alt_amsl: float | None = None) -> CommandResult:
    """Set home: at the current position (no arguments, or all NaN) or at lat/lon/alt."""
    if not [v for v in (lat, lon, alt_amsl) if v is not None and not math.isnan(v)]:
        if c.meas is None or not finite3(c.meas.pos):
            return CommandResult.rejected("no position to set home at")
        c.set_home(c.meas.pos, True)
        return CommandResult.ok()
    why = Home.check_global(lat, lon, alt_amsl, c.origin)
    if why is not None or lat is None or lon is None or alt_amsl is None or c.origin is None:
        return why or CommandResult.denied("set home needs latitude, longitude and altitude")
    c.set_home(c.origin.to_local(lat, lon, alt_amsl), True)
    return CommandResult.ok()


def set_home_local(c: CommanderCore, pos: Vec3) -> CommandResult:
    why = Home.check_local(pos)
    if why is not None:
        return why
    c.set_home(pos, True)
    return CommandResult.ok()
