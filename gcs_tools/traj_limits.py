"""Can the vehicle fly this path as timed? The check `coax-gcs traj` makes before it streams.

Why here and not only on the vehicle: the vehicle slows a stream it cannot fly along its path
(autopilot.guidance.stream_timing, on the contract's envelope: simlink.offboard_envelope), which
keeps it safe but makes it late; a user who asked
for a 4 s lap should hear before take-off of the stream that it will take 13 s, and why. The
envelope is the vehicle's own, read from its parameters over MAVLink (CTL_TILT_MAX,
OFB_ACC_FRAC, MPC_XY_VEL_MAX, MPC_Z_VEL_MAX_UP/DN) and its hover throttle (VFR_HUD: throttle =
T/T_max, so T_max/W = 1/throttle in hover), computed the same way the vehicle computes it.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

from gcs_tools.client import GcsError
from gcs_tools.trajectories import NedTrajectory
from simlink.offboard_envelope import StreamEnvelope, airframe_accelerations

log = logging.getLogger(__name__)

CHECK_STEP_S = 0.01  # [s] the path is sampled this finely (splines and ramps included)
ENVELOPE_PARAMS = ("CTL_TILT_MAX", "OFB_ACC_FRAC", "MPC_XY_VEL_MAX", "MPC_Z_VEL_MAX_UP",
                   "MPC_Z_VEL_MAX_DN")


@dataclass(frozen=True)
class VehicleEnvelope:
    """What a stream may ask of this vehicle, and where each number comes from."""

    envelope: StreamEnvelope
    tilt_max: float  # [rad] CTL_TILT_MAX
    share: float  # OFB_ACC_FRAC
    thrust_to_weight: float  # T_max / W (0: unknown)

    @classmethod
    def from_params(cls, p: dict[str, float], thrust_to_weight: float = 0.0) -> VehicleEnvelope:
        a_xy, a_z = airframe_accelerations(p["CTL_TILT_MAX"], thrust_to_weight, p["OFB_ACC_FRAC"])
        env = StreamEnvelope(p["MPC_XY_VEL_MAX"], p["MPC_Z_VEL_MAX_UP"], p["MPC_Z_VEL_MAX_DN"],
                             a_xy, a_z)
        return cls(env, p["CTL_TILT_MAX"], p["OFB_ACC_FRAC"], thrust_to_weight)

    def source(self, what: str) -> str:
        """Where the limit named `what` comes from (for the refusal line)."""
        if what == "a_xy":
            tw = f", T/W {self.thrust_to_weight:.2f}" if self.thrust_to_weight > 1.0 else ""
            return f"OFB_ACC_FRAC {self.share:g} of the tilt guard CTL_TILT_MAX {self.tilt_max:.2f} rad{tw}"
        if what == "a_z":
            return f"OFB_ACC_FRAC {self.share:g} of the thrust margin"
        return {"v_xy": "MPC_XY_VEL_MAX", "v_up": "MPC_Z_VEL_MAX_UP", "v_down": "MPC_Z_VEL_MAX_DN"}[what]


@dataclass(frozen=True)
class PathDemand:
    """The largest speeds and accelerations along a path (NED samples)."""

    v_xy: float
    v_up: float
    v_down: float
    a_xy: float
    a_z: float

    @classmethod
    def of(cls, traj: NedTrajectory, step: float = CHECK_STEP_S) -> PathDemand:
        v_xy = v_up = v_down = a_xy = a_z = 0.0
        n = max(1, int(math.ceil(traj.duration / step)))
        for k in range(n + 1):
            sp = traj.sample(min(k * step, traj.duration))
            v_xy = max(v_xy, math.hypot(sp.vel[0], sp.vel[1]))
            v_up = max(v_up, -sp.vel[2])  # NED: up is −down
            v_down = max(v_down, sp.vel[2])
            a_xy = max(a_xy, math.hypot(sp.acc[0], sp.acc[1]))
            a_z = max(a_z, abs(sp.acc[2]))
        return cls(v_xy, v_up, v_down, a_xy, a_z)


@dataclass(frozen=True)
class Excess:
    """One limit the path is past: the stream clock must run at `rate` (< 1) to fit it."""

    what: str  # a StreamEnvelope field
    needed: float
    allowed: float
    source: str

    @property
    def rate(self) -> float:
        ratio = self.allowed / self.needed
        return math.sqrt(ratio) if self.what.startswith("a_") else ratio

    def text(self) -> str:
        unit = "m/s²" if self.what.startswith("a_") else "m/s"
        name = {"v_xy": "horizontal speed", "v_up": "climb speed", "v_down": "descent speed",
                "a_xy": "horizontal acceleration", "a_z": "vertical acceleration"}[self.what]
        return (f"{name} {self.needed:.2f} {unit} > {self.allowed:.2f} {unit} "
                f"({self.source})")


def excesses(demand: PathDemand, vehicle: VehicleEnvelope) -> list[Excess]:
    """Every limit the path is past, the most binding (slowest rate) first."""
    env = vehicle.envelope
    out = [Excess(k, getattr(demand, k), getattr(env, k), vehicle.source(k))
           for k in ("a_xy", "a_z", "v_xy", "v_up", "v_down")
           if getattr(demand, k) > getattr(env, k) * (1.0 + 1e-9)]
    return sorted(out, key=lambda e: e.rate)


def refusal(name: str, found: list[Excess]) -> str | None:
    """The one line that refuses the path, or None when it fits."""
    if not found:
        return None
    worst = found[0]
    more = "".join(f"; {e.text()}" for e in found[1:])
    return (f"traj {name}: the vehicle cannot fly this path as timed: {worst.text()}{more}; "
            f"--force flies it slowed to about {100.0 * worst.rate:.0f}% speed")


def read_envelope(client) -> VehicleEnvelope:
    """The vehicle's envelope from its parameters and its hover throttle (see module doc)."""
    p = {name: client.param_get(name) for name in ENVELOPE_PARAMS}
    tw = 0.0
    try:
        m = client.wait(lambda m: m.get_type() == "VFR_HUD" and m.get_srcSystem() == client.sysid,
                        2.0, "VFR_HUD")
        if m.throttle > 0:
            tw = 100.0 / m.throttle
    except GcsError as e:  # no VFR_HUD: the tilt guard alone bounds the check
        log.debug("no hover throttle (%s): thrust margin unknown", e)
    return VehicleEnvelope.from_params(p, tw)
