"""The simulated flight battery: capacity, open-circuit voltage, internal resistance (voltage sag)
and a current drawn by the rotors' aerodynamic power, integrated every physics step.

Model (our assumption, not the paper's):

- shaft power from the rotor drag torques of eq. (3): τ_i = γ_i Ω_i², so P_i = τ_i Ω_i = γ_i Ω_i³
  (the Ω³ law; coefficients γ1, γ2 of Table 1; 35 W at hover,
  docs/model.md#parameters-table-1-of-the-paper);
- electric power P_el = (γ1 |Ω1|³ + γ2 |Ω2|³) / η + P_avionics, with η = `efficiency`
  (motors and ESCs, shaft / electric) and P_avionics the constant electronics load;
- open-circuit voltage OCV(s) = cells · (v_empty + (v_full − v_empty) · s), linear in the state of
  charge s ∈ [0, 1];
- terminal voltage under load V = OCV − I R_int with I = P_el / V, i.e. the high root of
  V² − OCV·V + P_el R_int = 0 (beyond the maximum-power point, V = OCV/2);
- charge: s decreases by I dt / capacity; it stops at 0 (the battery is then "depleted"; the plant
  does not cut the motors — the autopilot's battery failsafe acts well before).

Scenario key ``battery`` (all optional): `capacity_mah` 2200 (10…100000), `initial_charge` 1.0
(0…1), `cells` 3 (1…14), `v_full` 4.2 V, `v_empty` 3.5 V per cell, `r_int` 0.03 Ω (pack,
0…2), `efficiency` 0.7 (0.05…1), `p_avionics` 1.5 W (0…200).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from vehicle_sim.schema import Node


@dataclass(frozen=True)
class BatteryConfig:
    capacity_mah: float = 2200.0
    initial_charge: float = 1.0
    cells: int = 3
    v_full: float = 4.2  # per cell [V]
    v_empty: float = 3.5  # per cell [V]
    r_int: float = 0.03  # pack [Ω]
    efficiency: float = 0.7  # η, shaft / electric
    p_avionics: float = 1.5  # [W]


BATTERY_KEYS = ("capacity_mah", "initial_charge", "cells", "v_full", "v_empty", "r_int", "efficiency",
                "p_avionics")


def parse_battery(n: Node) -> BatteryConfig:
    """The scenario's ``battery`` section (ConfigError names file, key and range)."""
    n.reject_unknown(BATTERY_KEYS)
    d = BatteryConfig()
    v_full = n.get_float("v_full", d.v_full, lo=1.0, hi=5.0)
    v_empty = n.get_float("v_empty", d.v_empty, lo=1.0, hi=5.0)
    if v_empty >= v_full:
        raise n.error("v_empty", f"must be below v_full = {v_full:g} V, got {v_empty:g}")
    return BatteryConfig(
        capacity_mah=n.get_float("capacity_mah", d.capacity_mah, lo=10.0, hi=100000.0),
        initial_charge=n.get_float("initial_charge", d.initial_charge, lo=0.0, hi=1.0),
        cells=n.get_int("cells", d.cells, lo=1, hi=14),
        v_full=v_full,
        v_empty=v_empty,
        r_int=n.get_float("r_int", d.r_int, lo=0.0, hi=2.0),
        efficiency=n.get_float("efficiency", d.efficiency, lo=0.05, hi=1.0),
        p_avionics=n.get_float("p_avionics", d.p_avionics, lo=0.0, hi=200.0),
    )


class Battery:
    """State of charge, voltage and current; `step` once per physics step (plain floats)."""

    __slots__ = ("cfg", "gamma1", "gamma2", "charge", "voltage", "current", "power", "consumed_mah",
                 "consumed_wh", "_cap_as", "_ocv0", "_docv", "_inv_eff", "_p_av", "_r_int")

    def __init__(self, cfg: BatteryConfig, gamma1: float, gamma2: float) -> None:
        self.cfg = cfg
        self.gamma1 = gamma1  # γ1 [N·m·s²/rad²]
        self.gamma2 = gamma2  # γ2
        self._cap_as: float = cfg.capacity_mah * 3.6  # [A·s]
        self._ocv0: float = cfg.cells * cfg.v_empty
        self._docv: float = cfg.cells * (cfg.v_full - cfg.v_empty)
        self._inv_eff = 1.0 / cfg.efficiency
        self._p_av: float = cfg.p_avionics  # the config's floats, read every step
        self._r_int: float = cfg.r_int
        self.charge: float = cfg.initial_charge  # s ∈ [0, 1]
        self.consumed_mah = 0.0
        self.consumed_wh = 0.0
        self.power = 0.0
        self.current = 0.0
        self.voltage = self.ocv

    @property
    def ocv(self) -> float:
        """OCV(s) = cells (v_empty + (v_full − v_empty) s)."""
        return self._ocv0 + self._docv * self.charge

    @property
    def depleted(self) -> bool:
        return self.charge <= 0.0

    def load(self, w1: float, w2: float) -> tuple[float, float, float]:
        """(P_el [W], V [V], I [A]) drawn at rotor speeds Ω1, Ω2 now (no state change)."""
        a1, a2 = abs(w1), abs(w2)
        p = (self.gamma1 * a1 * a1 * a1 + self.gamma2 * a2 * a2 * a2) * self._inv_eff + self._p_av
        ocv = self._ocv0 + self._docv * self.charge
        disc = ocv * ocv - 4.0 * p * self._r_int
        v = 0.5 * (ocv + math.sqrt(disc)) if disc > 0.0 else 0.5 * ocv  # V² − OCV V + P R = 0
        return p, v, (p / v if v > 0.0 else 0.0)

    def step(self, dt: float, w1: float, w2: float) -> None:
        """Draw the current of Ω1, Ω2 for dt seconds."""
        p, v, i = self.load(w1, w2)
        self.power, self.voltage, self.current = p, v, i
        if self.charge > 0.0:
            self.consumed_mah += i * dt / 3.6
            self.consumed_wh += p * dt / 3600.0
            c = self.charge - i * dt / self._cap_as
            self.charge = c if c > 0.0 else 0.0
