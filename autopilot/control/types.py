"""Data that crosses the control core's boundary: measurement, reference, actuator command.

Frame: world NWU (z up, the paper's inertial frame I), body FLU. Plain float tuples, not numpy,
because the control tick is a hot path (small numpy arrays cost more than the maths they do).
`autopilot.sensors.SensorInput` carries the same state field names, so either can be passed in.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

Vec3 = tuple[float, float, float]
ZERO3: Vec3 = (0.0, 0.0, 0.0)


@dataclass(slots=True)
class Measurement:
    """What the controller sees of the vehicle at time t."""

    t: float = 0.0  # [s]
    pos: Vec3 = ZERO3  # ξ [m], world
    vel: Vec3 = ZERO3  # υ = ξ̇ [m/s], world (not body)
    euler: Vec3 = ZERO3  # η = (φ, θ, ψ) [rad], ZYX
    rates: Vec3 = ZERO3  # Ω_b = Ψ(η) η̇, body angular rate [rad/s], FLU


class Reference:
    """A C² trajectory sample: ξd, ξ̇d, ξ̈d and ψd, ψ̇d, ψ̈d (Ψ1 needs ξ̈d).

    A plain class for the reason `Wrench` is one: a reference is sampled every tick.
    """

    __slots__ = ("pos", "vel", "acc", "yaw", "yaw_rate", "yaw_acc")

    def __init__(self, pos: Vec3 = ZERO3, vel: Vec3 = ZERO3, acc: Vec3 = ZERO3,
                 yaw: float = 0.0, yaw_rate: float = 0.0, yaw_acc: float = 0.0) -> None:
        self.pos = pos  # ξd [m], world
        self.vel = vel  # ξ̇d [m/s]
        self.acc = acc  # ξ̈d [m/s²]
        self.yaw = yaw  # ψd [rad]
        self.yaw_rate = yaw_rate  # ψ̇d [rad/s]
        self.yaw_acc = yaw_acc  # ψ̈d [rad/s²]

    def _key(self) -> tuple[Vec3, Vec3, Vec3, float, float, float]:
        return (self.pos, self.vel, self.acc, self.yaw, self.yaw_rate, self.yaw_acc)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Reference) and self._key() == other._key()

    def __repr__(self) -> str:
        return (f"Reference(pos={self.pos!r}, vel={self.vel!r}, acc={self.acc!r}, "
                f"yaw={self.yaw!r}, yaw_rate={self.yaw_rate!r}, yaw_acc={self.yaw_acc!r})")


class Wrench:
    """Collective thrust and body torque: what a controller asks for, or what a mixer achieves.

    A plain class, not a dataclass, because one is built every tick: compiled, a dataclass's
    `__init__` is the one `dataclasses` generates at run time (interpreted, its arguments
    boxed); this `__init__` is compiled. `__eq__` and `__repr__` as a dataclass's.
    """

    __slots__ = ("thrust", "tau_phi", "tau_theta", "tau_psi")

    def __init__(self, thrust: float = 0.0, tau_phi: float = 0.0, tau_theta: float = 0.0,
                 tau_psi: float = 0.0) -> None:
        self.thrust = thrust  # Tz [N], along the body z axis
        self.tau_phi = tau_phi  # τφ [N·m], body x (roll)
        self.tau_theta = tau_theta  # τθ [N·m], body y (pitch)
        self.tau_psi = tau_psi  # τψ [N·m], body z (yaw)

    def _key(self) -> tuple[float, float, float, float]:
        return (self.thrust, self.tau_phi, self.tau_theta, self.tau_psi)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Wrench) and self._key() == other._key()

    def __repr__(self) -> str:
        return (f"Wrench(thrust={self.thrust!r}, tau_phi={self.tau_phi!r}, "
                f"tau_theta={self.tau_theta!r}, tau_psi={self.tau_psi!r})")


@dataclass(slots=True)
class ActuatorCommand:
    """Physical actuator set-points: rotor speeds Ω1 (upper), Ω2 (lower) and swashplate tilts."""

    omega1: float = 0.0  # [rad/s]
    omega2: float = 0.0  # [rad/s]
    delta_cx: float = 0.0  # [rad]
    delta_cy: float = 0.0  # [rad]


@dataclass(slots=True)
class SaturationFlags:
    """Which limits the mixer hit this tick (as ArduPilot's AP_MotorsCoax `limit.*`)."""

    thrust_upper: bool = False  # collective could not go higher
    thrust_lower: bool = False  # collective could not go lower
    roll: bool = False
    pitch: bool = False
    yaw: bool = False

    def any(self) -> bool:
        return self.thrust_upper or self.thrust_lower or self.roll or self.pitch or self.yaw


@dataclass(slots=True)
class ControllerInternals:
    """The controller's internals, for telemetry and logs (all in the internal frame)."""

    delta1: Vec3 = ZERO3  # δ1 = ξ − ξd
    delta2: Vec3 = ZERO3  # δ2 = υ − ρ1
    delta3: Vec3 = ZERO3  # δ3 = η − ηd
    delta4: Vec3 = ZERO3  # δ4 = w − ρ3
    theta1: Vec3 = ZERO3  # ϑ1, translational disturbance estimate [m/s²]
    theta2: Vec3 = ZERO3  # ϑ2, rotational disturbance estimate [rad/s²]
    eta_d: Vec3 = ZERO3  # ηd = (φd, θd, ψd) [rad]
    mu: Vec3 = ZERO3  # μξ, virtual translational control (30) [m/s²]
    eta_d_raw: Vec3 = ZERO3  # (φd, θd, ψd) from eq. (34) before the command filter [rad]
    thrust: float = 0.0  # Tz commanded [N]
    torque: Vec3 = ZERO3  # Γa commanded [N·m], body
    thrust_achieved: float = 0.0  # Tz after saturation [N]
    torque_achieved: Vec3 = ZERO3  # Γa after saturation [N·m]
    saturation: SaturationFlags = field(default_factory=SaturationFlags)
    held_last_command: bool = False  # True when non-finite input made it hold the last command


class AttitudeTarget:
    """An inner-loop target: the attitude ηd and/or the body rates Ω_d, with the collective Tz.

    What a mode hands the controller instead of a position `Reference` when it flies the
    attitude loop itself (docs/controller.md, "The attitude path"): Offboard builds one per
    SET_ATTITUDE_TARGET, a Stabilized mode would build one from the sticks. The controller skips
    the translational loop (steps 1–2, eq. (34)) and flies its inner (attitude) backstepping loop
    with the rotational observer ϑ2 on it:

    - `use_attitude`: ηd = `euler` (φd, θd, ψd) [rad], smoothed by the command filter (ηd, η̇d,
      η̈d); `rates` are not used (PX4's attitude setpoint takes no roll/pitch rates).
    - `use_rates` alone: ηd is integrated from w_d = Ψ^{-1}(η) Ω_d, with η̇d = w_d (acro).
    - `thrust`: Tz [N] along body z, flown as given (the mixer saturates it).

    A plain class for the reason `Reference` is one (read every tick). Build it with `make`,
    which checks it; `__init__` does not (the compiled path builds none per tick, but tests and
    modes may).
    """

    __slots__ = ("euler", "rates", "thrust", "use_attitude", "use_rates")

    def __init__(self, euler: Vec3 = ZERO3, rates: Vec3 = ZERO3, thrust: float = 0.0,
                 use_attitude: bool = True, use_rates: bool = False) -> None:
        self.euler = euler  # ηd = (φd, θd, ψd) [rad], ZYX, NWU/FLU
        self.rates = rates  # Ω_d = (p, q, r) [rad/s], body FLU
        self.thrust = thrust  # Tz [N]
        self.use_attitude = use_attitude
        self.use_rates = use_rates

    @staticmethod
    def make(euler: Vec3 | None = None, rates: Vec3 | None = None,
             thrust: float = 0.0) -> AttitudeTarget:
        """A checked target: the attitude, the rates or both (None: not given), Tz ≥ 0 [N]; all
        finite, else ValueError (the caller refuses the setpoint and keeps flying)."""
        if euler is None and rates is None:
            raise ValueError("attitude target gives neither an attitude nor body rates")
        for name, v in (("attitude", euler), ("body rates", rates)):
            if v is not None and (len(v) != 3 or not all(math.isfinite(c) for c in v)):
                raise ValueError(f"{name} {v!r} must be 3 finite numbers")
        if not (math.isfinite(thrust) and thrust >= 0.0):
            raise ValueError(f"thrust {thrust!r} must be finite and ≥ 0 N")
        e = (float(euler[0]), float(euler[1]), float(euler[2])) if euler is not None else ZERO3
        r = (float(rates[0]), float(rates[1]), float(rates[2])) if rates is not None else ZERO3
        return AttitudeTarget(e, r, float(thrust), euler is not None, euler is None)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, AttitudeTarget) and (
            self.euler, self.rates, self.thrust, self.use_attitude, self.use_rates) == (
            other.euler, other.rates, other.thrust, other.use_attitude, other.use_rates)

    def __repr__(self) -> str:
        return (f"AttitudeTarget(euler={self.euler!r}, rates={self.rates!r}, "
                f"thrust={self.thrust!r}, use_attitude={self.use_attitude!r}, "
                f"use_rates={self.use_rates!r})")
