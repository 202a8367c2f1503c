"""Benchmark: cost of one full 1 kHz simulator step (actuators, environment, sensors included).

Prints, for each configuration, the median over several runs of µs per physics step and the
simulated seconds per wall second; when `rotorpy` is importable, the same figures for RotorPy's
default quadrotor (Crazyflie parameters, `Multirotor.step`, 1 ms, hovering at its trim) measured
in the same run, and the ratio. Run: `python bench/sim_step.py [--steps N] [--runs R]`.

The ground cases (docs/model.md#ground-contact-ours): hovering 100 m up with the ground on (the
clearance test only), at rest on the ground (asleep) disarmed and armed at idle, and sliding
(a 2 N push, the contact RK4 every step). To compare with another tree, run this script there
`--ref TREE` (a checkout of another commit, e.g. `git archive main | tar -x -C /tmp/main`): each
case runs in two worker processes, one with this tree and one with TREE first on the import path,
alternated run by run so that the shared machine's load hits both alike; prints both medians and
the ratio this/ref. The workers time with the process's CPU clock (`time.process_time`): on an
oversubscribed machine a wall clock also counts the time the worker waited for a core.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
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
    "hover, ground on, 100 m up": {"initial": AIR},
    "at rest on the ground, disarmed": {},
    "at rest on the ground, armed idle": {},
    "sliding on the ground (2 N push)": {"disturbances": [{"type": "force_step", "value": [2.0, 0.0, 0.0]}]},
}
#: the command per case: the hover trim (default), rotors off and disarmed, or armed at Ω_min
COMMAND = {"at rest on the ground, disarmed": "off", "at rest on the ground, armed idle": "idle",
           "sliding on the ground (2 N push)": "off"}


CLOCK = time.perf_counter  # the workers of --ref: time.process_time


def run_coax(cfg: dict, steps: int, command: str = "hover") -> float:
    """µs per step of one run (after 2 s of settling for the ground cases: the rotor speed's
    lag converges to the last bit in ≈ 1.7 s at idle, from then on a resting vehicle's inputs
    repeat exactly and its step is the cheapest)."""
    sim = Simulator(cfg)
    w1, w2 = hover_speeds(sim.cfg.plant)
    armed = True
    if command == "off":
        w1 = w2 = 0.0
        armed = False
    elif command == "idle":
        w1 = w2 = sim.limits.omega_min
    step = sim.step_physical
    if command != "hover":
        for _ in range(2000):
            step(w1, w2, 0.0, 0.0, armed)
    t0 = CLOCK()
    for _ in range(steps):
        step(w1, w2, 0.0, 0.0, armed)
    return (CLOCK() - t0) / steps * 1e6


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


def _worker() -> None:
    """`--worker`: one case name per input line, its µs/step (CPU time) per output line."""
    global CLOCK
    CLOCK = time.process_time
    for line in sys.stdin:
        name, steps = json.loads(line)
        print(run_coax(CASES[name], steps, COMMAND.get(name, "hover")), flush=True)


def compare(ref: str, steps: int, runs: int) -> None:
    """Every case in this tree and in `ref`, in two worker processes, alternated per run."""
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    procs = {}
    for label, tree in (("this", here), ("ref", os.path.abspath(ref))):
        env = dict(os.environ, PYTHONPATH=tree)
        procs[label] = subprocess.Popen([sys.executable, os.path.abspath(__file__), "--worker"], env=env,
                                        cwd=tree, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    times: dict[str, dict[str, list[float]]] = {lb: {n: [] for n in CASES} for lb in procs}
    for k in range(runs):
        for name in CASES:
            order = ("this", "ref") if k % 2 == 0 else ("ref", "this")
            for lb in order:
                p = procs[lb]
                p.stdin.write(json.dumps([name, steps]) + "\n")  # type: ignore[union-attr]
                p.stdin.flush()  # type: ignore[union-attr]
                times[lb][name].append(float(p.stdout.readline()))  # type: ignore[union-attr]
    for p in procs.values():
        p.stdin.close()  # type: ignore[union-attr]
        p.wait()
    print(f"this tree against {ref} (median of {runs} alternated runs x {steps} steps, CPU µs/step)")
    for name in CASES:
        a, b = statistics.median(times["this"][name]), statistics.median(times["ref"][name])
        print(f"  {name:38s} {a:8.2f}  ref {b:8.2f}   ratio {a / b:5.2f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=3000)
    ap.add_argument("--runs", type=int, default=11)
    ap.add_argument("--ref", default=None, help="another checkout: compare with it, run by run")
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        _worker()
        return
    if args.ref:
        compare(args.ref, args.steps, args.runs)
        return
    rp = rotorpy_runner()
    rp_steps = max(100, args.steps // 20)
    # Round-robin: every round runs every configuration once, so load on this shared machine
    # hits all of them alike and the ratios are measured under the same conditions.
    times: dict[str, list[float]] = {name: [] for name in CASES}
    rp_times: list[float] = []
    for _ in range(args.runs):
        for name, cfg in CASES.items():
            times[name].append(run_coax(cfg, args.steps, COMMAND.get(name, "hover")))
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
