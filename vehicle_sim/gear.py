"""The landing gear and the crash thresholds of a vehicle file (`gear:` in glmav.yaml).

docs/model.md#ground-contact-ours. Our assumption, not the paper's: the paper has no ground.
The gear is a set of contact points fixed in the body (FLU, metres from the centre of mass):
`feet` (what the vehicle stands on; all at one height below the CoM, the footprint centred
under it) and `hull` (points of the airframe, rotor tips and top, that touch only when the
vehicle has tipped over). Each point that is below the ground gets a spring–damper normal force
and Coulomb friction (`vehicle_sim.ground_contact`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from vehicle_sim.schema import Node

Vec3 = tuple[float, float, float]

GEAR_KEYS = {
    "feet", "hull", "stiffness", "damping", "tangential_stiffness", "tangential_damping",
    "mu_static", "mu_kinetic", "slip_speed", "max_step", "crash_speed", "crash_tilt",
}


@dataclass(frozen=True, slots=True)
class GearParams:
    feet: tuple[Vec3, ...]  # gear contact points, body FLU [m] (same z, centred under the CoM)
    hull: tuple[Vec3, ...]  # airframe points that touch only when tipped, body FLU [m]
    stiffness: float  # k, normal spring per point [N/m]
    damping: float  # c, normal damper per point [N·s/m] (pushes only: N = max(0, k d − c ḋ))
    tangential_stiffness: float  # k_t, the stiction anchor spring per point [N/m]
    tangential_damping: float  # c_t [N·s/m]
    mu_static: float  # μs
    mu_kinetic: float  # μk ≤ μs
    slip_speed: float  # v_s: below it a sliding point sticks again; the kinetic law's smoothing [m/s]
    max_step: float  # the contact integrator's longest sub-step [s]
    crash_speed: float  # an impact faster than this (vertical, downwards) is a crash [m/s]
    crash_tilt: float  # a tilt beyond this while touching the ground is a crash (tip-over) [rad]

    @property
    def foot_depth(self) -> float:
        """h_f: how far below the CoM the feet are (positive) [m]."""
        return -self.feet[0][2]

    def rest_deflection(self, mass: float, g: float) -> float:
        """δ = m g / (n k): each foot's spring compression resting level on flat ground [m]."""
        return mass * g / (len(self.feet) * self.stiffness)


#: the packaged vehicle's gear (glmav.yaml `gear:`); a vehicle file without `gear:` gets it
DEFAULT_GEAR = GearParams(
    feet=((0.1, 0.1, -0.08), (0.1, -0.1, -0.08), (-0.1, 0.1, -0.08), (-0.1, -0.1, -0.08)),
    hull=((0.175, 0.0, 0.05), (-0.175, 0.0, 0.05), (0.0, 0.175, 0.05), (0.0, -0.175, 0.05),
          (0.0, 0.0, 0.15)),
    stiffness=1000.0, damping=6.0, tangential_stiffness=1000.0, tangential_damping=6.0,
    mu_static=0.6, mu_kinetic=0.4, slip_speed=0.01, max_step=0.001,
    crash_speed=3.0, crash_tilt=0.9,
)


def _points(n: Node, key: str, default: tuple[Vec3, ...], least: int) -> tuple[Vec3, ...]:
    raw = n.get_list(key, default_empty=True) if key in n else None
    if raw is None:
        return default
    if len(raw) < least or len(raw) > 32:
        raise n.error(key, f"must list {least} to 32 points [x, y, z] (body FLU, m), got {len(raw)}")
    out: list[Vec3] = []
    for i, p in enumerate(raw):
        sub = Node({"p": p}, n.file, f"{n.key(key)}[{i}]")
        v = sub.get_vec("p", 3, lo=-10.0, hi=10.0)
        out.append((v[0], v[1], v[2]))
    return tuple(out)


def gear_from_node(n: Node) -> GearParams:
    """Validate a `gear:` mapping; missing keys take DEFAULT_GEAR's values."""
    n.reject_unknown(GEAR_KEYS)
    d = DEFAULT_GEAR
    feet = _points(n, "feet", d.feet, 3)
    hull = _points(n, "hull", d.hull, 0)
    z0 = feet[0][2]
    if z0 >= 0.0 or any(abs(p[2] - z0) > 1e-9 for p in feet):
        raise n.error("feet", f"all feet must be at one height below the CoM (z < 0), got z = {[p[2] for p in feet]}")
    cx = sum(p[0] for p in feet) / len(feet)
    cy = sum(p[1] for p in feet) / len(feet)
    if abs(cx) > 1e-9 or abs(cy) > 1e-9:
        raise n.error("feet", f"the footprint must be centred under the CoM (mean x, y = 0), got ({cx:g}, {cy:g})")
    mu_s = n.get_float("mu_static", d.mu_static, lo=0.0, hi=5.0)
    gear = GearParams(
        feet=feet, hull=hull,
        stiffness=n.get_float("stiffness", d.stiffness, lo=0.0, hi=1.0e6, lo_open=True),
        damping=n.get_float("damping", d.damping, lo=0.0, hi=1.0e4),
        tangential_stiffness=n.get_float("tangential_stiffness", d.tangential_stiffness, lo=0.0, hi=1.0e6, lo_open=True),
        tangential_damping=n.get_float("tangential_damping", d.tangential_damping, lo=0.0, hi=1.0e4),
        mu_static=mu_s,
        mu_kinetic=n.get_float("mu_kinetic", min(d.mu_kinetic, mu_s), lo=0.0, hi=mu_s),
        slip_speed=n.get_float("slip_speed", d.slip_speed, lo=0.0, hi=1.0, lo_open=True),
        max_step=n.get_float("max_step", d.max_step, lo=1.0e-6, hi=0.02),
        crash_speed=n.get_float("crash_speed", d.crash_speed, lo=0.0, hi=1.0e3, lo_open=True),
        crash_tilt=n.get_float("crash_tilt", d.crash_tilt, lo=0.0, hi=math.pi, lo_open=True),
    )
    return gear
