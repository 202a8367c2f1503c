"""Data that crosses the control core's boundary: measurement, reference, actuator command.

Frame: world NWU (z up, the paper's inertial frame I), body FLU. Plain float tuples, not numpy,
because the control tick is a hot path (small numpy arrays cost more than the maths they do).
`autopilot.sensors.SensorInput` carries the same state field names, so either can be passed in.
"""

from __future__ import annotations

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
