"""Headless simulator demo (`coax-sim-demo`): open-loop hover at the trimmed rotor speeds.

Starts in the air at the paper's initial condition (ξ(0) = (0, 0, 0.5) m, ψ(0) = 0.3 rad), holds
Ω1, Ω2 at the yaw-balanced hover trim with δ = 0 and prints how far the vehicle drifted and how
fast the simulation ran. With no controller, any disturbance or noise in a scenario file shows up
as drift: that is the point of the autopilot.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time

from vehicle_sim.rotor import hover_speeds
from vehicle_sim.schema import ConfigError
from vehicle_sim.sim_config import (
    PACKAGED_SCENARIOS,
    load_config,
    load_config_file,
    packaged_scenario,
)
from vehicle_sim.simulator import Simulator

DEFAULT_SCENARIO = {"initial": {"pos": [0.0, 0.0, 0.5], "euler": [0.0, 0.0, 0.3]}}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="coax-sim-demo", description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=10.0, help="simulated seconds (default 10)")
    ap.add_argument("--scenario", help="scenario YAML, or a packaged one: " + ", ".join(PACKAGED_SCENARIOS)
                    + " (default: in the air at the paper's ξ(0), ψ(0), no disturbance)")
    ap.add_argument("--inertia-scale", type=float, default=None, help="plant J_true = s·J (paper ΔJ = 0.5J: 1.5)")
    args = ap.parse_args(argv)
    if not (args.duration > 0 and math.isfinite(args.duration)):
        print("coax-sim-demo: --duration must be a positive number of seconds", file=sys.stderr)
        return 2
    try:
        if args.scenario in PACKAGED_SCENARIOS and not os.path.exists(args.scenario):
            cfg = load_config_file(packaged_scenario(args.scenario))
        elif args.scenario:
            cfg = load_config_file(args.scenario)
        else:
            sc = dict(DEFAULT_SCENARIO)
            if args.inertia_scale is not None:
                sc["inertia_scale"] = args.inertia_scale
            cfg = load_config(sc, "<demo>")
    except ConfigError as exc:
        print(f"coax-sim-demo: {exc}", file=sys.stderr)
        return 2
    sim = Simulator(cfg)
    w1, w2 = hover_speeds(sim.cfg.plant)
    p0 = sim.pos
    n = round(args.duration / sim.dt)
    t0 = time.perf_counter()
    for _ in range(n):
        sim.step_physical(w1, w2, 0.0, 0.0, True)
    wall = time.perf_counter() - t0
    drift = math.dist(sim.pos, p0)
    print(f"coax-sim-demo: open-loop hover, Ω1 = {w1:.1f} rad/s, Ω2 = {w2:.1f} rad/s, δ = 0")
    print(f"  sim time       {sim.t:.3f} s ({n} steps at {sim.cfg.physics_rate_hz:g} Hz)")
    print(f"  wall time      {wall:.3f} s ({1e6 * wall / n:.1f} µs/step)")
    print(f"  real-time x    {sim.t / wall:.1f}")
    print(f"  final position ({sim.pos[0]:.6f}, {sim.pos[1]:.6f}, {sim.pos[2]:.6f}) m, drift {drift:.3e} m")
    print(f"  attitude       φ {sim.euler[0]:.6f}, θ {sim.euler[1]:.6f}, ψ {sim.euler[2]:.6f} rad")
    print(f"  landed         {sim.landed}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
