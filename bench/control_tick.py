"""Benchmark: µs per control tick for every controller (target ftdo ≤ 30 µs, docs/benchmarks.md).

Replays 10 s of measurements recorded from a case-b closed-loop flight (500 Hz, so the observers
see real, non-zero errors) through each controller, open loop. Prints, per controller, the
median over runs of the median per-tick time and of the mean per-tick time, and the ratio to the
`none` controller (backstepping alone) measured in the same run.

    python bench/control_tick.py [--runs 5] [--seconds 10]
"""

from __future__ import annotations

import argparse
import statistics
import time
from importlib import resources

import yaml

from autopilot.control import CONTROLLER_NAMES, AirframeModel, Mixer, control_tick, make_controller
from autopilot.control.types import Measurement, Reference
from vehicle_sim.simulator import Simulator


def record(seconds: float) -> tuple[AirframeModel, list[Measurement], Reference]:
    text = resources.files("vehicle_sim").joinpath("data/glmav.yaml").read_text(encoding="utf-8")
    af = AirframeModel.from_dict(yaml.safe_load(text))
    sim = Simulator({
        "inertia_scale": 1.5, "seed": 1,
        "initial": {"pos": [0.0, 0.0, 0.5], "euler": [0.0, 0.0, 0.3]},
        "disturbances": [{"type": "paper_force"}, {"type": "paper_moment", "onsets": [2, 2, 2]}],
        "sensors": {"state": {"noise": "paper_c"}},
    })
    ctl = make_controller("ftdo", af)
    ref = Reference(pos=(1.0, 1.0, 1.0))
    m = sim.measurement
    ctl.reset(m.t, m)
    mixer = Mixer(af)
    trace = []
    for _ in range(int(seconds * 500)):
        trace.append(Measurement(m.t, m.pos, m.vel, m.euler, m.rates))
        cmd = control_tick(ctl, mixer, m.t, m, ref).command  # type: ignore[union-attr]
        sim.step(cmd)
        m = sim.step(cmd)
    return af, trace, ref


def time_controller(name: str, af: AirframeModel, trace: list[Measurement],
                    ref: Reference) -> tuple[float, float]:
    ctl = make_controller(name, af)
    ctl.reset(trace[0].t, trace[0])
    mixer = Mixer(af)
    per = []
    clock = time.perf_counter_ns
    t0 = clock()
    for m in trace:
        a = clock()
        control_tick(ctl, mixer, m.t, m, ref)  # controller → mixer → controller
        per.append(clock() - a)
    total = clock() - t0
    return statistics.median(per) / 1000.0, total / len(trace) / 1000.0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--seconds", type=float, default=10.0)
    args = ap.parse_args()
    af, trace, ref = record(args.seconds)
    res: dict[str, list[tuple[float, float]]] = {n: [] for n in CONTROLLER_NAMES}
    for _ in range(args.runs):  # interleaved, so machine noise hits every controller alike
        for n in CONTROLLER_NAMES:
            res[n].append(time_controller(n, af, trace, ref))
    base = statistics.median(r[0] for r in res["none"])
    print(f"control tick, {len(trace)} ticks × {args.runs} runs (case b+c trace, 500 Hz)")
    print(f"{'controller':10s} {'median µs':>10s} {'mean µs':>9s} {'× none':>7s}")
    for n in CONTROLLER_NAMES:
        med = statistics.median(r[0] for r in res[n])
        mean = statistics.median(r[1] for r in res[n])
        print(f"{n:10s} {med:10.2f} {mean:9.2f} {med / base:7.2f}")


if __name__ == "__main__":
    main()
