"""Benchmark: physics world-steps per wall second of the batched core (coaxbatch) on one core,
beside the scalar core stepping the same worlds one after the other (docs/batch.md#figures).

Two cases, each for a batch of N worlds (default 1 024) with the paper's profiles, wind and a
gust on and the worlds' parameters spread as a sweep's (`coaxbatch.flight.world_configs`):

- ``ftdo``: the closed loop, physics 1 kHz, the FTDO backstepping controller + mixer at 500 Hz on
  the true state (`fly_batch` / `fly_scalar`); with numba in two forms, "stepwise" (a compiled
  tick and a compiled plant step per call from Python, the disturbance schedule in numpy: the
  form before `coaxbatch.fused_kernel`) and "numba" (the fused loop, one call per block), so a
  run gives the before and after under the same load;
- ``rotor``: the plant alone, a new rotor/swashplate command for every world at every step
  (what an RL agent's "rotor" actions give).

The scalar figure is estimated from a subset: M worlds stepped one after the other (the same
configurations, the same steps) and scaled per world-step. Repeats interleave the batched and
the scalar runs so that the load of a shared machine falls on both; medians are printed, with
the ratio of the medians, twice: by wall clock and by the process's CPU time (`process_time`),
which a machine shared with other jobs inflates far less than the wall clock (on a saturated
machine the wall clock counts the time other jobs held the core). Memory per world: Python-heap bytes the batch holds after it is built
(tracemalloc), divided by N, and the same for one scalar world (Simulator + controller + mixer).

Run: `python bench/batch_rtf.py [--worlds N] [--steps S] [--repeats R] [--scalar-worlds M]
[--cpu C] [--ground]` (pinned to CPU C, default 0: one core, as `taskset -c 0`; `--ground`: the
worlds' ground contact on, far below them).
"""

from __future__ import annotations

import argparse
import gc
import os
import statistics
import time
import tracemalloc
from collections.abc import Callable

import numpy as np

from autopilot.control import Mixer
from coaxbatch import BatchController, BatchPlant, kernel
from coaxbatch.flight import circle, controllers, fly_batch, fly_scalar, world_configs
from vehicle_sim.simulator import Simulator

CRAZYFLOW_RK4_ONE_CORE = 1.30e6  # world-steps/s quoted in issue 33 (JAX quadrotor, RK4, one core)


def batch_runner(cfgs: list[dict], case: str, backend: str) -> Callable[[int], tuple[float, float]]:
    """A function timing `steps` more physics steps of the whole batch (built once, not timed).
    `backend` "stepwise": numba, the loop stepped from Python (one compiled tick and one
    compiled plant step per call, the disturbance schedule in numpy); "numba": the fused loop
    (`coaxbatch.fused_kernel`, one call per block of steps)."""
    fused = backend != "stepwise"
    backend = "numba" if backend == "stepwise" else backend
    plant = BatchPlant(cfgs, backend=backend)
    if case == "ftdo":
        ctl = BatchController(controllers("ftdo", cfgs), backend=backend)  # numba: the compiled tick too
        ref = circle()

        def run(steps: int) -> tuple[float, float]:
            t0, c0 = time.perf_counter(), time.process_time()
            fly_batch(plant, ctl, steps, ref, record=False, fused=fused)
            return time.perf_counter() - t0, time.process_time() - c0
        return run
    w1, w2 = plant.aw1.copy(), plant.aw2.copy()
    rng = np.random.default_rng(0)

    def run_rotor(steps: int) -> tuple[float, float]:
        acts = 1.0 + 0.01 * rng.standard_normal((steps, 4, plant.n))  # a new action each step
        t0, c0 = time.perf_counter(), time.process_time()
        for i in range(steps):
            a = acts[i]
            plant.step(w1 * a[0], w2 * a[1], 0.01 * a[2] - 0.01, 0.01 * a[3] - 0.01)
        return time.perf_counter() - t0, time.process_time() - c0
    return run_rotor


def scalar_run(cfgs: list[dict], case: str, steps: int) -> tuple[float, float]:
    """(wall, CPU) seconds of the same steps for each world one after the other (construction
    not timed)."""
    total = cpu = 0.0
    for cfg in cfgs:
        if case == "ftdo":
            ctl = controllers("ftdo", [cfg])[0]
            t0, c0 = time.perf_counter(), time.process_time()
            fly_scalar(cfg, ctl, steps, circle())
            total += time.perf_counter() - t0
            cpu += time.process_time() - c0
            continue
        sim = Simulator(cfg)
        w1, w2 = sim.act.w1, sim.act.w2
        rng = np.random.default_rng(0)
        acts = (1.0 + 0.01 * rng.standard_normal((steps, 4))).tolist()
        step = sim.step_physical
        t0, c0 = time.perf_counter(), time.process_time()
        for a in acts:
            step(w1 * a[0], w2 * a[1], 0.01 * a[2] - 0.01, 0.01 * a[3] - 0.01, True)
        total += time.perf_counter() - t0
        cpu += time.process_time() - c0
    return total, cpu


def memory_per_world(cfgs: list[dict]) -> tuple[float, float]:
    """(bytes per batched world, bytes per scalar world) held after construction."""
    gc.collect()
    tracemalloc.start()
    base = tracemalloc.get_traced_memory()[0]
    plant = BatchPlant(cfgs)
    ctl = BatchController(controllers("ftdo", cfgs))
    fly_batch(plant, ctl, 2, circle(), record=False)  # the lazily made arrays too
    gc.collect()
    batch = (tracemalloc.get_traced_memory()[0] - base) / len(cfgs)
    del plant, ctl
    gc.collect()
    base = tracemalloc.get_traced_memory()[0]
    keep = []
    for cfg in cfgs[:8]:
        c = controllers("ftdo", [cfg])[0]
        keep.append((Simulator(cfg), c, Mixer(c.airframe)))
    gc.collect()
    scalar = (tracemalloc.get_traced_memory()[0] - base) / len(keep)
    tracemalloc.stop()
    return batch, scalar


def numpy_floor(n: int) -> float:
    """µs of one multiply of two arrays of N (the per-operation cost the batch is made of)."""
    a, b = np.ones(n), np.ones(n)
    reps = 2000
    t0 = time.perf_counter()
    for _ in range(reps):
        a * b
    return (time.perf_counter() - t0) / reps * 1e6


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--worlds", type=int, default=1024)
    ap.add_argument("--steps", type=int, default=200, help="physics steps per timed run")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--scalar-worlds", type=int, default=8, help="M worlds timed for the scalar estimate")
    ap.add_argument("--cpu", type=int, default=0, help="CPU to pin to (-1: no pinning)")
    ap.add_argument("--cases", default="ftdo,rotor")
    ap.add_argument("--ground", action="store_true",
                    help="the worlds' ground on (20 m up: the contact's clearance test only, what "
                         "the ground contact costs a world in the air)")
    ap.add_argument("--backends", default="numpy,stepwise,numba" if kernel.AVAILABLE else "numpy",
                    help="the loop's forms to time (numba: the fused compiled loop; stepwise: numba "
                         "stepped from Python, the form before the fused loop; if numba is installed)")
    a = ap.parse_args()
    if a.cpu >= 0:
        os.sched_setaffinity(0, {a.cpu})
    cfgs = world_configs(a.worlds)
    for c in cfgs:
        c["ground"] = a.ground
    sub = cfgs[: a.scalar_worlds]
    n = a.worlds
    print(f"batch of {n} worlds, {a.steps} physics steps (1 kHz) per run, {a.repeats} repeats, "
          f"scalar estimate from {len(sub)} worlds; CPU {a.cpu}; numpy {np.__version__}; ground {a.ground}")
    floors = []
    backends = a.backends.split(",")
    for case in a.cases.split(","):
        # the rotor case has no loop to fuse: its numba form is the compiled plant step alone
        bs = [b for b in backends if not (case == "rotor" and b == "stepwise")]
        runs = {b: batch_runner(cfgs, case, b) for b in bs}
        times: dict[str, list[tuple[float, float]]] = {b: [] for b in [*bs, "scalar"]}
        for r in runs.values():
            r(2)  # the first tick's lazily made arrays (and numba's compilation)
        for _ in range(a.repeats):  # interleaved: the machine's load falls on every form
            floors.append(numpy_floor(n))
            for b, r in runs.items():
                times[b].append(r(a.steps))
            times["scalar"].append(scalar_run(sub, case, a.steps))
        for kind, col in (("wall", 0), ("CPU", 1)):
            med_s = statistics.median(x[col] for x in times["scalar"])
            s_rate = len(sub) * a.steps / med_s
            print(f"{case:6s} [{kind:4s}] scalar core, {len(sub)} worlds one after the other: {s_rate / 1e6:8.4f} M "
                  f"world-steps/s ({1e6 / s_rate:6.1f} µs per world-step)")
            for b in bs:
                med = statistics.median(x[col] for x in times[b])
                b_rate = n * a.steps / med
                runs_s = ", ".join(f"{n * a.steps / x[col] / 1e6:.3f}" for x in times[b])
                print(f"{case:6s} [{kind:4s}] batched, {b:8s}: {b_rate / 1e6:8.3f} M world-steps/s ({med / a.steps * 1e6:8.0f} µs "
                      f"per step of {n}; runs {runs_s})   ratio to scalar {b_rate / s_rate:6.1f}×   "
                      f"to Crazyflow's 1.30 M/s {b_rate / CRAZYFLOW_RK4_ONE_CORE:5.2f}×")
    print(f"numpy floor: one multiply of two arrays of {n}: median {statistics.median(floors):.2f} µs")
    mb, ms = memory_per_world(cfgs)
    print(f"memory per world: batched {mb / 1024:.1f} KiB, scalar {ms / 1024:.1f} KiB (Python heap, tracemalloc)")


if __name__ == "__main__":
    main()
