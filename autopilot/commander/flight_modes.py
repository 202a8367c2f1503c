"""The flight modes that fly one task: Hold, Position (go-to), Take-off, Land (and the blind
descent), Return, Orbit. Each owns its phase, target and trajectory (mode_base.py); the mission
and offboard modes are in `mission_mode.py` and `offboard_mode.py`.
"""

from __future__ import annotations

import logging
import math

from autopilot.control.types import Reference
from autopilot.geo import GeoOrigin
from autopilot.guidance.orbit import (
    YAW_TO_CENTRE,
    YAW_UNCHANGED,
    orbit_speed_limit,
    plan_orbit,
    replan_speed,
)
from autopilot.sensors import SensorInput

from .blind import BlindConfig, BlindDescent
from .common import SEV_EMERG, SEV_WARN, Vec3, finite3
from .manual_modes import StickFlight, deflected
from .mode_base import Liftoff, Mode, ModeHost, ModeTick, Phase
from .modes import FlightMode
from .types import CommandResult, OrbitState

log = logging.getLogger(__name__)

ORBIT_RADIUS_MIN = 1.0  # [m] smaller radii are raised to this (PX4's minimum)


class HoldMode(Mode):
    """Hold: stop smoothly and hold where the reference is (the base mode's behaviour)."""

    def __init__(self, host: ModeHost) -> None:
        super().__init__(FlightMode.HOLD, host)


class PositionMode(Mode):
    """Position (PX4's POSCTL): the sticks when the pilot has them (manual_modes.py: velocity,
    climb rate, yaw rate; centred, brake and hold), else hold, or fly to a go-to target and hold
    there. A stick moved out of MPC_HOLD_DZ during a go-to takes over from it."""

    def __init__(self, host: ModeHost) -> None:
        super().__init__(FlightMode.POSITION, host)
        self.sticks = StickFlight(host.params, tilt=False)
        self.piloted = False  # the sticks fly (entered with sticks, or taken over by them)

    def activate(self, t: float, from_ref: Reference) -> None:
        self.piloted = self.host.sticks() is not None
        self.sticks.stop()
        if self.piloted:
            self.phase = Phase.LOITER
            self.traj = None
            self.target = None
            if self.host.airborne:
                self.sticks.start(t, from_ref)
        else:
            self.hold_here(t, from_ref)

    def update(self, tick: ModeTick) -> Reference | None:
        inp = self.host.sticks()
        if not self.piloted:
            if inp is None or not deflected(inp, self.host.params.get_float("MPC_HOLD_DZ")):
                traj = self.traj
                return traj.sample(tick.t) if traj is not None else None
            self.piloted = True  # the pilot takes over from the go-to
            self.phase = Phase.LOITER
            self.traj = None
            self.target = None
            self.host.event("Position: sticks take over")
        if not self.sticks.running:
            self.sticks.start(tick.t, tick.ref)
        return self.sticks.step(tick.t, inp)

    def reference(self, t: float) -> Reference | None:
        if self.piloted:
            return self.sticks.step(t, self.host.sticks()) if self.sticks.running else None
        return super().reference(t)

    def stop(self) -> None:
        super().stop()
        self.sticks.stop()

    def liftoff_z(self) -> float | None:
        return self.sticks.liftoff_z(self.host.sticks()) if self.piloted else None

    def lifted_off(self, t: float, ref: Reference, z: float) -> Liftoff:
        self.sticks.start(t, ref)
        return Liftoff.FLY

    def check_target(self, target: Vec3) -> CommandResult | None:
        """Why a go-to target is refused (None: it may be flown)."""
        if not finite3(target):
            return CommandResult.denied(f"go-to denied: target {target} not finite")
        h = self.host
        home = h.home or (0.0, 0.0, 0.0)
        g = h.params.get_float
        d = math.hypot(target[0] - home[0], target[1] - home[1])
        if d > g("MIS_DIST_MAX"):
            return CommandResult.denied(f"go-to denied: {d:.0f} m from home > MIS_DIST_MAX {g('MIS_DIST_MAX'):g} m")
        rel = target[2] - home[2]
        if not (0.0 <= rel <= g("MIS_ALT_MAX")):
            return CommandResult.denied(f"go-to denied: {rel:.1f} m above home not in [0, MIS_ALT_MAX {g('MIS_ALT_MAX'):g}]")
        why = h.target_violation(*target)
        if why is not None:
            return CommandResult.denied(f"go-to denied: target outside the geofence: {why}")
        return None

    @staticmethod
    def global_target(ref: Reference, origin: GeoOrigin, home_amsl: float, lat: float, lon: float,
                      alt: float, relative_alt: bool) -> tuple[CommandResult | None, Vec3]:
        """A global go-to target in the local frame (alt AMSL, or above home if `relative_alt`;
        NaN keeps the current value), or why it is refused."""
        cur = ref.pos
        if math.isnan(lat) or math.isnan(lon):
            cg = origin.to_global(*cur)
            lat, lon = cg[0], cg[1]
        if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0):
            return CommandResult.denied(f"go-to denied: lat/lon {lat}, {lon} out of range"), cur
        if math.isnan(alt):
            loc = origin.to_local(lat, lon, origin.to_global(*cur)[2])
            return None, (loc[0], loc[1], cur[2])
        loc = origin.to_local(lat, lon, alt + home_amsl if relative_alt else alt)
        return None, (loc[0], loc[1], loc[2])

    def goto(self, t: float, ref: Reference, target: Vec3, yaw: float | None) -> None:
        self.piloted = False
        self.sticks.stop()
        self.fly_to(t, ref, target, yaw, Phase.GOTO)


class TakeoffMode(Mode):
    """Take-off: climb to the asked height above home, then hand over to Hold."""

    def __init__(self, host: ModeHost) -> None:
        super().__init__(FlightMode.TAKEOFF, host)
        self.pending_alt: float | None = None  # asked for while disarmed (home is set at arming)

    def check_alt(self, alt_rel: float | None) -> tuple[CommandResult | None, float]:
        """The take-off height above home (None or NaN: MIS_TAKEOFF_ALT), or why it is refused."""
        g = self.host.params.get_float
        if alt_rel is not None and math.isnan(alt_rel):
            alt_rel = None
        alt = g("MIS_TAKEOFF_ALT") if alt_rel is None else float(alt_rel)
        top = g("MIS_ALT_MAX")
        if not (math.isfinite(alt) and 0.3 <= alt <= top):
            return CommandResult.denied(f"take-off altitude {alt} m not in [0.3, {top:g}] m above home"), alt
        ceiling = g("GF_MAX_VER_DIST")
        if ceiling > 0.0 and alt > ceiling:
            return CommandResult.denied(
                f"take-off altitude {alt:g} m above the geofence GF_MAX_VER_DIST {ceiling:g} m"), alt
        return None, alt

    def remember(self, alt: float) -> None:
        self.pending_alt = alt

    def climb(self, t: float, ref: Reference, z: float) -> None:
        self.fly_to(t, ref, (ref.pos[0], ref.pos[1], z), None, Phase.CLIMB)

    def activate(self, t: float, from_ref: Reference) -> None:
        """Entered by `takeoff` (which plans the climb), never by a plain mode change."""

    def liftoff_z(self) -> float | None:
        return self.host.liftoff_z_for(self.pending_alt)

    def lifted_off(self, t: float, ref: Reference, z: float) -> Liftoff:
        self.climb(t, ref, z)
        return Liftoff.CLIMB

    def update(self, tick: ModeTick) -> Reference | None:
        traj = self.traj
        if self.phase is Phase.CLIMB and traj is not None and traj.done(tick.t):
            self.host.event("Take-off complete")
            self.handover = FlightMode.HOLD
            return None
        return self.reference(tick.t)


class LandMode(Mode):
    """Land: descend where the vehicle is; also the blind descent (measurement lost)."""

    def __init__(self, host: ModeHost, hover_thrust: float) -> None:
        super().__init__(FlightMode.LAND, host)
        self._blind_ctl = BlindDescent(hover_thrust)
        self.blind: BlindDescent | None = None  # the blind descent flown (None: none)

    def activate(self, t: float, from_ref: Reference) -> None:
        if self.host.airborne:
            self.descend(t, from_ref)

    def start_blind(self, t: float, last_good: SensorInput | None,
                    gyro_bias: Vec3 = (0.0, 0.0, 0.0)) -> None:
        """Fly down open-loop (blind.py) from the last good measurement's attitude."""
        g = self.host.params.get_float
        euler = last_good.euler if last_good is not None else (0.0, 0.0, 0.0)
        vz = last_good.vel[2] if last_good is not None else 0.0
        cfg = BlindConfig(g("FS_BLIND_THR"), g("FS_BLIND_VZ"), g("LND_VZ_MAX"), g("LND_TRIG_T"))
        self._blind_ctl.start(t, euler, vz, cfg, gyro_bias)
        self.blind = self._blind_ctl
        self.phase = Phase.LANDING
        self.traj = None
        self.target = None

    def announce_blind(self) -> None:
        c = self._blind_ctl.cfg
        self.host.event(f"Blind descent at {100 * c.thr_min:.0f} % hover thrust, {c.vz:g} m/s", SEV_EMERG)

    def blind_step(self, t: float, m: SensorInput) -> tuple[float, float, float, float] | None:
        """One tick of the blind descent: its open-loop demand (None once it has landed)."""
        b = self.blind
        assert b is not None
        ol: tuple[float, float, float, float] | None = b.step(t, m.gyro, m.accel, m.pressure_alt,
                                                              m.baro_fresh)
        if b.landed:
            self.blind = None
            ol = None
        return ol

    def end_blind(self) -> None:
        self.blind = None


class ReturnMode(Mode):
    """Return: climb to RTL_RETURN_ALT above home (if lower), fly home, wait, land."""

    def __init__(self, host: ModeHost) -> None:
        super().__init__(FlightMode.RETURN, host)

    def activate(self, t: float, from_ref: Reference) -> None:
        if self.host.airborne:
            self.start_return(t, from_ref)

    def update(self, tick: ModeTick) -> Reference | None:
        self.return_tick(tick.t, tick.ref)
        return self.reference(tick.t)


class OrbitAsk:
    """A DO_ORBIT request, completed and checked (`OrbitMode.check`)."""

    __slots__ = ("radius", "speed", "behaviour", "angle", "centre")

    def __init__(self, radius: float, speed: float, behaviour: int, angle: float, centre: Vec3) -> None:
        self.radius = radius
        self.speed = speed
        self.behaviour = behaviour
        self.angle = angle
        self.centre = centre


class OrbitMode(Mode):
    """Orbit: fly to, then round, a circle (DO_ORBIT); a finite orbit hands over to Hold."""

    def __init__(self, host: ModeHost) -> None:
        super().__init__(FlightMode.ORBIT, host)
        self.orbit: OrbitState | None = None

    def activate(self, t: float, from_ref: Reference) -> None:
        """Entered by `start` (DO_ORBIT's centre and radius), never by a plain mode change."""

    def check(self, ref: Reference, orbiting: bool, centre: Vec3 | None, radius: float | None,
              speed: float | None, behaviour: int | None, angle: float | None
              ) -> tuple[CommandResult | None, OrbitAsk | None]:
        """The orbit asked for, completed from the current one (`orbiting`) or the defaults, or
        why it is refused (docs/mavlink.md#orbit)."""
        h = self.host
        cur = self.orbit if orbiting else None
        if radius is None or radius == 0.0:
            if cur is None:
                return CommandResult.denied("Orbit denied: no radius given and not orbiting"), None
            radius = cur.radius
        if centre is None:
            centre = cur.centre if cur is not None else ref.pos
        elif math.isnan(centre[2]):  # NaN height: the current orbit's, or the height flown now
            centre = (centre[0], centre[1], cur.centre[2] if cur is not None else ref.pos[2])
        if behaviour is None or behaviour == YAW_UNCHANGED:
            behaviour = cur.behaviour if cur is not None else YAW_TO_CENTRE
        if angle is None:
            angle = cur.angle if cur is not None else 0.0
        if speed is None:
            speed = cur.speed if cur is not None else min(h.limits().v_xy, 1e9)
        if not (math.isfinite(speed) and speed > 0.0):
            return CommandResult.denied(f"Orbit denied: speed {speed} m/s must be > 0"), None
        if abs(radius) < ORBIT_RADIUS_MIN:
            radius = math.copysign(ORBIT_RADIUS_MIN, radius)
            h.event(f"Orbit: radius raised to {ORBIT_RADIUS_MIN:g} m", SEV_WARN)
        lim = h.limits()
        top = min(h.params.get_float("MPC_XY_VEL_MAX"), orbit_speed_limit(radius, lim.a_xy))
        if speed > top:
            h.event(f"Orbit: speed {speed:g} m/s limited to {top:.2f} m/s (radius {abs(radius):g} m)", SEV_WARN)
            speed = top
        why = self._violation(centre, abs(radius))
        if why is not None:
            return CommandResult.denied(f"Orbit denied: {why}"), None
        return None, OrbitAsk(radius, speed, int(behaviour), abs(angle), centre)

    def start(self, t: float, ref: Reference, o: OrbitAsk) -> None:
        traj, circle, yaw = plan_orbit(t, ref, (o.centre[0], o.centre[1]), o.centre[2], o.radius, o.speed,
                                       o.behaviour, o.angle, self.host.limits())
        self.traj = traj
        self.target = None
        self.phase = Phase.ORBIT
        self.orbit = OrbitState(o.radius, o.speed, o.behaviour, o.angle, o.centre, circle, yaw)
        self.host.event(f"Orbit: radius {abs(o.radius):g} m {'clockwise' if o.radius > 0 else 'counter-clockwise'}"
                        f" at {o.speed:.2f} m/s")

    def _violation(self, centre: Vec3, r: float) -> str | None:
        """Why the circle cannot be flown (MIS_DIST_MAX, MIS_ALT_MAX, geofence), or None."""
        h = self.host
        g = h.params.get_float
        home = h.home or (0.0, 0.0, 0.0)
        pts = [(centre[0] + r * math.cos(k * math.pi / 4), centre[1] + r * math.sin(k * math.pi / 4), centre[2])
               for k in range(8)]
        # the distance first: far away the local frame's height of an AMSL altitude is mostly
        # the Earth's curvature (-785 m at 100 km), not what was asked for
        for p in pts:
            d = math.hypot(p[0] - home[0], p[1] - home[1])
            if d > g("MIS_DIST_MAX"):
                return f"circle reaches {d:.0f} m from home > MIS_DIST_MAX {g('MIS_DIST_MAX'):g} m"
        rel = centre[2] - home[2]
        if not (0.0 <= rel <= g("MIS_ALT_MAX")):
            return f"{rel:.1f} m above home not in [0, MIS_ALT_MAX {g('MIS_ALT_MAX'):g}]"
        for p in pts:
            why = h.target_violation(*p)
            if why is not None:
                return f"circle outside the geofence: {why}"
        return None

    def update(self, tick: ModeTick) -> Reference | None:
        traj = self.traj
        if traj is not None and traj.done(tick.t):
            self.host.event("Orbit complete")  # a finite orbit (DO_ORBIT param4 > 0) swept
            self.handover = FlightMode.HOLD
            return None
        return self.reference(tick.t)

    def speed_changed(self, t: float, ref: Reference, horizontal: bool) -> None:
        """A new horizontal speed while orbiting: change the tangential speed on the circle."""
        o = self.orbit
        if horizontal and o is not None and self.traj is not None:
            h = self.host
            top = min(h.params.get_float("MPC_XY_VEL_MAX"), orbit_speed_limit(o.radius, h.limits().a_xy))
            o.speed = min(h.limits().v_xy, top)
            if t < o.circle.t0:  # still flying to the circle: the circle starts at the new speed
                traj, o.circle, o.yaw = plan_orbit(t, ref, (o.centre[0], o.centre[1]), o.centre[2],
                                                   o.radius, o.speed, o.behaviour, o.angle, h.limits())
            else:
                traj, o.circle, o.yaw = replan_speed(t, o.circle, o.yaw, o.speed, h.limits())
                o.angle = 0.0
            self.traj = traj
        super().speed_changed(t, ref, horizontal)
