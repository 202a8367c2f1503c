"""Simulator configuration (a scenario dict or YAML file), validated with `ConfigError`.

Keys (all optional):

| key | default | meaning |
|---|---|---|
| `vehicle` | packaged glmav.yaml | path (relative to the scenario file) or an inline vehicle mapping |
| `inertia_scale` | 1.0 | plant J_true = s·J (scalar or 3-vector, (0, 100]); the paper's ΔJ = 0.5 J is 1.5 |
| `physics_rate_hz` | 1000 | fixed RK4 step rate, [50, 100000] Hz |
| `seed` | 0 | base seed of every random stream, integer ≥ 0 |
| `initial` | on the ground | `pos`, `vel`, `euler` (φ, θ, ψ rad), `rates` (body, rad/s), `rotor_speeds` ([Ω1, Ω2] or `hover`; default `hover` in the air, 0 on the ground), `swashplate` ([δcx, δcy]) |
| `disturbances` | [] | schedule list, see `vehicle_sim.disturbances` |
| `drag_coeff` | 0.025 | c in F_drag = −c·|υ − w|(υ − w) [N·s²/m²], used only with wind/gust elements |
| `ground` | true | ground contact (the vehicle's `gear`: spring–damper feet with friction; the ground's surface lies under z = 0, where the CoM rests), docs/model.md#ground-contact-ours |
| `sensors` | ideal | `state`: {`rate_hz`, `delay`, `noise`: `none`, `paper_c` or {`pos`, `vel`, `euler`, `rates`}}; `imu`: {`rate_hz`, `accel_noise`, `gyro_noise`, `accel_bias`, `gyro_bias`, `accel_bias_sigma`, `gyro_bias_sigma`, and `accel_noise_density`, `gyro_noise_density`, `*_bias_walk`, `*_vibration`, `*_range`}; `suite` (`ideal` / `realistic`), `mag`, `baro`, `gps` (`off`, `rtk`, `standard`, `ideal` or a mapping): see `vehicle_sim.sensor_config` |
| `battery` | 2200 mAh 3S, full | `capacity_mah`, `initial_charge`, `cells`, `v_full`, `v_empty`, `r_int`, `efficiency`, `p_avionics` (see `vehicle_sim.battery`) |
| `failures` | [] | scheduled failure injection, see `vehicle_sim.failures` |
| `name`, `description` | — | free text |

drag_coeff default: c = ½ ρ C_d A with ρ = 1.225 kg/m³ and C_d·A ≈ 0.04 m² (a 0.35 m-span coaxial
seen from the side), i.e. 0.61 N at 5 m/s relative airspeed. Our assumption, not the paper's.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import Any

from vehicle_sim.battery import BatteryConfig, parse_battery
from vehicle_sim.disturbances import parse_disturbances
from vehicle_sim.failures import parse_failures
from vehicle_sim.schema import ConfigError, Node, load_yaml
from vehicle_sim.sensor_config import SENSOR_PROFILES, SuiteConfig, suite_config
from vehicle_sim.sensors import PAPER_C, ImuConfig, StateSensorConfig
from vehicle_sim.vehicle import VehicleConfig, load_vehicle, vehicle_from_dict

Vec3 = tuple[float, float, float]
ZERO3: Vec3 = (0.0, 0.0, 0.0)
DEFAULT_DRAG = 0.025

TOP_KEYS = {
    "vehicle", "inertia_scale", "physics_rate_hz", "seed", "initial", "disturbances",
    "drag_coeff", "ground", "sensors", "name", "description", "battery", "failures",
}


@dataclass(frozen=True)
class InitialState:
    pos: Vec3 = ZERO3
    vel: Vec3 = ZERO3
    euler: Vec3 = ZERO3
    rates: Vec3 = ZERO3
    rotor_speeds: tuple[float, float] | str | None = None  # None → hover in air, 0 on ground
    swashplate: tuple[float, float] = (0.0, 0.0)


@dataclass(frozen=True)
class SimConfig:
    vehicle: VehicleConfig  # nominal (file values)
    plant: VehicleConfig  # with inertia_scale applied
    inertia_scale: Vec3
    physics_rate_hz: float
    seed: int
    initial: InitialState
    disturbances_node: Node  # re-parsed at every reset (fresh gust streams)
    drag_coeff: float
    ground: bool
    state_sensor: StateSensorConfig
    imu: ImuConfig
    file: str
    sensor_suite: SuiteConfig = SuiteConfig()  # magnetometer, barometer, GPS (vehicle_sim.sensor_config)
    battery: BatteryConfig = BatteryConfig()
    disturbance_onsets: tuple[float, ...] = ()  # every disturbance's switch-on time > 0 [s]
    # the `failures` list is re-parsed from disturbances_node (the root) at every reset

    @property
    def dt(self) -> float:
        return 1.0 / self.physics_rate_hz


def _divisor(n: Node, key: str, rate: float | None, phys: float) -> float | None:
    """Sensor rates must divide the physics rate (a sample falls on a step)."""
    if rate is None:
        return None
    ratio = phys / rate
    if abs(ratio - round(ratio)) > 1e-9 * ratio:
        raise n.error(key, f"must divide physics_rate_hz = {phys:g} (e.g. {phys:g}, {phys / 2:g}, {phys / 10:g}), got {rate:g}")
    return rate


def _state_sensor(n: Node, phys: float) -> StateSensorConfig:
    n.reject_unknown({"rate_hz", "delay", "noise"})
    rate = _divisor(n, "rate_hz", n.get_float("rate_hz", None, lo=0.0, hi=phys, lo_open=True), phys)
    delay = n.get_float("delay", 0.0, lo=0.0, hi=10.0)
    steps = delay * phys
    if abs(steps - round(steps)) > 1e-6:
        raise n.error("delay", f"must be a whole number of physics steps (multiple of {1.0 / phys:g} s), got {delay:g}")
    raw = n.raw("noise", "none")
    if isinstance(raw, str):
        preset = n.get_str("noise", "none", choices=("none", "paper_c"))
        base = PAPER_C if preset == "paper_c" else StateSensorConfig()
        return StateSensorConfig(rate, delay, base.noise_pos, base.noise_vel, base.noise_euler, base.noise_rates)
    nz = n.get_section("noise")
    nz.reject_unknown({"pos", "vel", "euler", "rates"})
    vec = {k: nz.get_vec(k, 3, ZERO3, lo=0.0, hi=100.0, scalar_ok=True) for k in ("pos", "vel", "euler", "rates")}
    return StateSensorConfig(rate, delay, vec["pos"], vec["vel"], vec["euler"], vec["rates"])  # type: ignore[arg-type]


def _check_suite_rates(n: Node, suite: SuiteConfig, imu: ImuConfig, phys: float) -> None:
    """Every sensor's rate divides the physics rate, the GPS latency is whole physics steps."""
    _divisor(n.get_section("imu"), "rate_hz", imu.rate_hz, phys)
    for key, cfg in (("mag", suite.mag), ("baro", suite.baro), ("gps", suite.gps)):
        if getattr(cfg, "enabled", True) and cfg.rate_hz is not None:
            sub = n.get_section(key) if isinstance(n.raw(key), dict) else n
            _divisor(sub, "rate_hz" if sub is not n else key, cfg.rate_hz, phys)
    lat = suite.gps.latency * phys
    if suite.gps.enabled and abs(lat - round(lat)) > 1e-6:
        raise n.error("gps", f"latency must be a whole number of physics steps (multiple of {1.0 / phys:g} s), "
                             f"got {suite.gps.latency:g}")


def _initial(n: Node, vc: VehicleConfig, ground: bool) -> InitialState:
    n.reject_unknown({"pos", "vel", "euler", "rates", "rotor_speeds", "swashplate"})
    lim = vc.actuators
    pos = n.get_vec("pos", 3, ZERO3, lo=-1e6, hi=1e6)
    vel = n.get_vec("vel", 3, ZERO3, lo=-1e3, hi=1e3)
    euler = n.get_vec("euler", 3, ZERO3, lo=-math.pi, hi=math.pi)
    rates = n.get_vec("rates", 3, ZERO3, lo=-1e3, hi=1e3)
    if abs(euler[1]) >= math.pi / 2:
        raise n.error("euler", f"pitch θ must be in (-{math.pi / 2:g}, {math.pi / 2:g}), got {euler[1]:g}")
    raw = n.raw("rotor_speeds")
    rs: tuple[float, float] | str | None
    if raw is None or isinstance(raw, str):
        rs = n.get_str("rotor_speeds", None, choices=("hover",))
    else:
        rs = n.get_vec("rotor_speeds", 2, lo=0.0, hi=lim.omega_max)  # type: ignore[assignment]
    sw = n.get_vec("swashplate", 2, (0.0, 0.0), lo=-lim.delta_max, hi=lim.delta_max)
    if ground:
        if pos[2] < 0.0:
            raise n.error("pos", f"z must be ≥ 0 (ground at z = 0, z up), got {pos[2]:g}")
        if pos[2] == 0.0 and (any(vel) or any(rates) or euler[0] or euler[1]):
            raise n.error("pos", "on the ground (z = 0) the vehicle rests level: vel, rates, roll and pitch must be 0")
    return InitialState(pos, vel, euler, rates, rs, sw)  # type: ignore[arg-type]


def load_config(data: Any = None, file: str = "<scenario>", base_dir: str | None = None) -> SimConfig:
    """Validate a scenario mapping (None = all defaults)."""
    root = Node.root(data, file)
    root.reject_unknown(TOP_KEYS)
    vraw = root.raw("vehicle")
    if vraw is None:
        vc = load_vehicle()
    elif isinstance(vraw, str):
        p = vraw if os.path.isabs(vraw) or base_dir is None else os.path.join(base_dir, vraw)
        vc = load_vehicle(p)
    elif isinstance(vraw, dict):
        vc = vehicle_from_dict(vraw, f"{file}: vehicle")
    else:
        raise root.error("vehicle", f"must be a file path or a mapping, got {type(vraw).__name__}")
    scale = root.get_vec("inertia_scale", 3, (1.0, 1.0, 1.0), lo=0.0, hi=100.0, lo_open=True, scalar_ok=True)
    phys = root.get_float("physics_rate_hz", 1000.0, lo=50.0, hi=100000.0)
    seed = root.get_int("seed", 0, lo=0)
    ground = root.get_bool("ground", True)
    drag = root.get_float("drag_coeff", DEFAULT_DRAG, lo=0.0, hi=100.0)
    initial = _initial(root.get_section("initial"), vc, ground)
    sens = root.get_section("sensors")
    sens.reject_unknown({"state", "imu", "suite", "mag", "baro", "gps"})
    state = _state_sensor(sens.get_section("state"), phys)
    suite, imu = suite_config(sens, vc.sensors, phys)
    _check_suite_rates(sens, suite, imu, phys)
    # Validate the schedule now (errors at load time); the Simulator re-parses it at every reset
    # so that gust streams restart from the seed.
    onsets = parse_disturbances(root, vc.body.mass, seed, 1.0 / phys).switch_on_times()
    parse_failures(root, seed)
    battery = parse_battery(root.get_section("battery"))
    return SimConfig(
        vehicle=vc,
        plant=vc.with_inertia_scale(scale),  # type: ignore[arg-type]
        inertia_scale=scale,  # type: ignore[arg-type]
        physics_rate_hz=phys,
        seed=seed,
        initial=initial,
        disturbances_node=root,
        disturbance_onsets=onsets,
        drag_coeff=drag,
        ground=ground,
        state_sensor=state,
        imu=imu,
        file=file,
        battery=battery,
        sensor_suite=suite,
    )


PACKAGED_SCENARIOS = ("paper_ab", "paper_c", "paper_physical", "wind_gust")


def packaged_scenario(name: str) -> str:
    """Path of a scenario shipped in `vehicle_sim/data/scenario_<name>.yaml`."""
    from importlib import resources

    if name not in PACKAGED_SCENARIOS:
        raise ConfigError("<packaged scenarios>", name, f"unknown scenario; one of {', '.join(PACKAGED_SCENARIOS)}")
    return str(resources.files("vehicle_sim").joinpath("data", f"scenario_{name}.yaml"))


def load_config_file(path: str) -> SimConfig:
    """A scenario YAML file; a relative `vehicle:` path is resolved against its directory."""
    return load_config(load_yaml(path), path, os.path.dirname(os.path.abspath(path)))


__all__ = [
    "ConfigError", "InitialState", "PACKAGED_SCENARIOS", "SimConfig", "load_config", "load_config_file",
    "packaged_scenario",
]


def load_sim_config(path: str | None = None, seed: int | None = None,
                    sensors: str | None = None) -> SimConfig:
    """The simulator config of a scenario file (or the defaults), with an optional seed override
    and an optional sensor profile (`SENSOR_PROFILES`: it replaces the scenario's
    `sensors.suite` and `sensors.gps`, its other sensor keys stay); raises ConfigError."""
    if sensors is None:
        if path is None:
            return load_config({} if seed is None else {"seed": seed})
        if seed is None:
            return load_config_file(path)
    data: dict[str, Any] = {} if path is None else dict(load_yaml(path))
    if seed is not None:
        data["seed"] = seed
    if sensors is not None:
        if sensors not in SENSOR_PROFILES:
            raise ConfigError("--sensors", sensors, f"unknown sensor profile; one of {', '.join(SENSOR_PROFILES)}")
        section = data.get("sensors")
        # a section that is not a mapping is left for load_config to name
        if section is None or isinstance(section, dict):
            data["sensors"] = {**(section or {}), **SENSOR_PROFILES[sensors]}
    if path is None:
        return load_config(data)
    return load_config(data, path, os.path.dirname(os.path.abspath(path)))
