"""Mixer: (Tz, Γa) → (Ω1, Ω2, δcx, δcy), with saturation and the ACHIEVED thrust and torque.

Inverse of eqs. (2)–(3), Remark 1 with the corrected Ω1² sign (docs/controller.md, "Mixer"):

    D   = κα γ2 + κβ γ1
    Ω1² = (γ2 Tz + κβ τψ)/D          [FIX: the text prints γ2 Tz − κβ τψ]
    Ω2² = (γ1 Tz − κα τψ)/D
    δcx = −τφ/(d κβ Ω2²),  δcy = τθ/(d κβ Ω2²)

The exact (large-angle) option uses δcx = −asin(τφ/(dκβΩ2²)), δcy = asin(τθ/(dκβΩ2² cos δcx))
and re-solves the 2×2 system with κβ → κβ cos δcx cos δcy, by fixed-point iteration until
κβ cos δcx cos δcy settles (each pass shrinks the error by about δ², ≤ `iterations` passes).

Saturation [ASSUMPTION], priority thrust > yaw > roll/pitch (as ArduPilot's AP_MotorsCoax, which
reports the limits it hit in `limit.*`): Tz is clipped to what both rotors in [Ω_min, Ω_max] can
give; τψ is clipped to the range that keeps both Ω_i² in [Ω_min², Ω_max²] at that Tz; δcx, δcy are
clipped to ±δ_max (optionally the combined tilt √(δcx² + δcy²) ≤ δ_max). The achieved (Tz, Γa) are
recomputed from the saturated actuators through the exact (2)–(3), so observers see what the
vehicle is actually asked to do, not what the controller wished.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Final

from .airframe import AirframeModel
from .types import ActuatorCommand, SaturationFlags, Vec3, Wrench

# Bits of the saturation mask of a `MixResult` (Final: compiled, constants in the code).
SAT_THRUST_UPPER: Final = 1
SAT_THRUST_LOWER: Final = 2
SAT_ROLL: Final = 4
SAT_PITCH: Final = 8
SAT_YAW: Final = 16


def flags_from_mask(mask: int, out: SaturationFlags | None = None) -> SaturationFlags:
    """Fill (or create) a SaturationFlags from a mask of SAT_* bits."""
    f = out if out is not None else SaturationFlags()
    f.thrust_upper = bool(mask & SAT_THRUST_UPPER)
    f.thrust_lower = bool(mask & SAT_THRUST_LOWER)
    f.roll = bool(mask & SAT_ROLL)
    f.pitch = bool(mask & SAT_PITCH)
    f.yaw = bool(mask & SAT_YAW)
    return f


@dataclass(frozen=True, slots=True)
class MixerSettings:
    """How the mixer inverts eqs. (2)–(3) (the controller gains `exact_mixer`, `combined_tilt`)."""

    exact: bool = False
    combined_tilt: bool = False


_MIX_FIELDS = ("omega1", "omega2", "delta_cx", "delta_cy", "thrust", "tau_phi", "tau_theta",
               "tau_psi", "mask")


class MixResult:
    """The mixer stage's output: the actuator set-points, the wrench they achieve, the limits hit.

    Flat fields (one object per tick on the hot path); `command`, `achieved` and `saturation`
    give the typed views. A plain class, not a dataclass, for the reason `types.Wrench` gives
    (a compiled `__init__`); `__eq__` and `__repr__` as a dataclass's.
    """

    __slots__ = _MIX_FIELDS

    def __init__(self, omega1: float, omega2: float, delta_cx: float, delta_cy: float,
                 thrust: float, tau_phi: float, tau_theta: float, tau_psi: float,
                 mask: int) -> None:
        self.omega1 = omega1  # Ω1 [rad/s]
        self.omega2 = omega2  # Ω2 [rad/s]
        self.delta_cx = delta_cx  # δcx [rad]
        self.delta_cy = delta_cy  # δcy [rad]
        self.thrust = thrust  # Tz achieved [N]
        self.tau_phi = tau_phi  # Γa achieved [N·m]
        self.tau_theta = tau_theta
        self.tau_psi = tau_psi
        self.mask = mask  # SAT_* bits

    def _key(self) -> tuple[float, float, float, float, float, float, float, float, int]:
        return (self.omega1, self.omega2, self.delta_cx, self.delta_cy, self.thrust,
                self.tau_phi, self.tau_theta, self.tau_psi, self.mask)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, MixResult) and self._key() == other._key()

    def __repr__(self) -> str:
        return "MixResult(" + ", ".join(
            f"{n}={v!r}" for n, v in zip(_MIX_FIELDS, self._key(), strict=True)) + ")"

    @property
    def command(self) -> ActuatorCommand:
        return ActuatorCommand(self.omega1, self.omega2, self.delta_cx, self.delta_cy)

    @property
    def thrust_achieved(self) -> float:
        return self.thrust

    @property
    def torque_achieved(self) -> Vec3:
        return (self.tau_phi, self.tau_theta, self.tau_psi)

    @property
    def saturation(self) -> SaturationFlags:
        return flags_from_mask(self.mask)


class Mixer:
    """Inverse input map with limits: the loop's mixer stage (`allocate`)."""

    def __init__(self, airframe: AirframeModel, exact: bool = False,
                 combined_tilt: bool = False, iterations: int = 20) -> None:
        self.airframe = airframe
        self.exact = exact
        self.combined_tilt = combined_tilt
        self.settings = MixerSettings(exact, combined_tilt)
        self.iterations = max(1, int(iterations))
        a = airframe
        self._ka = a.kappa_alpha
        self._kb = a.kappa_beta
        self._g1 = a.gamma1
        self._g2 = a.gamma2
        self._d = a.d
        self._w2min = a.omega_min * a.omega_min
        self._w2max = a.omega_max * a.omega_max
        self._dmax = a.delta_max

    def _rotors(self, tz: float, tpsi: float, kb: float) -> tuple[float, float, int]:
        """Ω1², Ω2² for (Tz, τψ) with the lower-rotor thrust coefficient kb (κβ cδcx cδcy)."""
        ka, g1, g2 = self._ka, self._g1, self._g2
        lo, hi = self._w2min, self._w2max
        mask = 0
        tmax = (ka + kb) * hi
        tmin = (ka + kb) * lo
        if tz > tmax:
            tz = tmax
            mask |= SAT_THRUST_UPPER
        elif not tz >= tmin:
            tz = tmin
            mask |= SAT_THRUST_LOWER
        D = ka * g2 + kb * g1  # D = κα γ2 + κβ γ1
        # τψ range keeping Ω1², Ω2² ∈ [lo, hi] at this Tz
        ymin = max((D * lo - g2 * tz) / kb, (g1 * tz - D * hi) / ka)
        ymax = min((D * hi - g2 * tz) / kb, (g1 * tz - D * lo) / ka)
        if tpsi > ymax:
            tpsi = ymax
            mask |= SAT_YAW
        elif tpsi < ymin:
            tpsi = ymin
            mask |= SAT_YAW
        w1 = (g2 * tz + kb * tpsi) / D  # Ω1² (corrected sign, docs/controller.md "Mixer")
        w2 = (g1 * tz - ka * tpsi) / D  # Ω2²
        # rounding only: the clipping above already keeps both inside
        w1 = lo if w1 < lo else (hi if w1 > hi else w1)
        w2 = lo if w2 < lo else (hi if w2 > hi else w2)
        return w1, w2, mask

    def mix(self, tz: float, torque: Vec3) -> MixResult:
        """`allocate` with the wrench as (Tz, Γa)."""
        return self._mix(tz, torque[0], torque[1], torque[2])

    def allocate(self, w: Wrench) -> MixResult:
        """The mixer stage: the wrench asked for → what the actuators can achieve of it."""
        return self._mix(w.thrust, w.tau_phi, w.tau_theta, w.tau_psi)

    def _mix(self, tz: float, tphi: float, ttheta: float, tpsi: float) -> MixResult:
        kb0 = self._kb
        dkb = self._d * kb0
        dmax = self._dmax
        if self.exact:
            kb = kb0
            dcx = dcy = 0.0
            for _ in range(self.iterations):
                w1, w2, mask = self._rotors(tz, tpsi, kb)
                s = -tphi / (dkb * w2)  # sin δcx
                s = -1.0 if s < -1.0 else (1.0 if s > 1.0 else s)
                dcx = math.asin(s)
                s = ttheta / (dkb * w2 * math.cos(dcx))  # sin δcy
                s = -1.0 if s < -1.0 else (1.0 if s > 1.0 else s)
                dcy = math.asin(s)
                if dcx > dmax:
                    dcx = dmax
                elif dcx < -dmax:
                    dcx = -dmax
                if dcy > dmax:
                    dcy = dmax
                elif dcy < -dmax:
                    dcy = -dmax
                kb_new = kb0 * math.cos(dcx) * math.cos(dcy)  # κβ cδcx cδcy
                done = abs(kb_new - kb) <= 1e-14 * kb0
                kb = kb_new
                if done:
                    break
            w1, w2, mask = self._rotors(tz, tpsi, kb)
            dcx_u = -math.asin(max(-1.0, min(1.0, tphi / (dkb * w2))))
            dcy_u = math.asin(max(-1.0, min(1.0, ttheta / (dkb * w2 * math.cos(dcx)))))
        else:
            w1, w2, mask = self._rotors(tz, tpsi, kb0)
            dcx_u = -tphi / (dkb * w2)  # δcx = −τφ/(d κβ Ω2²)
            dcy_u = ttheta / (dkb * w2)  # δcy = τθ/(d κβ Ω2²)
        dcx, dcy = dcx_u, dcy_u
        if dcx > dmax:
            dcx = dmax
            mask |= SAT_ROLL
        elif dcx < -dmax:
            dcx = -dmax
            mask |= SAT_ROLL
        if dcy > dmax:
            dcy = dmax
            mask |= SAT_PITCH
        elif dcy < -dmax:
            dcy = -dmax
            mask |= SAT_PITCH
        if self.combined_tilt:
            n2 = dcx * dcx + dcy * dcy
            if n2 > dmax * dmax:
                k = dmax / math.sqrt(n2)
                dcx *= k
                dcy *= k
                mask |= SAT_ROLL | SAT_PITCH
        # achieved, through the exact (2)–(3)
        sx = math.sin(dcx)
        cx = math.cos(dcx)
        tz_a = self._ka * w1 + kb0 * cx * math.cos(dcy) * w2
        tphi_a = -dkb * sx * w2
        ttheta_a = dkb * math.sin(dcy) * cx * w2
        tpsi_a = self._g1 * w1 - self._g2 * w2
        return MixResult(math.sqrt(w1), math.sqrt(w2), dcx, dcy, tz_a, tphi_a, ttheta_a, tpsi_a, mask)

    def configure(self, settings: MixerSettings) -> None:
        """Take new settings (a gain change of `exact_mixer` / `combined_tilt` in flight)."""
        self.settings = settings
        self.exact = settings.exact
        self.combined_tilt = settings.combined_tilt


    def forward(self, cmd: ActuatorCommand) -> tuple[float, Vec3]:
        """(Tz, Γa) of an actuator command through the exact eqs. (2)–(3)."""
        w1 = cmd.omega1 * cmd.omega1
        w2 = cmd.omega2 * cmd.omega2
        kb, d = self._kb, self._d
        sx, cx = math.sin(cmd.delta_cx), math.cos(cmd.delta_cx)
        tz = self._ka * w1 + kb * cx * math.cos(cmd.delta_cy) * w2
        return tz, (-d * kb * sx * w2, d * kb * math.sin(cmd.delta_cy) * cx * w2,
                    self._g1 * w1 - self._g2 * w2)

    def hover(self) -> ActuatorCommand:
        """The command for Tz = m g, Γa = 0."""
        return self.mix(self.airframe.weight, (0.0, 0.0, 0.0)).command
