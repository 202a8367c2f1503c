"""What HIL_ACTUATOR_CONTROLS carries: the channel map, the flags, the component ids, and the
ONE place where actuator commands are normalized for the link.

Normalized form: Ω_norm = Ω/Ω_max ∈ [0, 1], δ_norm = δ/δ_max ∈ [−1, 1]. The autopilot
normalizes with its airframe's limits, the simulator denormalizes with the vehicle's; both must
use the same map, hence here.
"""

from __future__ import annotations

from typing import Final, Protocol

from pymavlink.dialects.v20 import common as mavlink

Command4 = tuple[float, float, float, float]

# Channel map of HIL_ACTUATOR_CONTROLS.controls (normalized)
CH_OMEGA1: Final = 0  # Ω1, upper rotor, Ω/Ω_max ∈ [0, 1]
CH_OMEGA2: Final = 1  # Ω2, lower rotor, Ω/Ω_max ∈ [0, 1]
CH_DELTA_CX: Final = 2  # δcx, swashplate, δ/δ_max ∈ [−1, 1]
CH_DELTA_CY: Final = 3  # δcy, swashplate, δ/δ_max ∈ [−1, 1]
MODE_ARMED = mavlink.MAV_MODE_FLAG_SAFETY_ARMED  # 128, in HIL_ACTUATOR_CONTROLS.mode
FLAG_LOCKSTEP = mavlink.HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP  # 1, in HIL_ACTUATOR_CONTROLS.flags

# Component ids on the simulator link
SIM_COMPID = mavlink.MAV_COMP_ID_ONBOARD_COMPUTER  # 191: the simulator is "another computer"
AUTOPILOT_COMPID = mavlink.MAV_COMP_ID_AUTOPILOT1  # 1


class ActuatorRange(Protocol):
    """The limits the normalization needs (the simulator's `ActuatorLimits`, the autopilot's
    airframe model)."""

    @property
    def omega_max(self) -> float: ...  # Ω_max [rad/s]

    @property
    def delta_max(self) -> float: ...  # δ_max [rad]


def _clamp(x: float, lo: float, hi: float) -> float:
    return lo if x < lo else hi if x > hi else x


def normalize_command(lim: ActuatorRange, omega1: float, omega2: float, delta_cx: float, delta_cy: float) -> Command4:
    """Physical (Ω1, Ω2 [rad/s], δcx, δcy [rad]) → (u0, u1, u2, u3) = (Ω1/Ωmax, Ω2/Ωmax, δcx/δmax, δcy/δmax), clamped."""
    wm = lim.omega_max
    dm = lim.delta_max
    return (
        _clamp(omega1 / wm, 0.0, 1.0),
        _clamp(omega2 / wm, 0.0, 1.0),
        _clamp(delta_cx / dm, -1.0, 1.0),
        _clamp(delta_cy / dm, -1.0, 1.0),
    )


def denormalize_command(lim: ActuatorRange, u0: float, u1: float, u2: float, u3: float) -> Command4:
    """(u0, u1 ∈ [0, 1], u2, u3 ∈ [−1, 1]) → physical (Ω1, Ω2, δcx, δcy); out-of-range is clamped."""
    wm = lim.omega_max
    dm = lim.delta_max
    return (
        _clamp(u0, 0.0, 1.0) * wm,
        _clamp(u1, 0.0, 1.0) * wm,
        _clamp(u2, -1.0, 1.0) * dm,
        _clamp(u3, -1.0, 1.0) * dm,
    )
