"""Vehicle description (Table 1 body and rotor, our actuator limits) loaded from YAML.

docs/model.md#parameters-table-1-of-the-paper, docs/model.md#actuators-ours.

The same schema (`body`, `rotor`, `actuators`; `gear`: the landing gear and crash thresholds,
`vehicle_sim.gear`; `sensors`: the simulated sensors' figures,
`vehicle_sim.sensor_config`) is read by the plant and by the autopilot's
nominal model, so it lives in one file (`vehicle_sim/data/glmav.yaml`). The inertia mismatch of
the paper (ΔJ = 0.5 J, plant J_true = J + ΔJ = 1.5 J) is applied to the PLANT only, through
`VehicleConfig.with_inertia_scale`; the autopilot keeps the nominal file values.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from importlib import resources

from vehicle_sim.gear import DEFAULT_GEAR, GearParams, gear_from_node
from vehicle_sim.schema import ConfigError, Node, load_yaml
from vehicle_sim.sensor_config import NO_VEHICLE_SENSORS, VehicleSensors, vehicle_sensors

Vec3 = tuple[float, float, float]

PACKAGED_VEHICLE = "glmav.yaml"


@dataclass(frozen=True, slots=True)
class BodyParams:
    mass: float  # m [kg]
    g: float  # [m/s²]
    inertia: Vec3  # J = diag(Jx, Jy, Jz) [kg·m²]


@dataclass(frozen=True, slots=True)
class RotorParams:
    d: float  # CoG to lower-rotor hub [m]
    kappa_alpha: float  # κα, upper-rotor thrust coefficient [N·s²/rad²]
    kappa_beta: float  # κβ, lower-rotor thrust coefficient [N·s²/rad²]
    gamma1: float  # γ1, upper-rotor drag torque [N·m·s²/rad²]
    gamma2: float  # γ2, lower-rotor drag torque [N·m·s²/rad²]
    sigma_sign: int  # Σ = sigma_sign·(1/d)·sk(e3); +1 the paper's sign (docs/model.md, rotor)


@dataclass(frozen=True, slots=True)
class ActuatorLimits:
    omega_min: float  # Ω_min while armed [rad/s]
    omega_max: float  # Ω_max [rad/s]
    motor_tau: float  # rotor-speed first-order lag [s]
    delta_max: float  # per-axis swashplate tilt limit [rad]
    servo_tau: float  # swashplate servo first-order lag [s]
    servo_rate_max: float  # swashplate rate limit [rad/s]


@dataclass(frozen=True, slots=True)
class VehicleConfig:
    name: str
    body: BodyParams
    rotor: RotorParams
    actuators: ActuatorLimits
    source: str = "<dict>"
    sensors: VehicleSensors = NO_VEHICLE_SENSORS  # the sensor figures (docs/model.md#sensors)
    gear: GearParams = DEFAULT_GEAR  # contact points and crash thresholds (docs/model.md#ground-contact-ours)

    def with_inertia_scale(self, scale: float | Vec3) -> VehicleConfig:
        """Plant with J_true = diag(s)·J (ΔJ = 0.5 J ⇒ scale 1.5). Only the plant uses this."""
        s = (scale, scale, scale) if isinstance(scale, (int, float)) else tuple(scale)
        if len(s) != 3 or not all(math.isfinite(x) and x > 0 for x in s):
            raise ValueError(f"inertia_scale must be positive finite (scalar or 3-vector), got {scale!r}")
        j = self.body.inertia
        body = replace(self.body, inertia=(j[0] * s[0], j[1] * s[1], j[2] * s[2]))
        return replace(self, body=body)


def vehicle_from_dict(data: object, file: str = "<dict>") -> VehicleConfig:
    """Validate a vehicle mapping (glmav.yaml schema); errors name file, key and range."""
    root = Node.root(data, file)
    root.reject_unknown({"name", "body", "rotor", "actuators", "sensors", "gear"})
    name = root.get_str("name", "vehicle")

    b = root.get_section("body", default_empty=False)
    b.reject_unknown({"mass", "g", "inertia"})
    body = BodyParams(
        mass=b.get_float("mass", lo=0.0, hi=1000.0, lo_open=True),
        g=b.get_float("g", lo=0.0, hi=100.0),
        inertia=b.get_vec("inertia", 3, lo=0.0, hi=1000.0, lo_open=True),  # type: ignore[arg-type]
    )

    r = root.get_section("rotor", default_empty=False)
    r.reject_unknown({"d", "kappa_alpha", "kappa_beta", "gamma1", "gamma2", "sigma_sign"})
    rotor = RotorParams(
        d=r.get_float("d", lo=0.0, hi=10.0, lo_open=True),
        kappa_alpha=r.get_float("kappa_alpha", lo=0.0, hi=1.0, lo_open=True),
        kappa_beta=r.get_float("kappa_beta", lo=0.0, hi=1.0, lo_open=True),
        gamma1=r.get_float("gamma1", lo=0.0, hi=1.0, lo_open=True),
        gamma2=r.get_float("gamma2", lo=0.0, hi=1.0, lo_open=True),
        sigma_sign=r.get_choice_int("sigma_sign", 1, (1, -1)),
    )

    a = root.get_section("actuators", default_empty=False)
    a.reject_unknown(
        {"omega_min", "omega_max", "motor_tau", "delta_max", "servo_tau", "servo_rate_max"}
    )
    omega_max = a.get_float("omega_max", lo=0.0, hi=1.0e4, lo_open=True)
    act = ActuatorLimits(
        omega_min=a.get_float("omega_min", lo=0.0, hi=omega_max, hi_open=True),
        omega_max=omega_max,
        motor_tau=a.get_float("motor_tau", lo=0.0, hi=10.0, lo_open=True),
        delta_max=a.get_float("delta_max", lo=0.0, hi=math.pi / 2, lo_open=True, hi_open=True),
        servo_tau=a.get_float("servo_tau", lo=0.0, hi=10.0, lo_open=True),
        servo_rate_max=a.get_float("servo_rate_max", lo=0.0, hi=1.0e4, lo_open=True),
    )
    sensors = vehicle_sensors(root.get_section("sensors"))
    gear = gear_from_node(root.get_section("gear"))
    return VehicleConfig(name=name, body=body, rotor=rotor, actuators=act, source=file, sensors=sensors,
                         gear=gear)


def load_vehicle(path: str | None = None) -> VehicleConfig:
    """Load a vehicle file; None = the packaged Table 1 vehicle (`vehicle_sim/data/glmav.yaml`)."""
    if path is None:
        ref = resources.files("vehicle_sim").joinpath("data", PACKAGED_VEHICLE)
        with resources.as_file(ref) as p:
            file = str(p)
            return vehicle_from_dict(load_yaml(file), file)
    return vehicle_from_dict(load_yaml(path), path)


__all__ = [
    "ActuatorLimits",
    "BodyParams",
    "ConfigError",
    "RotorParams",
    "VehicleConfig",
    "load_vehicle",
    "vehicle_from_dict",
]
