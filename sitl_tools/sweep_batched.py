"""`coax-sitl sweep NAME --runs N --batched`: the sweep's variations flown as one batch of worlds on
the batched core (`coaxbatch`, docs/batch.md), scored by the per-process sweep's own metrics.

What a batch flies: the scenario's controller + plant only. There is no commander, estimator or
link process; in their place, per world and per control tick, the same arithmetic as the
scenario path (`sitl_tools.runner.run_one_process`):

- the state sample through the simulator link: the ideal state sensor's Euler angles, ODOMETRY's
  float32 position, FRD/NED quaternion, body-frame velocity and rates, decoded as
  `simlink.measurement.MeasurementDecoder` does (`link_measurement`: the same operations in the
  same order, on arrays);
- `ScenarioCommander` (the scenario's reference at the tick's lockstep time, the controller reset
  on the first tick), the controller and mixer (`coaxbatch.BatchController`), the normalized
  channels through HIL_ACTUATOR_CONTROLS' float32 and the simulator's denormalization, held
  over the exchange's physics steps (ZOH);
- `ScenarioMonitor`: a world whose *measured* error exceeds `divergence_m` or whose tilt exceeds
  `tilt_limit` stops logging at that tick, as the pilot ends that flight;
- the truth columns of `Simulator.truth_row` (ξ, υ, η, F̄ext, Γ̄ext at the tick's time);
- the ground contact as the simulator has it (`coaxbatch.ground`), and `runner.crash_fields`
  read from the world's contact state where the per-process flight ends (the monitor's stop
  tick or the duration); a stopped world is frozen from then on.

Each world's table is then scored by `sitl_tools.metrics.compute_metrics` and turned into the
sweep's result row by `sitl_tools.sweep.variation_result`, so a batched run's metrics are the
per-process run's (tests/closed_loop/test_sweep_batched.py: within 1e-6 relative).

Refused (one line, exit 2): an estimator other than `truth`, a state sensor with noise, delay
or its own rate, failures, a start on the ground (the per-process flight arms and takes off
through the commander, which the batch does not fly), a controller or disturbance the batch does
not have (docs/batch.md). A world whose plant state becomes non-finite is frozen there and
scored as diverged; with `--fallback` it is flown again by the per-process path instead, so its
row is the per-process one (slow: a minute of flight per process); the result lists those
seeds (`batched.left_seeds`, `batched.fallback_seeds`).
"""

from __future__ import annotations

import logging
import math
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from autopilot.control import AirframeModel, make_controller
from coaxbatch import BatchController, BatchPlant, BatchReference
from sitl_tools import link_kernel
from sitl_tools.metrics import compute_metrics
from sitl_tools.runner import ESTIMATING, stop_reason
from sitl_tools.scenario import Scenario, load_scenario
from vehicle_sim.sensors import StateSensorConfig

log = logging.getLogger(__name__)

F64 = NDArray[np.float64]
AX = ("x", "y", "z")
#: the per-world columns recorded each tick, in `_record`'s order (metrics.TRUTH_COLUMNS and the
#: log columns compute_metrics reads)
COLS: tuple[str, ...] = (
    *(f"true_pos_{a}" for a in AX), *(f"true_vel_{a}" for a in AX), "true_roll", "true_pitch", "true_yaw",
    *(f"pos_{a}" for a in AX), *(f"vel_{a}" for a in AX), "roll", "pitch", "yaw",
    *(f"theta1_{a}" for a in AX), *(f"theta2_{a}" for a in AX),
    *(f"fbar_{a}" for a in AX), *(f"gbar_{a}" for a in AX),
)
SAT_BITS = (("sat_thr_hi", 1), ("sat_thr_lo", 2), ("sat_roll", 4), ("sat_pitch", 8), ("sat_yaw", 16))
#: worlds per batch in one process (memory: ≈ 7.3 MB per world for a 60 s flight at 500 Hz)
DEFAULT_BATCH = 512


def refusal(scn: Scenario) -> str | None:
    """Why the batched core cannot fly `scn` as the per-process sweep does (None: it can)."""
    if scn.estimator.type != "truth":
        return (f"estimator {scn.estimator.type!r}: the batch flies on the state sample, without an "
                "estimator (use the per-process sweep)")
    if scn.sim_config.state_sensor != StateSensorConfig():
        return "the state sensor has noise, delay or a rate of its own: the batch has no sensor models"
    if scn.data.get("failures"):
        return "failures are not batched"
    if scn.sim_config.initial.pos[2] <= 0.0 and scn.sim_config.ground:
        return ("the scenario starts on the ground: the batched sweep flies airborne starts (no "
                "commander to arm and take off)")
    return None


def check_batchable(scn: Scenario) -> None:
    """Raise ValueError (one line) unless `scn` can be flown batched; builds one world to let the
    batched core refuse what it does not have (disturbance elements, exact mixer, ...)."""
    why = refusal(scn)
    if why is None:
        try:
            BatchPlant([scn.sim_config])
            BatchController([_controller(scn)])
        except ValueError as e:
            why = str(e)
    if why is not None:
        raise ValueError(f"--batched: {scn.name}: {why}")


def _controller(scn: Scenario) -> Any:
    return make_controller(scn.controller.name, AirframeModel.from_dict(scn.vehicle, scn.file),
                           scn.controller.gains)


# ------------------------------------------------------------------------------------------------
# the link, on arrays: simlink.frames / simlink.measurement's operations in their order
def _euler_q(qw: F64, qx: F64, qy: F64, qz: F64) -> tuple[F64, F64, F64]:
    """`frames.quat_to_euler` (= `StateSensor.push_state`'s form)."""
    s = np.clip(2.0 * (qw * qy - qz * qx), -1.0, 1.0)
    return (np.arctan2(2.0 * (qw * qx + qy * qz), 1.0 - 2.0 * (qx * qx + qy * qy)), np.arcsin(s),
            np.arctan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz)))


def _f32(x: F64) -> F64:
    """A double through a float32 field (struct 'f': round to nearest)."""
    return x.astype(np.float32).astype(np.float64)


def link_measurement(x: F64) -> tuple[F64, F64, F64, F64, F64]:
    """(pos, vel, euler, rates), each (3, N), and the decoded unit quaternion (4, N, FRD → NED):
    what the autopilot decodes from the ODOMETRY the simulator encodes for state x (13, N) with
    the ideal, undelayed state sensor."""
    phi, theta, psi = _euler_q(x[6], x[7], x[8], x[9])
    # MeasurementEncoder.encode: q = euler_to_quat(φ, −θ, −ψ)
    th, ps = -theta, -psi
    cr, sr = np.cos(0.5 * phi), np.sin(0.5 * phi)
    cp, sp = np.cos(0.5 * th), np.sin(0.5 * th)
    cy, sy = np.cos(0.5 * ps), np.sin(0.5 * ps)
    w = cr * cp * cy + sr * sp * sy
    qx = sr * cp * cy - cr * sp * sy
    qy = cr * sp * cy + sr * cp * sy
    qz = cr * cp * sy - sr * sp * cy
    # quat_rotate_inverse(q, (vx, −vy, −vz))
    vx, vy, vz = x[3], -x[4], -x[5]
    tx = 2.0 * (-qy * vz + qz * vy)
    ty = 2.0 * (-qz * vx + qx * vz)
    tz = 2.0 * (-qx * vy + qy * vx)
    bx = vx + w * tx + (-qy * tz + qz * ty)
    by = vy + w * ty + (-qz * tx + qx * tz)
    bz = vz + w * tz + (-qx * ty + qy * tx)
    f = _f32(np.array([x[0], -x[1], -x[2], w, qx, qy, qz, bx, by, bz, x[10], -x[11], -x[12]]))
    # MeasurementDecoder.decode
    qw, qx, qy, qz = f[3], f[4], f[5], f[6]
    n = np.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
    n = np.where(n == 0.0, 1.0, n)
    qw, qx, qy, qz = qw / n, qx / n, qy / n, qz / n
    ux, uy, uz = f[7], f[8], f[9]  # quat_rotate(q, v)
    tx = 2.0 * (qy * uz - qz * uy)
    ty = 2.0 * (qz * ux - qx * uz)
    tz = 2.0 * (qx * uy - qy * ux)
    wx = ux + qw * tx + (qy * tz - qz * ty)
    wy = uy + qw * ty + (qz * tx - qx * tz)
    wz = uz + qw * tz + (qx * ty - qy * tx)
    e0, e1, e2 = _euler_q(qw, qx, qy, qz)
    return (np.array([f[0], -f[1], -f[2]]), np.array([wx, -wy, -wz]), np.array([e0, -e1, -e2]),
            np.array([f[10], -f[11], -f[12]]), np.array([qw, qx, qy, qz]))


def true_disturbance(pl: BatchPlant, t: float, eul: tuple[F64, F64, F64]) -> tuple[F64, F64]:
    """(F̄ext, Γ̄ext), each (3, N), at time t: `Simulator.disturbance`'s fbar, gbar."""
    n = pl.n
    if not pl._has_dist:  # noqa: SLF001 - the plant's own flag
        acc = np.zeros((12, n))
    else:
        acc = pl.dist.evaluate(t)
    s = pl.x
    fx, fy, fz = acc[0] + 0.0, acc[1] + 0.0, acc[2] + 0.0
    if pl.dist.has_air:
        rx, ry, rz = s[3] - acc[9], s[4] - acc[10], s[5] - acc[11]
        k = -pl.c_drag * np.sqrt(rx * rx + ry * ry + rz * rz)
        fx, fy, fz = acc[0] + k * rx, acc[1] + k * ry, acc[2] + k * rz
    m = pl.m
    phi, th = eul[0], eul[1]
    sf, cf, st, ct = np.sin(phi), np.cos(phi), np.sin(th), np.cos(th)
    px, py, pz = acc[3] / pl.jx, acc[4] / pl.jy, acc[5] / pl.jz
    gx, gy, gz = acc[6], acc[7], acc[8]
    ok = np.abs(ct) > 1e-12
    cts = np.where(ok, ct, 1.0)
    tt = st / cts
    gbar = np.array([gx + px + sf * tt * py + cf * tt * pz, gy + cf * py - sf * pz,
                     gz + (sf * py + cf * pz) / cts])
    gbar = np.where(ok, gbar, math.nan)
    return np.array([fx / m, fy / m, fz / m]), gbar


# ------------------------------------------------------------------------------------------------
@dataclass
class BatchFlight:
    """The logged ticks of N worlds: (ticks, len(COLS), N) floats, SAT_* masks, per-world lengths."""

    scenarios: list[Scenario]
    t: F64  # (ticks,) tick times [s]
    ref_pos: F64  # (ticks, 3) the common reference
    rec: F64
    sat: NDArray[np.int64]
    rows: NDArray[np.int64]  # ticks logged per world (the monitor's stop tick + 1, or all)
    left: NDArray[np.bool_]  # terminated by the plant (a non-finite state) while still logging
    wall_time: float
    crash: list[str]  # per world, where its flight ended: `Simulator.crash` ("" none)
    crash_t: list[float | None]  # `Simulator.crash_t`

    def table(self, k: int) -> dict[str, Any]:
        """World k's columns, as `compute_metrics` reads them."""
        n = int(self.rows[k])
        cols: dict[str, Any] = {"t": self.t[:n]}
        for i, a in enumerate(AX):
            cols[f"ref_pos_{a}"] = self.ref_pos[:n, i]
        for i, c in enumerate(COLS):
            cols[c] = self.rec[:n, i, k]
        s = self.sat[:n, k]
        for c, bit in SAT_BITS:
            cols[c] = (s & bit) != 0
        return cols

    def metrics(self, k: int) -> dict[str, Any]:
        """World k's metrics: `runner._score`'s fields and `runner.crash_fields`. A world whose
        state became non-finite (`left`) is scored on its ticks up to there and counted as
        diverged, its `crashed` unknown (None)."""
        scn = self.scenarios[k]
        n = int(self.rows[k])
        last = [(float(self.t[n - 1]),)] if n else []
        stopped = stop_reason(last, scn)
        if self.left[k]:
            stopped = f"the plant's state became non-finite at t={float(self.t[n - 1]):.3f} s (batch)"
        m = compute_metrics(self.table(k), scn.metrics, has_estimates=scn.controller.name in ESTIMATING,
                            stopped=stopped, wall_time=self.wall_time / len(self.scenarios))
        m.update(scenario=scn.name, controller=scn.controller.name, estimator=scn.estimator.type,
                 duration_s=scn.duration, crashed=None if self.left[k] else self.crash_t[k] is not None,
                 crash_time_s=None if self.left[k] else self.crash_t[k],
                 crash_reason="non-finite (batch)" if self.left[k] else (self.crash[k] or None))
        return m


def backend_for(controller: str) -> str:
    """'numba' (compiled plant step and, for ftdo, tick) when numba is installed, else 'numpy'."""
    from coaxbatch import kernel

    return "numba" if kernel.AVAILABLE else "numpy"


def fly(scns: list[Scenario], backend: str | None = None) -> BatchFlight:
    """Fly the scenarios (variations of one: the same controller type, rates, reference and
    duration) as one batch; see the module docstring for what each tick does. `backend` None:
    `backend_for` (both forms fly the same bits, docs/batch.md#equality)."""
    s0 = scns[0]
    for s in scns:
        why = refusal(s)
        if why is not None:
            raise ValueError(f"--batched: {s.name}: {why}")
        if (s.controller.name, s.controller.rate_hz, s.duration, s.data.get("reference"),
                s.sim_config.initial) != (s0.controller.name, s0.controller.rate_hz, s0.duration,
                                          s0.data.get("reference"), s0.sim_config.initial):
            raise ValueError("--batched: the worlds of a batch need one controller, rate, duration and reference")
    w0 = time.perf_counter()
    backend = backend or backend_for(s0.controller.name)
    plant = BatchPlant([s.sim_config for s in scns], backend=backend)
    # one nominal model and gains for the batch (a variation changes the plant, not the autopilot):
    # the scalar controller is read, never flown, by BatchController
    if any((s.vehicle, s.controller) != (s0.vehicle, s0.controller) for s in scns):
        raise ValueError("--batched: the worlds of a batch need one vehicle model and controller")
    ctls = [_controller(s0)] * len(scns)
    compiled = backend == "numba" and s0.controller.name == "ftdo"
    io = link_kernel.link_io if backend == "numba" and link_kernel.AVAILABLE else None
    ctl = BatchController(ctls, backend="numba" if compiled else "numpy")
    af = [c.airframe for c in ctls]
    n = plant.n
    wm_ap = np.array([a.omega_max for a in af])  # the autopilot's normalization (its airframe)
    dm_ap = np.array([a.delta_max for a in af])
    wm_sim, dm_sim = plant.wmax, plant.dmax  # the simulator's denormalization (its vehicle)
    steps = int(round(s0.sim_config.physics_rate_hz / s0.exchange_hz))
    period_usec = int(round(1e6 / s0.controller.rate_hz))  # AutopilotCore.period_usec
    t_end = int(round(s0.duration * 1e6))
    ticks = -(-t_end // period_usec)
    met = [s.metrics for s in scns]
    div = np.array([m.divergence_m for m in met])
    tilt_lim = np.array([m.tilt_limit for m in met])
    rec = np.empty((ticks, len(COLS), n))
    sat = np.zeros((ticks, n), dtype=np.int64)
    tt = np.empty(ticks)
    refp = np.empty((ticks, 3))
    rows = np.full(n, ticks, dtype=np.int64)
    running = np.ones(n, dtype=bool)
    left = np.zeros(n, dtype=bool)
    crash: list[str] = [""] * n
    crash_t: list[float | None] = [None] * n

    def ended(which: NDArray[np.bool_]) -> None:
        """The per-process flight of these worlds ends here: read their crash fields, freeze them."""
        for k in np.flatnonzero(which).tolist():
            crash[k], crash_t[k] = plant.crash(k), plant.crash_t(k)
        plant.terminated |= which

    cmd = None
    for i in range(ticks):
        tu = int(round(plant.t * 1e6))  # SimLinkCore.time_usec = round(sim.t · 1e6)
        if tu >= t_end:
            rows = np.minimum(rows, i)
            break
        t = tu * 1e-6
        x = plant.x
        if io is not None:  # new arrays each tick: a controller may keep its inputs as states
            meas, xm, teul_a = np.empty((12, n)), np.empty((13, n)), np.empty((3, n))
            io(x, meas, xm, teul_a)
            pos, vel, eta, rates = meas[0:3], meas[3:6], meas[6:9], meas[9:12]
            teul = (teul_a[0], teul_a[1], teul_a[2])
        else:
            pos, vel, eta, rates, qd = link_measurement(x)
            xm = np.concatenate([pos, vel, qd[0:2], -qd[2:4], rates])
            teul = _euler_q(x[6], x[7], x[8], x[9])
        ref = s0.reference.sample(t)
        if compiled:  # the kernel takes a state: the decoded sample, q back in NWU/FLU (its η = eta)
            mix = ctl.tick_state(t, xm, ref)
            th1, th2 = ctl.theta1, ctl.theta2
        else:
            mix = ctl.tick(t, pos, vel, eta, rates, BatchReference.of(ref))
            th1, th2 = ctl.law.theta1, ctl.law.theta2
        # normalize_command (autopilot) → float32 → denormalize_command (simulator)
        u0 = _f32(np.clip(mix.omega1 / wm_ap, 0.0, 1.0))
        u1 = _f32(np.clip(mix.omega2 / wm_ap, 0.0, 1.0))
        u2 = _f32(np.clip(mix.delta_cx / dm_ap, -1.0, 1.0))
        u3 = _f32(np.clip(mix.delta_cy / dm_ap, -1.0, 1.0))
        new = (np.clip(u0, 0.0, 1.0) * wm_sim, np.clip(u1, 0.0, 1.0) * wm_sim,
               np.clip(u2, -1.0, 1.0) * dm_sim, np.clip(u3, -1.0, 1.0) * dm_sim)
        if cmd is not None and not running.all():  # a stopped world holds its last command
            new = tuple(np.where(running, a, b) for a, b in zip(new, cmd, strict=True))
        cmd = new
        # the log row: the tick's measurement, estimates, flags and the plant's truth now
        fbar, gbar = true_disturbance(plant, t, teul)
        r = rec[i]
        r[0:6] = x[0:6]
        r[6], r[7], r[8] = teul
        r[9:12], r[12:15], r[15:18] = pos, vel, eta
        r[18:21], r[21:24] = th1, th2
        r[24:27], r[27:30] = fbar, gbar
        sat[i] = mix.mask
        tt[i] = t
        refp[i] = ref.pos
        # ScenarioMonitor.run_due on the measurement the tick flew on
        ex, ey, ez = pos[0] - ref.pos[0], pos[1] - ref.pos[1], pos[2] - ref.pos[2]
        err = np.sqrt(ex * ex + ey * ey + ez * ez)
        til = np.arccos(np.clip(np.cos(eta[0]) * np.cos(eta[1]), -1.0, 1.0))
        stop = running & (~np.isfinite(err) | (err > div) | (til > tilt_lim))
        if stop.any():
            rows[stop] = i + 1
            running &= ~stop
            ended(stop)
        if not running.any():
            rows = np.minimum(rows, i + 1)
            break
        before = plant.terminated.copy()
        plant.command(*cmd)
        for _ in range(steps):
            plant.step()
        gone = plant.terminated & ~before & running
        if gone.any() and i + 1 < ticks:
            left |= gone
            rows[gone] = i + 1
            running &= ~gone
    ended(running)
    return BatchFlight(scns, tt, refp, rec, sat, rows, left, time.perf_counter() - w0, crash, crash_t)


# ------------------------------------------------------------------------------------------------
def run_batch(scn: Scenario, spec: Any, seeds: list[int], batch_size: int = DEFAULT_BATCH,
              fallback: bool = False, backend: str | None = None) -> list[dict[str, Any]]:
    """The sweep's result rows of `seeds` (`sweep.run_variation`'s, in order), flown batched in
    chunks of `batch_size` worlds; with `fallback`, a world whose state became non-finite is flown
    again per process (its row then is the per-process one; slow), else it is scored as diverged
    there (`BatchFlight.metrics`)."""
    from sitl_tools.sweep import run_variation, variation, variation_result

    out: list[dict[str, Any]] = []
    for c0 in range(0, len(seeds), batch_size):
        chunk = seeds[c0:c0 + batch_size]
        vs = [variation(scn, spec, s) for s in chunk]
        # the nominal vehicle as the mapping already read (not the packaged YAML parsed per world)
        worlds = [load_scenario({**d, "vehicle": scn.vehicle}, scn.file, scn.base_dir) for d, _ in vs]
        fl = fly(worlds, backend)
        for k, (seed, (_d, params)) in enumerate(zip(chunk, vs, strict=True)):
            if fl.left[k] and fallback:
                log.info("seed %d: non-finite plant state: flown per process", seed)
                r = run_variation(scn, spec, seed)
                r["batched"] = False
            else:
                r = variation_result(params, fl.metrics(k), spec)
                r["batched"] = "left" if fl.left[k] else True
            out.append(r)
    return out


def run_batch_of(source: tuple[dict[str, Any], str, str | None], spec: Any, seeds: list[int],
                 batch_size: int = DEFAULT_BATCH, fallback: bool = False) -> list[dict[str, Any]]:
    """`run_batch` of the scenario loaded from `source` (what a worker process or a Dask worker
    is handed: one batch of seeds, not one run)."""
    return run_batch(load_scenario(*source), spec, seeds, batch_size, fallback)


def split(seeds: list[int], parts: int) -> list[list[int]]:
    """`parts` contiguous, near-equal batches (none empty)."""
    parts = max(1, min(parts, len(seeds)))
    q, r = divmod(len(seeds), parts)
    out, i = [], 0
    for p in range(parts):
        j = i + q + (1 if p < r else 0)
        out.append(seeds[i:j])
        i = j
    return out


def sweep_batched(scn: Scenario, runs: int, workers: int = 2, engine: str = "local",
                  address: str | None = None, seed_base: int | None = None,
                  batch_size: int = DEFAULT_BATCH, fallback: bool = False) -> dict[str, Any]:
    """`sweep.sweep` on the batched core: one batch of seeds per worker (a local process or a
    Dask worker), not one run each. The result has `sweep.sweep`'s keys and `batched`: worlds
    flown batched, the seeds the plant terminated (non-finite), those flown per process (`fallback`)."""
    from sitl_tools.sweep import SweepSpec, sweep_result, sweep_seeds

    spec = SweepSpec.from_node(scn.sweep)
    seeds = sweep_seeds(scn, runs, seed_base)
    check_batchable(scn)
    t0 = time.perf_counter()
    src = (scn.data, scn.file, scn.base_dir)
    if engine == "dask":
        if not address:
            raise ValueError("--engine dask needs --address HOST:PORT of the scheduler")
        try:
            from distributed import Client
        except ImportError:
            raise RuntimeError("the dask engine needs dask[distributed]: pip install 'coaxpilot[dask]'") from None
        with Client(address, timeout="10s") as client:
            parts = split(seeds, max(1, len(client.scheduler_info().get("workers", {}))))
            futs = client.map(run_batch_of, [src] * len(parts), [spec] * len(parts), parts,
                              [batch_size] * len(parts), [fallback] * len(parts), pure=False)
            got = client.gather(futs)
    elif workers <= 1:
        got = [run_batch(scn, spec, seeds, batch_size, fallback)]
    else:
        parts = split(seeds, workers)
        with ProcessPoolExecutor(max_workers=len(parts)) as ex:
            got = list(ex.map(run_batch_of, [src] * len(parts), [spec] * len(parts), parts,
                              [batch_size] * len(parts), [fallback] * len(parts)))
    results = [r for part in got for r in part]
    how = [(r["seed"], r.pop("batched")) for r in results]
    out = sweep_result(scn, spec, results, t0)
    out["batched"] = {"worlds": sum(1 for _, b in how if b), "batch_size": batch_size,
                      "left_seeds": [s for s, b in how if b == "left"],
                      "fallback_seeds": [s for s, b in how if b is False]}
    return out


__all__ = ["COLS", "BatchFlight", "check_batchable", "fly", "link_measurement", "refusal", "run_batch",
           "run_batch_of", "split", "sweep_batched", "true_disturbance"]
