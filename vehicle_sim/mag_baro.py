"""Magnetometer and barometer models (docs/model.md#sensors), each with its own seeded streams.

Magnetometer: the Earth field at the home, B_ned from declination D, inclination I and
intensity F (B_N = F cos I cos D, B_E = F cos I sin D, B_D = F sin I), constant over the flight
area, rotated into the body by the TRUE attitude, plus a hard-iron offset (body) and white noise:
m_b = R(q)ᵀ B + b_hi + σ w (FLU; the link flips to FRD). The `field` magnetometer
(docs/model.md#field-sensors) adds soft iron W (3×3, row-major; identity: none) and an
interference proportional to the battery current I (the motors' and wires' field, body):
m_b = W R(q)ᵀ B + b_hi + k_I I + σ w.

Barometer: the ISA static pressure of the true altitude h = home_alt + z,
p = p0 (1 − 2.25577e−5 h)^5.25588, plus white noise, a slow drift (a random walk of the pressure
offset), and optionally a ground effect (rotor downwash raises the static pressure below a height,
so the altitude reads low near the ground: Δp = dp (1 − z/h_ge) × the thrust fraction). The
reported pressure altitude is the ISA inverse of the measured pressure, as a real driver's.
The `field` barometer adds the static-pressure error of the airframe's flow, PX4's and
ArduPilot's model (EKF2_PCOEF_*, BARO1_WCF_*): Δp = ½ρ (Kx u² + Ky v² + Kz w²), (u, v, w) the
body-frame air-relative velocity, and a prop-wash offset Δp = dp_pw × the thrust fraction.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Final

from simlink.frames import rotate_to_body
from vehicle_sim.rng import NormalStream

Vec3 = tuple[float, float, float]
ZERO3: Vec3 = (0.0, 0.0, 0.0)  # not Final: a Final tuple read as a default argument was unset (mypyc)
IDENTITY9: tuple[float, ...] = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
R_AIR: Final = 287.05  # specific gas constant of dry air [J/(kg·K)]
P0_PA: Final = 101325.0  # ISA sea-level pressure [Pa]
T0_C: Final = 15.0  # ISA sea-level temperature [°C]
LAPSE: Final = 0.0065  # ISA temperature lapse [K/m]
_K: Final = 2.25577e-5  # ISA troposphere constants (h in m)
_N: Final = 5.25588


def isa_pressure(h: float) -> float:
    """ISA static pressure [Pa] at geopotential altitude h [m] (troposphere; 0 above 44 km)."""
    return P0_PA * (1.0 - _K * h) ** _N if h < 44000.0 else 0.0


def isa_altitude(p: float) -> float:
    """The ISA altitude [m] of static pressure p [Pa] (the inverse of `isa_pressure`)."""
    return (1.0 - (p / P0_PA) ** (1.0 / _N)) / _K if p > 0.0 else 44330.0


@dataclass(frozen=True, slots=True)
class MagConfig:
    enabled: bool = True
    rate_hz: float = 100.0
    declination_deg: float = 0.0  # D, east of true north positive
    inclination_deg: float = 0.0  # I, down positive
    intensity: float = 0.0  # F [gauss]
    noise: float = 0.0  # σ per axis [gauss]
    hard_iron: Vec3 = ZERO3  # body FLU offset [gauss]
    soft_iron: tuple[float, ...] = IDENTITY9  # W, row-major 3×3 (identity: none)
    current_coeff: Vec3 = ZERO3  # k_I, body FLU [gauss/A] (interference ∝ battery current)

    @property
    def field_nwu(self) -> Vec3:
        """B in the world NWU frame [gauss]."""
        d, i, f = math.radians(self.declination_deg), math.radians(self.inclination_deg), self.intensity
        n, e, dn = f * math.cos(i) * math.cos(d), f * math.cos(i) * math.sin(d), f * math.sin(i)
        return (n, -e, -dn)


@dataclass(frozen=True, slots=True)
class BaroConfig:
    enabled: bool = True
    rate_hz: float | None = 50.0  # None: sampled at every exchange (the ideal barometer)
    noise: float = 0.0  # white σ [Pa]
    drift: float = 0.0  # random-walk σ of the pressure offset [Pa/√s]
    ground_effect_height: float = 0.0  # h_ge [m] (0: no ground effect)
    ground_effect_dp: float = 0.0  # Δp at z = 0 and hover thrust [Pa]
    pcoef_x: float = 0.0  # K: static pressure error / dynamic pressure, body x (PX4 EKF2_PCOEF_X*)
    pcoef_y: float = 0.0
    pcoef_z: float = 0.0
    propwash_dp: float = 0.0  # Δp at hover thrust (thrust fraction 1) [Pa]

    @property
    def airflow(self) -> bool:
        """Dynamic-pressure or prop-wash error configured (the `field` barometer)."""
        return self.pcoef_x != 0.0 or self.pcoef_y != 0.0 or self.pcoef_z != 0.0 or self.propwash_dp != 0.0


class Magnetometer:
    """Samples m_b (FLU gauss); `seq` counts samples (the link's freshness)."""

    __slots__ = ("cfg", "b_world", "_rng", "mag", "seq", "_soft", "_cur")

    def __init__(self, cfg: MagConfig, rng: NormalStream) -> None:
        self.cfg = cfg
        self.b_world = cfg.field_nwu
        self._rng = rng
        self.mag: Vec3 = (math.nan, math.nan, math.nan)
        self.seq = 0
        self._soft = tuple(cfg.soft_iron) != IDENTITY9
        ci = cfg.current_coeff
        self._cur = ci[0] != 0.0 or ci[1] != 0.0 or ci[2] != 0.0

    def sample(self, q: tuple[float, float, float, float], current: float = 0.0) -> None:
        c = self.cfg
        bx, by, bz = self.b_world
        mx, my, mz = rotate_to_body(q[0], q[1], q[2], q[3], bx, by, bz)
        if self._soft:
            w = c.soft_iron
            mx, my, mz = (w[0] * mx + w[1] * my + w[2] * mz, w[3] * mx + w[4] * my + w[5] * mz,
                          w[6] * mx + w[7] * my + w[8] * mz)
        if self._cur:
            ci = c.current_coeff
            mx, my, mz = mx + ci[0] * current, my + ci[1] * current, mz + ci[2] * current
        hi = c.hard_iron
        mx, my, mz = mx + hi[0], my + hi[1], mz + hi[2]
        if c.noise != 0.0:
            n0, n1, n2 = self._rng.three()
            s = c.noise
            mx, my, mz = mx + s * n0, my + s * n1, mz + s * n2
        self.mag = (mx, my, mz)
        self.seq += 1


class Barometer:
    """Samples static pressure [Pa], temperature [°C] and pressure altitude [m AMSL]."""

    __slots__ = ("cfg", "home_alt", "_rn", "_rd", "_dt", "offset", "pressure", "temp", "alt", "seq")

    def __init__(self, cfg: BaroConfig, home_alt: float, noise: NormalStream, drift: NormalStream,
                 dt: float) -> None:
        self.cfg = cfg
        self.home_alt = home_alt
        self._rn, self._rd = noise, drift
        self._dt = dt  # time between samples [s]
        self.offset = 0.0  # the drift's pressure offset [Pa]
        self.pressure = self.temp = self.alt = math.nan
        self.seq = 0

    def sample(self, z: float, thrust_frac: float, v_body: Vec3 = ZERO3) -> None:
        """One sample at height z [m], thrust fraction and body air-relative velocity [m/s]."""
        c = self.cfg
        h = self.home_alt + z
        p = isa_pressure(h)
        if c.drift != 0.0:
            self.offset += c.drift * math.sqrt(self._dt) * self._rd.one()
            p += self.offset
        if c.noise != 0.0:
            p += c.noise * self._rn.one()
        hge = c.ground_effect_height
        if hge > 0.0 and z < hge and thrust_frac > 0.0:
            p += c.ground_effect_dp * (1.0 - max(z, 0.0) / hge) * min(thrust_frac, 1.5)
        if c.airflow:
            rho = isa_pressure(h) / (R_AIR * (T0_C + 273.15 - LAPSE * h))
            u, v, w = v_body
            p += 0.5 * rho * (c.pcoef_x * u * u + c.pcoef_y * v * v + c.pcoef_z * w * w)
            p += c.propwash_dp * min(max(thrust_frac, 0.0), 1.5)
        self.pressure = p
        self.temp = T0_C - LAPSE * h
        # an uncorrupted barometer reports the true altitude itself (not its ISA round trip, which
        # differs in the last bits): the link's pressure altitude before the sensor models
        self.alt = isa_altitude(p) if self.corrupted else h
        self.seq += 1

    @property
    def corrupted(self) -> bool:
        c = self.cfg
        return (c.noise != 0.0 or c.drift != 0.0 or (c.ground_effect_height > 0.0 and c.ground_effect_dp != 0.0)
                or c.airflow)
