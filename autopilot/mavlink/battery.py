"""A simulated battery, so BATTERY_STATUS and SYS_STATUS carry numbers that move with the flight.

Model (our assumption, not the paper's): the electrical power is the rotors' aerodynamic power
divided by a drive efficiency. A rotor's drag torque is τ = γ Ω² (the paper's γ1, γ2, eq. 3), so
its shaft power is P = τ Ω = γ Ω³, and

    P_el = (γ1 Ω1³ + γ2 Ω2³) / BAT_EFF + P_idle

The cell voltage falls linearly with the state of charge between BAT_V_EMPTY and BAT_V_CHARGED
and sags by I·R_int; the current is I = P_el / V. Plain floats: it is integrated every poll.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from autopilot.params import ParamRegistry

P_IDLE_W = 1.5  # avionics power [W]


def define_battery_params(reg: ParamRegistry) -> None:
    """The BAT_* parameters (idempotent)."""
    reg.define("BAT_CAPACITY", float, 2200.0, 100.0, 20000.0, "mAh", "Simulated battery capacity")
    reg.define("BAT_N_CELLS", int, 3, 1, 12, "", "Simulated battery series cells")
    reg.define("BAT_V_CHARGED", float, 4.2, 3.0, 4.5, "V", "Cell voltage when full")
    reg.define("BAT_V_EMPTY", float, 3.5, 2.5, 4.0, "V", "Cell voltage when empty")
    reg.define("BAT_R_INT", float, 0.02, 0.0, 1.0, "Ohm", "Battery internal resistance")
    reg.define("BAT_EFF", float, 0.7, 0.1, 1.0, "", "Motor and ESC efficiency (shaft / electric)")


@dataclass(slots=True)
class BatteryState:
    voltage: float = 0.0  # [V] under load
    current: float = 0.0  # [A]
    consumed_mah: float = 0.0
    consumed_wh: float = 0.0
    remaining: float = 1.0  # state of charge 0..1
    cells: int = 3


class SimulatedBattery:
    """Integrates the model above on the autopilot clock."""

    def __init__(self, reg: ParamRegistry, gamma1: float, gamma2: float) -> None:
        define_battery_params(reg)
        self.reg = reg
        self.gamma1 = gamma1  # γ1 [N·m·s²/rad²]
        self.gamma2 = gamma2  # γ2
        self.state = BatteryState()
        self._t: float | None = None
        self.update(0.0, 0.0, 0.0)

    def update(self, t: float, omega1: float, omega2: float) -> BatteryState:
        s = self.state
        reg = self.reg
        cells = int(reg.get("BAT_N_CELLS"))
        cap_ah = reg.get_float("BAT_CAPACITY") / 1000.0
        v_full, v_empty = reg.get_float("BAT_V_CHARGED"), reg.get_float("BAT_V_EMPTY")
        # P = γ1 Ω1³ + γ2 Ω2³ (shaft power), electric = shaft / η + idle
        p_el = (self.gamma1 * abs(omega1) ** 3 + self.gamma2 * abs(omega2) ** 3) / reg.get_float(
            "BAT_EFF"
        ) + P_IDLE_W
        ocv = cells * (v_empty + (v_full - v_empty) * s.remaining)
        r = reg.get_float("BAT_R_INT")
        # V = OCV − I R and I = P / V  →  V² − OCV·V + P R = 0 (take the high root)
        disc = ocv * ocv - 4.0 * p_el * r
        v = 0.5 * (ocv + math.sqrt(disc)) if disc > 0.0 else 0.5 * ocv
        i = p_el / v if v > 0.0 else 0.0
        if self._t is not None and t > self._t:
            dt = t - self._t
            s.consumed_mah += i * dt / 3.6
            s.consumed_wh += p_el * dt / 3600.0
            s.remaining = max(0.0, 1.0 - s.consumed_mah / 1000.0 / cap_ah)
        self._t = t
        s.voltage, s.current, s.cells = v, i, cells
        return s
