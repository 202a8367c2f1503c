"""Closed-loop harness for the control tests: simulator core + a controller in one process.

1 kHz physics (the simulator's RK4 step), control at 500 Hz with zero-order hold, actuator
limits and lags from the packaged glmav.yaml (docs/model.md#actuators-ours), plant inertia 1.5 J
(ΔJ = 0.5 J), the paper's initial state ξ(0) = [0, 0, 0.5], ψ(0) = 0.3 in the air, set-point
[1, 1, 1], ψd = 0.
It lives with the tests because it imports vehicle_sim (the control core must not).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from importlib import resources
from typing import Any

import yaml

from autopilot.control import AirframeModel, Mixer, control_tick, make_controller
from autopilot.control.types import Reference
from vehicle_sim.simulator import Simulator

SETPOINT = (1.0, 1.0, 1.0)


def nominal_airframe() -> AirframeModel:
    """The controller's model from the same file the plant reads (nominal J)."""
    text = resources.files("vehicle_sim").joinpath("data/glmav.yaml").read_text(encoding="utf-8")
    return AirframeModel.from_dict(yaml.safe_load(text), "vehicle_sim/data/glmav.yaml")


def paper_config(case: str, seed: int = 1) -> dict[str, Any]:
    """Scenario dict for the paper's cases: a (=b plant), b, c (noise), `physical` (moments in N·m)."""
    reading = "physical" if case == "physical" else "normalized"
    cfg: dict[str, Any] = {
        "inertia_scale": 1.5,
        "physics_rate_hz": 1000,
        "seed": seed,
        "initial": {"pos": [0.0, 0.0, 0.5], "euler": [0.0, 0.0, 0.3]},
        "disturbances": [
            {"type": "paper_force", "reading": "normalized"},
            {"type": "paper_moment", "reading": reading},
        ],
    }
    if case == "c":
        cfg["sensors"] = {"state": {"noise": "paper_c"}}
    return cfg


@dataclass
class FlightResult:
    controller: str
    t: list[float] = field(default_factory=list)
    pos: list[tuple[float, float, float]] = field(default_factory=list)
    theta1: list[tuple[float, float, float]] = field(default_factory=list)
    fbar: list[tuple[float, float, float]] = field(default_factory=list)
    commands: list[tuple[float, float, float, float]] = field(default_factory=list)
    sat_ticks: int = 0
    sat_roll_pitch_ticks: int = 0
    held_ticks: int = 0
    limit_violations: int = 0  # commands outside [Ω_min, Ω_max] or |δ| > δ_max (every tick)
    first_saturation: float | None = None
    diverged: bool = False
    t_end: float = 0.0

    def rms(self, t0: float, t1: float) -> tuple[float, float, float]:
        """RMS of ξ − ξd per axis over [t0, t1] (control ticks)."""
        acc = [0.0, 0.0, 0.0]
        n = 0
        for t, p in zip(self.t, self.pos, strict=True):
            if t0 <= t <= t1:
                for i in range(3):
                    e = p[i] - SETPOINT[i]
                    acc[i] += e * e
                n += 1
        if n == 0:
            return (math.inf, math.inf, math.inf)
        return (math.sqrt(acc[0] / n), math.sqrt(acc[1] / n), math.sqrt(acc[2] / n))

    def peak(self, t0: float, t1: float) -> float:
        return max((max(abs(p[i] - SETPOINT[i]) for i in range(3))
                    for t, p in zip(self.t, self.pos, strict=True) if t0 <= t <= t1), default=0.0)


def fly(controller: str, case: str, t_final: float = 60.0, gains: dict | None = None,
        seed: int = 1, control_every: int = 2, record_every: int = 1,
        divergence_m: float = 20.0, overrides: dict | None = None) -> FlightResult:
    """Fly one scenario; records the TRUE position at every control tick (500 Hz)."""
    cfg = paper_config(case, seed)
    cfg.update(overrides or {})
    sim = Simulator(cfg)
    ctl = make_controller(controller, nominal_airframe(), gains)
    ref = Reference(pos=SETPOINT, yaw=0.0)
    meas = sim.measurement
    ctl.reset(meas.t, meas)
    res = FlightResult(controller)
    af = ctl.airframe
    mixer = Mixer(af, ctl.mixer_settings.exact, ctl.mixer_settings.combined_tilt)
    cmd = mixer.hover()
    lo, hi, dmax = af.omega_min - 1e-9, af.omega_max + 1e-9, af.delta_max + 1e-12
    n_ticks = int(round(t_final * 1000.0)) // control_every
    k = 0
    for k in range(n_ticks):
        mix = control_tick(ctl, mixer, meas.t, meas, ref)
        if mix is not None:  # else hold the last command, as the loop does
            cmd = mix.command
        it = ctl.internals
        if not (lo <= cmd.omega1 <= hi and lo <= cmd.omega2 <= hi and abs(cmd.delta_cx) <= dmax
                and abs(cmd.delta_cy) <= dmax):
            res.limit_violations += 1
        if it.saturation.any():
            res.sat_ticks += 1
            if res.first_saturation is None:
                res.first_saturation = meas.t
        if it.saturation.roll or it.saturation.pitch:
            res.sat_roll_pitch_ticks += 1
        if it.held_last_command:
            res.held_ticks += 1
        if k % record_every == 0:
            p = sim.pos
            res.t.append(sim.t)
            res.pos.append(p)
            res.theta1.append(it.theta1)
            res.fbar.append(sim.disturbance.fbar)
            res.commands.append((cmd.omega1, cmd.omega2, cmd.delta_cx, cmd.delta_cy))
        for _ in range(control_every):
            meas = sim.step(cmd, armed=True)
        p = sim.pos
        if not all(math.isfinite(x) for x in p) or max(abs(p[0] - 1.0), abs(p[1] - 1.0),
                                                       abs(p[2] - 1.0)) > divergence_m:
            res.diverged = True
            break
    res.t_end = sim.t
    return res
