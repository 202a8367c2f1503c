"""Benchmark: agent steps per second of Hover-v0's native vector form (coaxbatch.gym_vec) on one
core, beside the scalar HoverEnv stepping the same number of agent steps (docs/gym.md#vector).

Random rotor actions (uniform in the action space, seeded), next-step autoreset on: the worlds
crash within seconds and are spliced back in, so the autoreset's cost is in the figure. Each
agent step is 10 physics steps (100 Hz agent, 1 kHz physics). Repeats interleave the vector and
the scalar runs; medians of the rates by CPU time (`process_time`) and by wall clock.

Run: `python bench/gym_vec_rtf.py [--envs N] [--steps S] [--repeats R] [--cpu C]` (pinned to
CPU C, default 0: one core, as `taskset -c 0`).
"""

from __future__ import annotations

import argparse
import logging
import os
import statistics
import time

import numpy as np

from coaxbatch.gym_env import HoverEnv
from coaxbatch.gym_vec import HoverVecEnv


def vec_run(n: int, steps: int, seed: int) -> tuple[float, float, int]:
    env = HoverVecEnv(n)
    env.reset(seed=seed)
    env.action_space.seed(seed)
    acts = [env.action_space.sample() for _ in range(steps)]
    resets = 0
    t0, c0 = time.perf_counter(), time.process_time()
    for a in acts:
        _, _, term, trunc, _ = env.step(a)
        resets += int(term.sum() + trunc.sum())
    return time.perf_counter() - t0, time.process_time() - c0, resets


def scalar_run(steps: int, seed: int) -> tuple[float, float]:
    env = HoverEnv("rotor")
    env.reset(seed=seed)
    env.action_space.seed(seed)
    acts = [env.action_space.sample() for _ in range(steps)]
    t0, c0 = time.perf_counter(), time.process_time()
    for a in acts:
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            env.reset()
    return time.perf_counter() - t0, time.process_time() - c0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--envs", type=int, default=1024)
    ap.add_argument("--steps", type=int, default=300, help="agent steps of the vector env per run (3 s: the random policy crashes)")
    ap.add_argument("--scalar-steps", type=int, default=400, help="agent steps of the scalar env per run")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--cpu", type=int, default=0, help="CPU to pin to (-1: no pinning)")
    a = ap.parse_args()
    logging.getLogger("vehicle_sim.simulator").setLevel(logging.ERROR)  # the scalar env's crash lines
    if a.cpu >= 0:
        os.sched_setaffinity(0, {a.cpu})
    print(f"Hover-v0 rotor actions, random policy, autoreset on; vector env of {a.envs} worlds, "
          f"{a.steps} agent steps per run; scalar env {a.scalar_steps} per run; {a.repeats} repeats; "
          f"CPU {a.cpu}; numpy {np.__version__}")
    vw, vc, sw, sc, resets = [], [], [], [], 0
    for r in range(a.repeats):
        w, c, n_reset = vec_run(a.envs, a.steps, r)
        vw.append(a.envs * a.steps / w)
        vc.append(a.envs * a.steps / c)
        resets += n_reset
        w, c = scalar_run(a.scalar_steps, r)
        sw.append(a.scalar_steps / w)
        sc.append(a.scalar_steps / c)
    for by, v, s in (("CPU ", vc, sc), ("wall", vw, sw)):
        mv, ms = statistics.median(v), statistics.median(s)
        print(f"[{by}] scalar env: {ms:8.0f} agent steps/s ({ms * 10 / 1e6:.4f} M physics world-steps/s); "
              f"vector env: {mv:8.0f} agent steps/s ({mv * 10 / 1e6:.4f} M physics world-steps/s; "
              f"runs {', '.join(f'{x:.0f}' for x in v)}); ratio {mv / ms:.1f}×")
    print(f"episodes ended and autoreset in the vector runs: {resets}")


if __name__ == "__main__":
    main()
