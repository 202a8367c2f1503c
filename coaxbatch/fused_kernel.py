"""The FTDO closed loop of a batch as one compiled call per block of physics steps (numba),
optional: `coaxbatch.flight.fly_batches` takes it for one numba `ftdo` controller flying every
world of a numba plant (docs/batch.md#figures).

Why: stepping the loop from Python paid, per physics step, the numpy disturbance schedule
(≈ 30 array operations), the command's limits, the packing of the compiled step's arrays and
the copies of the tick's outputs, each a per-call cost on arrays of N; here one call runs, for
every step of the block, the control tick (`ftdo_kernel.ftdo_tick`), the command's limits
(`BatchPlant.command`), the gusts' update and the schedule (`disturbances.BatchDisturbances`:
the same per-world expressions as `vehicle_sim.disturbances`, in the elements' order) and the
plant step (`kernel.step_worlds`). The same functions, the same arithmetic (no fast-math): the
flight is bit for bit the stepwise one (tests/unit/test_batch_equality.py).

The schedule's packed form (`BatchDisturbances.packed`): per element its kind (PAPER, STEP, RAMP, SINE, GUST), its
accumulator offset, the paper profile's continuous flag and its rows of parameters per world
(paper: scale, onsets 1–3, amplitudes 4–6, ω 7; window: value 0–2, bias 3–5, t_start 6,
t_end 7, duration 8, duration or 1 9, f 10, phase 11; gust: σ 0–2, a 3, b 4, t_start 5, t_end 6).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from . import ftdo_kernel, kernel
from .disturbances import GUST, PAPER, RAMP, STEP  # the kinds of `BatchDisturbances.packed`
from .kernel import numba

AVAILABLE = numba is not None


def _schedule(t: float, c: int, kind: Any, off: Any, cont: Any, dp: Any, gu: Any, gn: Any, acc: Any) -> None:
    """The gusts' update with their normals at columns c … c + 2 of `gn` (G, N, 3·B), then the
    (12, N) accumulator at t."""
    n = acc.shape[1]
    ne = kind.shape[0]
    gi = 0
    for e in range(ne):  # `BatchDisturbances.advance`: u ← a u + σ b n
        if kind[e] == GUST:
            for ax in range(3):
                for i in range(n):
                    gu[gi, ax, i] = dp[e, 3, i] * gu[gi, ax, i] + dp[e, ax, i] * dp[e, 4, i] * gn[gi, i, c + ax]
            gi += 1
    for r in range(12):
        for i in range(n):
            acc[r, i] = 0.0
    gi = 0
    for e in range(ne):  # `evaluate`: each element's `add`, the scalar's expressions
        kd, o = kind[e], off[e]
        arg, val = math.nan, 0.0  # the last sine's argument and value: worlds sharing ω share it
        for i in range(n):
            if kd == PAPER:
                w, k = dp[e, 7, i], dp[e, 0, i]
                sn = 0.0
                if not cont[e] and (t >= dp[e, 1, i] or t >= dp[e, 2, i] or t >= dp[e, 3, i]):
                    a = w * t
                    if a != arg:
                        arg, val = a, math.sin(a)
                    sn = val
                for ax in range(3):
                    ti = dp[e, 1 + ax, i]
                    if t >= ti:
                        s = math.sin(w * (t - ti)) if cont[e] else sn
                        acc[o + ax, i] = acc[o + ax, i] + (k * dp[e, 4 + ax, i] * s)
            elif kd == GUST:
                if dp[e, 5, i] <= t < dp[e, 6, i]:
                    for ax in range(3):
                        acc[9 + ax, i] = acc[9 + ax, i] + gu[gi, ax, i]
            elif dp[e, 6, i] <= t < dp[e, 7, i]:
                if kd == STEP:
                    for ax in range(3):
                        acc[o + ax, i] = acc[o + ax, i] + dp[e, ax, i]
                elif kd == RAMP:
                    f = 1.0 if dp[e, 8, i] <= 0.0 else min(1.0, (t - dp[e, 6, i]) / dp[e, 9, i])
                    for ax in range(3):
                        acc[o + ax, i] = acc[o + ax, i] + (f * dp[e, ax, i])
                else:
                    s = math.sin(2.0 * math.pi * dp[e, 10, i] * (t - dp[e, 6, i]) + dp[e, 11, i])
                    for ax in range(3):
                        acc[o + ax, i] = acc[o + ax, i] + (dp[e, 3 + ax, i] + dp[e, ax, i] * s)
        if kd == GUST:
            gi += 1


def _fly(steps: int, k0: int, j0: int, every: int, c0: int, h: float, refs: Any, x: Any, act: Any, par: Any, bat: Any,
         wr: Any, term: Any, has_air: bool, has_gn: bool, pb: Any, npt: Any, gp: Any, pa: Any, pf: Any,
         cf: Any, ci: Any, kind: Any, off: Any, cont: Any, dp: Any, gu: Any, gn: Any, acc: Any, g: Any,
         s: Any, out: Any, held: Any, dtn: Any, dtm: Any, t_last: float, init: bool, lim: Any,
         rec: Any, record: bool) -> tuple[float, int, int]:
    """`steps` physics steps from step k0, the loop's j0-th (a tick where j0 + j is a multiple of
    `every`, refs[m] the m-th tick's reference; the gusts' normals from column c0 of gn), in
    place; returns (the last tick's time, −1 or the step, the world of a
    non-finite command). lim (4, N): Ω_min, Ω_max, δ_max, armed."""
    n = x.shape[1]
    dt = np.empty(n)
    m = 0
    for j in range(steps):
        t = (k0 + j) * h
        if (j0 + j) % every == 0:
            if init:
                for i in range(n):
                    dt[i] = dtn[i]
            else:
                d0 = max(t - t_last, 0.0)
                for i in range(n):
                    dt[i] = min(d0, dtm[i])
            ftdo_kernel.ftdo_tick(x, refs[m], g, s, out, held, dt, init)
            init = False
            t_last = t
            m += 1
            for i in range(n):  # `BatchPlant.command`: the limits, zero when disarmed
                w1, w2, dx, dy = out[0, i], out[1, i], out[2, i], out[3, i]
                if not math.isfinite(w1 + w2 + dx + dy):
                    return t_last, j, i
                lo, hi, dm = lim[0, i], lim[1, i], lim[2, i]
                arm = lim[3, i] != 0.0
                act[4, i] = min(max(w1, lo), hi) if arm else 0.0
                act[5, i] = min(max(w2, lo), hi) if arm else 0.0
                act[6, i] = min(max(dx, -dm), dm) if arm else 0.0
                act[7, i] = min(max(dy, -dm), dm) if arm else 0.0
        _schedule(t + 0.5 * h, c0 + 3 * j, kind, off, cont, dp, gu, gn, acc)
        kernel.step_worlds(x, act, par, bat, acc[0:3], acc[3:6], acc[9:12], acc[6:9], has_air, has_gn,
                           term, h, wr, t + h, pb, npt, gp, pa, pf, cf, ci)
        if record:
            for r in range(13):
                for i in range(n):
                    rec[j, r, i] = x[r, i]
    return t_last, -1, -1


if AVAILABLE:
    _schedule = numba.njit(cache=True)(_schedule)
    fly = numba.njit(cache=True)(_fly)
else:  # pragma: no cover
    fly = None
