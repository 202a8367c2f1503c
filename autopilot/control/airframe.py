"""The controller's *nominal* vehicle model (Table 1 + our actuator limits,
docs/model.md#actuators-ours).

It parses the same schema as the simulator's `vehicle_sim/data/glmav.yaml` (body / rotor /
actuators) but is a separate type so the control core never imports the simulator: the
application layer reads the autopilot's own `autopilot/data/airframe.yaml` (or `--vehicle`) and
passes the dict. The plant may differ from this model (ΔJ = 0.5 J, reading #10 of
docs/controller.md#readings-of-the-ambiguities); the observers absorb the mismatch.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

Vec3 = tuple[float, float, float]


class ConfigError(ValueError):
    """Bad configuration: names the source, the key and the allowed range."""


def _number(section: Mapping[str, Any], key: str, path: str, source: str,
            lo: float, hi: float, *, lo_open: bool = True) -> float:
    if key not in section:
        raise ConfigError(f"{source}: missing key '{path}.{key}'")
    raw = section[key]
    if isinstance(raw, bool) or not isinstance(raw, (int, float)):
        raise ConfigError(f"{source}: '{path}.{key}' must be a number, got {raw!r}")
    val = float(raw)
    ok = math.isfinite(val) and (val > lo if lo_open else val >= lo) and val <= hi
    if not ok:
        bracket = "(" if lo_open else "["
        raise ConfigError(f"{source}: '{path}.{key}' = {raw!r} is outside the allowed range "
                          f"{bracket}{lo:g}, {hi:g}]")
    return val


def _section(d: Mapping[str, Any], key: str, source: str) -> Mapping[str, Any]:
    sec = d.get(key)
    if not isinstance(sec, Mapping):
        raise ConfigError(f"{source}: missing or non-mapping section '{key}'")
    return sec


@dataclass(frozen=True, slots=True)
class AirframeModel:
    """Nominal coaxial-rotor parameters, SI units (rotor 1 upper, rotor 2 lower with swashplate)."""

    mass: float  # m [kg]
    g: float  # [m/s²]
    J: Vec3  # (Jx, Jy, Jz) [kg·m²]
    d: float  # CoG → lower-rotor hub [m]
    kappa_alpha: float  # κα [N·s²/rad²]
    kappa_beta: float  # κβ [N·s²/rad²]
    gamma1: float  # γ1 [N·m·s²/rad²]
    gamma2: float  # γ2 [N·m·s²/rad²]
    omega_min: float  # Ω_min [rad/s]
    omega_max: float  # Ω_max [rad/s]
    delta_max: float  # |δcx|, |δcy| ≤ δ_max [rad]

    @classmethod
    def from_dict(cls, d: Mapping[str, Any], source: str = "<airframe dict>") -> AirframeModel:
        """Parse and validate the body/rotor/actuators schema; errors name `source` and the key."""
        if not isinstance(d, Mapping):
            raise ConfigError(f"{source}: airframe must be a mapping, got {type(d).__name__}")
        body = _section(d, "body", source)
        rotor = _section(d, "rotor", source)
        act = _section(d, "actuators", source)
        inertia = body.get("inertia")
        if not isinstance(inertia, (list, tuple)) or len(inertia) != 3:
            raise ConfigError(f"{source}: 'body.inertia' must be a list of 3 numbers [Jx, Jy, Jz]")
        J = tuple(_number({"inertia": v}, "inertia", "body", source, 0.0, 100.0)
                  for v in inertia)
        omega_min = _number(act, "omega_min", "actuators", source, 0.0, 1e4)
        omega_max = _number(act, "omega_max", "actuators", source, omega_min, 1e4)
        return cls(
            mass=_number(body, "mass", "body", source, 0.0, 1e3),
            g=_number(body, "g", "body", source, 0.0, 100.0),
            J=(J[0], J[1], J[2]),
            d=_number(rotor, "d", "rotor", source, 0.0, 10.0),
            kappa_alpha=_number(rotor, "kappa_alpha", "rotor", source, 0.0, 1.0),
            kappa_beta=_number(rotor, "kappa_beta", "rotor", source, 0.0, 1.0),
            gamma1=_number(rotor, "gamma1", "rotor", source, 0.0, 1.0),
            gamma2=_number(rotor, "gamma2", "rotor", source, 0.0, 1.0),
            omega_min=omega_min,
            omega_max=omega_max,
            delta_max=_number(act, "delta_max", "actuators", source, 0.0, 0.5 * math.pi),
        )

    @property
    def weight(self) -> float:
        """m g [N]."""
        return self.mass * self.g

    @property
    def thrust_max(self) -> float:
        """The largest thrust (κα + κβ) Ω_max² [N]: 100 % (VFR_HUD's throttle, the ULog's
        normalized thrust, SET_ATTITUDE_TARGET's and Stabilized's thrust scale)."""
        return (self.kappa_alpha + self.kappa_beta) * self.omega_max ** 2
