"""Benchmark: Crazyflow's world-steps per wall second, the figure issue 33 compares the batched
core with (docs/batch.md#figures): `Sim(n_worlds=1024, freq=500, integrator=rk4)` with attitude
control (a quadrotor), `step(10)` timed, pinned to one core as `taskset -c 0` does.

Crazyflow is not a dependency of this project (JAX and MuJoCo on the CPU): `pip install
crazyflow` first; without it this prints why and exits 2. Run it right after
`python bench/batch_rtf.py` so that both see the same load (`uptime` before each).

Run: `python bench/crazyflow_rtf.py [--worlds N] [--integrator rk4|euler] [--calls C]
[--repeats R] [--cpu C]`.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--worlds", type=int, default=1024)
    ap.add_argument("--integrator", default="rk4")
    ap.add_argument("--calls", type=int, default=50, help="step(10) calls per timed run")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--cpu", type=int, default=0, help="CPU to pin to before JAX starts (-1: none)")
    a = ap.parse_args()
    if a.cpu >= 0:  # before the import: XLA sizes its thread pool from the affinity
        os.sched_setaffinity(0, {a.cpu})
    try:
        import jax
        import numpy as np
        from crazyflow.control import Control
        from crazyflow.sim import Sim
        from crazyflow.sim.integration import Integrator
    except ImportError as e:
        print(f"crazyflow not importable ({e}): pip install crazyflow", file=sys.stderr)
        return 2
    sim = Sim(n_worlds=a.worlds, freq=500, integrator=Integrator(a.integrator), control=Control.attitude)
    sim.reset()
    cmd = np.zeros((a.worlds, 1, 4))
    cmd[..., 3] = 0.3  # collective thrust [N]: about the cf21B's hover
    sim.attitude_control(cmd)
    for _ in range(a.calls):  # compile, and one untimed run (the first ran 20x slower here)
        sim.step(10)
    jax.block_until_ready(sim.data)
    wall, cpu = [], []
    for _ in range(a.repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        for _ in range(a.calls):
            sim.step(10)
        jax.block_until_ready(sim.data)
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    steps = a.worlds * 10 * a.calls
    print(f"crazyflow {a.integrator}, {a.worlds} worlds, freq 500, step(10) x {a.calls}, {a.repeats} repeats, "
          f"CPU {a.cpu}, jax {jax.__version__}, devices {jax.devices()}")
    for kind, xs in (("wall", wall), ("CPU", cpu)):
        runs = ", ".join(f"{steps / x / 1e6:.3f}" for x in xs)
        print(f"  [{kind:4s}] {steps / statistics.median(xs) / 1e6:.3f} M world-steps/s (runs {runs})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
