"""The sensor suite's configuration: the vehicle's figures (`sensors` in the vehicle YAML) and a
scenario's choices (`sensors` in the scenario), validated with `ConfigError`.

Why two levels: the figures belong to the hardware (glmav.yaml documents each with its source,
docs/model.md#sensors), the choice of using them belongs to the experiment. A scenario's
`sensors.suite` picks the defaults of every sensor: ``ideal`` (the default; the link as before
the sensor models: IMU from `sensors.imu` only, noise-free magnetometer, a barometer sampled at
every exchange that reports the true altitude, a noise-free GPS) or ``realistic`` (the vehicle's
figures, GPS profile `sensors.gps.profile` of the vehicle) or ``field`` (the realistic figures
with the vehicle's `sensors.field` overlay on top: vibration, scale and cross-axis errors, soft
iron and current interference, airflow on the barometer; GPS profile ``field``, the M8-class
receiver with multipath and jitter; docs/model.md#field-sensors). Keys the scenario gives
override:

| scenario key | values |
|---|---|
| `sensors.suite` | ``ideal`` (default), ``realistic`` or ``field`` |
| `sensors.imu` | the IMU keys below (σ per sample `accel_noise`/`gyro_noise` or densities) |
| `sensors.mag` | ``off``, ``on``, or a mapping of the mag keys below |
| `sensors.baro` | ``off``, ``on``, or a mapping of the baro keys below |
| `sensors.gps` | ``off``, ``rtk``, ``standard``, ``field``, ``field_rtk``, ``ideal``, or a mapping {`profile`, `rate_hz`, `latency`, and the profile keys} |
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from typing import Any

from vehicle_sim.gps import GpsConfig
from vehicle_sim.mag_baro import BaroConfig, MagConfig
from vehicle_sim.schema import Node
from vehicle_sim.sensors import ImuConfig

SUITES = ("ideal", "realistic", "field")
GPS_PROFILES = ("rtk", "standard", "field", "field_rtk", "ideal", "off")
VEHICLE_GPS = ("rtk", "standard", "field", "field_rtk")  # the profiles a vehicle YAML gives
IMU_KEYS = ("rate_hz", "accel_noise", "gyro_noise", "accel_bias", "gyro_bias", "accel_bias_sigma",
            "gyro_bias_sigma")
IMU_EXT = ("accel_noise_density", "gyro_noise_density", "accel_bias_walk", "gyro_bias_walk",
           "accel_vibration", "gyro_vibration", "accel_range", "gyro_range",
           "accel_scale_sigma", "gyro_scale_sigma", "accel_cross_sigma", "gyro_cross_sigma",
           "accel_vibration_bb", "gyro_vibration_bb", "vibration_bandwidth")
MAG_KEYS = ("rate_hz", "declination_deg", "inclination_deg", "intensity", "noise", "hard_iron",
            "soft_iron", "current_coeff")
BARO_KEYS = ("rate_hz", "noise", "drift", "ground_effect_height", "ground_effect_dp",
             "pcoef_x", "pcoef_y", "pcoef_z", "propwash_dp")
GPS_EVENT_KEYS = ("multipath_rate", "multipath_sigma", "multipath_duration", "jitter", "rtk_float_rate",
                  "rtk_float_duration", "rtk_float_h", "rtk_dropout_rate", "rtk_dropout_duration")
GPS_PROFILE_KEYS = ("white_h", "white_v", "gm_h", "gm_v", "gm_tau", "vel_h", "vel_v", "fix_type", "sats",
                    *GPS_EVENT_KEYS)


@dataclass(frozen=True, slots=True)
class VehicleSensors:
    """The vehicle's sensor figures (realistic suite); densities kept as given."""

    imu: dict[str, Any]  # IMU_KEYS / IMU_EXT values (validated)
    mag: MagConfig = MagConfig()
    baro: BaroConfig = BaroConfig()
    gps_profile: str = "standard"
    gps: dict[str, GpsConfig] | None = None  # per profile name
    field_imu: dict[str, Any] | None = None  # the `field` suite's overlays (None: as realistic)
    field_mag: MagConfig | None = None
    field_baro: BaroConfig | None = None


@dataclass(frozen=True, slots=True)
class SuiteConfig:
    """What the simulator builds: one config per sensor (`enabled` False: not simulated)."""

    suite: str = "ideal"
    mag: MagConfig = MagConfig()
    baro: BaroConfig = BaroConfig(rate_hz=None)
    gps: GpsConfig = GpsConfig()


NO_VEHICLE_SENSORS = VehicleSensors(imu={})


def _imu_values(n: Node, phys: float | None) -> dict[str, Any]:
    """The IMU keys present in `n`, validated (ranges as before the sensor models)."""
    n.reject_unknown(set(IMU_KEYS) | set(IMU_EXT))
    out: dict[str, Any] = {}
    spec = {"accel_noise": 100.0, "gyro_noise": 10.0, "accel_bias_sigma": 100.0, "gyro_bias_sigma": 10.0,
            "accel_noise_density": 1.0, "gyro_noise_density": 1.0, "accel_bias_walk": 10.0,
            "gyro_bias_walk": 1.0, "accel_vibration": 100.0, "gyro_vibration": 10.0,
            "accel_scale_sigma": 0.5, "gyro_scale_sigma": 0.5, "accel_cross_sigma": 0.5,
            "gyro_cross_sigma": 0.5, "accel_vibration_bb": 100.0, "gyro_vibration_bb": 10.0,
            "vibration_bandwidth": 1e5}
    for k, hi in spec.items():
        if k in n:
            out[k] = n.get_float(k, lo=0.0, hi=hi)
    for k, hi in (("accel_range", 2000.0), ("gyro_range", 200.0)):
        if k in n:
            out[k] = n.get_float(k, lo=0.0, hi=hi, lo_open=True)
    if "accel_bias" in n:
        out["accel_bias"] = n.get_vec("accel_bias", 3, lo=-100.0, hi=100.0)
    if "gyro_bias" in n:
        out["gyro_bias"] = n.get_vec("gyro_bias", 3, lo=-10.0, hi=10.0)
    for a in ("accel", "gyro"):
        if f"{a}_noise" in n and f"{a}_noise_density" in n:
            raise n.error(f"{a}_noise", f"give {a}_noise (σ per sample) or {a}_noise_density, not both")
    if "rate_hz" in n:
        if phys is None:
            raise n.error("rate_hz", "the IMU rate is a scenario choice, not a vehicle figure")
        out["rate_hz"] = n.get_float("rate_hz", None, lo=0.0, hi=phys, lo_open=True)
    return out


def imu_config(base: dict[str, Any], over: dict[str, Any], phys: float) -> ImuConfig:
    """ImuConfig from the vehicle's values (realistic suite; {} for ideal) and the scenario's.
    A noise density N gives σ = N √f per sample, f the IMU sample rate."""
    merged = dict(base)
    for a in ("accel", "gyro"):  # a scenario σ replaces the vehicle's density and vice versa
        if f"{a}_noise" in over:
            merged.pop(f"{a}_noise_density", None)
        if f"{a}_noise_density" in over:
            merged.pop(f"{a}_noise", None)
    merged.update(over)
    rate = merged.get("rate_hz")
    f = phys if rate is None else rate
    kw = {k: v for k, v in merged.items() if k in {fl.name for fl in fields(ImuConfig)}}
    for a in ("accel", "gyro"):
        dens = merged.get(f"{a}_noise_density")
        if dens is not None:
            kw[f"{a}_noise"] = dens * math.sqrt(f)
    return ImuConfig(**kw)


def _mag(n: Node, base: MagConfig) -> MagConfig:
    n.reject_unknown(MAG_KEYS)
    return replace(
        base,
        rate_hz=n.get_float("rate_hz", base.rate_hz, lo=0.0, hi=1000.0, lo_open=True),
        declination_deg=n.get_float("declination_deg", base.declination_deg, lo=-180.0, hi=180.0),
        inclination_deg=n.get_float("inclination_deg", base.inclination_deg, lo=-90.0, hi=90.0),
        intensity=n.get_float("intensity", base.intensity, lo=0.0, hi=1.0),
        noise=n.get_float("noise", base.noise, lo=0.0, hi=1.0),
        hard_iron=n.get_vec("hard_iron", 3, base.hard_iron, lo=-2.0, hi=2.0),  # type: ignore[arg-type]
        soft_iron=tuple(n.get_vec("soft_iron", 9, base.soft_iron, lo=-2.0, hi=2.0)),
        current_coeff=n.get_vec("current_coeff", 3, base.current_coeff, lo=-1.0, hi=1.0),  # type: ignore[arg-type]
    )


def _baro(n: Node, base: BaroConfig) -> BaroConfig:
    n.reject_unknown(BARO_KEYS)
    return replace(
        base,
        rate_hz=n.get_float("rate_hz", base.rate_hz, lo=0.0, hi=1000.0, lo_open=True),
        noise=n.get_float("noise", base.noise, lo=0.0, hi=1000.0),
        drift=n.get_float("drift", base.drift, lo=0.0, hi=100.0),
        ground_effect_height=n.get_float("ground_effect_height", base.ground_effect_height, lo=0.0, hi=20.0),
        ground_effect_dp=n.get_float("ground_effect_dp", base.ground_effect_dp, lo=0.0, hi=1000.0),
        pcoef_x=n.get_float("pcoef_x", base.pcoef_x, lo=-1.0, hi=1.0),
        pcoef_y=n.get_float("pcoef_y", base.pcoef_y, lo=-1.0, hi=1.0),
        pcoef_z=n.get_float("pcoef_z", base.pcoef_z, lo=-1.0, hi=1.0),
        propwash_dp=n.get_float("propwash_dp", base.propwash_dp, lo=-1000.0, hi=1000.0),
    )


def _gps_profile(n: Node, base: GpsConfig, extra: tuple[str, ...] = ()) -> GpsConfig:
    n.reject_unknown(set(GPS_PROFILE_KEYS) | set(extra))
    kw: dict[str, Any] = {}
    for k in ("white_h", "white_v", "gm_h", "gm_v", "vel_h", "vel_v"):
        kw[k] = n.get_float(k, getattr(base, k), lo=0.0, hi=100.0)
    kw["gm_tau"] = n.get_float("gm_tau", base.gm_tau, lo=0.0, hi=1e5, lo_open=True)
    kw["fix_type"] = n.get_choice_int("fix_type", base.fix_type, (2, 3, 4, 5, 6))
    kw["sats"] = n.get_int("sats", base.sats, lo=0, hi=60)
    for k in GPS_EVENT_KEYS:
        hi = 2.0 if k == "jitter" else 1e4
        kw[k] = n.get_float(k, getattr(base, k), lo=0.0, hi=hi)
    if "rate_hz" in extra:
        kw["rate_hz"] = n.get_float("rate_hz", base.rate_hz, lo=0.0, hi=50.0, lo_open=True)
        kw["latency"] = n.get_float("latency", base.latency, lo=0.0, hi=2.0)
    return replace(base, **kw)


IDEAL_GPS = GpsConfig(profile="ideal", fix_type=6, sats=20)

#: `coax-sim --sensors NAME` (and `coax-sitl --sensors`): the sensors of the interactive SITL as
#: the scenario `sensors` keys each name sets. ``rtk`` and ``standard`` are the realistic suite
#: with that receiver; ``field`` (the realistic choice: docs/cli.md) is the field suite with the
#: M8-class receiver, ``field_rtk`` the field suite with an RTK receiver that drops to float and
#: loses its fix; ``ideal`` is the noise-free link of the scenarios that name no suite.
SENSOR_PROFILES: dict[str, dict[str, str]] = {
    "ideal": {"suite": "ideal", "gps": "ideal"},
    "rtk": {"suite": "realistic", "gps": "rtk"},
    "standard": {"suite": "realistic", "gps": "standard"},
    "field": {"suite": "field", "gps": "field"},
    "field_rtk": {"suite": "field", "gps": "field_rtk"},
}
#: what `coax-sim` simulates when neither --sensors nor --scenario is given (docs/estimation.md
#: says why: every sensor modelled, a receiver good enough to hold a point within centimetres)
DEFAULT_SENSOR_PROFILE = "rtk"


def resolve_sensors(scenario: str | None, sensors: str | None) -> str | None:
    """The sensor profile to apply: the one asked for; without one, the scenario's own sensors
    (None) or, with no scenario either, `DEFAULT_SENSOR_PROFILE` (the interactive SITL's)."""
    if sensors is not None or scenario is not None:
        return sensors
    return DEFAULT_SENSOR_PROFILE


def vehicle_sensors(n: Node) -> VehicleSensors:
    """The vehicle YAML's `sensors` section (absent: every figure zero, GPS profile `ideal`)."""
    if not n.data:
        return NO_VEHICLE_SENSORS
    n.reject_unknown({"imu", "mag", "baro", "gps", "field"})
    imu = _imu_values(n.get_section("imu"), None)
    mag = _mag(n.get_section("mag"), MagConfig())
    baro = _baro(n.get_section("baro"), BaroConfig())
    fn = n.get_section("field")
    fn.reject_unknown({"imu", "mag", "baro"})
    field_imu = {**imu, **_imu_values(fn.get_section("imu"), None)}
    for a in ("accel", "gyro"):  # the overlay's σ or density replaces the other
        over = fn.get_section("imu")
        if f"{a}_noise" in over:
            field_imu.pop(f"{a}_noise_density", None)
        if f"{a}_noise_density" in over:
            field_imu.pop(f"{a}_noise", None)
    field_mag = _mag(fn.get_section("mag"), mag)
    field_baro = _baro(fn.get_section("baro"), baro)
    g = n.get_section("gps")
    g.reject_unknown({"profile", "rate_hz", "latency", "profiles"})
    common = replace(GpsConfig(), rate_hz=g.get_float("rate_hz", 10.0, lo=0.0, hi=50.0, lo_open=True),
                     latency=g.get_float("latency", 0.11, lo=0.0, hi=2.0))
    pn = g.get_section("profiles")
    pn.reject_unknown(set(VEHICLE_GPS))
    profiles = {name: replace(_gps_profile(pn.get_section(name), common), profile=name)
                for name in VEHICLE_GPS}
    profiles["ideal"] = replace(IDEAL_GPS, rate_hz=common.rate_hz, latency=common.latency)
    default = g.get_str("profile", "standard", choices=GPS_PROFILES)
    return VehicleSensors(imu=imu, mag=mag, baro=baro, gps_profile=default, gps=profiles,
                          field_imu=field_imu, field_mag=field_mag, field_baro=field_baro)


def _switch(n: Node, key: str) -> str | None:
    """``off`` / ``on`` / None (a mapping or absent)."""
    raw = n.raw(key)
    if isinstance(raw, str) or isinstance(raw, bool):
        if raw is False or raw == "off":
            return "off"
        if raw is True or raw == "on":
            return "on"
        raise n.error(key, f"must be off, on or a mapping, got {raw!r}")
    return None


def suite_config(n: Node, vs: VehicleSensors, phys: float) -> tuple[SuiteConfig, ImuConfig]:
    """The scenario's `sensors` node (its `state` key is parsed by the caller)."""
    suite = n.get_str("suite", "ideal", choices=SUITES)
    field = suite == "field"
    real = suite == "realistic" or field
    imu_base = (vs.field_imu if vs.field_imu is not None else vs.imu) if field else vs.imu if real else {}
    imu = imu_config(imu_base, _imu_values(n.get_section("imu"), phys), phys)
    # defaults: the vehicle's figures (realistic, field) or the noise-free sensor at the vehicle's field
    mag0 = vs.mag if real else replace(vs.mag, noise=0.0, hard_iron=(0.0, 0.0, 0.0))
    baro0 = vs.baro if real else BaroConfig(rate_hz=None)
    if field:
        mag0 = vs.field_mag or mag0
        baro0 = vs.field_baro or baro0
    default_gps = "field" if field else vs.gps_profile
    sw = _switch(n, "mag")
    mag = replace(mag0, enabled=False) if sw == "off" else mag0 if sw == "on" else _mag(n.get_section("mag"), mag0)
    sw = _switch(n, "baro")
    baro = replace(baro0, enabled=False) if sw == "off" else baro0 if sw == "on" else _baro(n.get_section("baro"), baro0)
    profiles = vs.gps or {"ideal": IDEAL_GPS}
    raw = n.raw("gps")
    if isinstance(raw, str) or raw is None or isinstance(raw, bool):
        name = (default_gps if real else "ideal") if raw is None else ("off" if raw is False else raw)
        if name not in GPS_PROFILES:
            raise n.error("gps", f"must be one of {', '.join(GPS_PROFILES)} or a mapping, got {raw!r}")
        gps = GpsConfig(profile="off") if name == "off" else profiles.get(name, replace(IDEAL_GPS, profile=name))
    else:
        g = n.get_section("gps")
        name = g.get_str("profile", default_gps if real else "ideal", choices=GPS_PROFILES)
        base = GpsConfig(profile="off") if name == "off" else profiles.get(name, replace(IDEAL_GPS, profile=name))
        gps = _gps_profile(g, base, extra=("profile", "rate_hz", "latency"))
    return SuiteConfig(suite, mag, baro, gps), imu
