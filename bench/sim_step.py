"""Benchmark: cost of one full 1 kHz simulator step (actuators, environment, sensors included).

Prints, for each configuration, the median over several runs of µs per physics step and the
simulated seconds per wall second; when `rotorpy` is importable, the same figures for RotorPy's
default quadrotor (Crazyflie parameters, `Multirotor.step`, 1 ms, hovering at its trim) measured
in the same run, and the ratio. Run: `python bench/sim_step.py [--steps N] [--runs R]`.
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable

from vehicle_sim.rotor import hover_speeds
from vehicle_sim.simulator import Simulator

AIR = {"pos": [0.0, 0.0, 100.0], "euler": [0.0, 0.0, 0.3]}
CASES = {
    "hover, ideal sensors": {"ground": False, "initial": AIR},
    # The paper's case c as the autopilot sees it: ΔJ = 0.5J, both disturbance profiles active
    # (normalized reading), σ 0.1 / 0.01 state noise every step, ideal IMU.
    "paper case c": {
        "ground": False,
        "initial": AIR,
        "inertia_scale": 1.5,
        "disturbances": [{"type": "paper_force", "onsets": [0, 0, 0]}, {"type": "paper_moment", "onsets": [0, 0, 0]}],
        "sensors": {"state": {"noise": "paper_c"}},
    },
    # The heaviest realistic set: paper case c (ΔJ, both disturbance profiles active, state noise
    # at 1 kHz) plus a noisy 1 kHz IMU, constant wind and a gust (drag evaluated per RK4 stage).
    "full: case c + IMU + wind + gust": {
        "ground": False,
        "initial": AIR,
        "inertia_scale": 1.5,
        "disturbances": [
            {"type": "paper_force", "onsets": [0, 0, 0]},
            {"type": "paper_moment", "onsets": [0, 0, 0]},
            {"type": "wind", "velocity": [2.0, 1.0, 0.0]},
            {"type": "gust", "sigma": [1.0, 1.0, 0.5]},
        ],
        "sensors": {"state": {"noise": "paper_c"},
                    "imu": {"accel_noise": 0.05, "gyro_noise": 0.003, "gyro_bias_sigma": 0.01}},
    },
}


def run_coax(cfg: dict, steps: int) -> float:
    """µs per step of one run."""
    sim = Simulator(cfg)
    w1, w2 = hover_speeds(sim.cfg.plant)
    step = sim.step_physical
    t0 = time.perf_counter()
    for _ in range(steps):
        step(w1, w2, 0.0, 0.0, True)
    return (time.perf_counter() - t0) / steps * 1e6


def rotorpy_runner() -> Callable[[int], float] | None:
    """A function running RotorPy's default quadrotor for n steps (µs per step), or None."""
    try:
        import numpy as np
        from rotorpy.vehicles.crazyflie_params import quad_params
        from rotorpy.vehicles.multirotor import Multirotor
    except ImportError:
        return None

    def run(steps: int) -> float:
        quad = Multirotor(quad_params)
        state = {k: np.array(v, dtype=float) for k, v in quad.initial_state.items()}
        hover = float(np.sqrt(quad.mass * 9.81 / (4 * quad_params["k_eta"])))
        control = {"cmd_motor_speeds": np.full(4, hover)}
        t0 = time.perf_counter()
        for _ in range(steps):
            state = quad.step(state, control, 1e-3)
        return (time.perf_counter() - t0) / steps * 1e6

    return run


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=3000)
    ap.add_argument("--runs", type=int, default=11)
    args = ap.parse_args()
    rp = rotorpy_runner()
    rp_steps = max(100, args.steps // 20)
    # Round-robin: every round runs every configuration once, so load on this shared machine
    # hits all of them alike and the ratios are measured under the same conditions.
    times: dict[str, list[float]] = {name: [] for name in CASES}
    rp_times: list[float] = []
    for _ in range(args.runs):
        for name, cfg in CASES.items():
            times[name].append(run_coax(cfg, args.steps))
        if rp is not None:
            rp_times.append(rp(rp_steps))
    print(f"coaxpilot simulator step at 1 kHz (median of {args.runs} runs x {args.steps} steps)")
    med = {name: statistics.median(v) for name, v in times.items()}
    for name, us in med.items():
        print(f"  {name:38s} {us:8.2f} µs/step   {1e3 / us:8.1f} sim s per wall s")
    if rp is None:
        print("  rotorpy not importable: comparison skipped (pip install rotorpy)")
        return
    r = statistics.median(rp_times)
    print(f"RotorPy Multirotor.step, Crazyflie hover, 1 ms (median of {args.runs} runs x {rp_steps} steps)")
    print(f"  {'rotorpy default quadrotor':38s} {r:8.2f} µs/step   {1e3 / r:8.1f} sim s per wall s")
    for name, us in med.items():
        print(f"  ratio rotorpy / coaxpilot [{name}]: {r / us:.0f}x")


if __name__ == "__main__":
    main()
